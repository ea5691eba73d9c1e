"""Steady limit (N = 0, no motion): the steady VLM."""

import math

import jax
import numpy as np
import pytest

import fduvlm as f
from fduvlm.analytic import elliptic_lift_slope, helmbold_lift_slope, lifting_line_lift_slope
from fduvlm.core.geometry import rotate


def steady(wing, alpha_flow=0.0, velocity=1.0):
    S = float(wing.area)
    v = (velocity * math.cos(alpha_flow), 0.0, velocity * math.sin(alpha_flow))
    case = f.Case((f.Surface(wing),), f.Flow(v, 1.0),
                  f.Reference(S, S / float(wing.span), float(wing.span)), harmonics=0,
                  wake_rows=1, dt=400.0 * float(wing.span) / velocity)
    return jax.jit(f.solve_case)(case)


@pytest.mark.slow
def test_elliptic_wing_converges_to_lifting_line_and_unit_efficiency():
    AR, alpha = 20.0, 0.02
    b = AR * math.pi / 4
    slopes, effs = [], []
    for nc, ns in [(2, 16), (4, 32), (6, 48)]:
        w = f.Wing(span=b, root_chord=1.0, incidence=alpha, nc=nc, ns=ns, planform="elliptic",
                   spacing_span="cosine")
        s = steady(w)
        CL, CD = float(s.mean["CL"]), float(s.mean["CD"])
        slopes.append(CL / alpha)
        effs.append(CL**2 / (math.pi * AR * CD))
    ll = elliptic_lift_slope(AR)
    assert abs(slopes[-1] / ll - 1) < 0.02, slopes
    # the lifting-surface slope lies below lifting line and within 1% of Helmbold's (the
    # lattice converges to 5.645 from below, 0.7% under Helmbold's 5.686, with the
    # collocation of eq. 4.7a; 5.637 at 6 x 48)
    assert helmbold_lift_slope(AR) * 0.99 < slopes[-1] < ll
    assert slopes[0] < slopes[1] < slopes[2]
    # span efficiency within 1% of 1 on every lattice: with the loads at the strips'
    # collocation fraction (eq. 8.1a) 0.9998, 1.0037, 1.0055; at the segments' geometric
    # midpoints it was 1.067, 1.039, 1.029 (first-order convergence from above)
    assert all(abs(e - 1) < 0.01 for e in effs), effs


def test_rectangular_wing_converges_to_lifting_line():
    AR, alpha = 20.0, 0.02
    vals = []
    for nc, ns in [(2, 12), (4, 24), (6, 36)]:
        w = f.Wing(span=AR, root_chord=1.0, incidence=alpha, nc=nc, ns=ns, spacing_span="cosine")
        vals.append(float(steady(w).mean["CL"]) / alpha)
    ll = lifting_line_lift_slope(AR)
    # below lifting line, within 3%: the converged lattice sits 2.0% under it at AR 20 (the
    # lifting-surface correction; 5.433 against 5.544 at 6 x 36)
    assert 0.97 < vals[-1] / ll < 1.0, (vals, ll)
    d1, d2 = abs(vals[1] - vals[0]), abs(vals[2] - vals[1])
    assert d2 < d1  # converging with refinement


def test_low_aspect_ratio_below_lifting_line():
    w = f.Wing(span=4.0, root_chord=1.0, incidence=0.05, nc=6, ns=24, spacing_span="cosine")
    slope = float(steady(w).mean["CL"]) / 0.05
    assert 0.85 * lifting_line_lift_slope(4.0) < slope < lifting_line_lift_slope(4.0)


def test_symmetric_wing_has_mirror_symmetric_circulation():
    w = f.Wing(span=6.0, root_chord=1.0, tip_chord=0.6, sweep=0.3, dihedral=0.1, twist=-0.05,
               incidence=0.08, nc=3, ns=10, spacing_span="cosine")
    s = steady(w)
    G = np.asarray(s.gamma[0]).reshape(3, 10)
    np.testing.assert_allclose(G, G[:, ::-1], rtol=1e-10, atol=1e-13)
    assert abs(float(s.mean["CY"])) < 1e-12 and float(s.mean["CL"]) > 0


def test_translating_and_rotating_the_whole_case_changes_no_coefficient():
    w = f.Wing(span=5.0, root_chord=1.0, tip_chord=0.7, sweep=0.2, incidence=0.06, nc=3, ns=8)
    X = w.nodes()
    pl = f.Plunge(0.1, (0.0, 0.0, 1.0))
    ref = f.Reference(float(w.area), 0.85, 5.0, (0.25, 0.0, 0.0), (0.0, 0.0, 1.0))
    base = f.Case((f.Surface(f.MeshGeometry.from_array(X), pl),), f.Flow((2.0, 0.0, 0.0), 1.2),
                  ref, omega=1.5, dt=0.1, harmonics=1, wake_rows=20)
    s0 = jax.jit(f.solve_case)(base)
    axis = np.array([0.3, 1.0, -0.4])
    ang = 0.7
    shift = np.array([3.0, -2.0, 5.0])

    def tr(v, point=True):
        out = np.asarray(rotate(np.asarray(v, float), axis, ang))
        return out + shift if point else out

    moved = f.Case(
        (f.Surface(f.MeshGeometry.from_array(tr(np.asarray(X))),
                   f.Plunge(0.1, tuple(tr([0.0, 0.0, 1.0], False)))),),
        f.Flow(tuple(tr([2.0, 0.0, 0.0], False)), 1.2),
        f.Reference(float(w.area), 0.85, 5.0, tuple(tr([0.25, 0.0, 0.0])),
                    tuple(tr([0.0, 0.0, 1.0], False))),
        omega=1.5, dt=0.1, harmonics=1, wake_rows=20)
    s1 = jax.jit(f.solve_case)(moved)
    for k in s0.coefficients:
        np.testing.assert_allclose(s1.coefficients[k], s0.coefficients[k], rtol=1e-9,
                                   atol=1e-12)


def test_near_field_induced_drag_converges_with_the_lift():
    """Loads at the strips' collocation fraction (eq. 8.1a): the span efficiency of a
    rectangular AR-8 wing from its near-field drag is 0.9706 at 8 cosine panels and 0.9725 at
    32 (below 1, as Munk's theorem requires of a planar wing; at the segments' geometric
    midpoints it was 1.140 and 1.016: first order, from above); uniform spacing keeps the
    midpoint."""
    from fduvlm.core.bound_mesh import surface_load_fractions

    effs = {}
    for ns in (8, 32):
        w = f.Wing(span=8.0, root_chord=1.0, incidence=0.05, nc=2, ns=ns,
                   spacing_span="cosine")
        s = steady(w)
        CL, CD = float(s.mean["CL"]), float(s.mean["CD"])
        effs[ns] = CL**2 / (math.pi * 8.0 * CD)
    assert abs(effs[8] / effs[32] - 1) < 0.005, effs
    assert 0.95 < effs[32] < 1.0, effs
    uniform = f.Surface(f.Wing(nc=2, ns=6))
    assert np.all(surface_load_fractions(uniform) == 0.5)
    cosine = surface_load_fractions(f.Surface(f.Wing(nc=2, ns=6, spacing_span="cosine")))
    np.testing.assert_allclose(cosine[:6], f.Wing(ns=6, spacing_span="cosine").span_fractions())
    assert np.all(cosine[3 * 6:] == 0.5) and abs(cosine[0] - 0.5) > 0.01  # chordwise: mid


def test_proximity_check_flags_a_wake_through_another_surface_not_the_lattices_own_corners():
    """Theory 3.2a: the built-in elliptic wing's narrow tip panel puts a bound trailing-edge
    segment's load point 3.0 core radii from the trailing leg leaving its own end (the
    horseshoe corner every lattice loads at): not flagged (5.9 core radii to the nearest other
    filament). A tail in the plane of a wing's flat wake, on the same span stations, has the
    wing's trailing legs on its own chordwise segments: flagged, naming both."""
    import warnings

    from fduvlm.cases import load_case
    from fduvlm.cases.builtin import builtin_case_path

    case, _ = load_case(builtin_case_path("elliptic_wing"))
    prox = f.solve(case).extra["proximity"]
    assert not prox["flagged"] and prox["core_radii"] > 5.0, prox
    wing = f.Wing(span=4.0, root_chord=1.0, nc=2, ns=4, name="wing")
    tail = f.Wing(span=4.0, root_chord=1.0, nc=2, ns=4, origin=(3.0, 0.0, 0.0), name="tail")
    tandem = f.Case((f.Surface(wing, name="wing"), f.Surface(tail, name="tail")),
                    f.Flow((10.0, 0.0, 0.0)))
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        prox = f.solve(tandem).extra["proximity"]
    assert prox["flagged"] and prox["wake_of"] == "wing" and prox["near"] == "tail", prox
    assert prox["distance_m"] < 1e-9
    assert any("passes" in str(x.message) for x in w)
