"""The paper's rotor case (sec. IV.B, figs. 6-7) with the force-free wake.

Choices the paper leaves open, fixed here: 2 blades; Omega = 10 rad/s; the advance ratio
0.313 is an axial climb (freestream 0.313 Omega R = 2.5 m/s along -axis; edgewise flow at 45 deg
constant pitch would put the retreating blade far past stall); a prescribed starting wake of
2 revolutions at 10 deg per step (72 rows); 2 x 8 panels per blade; N = 2; knots clustered
toward the trailing edge (u -> u^2). Three wakes are compared: the paper's radial scaling
alone (8 control points in eta), the default tensor product (8 x 4 in eta and span, radial
scale + axial drift + swirl), the periodic free wake solved as a root at full resolution
(theory sec. 14: in axial flight every node moves on a circle at the rotor frequency, so N = 2
represents the march's convection exactly) and the free-wake time-marching twin (8
revolutions).

Run: python examples/rotor.py [--out DIR] [--iterations 40]
"""

import argparse
import math
import time
from pathlib import Path

import numpy as np

import fduvlm as f
from fduvlm.cases import rotor_case
from fduvlm.forcefree import optimize_wake
from fduvlm.freewake import solve_free
from fduvlm.io import write_vtk
from fduvlm.io.plots import plot_series, plot_wakes


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--out", default="rotor_out")
    p.add_argument("--iterations", type=int, default=40)
    args = p.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    R = 0.8
    case = rotor_case(radius=R, chord=0.2, blades=2, pitch=math.radians(45.0), omega=10.0,
                      advance_ratio=0.313, flow="axial", nc=2, ns=8, harmonics=2, rows=72,
                      dt=2 * math.pi / 10.0 / 36)
    pres = f.solve(case, "prescribed wake")
    runs = {}
    for label, shape in (
        ("radial scaling only (paper)",
         f.WakeShape.prescribed("cylindrical", ("Dr",), ncp=8, ncp_span=1, cluster=1.0)),
        ("tensor product 8x4 (default)",
         f.WakeShape.prescribed("cylindrical", ncp=8, ncp_span=4, cluster=1.0)),
    ):
        t0 = time.perf_counter()
        ff = optimize_wake(case, shape, method="lbfgs", maxiter=args.iterations)
        res = f.solve(ff.case, label)
        runs[label] = (ff, res, time.perf_counter() - t0)
    free = solve_free(case, "periodic free wake")
    fw = free.extra["wake"]
    t0 = time.perf_counter()
    fm, _ = f.march_results(case, "free-wake marching", periods=8, wake="free")
    t_fm = time.perf_counter() - t0

    print(f"{'wake':32s} {'mean CT':>10} {'J':>10} {'J0/J':>7} {'wall s':>8}")
    J0 = next(iter(runs.values()))[0].objective_initial
    print(f"{'prescribed':32s} {pres.mean['CT']:10.6f} {J0:10.4e} {1.0:7.2f} "
          f"{pres.wall_time_s['total']:8.2f}")
    for label, (ff, res, t) in runs.items():
        print(f"{label:32s} {res.mean['CT']:10.6f} {ff.objective_final:10.4e} "
              f"{ff.objective_initial / ff.objective_final:7.2f} {t:8.2f}")
    print(f"{'periodic free wake (root)':32s} {free.mean['CT']:10.6f} {'':>10} {'':>7} "
          f"{free.wall_time_s['total']:8.2f}   ({fw['solver']}: {fw['iterations']} iterations, "
          f"residual {fw['residual']:.1e}, converged {fw['converged']}; solve "
          f"{free.wall_time_s['solve']:.2f} s after compilation)")
    print(f"{'free-wake marching (8 rev)':32s} {fm.mean['CT']:10.6f} {'':>10} {'':>7} "
          f"{t_fm:8.2f}")

    T = pres.period
    tt = np.linspace(0, T, 200)
    series = [("prescribed", tt / T, pres.coefficient("CT", tt), "-")]
    series += [(lab, tt / T, r.coefficient("CT", tt), "-") for lab, (_, r, _) in runs.items()]
    series.append(("periodic free wake", tt / T, free.coefficient("CT", tt), "-"))
    series.append(("free-wake marching", fm.time / T, fm.coefficients["CT"], "o"))
    plot_series(series, out / "rotor_ct.png", "CT", "t / T", "thrust over one revolution "
                "(paper fig. 7)")
    eta = np.arange(case.wake_rows + 1)
    series = []
    for lab, (_, r, _) in runs.items():
        tip = np.linalg.norm(r.wake_nodes[0][0][:, -1, :2], axis=-1) / R
        series.append((lab, eta, tip, "-"))
    tip = np.linalg.norm(free.wake_nodes[0][0][:, -1, :2], axis=-1) / R
    series.append(("periodic free wake", eta, tip, "-"))
    tip = np.linalg.norm(fm.wake_nodes[0][0][:, -1, :2], axis=-1) / R
    series.append(("free-wake marching", eta, tip, "--"))
    plot_series(series, out / "rotor_radius.png", "tip-trailer radius r / R", "eta (rows)",
                "wake contraction (paper fig. 6b)")
    plot_wakes([("prescribed", pres)] + [(k, v[1]) for k, v in runs.items()]
               + [("periodic free wake", free), ("free-wake marching", fm)],
               out / "rotor_wakes.png",
               title="rotor wake at t = 0 (paper fig. 6a)")
    write_vtk(runs["tensor product 8x4 (default)"][1], out / "vtk")
    print("wrote", out)


if __name__ == "__main__":
    main()
