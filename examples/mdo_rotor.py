"""An MDO problem with fduvlm inside OpenMDAO: rotor blade pitch and linear twist that
minimise the mean power coefficient at the starting mean thrust, with the force-free wake
solved all-at-once (its control points are design variables and its objective a term of
the design objective).

Rotor: 2 blades, R = 0.8 m, c = 0.2 m, Omega = 10 rad/s, axial climb at advance ratio 0.313
(the paper's rotor), 2 x 6 panels per blade, N = 2, one revolution of wake (36 rows).
Wake: cylindrical families, radial scale Dr and axial drift ca, tensor product 6 x 3
control points in (wake age, span): 33 wake design variables, 35 in all.
Problem (SLSQP):

    minimise   CP_mean / CP_0 + J_wake / J_0         (J_wake: eq. 13.6, J_0 prescribed wake)
    subject to CT_mean = CT_0,  pitch in [30, 80] deg,  twist in [-50, 10] deg

The two terms are normalised by their starting values, so a unit of relative power trades
against a unit of relative wake residual; the wake term drives the wake toward force-free
while the power term designs the blade. Written to OUT: the case recorder (SQLite), the
interactive N2 (n2.html) and a static N2 picture, before/after plots, a summary, and the
measured cost of the adjoint totals beside finite differences.

Run: python examples/mdo_rotor.py [--out DIR] [--maxiter 30]
"""

import argparse
import json
import math
import time
from pathlib import Path

import numpy as np
import openmdao.api as om

import fduvlm
from fduvlm import parameters as P
from fduvlm.cases import rotor_case
from fduvlm.io.plots import plot_series, plot_wakes
from fduvlm.openmdao import UVLMGroup
from fduvlm.openmdao.n2 import n2_picture

PARAMS = (P.pitch(), P.twist())


def make_case(ns=6, rows=36, ncp=6, ncp_span=3):
    case = rotor_case(radius=0.8, chord=0.2, blades=2, pitch=math.radians(45.0), omega=10.0,
                      advance_ratio=0.313, flow="axial", nc=2, ns=ns, harmonics=2, rows=rows,
                      dt=2 * math.pi / 10.0 / 36)
    shape = fduvlm.WakeShape.prescribed("cylindrical", ("Dr", "ca"), ncp=ncp, ncp_span=ncp_span)
    return case.replace(wake_shape=shape)


def build(case, maxiter=30, recorder=None, fd=False):
    prob = om.Problem(reports=False)
    prob.model.add_subsystem("uvlm", UVLMGroup(case=case, parameters=PARAMS), promotes=["*"])
    ref = fduvlm.solve_case(case)
    cp0, ct0 = float(ref.mean["CP"]), float(ref.mean["CT"])
    J0 = float(fduvlm.wake_objective(case, ref))
    prob.model.add_subsystem("design_objective", om.ExecComp(
        "f = CP_mean / cp0 + wake_objective / j0", cp0={"val": cp0, "units": None},
        j0={"val": J0}), promotes=["*"])
    prob.driver = om.ScipyOptimizeDriver(optimizer="SLSQP", maxiter=maxiter, tol=1e-7,
                                         disp=False)
    if recorder is not None:
        prob.driver.add_recorder(recorder)
        prob.driver.recording_options["includes"] = ["CT_mean", "CP_mean", "wake_objective"]
    prob.model.add_design_var("pitch", lower=math.radians(30), upper=math.radians(80),
                              units="rad")
    prob.model.add_design_var("twist", lower=math.radians(-50), upper=math.radians(10),
                              units="rad")
    prob.model.add_design_var("wake_cp", lower=-2.0, upper=3.0)
    prob.model.add_objective("f")
    prob.model.add_constraint("CT_mean", equals=ct0)
    if fd:
        prob.model.approx_totals(method="fd", step=1e-6, form="forward")
    prob.setup(mode="rev")
    return prob, dict(CP0=cp0, J0=J0, CT0=ct0)


def timed(fn, repeat=3):
    fn()  # compile / warm
    t0 = time.perf_counter()
    for _ in range(repeat):
        fn()
    return (time.perf_counter() - t0) / repeat


def derivative_cost(case):
    """Adjoint (reverse) totals vs forward finite differences, same problem, same point."""
    out = {}
    for method in ("adjoint", "fd"):
        prob, _ = build(case, fd=method == "fd")
        prob.run_model()
        t_run = timed(prob.run_model)
        t_tot = timed(prob.compute_totals, repeat=1 if method == "fd" else 3)
        out[method] = dict(run_model_s=t_run, totals_s=t_tot, ratio=t_tot / t_run,
                           totals=prob.compute_totals())
    a, f = out["adjoint"]["totals"], out["fd"]["totals"]
    err = max(float(np.max(np.abs(a[k] - f[k])) / max(np.max(np.abs(a[k])), 1e-12)) for k in a)
    return {m: {k: v for k, v in d.items() if k != "totals"} for m, d in out.items()}, err


def shaped(case, prob):
    c = P.apply(case, PARAMS, [prob["pitch"], prob["twist"]])
    return c.replace(wake_shape=c.wake_shape.with_free_vector(np.asarray(prob["wake_cp"])))


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--out", default="mdo_rotor_out")
    p.add_argument("--maxiter", type=int, default=30)
    args = p.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    case = make_case()
    rec = om.SqliteRecorder(str(out / "mdo_rotor.sql"))
    prob, ref = build(case, args.maxiter, rec)
    prob.final_setup()
    om.n2(prob, outfile=str(out / "n2.html"), show_browser=False,
           display_in_notebook=False)
    n2_picture(prob, out / "n2.png")
    prob.run_model()
    before = fduvlm.solve(shaped(case, prob), "start (prescribed wake)")
    t0 = time.perf_counter()
    result = prob.run_driver()
    wall = time.perf_counter() - t0
    prob.cleanup()
    after_case = shaped(case, prob)
    after = fduvlm.solve(after_case, "optimum")
    fixed_design = fduvlm.solve(shaped(case, prob).replace(wake_shape=None),
                                "optimum blade, prescribed wake")
    J_after = float(fduvlm.wake_objective(after_case, fduvlm.solve_case(after_case)))
    cr = om.CaseReader(str(out / "mdo_rotor.sql"))
    hist = [(float(c["CP_mean"][0]), float(c["CT_mean"][0]), float(c["wake_objective"][0]))
            for c in (cr.get_case(i) for i in cr.list_cases("driver", out_stream=None))]

    # before/after plots
    t = np.linspace(0, 2 * math.pi / case.omega, 200)
    plot_series([("start", t, before.coefficient("CT", t), "-"),
                 ("optimum", t, after.coefficient("CT", t), "-"),
                 ("optimum blade, prescribed wake", t, fixed_design.coefficient("CT", t), "--")],
                out / "ct.png", "CT", "t (s)", "thrust coefficient over one revolution")
    r = np.linspace(0.2, 1.0, 50)
    plot_series([("start", r, np.degrees(ref_pitch(0.25 * math.pi, 0.0, r)), "-"),
                 ("optimum", r, np.degrees(ref_pitch(prob["pitch"][0], prob["twist"][0], r)),
                  "-")], out / "pitch.png", "blade pitch (deg)", "r / R", "blade pitch")
    plot_series([("CP_mean / CP_0", np.arange(len(hist)), [h[0] / ref["CP0"] for h in hist],
                  "o-"),
                 ("J_wake / J_0", np.arange(len(hist)), [h[2] / ref["J0"] for h in hist], "s-"),
                 ("CT_mean / CT_0", np.arange(len(hist)), [h[1] / ref["CT0"] for h in hist],
                  "^-")], out / "history.png", "relative value", "driver iteration",
                "SLSQP history (from the case recorder)")
    plot_wakes([("start", before), ("optimum", after)], out / "wakes.png")
    cost, err = derivative_cost(case)
    summary = {
        "success": bool(result.success), "exit_status": str(result.exit_status),
        "driver_wall_s": wall, "driver_iterations": int(result.iter_count),
        "recorded_cases": len(hist),
        "pitch_deg": [45.0, math.degrees(prob["pitch"][0])],
        "twist_deg": [0.0, math.degrees(prob["twist"][0])],
        "CT_mean": [before.mean["CT"], after.mean["CT"]],
        "CP_mean": [before.mean["CP"], after.mean["CP"]],
        "CP_mean_optimum_blade_prescribed_wake": fixed_design.mean["CP"],
        "wake_objective": [ref["J0"], J_after],
        "n_design_variables": int(2 + case.wake_shape.n_free()),
        "derivative_cost": cost, "adjoint_vs_fd_max_rel_diff": err,
    }
    (out / "summary.json").write_text(json.dumps(summary, indent=2, default=float))
    print(json.dumps(summary, indent=2, default=float))


def ref_pitch(pitch, twist, r):
    """Blade pitch along r/R (linear twist from root to tip: RotorBlade)."""
    return pitch + twist * (r - 0.2) / 0.8


if __name__ == "__main__":
    main()
