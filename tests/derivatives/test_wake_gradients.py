"""The force-free objective's gradient agrees with central finite differences for every
control-point family (Cartesian, rotor-cylindrical, 1-D and tensor product)."""

import dataclasses
import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import fduvlm as f
from fduvlm.cases import plunging_wing_case, rotor_case
from fduvlm.core.residual import objective
from fduvlm.core.wake import FAMILIES, WakeShape
from fduvlm.errors import FduvlmInputError


def _check(case, shape, seed):
    def J(x):
        c = case.replace(wake_shape=shape.with_free_vector(x))
        return objective(c, f.solve_case(c), reg={n: 0.01 for n in shape.free})

    rng = np.random.default_rng(seed)
    x0 = shape.free_vector() + jnp.asarray(0.02 * rng.normal(size=shape.n_free()))
    vg = jax.jit(jax.value_and_grad(J))
    _, g = vg(x0)
    d = jnp.asarray(rng.normal(size=x0.shape))
    h = 1e-6
    fd = (vg(x0 + h * d)[0] - vg(x0 - h * d)[0]) / (2 * h)
    np.testing.assert_allclose(float(g @ d), float(fd), rtol=1e-5)


@pytest.mark.parametrize("ncp_span", [1, 2])
def test_cartesian_families(ncp_span):
    case = plunging_wing_case(span=3.0, chord=1.0, amplitude=0.15, k=0.5, nc=1, ns=3,
                              harmonics=1, rows=8, dt=2 * math.pi / 8, alpha=0.05)
    shape = WakeShape.prescribed("cartesian", ncp=4, ncp_span=ncp_span)
    assert set(shape.free) == set(FAMILIES["cartesian"])
    _check(case, shape, ncp_span)


@pytest.mark.parametrize("ncp_span", [1, 3])
def test_cylindrical_families(ncp_span):
    case = rotor_case(radius=1.0, chord=0.12, blades=2, pitch=0.25, omega=20.0,
                      advance_ratio=0.1, flow="edgewise", nc=1, ns=4, harmonics=1, rows=10)
    shape = WakeShape.prescribed("cylindrical", ncp=4, ncp_span=ncp_span)
    _check(case, shape, 10 + ncp_span)


def test_time_harmonic_families():
    """Time-harmonic parts (theory eq. 13.8): zero parts give the paper's wake exactly, a
    sine part moves the wake as F_s1 sin(w tau) in the shed phase tau = t - eta dt, and the
    gradient matches finite differences."""
    case = plunging_wing_case(span=3.0, chord=1.0, amplitude=0.15, k=0.5, nc=1, ns=3,
                              harmonics=1, rows=8, dt=2 * math.pi / 8, alpha=0.05)
    base = WakeShape.prescribed("cartesian", ("Dz", "cz"), ncp=4)
    harm = WakeShape.prescribed("cartesian", ("Dz", "cz", "Dz_c1", "cz_s1"), ncp=4,
                                harmonics=1)
    assert "cz_s1" in harm.control and harm.n_free() == base.n_free() + 3 + 4
    s0 = f.solve_case(case.replace(wake_shape=base))
    s1 = f.solve_case(case.replace(wake_shape=harm))
    np.testing.assert_allclose(s1.wake_nodes, s0.wake_nodes, rtol=0, atol=1e-14)
    # cz_s1 = a constant: the wake is offset by a * eta * sin(w (t - eta dt)) in z
    a = 0.01
    moved = dataclasses.replace(harm, control={**harm.control, "cz_s1": jnp.full((4, 1), a)})
    s2 = f.solve_case(case.replace(wake_shape=moved))
    eta = np.arange(case.wake_rows + 1)
    t = np.asarray(s2.time)
    dz = np.asarray(s2.wake_nodes - s1.wake_nodes)[..., 2].reshape(t.size, eta.size, -1)
    tau = t[:, None] - eta[None, :] * case.dt
    np.testing.assert_allclose(dz, a * eta[None, :, None] * np.sin(case.omega * tau)[..., None]
                               * np.ones_like(dz), atol=1e-12)
    _check(case, harm, 7)
    with pytest.raises(FduvlmInputError, match="wake.families"):
        WakeShape.prescribed("cartesian", ("cz_s2",), harmonics=1)
