"""Periodic free wake (theory sec. 14) against the free-wake march: wall time to the same
periodic CT, side by side in one run.

Case: a 2-blade rotor in slow axial climb (mu = 0.05, pitch 8 deg, 2 x 8 panels per blade),
M = T/dt = 17 instances, so the periodic free wake is the march's periodic state exactly.
For wake lengths of 2, 4 and 8 revolutions:

* periodic solve from the momentum-theory start (eq. 14.8), Anderson relaxation (default) to
  a relative residual of 1e-10 and 1e-6, and Newton-Krylov to 1e-10 at the shortest wake:
  compile time, solve time, residual evaluations K (each M instances; Newton's
  Jacobian-vector products come on top);
* the same with N = 2 (M = 5) at the same dt: in axial flight every wake node moves on a
  circle at the rotor's frequency and the circulation is steady, so the trigonometric shift
  (14.1) is exact at any N >= 1 and the answer is the march's with 5 instances instead of 17;
* the same with N = 0 (M = 1, eq. 14.10): steady in the rotating frame, one instance whose
  time shifts are rotations -- the same root again, with one instance;
* free march from rest: the per-period mean CT (its raw loads; the blades' flow is steady in
  the rotating frame at the periodic state, so dG/dt = 0 and the loads equal the spectral ones),
  the first period after which CT stays within 1e-4 of the periodic solve's, and the time to
  reach it (per-period time x periods, compile apart), with the number of marching steps.

Gradient (``--gradient``): mean CT of the 4-revolution case at N = 2 and N = 0 differentiated with
respect to every float leaf of the case at once (reverse mode, implicit function theorem,
eq. 14.6), repeated-call times against the repeated free-wake solve.

Run: python benchmarks/bench_freewake.py [revolutions ...] [--gradient]
"""

import math
import sys
import time

import jax
import numpy as np

import fduvlm as f
from fduvlm.cases import rotor_case
from fduvlm.core.loads import coefficients
from fduvlm.freewake import solve_free
from fduvlm.reference import march

M = 17
TOL_CT = 1e-4


def case_for(revs, harmonics=(M - 1) // 2):
    return rotor_case(radius=1.0, chord=0.1, blades=2, pitch=math.radians(8.0), omega=10.0,
                      advance_ratio=0.05, nc=2, ns=8, harmonics=harmonics, rows=revs * M,
                      dt=2 * math.pi / 10.0 / M)


def periodic(case, method, tol):
    r = solve_free(case, method=method, tol=tol, maxiter=15 if method == "newton" else 200,
                   warn=False)
    w = r.extra["wake"]
    return r, w


def marched(case, ct_ref, max_periods):
    t0 = time.perf_counter()
    mr = march(case, periods=max_periods, wake="free", progress=False)
    wall = time.perf_counter() - t0
    ct = np.asarray(coefficients(case, mr.force, mr.moment, mr.power)["CT"]).reshape(max_periods, M)
    per = ct.mean(axis=1)
    err = np.abs(per - ct_ref) / abs(ct_ref)
    ok = err <= TOL_CT
    # first period from which it stays within tolerance
    p_hit = None
    for p in range(max_periods):
        if ok[p:].all():
            p_hit = p + 1
            break
    t_run = wall - mr.wall_time_s["compile"]
    return dict(periods=p_hit, steps=None if p_hit is None else p_hit * M,
                time=None if p_hit is None else t_run * p_hit / max_periods,
                compile=mr.wall_time_s["compile"], err_last=float(err[-1]), per=per)


def main(revs_list):
    print(f"2-blade rotor, slow climb, 2 x 8 panels/blade, M = T/dt = {M}")
    print(f"{'revs':>4} {'rows':>4} | {'method':>14} {'tol':>6} {'K':>4} {'solve s':>8} "
          f"{'compile s':>9} | {'march periods':>13} {'steps':>5} {'march s':>8} "
          f"{'ratio':>6} | CT free    CT prescribed")
    for revs in revs_list:
        case = case_for(revs)
        pres = f.solve(case).mean["CT"]
        runs = []
        plan = [("anderson", 1e-10, M), ("anderson", 1e-6, M), ("anderson", 1e-10, 5),
                ("anderson", 1e-6, 5), ("anderson", 1e-10, 1), ("anderson", 1e-6, 1)]
        if revs == min(revs_list):  # Newton-Krylov costs 5-10x Anderson here: shortest only
            plan.append(("newton", 1e-10, M))
        for method, tol, m in plan:
            c = case if m == M else case_for(revs, (m - 1) // 2)
            r, w = periodic(c, method, tol)
            runs.append((f"{method} M={m}", tol, r, w))
        ct_ref = runs[0][2].mean["CT"]
        m = marched(case, ct_ref, max_periods=revs + 14)
        for method, tol, r, w in runs:
            ratio = "-" if m["time"] is None else f"{m['time'] / w['wall_time_s']:.2f}"
            mt = "-" if m["time"] is None else f"{m['time']:.2f}"
            flag = "" if w["converged"] else f"  (NOT converged: residual {w['residual']:.1e})"
            print(f"{revs:>4} {case.wake_rows:>4} | {method:>14} {tol:6.0e} "
                  f"{w['evaluations']:>4} {w['wall_time_s']:8.2f} "
                  f"{r.wall_time_s['compile']:9.2f} | {str(m['periods']):>13} "
                  f"{str(m['steps']):>5} {mt:>8} {ratio:>6} | {r.mean['CT']:.6e} {pres:.6e}"
                  f"{flag}")
        print(f"     march compile {m['compile']:.2f} s; its last-period CT off the periodic "
              f"solve by {m['err_last']:.1e}")
        sys.stdout.flush()
        jax.clear_caches()


def gradient_cost(revs=4, repeats=3, harmonics=2):
    from fduvlm.core.freewake import solve_case_free

    case = case_for(revs, harmonics)
    leaves = [x for x in jax.tree_util.tree_leaves(case)
              if np.issubdtype(np.asarray(x).dtype, np.floating)]
    n = sum(np.size(x) for x in leaves)

    def ct(c):
        return solve_case_free(c)[0].mean["CT"]

    solve = jax.jit(ct)
    grad = jax.jit(jax.grad(ct, allow_int=True))
    for fn, label in ((solve, "solve"), (grad, "gradient")):
        t0 = time.perf_counter()
        jax.block_until_ready(fn(case))
        first = time.perf_counter() - t0
        best = math.inf
        for _ in range(repeats):
            t0 = time.perf_counter()
            jax.block_until_ready(fn(case))
            best = min(best, time.perf_counter() - t0)
        print(f"  {label:9s} first call {first:7.2f} s, repeated {best:7.3f} s")
        if label == "solve":
            t_solve = best
        else:
            t_grad = best
    print(f"  gradient / solve = {t_grad / t_solve:.2f} for {n} float inputs at once "
          f"({revs} revolutions, N = {harmonics})")


if __name__ == "__main__":
    args = [a for a in sys.argv[1:] if a != "--gradient"]
    if "--gradient" in sys.argv:
        for n in (2, 0):
            gradient_cost(harmonics=n)
    else:
        main([int(a) for a in args] or [2, 4, 8])
