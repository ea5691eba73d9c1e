"""casadi/IPOPT with fduvlm inside (an AeroSandbox-style user): choose the pitch amplitude
and phase of a plunging wing for the most thrust while the lift at every instance stays
within a limit.

Wing: span 6 m, chord 1 m, 4 x 8 panels, U = 1 m/s, plunge h = 0.25 m at k = 0.4, pitch
theta sin(wt + phi) about the quarter chord, N = 3 (7 instances). Design variables: theta and
phi. Objective: mean CD (negative = thrust). Constraints: |CL(t_i)| <= CL_max at the 7
instances (a peak between instances is not seen: raise N for a tighter limit).
fduvlm enters as one casadi Function (:func:`fduvlm.casadi.coefficient_function`) with exact
reverse-mode derivatives from JAX; IPOPT (limited-memory Hessian) runs inside casadi.Opti.

Run: python examples/casadi_pitch_for_thrust.py [--cl-max 0.6]
"""

import argparse
import math
import time

import casadi as ca
import numpy as np

import fduvlm
from fduvlm.casadi import coefficient_function
from fduvlm.cases import plunging_wing_case
from fduvlm.parameters import Parameter

PARAMS = (Parameter("theta", "surfaces[*].motion.motions[0].amplitude", "rad"),
          Parameter("phi", "surfaces[*].motion.motions[0].phase", "rad"))


def make_case(span=6.0, nc=4, ns=8, harmonics=3, rows=60):
    case = plunging_wing_case(span=span, chord=1.0, amplitude=0.25, k=0.4, velocity=1.0,
                              nc=nc, ns=ns, harmonics=harmonics, rows=rows)
    motion = fduvlm.plunge_pitch(0.25, 0.1, math.pi / 2, (0.25, 0.0, 0.0))
    return case.replace(surfaces=tuple(s.__class__(s.geometry, motion, s.name)
                                       for s in case.surfaces))


def optimise(case, cl_max, theta0=0.1, phi0=math.pi / 2, verbose=True):
    f, _, layout = coefficient_function(case, PARAMS, ("CD_mean", "CL"))
    M = dict(layout)["CL"]
    opti = ca.Opti()
    x = opti.variable(2)
    y = f(x)
    opti.minimize(y[0])
    opti.subject_to(opti.bounded(-cl_max, y[1:1 + M], cl_max))
    opti.subject_to(opti.bounded(0.0, x[0], 0.5))
    opti.subject_to(opti.bounded(0.0, x[1], math.pi))
    opti.set_initial(x, [theta0, phi0])
    opti.solver("ipopt", {"print_time": False},
                {"hessian_approximation": "limited-memory", "print_level": 0, "sb": "yes",
                 "tol": 1e-8, "max_iter": 100})
    sol = opti.solve()
    xs = np.asarray(sol.value(x)).ravel()
    stats = opti.stats()
    if verbose:
        print(f"IPOPT: {stats['return_status']} after {stats['iter_count']} iterations")
    return xs, np.asarray(sol.value(y)).ravel(), stats


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--cl-max", type=float, default=0.6)
    args = p.parse_args()
    case = make_case()
    base = fduvlm.solve_case(case)
    t0 = time.perf_counter()
    xs, ys, _ = optimise(case, args.cl_max)
    wall = time.perf_counter() - t0
    cl0 = float(np.abs(base.coefficients["CL"]).max())
    print(f"start   theta {0.1:6.3f} rad  phi {math.pi / 2:6.3f} rad  mean CD "
          f"{float(base.mean['CD']):+.5f}  max|CL| {cl0:.3f}")
    print(f"optimum theta {xs[0]:6.3f} rad  phi {xs[1]:6.3f} rad  mean CD {ys[0]:+.5f}  "
          f"max|CL| {np.abs(ys[1:]).max():.3f} (limit {args.cl_max})  [{wall:.1f} s]")


if __name__ == "__main__":
    main()
