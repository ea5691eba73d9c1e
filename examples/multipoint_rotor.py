"""Multipoint rotor design: the blade twist that serves hover, axial climb and edgewise flight
at once, each point trimmed to the same thrust with its own collective pitch, with fduvlm's
MultipointGroup in OpenMDAO.

Rotor: 2 blades, R = 1 m, c = 0.1 m, Omega = 20 rad/s, 1 x 6 panels per blade. Points, each
with the wake fduvlm picks for it (theory sec. 15, eq. 15.7):

* hover (mu = 0): Landgrebe's wake at its own thrust, N = 0 (steady in the rotating frame);
* climb (lambda_c = 0.16): the freestream helix, N = 0;
* edgewise (mu = 0.2): the Glauert momentum wake, N = 2.

The hover and edgewise wakes carry their own inflow, so those points run as one whole-solve
stage (SolveComp); the climb point is the staged chain. The twist (linear, root to tip) is
shared; each point has its own collective (``points.<name>.pitch``, a `local` parameter).
Problem (SLSQP):

    minimise   sum_k w_k CP_k / sum_k w_k        (w: hover 0.5, climb 0.3, edgewise 0.2)
    subject to CT_k = CT_req at every point,  twist in [-30, 5] deg,  pitch_k in [5, 50] deg

Run serially, or with the points on their own processes (needs the MPI stack,
docs/parallel.md):

    python examples/multipoint_rotor.py [--out DIR] [--maxiter 30]
    mpiexec -n 3 python examples/multipoint_rotor.py

Written to OUT (by rank 0): summary.json (start and optimum of every point, the wall time, the
number of processes) and design.png (each point's CT and CP, start and optimum).
"""

import argparse
import json
import math
import time
from pathlib import Path

import numpy as np
import openmdao.api as om

from fduvlm import parameters as P
from fduvlm.cases import rotor_case
from fduvlm.openmdao import MultipointGroup

SHARED = (P.twist(),)
WEIGHTS = {"hover": 0.5, "climb": 0.3, "edgewise": 0.2}
CT_REQ = 0.008
START = {"pitch_deg": 24.0, "twist_deg": -12.0}


def points(ns=6):
    base = dict(radius=1.0, chord=0.1, blades=2, pitch=math.radians(START["pitch_deg"]),
                twist=math.radians(START["twist_deg"]), omega=20.0, nc=1, ns=ns)
    return {
        "hover": rotor_case(advance_ratio=0.0, harmonics=0, **base),
        "climb": rotor_case(advance_ratio=0.16, harmonics=0, **base),
        "edgewise": rotor_case(advance_ratio=0.2, flow="edgewise", harmonics=2, **base),
    }


def build(pts, maxiter):
    prob = om.Problem(reports=False)
    prob.model.add_subsystem("mp", MultipointGroup(
        points=pts, shared=SHARED, local={n: (P.pitch(),) for n in pts},
        combine=("CP_mean", "CT_mean"), weights=WEIGHTS), promotes=["*"])
    prob.driver = om.ScipyOptimizeDriver(optimizer="SLSQP", maxiter=maxiter, tol=1e-9,
                                         disp=False)
    prob.model.add_design_var("twist", lower=math.radians(-30), upper=math.radians(5),
                              units="rad")
    for n in pts:
        prob.model.add_design_var(f"points.{n}.pitch", lower=math.radians(5),
                                  upper=math.radians(50), units="rad")
        prob.model.add_constraint(f"points.{n}.CT_mean", equals=CT_REQ, scaler=100.0)
    prob.model.add_objective("CP_mean_weighted", scaler=1e3)
    return prob


def values(prob, pts):
    g = lambda k: float(prob.get_val(k, get_remote=True)[0])  # noqa: E731
    return {**{n: {"pitch_deg": math.degrees(g(f"points.{n}.pitch")),
                   "CT": g(f"points.{n}.CT_mean"), "CP": g(f"points.{n}.CP_mean")}
               for n in pts}, "twist_deg": math.degrees(g("twist")),
            "CP_weighted": g("CP_mean_weighted")}


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--out", default="multipoint_rotor_out")
    p.add_argument("--maxiter", type=int, default=30)
    args = p.parse_args()
    out = Path(args.out)
    pts = points()
    t0 = time.perf_counter()
    prob = build(pts, args.maxiter)
    prob.setup(mode="rev")
    prob.run_model()
    start = values(prob, pts)
    result = prob.run_driver()
    wall = time.perf_counter() - t0
    best = values(prob, pts)
    if prob.comm.rank != 0:
        return
    out.mkdir(parents=True, exist_ok=True)
    summary = {
        "processes": prob.comm.size, "success": bool(result.success),
        "driver_iterations": int(result.iter_count), "wall_s": wall,
        "CT_required": CT_REQ, "start": start, "optimum": best,
        "wakes": {n: c.wake_model for n, c in pts.items()},
    }
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 2, figsize=(9, 3.6))
    x = np.arange(len(pts))
    for i, q in enumerate(("CT", "CP")):
        ax[i].bar(x - 0.2, [start[n][q] for n in pts], 0.4,
                  label=f"start ({start['twist_deg']:.1f} deg twist, not trimmed)")
        ax[i].bar(x + 0.2, [best[n][q] for n in pts], 0.4,
                  label=f"optimum ({best['twist_deg']:.1f} deg twist, trimmed)")
        ax[i].set_xticks(x, list(pts))
        ax[i].set_ylabel(f"mean {q}")
    ax[1].legend(fontsize=8)
    fig.suptitle(f"multipoint rotor: least weighted power, every point at CT = {CT_REQ}")
    fig.tight_layout()
    fig.savefig(out / "design.png", dpi=120)
    print(json.dumps(summary, indent=2))


if __name__ == "__main__":
    main()
