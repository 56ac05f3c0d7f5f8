#!/usr/bin/env bash
# Screenshots of a study's or a sweep's report.html in headless Chromium at a laptop's
# width (1366 pixels), to look at the layout by eye: does every figure row fit, does any
# table cell wrap mid-number, are the images in pipeline order. Not part of CI.
#
# Usage:  bash docs/check-report.sh [REPORT.html] [OUT_DIR]
#   REPORT.html  default out/report.html (run `cargo run --release` first)
#   OUT_DIR      default a new temporary directory; its path is printed
#
# Writes OUT_DIR/screen.png (the first screen, 1366x768, what a reader sees on opening
# the file) and OUT_DIR/page.png (1366 wide, 6000 high: the whole report for a study).
#
# Needs Debian's `chromium` (apt-get install -y chromium). The browser runs without
# network, sandbox or GPU, with a throw-away profile.
set -euo pipefail

report=${1:-out/report.html}
out=${2:-$(mktemp -d)}
if [[ ! -f $report ]]; then
    echo "check-report: no file $report (run \`cargo run --release\` first)" >&2
    exit 2
fi
if ! command -v chromium >/dev/null; then
    echo "check-report: chromium not found (apt-get install -y chromium)" >&2
    exit 2
fi
mkdir -p "$out"
url="file://$(realpath "$report")"

shot() { # shot FILE HEIGHT
    local profile
    profile=$(mktemp -d)
    chromium --headless --no-sandbox --disable-gpu --disable-quic --no-first-run \
        --disable-background-networking --disable-component-update --disable-sync \
        --hide-scrollbars --user-data-dir="$profile" --window-size="1366,$2" \
        --screenshot="$1" "$url" >/dev/null 2>&1
    rm -rf "$profile"
    [[ -s $1 ]] || { echo "check-report: chromium wrote no $1" >&2; exit 1; }
}

shot "$out/screen.png" 768
shot "$out/page.png" 6000
echo "$out/screen.png"
echo "$out/page.png"
