"""Steady wings against lifting-line theory (a tutorial of the documentation).

Lift slopes of an elliptic and a rectangular wing, AR = 4 to 20, on refined lattices, beside
Prandtl's lifting line (elliptic: 2 pi AR / (AR + 2); rectangular: Glauert's Fourier
solution) and Helmbold's low-aspect-ratio formula; the span efficiency CL^2 / (pi AR CD) of
the elliptic wing. Writes steady_wing.png.

Run: python examples/steady_wing.py [--out DIR] [--quick]
(``--quick`` or FDUVLM_EXAMPLE_QUICK=1: two aspect ratios on coarse lattices, for the tests)
"""

import argparse
import math
import os
from pathlib import Path

import fduvlm as f
from fduvlm.analytic import elliptic_lift_slope, helmbold_lift_slope, lifting_line_lift_slope
from fduvlm.cases import steady_wing_case

ALPHA = 0.02  # rad


def lift_slope(AR, planform, nc, ns):
    """``(CL / alpha, span efficiency)`` of a wing of aspect ratio AR (root chord 1 m)."""
    span = AR * math.pi / 4 if planform == "elliptic" else AR
    case = steady_wing_case(span=span, chord=1.0, alpha=ALPHA, nc=nc, ns=ns,
                            planform=planform, spacing_span="cosine")
    r = f.solve(case, f"{planform} AR {AR:g}")
    CL, CD = float(r.mean["CL"]), float(r.mean["CD"])
    return CL / ALPHA, CL**2 / (math.pi * AR * CD)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", default="steady_wing_out")
    p.add_argument("--quick", action="store_true", default=bool(os.environ.get(
        "FDUVLM_EXAMPLE_QUICK")))
    args = p.parse_args(argv)
    ars = (4.0, 20.0) if args.quick else (4.0, 6.0, 10.0, 20.0)
    nc, ns = (2, 12) if args.quick else (6, 40)
    rows = []
    print(f"{'planform':>11} {'AR':>5} {'CL_a fduvlm':>12} {'lifting line':>13} "
          f"{'Helmbold':>9} {'fduvlm/LL':>10} {'e':>7}")
    for planform in ("elliptic", "trapezoid"):
        for AR in ars:
            slope, e = lift_slope(AR, planform, nc, ns)
            ll = (elliptic_lift_slope(AR) if planform == "elliptic"
                  else lifting_line_lift_slope(AR))
            rows.append((planform, AR, slope, ll, helmbold_lift_slope(AR), e))
            print(f"{planform:>11} {AR:5.1f} {slope:12.4f} {ll:13.4f} "
                  f"{helmbold_lift_slope(AR):9.4f} {slope / ll:10.4f} {e:7.4f}")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    from fduvlm.io.plots import plot_series

    series = []
    for k, planform in enumerate(("elliptic", "trapezoid")):
        rs = [r for r in rows if r[0] == planform]
        series.append((f"fduvlm, {planform}", [r[1] for r in rs], [r[2] for r in rs],
                       f"C{k}o"))
        series.append((f"lifting line, {planform}", [r[1] for r in rs], [r[3] for r in rs],
                       f"C{k}--"))
    series.append(("Helmbold", [r[1] for r in rows[:len(ars)]],
                   [r[4] for r in rows[:len(ars)]], "k:"))
    path = plot_series(series, out / "steady_wing.png", "lift slope CL_alpha (1/rad)",
                       "aspect ratio", f"steady wings, {nc} x {ns} panels")
    print(f"wrote {path}")
    return rows


if __name__ == "__main__":
    main()
