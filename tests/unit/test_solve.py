import contextlib

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from fduvlm.core.solve import apply_operator, dense_operator, harmonic_solve
from fduvlm.core.uvlm import assemble


def _random_system(M=3, P=7, nte=3, seed=0):
    rng = np.random.default_rng(seed)
    A = jnp.asarray(rng.normal(size=(M, P, P)) + 4 * np.eye(P))
    C = jnp.asarray(0.3 * rng.normal(size=(M, P, M, nte)))
    te = jnp.asarray(np.array([4, 5, 6]))
    b = jnp.asarray(rng.normal(size=(M, P)))
    return A, C, te, b


def test_schur_solve_equals_dense_solve_random():
    A, C, te, b = _random_system()
    G = harmonic_solve(A, C, te, b)
    L = dense_operator(A, C, te)
    ref = np.linalg.solve(np.asarray(L), np.asarray(b).ravel()).reshape(b.shape)
    np.testing.assert_allclose(G, ref, rtol=1e-12, atol=1e-13)
    np.testing.assert_allclose(apply_operator(A, C, te, G), b, atol=1e-12)


def test_schur_solve_equals_dense_solve_uvlm(small_plunge):
    s = assemble(small_plunge)
    te = jnp.asarray(s["top"].te)
    G = harmonic_solve(s["A"], s["C"], te, s["b"])
    L = np.asarray(dense_operator(s["A"], s["C"], te))
    ref = np.linalg.solve(L, np.asarray(s["b"]).ravel()).reshape(s["b"].shape)
    np.testing.assert_allclose(G, ref, rtol=1e-11, atol=1e-12 * np.abs(ref).max())


def test_adjoint_and_tangent_of_solve_match_dense():
    A, C, te, b = _random_system(seed=3)
    rng = np.random.default_rng(5)
    w = jnp.asarray(rng.normal(size=b.shape))
    dA = jnp.asarray(rng.normal(size=A.shape))
    dC = jnp.asarray(rng.normal(size=C.shape))
    db = jnp.asarray(rng.normal(size=b.shape))

    def f(A_, C_, b_):
        return jnp.sum(w * harmonic_solve(A_, C_, te, b_))

    def f_dense(A_, C_, b_):
        L = dense_operator(A_, C_, te)
        return jnp.sum(w * jnp.linalg.solve(L, b_.ravel()).reshape(b_.shape))

    g = jax.grad(f, argnums=(0, 1, 2))(A, C, b)
    gd = jax.grad(f_dense, argnums=(0, 1, 2))(A, C, b)
    for x, y in zip(g, gd, strict=True):
        np.testing.assert_allclose(x, y, rtol=1e-10, atol=1e-12)
    t = jax.jvp(f, (A, C, b), (dA, dC, db))[1]
    td = jax.jvp(f_dense, (A, C, b), (dA, dC, db))[1]
    np.testing.assert_allclose(t, td, rtol=1e-10)


def test_compile_cache_keys_on_leaf_types():
    """An int leaf, then a float leaf, then a float32 leaf of one case structure: each gets
    its own program (was: 'Argument types differ from the types for which this computation
    was compiled'), and the answers agree."""
    import fduvlm as f
    from fduvlm.cases import plunging_wing_case

    c = plunging_wing_case(nc=1, ns=2, span=2.0, harmonics=1)
    g = c.surfaces[0].geometry
    cl = [f.solve(c.replace(surfaces=(f.Surface(g, f.Plunge(a)),))).mean["CL"]
          for a in (1, 1.0, np.float32(1.0))]
    assert cl[0] == cl[1]
    assert abs(cl[2] - cl[0]) <= 1e-12 * abs(cl[0])


def test_compile_cache_is_bounded_least_recently_used_first(monkeypatch):
    import jax.numpy as jnp

    from fduvlm import _compile

    monkeypatch.setattr(_compile, "MAX_ENTRIES", 3)
    monkeypatch.setattr(_compile, "CACHE", type(_compile.CACHE)())
    fn = jax.jit(lambda x: 2.0 * x)
    for n in (1, 2, 3):
        _compile.compiled(fn, (jnp.zeros(n),))
    _, t = _compile.compiled(fn, (jnp.zeros(1),))  # a hit: refreshes n = 1
    assert t == 0.0
    _compile.compiled(fn, (jnp.zeros(4),))  # evicts n = 2, the least recently used
    shapes = [k[2][0][0] for k in _compile.CACHE]
    assert shapes == [(3,), (1,), (4,)]
    exe, t = _compile.compiled(fn, (jnp.zeros(2),))  # compiled again
    assert t > 0.0 and len(_compile.CACHE) == 3
    np.testing.assert_array_equal(exe(jnp.ones(2)), [2.0, 2.0])


def test_solve_case_validates_at_its_concrete_entry():
    # a case whose leaves were changed without its constructor's checks (tree_map builds it
    # from the leaves) is refused where solve_case is called concretely, naming the input;
    # under jit the same call traces (the values are tracers, checked where they were built)
    import pytest

    import fduvlm as f
    from fduvlm.cases import plunging_wing_case

    case = plunging_wing_case(nc=1, ns=2, harmonics=1, rows=4)
    bad = jax.tree_util.tree_map(lambda x: -x, case)
    with pytest.raises(f.FduvlmInputError, match=r"^invalid Wing\.span = -"):
        f.solve_case(bad)
    cl = jax.jit(lambda c: f.solve_case(c).mean["CL"])(case)
    assert np.isfinite(cl)
    assert float(cl) == float(f.solve_case(case).mean["CL"])


@contextlib.contextmanager
def _compilations():
    """The XLA compilations made inside the block (a list, one entry each)."""
    import jax.monitoring

    seen = []

    def count(name, dur, **kw):
        if name == "/jax/core/compile/backend_compile_duration":
            seen.append(dur)

    jax.monitoring.register_event_duration_secs_listener(count)
    try:
        yield seen
    finally:
        jax.monitoring.unregister_event_duration_listener(count)


def test_a_concrete_solve_case_runs_one_compiled_program():
    """Theory 7.8: a direct call compiles the case structure's program once (op by op, JAX
    compiled each of the solve's ~500 operations on its own: 31 s on a small rotor's first
    call), a second call of the same structure compiles nothing, and the answer is
    ``jax.jit(solve_case)``'s bit for bit; a traced call stays the traced body."""
    import fduvlm as f
    from fduvlm.cases import rotor_case

    case = rotor_case(radius=1.0, chord=0.1, blades=2, pitch=0.15, omega=20.0,
                      advance_ratio=0.2, flow="edgewise", nc=1, ns=3, harmonics=1, rows=9,
                      inflow="freestream")
    with _compilations() as compiles:
        first = f.solve_case(case)
        n_first = len(compiles)
        again = f.solve_case(case.replace(surfaces=case.surfaces))  # same structure
        n_again = len(compiles) - n_first
    jitted = jax.jit(f.solve_case)(case)
    assert 1 <= n_first <= 3, n_first  # the solve (and at most a validation program or two)
    assert n_again == 0, n_again
    for a, b, c in zip(jax.tree_util.tree_leaves(first), jax.tree_util.tree_leaves(again),
                       jax.tree_util.tree_leaves(jitted), strict=True):
        np.testing.assert_array_equal(a, b)
        np.testing.assert_array_equal(a, c)
    # a traced call differentiates the traced body (jitted: op by op, a gradient compiles
    # every operation of the solve and its transpose on its own)
    g = jax.jit(jax.grad(lambda p: f.solve_case(case.replace(flow=f.Flow(
        (p, 0.0, -1.0), case.flow.density))).mean["CT"]))(4.0)
    h = 1e-4
    ct = [float(f.solve_case(case.replace(flow=f.Flow((4.0 + s * h, 0.0, -1.0),
                                                        case.flow.density))).mean["CT"])
          for s in (1, -1)]
    assert abs(float(g) - (ct[0] - ct[1]) / (2 * h)) < 1e-6 * abs(float(g)) + 1e-12


@pytest.mark.slow
def test_an_unjitted_gradient_of_solve_case_runs_compiled_programs(monkeypatch):
    """Theory 7.8a: ``jax.grad``, ``jax.jacfwd`` and ``jax.vmap`` of ``solve_case`` called
    without ``jax.jit`` (tracers over concrete values) run the case structure's compiled
    program (a handful of compilations; op by op, hundreds: about 110 s for the README's
    gradient) with the answers of the jitted transformations, and the structure's tests see
    one tracer where the caller gave one to several surfaces (a ``surfaces[*]`` parameter:
    one bound AIC, eq. 7.5a)."""
    from dataclasses import replace

    import fduvlm as f
    from fduvlm import parameters as P
    from fduvlm.cases import plunging_wing_case
    from fduvlm.core import influence as inf
    from fduvlm.core import uvlm

    case = plunging_wing_case(nc=1, ns=3, harmonics=1, rows=5)
    s = case.surfaces[0]
    biplane = case.replace(surfaces=(replace(s, name="lower"), replace(
        s, name="upper", geometry=replace(s.geometry, origin=(0.3, 0.0, 1.0)))))
    every = P.Parameter("amp", "surfaces[*].motion.amplitude", "m")
    seen, solve = [], uvlm._solve
    monkeypatch.setattr(uvlm, "_solve", lambda c, w=None: seen.append(
        inf.shares_bound_aic(c)) or solve(c, w))
    uvlm._compiled_leaves.clear_cache()

    def cl(x):
        return f.solve_case(P.apply(biplane, [every], [x])).mean["CL"]

    with _compilations() as compiles:
        g = jax.grad(cl)(0.2)
        n_grad = len(compiles)
        again = jax.grad(cl)(0.3)
        n_again = len(compiles) - n_grad
    assert seen == [True]  # one trace, the shared amplitude one tracer: one bound AIC
    assert n_grad <= 20 and n_again == 0, (n_grad, n_again)
    g_jit = jax.jit(jax.grad(cl))
    np.testing.assert_allclose(float(g), float(g_jit(0.2)), rtol=1e-12)
    np.testing.assert_allclose(float(again), float(g_jit(0.3)), rtol=1e-12)
    np.testing.assert_allclose(float(jax.jacfwd(cl)(0.2)), float(g), rtol=1e-10)
    v = jax.vmap(cl)(jnp.asarray([0.2, 0.3]))
    np.testing.assert_allclose(v, [float(cl(0.2)), float(cl(0.3))], rtol=1e-13, atol=1e-15)
    h = 1e-5
    assert abs(float(g) - (float(cl(0.2 + h)) - float(cl(0.2 - h))) / (2 * h)) < 1e-6 * abs(
        float(g))


def test_no_batched_lapack_call_in_a_rotor_gradient():
    """Theory 7.5c: the per-instance LU factorisations and triangular solves are one LAPACK
    call an instance. Batched (vmap), jaxlib hands the batch to XLA's intra-op thread pool and
    waits; the thrust root's loop and the linearised solve beside it (eq. 15.5) ran two such
    calls at once and the gradient of a 3-blade edgewise rotor (2 x 8 panels, N = 4, 54 rows,
    Glauert momentum wake) hung for good on 2 cores, every thread waiting. Checked on the
    compiled program of a smaller rotor: every dgetrf / dtrsm operand is one matrix."""
    import fduvlm as f
    from fduvlm import parameters as P
    from fduvlm.cases import rotor_case

    case = rotor_case(radius=1.0, chord=0.1, blades=3, pitch=0.14, omega=20.0,
                      advance_ratio=0.2, flow="edgewise", nc=1, ns=3, harmonics=1, rows=12)
    assert case.wake_model == "momentum" and case.n_instances == 3
    params = [P.pitch(), P.omega()]
    x0 = jnp.asarray([0.14, 20.0])

    def fn(c):
        def means(x):
            m = f.solve_case(P.apply(c, params, [x[0], x[1]])).mean
            return jnp.stack([m["CT"], m["CP"]])
        return jax.jacrev(means)(x0)

    _one_matrix_a_lapack_call(jax.jit(fn).lower(case).compile())
    assert np.all(np.isfinite(np.asarray(jax.jit(fn)(case))))


def _one_matrix_a_lapack_call(compiled):
    import re

    calls = [line for line in compiled.as_text().splitlines()
             if re.search(r'"lapack_d(getrf|trsm)_ffi"', line)]
    assert calls
    for line in calls:
        shapes = re.findall(r"f64\[([\d,]+)\]", line.split("custom-call")[0])
        assert all(len(s.split(",")) == 2 for s in shapes), line


@pytest.mark.slow
def test_a_users_vmap_makes_no_batched_lapack_call():
    """Theory 7.5c: under a user's ``vmap`` (a sweep of pitch, here of a rotor's reverse-mode
    gradient and of a wing's forward-mode one) the LU factorisations and triangular solves
    stay one matrix a call (their batching rules map over the batch, or fold a batch of
    right-hand sides into the columns of one solve), and every entry equals the unbatched
    one. Before, the sweep's program held 32 batched getrf/trsm calls."""
    import fduvlm as f
    from fduvlm import parameters as P
    from fduvlm.cases import plunging_wing_case, rotor_case

    rotor = rotor_case(radius=1.0, chord=0.1, blades=3, pitch=0.14, omega=20.0,
                       advance_ratio=0.2, flow="edgewise", nc=1, ns=3, harmonics=1, rows=12,
                       inflow="freestream")  # the same LAPACK calls, a smaller program
    wing = plunging_wing_case(span=4.0, nc=2, ns=4, harmonics=1, rows=8)
    sweeps = ((rotor, [P.pitch(), P.omega()], [0.14, 20.0], jax.jacrev, ("CT", "CP")),
              (wing, [P.incidence(), P.plunge_amplitude()], [0.05, 0.05], jax.jacfwd,
               ("CL", "CD")))
    for case, params, x0, jac, names in sweeps:
        def fn(c, th, params=params, x0=x0, jac=jac, names=names):
            def means(x):
                m = f.solve_case(P.apply(c, params, [x[0], x[1]])).mean
                return jnp.stack([m[n] for n in names])
            return jac(means)(jnp.stack([th, x0[1]]))
        thetas = jnp.asarray([0.8, 1.2]) * x0[0]
        compiled = jax.jit(jax.vmap(fn, in_axes=(None, 0))).lower(case, thetas).compile()
        _one_matrix_a_lapack_call(compiled)
        out = np.asarray(compiled(case, thetas))
        one = jax.jit(fn)
        for k, th in enumerate(thetas):
            np.testing.assert_allclose(out[k], np.asarray(one(case, th)), rtol=1e-12,
                                       atol=1e-16)
