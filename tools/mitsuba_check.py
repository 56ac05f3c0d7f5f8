#!/usr/bin/env python3
"""Checks rsm's ground truth against Mitsuba 3 on one scene; exit 0 agree, 1 differ, 2 unusable.

    python3 tools/mitsuba_check.py SCENE.toml [--width 64 --height 48] [--spp 256]

Steps (docs/interop.md):

1. `rsm export-scene SCENE --format mitsuba` writes the scene for Mitsuba 3, and
   `rsm reference SCENE --pixel-filter box` renders our T and ray-traced direct light
   averaged over each pixel's area, with per-pixel standard errors (`T_se`,
   `direct_traced_se`, from two independent halves).
2. Mitsuba 3 (`scalar_rgb`: no LLVM needed; `--variant` to change) renders the export at
   `max_depth` 2 (the direct light) and 3 (plus one bounce), each twice with independent
   seeds (four renders): Mitsuba's direct light is the mean of the two depth-2 images and
   its T the mean of the two differences depth 3 minus depth 2 (each difference of two
   independent renders); the per-pixel standard error of each mean is |A - B| / 2, A and B
   the two independent estimates.
3. The images (per pixel the mean of the three channels, whose standard error is bounded
   by the mean of the channels' standard errors: one path lights all three) are compared
   over the whole image and in blocks of `--block` x `--block` pixels: a region's mean
   difference d has the standard error s = sqrt(sum over its pixels of
   (se_rsm^2 + se_mitsuba^2)) / n. Each se^2 is an estimate with one degree of freedom, so
   z = d / s follows Student's t with the Welch-Satterthwaite degrees of freedom
   (sum se^2)^2 / sum se^4 when both renderers compute the same image: many for a region
   of many noisy pixels, one or two where a single edge pixel carries the variance. The
   check fails when a region's |z| exceeds that t distribution's two-sided bound for
   `--alpha` (default 1e-3: the probability that a correct pair of renderers fails)
   divided by the number of regions of both images (Bonferroni).
   With `--zero-check` it also fails where one renderer is exactly zero at every sample
   of a pixel and the other is not (by default this is reported, not judged: a pixel that
   sees a lit surface on a small part of its area may have no sample there by chance).

A region where both renderers are (nearly) noise-free, where the light is smooth over the
pixels, is compared with a floor of `--float-floor` (default 1e-5) relative to its value
added to s: the two renderers' `float32` arithmetic (positions, angles converted through
degrees) differs at that level.

Writes into `--out` (default a temporary directory): `rsm/` (the reference), `mitsuba/`
(the export), `mitsuba.exr` (layers `T`, `T_se`, `direct`, `direct_se`, `max_depth_3`:
Mitsuba's images), `report.json`. Needs `pip install mitsuba numpy` and a release build of
rsm (`cargo build --release`; `--rsm` names another binary).
"""

import argparse
import json
import math
import subprocess
import sys
import tempfile
from pathlib import Path
from statistics import NormalDist


np = None  # numpy, imported in main()

# The four renders' sampler seeds, far apart (a renderer may derive the seeds of its image
# blocks by adding the block's index to the seed).
SEEDS = (1_000_003, 2_000_029, 3_000_017, 4_000_037)


def layers_of(mi, path):
    """The RGB layers of an EXR file as float64 arrays of shape (h, w, 3), by layer name."""
    out = {}
    bitmap = mi.Bitmap(str(path))
    for name, layer in bitmap.split():
        a = np.array(layer, dtype=np.float64)
        if a.ndim == 3 and a.shape[2] == 3:
            out[name] = a
    return out


def render(mi, xml, depth, spp, seed):
    scene = mi.load_file(str(xml), max_depth=depth, spp=spp, seed=seed)
    return np.array(mi.render(scene), dtype=np.float64)


def betainc(a, b, x):
    """The regularized incomplete beta function I_x(a, b) (continued fraction, Lentz)."""
    if x <= 0.0:
        return 0.0
    if x >= 1.0:
        return 1.0
    if x > (a + 1.0) / (a + b + 2.0):
        return 1.0 - betainc(b, a, 1.0 - x)
    front = math.exp(
        math.lgamma(a + b) - math.lgamma(a) - math.lgamma(b) + a * math.log(x) + b * math.log1p(-x)
    ) / a
    tiny = 1e-300
    f, c, d = 1.0, 1.0, 0.0
    for i in range(400):
        m = i // 2
        if i == 0:
            num = 1.0
        elif i % 2 == 0:
            num = (m * (b - m) * x) / ((a + 2 * m - 1) * (a + 2 * m))
        else:
            num = -((a + m) * (a + b + m) * x) / ((a + 2 * m) * (a + 2 * m + 1))
        d = 1.0 + num * d
        d = 1.0 / (d if abs(d) > tiny else tiny)
        c = 1.0 + num / c
        c = c if abs(c) > tiny else tiny
        f *= c * d
        if abs(1.0 - c * d) < 1e-15:
            break
    return front * (f - 1.0)


def t_tail(t, nu):
    """P(T > t) for Student's t with nu degrees of freedom (t >= 0)."""
    return 0.5 * betainc(nu / 2.0, 0.5, nu / (nu + t * t))


def t_bound(p, nu):
    """The t with P(|T| > t) = p for nu degrees of freedom (bisection)."""
    if nu > 1e6:
        return NormalDist().inv_cdf(1.0 - p / 2.0)
    lo, hi = 0.0, 1.0
    while t_tail(hi, nu) > p / 2.0:
        hi *= 2.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if t_tail(mid, nu) > p / 2.0:
            lo = mid
        else:
            hi = mid
    return hi


def test_region(d, var_a, var_b, value, floor):
    """The mean difference over a region, its standard error and Welch-Satterthwaite
    degrees of freedom: each pixel's (and channel's) variance of each renderer has one."""
    n = d.size
    mean = d.sum() / n
    fl = (floor * abs(value.sum() / n) * n) ** 2
    terms = np.concatenate([var_a.ravel(), var_b.ravel()])
    total = terms.sum() + fl
    se = math.sqrt(total) / n
    sq = float((terms**2).sum())
    nu = total * total / sq if sq > 0 else math.inf
    if se == 0.0:
        z = 0.0 if mean == 0.0 else math.inf
    else:
        z = mean / se
    return z, float(mean), se, nu


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("scene", help="the scene file (TOML)")
    ap.add_argument("--width", type=int, help="image width (overrides the scene's)")
    ap.add_argument("--height", type=int, help="image height (overrides the scene's)")
    ap.add_argument("--spp", type=int, default=256, help="rsm's samples per pixel")
    ap.add_argument(
        "--mitsuba-spp", type=int, help="Mitsuba's samples per pixel per render (default: --spp)"
    )
    ap.add_argument("--block", type=int, default=8, help="block side, pixels")
    ap.add_argument("--alpha", type=float, default=1e-3, help="false-failure probability")
    ap.add_argument("--float-floor", type=float, default=1e-5, help="relative floor of s")
    ap.add_argument("--zero-check", action="store_true",
                    help="fail where one renderer is exactly zero and the other is not")
    ap.add_argument("--variant", default="scalar_rgb", help="Mitsuba variant")
    ap.add_argument("--pixel-filter", default="box", choices=["box", "center"],
                    help="rsm's pixel filter (center: a power check, expected to fail at edges)")
    ap.add_argument("--rsm", default="target/release/rsm", help="the rsm binary")
    ap.add_argument("--threads", type=int, help="threads of both renderers")
    ap.add_argument("--out", help="output directory (default: a temporary one)")
    args = ap.parse_args()

    global np
    try:
        import mitsuba as mi
        import numpy
    except ImportError as e:
        print(f"mitsuba_check: {e}; install with `pip install mitsuba numpy`", file=sys.stderr)
        return 2
    np = numpy
    try:
        mi.set_variant(args.variant)
    except Exception as e:  # an unknown variant, or no LLVM for llvm_*
        print(f"mitsuba_check: Mitsuba variant {args.variant}: {e}", file=sys.stderr)
        return 2
    if args.threads:
        import drjit as dr

        dr.set_thread_count(args.threads)
    m_spp = args.mitsuba_spp or args.spp

    with tempfile.TemporaryDirectory() as tmp:
        out = Path(args.out) if args.out else Path(tmp)
        out.mkdir(parents=True, exist_ok=True)
        size = []
        if args.width:
            size += ["--width", str(args.width)]
        if args.height:
            size += ["--height", str(args.height)]
        threads = ["--threads", str(args.threads)] if args.threads else []
        export = [args.rsm, "export-scene", args.scene, "--format", "mitsuba",
                  "--out", str(out / "mitsuba"), "--json=" + str(out / "export.json")]
        reference = [args.rsm, "reference", args.scene, "--pixel-filter", args.pixel_filter,
                     "--spp", str(args.spp), "--out", str(out / "rsm"),
                     "--json=" + str(out / "reference.json")]
        for cmd in (export + size, reference + size + threads):
            r = subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
            if r.returncode != 0:
                print(f"mitsuba_check: {' '.join(cmd)}: {r.stderr.strip()}", file=sys.stderr)
                return 2
        ours = layers_of(mi, out / "rsm" / "reference.exr")
        if "direct_traced_se" not in ours:  # the centre filter: exact, no noise
            ours["direct_traced_se"] = np.zeros_like(ours["direct_traced"])
        xml = out / "mitsuba" / "scene.xml"
        d2 = [render(mi, xml, 2, m_spp, s) for s in (SEEDS[0], SEEDS[2])]
        d3 = [render(mi, xml, 3, m_spp, s) for s in (SEEDS[1], SEEDS[3])]
        t_m = [d3[k] - d2[k] for k in range(2)]
        images = {
            "T": ((t_m[0] + t_m[1]) / 2, np.abs(t_m[0] - t_m[1]) / 2),
            "direct": ((d2[0] + d2[1]) / 2, np.abs(d2[0] - d2[1]) / 2),
        }
        planes = {"T": images["T"][0], "T_se": images["T"][1],
                  "direct": images["direct"][0], "direct_se": images["direct"][1],
                  "max_depth_3": (d3[0] + d3[1]) / 2}
        stack = np.concatenate([planes[k] for k in planes], axis=2).astype(np.float32)
        names = [f"{k}.{c}" for k in planes for c in "RGB"]
        mi.Bitmap(stack, mi.Bitmap.PixelFormat.MultiChannel, names).write(str(out / "mitsuba.exr"))

        pairs = {
            "T": (ours["T"], ours["T_se"], images["T"], [d2[0], d2[1], d3[0], d3[1]]),
            "direct": (ours["direct_traced"], ours["direct_traced_se"], images["direct"],
                       [d2[0], d2[1]]),
        }
        tests = {}
        for name, (o, o_se, (m, m_se), _) in pairs.items():
            # Per pixel, the mean of the three channels; its standard error is bounded by
            # the mean of the channels' (they are correlated: one path lights all three).
            d = (o - m).mean(axis=2)
            value = ((o + m) / 2).mean(axis=2)
            o_se, m_se = o_se.mean(axis=2), m_se.mean(axis=2)
            h, w = d.shape
            regions = [((slice(None), slice(None)), "whole image")]
            for j in range(0, h, args.block):
                for i in range(0, w, args.block):
                    sl = (slice(j, j + args.block), slice(i, i + args.block))
                    regions.append((sl, (i, j)))
            tests[name] = [
                test_region(d[sl], o_se[sl] ** 2, m_se[sl] ** 2, value[sl], args.float_floor)
                + (where,)
                for sl, where in regions
            ]
        count = sum(len(t) for t in tests.values())
        p = args.alpha / count
        report = {"scene": args.scene, "spp": args.spp, "mitsuba_spp": m_spp,
                  "mitsuba_variant": args.variant, "mitsuba_version": mi.__version__,
                  "block": args.block, "alpha": args.alpha, "tests": count,
                  "bound_z_normal": NormalDist().inv_cdf(1 - p / 2), "images": {}}
        ok = True
        for name, (o, _, (m, _), renders) in pairs.items():
            rows = []
            for z, mean_d, se_d, nu, where in tests[name]:
                bound = t_bound(p, nu)
                rows.append({"region": where, "difference": mean_d, "standard_error": se_d,
                             "dof": nu, "z": z, "bound": bound, "passed": bool(abs(z) <= bound)})
            worst = max(rows, key=lambda r: abs(r["z"]) / r["bound"])
            zs = [r["z"] for r in rows[1:]]
            # Exactly zero at every sample: ours where the mean is 0 (radiance is never
            # negative), Mitsuba's where every render is 0.
            ours_zero = np.all(o == 0, axis=2)
            m_zero = np.all(np.stack([np.all(r == 0, axis=2) for r in renders]), axis=0)
            mismatch = int(np.count_nonzero(ours_zero != m_zero))
            passed = all(r["passed"] for r in rows)
            if args.zero_check and mismatch:
                passed = False
            entry = {
                "mean_rsm": float(o.mean()), "mean_mitsuba": float(m.mean()),
                "whole_image": rows[0], "blocks": len(zs), "worst": worst,
                "failed_blocks": [r for r in rows[1:] if not r["passed"]],
                "mean_z_squared": sum(z * z for z in zs) / max(len(zs), 1),
                "zero_pixels_rsm": int(ours_zero.sum()), "zero_pixels_mitsuba": int(m_zero.sum()),
                "zero_mismatches": mismatch, "passed": bool(passed),
            }
            ok &= passed
            report["images"][name] = entry
            print(f"{name:7s} mean rsm {o.mean():.6e}  Mitsuba {m.mean():.6e}  "
                  f"whole z {rows[0]['z']:+.2f} (bound {rows[0]['bound']:.2f})  "
                  f"worst z {worst['z']:+.2f} at {worst['region']} (bound {worst['bound']:.2f}, "
                  f"dof {worst['dof']:.1f})  mean z^2 {entry['mean_z_squared']:.2f}  "
                  f"zero pixels {entry['zero_pixels_rsm']}/{entry['zero_pixels_mitsuba']} "
                  f"(mismatches {mismatch})  {'pass' if passed else 'FAIL'}")
        report["passed"] = bool(ok)
        (out / "report.json").write_text(json.dumps(report, indent=2) + "\n")
        if args.out:
            print(f"files in {out}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
