"""Where the spanwise collocation point belongs on a cosine-spaced lattice: a convergence
study (theory eq. 4.7a, docs/choosing.md).

Two steady wings, lift coefficient and span efficiency e = CL^2 / (pi AR CD) against the
number of spanwise panels (12 to 192 over the span):
  * AVL's "simple wing" (VortexLattice.jl's AVL runs 1 and 2: span 15 m, chords 2.2/1.8 m,
    leading edge swept 0.4 m, 1 chordwise panel, 3 deg between chord and flow), with AVL's
    CL beside it;
  * a rectangular wing of aspect ratio 6 (4 chordwise panels, alpha 0.05 rad).
Spacings: uniform; cosine over the span with the collocation point at each panel's geometric
mid-span (the rule before eq. 4.7a; built as a MeshGeometry from the same nodes, which is
collocated at mid-span); cosine with the collocation point at the spacing parameter's
midpoint (eq. 4.7a, the default now); cosine over each half span ("cosine-halves", AVL's
Sspace = 1 with YDUPLICATE). Each column's limit is estimated by Richardson extrapolation
of its two finest meshes at the order the three finest show.

Run: python examples/spanwise_collocation.py [--quick]
(``--quick`` or FDUVLM_EXAMPLE_QUICK=1: 12 and 24 panels only, for the tests)
"""

import argparse
import math
import os

import numpy as np

import fduvlm as f

AVL_CL = {"uniform": 0.24324, "cosine-halves": 0.23744}  # AVL runs 1 and 2, ns = 12 per half


def avl_wing(ns, spacing):
    return f.Wing(span=15.0, root_chord=2.2, tip_chord=1.8, sweep=math.atan(0.4 / 7.5), nc=1,
                  ns=ns, spacing_span=spacing), math.radians(3.0), f.Reference(30.0, 2.0, 15.0)


def rect_wing(ns, spacing):
    w = f.Wing(span=6.0, root_chord=1.0, nc=4, ns=ns, spacing_span=spacing)
    return w, 0.05, f.Reference(6.0, 1.0, 6.0)


def solve(make, ns, variant):
    spacing = "cosine" if variant == "cosine, mid-span" else variant
    wing, alpha, ref = make(ns, spacing)
    geometry = f.MeshGeometry.from_array(np.asarray(wing.nodes())) \
        if variant == "cosine, mid-span" else wing
    case = f.Case((f.Surface(geometry),), f.Flow((math.cos(alpha), 0.0, math.sin(alpha)), 1.0),
                  ref, harmonics=0, wake_rows=1, dt=400.0 * ref.span)
    s = f.solve_case(case)
    CL, CD = float(s.mean["CL"]), float(s.mean["CD"])
    AR = ref.span**2 / ref.area
    return CL, CL**2 / (math.pi * AR * CD)


def richardson(values):
    """Limit from the last two values at the observed order of the last three (mesh doubling)."""
    if len(values) < 3:
        return float("nan"), float("nan")
    a, b, c = values[-3:]
    if (b - a) == 0 or (c - b) / (b - a) <= 0:
        return c, float("nan")
    p = math.log2((b - a) / (c - b))
    return c + (c - b) / (2**p - 1), p


VARIANTS = ("uniform", "cosine, mid-span", "cosine", "cosine-halves")


def study(make, meshes):
    table = {v: [solve(make, n, v) for n in meshes] for v in VARIANTS}
    return table


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true",
                   default=bool(os.environ.get("FDUVLM_EXAMPLE_QUICK")))
    args = p.parse_args(argv)
    meshes = (12, 24) if args.quick else (12, 24, 48, 96, 192)
    out = {}
    for name, make in (("AVL simple wing (AR 7.5, taper 0.82)", avl_wing),
                       ("rectangular wing, AR 6", rect_wing)):
        table = study(make, meshes)
        out[name] = table
        print(f"\n{name}: CL (e) against spanwise panels over the span")
        print("  panels  " + "  ".join(f"{v:>22s}" for v in VARIANTS))
        for k, n in enumerate(meshes):
            print(f"  {n:6d}  " + "  ".join(f"{table[v][k][0]:.6f} ({table[v][k][1]:.4f})"
                                              .rjust(22) for v in VARIANTS))
        lims = {v: richardson([c for c, _ in table[v]]) for v in VARIANTS}
        print("  limit   " + "  ".join(f"{lims[v][0]:.6f} (p {lims[v][1]:.2f})".rjust(22)
                                        for v in VARIANTS))
        best = lims["cosine"][0]
        if math.isfinite(best):
            for k, n in enumerate(meshes):
                print(f"  error at {n:3d} panels vs the cosine limit: " + "  ".join(
                    f"{v} {100 * (table[v][k][0] / best - 1):+.3f}%" for v in VARIANTS))
        if make is avl_wing and 24 in meshes:
            k = meshes.index(24)
            for v, ref in AVL_CL.items():
                print(f"  AVL ({v}, 12 per half): CL {ref:.5f}; fduvlm {table[v][k][0]:.5f} "
                      f"({100 * (table[v][k][0] / ref - 1):+.3f}%)")
    return out


if __name__ == "__main__":
    main()
