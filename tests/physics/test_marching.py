"""The time-marching twin: exact equivalence with the harmonic solve, Wagner, free wake."""

import math

import jax
import numpy as np
import pytest

import fduvlm as f
from fduvlm.cases import plunging_wing_case, rotor_case, wing_reference
from fduvlm.core import harmonic
from fduvlm.core.loads import coefficients
from fduvlm.errors import FduvlmInputError
from fduvlm.reference import march, march_results


def _equal_to_frequency(case, periods):
    M = case.n_instances
    G = np.asarray(jax.jit(f.solve_case)(case).gamma)
    mr = march(case, periods=periods, progress=False)
    return np.abs(mr.gamma[-M:] - G).max() / np.abs(G).max()


@pytest.mark.slow
def test_exact_equivalence_plunging_wing():
    case = plunging_wing_case(span=4.0, chord=1.0, amplitude=0.1, k=0.5, nc=3, ns=6,
                              harmonics=5, rows=30, dt=2 * math.pi / 11)
    assert _equal_to_frequency(case, 20) < 1e-8
    # loads: with the spectral dG/dt of the periodic samples (12.2a) the marching loads are
    # the frequency method's; the march's own backward difference (12.2) is not
    s = jax.jit(f.solve_case)(case)
    spec, raw_spec = march_results(case, periods=20, progress=False)
    back, raw_back = march_results(case, dgdt="backward", periods=20, progress=False)
    # the raw march record keeps the loads as marched (12.2) either way
    np.testing.assert_array_equal(raw_spec.force, raw_back.force)
    for k in ("CL", "CD", "Cm"):
        ref = np.asarray(s.coefficients[k])
        np.testing.assert_allclose(spec.coefficients[k], ref, atol=1e-10 * np.abs(ref).max())
    cl = np.asarray(s.coefficients["CL"])
    assert np.abs(back.coefficients["CL"] - cl).max() > 0.01 * np.abs(cl).max()
    with pytest.raises(FduvlmInputError, match="solver.dgdt"):
        march_results(case, dgdt="central", periods=1)
    with pytest.raises(FduvlmInputError, match="solver.ramp_periods"):
        march_results(case, periods=2, ramp_periods=1.5)


@pytest.mark.slow
def test_exact_equivalence_pitching_wing():
    w = f.Wing(span=5.0, root_chord=1.0, incidence=0.03, nc=3, ns=6)
    omega = 1.2
    case = f.Case((f.Surface(w, f.Pitch(0.08, (0.25, 0.0, 0.0))),), f.Flow((1.0, 0.0, 0.0), 1.0),
                  wing_reference(w), omega=omega, dt=2 * math.pi / omega / 9, harmonics=4,
                  wake_rows=36)
    assert _equal_to_frequency(case, 20) < 1e-8


@pytest.mark.slow
def test_exact_equivalence_with_mirror_symmetry_and_a_wake_core():
    """The half of a symmetric pitching wing (theory 3.7) with its own wake core (eq. 3.2c):
    the march's periodic state equals the harmonic solve, and the wake core is used (the
    answer moves from the default's)."""
    w = f.Wing(span=5.0, root_chord=1.0, incidence=0.03, nc=3, ns=6)
    omega = 1.2
    case = f.Case((f.Surface(w, f.Pitch(0.08, (0.25, 0.0, 0.0))),), f.Flow((1.0, 0.0, 0.0), 1.0),
                  wing_reference(w), omega=omega, dt=2 * math.pi / omega / 9, harmonics=4,
                  wake_rows=36, symmetry="xz", wake_core=0.05)
    assert _equal_to_frequency(case, 20) < 1e-8
    cl = np.asarray(jax.jit(f.solve_case)(case).coefficients["CL"])
    cl0 = np.asarray(jax.jit(f.solve_case)(case.replace(wake_core=None)).coefficients["CL"])
    assert 1e-4 < np.abs(cl - cl0).max() / np.abs(cl0).max() < 0.1


@pytest.mark.slow
def test_exact_equivalence_edgewise_rotor():
    # the march convects its prescribed wake with the freestream: compare that wake
    case = rotor_case(radius=1.0, chord=0.15, blades=2, pitch=0.3, omega=10.0,
                      advance_ratio=0.2, flow="edgewise", nc=2, ns=5, harmonics=4, rows=27,
                      dt=2 * math.pi / 10 / 9, inflow="freestream")
    assert _equal_to_frequency(case, 32) < 1e-8


@pytest.mark.slow
def test_difference_falls_spectrally_with_harmonics():
    """Marching at dt = T/21 against the harmonic solve with N = 1..10 at the same dt and
    wake: the shed circulation is interpolated (eq. 2.5), and the difference falls
    geometrically, down to round-off at M = 21 = T/dt."""
    base = plunging_wing_case(span=4.0, chord=1.0, amplitude=0.3, k=0.6, nc=2, ns=5,
                              harmonics=10, rows=42, dt=2 * math.pi / 1.2 / 21, alpha=0.05)
    mr = march(base, periods=25, progress=False)
    t = mr.time[-21:] - mr.time[-21]
    g_ref = mr.gamma[-21:]
    errs = {}
    for N in (1, 3, 5, 7, 10):
        s = jax.jit(f.solve_case)(base.replace(harmonics=N))
        g = np.asarray(harmonic.evaluate(s.gamma_hat, t, N, base.omega))
        errs[N] = np.abs(g - g_ref).max() / np.abs(g_ref).max()
    # odd harmonics dominate a plunge: compare N = 1, 3, 5, 7
    assert errs[3] < 0.05 * errs[1] and errs[5] < 0.05 * errs[3] and errs[7] < 0.1 * errs[5]
    assert errs[10] < 1e-8, errs


@pytest.mark.slow
def test_impulsive_start_approaches_wagner_with_aspect_ratio():
    a, dt = 0.03, 0.25
    errs = []
    for AR in (20.0, 400.0):
        w = f.Wing(span=AR, root_chord=1.0, incidence=a, nc=4, ns=12, spacing_span="cosine")
        n = 48
        case = f.Case((f.Surface(w),), f.Flow((1.0, 0.0, 0.0), 1.0), wing_reference(w),
                      omega=2 * math.pi / (n * dt), dt=dt, harmonics=0, wake_rows=n)
        cl_ss = float(jax.jit(f.solve_case)(case.replace(dt=0.25 * AR, wake_rows=800))
                      .mean["CL"])
        mr = march(case, periods=1, keep_all=True, progress=False)
        cl = np.asarray(coefficients(case, mr.force, mr.moment, mr.power)["CL"]) / cl_ss
        s = 2 * mr.time  # semichords travelled
        wagner = 1 - 0.165 * np.exp(-0.0455 * s) - 0.335 * np.exp(-0.3 * s)
        sel = (s >= 5) & (s <= 22)
        errs.append(np.abs(cl[sel] - wagner[sel]).max())
    assert errs[1] < errs[0]
    # largest at s = 5, the step and the chordwise panel (|v| dt = c/nc, 0.25 c): 0.0155 at
    # ns = 12, 0.0152 at ns = 24 (spanwise converged; 0.0146 with the mid-span collocation
    # before eq. 4.7a, whose spanwise error happened to offset it)
    assert errs[1] < 0.016, errs


def test_marching_steady_case_converges_to_frequency_steady():
    w = f.Wing(span=4.0, root_chord=1.0, incidence=0.05, nc=2, ns=6)
    case = f.Case((f.Surface(w),), f.Flow((1.0, 0.0, 0.0), 1.0), wing_reference(w),
                  omega=1.0, dt=0.25, harmonics=0, wake_rows=20)
    s = jax.jit(f.solve_case)(case)
    mr = march(case, periods=12, progress=False)  # 240 steps, transient gone
    np.testing.assert_allclose(mr.gamma[-1], np.asarray(s.gamma[0]), rtol=1e-10)
    cl = np.asarray(coefficients(case, mr.force[-1:], mr.moment[-1:], mr.power[-1:])["CL"])[0]
    np.testing.assert_allclose(cl, float(s.mean["CL"]), rtol=1e-9)


def test_free_wake_equals_prescribed_with_zero_circulation():
    w = f.Wing(span=4.0, root_chord=1.0, incidence=0.0, nc=2, ns=4)
    case = f.Case((f.Surface(w, f.Plunge(0.0)),), f.Flow((1.0, 0.0, 0.0), 1.0),
                  wing_reference(w), omega=1.0, dt=2 * math.pi / 12, harmonics=1, wake_rows=10)
    a = march(case, periods=2, wake="prescribed", progress=False)
    b = march(case, periods=2, wake="free", progress=False)
    assert np.abs(b.gamma).max() < 1e-14
    np.testing.assert_allclose(b.wake_nodes, a.wake_nodes, atol=1e-12)


def test_free_wake_plunging_wing_stays_finite_over_ten_periods():
    case = plunging_wing_case(span=4.0, chord=1.0, amplitude=0.25, k=0.5, nc=2, ns=6,
                              harmonics=2, rows=48, dt=2 * math.pi / 12)
    mr = march(case, periods=10, wake="free", progress=False)
    assert np.all(np.isfinite(mr.wake_nodes)) and np.all(np.isfinite(mr.force))
    pres = march(case, periods=10, wake="prescribed", progress=False)
    from fduvlm.core.loads import coefficients

    cl = np.asarray(coefficients(case, mr.force, mr.moment, mr.power)["CL"]).reshape(10, -1)
    clp = np.asarray(coefficients(case, pres.force, pres.moment, pres.power)["CL"])
    clp = clp.reshape(10, -1)
    # periodic after ten periods (measured 3e-9 between the last two)
    assert np.abs(cl[-1] - cl[-2]).max() < 1e-6 * np.ptp(cl[-1])
    # the free wake moved (its sheet rolls up: 2.3 m at most after ten periods) and changed
    # the lift of this small plunge (h = c/4) a little, not wildly (measured 0.33%)
    d = np.abs(mr.wake_nodes[-1] - pres.wake_nodes[-1]).max()
    assert 0.1 < d < 4.0
    diff = np.abs(cl[-1] - clp[-1]).max() / np.abs(clp[-1]).max()
    assert 1e-4 < diff < 0.02


def test_marching_bad_inputs():

    case = plunging_wing_case(span=4.0, chord=1.0, amplitude=0.1, k=0.5, nc=2, ns=4,
                              harmonics=1, rows=10, dt=0.3)
    with pytest.raises(FduvlmInputError, match="wake.dt"):
        march(case, periods=2)
    ok = case.replace(dt=2 * math.pi / case.omega / 12)
    with pytest.raises(FduvlmInputError, match="solver.periods"):
        march(ok, periods=0)
    with pytest.raises(FduvlmInputError, match="wake.model"):
        march(ok, periods=1, wake="relaxed")
    with pytest.raises(FduvlmInputError, match="ramp_periods"):
        march(ok, periods=1, ramp_periods=-1.0)
