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


def _proximity_by_every_pair(case, res):
    """Theory 3.2a's distance taken literally: at each instance, every panel centre and
    every load point of a non-zero-length bound segment against every wake filament but the
    trailing-edge line, a trailing leg not against its own surface's load points on the
    trailing edge; every pair evaluated (no search)."""
    from fduvlm.api import _extent, _touching
    from fduvlm.core.bound_mesh import surface_load_fractions
    from fduvlm.core.lattice import grid_centroids, grid_segments

    best = (np.inf,)
    for i in range(res.time.size):
        pts = []  # (point, surface, on its trailing edge)
        for k, R in enumerate(res.bound_nodes):
            R = np.asarray(R[i:i + 1], float)
            a, b = grid_segments(R)
            ext = _extent(R)
            fr = np.asarray(surface_load_fractions(case.surfaces[k]), float)[:, None]
            te = _touching(a, b, R[:, -1], 1e-9 * ext)[0]
            seg = np.linalg.norm(b - a, axis=-1)[0] > 1e-9 * ext[0]
            pts += [(c, k, False) for c in grid_centroids(R).reshape(-1, 3)]
            pts += [(x, k, bool(t)) for x, t, ok in zip((a + fr * (b - a))[0], te, seg,
                                                               strict=True) if ok]
        for k, W in enumerate(res.wake_nodes):
            W = np.asarray(W[i:i + 1], float)
            a, b = grid_segments(W)
            leg = _touching(a, b, W[:, 0], 1e-12 * _extent(W))[0]
            a, b, leg = a[0, W.shape[2] - 1:], b[0, W.shape[2] - 1:], leg[W.shape[2] - 1:]
            x = np.array([q[0] for q in pts])  # not row 0's spanwise segments: the TE line
            own = np.array([q[1] for q in pts])
            on_te = np.array([q[2] for q in pts])
            ab = b - a
            t = np.clip(np.einsum("esk,sk->es", x[:, None] - a[None], ab)
                        / np.maximum(np.einsum("sk,sk->s", ab, ab), 1e-300), 0, 1)
            d = np.linalg.norm(x[:, None] - (a[None] + t[..., None] * ab[None]), axis=-1)
            d[(on_te & (own == k))[:, None] & leg[None]] = np.inf  # its own corners
            e, j = np.unravel_index(int(np.argmin(d)), d.shape)
            if d[e, j] < best[0]:
                best = (float(d[e, j]), i, case.surfaces[k].name,
                        case.surfaces[own[e]].name)
    return best


def test_proximity_check_equals_every_pair():
    """The proximity check's search (boxes bounding the pairs of each instance, theory 3.2a)
    finds the distance of the definition taken pair by pair: on a tandem whose wake runs
    through the tail, a two-blade rotor in edgewise flight (each blade's wake against both),
    an elliptic wing (pointed tips: zero-length segments; the horseshoe corners left out) and
    a larger edgewise rotor, whose candidates are measured through leaf boxes."""
    from fduvlm.api import wake_proximity
    from fduvlm.cases import rotor_case

    wing = f.Wing(span=4.0, root_chord=1.0, nc=2, ns=4, name="wing")
    tail = f.Wing(span=4.0, root_chord=1.0, nc=2, ns=4, origin=(3.0, 0.0, 0.0), name="tail")
    cases = [
        f.Case((f.Surface(wing, name="wing"), f.Surface(tail, name="tail")),
               f.Flow((10.0, 0.0, 0.0))),
        rotor_case(nc=1, ns=4, harmonics=1, flow="edgewise", advance_ratio=0.1, rows=24,
                   far_rows=0),
        f.Case((f.Surface(f.Wing(span=4.0, root_chord=1.0, nc=2, ns=6, planform="elliptic",
                                 spacing_span="cosine")),), f.Flow((10.0, 0.0, 1.0))),
        # the benchmarks' edgewise rotor: enough candidate pairs for the leaf boxes
        rotor_case(radius=1.0, chord=0.1, blades=2, pitch=0.2, omega=20.0,
                   advance_ratio=0.2, flow="edgewise", nc=2, ns=8, harmonics=4, rows=54,
                   dt=2 * math.pi / 20 / 27, inflow="freestream"),
    ]
    import warnings

    for case in cases:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # the tandem is flagged: it is
            res = f.solve(case, validate=False)
        got = wake_proximity(case, res)
        d, i, wake_of, near = _proximity_by_every_pair(case, res)
        assert got["distance_m"] == pytest.approx(d, rel=1e-12, abs=1e-15), (got, d)
        if d > 1e-12:  # the place, where it is the only nearest pair
            assert (got["instance"], got["wake_of"], got["near"]) == (i, wake_of, near), got
