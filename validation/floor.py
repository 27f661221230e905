"""The validator's floor: its errors on exact synthetic images of random lines.

The images come from the independent numpy ray tracer
(:func:`raycga.validation.reference.render_reference` of a
:class:`~raycga.cameras.TracedRig`: camera and mirror traced without the
unified model), with ``--spp`` x ``--spp`` jittered samples per pixel, of
seeded random lines (:func:`raycga.validation.study.random_lines`: bands 0.2
to 3 px wide in every direction, along pixel rows and columns included; long
and short arcs), for the para-catadioptric rig (circles) and the
hyper-catadioptric rig (conics), at ``--resolution``; and validated by
raycga's validator (the forward-model locator).  The only error left in such
an image is the renderer's sampling noise, which the fit's standard errors
measure, so every error should be within the floor plus a few standard errors.

Report (``--out``, default ``validation/floor.md``): per rig and seed, per
line, the band width, the arc, the errors and their standard errors and how
the verdict was reached; and per rig the largest errors over the judged lines.

Checks (exit status 1 if one fails): no line fails, and every judged centre,
radius and conic shape is within ``FLOOR_CR`` px plus 3 of its standard
errors, every mean signed distance within ``FLOOR_SD`` px plus 3 standard
errors.

    python validation/floor.py [--resolution N] [--spp N] [--seeds K] [--lines K]
                               [--out validation/floor.md]
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

import _common as C                       # imports raycga first
from raycga.errors import EXIT_FAILED, EXIT_OK
from raycga.validation.study import floor_sweep

FLOOR_CR = 0.003
FLOOR_SD = 0.001


def rows_of(rig, seed, res):
    out = []
    for r in res:
        c = r.circle if rig == "para" else None
        out.append(dict(rig=rig, seed=seed, line=r.index, status=r.status,
                        width=2 * r.band_halfwidth_px, arc=r.arc_deg,
                        msd=r.mean_signed_distance, msd_se=r.mean_signed_se,
                        dc=c.centre_error if c else np.nan, se_c=c.centre_se if c else np.nan,
                        dr=c.radius_error if c else np.nan, se_r=c.radius_se if c else np.nan,
                        cr_judged=bool(c.centre_radius_judged) if c else False,
                        shape=r.shape_error if not c else np.nan,
                        shape_se=r.conic.shape_se if not c else np.nan,
                        shape_judged=bool(r.conic.shape_judged) if not c else False,
                        verdict=r.verdict, reason=r.reason))
    return out


def check(rows):
    fails = []
    for w in rows:
        tag = f"{w['rig']} seed {w['seed']} line {w['line']}"
        if w["status"] == "fail":
            fails.append(f"{tag}: failed ({w['reason']})")
        if w["status"] != "pass":
            continue
        if not abs(w["msd"]) <= FLOOR_SD + 3 * w["msd_se"]:
            fails.append(f"{tag}: mean signed {w['msd']:+.4f} > {FLOOR_SD} + 3 se")
        if w["cr_judged"]:
            for k, s in (("dc", "se_c"), ("dr", "se_r")):
                if not abs(w[k]) <= FLOOR_CR + 3 * w[s]:
                    fails.append(f"{tag}: {k} {w[k]:+.4f} > {FLOOR_CR} + 3 se")
        if w["shape_judged"] and not w["shape"] <= FLOOR_CR + 3 * w["shape_se"]:
            fails.append(f"{tag}: shape {w['shape']:.4f} > {FLOOR_CR} + 3 se")
    return fails


def report(rows, cmd, args, fails, seconds):
    out = ["# The validator's floor: exact synthetic images of random lines", "",
           "Reproduce (from the repository's root):", "", "```sh", cmd, "```", "",
           __doc__.split("\n\n")[1].replace("\n", " "), "", "## Machine", ""]
    out += C.machine_facts([f"{seconds:.0f} s in all"])
    out += ["", "## Results", "",
            f"{args.resolution}², {args.spp} × {args.spp} jittered samples per pixel, "
            f"{args.lines} lines per image. Errors in pixels; *se* the fit's standard errors; "
            "*judged*: `tol` within the tolerance-dominated bound, `se` within a bound the "
            "standard error dominates, `unjudged` where the standard error exceeds the "
            "tolerance (default validator tolerances: centre, radius and shape 0.05 px, mean "
            "signed distance 0.015 px, each plus 4 standard errors).", "",
            "| rig | seed | line | status | band px | arc ° | mean_sd | se | \\|dc\\| | se_c | dr "
            "| se_r | shape | se | judged |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for w in rows:
        out.append(f"| {w['rig']} | {w['seed']} | {w['line']} | {w['status']} "
                   f"| {C.fmt(w['width'], '.2f')} | {C.fmt(w['arc'], '.0f')} "
                   f"| {C.fmt(w['msd'], '+.4f')} | {C.fmt(w['msd_se'])} | {C.fmt(w['dc'])} "
                   f"| {C.fmt(w['se_c'])} | {C.fmt(w['dr'], '+.4f')} | {C.fmt(w['se_r'])} "
                   f"| {C.fmt(w['shape'])} | {C.fmt(w['shape_se'])} "
                   f"| {w['verdict'] or w['reason']} |")
    out += ["", "## Summary", ""]
    for rig in dict.fromkeys(w["rig"] for w in rows):
        rs = [w for w in rows if w["rig"] == rig and w["status"] == "pass"]
        cr = [w for w in rs if w["cr_judged"]]
        sh = [w for w in rs if w["shape_judged"]]
        line = (f"- {rig}: {len(rs)} lines passed of {sum(w['rig'] == rig for w in rows)}; "
                f"largest |mean_sd| {max(abs(w['msd']) for w in rs):.4f} px")
        if cr:
            line += (f"; centre and radius judged on {len(cr)}: largest |dc| "
                     f"{max(w['dc'] for w in cr):.4f}, |dr| {max(abs(w['dr']) for w in cr):.4f} px "
                     f"(largest se {max(max(w['se_c'], w['se_r']) for w in cr):.4f})")
        if sh:
            line += (f"; shape judged on {len(sh)}: largest {max(w['shape'] for w in sh):.4f} px "
                     f"(largest se {max(w['shape_se'] for w in sh):.4f})")
        out.append(line)
    out += ["", "## Verdict", ""]
    if fails:
        out += [f"**FAILED**: {len(fails)} checks:", ""] + [f"- {f}" for f in fails]
    else:
        out.append(f"No line fails; every judged quantity is within the floor ({FLOOR_CR} px for "
                   f"centre, radius and shape, {FLOOR_SD} px for the mean signed distance) plus "
                   "three of its standard errors.")
    return "\n".join(out).rstrip() + "\n"


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--resolution", type=int, default=1024, help="image side (default 1024)")
    p.add_argument("--spp", type=int, default=16, help="samples per pixel per axis (default 16)")
    p.add_argument("--seeds", type=int, default=2, help="images per rig (default 2)")
    p.add_argument("--lines", type=int, default=6, help="lines per image (default 6)")
    p.add_argument("--out", type=Path, default=C.ROOT / "validation" / "floor.md")
    args = p.parse_args(argv)
    if min(args.resolution, args.spp, args.seeds, args.lines) < 1:
        print("floor: --resolution, --spp, --seeds and --lines must be positive", file=sys.stderr)
        return 2
    opts = [(f, v) for f, v, d in (("--resolution", args.resolution, 1024),
                                   ("--spp", args.spp, 16), ("--seeds", args.seeds, 2),
                                   ("--lines", args.lines, 6)) if v != d]
    cmd = C.command("floor.py", opts + [("--out", C.rel(args.out))])
    t0 = time.time()
    rows = []
    for rig in ("para", "hyper"):
        for seed in range(args.seeds):
            print(f"floor: {rig} seed {seed}", file=sys.stderr)
            res = floor_sweep(rig, args.resolution, args.lines, spp=args.spp, seed=seed)[3]
            rows += rows_of(rig, seed, res)
    fails = check(rows)
    C.finish(report(rows, cmd, args, fails, time.time() - t0), args.out)
    return EXIT_FAILED if fails else EXIT_OK


if __name__ == "__main__":
    sys.exit(main())
