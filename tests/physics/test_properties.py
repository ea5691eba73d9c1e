"""Property-based checks over random valid wings and rotors (issue 16), with hypothesis.

The sizes come in small fixed buckets (panels, harmonics, wake rows and step fixed per
bucket) so that every example of a bucket shares one compiled solve; only the values vary.
What must hold for every example: finite outputs; mirror symmetry (a symmetric wing at zero
sideslip has no side force and a symmetric circulation, a mirrored sideslip mirrors the side
force); rigid-motion invariance (the same case translated and rotated as a whole, given as a
user mesh, gives the same coefficients); smoothness of the coefficients in a continuous
parameter where the wake proximity check (theory 3.2a) is clean; and the blades of a rotor
steady in its rotating frame carry equal loads. Examples are derandomised (the same ones
every run) so that a failure reproduces."""

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, example, given, settings
from hypothesis import strategies as st

import fduvlm as f
from fduvlm.cases import rotor_case

pytestmark = pytest.mark.slow

SETTINGS = settings(max_examples=12, deadline=None, derandomize=True, database=None,
                    suppress_health_check=[HealthCheck.too_slow])
NC, NS = 2, 6  # the wing bucket

wings = st.fixed_dictionaries({
    "span": st.floats(2.0, 12.0), "root_chord": st.floats(0.4, 2.0),
    "taper": st.floats(0.3, 1.0), "sweep": st.floats(-0.4, 0.4),
    "dihedral": st.floats(-0.15, 0.15), "incidence": st.floats(-0.12, 0.12),
    "twist": st.floats(-0.08, 0.08), "speed": st.floats(5.0, 60.0),
    "density": st.floats(0.4, 1.3),
})


# a wing at zero lift (no incidence, twist or camber): every load is round-off, which the
# tolerances must measure against the flow's own scales, not against the loads
ZERO_LIFT = {"span": 2.0, "root_chord": 1.0, "taper": 1.0, "sweep": 0.0, "dihedral": 0.125,
             "incidence": 0.0, "twist": 0.0, "speed": 5.0, "density": 1.0}


def _wing(p, **over):
    kw = dict(span=p["span"], root_chord=p["root_chord"],
              tip_chord=p["taper"] * p["root_chord"], sweep=p["sweep"],
              dihedral=p["dihedral"], incidence=p["incidence"], twist=p["twist"], nc=NC,
              ns=NS)
    kw.update(over)
    return f.Wing(**kw)


def _steady(p, velocity=None, **over):
    w = _wing(p, **over)
    v = (p["speed"], 0.0, 0.0) if velocity is None else velocity
    return f.Case((f.Surface(w, f.Steady(), "wing"),), f.Flow(v, p["density"]))


def _solve(case):
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # proximity is checked where it matters
        return f.solve(case)


# Smoothness: the fourth difference of five samples h apart is h^4 f'''' for a smooth f (here
# ~1e-8 f'''' at h = 0.01), while their spread is ~4 h f'; a jump or a kink (the edgewise rotor
# of issue 16 went from CT -0.27 to -120 within 0.003 in advance ratio) makes it of the order
# of the spread itself.
SMOOTH = 1e-5


def _fourth_difference(y):
    return float(y[0] - 4 * y[1] + 6 * y[2] - 4 * y[3] + y[4])


def _finite(r):
    for k, v in r.mean.items():
        assert math.isfinite(v), k
    assert np.all(np.isfinite(r.gamma)) and np.all(np.isfinite(r.force))


@SETTINGS
@given(wings)
@example(ZERO_LIFT)
def test_steady_wings_are_finite_and_mirror_symmetric(p):
    r = _solve(_steady(p))
    _finite(r)
    scale = abs(r.mean["CL"]) + abs(r.mean["CD"]) + 1e-3
    assert abs(r.mean["CY"]) <= 1e-10 * scale
    G = np.asarray(r.surface_gamma[0])[0]  # [nc, ns] at the one instance
    # against the flow's own circulation scale V c (a wing at zero lift has round-off only)
    np.testing.assert_allclose(G, G[:, ::-1], rtol=0, atol=1e-10 * p["speed"] * p["root_chord"])
    # sideslip to either side: the same lift and drag, opposite side force
    beta = 0.1
    v = p["speed"] * np.array([math.cos(beta), math.sin(beta), 0.0])
    a = _solve(_steady(p, velocity=tuple(v)))
    b = _solve(_steady(p, velocity=(v[0], -v[1], v[2])))
    for k in ("CL", "CD"):
        assert b.mean[k] == pytest.approx(a.mean[k], rel=1e-9, abs=1e-12)
    assert b.mean["CY"] == pytest.approx(-a.mean["CY"], rel=1e-9, abs=1e-12)


def _rotation(angles):
    a, b, c = angles
    Rz = np.array([[math.cos(a), -math.sin(a), 0], [math.sin(a), math.cos(a), 0], [0, 0, 1]])
    Ry = np.array([[math.cos(b), 0, math.sin(b)], [0, 1, 0], [-math.sin(b), 0, math.cos(b)]])
    Rx = np.array([[1, 0, 0], [0, math.cos(c), -math.sin(c)], [0, math.sin(c), math.cos(c)]])
    return Rz @ Ry @ Rx


@SETTINGS
@given(wings, st.tuples(*[st.floats(-math.pi, math.pi)] * 3),
       st.tuples(*[st.floats(-50.0, 50.0)] * 3))
@example(ZERO_LIFT, (0.0, 0.0, 1.0), (0.0, 0.0, 0.0))
def test_a_wing_moved_as_a_whole_gives_the_same_coefficients(p, angles, shift):
    """Rotate and translate the lattice, the freestream and the reference together (the
    rotated wing given as a user mesh): every wind-axis coefficient is unchanged."""
    base = _steady(p)
    R, d = _rotation(angles), np.asarray(shift)
    ref = base.reference
    X = np.asarray(base.surfaces[0].geometry.nodes()) @ R.T + d
    moved = f.Case(
        (f.Surface(f.MeshGeometry.from_array(X), f.Steady(), "wing"),),
        f.Flow(tuple(R @ np.asarray(base.flow.velocity)), base.flow.density),
        reference=f.Reference(ref.area, ref.chord, ref.span,
                              tuple(R @ np.asarray(ref.point) + d), tuple(R @ np.asarray(ref.up))),
        dt=base.dt, wake_rows=base.wake_rows)
    a, b = _solve(base), _solve(moved)
    _finite(b)
    scale = abs(a.mean["CL"]) + 1e-3
    for k in ("CL", "CD", "CY", "Cm"):
        assert b.mean[k] == pytest.approx(a.mean[k], abs=1e-9 * scale), k
    qS = 0.5 * p["density"] * p["speed"] ** 2 * ref.area  # the force scale (zero lift: round-off)
    np.testing.assert_allclose(b.force[0], R @ a.force[0], rtol=0, atol=1e-9 * qS)


@SETTINGS
@given(wings)
def test_steady_lift_is_smooth_in_incidence(p):
    """Five incidences 0.01 rad apart: where the wake stays clear of the wing (theory 3.2a),
    the fourth difference of CL is below 1e-5 of its spread (see SMOOTH)."""
    h = 0.01
    al = p["incidence"] + h * np.arange(-2, 3)
    cl = []
    for a in al:
        r = _solve(_steady(p, incidence=float(a)))
        assume(not r.extra["proximity"]["flagged"])
        cl.append(r.mean["CL"])
    cl = np.asarray(cl)
    assert abs(_fourth_difference(cl)) <= SMOOTH * np.ptp(cl)
    assert np.all(np.diff(cl) > 0)  # lift grows with incidence in the linear range


plunges = st.fixed_dictionaries({
    "span": st.floats(3.0, 10.0), "root_chord": st.floats(0.5, 1.5),
    "taper": st.floats(0.5, 1.0), "sweep": st.floats(-0.3, 0.3), "dihedral": st.just(0.0),
    "incidence": st.floats(-0.08, 0.08), "twist": st.just(0.0), "speed": st.floats(5.0, 30.0),
    "density": st.just(1.225), "k": st.floats(0.1, 1.0), "h": st.floats(0.01, 0.1),
})


@SETTINGS
@given(plunges)
def test_plunging_wings_are_finite_and_mirror_symmetric(p):
    """N = 1, 24 steps a period, 36 wake rows: one compiled solve for every example."""
    c = p["root_chord"] * (1 + p["taper"]) / 2
    omega = 2 * p["k"] * p["speed"] / c
    T = 2 * math.pi / omega
    case = f.Case((f.Surface(_wing(p, nc=1, ns=4), f.Plunge(p["h"] * c), "wing"),),
                  f.Flow((p["speed"], 0.0, 0.0), p["density"]), omega=omega, harmonics=1,
                  dt=T / 24, wake_rows=36)
    r = _solve(case)
    _finite(r)
    cl = np.abs(r.coefficients["CL"]).max() + 1e-6
    assert np.abs(r.coefficients["CY"]).max() <= 1e-10 * cl
    G = np.asarray(r.surface_gamma[0])
    np.testing.assert_allclose(G, G[..., ::-1], rtol=0, atol=1e-10 * p["speed"] * c)
    assert r.mean["CPin"] > 0  # a plunging wing takes power from its motion


rotors = st.fixed_dictionaries({
    "radius": st.floats(0.5, 3.0), "chord_ratio": st.floats(0.05, 0.15),
    "pitch": st.floats(0.15, 0.45), "twist": st.floats(-0.25, 0.0),
    "cutout": st.floats(0.1, 0.3), "climb": st.floats(0.08, 0.4),
})


def _rotor(p, blades, **over):
    kw = dict(radius=p["radius"], chord=p["chord_ratio"] * p["radius"], blades=blades,
              pitch=p["pitch"], twist=p["twist"], root_cutout=p["cutout"], omega=20.0,
              advance_ratio=p["climb"], nc=1, ns=4, harmonics=0, inflow="freestream",
              rows=32, dt=2 * math.pi / 20.0 / 16, far_rows=0)
    kw.update(over)
    return rotor_case(**kw)


@SETTINGS
@given(rotors, st.sampled_from([2, 3]))
def test_climbing_rotors_are_finite_with_equal_blades_and_smooth_in_pitch(p, blades):
    """A rotor in axial climb (N = 0: steady in its rotating frame, eq. 15.8): finite, every
    blade carries the same circulation, the thrust and power are positive, and where the wake
    proximity is clean CT is smooth in the collective (fourth difference, see SMOOTH)."""
    pitches = p["pitch"] + 0.01 * np.arange(-2, 3)
    ct = []
    for th in pitches:
        r = _solve(_rotor(p, blades, pitch=float(th)))
        _finite(r)
        G = [np.asarray(g) for g in r.surface_gamma]
        for g in G[1:]:  # against the tip speed x chord
            np.testing.assert_allclose(g, G[0], rtol=0,
                                       atol=1e-9 * 20.0 * p["radius"] ** 2 * p["chord_ratio"])
        assume(not r.extra["proximity"]["flagged"])
        ct.append(r.mean["CT"])
    ct = np.asarray(ct)
    assume(np.all(ct > 0))  # a high climb ratio at low pitch can windmill
    assert r.mean["CP"] > 0
    assert abs(_fourth_difference(ct)) <= SMOOTH * np.ptp(ct)
    assert np.all(np.diff(ct) > 0)  # more collective, more thrust
