"""The line images of every central rig at three scene scales, against their
analytic images.

For the para-catadioptric, hyper-catadioptric and ellipsoidal rigs of the
exact path (``scenes/lines_exact.xml``, ``hyper_lines_exact.xml``,
``ellipsoid_lines_exact.xml``, the ``catadioptric`` sensor) at scene scale
0.01, 1 and 100, and the shape twins of the first two (``lines_shape.xml``,
``hyper_lines_shape.xml``: the mirror as a shape under Mitsuba's ``path``
integrator) at scale 1, the rendered straight lines are found in the picture
and held to their analytic images (eq. 16's circles for the parabolic rigs,
the unified camera model's conics for the others) by raycga's validator.

The renders ``make demo`` makes are not made again: their validation records
are read from ``RENDERS/summary.json`` (``--renders``, default ``renders/``).
Runs missing there (the ellipsoidal rig at scales 0.01 and 100) are rendered
and validated here, with the settings and tolerances the demo uses for the
same scene, and written beside the demo's, as the demo writes its own:
``RENDERS/<run>.exr``, ``.png``, ``.omnidir.json`` and ``.json``
(``omnidir_opencv.py`` then checks their camera files too).

Report (``--out``, default ``validation/line_images.md``): per rig and scale
the lines judged, the largest |mean signed distance|, the largest centre and
radius errors (circles) or conic shape errors (conics), the verdict; and, per
rig of the exact path, the spread of the largest |mean signed distance| over
the three scales.

Checks (exit status 1 if one fails): every line within the tolerances of its
run, and the exact path's spread over the scales at most ``SCALE_SPREAD_PX``.
Exit status 2 on bad input (a malformed summary, a scene that is not a rig).

    python validation/line_images.py [--renders renders] [--out validation/line_images.md]
                                     [--spp N] [--resolution WxH]
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import _common as C                       # imports raycga first
from raycga.apps.demo import EXACT_TOL, SHAPE_TOL
from raycga.errors import EXIT_BAD_INPUT, EXIT_FAILED, EXIT_OK, RaycgaError
from raycga.rendering import render as R
from raycga.rendering import scene as S
from raycga.validation.run import validate_scene

#: (rig, path, scene file, run-name prefix, scales): the rigs of the study.
RIGS = [
    ("para-catadioptric", "exact", "lines_exact.xml", "lines_exact", (0.01, 1.0, 100.0)),
    ("para-catadioptric", "shape", "lines_shape.xml", "lines_shape", (1.0,)),
    ("hyper-catadioptric", "exact", "hyper_lines_exact.xml", "hyper_exact", (0.01, 1.0, 100.0)),
    ("hyper-catadioptric", "shape", "hyper_lines_shape.xml", "hyper_shape", (1.0,)),
    ("ellipsoidal", "exact", "ellipsoid_lines_exact.xml", "ellipsoid_exact", (0.01, 1.0, 100.0)),
]

#: What the path is, for the tables.
PATHS = {"exact": "`catadioptric` sensor", "shape": "mirror shape, `path`"}

#: The exact path does not change with scale: the largest |mean signed
#: distance| of a rig may differ between its scales by at most this (px), a
#: fifth of the exact path's tolerance on the mean signed distance.
SCALE_SPREAD_PX = 0.2 * EXACT_TOL["mean_signed_px"]

#: Render settings of runs not in the demo's summary, when the summary has no
#: run of the same scene to copy them from (the demo's defaults).
DEFAULT_SETTINGS = {"spp": 256, "resolution": [1024, 1024], "variant": R.DEFAULT_VARIANT}


def run_name(prefix: str, scale: float) -> str:
    return f"{prefix}_l{scale:g}"


def find_record(summary, fname: str, scale: float):
    """The demo's record of ``fname`` at ``scale`` (or ``None``)."""
    for rec in summary or ():
        if (Path(rec.get("scene", "")).name == fname
                and C.same_scale(rec.get("params", {}).get("scale", 1), scale)
                and not rec.get("options")):
            return rec
    return None


def settings_for(summary, fname: str, path: str, args) -> dict:
    """Render settings and tolerances of a run this study makes itself: those
    of the demo's runs of the same scene (else the demo's defaults and its
    tolerances for the path), less what the command line overrides."""
    same = [r for r in summary or () if Path(r.get("scene", "")).name == fname]
    base = same[0] if same else {}
    out = {k: base.get(k, v) for k, v in DEFAULT_SETTINGS.items()}
    out["tolerances"] = dict(base.get("tolerances")
                             or (EXACT_TOL if path == "exact" else SHAPE_TOL))
    if args.spp is not None:
        out["spp"] = args.spp
    if args.resolution is not None:
        out["resolution"] = list(args.resolution)
    return out


def render_run(name: str, fname: str, scale: float, st: dict, renders: Path) -> tuple:
    """Render and validate one run (``validate_scene``), write its files as the
    demo does; returns its record (the demo's record format) and its table."""
    scene = C.SCENES / fname
    params = {"scale": int(scale) if float(scale).is_integer() else scale}   # as the demo writes it
    res = tuple(st["resolution"])
    print(f"\n== {name}: {fname} {params} at {res[0]}x{res[1]}, {st['spp']} spp, "
          f"{st['variant']} (not in the demo's summary: rendered here)", file=sys.stderr)
    t0 = time.time()
    run = validate_scene(scene, spp=st["spp"], resolution=res, variant=st["variant"],
                         params=params, tolerances=st["tolerances"],
                         save=renders / f"{name}.exr")
    print(run.table(title=name), file=sys.stderr)
    rec = run.to_dict(run=name, scene=str(scene), params=params, spp=st["spp"],
                      resolution=list(res), variant=st["variant"], options={},
                      seconds=round(time.time() - t0, 2))
    C.write_text(renders / f"{name}.json", json.dumps(rec, indent=2))
    return rec, run.table(title=name)


def world_ell(fname: str, scale: float, variant: str) -> float:
    """The mirror's semi-latus rectum in world units (the scene's camera model)."""
    R.set_variant(variant)
    cam = S.camera(R.load_scene(C.scene_file(C.SCENES / fname), (8, 8), scale=scale))
    return cam.ell / cam.local_scale


def stats(rec: dict) -> dict:
    """The numbers of one run's record."""
    lines = rec["lines"]
    judged = [ln for ln in lines if ln["status"] in ("pass", "fail")]
    skipped = [ln for ln in lines if ln["status"] == "skipped"]

    def mx(key, cond):
        vals = [abs(ln[key]) for ln in judged if cond(ln) and ln.get(key) is not None]
        return (max(vals), len(vals)) if vals else (None, 0)

    msd = [ln["mean_signed_distance"] for ln in judged
           if ln.get("mean_signed_distance") is not None]
    circ = lambda ln: ln.get("centre_radius_judged")          # noqa: E731
    con = lambda ln: ln.get("shape_judged")                   # noqa: E731
    reasons = sorted({(ln.get("reason") or "").split(";")[0] for ln in skipped})
    return {
        "n": len(lines), "judged": len(judged), "failed": sum(ln["status"] == "fail" for ln in lines),
        "skipped": len(skipped), "skip_reasons": [r for r in reasons if r],
        "max_msd": max(map(abs, msd)) if msd else None,
        "mean_msd": sum(msd) / len(msd) if msd else None,
        "max_dc": mx("centre_error", circ), "max_dr": mx("radius_error", circ),
        "max_shape": mx("shape_error", con),
        "per_line": {ln["index"]: ln.get("mean_signed_distance") for ln in judged},
        "passed": bool(rec.get("passed")),
        "model": judged[0]["model"] if judged else "",
    }


def tol_text(t: dict, model: str) -> str:
    if model == "para":
        return f"{t['centre_px']:g}, {t['radius_px']:g}; {t['mean_signed_px']:g}"
    return f"{t['mean_signed_px']:g}; {t['shape_px']:g}"


def report(rows, args, cmd, failures, n_checks) -> str:
    out = [f"# Line images of the central rigs at scene scales 0.01, 1 and 100", "",
           "Reproduce (from the repository's root, after `make demo`):", "", "```sh", cmd, "```",
           "",
           "Straight lines (emissive cylinders) rendered by raycga through every central rig, "
           "found in the picture and held to their analytic images by raycga's validator: the "
           "circle of eq. (16) for the parabolic rig, the conic of the unified camera model for "
           "the hyperbolic and ellipsoidal rigs. The exact path (the `catadioptric` sensor) at "
           "scene scales 0.01, 1 and 100 (the whole scene, mirror and lines, scaled; ℓ below is "
           "the mirror's semi-latus rectum in world units); the shape twins (the mirror as a "
           "`paraboloid` or `hyperboloid` shape, seen by Mitsuba's own camera under its `path` "
           "integrator) at scale 1. All errors in pixels. `mean_sd`: the mean signed distance "
           "of a line's detected curve from its analytic image, judged on every line; `|dc|`, "
           "`|dr|` (circles) and `shape` (conics: the largest distance between the fitted and "
           "the analytic conic over the arc) where the fit's standard errors determine them "
           "(the count in brackets); each within its tolerance plus four standard errors.",
           "", "## Machine", ""]
    out += C.machine_facts([f"renders: `{C.rel(args.renders)}` (runs marked *demo* are the "
                            "demo's records in `summary.json`, not rendered again; runs marked "
                            "*here* were rendered and validated by this study)"])
    out += ["", "## Runs", "",
            "| rig | path | scene | scale | ℓ | run | source | resolution, spp | lines judged "
            "| max \\|mean_sd\\| | mean of mean_sd | max \\|dc\\| | max \\|dr\\| | max shape "
            "| tolerances | verdict |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        s, rec = r["stats"], r["record"]
        if s is None:
            out.append(f"| {r['rig']} | {PATHS[r['path']]} | `{r['fname']}` | {r['scale']:g} | – "
                       f"| `{r['name']}` | – | – | – | – | – | – | – | – | – | **missing** |")
            continue
        judged = f"{s['judged']} / {s['n']}"
        if s["skipped"]:
            judged += f" ({s['skipped']} skipped: {'; '.join(s['skip_reasons'])})"

        def cnt(v):
            return C.fmt(v[0]) + (f" ({v[1]})" if v[0] is not None else "")
        circle = s["model"] == "para"
        tol = tol_text(rec["tolerances"], s["model"])
        verdict = "pass" if s["passed"] else "**FAIL**"
        out.append(
            f"| {r['rig']} | {PATHS[r['path']]} | `{r['fname']}` | {r['scale']:g} "
            f"| {r['ell']:.6g} | `{r['name']}` | {r['source']} "
            f"| {rec['resolution'][0]}×{rec['resolution'][1]}, {rec['spp']} | {judged} "
            f"| {C.fmt(s['max_msd'])} | {C.fmt(s['mean_msd'], '+.4f')} "
            f"| {cnt(s['max_dc']) if circle else '–'} | {cnt(s['max_dr']) if circle else '–'} "
            f"| {'–' if circle else cnt(s['max_shape'])} | {tol} | {verdict} |")
    out += ["", "Tolerances: centre and radius, mean_sd (circles); mean_sd, shape (conics)."]

    out += ["", "## Scale: the exact path", "",
            f"Per rig, the largest |mean_sd| at each scale and its spread (largest less "
            f"smallest) over the scales, checked against {SCALE_SPREAD_PX:g} px (a fifth of the "
            f"exact path's tolerance on mean_sd); and, line by line, the largest change of a "
            f"line's own mean_sd between the scales.", "",
            "| rig | max \\|mean_sd\\| at 0.01 / 1 / 100 | spread | largest change of one line's "
            "mean_sd | scale invariance |", "|---|---|---|---|---|"]
    statements, tables = [], []
    for rig, path, fname, prefix, scales in RIGS:
        if path != "exact":
            continue
        rs = [r for r in rows if r["fname"] == fname]
        if any(r["stats"] is None or r["stats"]["max_msd"] is None for r in rs):
            out.append(f"| {rig} | – | – | – | not measured (a run is missing) |")
            continue
        m = [r["stats"]["max_msd"] for r in rs]
        spread = max(m) - min(m)
        common = set.intersection(*(set(r["stats"]["per_line"]) for r in rs))
        per = {i: [r["stats"]["per_line"][i] for r in rs] for i in sorted(common)}
        dl = max((max(v) - min(v) for v in per.values()), default=None)
        ok = spread <= SCALE_SPREAD_PX
        out.append(f"| {rig} | {' / '.join(C.fmt(x) for x in m)} | {spread:.5f} | "
                   f"{C.fmt(dl, '.5f')} ({len(per)} lines) | {'yes' if ok else '**NO**'} |")
        statements.append(
            f"- {rig}: the exact path's largest |mean_sd| is {C.fmt(min(m))}–{C.fmt(max(m))} px "
            f"over scales 0.01 to 100 (spread {spread:.5f} px"
            + (f" ≤ {SCALE_SPREAD_PX:g} px): it does not change with scale."
               if ok else f" > {SCALE_SPREAD_PX:g} px): it CHANGES with scale."))
        tables += [f"`{fname}`:", "", "| line | " + " | ".join(f"scale {s:g}" for s in scales)
                   + " |", "|---|" + "---|" * len(scales)]
        tables += [f"| {i} | " + " | ".join(C.fmt(x, "+.4f") for x in v) + " |"
                   for i, v in per.items()]
        tables.append("")
    out += [""] + statements + ["", "mean_sd of each judged line at each scale (px):", ""] + tables

    shape_rows = [(r, [q for q in rows if q["rig"] == r["rig"] and q["path"] == "exact"
                       and C.same_scale(q["scale"], r["scale"])]) for r in rows
                  if r["path"] == "shape"]
    if shape_rows:
        out += ["## The shape path at scale 1", "",
                "Mitsuba spawns the ray that leaves the mirror shape from a point offset along "
                "the normal, which tilts every viewing ray; the exact path has no such offset. "
                "The mean of the lines' mean_sd (signed) shows it:", ""]
        for r, ex in shape_rows:
            if r["stats"] is None or not ex or ex[0]["stats"] is None:
                continue
            out.append(f"- {r['rig']}: shape path {C.fmt(r['stats']['mean_msd'], '+.4f')} px "
                       f"(max |mean_sd| {C.fmt(r['stats']['max_msd'])}), exact path "
                       f"{C.fmt(ex[0]['stats']['mean_msd'], '+.4f')} px (max "
                       f"{C.fmt(ex[0]['stats']['max_msd'])}).")
        out.append("")

    own = [r for r in rows if r["source"] == "here" and r["table"]]
    if own:
        out += ["## The runs rendered here, line by line", ""]
        for r in own:
            out += ["```", r["table"], "```", ""]

    out += ["## Verdict", ""]
    if failures:
        out += [f"**FAILED**: {len(failures)} of {n_checks} checks:", ""]
        out += [f"- {f}" for f in failures]
    else:
        out += [f"All {n_checks} checks pass: every line of every run within its run's "
                f"tolerances, and the exact path's spread over the scales at most "
                f"{SCALE_SPREAD_PX:g} px for every rig."]
    return "\n".join(out).rstrip() + "\n"


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--renders", type=Path, default=C.ROOT / "renders",
                   help="the demo's output folder (summary.json); runs made here are written "
                        "there too (default: renders/)")
    p.add_argument("--out", type=Path, default=C.ROOT / "validation" / "line_images.md",
                   help="the report (default: validation/line_images.md)")
    p.add_argument("--spp", type=int, help="samples per pixel of the runs made here "
                                           "(default: the demo's for the same scene)")
    p.add_argument("--resolution", type=R.parse_resolution, metavar="WxH",
                   help="resolution of the runs made here (default: the demo's)")
    args = p.parse_args(argv)
    opts = [("--renders", C.rel(args.renders)), ("--out", C.rel(args.out))]
    if args.spp is not None:
        opts.append(("--spp", args.spp))
    if args.resolution is not None:
        opts.append(("--resolution", f"{args.resolution[0]}x{args.resolution[1]}"))
    cmd = C.command("line_images.py", opts)

    try:
        summary = C.load_summary(args.renders)
        if summary is None:
            print(f"line_images: no {C.rel(args.renders / 'summary.json')}: every run is "
                  "rendered here (run `make demo` first to reuse its renders)", file=sys.stderr)
        args.renders.mkdir(parents=True, exist_ok=True)
        rows = []
        for rig, path, fname, prefix, scales in RIGS:
            for scale in scales:
                rec = find_record(summary, fname, scale)
                row = {"rig": rig, "path": path, "fname": fname, "scale": scale, "table": ""}
                if rec is not None:
                    row.update(name=rec.get("run", run_name(prefix, scale)), source="demo")
                else:
                    name = run_name(prefix, scale)
                    st = settings_for(summary, fname, path, args)
                    rec, row["table"] = render_run(name, fname, scale, st, args.renders)
                    row.update(name=name, source="here")
                row["record"], row["stats"] = rec, stats(rec)
                row["ell"] = world_ell(fname, scale, rec.get("variant", R.DEFAULT_VARIANT))
                rows.append(row)
    except (RaycgaError, ValueError, KeyError, json.JSONDecodeError) as e:
        print(f"line_images: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT

    failures, n_checks = [], 0
    for r in rows:
        n_checks += 1
        s = r["stats"]
        if not s["passed"]:
            bad = [ln for ln in r["record"]["lines"] if ln["status"] == "fail"]
            failures.append(f"`{r['name']}`: " + ("; ".join(f"line {ln['index']}: {ln['reason']}"
                                                            for ln in bad)
                                                  or "no line judged"))
    for rig, path, fname, prefix, scales in RIGS:
        if path != "exact":
            continue
        n_checks += 1
        m = [r["stats"]["max_msd"] for r in rows if r["fname"] == fname]
        if any(x is None for x in m):
            failures.append(f"{rig}: scale invariance not measured (no judged line in a run)")
        elif max(m) - min(m) > SCALE_SPREAD_PX:
            failures.append(f"{rig}: max |mean_sd| spread {max(m) - min(m):.5f} px over the "
                            f"scales > {SCALE_SPREAD_PX:g} px")
    C.finish(report(rows, args, cmd, failures, n_checks), args.out)
    return EXIT_FAILED if failures else EXIT_OK


if __name__ == "__main__":
    sys.exit(main())
