"""Cost of the OpenMDAO group's reverse-mode totals relative to one run_model, at 20 and 200
design variables, beside forward finite differences (issue: target <= 3x, flat in the number
of design variables).

Case: the MDO rotor (2 blades, 2 x 6 panels, N = 2, 36 wake rows). Design variables: pitch,
twist and the wake control points of the cylindrical families Dr and ca (tensor product):
5 x 2 -> 20 design variables in all, 17 x 6 -> 200. Responses: the wake objective alone, and
wake objective + CT_mean + CP_mean (one reverse sweep each). Timings are the minimum of 9
after a warm-up (compilation excluded), run_model and run_model + compute_totals called in
turn (a, b, a, b, ...) so that a machine that slows down meanwhile slows both alike; the
adjoint and FD totals are compared at the same point.

Run: python benchmarks/bench_openmdao_totals.py
"""

import math
import time

import numpy as np
import openmdao.api as om

from fduvlm import parameters as P
from fduvlm.cases import rotor_case
from fduvlm.core.wake import WakeShape
from fduvlm.openmdao import UVLMGroup

PARAMS = (P.pitch(), P.twist())


def problem(ncp, ncp_span, of, fd=False):
    case = rotor_case(radius=0.8, chord=0.2, blades=2, pitch=math.radians(45.0), omega=10.0,
                      advance_ratio=0.313, nc=2, ns=6, harmonics=2, rows=36,
                      dt=2 * math.pi / 10.0 / 36)
    case = case.replace(wake_shape=WakeShape.prescribed("cylindrical", ("Dr", "ca"), ncp=ncp,
                                                        ncp_span=ncp_span))
    prob = om.Problem(reports=False)
    prob.model.add_subsystem("uvlm", UVLMGroup(case=case, parameters=PARAMS), promotes=["*"])
    for name in ("pitch", "twist", "wake_cp"):
        prob.model.add_design_var(name)
    prob.model.add_objective(of[0])
    for k in of[1:]:
        prob.model.add_constraint(k, upper=1.0)
    if fd:
        prob.model.approx_totals(method="fd", step=1e-6)
    prob.setup(mode="rev")
    prob.run_model()
    return prob, 2 + case.wake_shape.n_free()


def min_time(fn, repeat=7):
    fn()
    ts = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return min(ts)


def alternating_min(fns, repeat=9):
    """Least time of each of ``fns``, called in turn ``repeat`` times after one warm-up each."""
    for fn in fns:
        fn()
    ts = [[] for _ in fns]
    for _ in range(repeat):
        for fn, t in zip(fns, ts, strict=True):
            t0 = time.perf_counter()
            fn()
            t.append(time.perf_counter() - t0)
    return [min(t) for t in ts]


def main():
    print(f"{'DVs':>5} {'responses':>9} {'run_model ms':>13} {'rev totals ms':>14} {'ratio':>6} "
          f"{'FD totals ms':>13} {'FD ratio':>9} {'max rel diff':>12}")
    for ncp, span in ((5, 2), (17, 6)):
        for of in (["wake_objective"], ["wake_objective", "CT_mean", "CP_mean"]):
            prob, n = problem(ncp, span, of)
            bump = {"i": 0}

            def run(prob=prob, bump=bump):  # a new point each call: nothing is cached
                bump["i"] += 1
                prob["pitch"] = math.radians(45.0) + 1e-4 * bump["i"]
                prob.run_model()

            def totals(prob=prob):
                run()
                return prob.compute_totals()

            t_run, t_both = alternating_min([run, totals])
            t_tot = t_both - t_run
            fdp, _ = problem(ncp, span, of, fd=True)
            t_fd = min_time(fdp.compute_totals, repeat=1)
            prob["pitch"] = math.radians(45.0)
            prob.run_model()
            a, f = prob.compute_totals(), fdp.compute_totals()
            err = max(float(np.max(np.abs(a[k] - f[k])) / max(np.max(np.abs(a[k])), 1e-12))
                      for k in a)
            print(f"{n:5d} {len(of):9d} {1e3 * t_run:13.1f} {1e3 * t_tot:14.1f} "
                  f"{t_tot / t_run:6.2f} {1e3 * t_fd:13.1f} {t_fd / t_run:9.1f} {err:12.2e}")


if __name__ == "__main__":
    main()
