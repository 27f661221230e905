"""Benchmark of the CGA core (prints figures measured in this run).

Rotor application to Euclidean points (up, sandwich, down):

* naive: the full 32 x 32-component geometric products ``R X ~R``,
* sparse: the same sandwich with the grade-aware product (16 x 5, 5 x 16 pairs),
* ``apply_to_points``: what raycga does; a rotor fixes the point at
  infinity, so its similarity map (a 3x3 matmul and a translation, read off
  the rotor's components; :func:`raycga.cga.rotors.similarity_map`); the
  time to build the 5x5 matrix on R^{4,1} (``versor_matrix``, the path of
  versors that do not fix infinity) is printed beside it.

and ``rotor_exp`` / ``rotor_log`` of a batch of rotors.

Run: ``python benchmarks/bench_cga.py [--points 1000000]``
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from raycga.cga.conformal import G41, up, down
from raycga.cga.rotors import (rotor_exp, rotor_log, bivector, apply_to_points, versor_matrix)
from raycga.cga.algebra import Multivector


def best_of(fn, repeat):
    best = np.inf
    out = None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--points", type=int, default=1_000_000)
    ap.add_argument("--naive-points", type=int, default=50_000,
                    help="batch for the (slow) naive dense sandwich")
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    rng = np.random.default_rng(0)
    N = args.points
    x = rng.normal(size=(N, 3))
    R = rotor_exp(bivector(s=[0.3, -0.2, 0.9], t=[1.0, 2.0, -0.5]))
    Rr = ~R

    # naive: dense 32-component products, on a smaller batch
    xn = x[: args.naive_points]

    def naive():
        X = up(xn).data
        Y = G41.product(G41.product(R.data, X, sparse=False), Rr.data, sparse=False)
        return down(Multivector(G41, Y))

    t_naive, y_naive = best_of(naive, max(1, args.repeat // 2))

    def sparse():
        return down(R * up(x) * Rr)

    t_sparse, y_sparse = best_of(sparse, max(1, args.repeat // 2))

    def matrix():
        return apply_to_points(R, x)

    t_matrix, y_matrix = best_of(matrix, args.repeat)
    t_build, _ = best_of(lambda: versor_matrix(R), args.repeat)
    err = max(np.abs(y_matrix[: xn.shape[0]] - y_naive).max(), np.abs(y_matrix - y_sparse).max())

    rate_naive = xn.shape[0] / t_naive
    rate_sparse = N / t_sparse
    rate_matrix = N / t_matrix
    print(f"rotor on points (up, sandwich, down), float64; max |diff| between methods {err:.1e}")
    print(f"  naive dense 32x32 sandwich : {rate_naive:12.4g} points/s  ({xn.shape[0]} points, {t_naive:.3f} s)")
    print(f"  sparse grade-aware sandwich: {rate_sparse:12.4g} points/s  ({N} points, {t_sparse:.3f} s)")
    print(f"  apply_to_points            : {rate_matrix:12.4g} points/s  ({N} points, {t_matrix * 1e3:.1f} ms;"
          f" a rotor fixes infinity: its similarity map, a 3x3 matmul and a translation;"
          f" versor_matrix (5x5) build {t_build * 1e6:.0f} us)")
    print(f"  ratio apply_to_points / naive  = {rate_matrix / rate_naive:8.1f}x")
    print(f"  ratio apply_to_points / sparse = {rate_matrix / rate_sparse:8.1f}x")

    # exp / log of N rotors
    s = rng.normal(size=(N, 3))
    t = rng.normal(size=(N, 3))
    B = bivector(s=s, t=t)
    t_exp, Rs = best_of(lambda: rotor_exp(B), max(1, args.repeat // 2))
    t_log, Bl = best_of(lambda: rotor_log(Rs), max(1, args.repeat // 2))
    rt = rotor_exp(Bl)
    sign = np.where(Rs.scalar_part() < 0, -1.0, 1.0)[:, None]
    rterr = np.abs(rt.data - sign * Rs.data).max()
    print(f"rotor_exp of {N} displacement generators: {N / t_exp:12.4g} rotors/s ({t_exp:.3f} s)")
    print(f"rotor_log of {N} rotors                  : {N / t_log:12.4g} rotors/s ({t_log:.3f} s)")
    print(f"  max |exp(log(R)) -/+ R| = {rterr:.1e}")
    Bd = bivector(s=s, t=t, omega=rng.uniform(-1, 1, N))
    t_expd, Rd = best_of(lambda: rotor_exp(Bd), 1)
    t_logd, _ = best_of(lambda: rotor_log(Rd), 1)
    print(f"with dilation: exp {N / t_expd:10.4g} rotors/s, log {N / t_logd:10.4g} rotors/s")


if __name__ == "__main__":
    main()
