"""Solve time against the number of harmonics N = 1, 3, 5, 10 at a fixed mesh, measured
side by side in one run. Target: growth close to linear in M = 2N + 1.

Run: python benchmarks/bench_solve_scaling.py [--nc 4 --ns 16 --rows 96]
"""

import argparse
import time

import jax

import fduvlm as f
from fduvlm.cases import plunging_wing_case
from fduvlm.core.solve import harmonic_solve
from fduvlm.core.topology import case_topology
from fduvlm.core.uvlm import assemble


def timed(fn, *args, repeat=5):
    jax.block_until_ready(fn(*args))
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        jax.block_until_ready(fn(*args))
        best = min(best, time.perf_counter() - t0)
    return best


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--nc", type=int, default=4)
    p.add_argument("--ns", type=int, default=16)
    p.add_argument("--rows", type=int, default=96)
    p.add_argument("--harmonics", type=int, nargs="+", default=[1, 3, 5, 10])
    args = p.parse_args()
    print(f"AR-4 plunging wing, {args.nc}x{args.ns} panels, {args.rows} wake rows")
    print(f"{'N':>3} {'M':>3} {'total ms':>9} {'assemble':>9} {'solve':>8} "
          f"{'total/M ms':>10} {'ratio vs N=1':>12} {'M ratio':>8}")
    base = None
    for N in args.harmonics:
        case = plunging_wing_case(span=4.0, chord=1.0, amplitude=0.25, k=0.5, nc=args.nc,
                                  ns=args.ns, harmonics=N, rows=args.rows, dt=2 * 3.14159 / 24)
        t_total = timed(jax.jit(f.solve_case), case)
        t_asm = timed(jax.jit(lambda c: assemble(c)["C"]), case)
        s = jax.jit(lambda c: {k: v for k, v in assemble(c).items() if k != "top"})(case)
        te = jax.numpy.asarray(case_topology(case).te)
        t_solve = timed(jax.jit(lambda A, C, b, te=te: harmonic_solve(A, C, te, b)),
                        s["A"], s["C"], s["b"])
        M = 2 * N + 1
        if base is None:
            base = (t_total, M)
        print(f"{N:>3} {M:>3} {t_total * 1e3:9.1f} {t_asm * 1e3:9.1f} {t_solve * 1e3:8.1f} "
              f"{t_total * 1e3 / M:10.2f} {t_total / base[0]:12.2f} {M / base[1]:8.2f}")


if __name__ == "__main__":
    main()
