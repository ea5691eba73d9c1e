"""The paper's plunging-wing case (sec. IV.C, figs. 8-9) with the force-free wake.

Span 8 m, chord 2 m, amplitude 1.2 m, freestream 1 m/s along +x (the paper's frame velocity
[-1, 0, 0]). Choices the paper leaves open, fixed here: k = omega c / (2U) = 0.25; 4 x 12
panels, cosine spanwise; N = 3; 40 steps per period, a wake of 2 periods (80 rows).
Compared: the prescribed wake, the paper's z amplitude alone (Dz, 8 control points in eta),
the default tensor product (8 x 4, all Cartesian families and the shed-phase parts of the
c families, theory eq. 13.8), the periodic free wake solved as a root at full resolution
(theory sec. 14; N = 3 instances with the trigonometric shift of eq. 14.1; the first period
free, the second its far wake, eq. 14.9) and the free-wake
marching twin (6 periods; its loads with the spectral dG/dt of its last period, theory eq.
12.2a).

Run: python examples/plunging_wing.py [--out DIR] [--iterations 40]
"""

import argparse
import math
import time
from pathlib import Path

import numpy as np

import fduvlm as f
from fduvlm.cases import plunging_wing_case
from fduvlm.forcefree import optimize_wake
from fduvlm.freewake import solve_free
from fduvlm.io import write_vtk
from fduvlm.io.plots import plot_series, plot_wakes


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--out", default="plunging_out")
    p.add_argument("--iterations", type=int, default=40)
    args = p.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    k = 0.25
    T = 2 * math.pi / (2 * k * 1.0 / 2.0)
    case = plunging_wing_case(span=8.0, chord=2.0, amplitude=1.2, k=k, velocity=1.0, nc=4,
                              ns=12, harmonics=3, rows=80, dt=T / 40, spacing_span="cosine")
    pres = f.solve(case, "prescribed wake")
    runs = {}
    for label, shape in (
        ("z amplitude only (paper)",
         f.WakeShape.prescribed("cartesian", ("Dz",), ncp=8, ncp_span=1)),
        ("tensor product 8x4 + phase (default)",
         f.WakeShape.prescribed("cartesian", ncp=8, ncp_span=4, harmonics=1)),
    ):
        t0 = time.perf_counter()
        ff = optimize_wake(case, shape, method="lbfgs", maxiter=args.iterations)
        runs[label] = (ff, f.solve(ff.case, label), time.perf_counter() - t0)
    # the periodic free wake: one period (40 rows) free and one period of far wake (theory
    # eq. 14.9) continuing it. With all 80 rows free the far rows roll up and Anderson stalls
    # near a relative residual of 1e-2 (N = 3 does not carry their time content); the free
    # first period alone converges, to the free march's loads
    free = solve_free(case.replace(wake_rows=40), "periodic free wake", far_rows=40,
                      maxiter=400)
    fw = free.extra["wake"]
    t0 = time.perf_counter()
    fm, _ = f.march_results(case, "free-wake marching", periods=6, wake="free")
    t_fm = time.perf_counter() - t0
    pm, _ = f.march_results(case, "prescribed marching", periods=6)

    def amp(r):
        return float(np.hypot(*np.asarray(r.fourier["CL"])[1:3]))

    J0 = next(iter(runs.values()))[0].objective_initial
    print(f"{'wake':32s} {'|CL_1|':>8} {'mean CD':>9} {'J':>10} {'wall s':>7}")
    print(f"{'prescribed':32s} {amp(pres):8.4f} {pres.mean['CD']:9.5f} {J0:10.4e} "
          f"{pres.wall_time_s['total']:7.2f}")
    for label, (ff, r, t) in runs.items():
        print(f"{label:32s} {amp(r):8.4f} {r.mean['CD']:9.5f} {ff.objective_final:10.4e} "
              f"{t:7.2f}")
    print(f"{'periodic free wake (root)':32s} {amp(free):8.4f} {free.mean['CD']:9.5f} "
          f"{'':>10} {free.wall_time_s['total']:7.2f}   ({fw['solver']}: {fw['iterations']} "
          f"iterations, residual {fw['residual']:.1e}, converged {fw['converged']})")
    print(f"{'prescribed marching (6 periods)':32s} {amp(pm):8.4f} {pm.mean['CD']:9.5f}")
    print(f"{'free-wake marching (6 periods)':32s} {amp(fm):8.4f} {fm.mean['CD']:9.5f} "
          f"{'':>10} {t_fm:7.2f}")
    print("(prescribed frequency vs prescribed marching: N = 3 harmonics against 40 steps per "
          "period; the wake effect is each method's free/force-free minus its prescribed)")

    tt = np.linspace(0, T, 200)
    for name in ("CL", "CD"):
        series = [("prescribed", tt / T, pres.coefficient(name, tt), "-")]
        series += [(lab, tt / T, r.coefficient(name, tt), "-") for lab, (_, r, _) in runs.items()]
        series.append(("periodic free wake", tt / T, free.coefficient(name, tt), "-"))
        series.append(("free-wake marching", fm.time / T, fm.coefficients[name], "o"))
        series.append(("prescribed marching", pm.time / T, pm.coefficients[name], "x"))
        plot_series(series, out / f"plunging_{name}.png", name, "t / T",
                    f"{name} over one period (paper fig. 9)")
    eta = np.arange(case.wake_rows + 1)
    shape = runs["z amplitude only (paper)"][0].case.wake_shape
    vals = shape.values(case.wake_rows, case.surfaces[0].ns)["Dz"][0][:, 0]
    plot_series([("h(eta) = Dz", eta, np.asarray(vals) * 1.2, "-")], out / "plunging_h.png",
                "z amplitude h (m)", "eta (rows)", "optimised amplitude (paper fig. 8b)")
    plot_wakes([("prescribed", pres)] + [(k_, v[1]) for k_, v in runs.items()]
               + [("periodic free wake", free), ("free-wake marching", fm)],
               out / "plunging_wakes.png",
               title="plunging-wing wake at t = 0 (paper fig. 8a)")
    write_vtk(runs["tensor product 8x4 + phase (default)"][1], out / "vtk")
    print("wrote", out)


if __name__ == "__main__":
    main()
