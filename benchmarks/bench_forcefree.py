"""Force-free frequency solve vs free-wake time-marching on small rotor and plunging cases:
wall time, the difference in mean CT / CL amplitude, and gradient cost / objective cost,
measured side by side in one run. Targets (issue 4): within 2% of the marching coefficients
at >= 5x less wall time; gradient <= 3x one objective evaluation.

Run: python benchmarks/bench_forcefree.py [--iterations 30] [--wing-iterations 300]
"""

import argparse
import math
import time
import warnings

import jax
import numpy as np

import fduvlm as f
from fduvlm.cases import plunging_wing_case, rotor_case
from fduvlm.core.residual import objective
from fduvlm.core.wake import WakeShape
from fduvlm.forcefree import optimize_wake
from fduvlm.reference import march_results


def best(fn, n=3):
    jax.block_until_ready(fn())
    ts = []
    for _ in range(n):
        t0 = time.perf_counter()
        jax.block_until_ready(fn())
        ts.append(time.perf_counter() - t0)
    return min(ts)


def study(label, case, shape, coef, k, periods, iters, also=()):
    print(f"\n== {label} ==")
    x0 = shape.free_vector()

    def J(x):
        c = case.replace(wake_shape=shape.with_free_vector(x))
        return objective(c, f.solve_case(c))

    jf = jax.jit(J)
    vg = jax.jit(jax.value_and_grad(J))
    t_obj = best(lambda: jf(x0))
    t_grad = best(lambda: vg(x0))
    print(f"  objective {t_obj * 1e3:.1f} ms, value+gradient {t_grad * 1e3:.1f} ms: "
          f"gradient / objective = {t_grad / t_obj:.2f} (target <= 3)")
    def run_ff():
        t0 = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            ff = optimize_wake(case, shape, method="lbfgs", maxiter=iters, progress=False)
        return ff, f.solve(ff.case), time.perf_counter() - t0

    def run_m():
        t0 = time.perf_counter()
        r = march_results(case, periods=periods, wake="free", progress=False)[0]
        return r, time.perf_counter() - t0

    # first calls include compilation; repeated calls (same shapes, as in a design loop)
    # reuse the compiled programs
    ff, r_ff, t_ff = run_ff()
    r_m, t_m = run_m()
    t_ff2, t_m2 = run_ff()[2], run_m()[1]
    r_p = f.solve(case)
    r_pm, _ = march_results(case, periods=periods, wake="prescribed", progress=False)

    def val(r):
        four = np.asarray(r.fourier[coef])
        return float(four[0]) if k == 0 else float(np.hypot(four[2 * k - 1], four[2 * k]))

    name = f"mean {coef}" if k == 0 else f"|{coef}_{k}|"
    print(f"  force-free ({ff.iterations} L-BFGS-B iterations, J {ff.objective_initial:.3e} -> "
          f"{ff.objective_final:.3e}): {t_ff:.2f} s; free-wake marching {periods} periods: "
          f"{t_m:.2f} s; ratio marching / force-free = {t_m / t_ff:.2f} (target >= 5); "
          f"repeated: {t_ff2:.2f} s vs {t_m2:.2f} s, ratio {t_m2 / t_ff2:.2f}")
    print(f"  {name}: prescribed {val(r_p):.6f}, force-free {val(r_ff):.6f}, "
          f"prescribed marching {val(r_pm):.6f}, free marching {val(r_m):.6f}")
    print(f"  force-free vs free marching: {abs(val(r_ff) / val(r_m) - 1):.2%} (target <= 2%); "
          f"wake effect: frequency {val(r_ff) / val(r_p) - 1:+.3%}, "
          f"marching {val(r_m) / val(r_pm) - 1:+.3%}")
    for c in also:
        print(f"  mean {c}: prescribed {r_p.mean[c]:.6e}, force-free {r_ff.mean[c]:.6e}, "
              f"prescribed marching {r_pm.mean[c]:.6e}, free marching {r_m.mean[c]:.6e}")
    if k:
        d = [np.linalg.norm(np.asarray(r.fourier[coef])[2 * k - 1:2 * k + 1]
                            - np.asarray(r_m.fourier[coef])[2 * k - 1:2 * k + 1])
             for r in (r_p, r_ff)]
        print(f"  distance of the {coef}_{k} phasor from free marching: prescribed {d[0]:.2e}, "
              f"force-free {d[1]:.2e}")


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--iterations", type=int, default=30)
    p.add_argument("--wing-iterations", type=int, default=300)
    args = p.parse_args()
    rotor = rotor_case(radius=1.0, chord=0.12, blades=2, pitch=0.25, omega=20.0,
                       advance_ratio=0.05, nc=2, ns=6, harmonics=1, rows=36,
                       inflow="freestream")  # the march's prescribed wake
    study("2-blade rotor, slow axial climb, 2x6 per blade, 36 rows", rotor,
          WakeShape.prescribed("cylindrical", ncp=8, ncp_span=4), "CT", 0, 8, args.iterations)
    # M = T/dt: the prescribed frequency and marching answers are the same problem, so the
    # free-wake march measures the wake's effect alone (loads with the spectral dG/dt, 12.2a)
    # (the case of tests/physics/test_forcefree.py; L-BFGS-B needs ~300 iterations on it)
    wing = plunging_wing_case(span=4.0, chord=1.0, amplitude=0.25, k=0.5, nc=2, ns=6,
                              harmonics=4, rows=27, dt=2 * math.pi / 9, alpha=0.08)
    study("plunging wing AR 4, 2x6, h = c/4, alpha = 0.08, k = 0.5, N = 4, T/9, 27 rows", wing,
          WakeShape.prescribed("cartesian", ncp=8, ncp_span=4, harmonics=1), "CL", 1, 12,
          args.wing_iterations, also=("CL", "CD"))


if __name__ == "__main__":
    main()
