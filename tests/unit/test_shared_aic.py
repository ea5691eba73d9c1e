"""One bound AIC for a lattice that moves rigidly (theory eq. 7.5a): the solve with ``A[1, P, P]``
equals the per-instance solve, values and gradients; the Schur solve with a shared AIC equals
the dense one; only one and the same rigid motion of every surface shares."""

import math
from dataclasses import replace

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import fduvlm as f
from fduvlm.cases import pitching_wing_case, plunging_wing_case, rotor_case
from fduvlm.core import influence as inf
from fduvlm.core.kinematics import Compose, Pitch, Plunge, Steady, UserMotion
from fduvlm.core.solve import apply_operator, dense_operator, harmonic_solve
from fduvlm.core.uvlm import assemble

from .test_solve import _random_system


def _random_shared(seed=1):
    """The random system of test_solve with one AIC ``A[1, P, P]`` for all instances."""
    A, C, te, b = _random_system(seed=seed)
    return A[:1], C, te, b


def test_shared_schur_solve_equals_dense_with_tangent_and_adjoint():
    A, C, te, b = _random_shared()
    M = C.shape[0]
    full = jnp.broadcast_to(A, (M,) + A.shape[1:])
    G = harmonic_solve(A, C, te, b)
    np.testing.assert_allclose(G, harmonic_solve(full, C, te, b), rtol=1e-13, atol=1e-14)
    ref = np.linalg.solve(np.asarray(dense_operator(full, C, te)), np.asarray(b).ravel())
    np.testing.assert_allclose(G, ref.reshape(b.shape), rtol=1e-12, atol=1e-13)
    np.testing.assert_allclose(apply_operator(A, C, te, G), b, atol=1e-12)
    w = jnp.asarray(np.random.default_rng(2).normal(size=b.shape))

    def fs(A_, C_, b_):
        return jnp.sum(w * harmonic_solve(A_, C_, te, b_))

    def fd(A_, C_, b_):  # the same operator with the AIC repeated per instance, dense
        L = dense_operator(jnp.broadcast_to(A_, (M,) + A_.shape[1:]), C_, te)
        return jnp.sum(w * jnp.linalg.solve(L, b_.ravel()).reshape(b_.shape))

    for x, y in zip(jax.grad(fs, argnums=(0, 1, 2))(A, C, b),
                    jax.grad(fd, argnums=(0, 1, 2))(A, C, b), strict=True):
        np.testing.assert_allclose(x, y, rtol=1e-10, atol=1e-12)
    rng = np.random.default_rng(3)
    tang = tuple(jnp.asarray(rng.normal(size=x.shape)) for x in (A, C, b))
    np.testing.assert_allclose(jax.jvp(fs, (A, C, b), tang)[1],
                               jax.jvp(fd, (A, C, b), tang)[1], rtol=1e-10)


def _per_instance(monkeypatch):
    from fduvlm.core import uvlm

    monkeypatch.setattr(inf, "shares_bound_aic", lambda case: False)
    monkeypatch.setattr(uvlm, "shares_bound_factor", lambda case: False)


def _bound_aic_count(case):
    """How many bound AICs the assembly builds (its ``A``'s first axis), traced, not run
    (``jax.eval_shape``; eagerly, every operation of the assembly compiled on its own)."""
    return jax.eval_shape(lambda: assemble(case, thrust=0.005)["A"]).shape[0]


CASES = {
    "plunge": lambda: plunging_wing_case(nc=2, ns=6, harmonics=2, rows=24),
    "pitch": lambda: pitching_wing_case(nc=2, ns=6, harmonics=2, rows=24, pivot=0.4,
                                        mean=0.05),
    "edgewise rotor": lambda: rotor_case(radius=1.0, chord=0.1, blades=3,
                                         pitch=math.radians(8.0), omega=20.0,
                                         advance_ratio=0.1, flow="edgewise", nc=1, ns=4,
                                         harmonics=1, rows=36, far_rows=12),
}


@pytest.mark.parametrize("name", CASES)
def test_one_aic_equals_the_per_instance_solve(name, monkeypatch):
    case = CASES[name]()
    assert inf.shares_bound_aic(case)
    assert _bound_aic_count(case) == 1

    def out(c):
        s = f.solve_case(c)
        return s.gamma, s.mean["CL"] + s.mean.get("CT", 0.0), s.coefficients["CD"]

    def grad_of(c):  # d/d(every float leaf) of one output along a random direction: each
        leaves, tree = jax.tree_util.tree_flatten(c)  # blade's leaves move on their own
        idx = [i for i, x in enumerate(leaves) if isinstance(x, float)]

        def obj(xs):
            ls = list(leaves)
            for i, x in zip(idx, xs, strict=True):
                ls[i] = x
            return out(jax.tree_util.tree_unflatten(tree, ls))[1]

        x0 = jnp.asarray([leaves[i] for i in idx])
        dx = jnp.asarray(np.random.default_rng(7).normal(size=x0.shape)) * (1e-3 + abs(x0))
        return np.asarray(jax.jit(lambda x, d: jax.jvp(obj, (x,), (d,))[1])(x0, dx))

    seen = []
    jax.jit(lambda c: seen.append((inf.shares_bound_aic(c), inf.shares_bound_factor(c))))(case)
    # traced, one surface still shares its AIC; several (different tracers) share the LU
    assert seen == [(True, False)] if len(case.surfaces) == 1 else [(False, True)]
    shared = jax.jit(lambda c: out(c))(case)  # the case as the argument: traced leaves
    g_shared = grad_of(case)
    _per_instance(monkeypatch)
    assert _bound_aic_count(case) == case.harmonics * 2 + 1
    each = jax.jit(lambda c: out(c))(case)
    g_each = grad_of(case)
    scale = float(jnp.max(jnp.abs(each[0])))
    np.testing.assert_allclose(shared[0], each[0], rtol=0, atol=1e-12 * scale)
    np.testing.assert_allclose(shared[1], each[1], rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(shared[2], each[2], rtol=0, atol=1e-12)
    np.testing.assert_allclose(g_shared, g_each, rtol=1e-10)


def test_only_one_rigid_motion_of_every_surface_shares():
    case = plunging_wing_case(nc=2, ns=4, harmonics=1, rows=8)
    s = case.surfaces[0]
    two = [replace(s, name="a"), replace(s, name="b")]
    same = case.replace(surfaces=tuple(two))
    assert same.rigid_motion and inf.shares_bound_aic(same)
    other = replace(two[1], motion=replace(s.motion, phase=0.3))  # plunging out of phase
    assert not case.replace(surfaces=(two[0], other)).rigid_motion
    assert not inf.shares_bound_aic(case.replace(surfaces=(two[0], other)))
    still = replace(two[1], motion=Steady())  # one surface moves, the other does not
    assert not inf.shares_bound_aic(case.replace(surfaces=(two[0], still)))
    user = replace(s, motion=UserMotion(lambda X, t, w: X + 0.1 * jnp.sin(w * t) * X))
    assert not inf.shares_bound_aic(case.replace(surfaces=(user,)))  # may deform
    comp = replace(s, motion=Compose((Pitch(amplitude=0.02), Plunge(amplitude=0.1))))
    assert inf.shares_bound_aic(case.replace(surfaces=(comp,)))
    assert not inf.shares_bound_aic(case.replace(harmonics=0, surfaces=(replace(
        s, motion=Steady()),)))  # one instance: nothing to share


def test_a_parameter_on_one_surface_finds_the_sharing_again():
    """``parameters.apply`` with a traced amplitude on one of two surfaces makes their motions
    different tracers: the case built under the trace does not share (``[*]`` does)."""
    from fduvlm import parameters as P

    case = plunging_wing_case(nc=2, ns=4, harmonics=1, rows=8)
    s = case.surfaces[0]
    two = case.replace(surfaces=(replace(s, name="a"), replace(s, name="b")))
    one = P.Parameter("amp0", "surfaces[0].motion.amplitude", "m")
    every = P.Parameter("amp", "surfaces[*].motion.amplitude", "m")
    seen = {}

    def probe(x, p, key):
        c = P.apply(two, [p], [x])
        seen[key] = inf.shares_bound_aic(c)
        return f.solve_case(c).mean["CL"]

    jax.jit(lambda x: probe(x, one, "one"))(0.2)
    jax.jit(lambda x: probe(x, every, "every"))(0.2)
    assert seen == {"one": False, "every": True}
