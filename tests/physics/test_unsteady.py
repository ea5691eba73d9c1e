"""Unsteady physics: Theodorsen, Garrick, spectral convergence, rotors."""

import math

import jax
import numpy as np
import pytest

import fduvlm as f
from fduvlm.analytic import (
    garrick_power_coefficient,
    garrick_thrust_coefficient,
    plunge_lift_amplitude,
)
from fduvlm.cases import plunging_wing_case, rotor_case
from fduvlm.core import harmonic


def _cl_hat(sol):
    four = np.asarray(sol.fourier["CL"])
    return four[1] - 1j * four[2]


@pytest.mark.slow
def test_plunging_wing_approaches_theodorsen_and_garrick_with_aspect_ratio():
    """Lift amplitude and phase (Theodorsen), mean thrust, input power and propulsive
    efficiency (Garrick, eq. 10.3-10.3a) approached as the aspect ratio grows."""
    k, h = 0.5, 0.01
    ref = plunge_lift_amplitude(k, h)
    ct_ref = garrick_thrust_coefficient(k, h)
    cp_ref = garrick_power_coefficient(k, h)
    amp_err, ph_err, ct, cp = [], [], [], []
    for AR in (2.0, 6.0, 30.0):
        # wake panel matched to the chordwise panel (|v| dt = c / nc), 4 periods of wake
        case = plunging_wing_case(span=AR, chord=1.0, amplitude=h, k=k, velocity=1.0, nc=8,
                                  ns=16, harmonics=1, spacing_span="cosine")
        s = jax.jit(f.solve_case)(case)
        c = _cl_hat(s)
        amp_err.append(abs(abs(c) / abs(ref) - 1))
        ph_err.append(abs(math.degrees(np.angle(c / ref))))
        ct.append(-float(s.mean["CD"]))
        cp.append(float(s.mean["CPin"]))
    assert amp_err[-1] < amp_err[0] and ph_err[-1] < ph_err[0]
    assert amp_err[-1] < 0.03, amp_err
    assert ph_err[-1] < 4.0, ph_err
    assert ct[0] < ct[1] < ct[2]
    assert abs(ct[-1] / ct_ref - 1) < 0.08, (ct, ct_ref)
    assert abs(cp[-1] / cp_ref - 1) < 0.08, (cp, cp_ref)
    assert abs((ct[-1] / cp[-1]) / (ct_ref / cp_ref) - 1) < 0.08, (ct, cp)
    print("AR 2, 6, 30: CT", ct, "CPin", cp, "Garrick", ct_ref, cp_ref)


def test_steady_case_has_vanishing_harmonics():
    w = f.Wing(span=4.0, root_chord=1.0, incidence=0.1, nc=2, ns=6)
    case = f.Case((f.Surface(w),), f.Flow((1.0, 0.0, 0.0), 1.0), f.Reference(4.0, 1.0, 4.0),
                  omega=2.0, dt=0.2, harmonics=3, wake_rows=30)
    s = jax.jit(f.solve_case)(case)
    for v in s.fourier.values():
        v = np.asarray(v)
        assert np.all(np.abs(v[1:]) <= 1e-10 * max(abs(v[0]), 1e-3))
    np.testing.assert_allclose(np.asarray(s.gamma_hat)[1:], 0.0, atol=1e-12)
    steady = jax.jit(f.solve_case)(case.replace(harmonics=0))
    np.testing.assert_allclose(s.mean["CL"], steady.mean["CL"], rtol=1e-10)


@pytest.mark.slow
def test_spectral_convergence_with_harmonics():
    """Large-amplitude plunge (nonlinear wake): coefficients converge fast as N grows."""
    errs_mean, errs_amp = [], []
    sols = {}
    for N in (1, 2, 3, 4, 8):
        case = plunging_wing_case(span=4.0, chord=1.0, amplitude=0.4, k=0.6, velocity=1.0,
                                  nc=2, ns=6, harmonics=N, rows=40, dt=0.25, alpha=0.05)
        sols[N] = jax.jit(f.solve_case)(case)
    ref = sols[8]
    for N in (1, 2, 3, 4):
        s = sols[N]
        errs_mean.append(abs(float(s.mean["CD"]) - float(ref.mean["CD"])))
        errs_amp.append(abs(abs(_cl_hat(s)) - abs(_cl_hat(ref))))
    # geometric (spectral) decay down to the reference's own accuracy: each added harmonic
    # gains more than an order of magnitude until N = 3, then all agree to 1e-7
    for e in (errs_mean, errs_amp):
        assert e[1] < 0.1 * e[0] and e[2] < 0.1 * e[1], e
    assert errs_mean[3] < 1e-7 * abs(float(ref.mean["CD"])) + 1e-12
    assert errs_amp[3] < 1e-7 * abs(_cl_hat(ref))


def test_axial_rotor_is_steady_in_time_and_blades_share_the_load():
    case = rotor_case(radius=1.0, chord=0.1, blades=3, pitch=0.25, omega=20.0,
                      advance_ratio=0.05, nc=2, ns=6, harmonics=1, rows=36)
    s = jax.jit(f.solve_case)(case)
    ct = np.asarray(s.coefficients["CT"])
    assert float(s.mean["CT"]) > 0 and float(s.mean["CQ"]) > 0
    np.testing.assert_allclose(ct, ct[0], rtol=1e-8)
    G = np.asarray(s.gamma[0]).reshape(3, -1)
    np.testing.assert_allclose(G[1], G[0], rtol=1e-8)
    np.testing.assert_allclose(G[2], G[0], rtol=1e-8)
    np.testing.assert_allclose(s.mean["CP"], s.mean["CQ"], rtol=1e-12)
    # the input power of the motion (eq. 8.7) is the shaft power Omega Q, instance by instance
    v = float(np.linalg.norm(case.flow.velocity))
    p_in = np.asarray(s.coefficients["CPin"]) * 0.5 * 1.225 * v**3 * case.reference.area
    p_shaft = np.asarray(s.coefficients["CP"]) * 1.225 * math.pi * 20.0**3
    np.testing.assert_allclose(p_in, p_shaft, rtol=1e-11)


def test_edgewise_rotor_has_periodic_thrust_variation():
    case = rotor_case(radius=1.0, chord=0.1, blades=1, pitch=0.2, omega=20.0,
                      advance_ratio=0.2, flow="edgewise", nc=2, ns=6, harmonics=2, rows=36)
    s = jax.jit(f.solve_case)(case)
    four = np.asarray(s.fourier["CT"])
    assert float(s.mean["CT"]) > 0
    # quasi-steady strip theory, uniform pitch, no inflow: thrust ~ int_x0^1 (x + mu sin psi)^2
    # dx, so the 1/rev amplitude over the mean is mu (1 - x0^2) / ((1 - x0^3)/3 + mu^2 (1 - x0)/2)
    mu, x0 = 0.2, 0.2
    strip = mu * (1 - x0**2) / ((1 - x0**3) / 3 + mu**2 * (1 - x0) / 2)  # 0.554
    assert np.hypot(four[1], four[2]) / four[0] == pytest.approx(strip, rel=0.1)  # 0.540
    # and the thrust peaks on the advancing side (the blade, along +x at t = 0, turns about +z
    # into the freestream +x at azimuth 90 deg)
    t = np.linspace(0.0, 2 * math.pi / 20.0, 361)[:-1]
    psi = np.degrees(20.0 * t[np.argmax(harmonic.evaluate(four, t, 2, 20.0))])
    assert 60.0 < psi < 120.0  # 91 deg
