#!/usr/bin/env bash
# The one-shot device check of the GPU gather: on a machine with a real GPU (for example an
# NVIDIA H100 lent for a few minutes), time `rsm-gpu` on the figure's frame and validate it.
#
#   gpu/device-check.sh            # from the repository root
#
# 1. builds `rsm` and `rsm-gpu` in release mode (skipped when $BIN names a directory that
#    already holds both binaries, e.g. built elsewhere and carried over: such machines
#    often have no network, so `cargo build` works there only with a filled cargo cache);
# 2. prints the adapters (`vulkaninfo --summary` if present, and the one rsm-gpu picks);
# 3. exports the default Cornell box at 1280x720, a 512^2 RSM, 400 samples, unbiased;
# 4. runs the GPU gather 5 times (the reported dispatch+readback time is the minimum),
#    once with the reference's summation order too;
# 5. compares both against the exported S at the documented gate (docs/validation.md);
# 6. times the CPU gather of the same frame (`rsm render`, all cores) for comparison.
#
# The GPU must be visible to Vulkan: the NVIDIA driver's ICD (nvidia_icd.json; in a
# container NVIDIA_DRIVER_CAPABILITIES must include `graphics`). If the adapter printed is
# `llvmpipe`, the figures are lavapipe's (a CPU), not the GPU's.
#
# Everything goes to $OUT (default ./device-check-out): adapter.txt, gpu.json,
# gpu-lanes8.json, compare.json, compare-lanes8.json, cpu.json, summary.txt. Exit status 0
# when both comparisons pass. Takes about a minute after the build on a 16-core machine.
set -euo pipefail
cd "$(dirname "$0")/.."

out="${OUT:-device-check-out}"
mkdir -p "$out"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT

if [ -n "${BIN:-}" ] && [ -x "$BIN/rsm" ] && [ -x "$BIN/rsm-gpu" ]; then
    bin="$BIN"
else
    echo "== build (release)"
    cargo build --release --locked -p rsm-reference -p rsm-gpu --bin rsm --bin rsm-gpu
    bin="${CARGO_TARGET_DIR:-target}/release"
fi

echo "== adapters" | tee "$out/adapter.txt"
if command -v vulkaninfo >/dev/null 2>&1; then
    vulkaninfo --summary 2>/dev/null | grep -E "deviceName|driverName|driverInfo|apiVersion" | tee -a "$out/adapter.txt" || true
fi
command -v nvidia-smi >/dev/null 2>&1 && nvidia-smi -L | tee -a "$out/adapter.txt" || true
# Exits 3 (and stops the script) when there is no adapter; the message says why.
"$bin/rsm-gpu" adapter | tee -a "$out/adapter.txt"

echo "== export 1280x720, RSM 512^2, 400 samples, unbiased"
"$bin/rsm" export --out "$work/export" --width 1280 --height 720 --rsm-size 512 \
    --samples 400 --estimator unbiased >/dev/null

echo "== GPU gather"
"$bin/rsm-gpu" gather "$work/export" --out "$work/gpu.exr" --repeat 5 --json 2>/dev/null \
    > "$out/gpu.json"
"$bin/rsm-gpu" gather "$work/export" --out "$work/gpu-lanes8.exr" --order lanes8 \
    --repeat 5 --json 2>/dev/null > "$out/gpu-lanes8.json"

echo "== compare"
status=0
for name in gpu gpu-lanes8; do
    "$bin/rsm" compare "$work/$name.exr" "$work/export/indirect.exr" \
        --mask "$work/export/gbuffer.exr" \
        --pixel-rel 1e-5 --pixel-abs 1e-9 --max-fraction-over 0.001 --max-rel-mse 1e-10 \
        --json="$out/compare${name#gpu}.json" > "$work/$name-compare.txt" || status=1
done

echo "== CPU gather of the same frame (rsm render)"
"$bin/rsm" render --out "$work/cpu" --width 1280 --height 720 --rsm-size 512 \
    --samples 400 --estimator unbiased --json > "$out/cpu.json" 2>/dev/null

{
    echo "adapter: $("$bin/rsm-gpu" adapter 2>/dev/null)"
    echo "cpu cores: $(nproc)"
    python3 - "$out" <<'EOF' || cat "$out/gpu.json" "$out/cpu.json"
import json, sys
out = sys.argv[1]
for name in ("gpu", "gpu-lanes8"):
    g = json.load(open(f"{out}/{name}.json"))["ms"]
    print(f"{name}: dispatch+readback {g['dispatch_readback']:.2f} ms (min of "
          f"{len(g['all_dispatches'])}), whole run {g['total']:.1f} ms "
          f"(read {g['read_export']:.1f}, device {g['open_device']:.1f}, upload "
          f"{g['upload']:.1f}, pipeline {g['pipeline']:.1f}, write {g['write']:.1f})")
c = json.load(open(f"{out}/cpu.json"))["seconds"]
print(f"cpu gather (rsm render, all cores): {1e3 * c['gather']:.1f} ms")
EOF
    for name in gpu gpu-lanes8; do
        echo "-- compare $name"
        cat "$work/$name-compare.txt"
    done
} | tee "$out/summary.txt"
exit "$status"
