"""The compiled Biot-Savart chunk kernels (theory eq. 3.8, fduvlm.core.native): the same
numbers as the JAX kernel, derivatives unchanged, and a clean fall-back to the JAX kernel when
the library cannot be built or is switched off."""

import os
import subprocess
import sys

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from fduvlm.core import biot_savart as bs
from fduvlm.core import native

needs_native = pytest.mark.skipif(not native.enabled(),
                                  reason=f"native kernel unavailable: {native.status()['reason']}")


def _segments(rng, s=300):
    a = rng.normal(size=(s, 3))
    b = a + 0.3 * rng.normal(size=(s, 3))
    b[:5] = a[:5]  # zero-length segments (the table's floors)
    return jnp.asarray(a), jnp.asarray(b)


def _points(rng, a, b, q=37):
    p = rng.normal(size=(q, 3))
    p[0] = 0.5 * (a[7] + b[7])  # on a segment's own line (zero velocity)
    p[1] = a[8]  # on a segment's end (the smoothed end terms, eq. 3.1a)
    p[2] = 0.5 * (a[9] + b[9]) + 1e-9  # just off a segment's line, inside the core
    return jnp.asarray(p)


@needs_native
@pytest.mark.parametrize("q", [37, 80])  # one thread; several (above 16384 pairs)
@pytest.mark.parametrize("per_segment_core", [False, True])
def test_native_chunk_kernels_equal_the_jax_kernel(per_segment_core, q):
    """Velocity sum and per-segment normal wash against the JAX kernel on random segments
    with points on a segment's line, on its end and just off its line: equal to 1e-14 of the
    largest entry (only the order of the per-point sum differs), also with one core a
    segment (the wake core, eq. 3.2c)."""
    rng = np.random.default_rng(3)
    a, b = _segments(rng)
    p = _points(rng, a, b, q)
    n = jnp.asarray(rng.normal(size=p.shape))
    g = jnp.asarray(rng.normal(size=a.shape[0]))
    rc2 = jnp.asarray(rng.uniform(1e-6, 1e-2, a.shape[0])) if per_segment_core else 1e-4
    tab = bs.segment_table(a, b, rc2)
    e2 = bs.END_SMOOTHING**2 * rc2 + bs._TINY
    v_n = jax.jit(lambda *x: native.velocity_chunk(*x, bs._velocity_sum))(p, tab, g, e2)
    v_x = bs._velocity_sum(p, tab, g, jnp.broadcast_to(e2, tab.shape[1:]))
    assert float(jnp.max(jnp.abs(v_n - v_x))) <= 1e-14 * float(jnp.max(jnp.abs(v_x)))
    w_n = jax.jit(lambda *x: native.normalwash_chunk(*x, bs._segment_normalwash))(p, n, tab, e2)
    w_x = bs._segment_normalwash(p, n, tab, jnp.broadcast_to(e2, tab.shape[1:]))
    assert float(jnp.max(jnp.abs(w_n - w_x))) <= 1e-14 * float(jnp.max(jnp.abs(w_x)))
    assert bool(jnp.all(jnp.isfinite(v_n))) and bool(jnp.all(jnp.isfinite(w_n)))


@needs_native
@pytest.mark.parametrize("q", [37, 80])  # 80 x 300 pairs: above the threading threshold
@pytest.mark.parametrize("kind", ["velocity", "normalwash"])
def test_native_tangent_transpose_and_second_order_equal_the_jax_kernel(kind, q):
    """The compiled tangent (forward mode) and its transpose (reverse mode) of each chunk
    kernel against JAX's jvp and vjp of the JAX kernel, in every input (points, normals,
    segment table, strengths, per-segment end smoothing) and for random directions: equal to
    1e-13 relative, also at the special points; a Hessian-vector product (forward over
    reverse, the JAX kernel's second derivatives) and vmap of a gradient (one call per
    member) likewise at regular points and segments."""
    rng = np.random.default_rng(11)
    a, b = _segments(rng)
    p = _points(rng, a, b, q)
    rc2 = jnp.asarray(rng.uniform(1e-6, 1e-2, a.shape[0]))
    tab = bs.segment_table(a, b, rc2)
    e2 = bs.END_SMOOTHING**2 * rc2 + bs._TINY
    if kind == "velocity":
        g = jnp.asarray(rng.normal(size=a.shape[0]))
        args, ref = (p, tab, g, e2), bs._velocity_sum

        def fn(*x):
            return native.velocity_chunk(*x, ref)
    else:
        n = jnp.asarray(rng.normal(size=p.shape))
        args, ref = (p, n, tab, e2), bs._segment_normalwash

        def fn(*x):
            return native.normalwash_chunk(*x, ref)

    def rel(x, y):
        return float(jnp.max(jnp.abs(x - y)) / jnp.max(jnp.abs(y)))

    dx = tuple(jnp.asarray(rng.normal(size=x.shape)) for x in args)
    assert rel(jax.jit(lambda *x: jax.jvp(fn, x, dx)[1])(*args),
               jax.jvp(ref, args, dx)[1]) < 1e-13
    ybar = jnp.asarray(rng.normal(size=ref(*args).shape))
    got = jax.jit(lambda *x: jax.vjp(fn, *x)[1](ybar))(*args)
    want = jax.vjp(ref, *args)[1](ybar)
    for u, v in zip(got, want, strict=True):
        assert rel(u, v) < 1e-13

    # second order at regular points and segments: at the three special points and on the
    # zero-length segments (whose derivatives are set by the 1e-60 floor of the denominator)
    # the curvature is so large that the 1e-16 difference of the primals moves a
    # Hessian-vector product by 1e-5..1e-3 relative
    def regular(x, d):
        pts = (slice(3, None),)
        seg = (slice(None), slice(5, None))
        if kind == "velocity":
            return (x[0][pts], x[1][seg], x[2][5:], x[3][5:]), \
                (d[0][pts], d[1][seg], d[2][5:], d[3][5:])
        return (x[0][pts], x[1][pts], x[2][seg], x[3][5:]), \
            (d[0][pts], d[1][pts], d[2][seg], d[3][5:])

    reg, dreg = regular(args, dx)

    def hvp(f):
        return jax.jvp(jax.grad(lambda *x: jnp.sum(jnp.sin(f(*x)))), reg, dreg)[1]

    assert rel(jax.jit(lambda: hvp(fn))(), hvp(ref)) < 1e-13

    def vgrad(f):
        return jax.vmap(jax.grad(lambda q: jnp.sum(f(q, *reg[1:]) ** 2)))(
            jnp.stack([reg[0], 1.1 * reg[0]]))

    assert rel(jax.jit(lambda: vgrad(fn))(), vgrad(ref)) < 1e-13


@needs_native
@pytest.mark.parametrize("q", [37, 80])  # one thread; several (above 16384 pairs)
@pytest.mark.parametrize("lattice", ["bound", "wake"])  # grid after grid; rows interleaved
def test_native_ring_assembly_in_the_call_equals_the_jax_rings(lattice, q):
    """The normal wash with the grid rings assembled inside the compiled call (theory eq.
    3.8b) equals the JAX kernel's per-segment normal wash assembled by
    ``rings_from_segments``, to 1e-14 of the largest entry, for two grids one after the
    other (a bound lattice) and with rows interleaved (a wake); its jvp and vjp equal the JAX
    kernel's in every input (1e-13); vmap runs; a block outside the segments is refused."""
    from fduvlm.core.topology import topology

    grid = getattr(topology(((2, 4), (3, 5)), 3), lattice)
    rng = np.random.default_rng(11)
    a, b = _segments(rng, grid.seg_a.size)
    p = _points(rng, a, b, q)
    n = jnp.asarray(rng.normal(size=p.shape))
    tab = bs.segment_table(a, b, 1e-4)
    e2 = jnp.full(tab.shape[1:], bs.END_SMOOTHING**2 * 1e-4 + bs._TINY)

    def fused(p_, n_, t_, e_):
        return native.normalwash_rings_chunk(p_, n_, t_, e_, grid, bs._segment_normalwash)

    def ref(p_, n_, t_, e_):
        return grid.rings_from_segments(bs._segment_normalwash(p_, n_, t_, e_))

    x = (p, n, tab, e2)
    r_n, r_x = jax.jit(fused)(*x), ref(*x)
    assert r_n.shape == r_x.shape == (q, grid.ring_seg.shape[0])
    assert float(jnp.max(jnp.abs(r_n - r_x))) <= 1e-14 * float(jnp.max(jnp.abs(r_x)))
    dx = tuple(jnp.asarray(rng.normal(size=y.shape)) for y in x)
    t_n = jax.jit(lambda *d: jax.jvp(fused, x, d)[1])(*dx)
    t_x = jax.jvp(ref, x, dx)[1]
    assert float(jnp.max(jnp.abs(t_n - t_x))) <= 1e-13 * float(jnp.max(jnp.abs(t_x)))
    ct = jnp.asarray(rng.normal(size=r_x.shape))
    for u, v in zip(jax.jit(lambda c: jax.vjp(fused, *x)[1](c))(ct), jax.vjp(ref, *x)[1](ct),
                    strict=True):
        assert float(jnp.max(jnp.abs(u - v))) <= 1e-13 * max(float(jnp.max(jnp.abs(v))), 1e-300)
    # second order (the transpose's own derivative is the JAX kernel's), and the transpose
    # under vmap (a batch of cotangents)
    def rel(u, v):
        return float(jnp.max(jnp.abs(u - v)) / jnp.max(jnp.abs(v)))

    def hvp(fn):
        g = jax.grad(lambda q: jnp.sum(fn(q, n, tab, e2) ** 2))
        return jax.jvp(g, (p,), (dx[0],))[1]

    assert rel(jax.jit(lambda: hvp(fused))(), hvp(ref)) < 1e-13
    cts = jnp.stack([ct, 0.5 * ct])
    vj = jax.jit(jax.vmap(lambda c: jax.vjp(fused, *x)[1](c)))(cts)
    for u, v in zip(vj, jax.vjp(ref, *x)[1](0.5 * ct), strict=True):
        assert float(jnp.max(jnp.abs(u[1] - v))) <= 1e-13 * max(float(jnp.max(jnp.abs(v))),
                                                                 1e-300)
    many = jax.jit(jax.vmap(lambda s: fused(p * s, n, tab, e2)))(jnp.array([1.0, 1.1]))
    assert float(jnp.max(jnp.abs(many[0] - r_n))) <= 1e-15 * float(jnp.max(jnp.abs(r_n)))
    short = bs.segment_table(a[:-1], b[:-1], 1e-4)  # the last block runs past the segments
    with pytest.raises(Exception, match="outside"):
        jax.block_until_ready(jax.jit(lambda *y: native.normalwash_rings_chunk(
            *y, grid, bs._segment_normalwash))(p, n, short, e2[:-1]))


def _wake_chunk(q, seed=11):
    """A wake grid (two surfaces, rows interleaved, 3 rows), random segments, q points with
    normals, the segment table and end smoothing: a chunk of the wake influence."""
    from fduvlm.core.topology import topology

    top = topology(((2, 4), (3, 5)), 3)
    rng = np.random.default_rng(seed)
    a, b = _segments(rng, top.wake.seg_a.size)
    p = _points(rng, a, b, q)
    n = jnp.asarray(rng.normal(size=p.shape))
    tab = bs.segment_table(a, b, 1e-4)
    e2 = jnp.full(tab.shape[1:], bs.END_SMOOTHING**2 * 1e-4 + bs._TINY)
    return top, rng, (p, n, tab, e2)


@needs_native
@pytest.mark.parametrize("q", [37, 300])  # one thread; several (above 16384 pairs)
def test_native_fold_in_the_call_equals_the_jax_fold_with_its_derivatives(q):
    """The wake rings folded over their rows inside the compiled call (theory eq. 3.8f),
    ``o[i, k, t] = sum_j W[j, k] r[i, j nte + t]``, equal ``fold_rows`` of the JAX kernel's
    rings to 1e-14 of the largest entry; its jvp and vjp in every input, the weights included,
    equal the JAX ones to 1e-13; a Hessian-vector product (the JAX kernel's second
    derivatives) and vmap (one call over the batch) likewise; weights whose rows do not divide
    the rings are refused by name."""
    top, rng, x4 = _wake_chunk(q)
    grid = top.wake
    W = jnp.asarray(rng.normal(size=(top.nw, 5)))
    x = x4 + (W,)

    def fused(p_, n_, t_, e_, w_):
        return native.normalwash_rings_fold_chunk(p_, n_, t_, e_, grid, w_, bs.fold_rows,
                                                  bs._segment_normalwash)

    def ref(p_, n_, t_, e_, w_):
        return bs.fold_rows(grid.rings_from_segments(bs._segment_normalwash(p_, n_, t_, e_)),
                            w_)

    def rel(u, v):
        return float(jnp.max(jnp.abs(u - v)) / max(float(jnp.max(jnp.abs(v))), 1e-300))

    o_n, o_x = jax.jit(fused)(*x), ref(*x)
    assert o_n.shape == o_x.shape == (q, 5, top.nte)
    assert rel(o_n, o_x) <= 1e-14
    dx = tuple(jnp.asarray(rng.normal(size=y.shape)) for y in x)
    assert rel(jax.jit(lambda *d: jax.jvp(fused, x, d)[1])(*dx), jax.jvp(ref, x, dx)[1]) < 1e-13
    ct = jnp.asarray(rng.normal(size=o_x.shape))
    for u, v in zip(jax.jit(lambda c: jax.vjp(fused, *x)[1](c))(ct), jax.vjp(ref, *x)[1](ct),
                    strict=True):
        assert rel(u, v) < 1e-13

    def hvp(fn):
        g = jax.grad(lambda w_: jnp.sum(jnp.sin(fn(x[0][3:], x[1][3:], x[2], x[3], w_))))
        return jax.jvp(g, (W,), (dx[4],))[1]

    assert rel(jax.jit(lambda: hvp(fused))(), hvp(ref)) < 1e-13
    Ws = jnp.stack([W, 0.5 * W])
    many = jax.jit(jax.vmap(lambda w_: fused(*x4, w_)))(Ws)
    assert rel(many[1], ref(*x4, 0.5 * W)) <= 1e-14
    vg = jax.jit(jax.vmap(jax.grad(lambda w_: jnp.sum(fused(*x4, w_) ** 2))))(Ws)
    assert rel(vg[1], jax.grad(lambda w_: jnp.sum(ref(*x4, w_) ** 2))(0.5 * W)) < 1e-13
    with pytest.raises(ValueError, match="fold weights W: 4 rows"):
        fused(*x4, jnp.ones((4, 5)))


@needs_native
@pytest.mark.parametrize("per_segment_core", [False, True])
def test_native_segment_table_equals_the_jax_table_with_its_derivatives(per_segment_core):
    """The compiled segment table (theory eq. 3.8g) of a batch of instances equals the JAX
    table bit for bit; its jvp and vjp in the ends and the core (scalar or one a segment)
    equal the JAX ones to 1e-15; a Hessian-vector product through it (the table's l2 is
    quadratic) to 1e-14; vmap runs."""
    rng = np.random.default_rng(2)
    a = jnp.asarray(rng.normal(size=(3, 40, 3)))
    b = a + 0.3 * jnp.asarray(rng.normal(size=a.shape))
    rc2 = jnp.asarray(rng.uniform(1e-6, 1e-2, 40)) if per_segment_core else jnp.asarray(1e-4)

    def fused(a_, b_, r_):
        return native.segment_table(a_, b_, r_, bs.segment_table)

    x = (a, b, rc2)
    t_n, t_x = jax.jit(fused)(*x), bs.segment_table(*x)
    assert t_n.shape == (3, 7, 40) and bool(jnp.array_equal(t_n, t_x))

    def rel(u, v):
        return float(jnp.max(jnp.abs(u - v)) / max(float(jnp.max(jnp.abs(v))), 1e-300))

    dx = tuple(jnp.asarray(rng.normal(size=y.shape)) for y in x)
    assert rel(jax.jit(lambda *d: jax.jvp(fused, x, d)[1])(*dx),
               jax.jvp(bs.segment_table, x, dx)[1]) < 1e-15
    ct = jnp.asarray(rng.normal(size=t_x.shape))
    for u, v in zip(jax.jit(lambda c: jax.vjp(fused, *x)[1](c))(ct),
                    jax.vjp(bs.segment_table, *x)[1](ct), strict=True):
        assert rel(u, v) < 1e-15

    def hvp(fn):
        g = jax.grad(lambda b_: jnp.sum(jnp.sin(fn(a, b_, rc2))))
        return jax.jvp(g, (b,), (dx[1],))[1]

    assert rel(jax.jit(lambda: hvp(fused))(), hvp(bs.segment_table)) < 1e-14
    many = jax.jit(jax.vmap(lambda s_: fused(a * s_, b, rc2)))(jnp.array([1.0, 1.1]))
    assert bool(jnp.array_equal(many[1], bs.segment_table(a * 1.1, b, rc2)))


@needs_native
def test_native_batched_calls_equal_one_call_per_member():
    """A batch of chunks (vmap over instances, one compiled call for all, theory eq. 3.8f)
    gives each member what its own call gives - every kernel, its tangent and its transpose
    - bit for bit where the member's rows are the same (the forward kernels) and to 1e-15
    otherwise; members differ in every input."""
    top, rng, (p, n, tab, e2) = _wake_chunk(40, seed=5)
    grid = top.wake
    B = 3
    scale = jnp.asarray([1.0, 0.7, 1.3])
    P = p[None] * scale[:, None, None] + 0.1 * jnp.arange(B)[:, None, None]
    N = n[None] * scale[:, None, None]
    T = tab[None] * scale[:, None, None]
    E = jnp.broadcast_to(e2, (B,) + e2.shape)
    G = jnp.asarray(rng.normal(size=(B, tab.shape[1])))
    W = jnp.asarray(rng.normal(size=(B, top.nw, 4)))
    kernels = {
        "velocity": (lambda p_, n_, t_, e_, g_, w_: native.velocity_chunk(
            p_, t_, g_, e_, bs._velocity_sum)),
        "normalwash": (lambda p_, n_, t_, e_, g_, w_: native.normalwash_chunk(
            p_, n_, t_, e_, bs._segment_normalwash)),
        "rings": (lambda p_, n_, t_, e_, g_, w_: native.normalwash_rings_chunk(
            p_, n_, t_, e_, grid, bs._segment_normalwash)),
        "fold": (lambda p_, n_, t_, e_, g_, w_: native.normalwash_rings_fold_chunk(
            p_, n_, t_, e_, grid, w_, bs.fold_rows, bs._segment_normalwash)),
    }
    xs = (P, N, T, E, G, W)
    for name, fn in kernels.items():
        _batch_equals_members(name, fn, xs, rng)


def _batch_equals_members(name, fn, xs, rng):
    """One kernel of the batch test: values, tangents and transposes of the batch against one
    call per member."""
    B = xs[0].shape[0]

    def tangent(*a):
        return jax.jvp(fn, a[:6], a[6:])[1]

    def cotangent(c, *a):
        return jax.vjp(fn, *a)[1](c)

    out = jax.jit(jax.vmap(fn))(*xs)
    one = [jax.jit(fn)(*(x[b] for x in xs)) for b in range(B)]
    for b in range(B):
        assert bool(jnp.array_equal(out[b], one[b])), name
    dxs = tuple(jnp.asarray(rng.normal(size=x.shape)) for x in xs)
    tb = jax.jit(jax.vmap(tangent))(*xs, *dxs)
    ct = jnp.asarray(rng.normal(size=out.shape))
    vb = jax.jit(jax.vmap(cotangent))(ct, *xs)
    for b in range(B):
        x_b = tuple(x[b] for x in xs)
        t1 = jax.jit(tangent)(*x_b, *(d[b] for d in dxs))
        assert float(jnp.max(jnp.abs(tb[b] - t1))) <= 1e-15 * float(jnp.max(jnp.abs(t1))), name
        v1 = jax.jit(cotangent)(ct[b], *x_b)
        for u, v in zip((y[b] for y in vb), v1, strict=True):
            assert float(jnp.max(jnp.abs(u - v))) <= 1e-15 * max(
                float(jnp.max(jnp.abs(v))), 1e-300), name


@needs_native
def test_native_solve_equals_the_jax_kernel_and_keeps_its_derivatives():
    """The paper's case solved with the compiled kernel equals the JAX kernel's solve to
    1e-12 (every mean coefficient and the circulation), its gradient (the compiled
    transpose) equals the JAX kernel's to 1e-10 of the largest entry (measured 8e-12: the
    linear solves amplify the kernels' 1e-16), forward mode agrees with reverse, and vmap
    over a parameter runs the custom call once per member."""
    from fduvlm.cases import builtin_case_path, load_case
    from fduvlm.core.uvlm import solve_case

    case, _ = load_case(builtin_case_path("plunging_wing"))
    case = case.replace(wake_rows=24)

    def cd(c):
        return solve_case(c).mean["CD"]

    sol = jax.jit(solve_case)(case)
    grad = jax.jit(jax.grad(cd))(case)
    fwd = jax.jit(jax.jacfwd(lambda om: cd(case.replace(omega=om))))(case.omega)
    many = jax.jit(jax.vmap(lambda om: cd(case.replace(omega=om))))(
        case.omega * jnp.array([0.9, 1.0, 1.1]))
    with native.disabled():
        sol0 = jax.jit(solve_case)(case)
        grad0 = jax.jit(jax.grad(cd))(case)
    scale = float(jnp.max(jnp.abs(sol0.gamma)))
    assert float(jnp.max(jnp.abs(sol.gamma - sol0.gamma))) <= 1e-12 * scale
    for k in sol0.mean:
        assert abs(float(sol.mean[k]) - float(sol0.mean[k])) <= 1e-12 * max(
            1.0, abs(float(sol0.mean[k]))), k
    leaves = jax.tree_util.tree_leaves(grad0)
    big = max(float(np.max(np.abs(np.asarray(y)))) for y in leaves)
    for x, y in zip(jax.tree_util.tree_leaves(grad), leaves, strict=True):
        assert float(np.max(np.abs(np.asarray(x) - np.asarray(y)))) <= 1e-10 * big
    assert float(fwd) == pytest.approx(float(grad.omega), rel=1e-10)
    assert float(many[1]) == pytest.approx(float(sol.mean["CD"]), rel=1e-12)


def _status_process(env_extra, drop=()):
    """A fresh process that prints ``native.status()`` as JSON, with ``env_extra`` set and
    the variables ``drop`` removed from this environment."""
    env = {k: v for k, v in os.environ.items() if k not in drop}
    env.update(env_extra)
    code = ("import json; from fduvlm.core import native; "
            "print(json.dumps(native.status()))")
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          env=env, timeout=300)


def _status_in_subprocess(env_extra, drop=()):
    r = _status_process(env_extra, drop)
    assert r.returncode == 0, r.stderr
    import json

    return json.loads(r.stdout.strip().splitlines()[-1])


def test_native_kernel_switched_off_or_unbuildable_falls_back_to_jax(tmp_path):
    """``FDUVLM_NATIVE=off`` keeps the JAX kernel; a compiler that fails leaves the JAX kernel
    in place with the reason in ``status()`` and no library (nor temporary file) behind."""
    off = _status_in_subprocess({"FDUVLM_NATIVE": "off"})
    assert off["native"] is False and "off" in off["reason"]
    broken = _status_in_subprocess({"FDUVLM_NATIVE_DIR": str(tmp_path / "lib"),
                                    "CXX": "false", "FDUVLM_NATIVE": "auto"})
    assert broken["native"] is False and "exited with" in broken["reason"], broken
    assert list((tmp_path / "lib").iterdir()) == []
    one = _status_in_subprocess({"FDUVLM_NATIVE_THREADS": "1"})
    assert one["threads"] == 1 or not one["native"]


_BLAS_VARS = ("OPENBLAS_NUM_THREADS", "GOTO_NUM_THREADS", "OMP_NUM_THREADS",
              "FDUVLM_LAPACK_THREADS")


def test_lapack_behind_jax_runs_on_one_thread_unless_the_user_chose():
    """Theory 3.8e: ``import fduvlm.core`` sets SciPy's OpenBLAS (the LAPACK of jaxlib's CPU
    factorisations) to one thread and it reports one; ``FDUVLM_LAPACK_THREADS`` sets another
    number, ``keep`` or the user's own ``OPENBLAS_NUM_THREADS`` leave it alone; a bad value is
    an error that names the variable."""
    import glob

    import scipy

    wheel_blas = glob.glob(os.path.join(os.path.dirname(scipy.__file__), os.pardir,
                                        "scipy.libs", "*openblas*.so*"))

    def status(**env):
        return _status_in_subprocess(env, drop=_BLAS_VARS)["lapack_threads"]

    default = status()
    assert default["requested"] == 1
    if wheel_blas:  # SciPy's wheel: its OpenBLAS must be found and set
        assert default["libraries"], default
    assert all(n == 1 for n in default["libraries"].values()), default
    two = status(FDUVLM_LAPACK_THREADS="2")
    assert two["requested"] == 2 and all(n == 2 for n in two["libraries"].values()), two
    assert status(FDUVLM_LAPACK_THREADS="keep") == {"requested": None, "libraries": {}}
    assert status(OPENBLAS_NUM_THREADS="2") == {"requested": None, "libraries": {}}
    bad = _status_process({"FDUVLM_LAPACK_THREADS": "0"}, drop=_BLAS_VARS)
    assert bad.returncode != 0 and "FDUVLM_LAPACK_THREADS" in bad.stderr
    assert "'0'" in bad.stderr and "keep" in bad.stderr


@needs_native
def test_compiled_permutation_equals_jax_and_solves_agree():
    """eq. 7.5b: the compiled permutation of LAPACK's pivots equals
    ``lax.linalg.lu_pivots_to_permutation`` (one matrix, a vmapped batch, more rows than
    pivots), and ``solve.lu_solve`` with it equals a dense solve in both orientations."""
    from jax.scipy.linalg import lu_factor

    from fduvlm.core.solve import lu_perm, lu_solve

    rng = np.random.default_rng(11)
    A = jnp.asarray(rng.normal(size=(5, 40, 40)))
    piv = jax.vmap(lu_factor)(A)[1]
    ref = jax.lax.linalg.lu_pivots_to_permutation(piv, 40)
    got = jax.jit(jax.vmap(lambda p: native.permutation(p, 40)))(piv)
    assert np.array_equal(np.asarray(got), np.asarray(ref))
    assert np.array_equal(np.asarray(native.permutation(piv[:, :30], 40)),
                          np.asarray(jax.lax.linalg.lu_pivots_to_permutation(piv[:, :30], 40)))
    b = jnp.asarray(rng.normal(size=(40, 3)))
    f = jax.jit(lu_perm)(A[0])
    np.testing.assert_allclose(lu_solve(f, b), np.linalg.solve(A[0], b), rtol=1e-11, atol=1e-12)
    np.testing.assert_allclose(lu_solve(f, b[:, 0], trans=1), np.linalg.solve(A[0].T, b[:, 0]),
                               rtol=1e-11, atol=1e-12)
    with native.disabled():  # the JAX permutation where the library is off: the same factors
        g = jax.jit(lu_perm)(A[0])
    assert np.array_equal(np.asarray(g[1]), np.asarray(f[1]))
