#!/usr/bin/env python3
"""Ground-truth speed: `rsm reference` against Mitsuba 3 on the same scene and machine.

Renders one scene (default: the shipped Cornell box, scenes/cornell/scene.toml) with
Mitsuba 3's `path` integrator at `max_depth` 3 (direct light plus one bounce, no Russian
roulette before depth 5) and with `rsm reference --pixel-filter box`, at the same image
size and samples per pixel, one right after the other, and prints wall and CPU seconds of
each, their ratios and the noise of each. Both average over each pixel's area: Mitsuba's
box filter, and our box pixel filter, where every sample traces its own jittered camera
ray as Mitsuba's do.

What is timed (`rsm reference --only`):

* `rsm T`: `--only T`, the one-bounce indirect light alone (per sample a jittered camera
  ray, a cosine-sampled bounce ray and a shadow ray).
* `rsm T+direct`: `--only T,direct_traced`, what Mitsuba's `max_depth` 3 image holds
  (the direct light of the spot, a delta light, is one shadow ray per sample): the
  like-for-like comparison.
* `rsm all`: `T`, `U` and both direct lights, the default `rsm reference`.

Each figure is wall seconds of the render (Mitsuba: `mi.render` after a warm-up render that
compiles its kernels; rsm: the whole process, loading and writing included) and the CPU
seconds it used (all threads: `time.process_time` around Mitsuba's render, the child's
rusage for rsm). Under load, CPU seconds compare better than wall seconds.

Noise: `rsm reference` writes the per-pixel standard error of `T` (`T_se`, from its two
independent halves); for Mitsuba the script renders a second, independent image (another
seed) and estimates the per-pixel standard error of one image as `|A - B| / sqrt(2)`. The
direct light of a spot adds only the noise of where in the pixel each sample lands (both
renderers jitter it), small beside the bounce's away from edges, so both noises are
essentially those of the one-bounce term: the
script prints their root mean square over the pixels where `T > 0` (W/m^2/sr), and the
speed ratio at equal noise, `(t_mitsuba se_mitsuba^2) / (t_rsm se_T^2)` (a renderer's
time to a given noise scales as its variance per unit time).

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
import resource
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
    """(wall seconds, CPU seconds of this process's threads, image)."""
    start, cpu = time.perf_counter(), time.process_time()
    image = mi.render(scene)
    dr.eval(image)
    dr.sync_thread()
    return time.perf_counter() - start, time.process_time() - cpu, image


def run_rsm(cmd):
    """Runs `cmd`; (wall seconds, CPU seconds of the child)."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu


def rms(values):
    return float((values**2).mean() ** 0.5)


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
        compile_s, _, _ = render_mitsuba(mi, dr, warm)
        a = mitsuba_scene(mi, xml, args.spp, 1_000_003)
        mitsuba_s, mitsuba_cpu, image_a = render_mitsuba(mi, dr, a)

        def rsm(only, out):
            cmd = [
                args.rsm, "reference", str(scene_file), "--spp", str(args.spp),
                "--pixel-filter", "box", "--width", str(args.size), "--height", str(args.size),
                "--threads", str(args.threads), "--out", str(work / out), "--json",
            ]
            return run_rsm(cmd + (["--only", only] if only else []))

        # Right after Mitsuba's timed render, so that both see the same machine.
        rsm_t = rsm("T", "rsm-t")
        rsm_td = rsm("T,direct_traced", "rsm-td")
        rsm_all = rsm(None, "rsm-all")
        # Seeds far apart: a renderer may seed its image blocks with seed + block index.
        b = mitsuba_scene(mi, xml, args.spp, 2_000_029)
        _, _, image_b = render_mitsuba(mi, dr, b)

        exr = mi.Bitmap(str(work / "rsm-all" / "reference.exr"))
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

    se_rsm, se_mitsuba = rms(t_se[mask]), rms(m_se[mask])

    def versus(name, timing):
        wall, cpu = timing
        return {
            f"{name}_seconds": round(wall, 3),
            f"{name}_cpu_seconds": round(cpu, 3),
            f"ratio_mitsuba_over_{name}_wall": round(mitsuba_s / wall, 3),
            f"ratio_mitsuba_over_{name}_cpu": round(mitsuba_cpu / cpu, 3),
            # Time to equal noise: time times variance (the noise of T is that of every
            # rsm run: they compute the same T).
            f"equal_noise_speedup_{name}_cpu": round(
                mitsuba_cpu * se_mitsuba**2 / (cpu * se_rsm**2), 3
            ),
        }

    report = {
        "scene": str(scene_file),
        "size": args.size,
        "spp": args.spp,
        "threads": args.threads,
        "cpu": cpu_name(),
        "mitsuba_variant": variant,
        "mitsuba_version": mi.__version__,
        "mitsuba_seconds": round(mitsuba_s, 3),
        "mitsuba_cpu_seconds": round(mitsuba_cpu, 3),
        "mitsuba_first_render_seconds_4spp": round(compile_s, 3),
        **versus("rsm_T", rsm_t),
        **versus("rsm_T_direct", rsm_td),
        **versus("rsm_all", rsm_all),
        # Root mean square per-pixel standard error over the pixels where T > 0 (W/m^2/sr):
        # rsm's T, and Mitsuba's image (its direct light adds little noise).
        "rsm_T_rms_standard_error": se_rsm,
        "mitsuba_rms_standard_error": se_mitsuba,
        "rsm_T_relative_noise": relative_noise(t_se, t, mask),
        "mitsuba_relative_noise": relative_noise(m_se, ma, mask),
        # The same scene in both: Mitsuba's mean radiance against rsm's traced direct light
        # plus T (they should agree to within the noise and the film's pixel filter).
        "mitsuba_mean_radiance": float(((ma + mb) / 2.0).mean()),
        "rsm_direct_traced_plus_T_mean_radiance": float((direct + t).mean()),
    }
    print(json.dumps(report, indent=2))


def cpu_name():
    """The CPU's model name and family/model numbers, from /proc/cpuinfo (Linux)."""
    try:
        info = Path("/proc/cpuinfo").read_text().splitlines()
    except OSError:
        return "unknown"
    fields = {}
    for line in info:
        key, _, value = line.partition(":")
        fields.setdefault(key.strip(), value.strip())
    return "{} (family {}, model {})".format(
        fields.get("model name", "?"), fields.get("cpu family", "?"), fields.get("model", "?")
    )


if __name__ == "__main__":
    main()
