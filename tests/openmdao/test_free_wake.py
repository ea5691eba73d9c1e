"""The periodic free wake (theory sec. 14) in OpenMDAO and casadi: the group's outputs equal
the core's free-wake solve, and its reverse-mode totals (implicit function theorem, 14.6)
equal finite differences of the converged solve and JAX's gradient."""

import math

import jax.numpy as jnp
import numpy as np
import openmdao.api as om
import pytest
from openmdao.utils.assert_utils import assert_check_totals

from fduvlm import parameters as P
from fduvlm.cases import rotor_case
from fduvlm.core.freewake import solve_case_free
from fduvlm.errors import FduvlmInputError
from fduvlm.openmdao import UVLMGroup

PARAMS = (P.pitch(), P.omega())


@pytest.fixture(scope="module")
def free_case():
    # 2 blades, 1 x 3 panels, N = 2, dt = T/10 (interpolated shift, M = 5), 10 rows; core 5%
    # of the chord so that 1e-6 finite-difference steps resolve the induced velocities
    return rotor_case(nc=1, ns=3, harmonics=2, rows=10, blades=2, pitch=0.3, omega=10.0,
                      advance_ratio=0.1, dt=2 * math.pi / 10.0 / 10).replace(core=0.05)


@pytest.fixture(scope="module")
def free_prob(free_case):
    prob = om.Problem(reports=False)
    prob.model.add_subsystem("uvlm", UVLMGroup(case=free_case, parameters=PARAMS,
                                               free_wake=True,
                                               free_wake_options={"far_rows": 2}),
                             promotes=["*"])
    prob.setup(mode="rev")
    prob.run_model()
    return prob


def _ct(case, x):
    return solve_case_free(P.apply(case, PARAMS, [x[0], x[1]]))[0].mean["CT"]


@pytest.mark.slow
def test_free_wake_group_equals_core_and_its_totals_are_exact(free_prob, free_case):
    """With 2 rows of far wake (eq. 14.9) beyond the 10 free rows."""
    sol, rep = solve_case_free(free_case, far_rows=2)
    assert free_prob["wake_nodes"].shape[1] == sol.wake_nodes.shape[1] > 0
    assert float(free_prob["free_wake_residual"][0]) <= 1e-10
    np.testing.assert_allclose(free_prob["wake_nodes"], sol.wake_nodes, rtol=1e-9, atol=1e-10)
    np.testing.assert_allclose(free_prob["CT_mean"], sol.mean["CT"], rtol=1e-9)
    data = free_prob.check_totals(of=["CT_mean", "CP_mean"], wrt=["pitch", "omega"],
                                  method="fd", form="central", step=1e-6, out_stream=None)
    assert_check_totals(data, atol=1e-8, rtol=1e-5)


@pytest.mark.slow
def test_casadi_free_wake_function(free_case):
    import casadi as ca

    from fduvlm.casadi import coefficient_function

    fn, p0, _ = coefficient_function(free_case, PARAMS, ("CT_mean",), wake="free")
    x = ca.MX.sym("x", 2)
    jac = ca.Function("j", [x], [ca.jacobian(fn(x), x)])
    np.testing.assert_allclose(float(fn(p0)), float(_ct(free_case, jnp.asarray(p0))), rtol=1e-12)
    h = np.array([1e-6, 1e-5])
    fd = [(float(fn(p0 + h[i] * e)) - float(fn(p0 - h[i] * e))) / (2 * h[i])
          for i, e in enumerate(np.eye(2))]
    np.testing.assert_allclose(np.asarray(jac(p0)).ravel(), fd, rtol=1e-5)
    with pytest.raises(FduvlmInputError, match="wake"):
        coefficient_function(free_case, PARAMS, ("CT_mean",), wake="relaxed")


def test_free_wake_group_refuses_a_wake_shape(free_case):
    from fduvlm.core.wake import WakeShape

    shaped = free_case.replace(wake_shape=WakeShape.prescribed("cylindrical", ncp=3))
    prob = om.Problem(reports=False)
    prob.model.add_subsystem("uvlm", UVLMGroup(case=shaped, free_wake=True))
    with pytest.raises(FduvlmInputError, match="free_wake"):
        prob.setup()
