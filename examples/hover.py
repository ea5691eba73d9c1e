"""A 2-blade rotor in hover (theory sec. 15): the wake models against each other, against
blade-element momentum theory and against Landgrebe's tip-vortex geometry.

Rotor: 2 untwisted blades, R = 1 m, c = 0.1 m, root cut-out 0.2 R, Omega = 20 rad/s, 2 x 8
panels per blade, N = 0 (hover is steady in the rotating frame), 10 deg of azimuth a step.
For collective pitch 4, 8 and 12 deg it solves the default wake (Landgrebe's, built for the
thrust it gives, with 10 revolutions of far wake) with 2 and 12 revolutions of near wake, the
momentum wake, and the freestream (in-plane) wake the code used before; it prints CT against
BEMT with Prandtl's tip loss (theory 10.5) and writes a side view of the wakes and CT(theta).

Run: python examples/hover.py [--out DIR]
"""

import argparse
import math
import time
from pathlib import Path

import numpy as np

import fduvlm as f
from fduvlm.analytic import bemt_thrust_coefficient
from fduvlm.cases import rotor_case
from fduvlm.io.plots import plot_series, plot_wakes

OMEGA = 20.0
DT = 2 * math.pi / OMEGA / 36


def hover(theta_deg, revs=2, **kw):
    return rotor_case(radius=1.0, chord=0.1, blades=2, pitch=math.radians(theta_deg),
                      omega=OMEGA, advance_ratio=0.0, nc=2, ns=8, harmonics=0, rows=36 * revs,
                      dt=DT, **kw)


def tip_radius(res, age_rows):
    """Radius of blade 0's tip node at a wake age of ``age_rows`` steps (instance 0)."""
    X = res.wake_nodes[0][0]  # [rows+1, ns+1, 3]
    return float(np.hypot(X[age_rows, -1, 0], X[age_rows, -1, 1]))


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--out", default="hover_out")
    args = p.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    thetas = (4.0, 8.0, 12.0)
    rows = {k: [] for k in ("landgrebe 2 rev", "landgrebe 12 rev", "momentum 2 rev",
                            "freestream 2 rev", "freestream 12 rev", "BEMT")}
    shown = {}
    print(f"{'theta':>6} " + " ".join(f"{k:>18}" for k in rows))
    for th in thetas:
        t0 = time.perf_counter()
        runs = {
            "landgrebe 2 rev": f.solve(hover(th)),
            "landgrebe 12 rev": f.solve(hover(th, 12)),
            "momentum 2 rev": f.solve(hover(th, inflow="momentum")),
            "freestream 2 rev": f.solve(hover(th, inflow="freestream")),
            "freestream 12 rev": f.solve(hover(th, 12, inflow="freestream")),
        }
        for k, r in runs.items():
            rows[k].append(r.mean["CT"])
        rows["BEMT"].append(bemt_thrust_coefficient(math.radians(th), 2, 0.1))
        print(f"{th:6.1f} " + " ".join(f"{rows[k][-1]:18.5e}" for k in rows)
              + f"   ({time.perf_counter() - t0:.1f} s)", flush=True)
        if th == 8.0:
            shown = runs
    r = shown["landgrebe 2 rev"]
    ct = r.mean["CT"]
    A, lam = 0.78, 0.145 + 27 * ct
    print(f"\ntheta 8 deg: tip-vortex radius at psi = 2 pi (36 rows): "
          f"{tip_radius(r, 36):.4f} R (Landgrebe A + (1 - A) exp(-2 pi Lambda) = "
          f"{A + (1 - A) * math.exp(-2 * math.pi * lam):.4f} R), figure of merit "
          f"{r.extra['performance']['figure_of_merit']:.3f}")
    print("wake length 2 -> 12 revolutions changes CT by: Landgrebe "
          + ", ".join(f"{100 * (b / a - 1):+.2f}%" for a, b in
                      zip(rows["landgrebe 2 rev"], rows["landgrebe 12 rev"], strict=True))
          + "; freestream "
          + ", ".join(f"{100 * (b / a - 1):+.1f}%" for a, b in
                      zip(rows["freestream 2 rev"], rows["freestream 12 rev"], strict=True)))
    plot_series([(k, thetas, v, "o-") for k, v in rows.items() if "12" not in k],
                out / "hover_ct.png", "CT", "collective pitch (deg)",
                "2-blade hover rotor: CT by wake model")
    plot_wakes([(k, shown[k]) for k in ("landgrebe 2 rev", "momentum 2 rev",
                                        "freestream 2 rev")],
               out / "hover_wakes.png", title="hover, theta 8 deg: wake models")
    print(f"wrote {out / 'hover_ct.png'}, {out / 'hover_wakes.png'}")


if __name__ == "__main__":
    main()
