"""A hand-built Case takes the builders' defaults (theory 6.2): reference from the geometry,
the wake step and length of the case, a user mesh's span from its nodes; the results say
what was chosen."""

import math

import numpy as np
import pytest

import fduvlm as f
from fduvlm.api import check_case
from fduvlm.cases import plunging_wing_case, rotor_case, steady_wing_case
from fduvlm.core.defaults import surface_reference


def _same_defaults(a, b):
    assert a.reference == b.reference
    assert a.dt == pytest.approx(b.dt, rel=1e-15)
    assert a.wake_rows == b.wake_rows


def test_hand_built_wing_cases_equal_the_builders():
    k, U = 0.5, 1.0
    w = f.Wing(span=4.0, root_chord=1.0, nc=2, ns=4)
    omega = 2 * k * U / 1.0
    hand = f.Case((f.Surface(w, f.Plunge(0.05), "wing"),), f.Flow((U, 0.0, 0.0), 1.225),
                  omega=omega, harmonics=1)
    _same_defaults(hand, plunging_wing_case(span=4.0, chord=1.0, amplitude=0.05, k=k, nc=2,
                                            ns=4, harmonics=1))
    ws = f.Wing(span=6.0, root_chord=1.0, incidence=0.08, nc=2, ns=6)
    hand_s = f.Case((f.Surface(ws, f.Steady(), "wing"),), f.Flow((10.0, 0.0, 0.0), 1.225))
    built = steady_wing_case(span=6.0, chord=1.0, alpha=0.08, nc=2, ns=6)
    _same_defaults(hand_s, built)
    # the AR-6 wing: CL 2.205 with the old Reference(1, 1, 1), now the builder's CL
    assert f.solve(hand_s).mean["CL"] == pytest.approx(f.solve(built).mean["CL"], rel=1e-13)


def test_hand_built_rotor_case_equals_the_builder():
    built = rotor_case(advance_ratio=0.313, rows=None, nc=1, ns=4, harmonics=1)
    hand = f.Case(tuple(s for s in built.surfaces), built.flow, rotor=built.rotor,
                  omega=built.omega, harmonics=1)
    _same_defaults(hand, built)
    assert hand.wake_model == built.wake_model == "freestream"


def test_user_mesh_reference_and_wake_length_from_its_nodes():
    """A 15 m mesh wing: span, area and chord from the nodes, and a steady wake 50 spans long
    (was 50 root chords: no span was found)."""
    w = f.Wing(span=15.0, root_chord=1.5, tip_chord=0.75, sweep=0.2, dihedral=0.05, nc=2,
               ns=8)
    X = np.asarray(w.nodes())
    mesh = f.MeshGeometry.from_array(X)
    case = f.Case((f.Surface(mesh),), f.Flow((20.0, 0.0, 0.0), 1.225))
    ref = case.reference
    assert ref.span == pytest.approx(15.0, rel=1e-12)
    # projected on the plane normal to 'up': the dihedral shrinks nothing in x-y
    assert ref.area == pytest.approx(float(w.area), rel=1e-12)
    assert ref.chord == pytest.approx(float(w.area) / 15.0, rel=1e-12)
    assert case.wake_rows == 1 and case.dt * 20.0 == pytest.approx(50 * 15.0, rel=1e-12)
    assert surface_reference((f.Surface(mesh),), (20.0, 0.0, 0.0)).span == ref.span


def test_results_report_the_chosen_wake():
    case = plunging_wing_case(span=3.0, nc=1, ns=2, harmonics=1)
    res = f.solve(case)
    d = res.to_dict()
    wake = dict(d["wake"])
    length, trunc = wake.pop("length_m"), wake.pop("truncation_estimate")
    assert wake == {"model": "prescribed", "inflow": "freestream",
                    "rows": case.wake_rows, "far_rows": 0, "far_step": 3}
    # the default wake's reach (theory 6.2b): rows x dt x |v| behind the trailing edge, the
    # plunge's mean displacement 0; its truncation below the warning's 2%
    assert length == pytest.approx(case.wake_rows * case.dt * 1.0, rel=1e-3)
    assert 0.0 < trunc < 0.02
    assert d["mesh"]["dt"] == pytest.approx(case.dt)
    assert d["units"]["force"] == "N" and d["units"]["omega"] == "rad/s"
    assert math.isfinite(d["mean"]["CPin"])


def test_reduced_frequency_in_case_files_and_the_pitching_builder():
    """``k`` instead of omega (omega = 2 k |v| / c); both, or rpm with omega, is an error;
    ``pitching_wing_case`` pitches about the quarter chord by default."""
    from fduvlm.cases import parse_case, pitching_wing_case
    from fduvlm.errors import FduvlmInputError

    base = {"flow": {"velocity": [2.0, 0.0, 0.0]},
            "surface": {"span": 4.0, "chord": 0.5, "panels_chordwise": 1,
                        "panels_spanwise": 2}}
    case, _ = parse_case({**base, "motion": {"kind": "pitch", "amplitude": 2.0, "k": 0.5}})
    assert case.omega == pytest.approx(2 * 0.5 * 2.0 / 0.5)
    with pytest.raises(FduvlmInputError, match="motion.omega.*reduced frequency"):
        parse_case({**base, "motion": {"kind": "plunge", "amplitude": 0.1, "k": 0.5,
                                       "omega": 1.0}})
    rot = {"flow": {"velocity": [0.0, 0.0, -1.0]},
           "surface": {"kind": "rotor", "radius": 1.0, "chord": 0.1}}
    with pytest.raises(FduvlmInputError, match="motion.rpm.*not both"):
        parse_case({**rot, "motion": {"kind": "rotor", "omega": 10.0, "rpm": 600.0}})
    c = pitching_wing_case(span=4.0, chord=0.5, amplitude=0.03, k=0.5, velocity=2.0, nc=1,
                           ns=2)
    m = c.surfaces[0].motion
    assert m.pivot == pytest.approx((0.125, 0.0, 0.0)) and m.amplitude == 0.03
    assert c.omega == pytest.approx(4.0)


def test_distributions_in_case_files():
    """``twist_dist_deg``, ``chord_dist``, ``dihedral_dist_deg`` and ``dist_stations`` in a
    case file build the same Wing as the Python API (degrees converted)."""
    from fduvlm.cases import parse_case

    case, _ = parse_case({"flow": {"velocity": [10.0, 0.0, 0.0]},
                          "surface": {"span": 6.0, "chord": 1.0, "panels_chordwise": 1,
                                      "panels_spanwise": 4, "twist_dist_deg": [0.0, -2.0, -4.0],
                                      "chord_dist": [1.0, 0.9, 0.5],
                                      "dihedral_dist_deg": [0.0, 3.0, 6.0],
                                      "dist_stations": [0.0, 0.4, 1.0]}})
    w = case.surfaces[0].geometry
    assert w.twist_dist == pytest.approx(tuple(math.radians(d) for d in (0.0, -2.0, -4.0)))
    assert w.chord_dist == (1.0, 0.9, 0.5) and w.dist_stations == (0.0, 0.4, 1.0)
    assert w.dihedral_dist == pytest.approx((0.0, math.radians(3.0), math.radians(6.0)))
    assert float(case.reference.area) == pytest.approx(float(w.area))


def test_vortex_core_follows_the_lattice_not_the_reference():
    """Theory 3.2 / 8.3a: a reference given in millimetres with the geometry in metres scales
    the coefficients and nothing else (the core used to be core x reference chord: CL moved
    from 0.361 to 0.931), and the slip is warned about in the results."""
    built = steady_wing_case(span=6.0, chord=1.0, alpha=0.08, nc=2, ns=6)
    assert built.core_length == built.reference.chord == 1.0
    r = built.reference
    mm = built.replace(reference=f.Reference(area=r.area * 1e6, chord=r.chord * 1e3,
                                             span=r.span * 1e3, point=r.point, up=r.up))
    assert mm.core_length == 1.0
    a = f.solve(built)
    with pytest.warns(RuntimeWarning, match="reference.chord = 1000 is 1e\\+03 times"):
        b = f.solve(mm)
    np.testing.assert_allclose(b.force, a.force, rtol=1e-12, atol=1e-14)
    assert b.mean["CL"] * 1e6 == pytest.approx(a.mean["CL"], rel=1e-12)
    assert any("reference.area" in w for w in b.extra["warnings"])
    assert "warnings" not in a.extra or not any("reference" in w for w in a.extra["warnings"])
    # a core given in metres is bounded by the lattice's chord, not the reference's
    with pytest.raises(f.FduvlmInputError, match="Case.core_radius = 1e-13"):
        check_case(built.replace(core_radius=1e-13))
    check_case(mm.replace(core_radius=1e-3))
