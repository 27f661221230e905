"""Benchmark of mesh deformation by key rotors (§3.5); prints figures measured in this run.

The 36,000-vertex trefoil tube of the demo, trilinear weights on the 8 key
rotors of the cube of Fig. 3, one deformed mesh per frame with ``lam``
changing every frame:

* numpy  - the closed-form kernel (§2.1) in numpy, in place, ``--threads`` chunks,
* drjit  - the same float64 formulas traced by Dr.Jit's LLVM backend (if usable),
* +keys  - the default backend when the key rotors change every frame too
           (``ell`` of 8 rotors and the weight blend per frame),
* rotor  - the general rotor path: ``rotor_exp`` of every vertex's generator
           and its 5x5 versor matrix (what dilating keys use),
* naive  - the baseline: per vertex ``exp``, ``R F(x) ~R`` with the full
           32 x 32-component geometric product, and ``F^-1`` (eqs. 5, 6).

Run: ``python benchmarks/bench_deform.py [--frames 50] [--threads 2]``
"""
from __future__ import annotations

import argparse
import os
import time

import numpy as np

from raycga.cga import rotation
from raycga.animation.deform import (RotorDeformer, _drjit_usable, _general_path, deform_reference,
                           demo_key_rotors, torus_knot_mesh, trilinear_weights)

TARGET = 1e7


def timed(fn, frames):
    ts = []
    out = None
    for k in range(frames):
        t0 = time.perf_counter()
        out = fn(k)
        ts.append(time.perf_counter() - t0)
    ts = np.array(ts)
    return float(ts.min()), float(np.median(ts)), out


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--frames", type=int, default=50, help="frames per measurement")
    ap.add_argument("--threads", type=int, default=min(2, os.cpu_count() or 1))
    ap.add_argument("--naive-frames", type=int, default=2)
    args = ap.parse_args()

    V, F = torus_knot_mesh()
    W = trilinear_weights(V, [-1.0] * 3, [1.0] * 3)
    keys = demo_key_rotors()
    nv = len(V)
    print(f"mesh: {nv} vertices, {len(F)} faces, {W.shape[1]} key rotors; "
          f"{os.cpu_count()} cores; {args.frames} frames per row")
    lam = lambda k: 0.2 + 0.8 * k / max(1, args.frames - 1)

    rows = []
    t_naive, m_naive, y_naive = timed(lambda k: deform_reference(V, W, keys, lam(k)),
                                      args.naive_frames)
    rows.append(("naive multivector (baseline)", t_naive, m_naive))

    d0 = RotorDeformer(V, W, backend="numpy", threads=args.threads)
    G = d0.set_keys(keys)
    t_rot, m_rot, _ = timed(lambda k: _general_path(V, lam(k) * G), max(2, args.frames // 10))
    rows.append(("general rotor path (rotor_exp + 5x5)", t_rot, m_rot))

    errs = {}
    best = 0.0
    backends = ["numpy"] + (["drjit"] if _drjit_usable() else [])
    for be in backends:
        d = RotorDeformer(V, W, backend=be, threads=args.threads)
        d(keys, 0.5)                                        # warm up (Dr.Jit compiles here)
        tb, tm, _ = timed(lambda k: d(keys, lam(k)), args.frames)
        label = f"closed form, {be}" + (f" ({args.threads} threads)" if be == "numpy" else "")
        rows.append((label, tb, tm))
        errs[be] = float(np.abs(d(keys, lam(args.naive_frames - 1)) - y_naive).max())
        best = max(best, nv / tm)
        twist = [rotation([0, 0, 1.0], 0.01 * k) for k in range(args.frames)]
        tb2, tm2, _ = timed(lambda k: d([twist[k] * R for R in keys], lam(k)), args.frames)
        rows.append((f"  + new key rotors every frame, {be}", tb2, tm2))
        d.close()
    d0.close()

    print(f"{'path':44s} {'best ms':>9s} {'median ms':>10s} {'vertices/s':>12s} "
          f"{'x naive':>8s}")
    for name, tb, tm in rows:
        print(f"{name:44s} {tb * 1e3:9.3f} {tm * 1e3:10.3f} {nv / tm:12.4g} "
              f"{m_naive / tm:8.1f}")
    for be, e in errs.items():
        print(f"max |closed form ({be}) - naive| = {e:.3g} (mesh size ~2)")
    print(f"target {TARGET:.0e} vertices/s (median, best backend): "
          f"{'PASS' if best >= TARGET else 'FAIL'} ({best:.3g})")


if __name__ == "__main__":
    main()
