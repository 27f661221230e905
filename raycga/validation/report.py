"""The validator's reports: a fixed-width table and a JSON-ready dict per run."""
from __future__ import annotations

import json
import math
from dataclasses import asdict

import numpy as np

from .records import CircleFit, LineResult, Tolerances  # noqa: F401  (CircleFit, LineResult: doctests)

__all__ = ["format_table", "results_to_dict", "results_to_json"]

_COLS = [("index", "line", "{:d}"), ("status", "status", "{}"), ("analytic_r", "r_px", "{:.2f}"),
         ("dx", "dx", "{:+.4f}"), ("dy", "dy", "{:+.4f}"), ("centre_error", "|dc|", "{:.4f}"),
         ("radius_error", "dr", "{:+.4f}"), ("mean_signed_distance", "mean_sd", "{:+.4f}"),
         ("centre_se", "se_c", "{:.4f}"), ("rms", "rms", "{:.4f}"), ("n_points", "npts", "{:d}"),
         ("arc_deg", "arc_deg", "{:.0f}"), ("verdict", "judged", "{}")]

_COLS_CONIC = [("index", "line", "{:d}"), ("status", "status", "{}"), ("conic_kind", "conic", "{}"),
               ("min_radius_px", "rmin_px", "{:.1f}"),
               ("mean_signed_distance", "mean_sd", "{:+.4f}"), ("rms", "rms", "{:.4f}"),
               ("shape_error", "shape", "{:.4f}"), ("centre_error", "|dc|", "{:.4f}"),
               ("radius_error", "dr", "{:+.4f}"), ("n_points", "npts", "{:d}"),
               ("arc_deg", "arc_deg", "{:.0f}"), ("verdict", "judged", "{}")]


def format_table(results, names=None):
    """Format results as a fixed-width text table (``names``: optional line
    names, indexed like the lines, shown in a last column).

    Results of the para-catadioptric rig (circles) show centre and radius
    errors; if any result is of another rig (conics, or the projected curves
    of a non-central rig) the columns are the curve's kind, smallest radius
    of curvature, mean signed distance, RMS, shape error, and centre/radius
    errors for circles.  ``judged`` says per quantity how its verdict was
    reached (``tol``: within the tolerance-dominated bound, ``se``: within a
    bound dominated by the standard error, ``unjudged``), for ``c``, ``r``,
    ``shape`` and ``sd`` (the mean signed distance).

    Examples
    --------
    >>> r = LineResult(index=0, status="skipped", reason="demo", model="para",
    ...                circle=CircleFit(analytic_r=500.0))
    >>> print(format_table([r]))  # doctest: +NORMALIZE_WHITESPACE
    line  status   r_px    dx  dy  |dc|  dr  mean_sd  se_c  rms  npts  arc_deg  judged  reason
    0     skipped  500.00  -   -   -     -   -        -     -    0     -        -       demo
    """
    cols = _COLS_CONIC if any(r.model != "para" for r in results) else _COLS
    rows = []
    for r in results:
        row = []
        f = r.flat()
        for attr, _, fmt in cols:
            v = f[attr]
            if (isinstance(v, float) and not math.isfinite(v)) or v == "":
                row.append("-")
            else:
                row.append(fmt.format(v))
        row.append(r.reason)
        if names is not None:
            row.append(str(names[r.index]))
        rows.append(row)
    head = [c[1] for c in cols] + ["reason"] + (["name"] if names is not None else [])
    widths = [max(len(head[k]), *(len(rw[k]) for rw in rows)) if rows else len(head[k])
              for k in range(len(head))]
    lines = ["  ".join(h.ljust(w) for h, w in zip(head, widths)).rstrip()]
    for rw in rows:
        lines.append("  ".join(c.ljust(w) for c, w in zip(rw, widths)).rstrip())
    return "\n".join(lines)


def results_to_dict(results, tolerances: Tolerances | None = None, names=None):
    """JSON-ready dict: ``{'tolerances': ..., 'all_passed': bool, 'lines': [...]}``.

    ``all_passed`` is True when no line failed (skipped lines do not count).
    NaNs become ``None``.

    Examples
    --------
    >>> d = results_to_dict([LineResult(index=0, status="pass")])
    >>> d["all_passed"], d["lines"][0]["status"], d["lines"][0]["dx"]
    (True, 'pass', None)
    """
    tol = tolerances or Tolerances()
    out = []
    for r in results:
        d = r.flat()
        pts = d.pop("points")
        if pts is not None:
            d["points"] = np.asarray(pts).tolist()
        d = {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in d.items()}
        if names is not None:
            d["name"] = str(names[r.index])
        out.append(d)
    return {"tolerances": asdict(tol),
            "all_passed": all(r.status != "fail" for r in results),
            "n_pass": sum(r.status == "pass" for r in results),
            "n_fail": sum(r.status == "fail" for r in results),
            "n_skipped": sum(r.status == "skipped" for r in results),
            "lines": out}


def results_to_json(results, tolerances: Tolerances | None = None, **kw):
    """``json.dumps(results_to_dict(...))``."""
    return json.dumps(results_to_dict(results, tolerances), **kw)
