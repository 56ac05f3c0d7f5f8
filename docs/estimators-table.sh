#!/usr/bin/env bash
# Regenerates the estimator table of docs/estimators.md: `rsm sweep` over every shipped
# scene (scenes/*/scene.toml) with the same estimators, sample counts and seeds, then the
# per-scene tables (each sweep's estimators.md) one after the other, and one CSV of all.
#
#   bash docs/estimators-table.sh             # into out/estimators/
#   bash docs/estimators-table.sh --update    # and replace the table in docs/estimators.md
#
# Settings (environment): OUT (out/estimators), WIDTH (160 pixels), ESTIMATORS
# (paper,unbiased,babylon,fwog: any sampled estimators `rsm sweep --help` lists),
# SAMPLES (16,64,256,1024), SEEDS (0,1). Everything else is each scene's own settings
# (RSM size, r_max, the references' samples per pixel: the sweep's default).
set -euo pipefail
cd "$(dirname "$0")/.."
out=${OUT:-out/estimators}
width=${WIDTH:-160}
estimators=${ESTIMATORS:-paper,unbiased,babylon,fwog}
samples=${SAMPLES:-16,64,256,1024}
seeds=${SEEDS:-0,1}

cargo build --release --quiet
rsm=target/release/rsm
mkdir -p "$out"
md="$out/estimators.md"
csv="$out/estimators.csv"
command="WIDTH=$width ESTIMATORS=$estimators SAMPLES=$samples SEEDS=$seeds bash docs/estimators-table.sh"
{
    echo "Regenerate with \`$command --update\`"
    echo "(\`rsm sweep SCENE --width $width --vary estimator=$estimators --vary samples=$samples --vary seed=$seeds\` per scene)."
    echo
} >"$md"
rm -f "$csv"
for scene in scenes/*/scene.toml; do
    name=$(basename "$(dirname "$scene")")
    echo "== $name" >&2
    "$rsm" sweep "$scene" --width "$width" --out "$out/$name" \
        --vary "estimator=$estimators" --vary "samples=$samples" --vary "seed=$seeds" \
        --json="$out/$name.json" >/dev/null
    {
        echo "#### $name"
        echo
        cat "$out/$name/estimators.md"
        echo
    } >>"$md"
    if [ -f "$csv" ]; then
        tail -n +2 "$out/$name/estimators.csv" >>"$csv"
    else
        cp "$out/$name/estimators.csv" "$csv"
    fi
done
echo "wrote $md and $csv" >&2

if [ "${1:-}" = "--update" ]; then
    doc=docs/estimators.md
    begin='<!-- estimator table: begin -->'
    end='<!-- estimator table: end -->'
    grep -qF "$begin" "$doc" && grep -qF "$end" "$doc" || {
        echo "$doc has no table markers" >&2
        exit 1
    }
    tmp=$(mktemp)
    awk -v begin="$begin" -v end="$end" -v table="$md" '
        $0 == begin { print; while ((getline line < table) > 0) print line; skip = 1; next }
        $0 == end { skip = 0 }
        !skip { print }
    ' "$doc" >"$tmp"
    mv "$tmp" "$doc"
    echo "updated $doc" >&2
fi
