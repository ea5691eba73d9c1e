"""Multipoint wing design: the wing twist that flies two speeds with the least weighted drag,
each point trimmed to its own lift, with fduvlm's MultipointGroup in OpenMDAO.

Wing: rectangular, span 8 m, chord 1 m (AR 8), 2 x 12 panels, sea-level air, weight such that
the slow point needs CL = 0.6. Points:

* slow (20 m/s, steady, N = 0): CL = 0.6;
* fast (35 m/s, gently plunging at k = 0.1, amplitude 0.05 c, N = 1): CL = 0.6 (20/35)^2.

The twist (tip, linear from the root) is shared; each point has its own incidence (angle of
attack, a `local` parameter). Problem (SLSQP):

    minimise   (w_slow CD_slow + w_fast CD_fast) / (w_slow + w_fast)    (weights 1, 1)
    subject to CL_slow = 0.6,  CL_fast = 0.196,  twist in [-10, 5] deg

Run serially or as ``mpiexec -n 2 python examples/multipoint_wing.py`` (docs/parallel.md).
Written to OUT by rank 0: summary.json (start and optimum of both points).
"""

import argparse
import json
import math
import time
from pathlib import Path

import openmdao.api as om

from fduvlm import parameters as P
from fduvlm.cases import plunging_wing_case, steady_wing_case
from fduvlm.openmdao import MultipointGroup

CL_SLOW = 0.6
SPEEDS = {"slow": 20.0, "fast": 35.0}


def points(nc=2, ns=12):
    wing = dict(span=8.0, chord=1.0, nc=nc, ns=ns)
    slow = steady_wing_case(alpha=math.radians(6.0), velocity=(SPEEDS["slow"], 0.0, 0.0),
                            **wing)
    fast = plunging_wing_case(alpha=math.radians(2.0), velocity=SPEEDS["fast"], k=0.1,
                              amplitude=0.05, harmonics=1, **wing)
    return {"slow": slow, "fast": fast}


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--out", default="multipoint_wing_out")
    p.add_argument("--maxiter", type=int, default=20)
    args = p.parse_args()
    pts = points()
    cl = {"slow": CL_SLOW, "fast": CL_SLOW * (SPEEDS["slow"] / SPEEDS["fast"]) ** 2}
    prob = om.Problem(reports=False)
    prob.model.add_subsystem("mp", MultipointGroup(
        points=pts, shared=(P.twist(),), local={n: (P.incidence(),) for n in pts},
        combine=("CD_mean",)), promotes=["*"])
    prob.driver = om.ScipyOptimizeDriver(optimizer="SLSQP", maxiter=args.maxiter, tol=1e-10,
                                         disp=False)
    prob.model.add_design_var("twist", lower=math.radians(-10), upper=math.radians(5))
    for n in pts:
        prob.model.add_design_var(f"points.{n}.incidence", lower=-0.2, upper=0.3)
        prob.model.add_constraint(f"points.{n}.CL_mean", equals=cl[n])
    prob.model.add_objective("CD_mean_weighted", scaler=1e3)
    prob.setup(mode="rev")
    t0 = time.perf_counter()
    prob.run_model()

    def state():
        g = lambda k: float(prob.get_val(k, get_remote=True)[0])  # noqa: E731
        return {"twist_deg": math.degrees(g("twist")),
                **{n: {"incidence_deg": math.degrees(g(f"points.{n}.incidence")),
                       "CL": g(f"points.{n}.CL_mean"), "CD": g(f"points.{n}.CD_mean")}
                   for n in pts}, "CD_weighted": g("CD_mean_weighted")}

    start = state()
    result = prob.run_driver()
    best = state()
    if prob.comm.rank != 0:
        return
    summary = {"processes": prob.comm.size, "success": bool(result.success),
               "driver_iterations": int(result.iter_count),
               "wall_s": time.perf_counter() - t0, "CL_required": cl,
               "start": start, "optimum": best}
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    print(json.dumps(summary, indent=2))


if __name__ == "__main__":
    main()
