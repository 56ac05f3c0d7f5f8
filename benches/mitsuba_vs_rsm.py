#!/usr/bin/env python3
"""Ground-truth speed: `rsm reference` against Mitsuba 3 on the same scene and machine.

Renders one scene (default: the shipped Cornell box, scenes/cornell/scene.toml) with
Mitsuba 3's `path` integrator at `max_depth` 3 (direct light plus one bounce, no Russian
roulette before depth 5) and with `rsm reference` (which computes more: `T`, the true
one-bounce indirect light, `U`, the unoccluded one, and the ray-traced direct light), at
the same image size and samples per pixel, and prints both wall times and their ratio.
Both average over each pixel's area (Mitsuba's box filter, `rsm reference --pixel-filter
box`).

Noise: `rsm reference` writes each quantity's per-pixel standard error (`T_se`); for
Mitsuba the script renders a second, independent image (another seed) and estimates the
per-pixel standard error of one image as `|A - B| / sqrt(2)`. Both are printed relative to
the image's mean, over the pixels where `T > 0`. Mitsuba's image includes the direct light
(estimated with next-event estimation, so less noisy per unit of radiance than `T`);
equal samples per pixel is the comparison the speed issue asked for, where the per-sample
noise of `T` was checked to equal Mitsuba's one-bounce term.

Needs: `pip install mitsuba numpy` (Mitsuba 3.x; the variant `llvm_ad_rgb` if LLVM is
found, else `scalar_rgb`: the script says which it used; Dr.Jit needs a recent LLVM, e.g.
Debian's `libllvm19` with `DRJIT_LIBLLVM_PATH=/usr/lib/x86_64-linux-gnu/libLLVM-19.so`:
LLVM 14 and 15 fail with "Cannot select: fminimum") and a release build of `rsm`
(`cargo build --release`). Run from the repository root:

    python3 benches/mitsuba_vs_rsm.py [--spp 1024] [--size 256] [--threads N]

Scope: any scene `rsm export-scene --format mitsuba` translates (docs/interop.md); the
Mitsuba scene is that export, at `max_depth` 3. For the comparison of the images
themselves, with tolerances from both renderers' noise, see tools/mitsuba_check.py.
"""

import argparse
import json
import math
import os
import subprocess
import tempfile
import time
from pathlib import Path


def export_scene(rsm: str, scene_file: Path, size: int, work: Path) -> Path:
    """The scene written for Mitsuba 3 by `rsm export-scene` (the one translation:
    docs/interop.md); the path of its scene.xml."""
    out = work / "mitsuba"
    subprocess.run(
        [rsm, "export-scene", str(scene_file), "--format", "mitsuba", "--out", str(out),
         "--width", str(size), "--height", str(size), "--json"],
        check=True, stdout=subprocess.DEVNULL,
    )
    return out / "scene.xml"


def mitsuba_scene(mi, xml: Path, spp: int, seed: int):
    """The exported scene at `max_depth` 3 (direct light plus one bounce)."""
    return mi.load_file(str(xml), spp=spp, seed=seed, max_depth=3)


def render_mitsuba(mi, dr, scene):
    start = time.perf_counter()
    image = mi.render(scene)
    dr.eval(image)
    dr.sync_thread()
    return time.perf_counter() - start, image


def relative_noise(se, mean_image, mask):
    """Mean per-pixel standard error over the mean of the image, on `mask`."""
    return float(se[mask].mean() / mean_image[mask].mean())


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--scene", default="scenes/cornell/scene.toml")
    ap.add_argument("--spp", type=int, default=1024, help="samples per pixel (both renderers)")
    ap.add_argument("--size", type=int, default=256, help="image width and height, pixels")
    ap.add_argument("--threads", type=int, default=os.cpu_count(), help="threads (both)")
    ap.add_argument("--rsm", default="target/release/rsm", help="the rsm binary")
    args = ap.parse_args()

    import drjit as dr
    import mitsuba as mi
    import numpy as np

    variant = "llvm_ad_rgb"
    try:
        mi.set_variant(variant)
    except Exception:  # no LLVM found: the CPU fallback
        variant = "scalar_rgb"
        mi.set_variant(variant)
    dr.set_thread_count(args.threads)

    scene_file = Path(args.scene)
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        # Warm-up (the LLVM variant compiles its kernels on the first render).
        xml = export_scene(args.rsm, scene_file, args.size, work)
        warm = mitsuba_scene(mi, xml, 4, 7)
        compile_s, _ = render_mitsuba(mi, dr, warm)
        a = mitsuba_scene(mi, xml, args.spp, 1_000_003)
        mitsuba_s, image_a = render_mitsuba(mi, dr, a)
        # Seeds far apart: a renderer may seed its image blocks with seed + block index.
        b = mitsuba_scene(mi, xml, args.spp, 2_000_029)
        _, image_b = render_mitsuba(mi, dr, b)

        out = work / "rsm"
        cmd = [
            args.rsm, "reference", str(scene_file), "--spp", str(args.spp),
            "--pixel-filter", "box",
            "--width", str(args.size), "--height", str(args.size),
            "--threads", str(args.threads), "--out", str(out), "--json",
        ]
        start = time.perf_counter()
        subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
        rsm_s = time.perf_counter() - start

        exr = mi.Bitmap(str(out / "reference.exr"))
        layers = dict(exr.split())
        names = sorted(layers)
        t_name = next(k for k in names if k == "T" or k.startswith("T."))
        se_name = next(k for k in names if k.startswith("T_se"))
        t = np.array(layers[t_name]).reshape(-1, 3).mean(axis=1)
        t_se = np.array(layers[se_name]).reshape(-1, 3).mean(axis=1)
        mask = t > 0.0
        ma = np.array(image_a).reshape(-1, 3).mean(axis=1)
        mb = np.array(image_b).reshape(-1, 3).mean(axis=1)
        m_se = np.abs(ma - mb) / math.sqrt(2.0)
        direct = np.array(layers["direct_traced"]).reshape(-1, 3).mean(axis=1)

    report = {
        "scene": str(scene_file),
        "size": args.size,
        "spp": args.spp,
        "threads": args.threads,
        "mitsuba_variant": variant,
        "mitsuba_version": mi.__version__,
        "mitsuba_seconds": round(mitsuba_s, 3),
        "mitsuba_first_render_seconds_4spp": round(compile_s, 3),
        "rsm_reference_seconds": round(rsm_s, 3),
        "ratio_mitsuba_over_rsm": round(mitsuba_s / rsm_s, 3),
        "rsm_T_relative_noise": relative_noise(t_se, t, mask),
        "mitsuba_relative_noise": relative_noise(m_se, ma, mask),
        # The same scene in both: Mitsuba's mean radiance against rsm's traced direct light
        # plus T, both averaged over the pixels' areas (they agree to within the noise).
        "mitsuba_mean_radiance": float(((ma + mb) / 2.0).mean()),
        "rsm_direct_traced_plus_T_mean_radiance": float((direct + t).mean()),
    }
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
