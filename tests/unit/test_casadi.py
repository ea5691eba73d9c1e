"""casadi adapter: values and derivatives of the Function equal the core's; it works inside
casadi.Opti with IPOPT."""

import math

import casadi as ca
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from fduvlm import parameters as P
from fduvlm.casadi import coefficient_function, jax_callback
from fduvlm.core.uvlm import solve_case
from fduvlm.errors import FduvlmInputError

from ..conftest import load_example


def example():
    return load_example("casadi_pitch_for_thrust")


def test_jax_callback_derivatives():
    def fn(x):
        return jnp.stack([jnp.sin(x[0]) * x[1], x[0] ** 2 + jnp.exp(x[1])])

    f = jax_callback(fn, 2, 2, "t")
    x = ca.MX.sym("x", 2)
    w = ca.MX.sym("w", 2)
    jac = ca.Function("j", [x], [ca.jacobian(f(x), x)])
    adj = ca.Function("a", [x, w], [ca.jtimes(f(x), x, w, True)])
    x0 = np.array([0.3, -0.7])
    w0 = np.array([1.5, -2.0])
    J = np.asarray(jax.jacfwd(fn)(jnp.asarray(x0)))
    np.testing.assert_allclose(np.asarray(f(x0)).ravel(), fn(jnp.asarray(x0)), rtol=1e-14)
    np.testing.assert_allclose(np.asarray(jac(x0)), J, rtol=1e-13)
    np.testing.assert_allclose(np.asarray(adj(x0, w0)).ravel(), J.T @ w0, rtol=1e-13)


def test_coefficient_function_matches_core(small_plunge):
    params = (P.Parameter("h", "surfaces[*].motion.amplitude", "m"),
              P.Parameter("U", "flow.velocity", "m/s", (3,)))
    f, x0, layout = coefficient_function(small_plunge, params, ("CD_mean", "CL"))
    assert layout == [("CD_mean", 1), ("CL", small_plunge.n_instances)]
    sol = solve_case(small_plunge)
    y = np.asarray(f(x0)).ravel()
    np.testing.assert_allclose(y[0], sol.mean["CD"], rtol=1e-10)
    np.testing.assert_allclose(y[1:], sol.coefficients["CL"], rtol=1e-10, atol=1e-12)
    x = ca.MX.sym("x", x0.size)
    jac = np.asarray(ca.Function("j", [x], [ca.jacobian(f(x), x)])(x0))
    eps = 1e-6
    fd = np.stack([(np.asarray(f(x0 + eps * e)).ravel() - np.asarray(f(x0 - eps * e)).ravel())
                   / (2 * eps) for e in np.eye(x0.size)], axis=1)
    np.testing.assert_allclose(jac, fd, rtol=1e-5, atol=1e-8)


def test_unknown_output(small_plunge):
    with pytest.raises(FduvlmInputError, match="outputs"):
        coefficient_function(small_plunge, (), ("CT_mean",))


@pytest.mark.slow
def test_opti_ipopt_thrust_with_lift_limit():
    ex = example()
    case = ex.make_case(span=4.0, nc=2, ns=4, harmonics=2, rows=30)
    cl_max = 0.5
    start = solve_case(case)
    assert float(np.abs(start.coefficients["CL"]).max()) < cl_max  # feasible start
    xs, ys, stats = ex.optimise(case, cl_max, verbose=False)
    assert stats["success"], stats["return_status"]
    assert np.abs(ys[1:]).max() <= cl_max + 1e-6
    assert np.abs(ys[1:]).max() > cl_max - 1e-4  # the lift limit is what stops it
    assert ys[0] < float(start.mean["CD"]) - 1e-3  # more thrust than the start
    # the result is the core's answer at the optimum
    opt = solve_case(P.apply(case, ex.PARAMS, [xs[0], xs[1]]))
    np.testing.assert_allclose(ys[0], opt.mean["CD"], rtol=1e-10)
    assert 0.0 <= xs[0] <= 0.5 and 0.0 <= xs[1] <= math.pi
