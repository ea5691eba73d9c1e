"""Peer values: AVL on the "simple wing" of VortexLattice.jl's AVL suite (test/avl, runs 1-3:
simplewing1.avl / simplewing2.avl; Sref 30, Cref 2, Bref 15, Xref 0.5; 12 spanwise panels
per half, 1 chordwise; the sections' 2 deg incidence plus the flow's alpha is modelled as a
flat lattice with the flow at the sum, as AVL tilts normals only)."""

import math

import pytest

import fduvlm as f

# (spacing, alpha + incidence in deg, AVL CLtot, AVL Cmtot, tolerance on CL)
AVL = [
    ("uniform", 3.0, 0.24324, -0.02252, 1e-3),        # run 1
    ("cosine-halves", 3.0, 0.23744, -0.02165, 1e-3),  # run 2 (AVL Sspace = 1)
    # run 3: at 10 deg AVL's wake trails along x and fduvlm's along the flow
    ("uniform", 10.0, 0.80348, -0.07399, 5e-3),
]


def simple_wing(spacing, alpha_deg):
    w = f.Wing(span=15.0, root_chord=2.2, tip_chord=1.8, sweep=math.atan(0.4 / 7.5), nc=1, ns=24,
               spacing_span=spacing)
    a = math.radians(alpha_deg)
    case = f.Case((f.Surface(w),), f.Flow((math.cos(a), 0.0, math.sin(a)), 1.0),
                  f.Reference(30.0, 2.0, 15.0, point=(0.5, 0.0, 0.0)), harmonics=0,
                  wake_rows=1, dt=400.0 * 15.0)
    return f.solve_case(case)


@pytest.mark.parametrize("spacing,alpha,cl,cm,tol", AVL)
def test_simple_wing_matches_avl(spacing, alpha, cl, cm, tol):
    s = simple_wing(spacing, alpha)
    CL, Cm = float(s.mean["CL"]), float(s.mean["Cm"])
    assert abs(CL / cl - 1) < tol, (CL, cl)
    assert abs(Cm / cm - 1) < 0.01, (Cm, cm)


def test_cosine_spacing_collocated_at_the_parametric_midpoint_converges_fast():
    """Eq. 4.7a (examples/spanwise_collocation.py): cosine-spaced, 12 panels over the span are
    within 0.2% of 96; uniform spacing and cosine collocated at the geometric mid-span are
    4-5% high at 12 and first order. Rectangular AR 6 wing, 2 x ns panels (cosine-halves at
    12 per half: the AVL run-2 test above)."""

    def cl(ns, spacing, mid=False):
        w = f.Wing(span=6.0, root_chord=1.0, nc=2, ns=ns, spacing_span=spacing)
        g = f.MeshGeometry.from_array(w.nodes()) if mid else w
        case = f.Case((f.Surface(g),), f.Flow((1.0, 0.0, 0.0), 1.0), f.Reference(6.0, 1.0, 6.0),
                      harmonics=0, wake_rows=1, dt=2400.0)
        return float(f.solve_case(case.replace(flow=f.Flow((math.cos(0.05), 0.0,
                                                             math.sin(0.05)), 1.0))).mean["CL"])

    fine = cl(96, "cosine")
    assert abs(cl(12, "cosine") / fine - 1) < 2e-3
    for coarse in (cl(12, "uniform"), cl(12, "cosine", mid=True)):
        assert 0.03 < coarse / fine - 1 < 0.06
