"""Biot-Savart kernels per unit circulation with a smooth vortex core (theory sec. 3).

Segment from ``a`` to ``b`` and field point ``p``; ``r1 = p - a``, ``r2 = p - b``,
``r0 = b - a``:

    v = (r1 x r2) [r0 . (r1/|r1| - r2/|r2|)] / (4 pi (|r1 x r2|^2 + rc^2 |r0|^2))   (3.1)

The term ``rc^2 |r0|^2`` regularises ``|r1 x r2|^2 = h^2 |r0|^2`` (h: distance to the
filament's line), so the swirl of a long segment is ``h / (2 pi (h^2 + rc^2))`` (a Scully
core of radius rc), independent of the segment length. The unit vectors of the end terms are
smoothed on a tenth of it, ``r1 / sqrt(|r1|^2 + (0.1 rc)^2)`` (eq. 3.1a), so that the kernel
is also differentiable at the segment's end points (where wake nodes sit on the ends of bound
and wake segments); away from them this changes v by O((0.1 rc)^2 / |r|^2). It is finite and
differentiable everywhere, and a segment induces exactly zero velocity on its own line (in
particular at its own midpoint, which removes self-induction in the loads without a special
case).

All evaluations are chunked over field points with ``lax.map`` so that the working set is
bounded by a memory budget, and each chunk is wrapped in ``jax.checkpoint`` so that reverse
mode stores only the chunk inputs. (One dense fused block of the JAX kernel, ``vmap`` over
instances, without loop or checkpoint, when the block fits the budget, was measured in session
6 on the paper's case: solve 135 vs 145 ms, its gradient 720 vs 592 ms — no gain forward,
slower in reverse — and was not kept.) Where the compiled kernels run and an instance's points
fit one chunk, the instances are one compiled call (``vmap``; theory 3.8f).
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp

from . import native
from .lattice import dot3
from .parallel import map_instances, shard_count

FOUR_PI_INV = 1.0 / (4.0 * math.pi)
_TINY = 1e-30  # m^2 floor inside the square roots: keeps gradients finite at r = 0
_TINY4 = 1e-60  # m^4 floor of the denominator (zero-length segment at its own point)
DEFAULT_CORE = 1e-3  # core radius as a fraction of the lattice's mean chord (eq. 3.2)
MIN_CORE, MAX_CORE = 1e-6, 0.5  # the allowed range of that fraction
END_SMOOTHING = 0.1  # end terms smoothed on this fraction of the core radius (eq. 3.1a)
DEFAULT_BUDGET = 256 * 2**20  # bytes for one chunk's working set


def _components_plain(px, py, pz, ax, ay, az, r0x, r0y, r0z, l2, e2):
    """Eq. 3.1 on separate x, y, z components (broadcasting): returns the scalar factor
    ``f`` and the cross product ``r1 x r2`` so that ``v = f * (r1 x r2)``.

    ``l2 = rc^2 |r0|^2`` (+ a tiny floor); ``e2 = (0.1 rc)^2`` (+ a tiny floor) smooths the
    end terms, ``r1 / sqrt(|r1|^2 + e2)`` (eq. 3.1a). Components are kept apart (structure of
    arrays): XLA vectorises this form several times better than an ``[..., 3]`` layout.
    """
    return _pair(px, py, pz, ax, ay, az, r0x, r0y, r0z, l2, e2)[0]


def _pair(px, py, pz, ax, ay, az, r0x, r0y, r0z, l2, e2):
    """``((f, cx, cy, cz), intermediates)`` of eq. 3.1: the one place the kernel is written;
    the intermediates ``r1, r2, i1, i2, u, k/D`` serve the tangent (eq. 3.5)."""
    r1x, r1y, r1z = px - ax, py - ay, pz - az
    r2x, r2y, r2z = r1x - r0x, r1y - r0y, r1z - r0z
    cx = r1y * r2z - r1z * r2y
    cy = r1z * r2x - r1x * r2z
    cz = r1x * r2y - r1y * r2x
    i1 = jax.lax.rsqrt(r1x * r1x + r1y * r1y + r1z * r1z + e2)
    i2 = jax.lax.rsqrt(r2x * r2x + r2y * r2y + r2z * r2z + e2)
    ux, uy, uz = r1x * i1 - r2x * i2, r1y * i1 - r2y * i2, r1z * i1 - r2z * i2
    kd = FOUR_PI_INV / (cx * cx + cy * cy + cz * cz + l2)
    f = kd * (r0x * ux + r0y * uy + r0z * uz)
    return (f, cx, cy, cz), ((r1x, r1y, r1z), (r2x, r2y, r2z), i1, i2, (ux, uy, uz), kd)



@jax.custom_jvp
def _components(px, py, pz, ax, ay, az, r0x, r0y, r0z, l2, e2):
    return _components_plain(px, py, pz, ax, ay, az, r0x, r0y, r0z, l2, e2)


@_components.defjvp
def _components_jvp(primals, tangents):
    """Hand-written tangent of eq. 3.1 (theory eq. 3.5), linear in the input tangents with
    per-pair coefficients; reverse mode is its transpose, one fused pass instead of the
    autodiff tape of every intermediate. With ``k = 1/(4 pi)``, ``c = r1 x r2``,
    ``D = |c|^2 + l2``, ``i = (|r|^2 + e2)^-1/2``, ``u = r1 i1 - r2 i2``, ``f = k r0.u / D``:

        df = A1.dr1 + A2.dr2 + (k/D) u.dr0 - (f/D) dl2 + Ae de2,     dc = dr1 x r2 + r1 x dr2
        A1 = (k/D)(i1 r0 - i1^3 (r1.r0) r1) - (2f/D) r2 x c
        A2 = -(k/D)(i2 r0 - i2^3 (r2.r0) r2) - (2f/D) c x r1
        Ae = -(k/2D)(i1^3 r1.r0 - i2^3 r2.r0)

    with ``dr1 = dp - da``, ``dr2 = dr1 - dr0``."""
    px, py, pz, ax, ay, az, r0x, r0y, r0z, l2, e2 = primals
    dpx, dpy, dpz, dax, day, daz, d0x, d0y, d0z, dl2, de2 = tangents
    out, (r1, r2, i1, i2, u, kd) = _pair(*primals)
    f, cx, cy, cz = out
    (r1x, r1y, r1z), (r2x, r2y, r2z), (ux, uy, uz) = r1, r2, u
    fd2 = 2.0 * f * kd / FOUR_PI_INV  # 2 f / D
    s1 = kd * i1 * i1 * i1 * (r1x * r0x + r1y * r0y + r1z * r0z)
    s2 = kd * i2 * i2 * i2 * (r2x * r0x + r2y * r0y + r2z * r0z)
    a1x = kd * i1 * r0x - s1 * r1x - fd2 * (r2y * cz - r2z * cy)
    a1y = kd * i1 * r0y - s1 * r1y - fd2 * (r2z * cx - r2x * cz)
    a1z = kd * i1 * r0z - s1 * r1z - fd2 * (r2x * cy - r2y * cx)
    a2x = -kd * i2 * r0x + s2 * r2x - fd2 * (cy * r1z - cz * r1y)
    a2y = -kd * i2 * r0y + s2 * r2y - fd2 * (cz * r1x - cx * r1z)
    a2z = -kd * i2 * r0z + s2 * r2z - fd2 * (cx * r1y - cy * r1x)
    t1x, t1y, t1z = dpx - dax, dpy - day, dpz - daz
    t2x, t2y, t2z = t1x - d0x, t1y - d0y, t1z - d0z
    df = (a1x * t1x + a1y * t1y + a1z * t1z + a2x * t2x + a2y * t2y + a2z * t2z
          + kd * (ux * d0x + uy * d0y + uz * d0z)
          - f * kd / FOUR_PI_INV * dl2 - 0.5 * (s1 - s2) * de2)
    dcx = t1y * r2z - t1z * r2y + r1y * t2z - r1z * t2y
    dcy = t1z * r2x - t1x * r2z + r1z * t2x - r1x * t2z
    dcz = t1x * r2y - t1y * r2x + r1x * t2y - r1y * t2x
    shape = jnp.broadcast_shapes(*(jnp.shape(x) for x in out))
    return (tuple(jnp.broadcast_to(x, shape) for x in out),
            tuple(jnp.broadcast_to(x, shape) for x in (df, dcx, dcy, dcz)))


def segment_table(a, b, rc2):
    """Per-segment constants ``[..., 7, S]`` of ends ``a, b [..., S, 3]``: a (3), r0 = b - a
    (3), ``rc^2 |r0|^2 + floor`` (``rc2`` a scalar or ``[..., S]``)."""
    r0 = b - a
    l2 = rc2 * dot3(r0, r0) + _TINY4
    return jnp.stack([a[..., 0], a[..., 1], a[..., 2], r0[..., 0], r0[..., 1], r0[..., 2], l2],
                     -2)


def _tables(a, b, rc2, use_native):
    """:func:`segment_table` of every instance, compiled where the kernels are (eq. 3.8g)."""
    if use_native:
        return native.segment_table(a, b, rc2, segment_table)
    return segment_table(a, b, rc2)


PRECISIONS = ("float64", "float32")  # the kernel's arithmetic (eq. 3.6); the solve is float64
_TINY4_32 = 1e-36  # the denominator floor where 1e-60 would underflow (float32)


def _chunk_kernel(p, table, rc2, precision="float64"):
    """``f, cx, cy, cz`` of shape ``[c, S]`` for points ``p[c, 3]`` and a segment table.
    ``precision = "float32"`` (theory eq. 3.6): ``r1 = p - a`` is formed in float64 and only
    then rounded, so that a point on a segment's own line (a bound segment's midpoint in the
    loads) stays on it and its self-induction stays zero; the rest of the kernel runs in
    float32 and the caller reduces to float64."""
    e2 = END_SMOOTHING**2 * rc2 + _TINY
    if precision == "float32":
        f32 = jnp.float32
        r1 = [(p[:, k:k + 1] - table[k]).astype(f32) for k in range(3)]
        zero = jnp.zeros((), f32)
        rest = table[3:].astype(f32).at[3].max(_TINY4_32)  # r0 (3) and l2, floored
        return _components(*r1, zero, zero, zero, *rest, jnp.asarray(e2, f32))
    return _components(p[:, 0:1], p[:, 1:2], p[:, 2:3], *table, e2)


def segment_kernel(p, a, b, rc2):
    """Velocity per unit circulation of segments at points (eq. 3.1), broadcasting.

    Parameters
    ----------
    p : [..., 3] field points; a, b : [..., 3] segment ends; rc2 : core radius squared (m^2).
    """
    r0 = b - a
    l2 = rc2 * dot3(r0, r0) + _TINY4
    f, cx, cy, cz = _components(p[..., 0], p[..., 1], p[..., 2], a[..., 0], a[..., 1],
                                a[..., 2], r0[..., 0], r0[..., 1], r0[..., 2], l2,
                                END_SMOOTHING**2 * rc2 + _TINY)
    return jnp.stack([f * cx, f * cy, f * cz], axis=-1)


MAX_CHUNK = 128  # larger chunks fall out of cache (measured in benchmarks/)
# point-segment pairs per chunk: the reverse pass keeps about 17 arrays of one chunk's pairs
# (the tangent's coefficients, eq. 3.5), 9 MB at 2**16 pairs; more fall out of cache. Measured
# (benchmarks/bench_chunk_size.py): the best chunk held 4-8 points of 11k segments and 16-32
# points of 2.9k segments, 44k-93k pairs either way
CHUNK_PAIRS = 2**16


# the compiled kernels (theory 3.8) keep no per-pair arrays but their [c, S] normal wash: larger
# chunks, fewer loop trips and threads that share more points (measured, session 14: the 16 x
# 64 solve 1.28 -> 1.12 s, the paper case's gradient 129 -> 107 ms; the answers are the same,
# a point's sum does not depend on its chunk)
NATIVE_CHUNK_PAIRS = 2**20
NATIVE_MAX_CHUNK = 512


def chunk_size(n_points: int, n_segments: int, budget: int = DEFAULT_BUDGET,
               floats_per_pair: int = 24, pairs=None, max_chunk=None) -> int:
    """Points per chunk: ``chunk * n_segments * floats_per_pair * 8 <= budget`` (memory),
    ``chunk * n_segments <= pairs`` (cache; default ``CHUNK_PAIRS``) and at most
    ``max_chunk`` (default ``MAX_CHUNK``); at least 1."""
    pairs = CHUNK_PAIRS if pairs is None else pairs
    max_chunk = MAX_CHUNK if max_chunk is None else max_chunk
    c = budget // max(1, n_segments * floats_per_pair * 8)
    if pairs:
        c = min(c, pairs // max(1, n_segments))
    return int(max(1, min(n_points, c, max_chunk)))


def map_points(fn, point_args, inst_args=(), budget: int = DEFAULT_BUDGET,
               n_segments: int = 1, floats_per_pair: int = 24, devices=1, native=False):
    """Apply ``fn(chunk_args, inst_args_i)`` over chunks of points of every instance.

    ``point_args``: arrays ``[M, P, ...]`` sharing the instance and point axes;
    ``inst_args``: arrays ``[M, ...]`` (per-instance data such as a segment table). An outer
    ``lax.map`` over instances and an inner one over point chunks: no Python loop over
    instances, and no ``vmap`` of the chunk loop (XLA:CPU runs that several times slower;
    so it does a single loop that indexes the instance data per chunk) - except with the
    compiled kernels on one device when an instance is one chunk: then ``vmap`` over the
    instances, one compiled call for all (theory 3.8f). Points are padded
    to whole chunks (repeating the first point) and the padding is cut from the result.
    ``native``: the chunk runs the compiled kernels (larger chunks, ``NATIVE_CHUNK_PAIRS``).
    The instance loop is sharded over ``devices`` (:func:`fduvlm.core.parallel.map_instances`;
    1: one device, None: automatic). Each chunk is checkpointed, so reverse mode stores only
    chunk inputs. Returns a pytree with leading axes ``[M, P]``.
    """
    M, n = point_args[0].shape[:2]
    c = chunk_size(n, n_segments, budget, floats_per_pair,
                   *((NATIVE_CHUNK_PAIRS, NATIVE_MAX_CHUNK) if native else ()))
    nchunk = -(-n // c)
    pad = nchunk * c - n

    def padded(x):
        if pad:
            x = jnp.concatenate([x, jnp.broadcast_to(x[:, :1], (M, pad) + x.shape[2:])], 1)
        return x.reshape((M, nchunk, c) + x.shape[2:])

    chunks = tuple(padded(x) for x in point_args)

    def one_instance(args):
        pts, inst = args
        # the compiled kernels' tangents keep only their inputs (eq. 3.8a): saving every
        # residual stores no more than those, and reverse mode does not run the primal call a
        # second time (without a checkpoint at all XLA fuses the instance kinematics into the
        # chunk slices: the solve was slower)
        policy = jax.checkpoint_policies.everything_saveable if native else None
        body = jax.checkpoint(lambda p: fn(p, inst), policy=policy)
        if nchunk == 1:
            return jax.tree_util.tree_map(lambda y: y[None], body(tuple(x[0] for x in pts)))
        return jax.lax.map(body, pts)

    if M == 1:
        out = jax.tree_util.tree_map(
            lambda y: y[None],
            one_instance((tuple(x[0] for x in chunks), tuple(x[0] for x in inst_args))))
    elif native and nchunk == 1 and shard_count(devices, M) == 1:
        # every instance in one compiled call (theory eq. 3.8f): the kernels take a batch, so
        # no instance loop slices each instance's segment table out and writes its result back
        out = jax.vmap(one_instance)((chunks, tuple(inst_args)))
    else:
        out = map_instances(one_instance, (chunks, tuple(inst_args)), devices)
    return jax.tree_util.tree_map(
        lambda y: y.reshape((M, nchunk * c) + y.shape[3:])[:, :n], out)


def _batched(points, *seg):
    """Promote single-instance inputs ``points[P,3]``, ``seg[S,...]`` to a batch of one."""
    single = points.ndim == 2
    if single:
        return True, points[None], tuple(x[None] for x in seg)
    return False, points, seg


def _native_kernel(precision):
    """Whether the chunk kernels of this trace run compiled (:mod:`fduvlm.core.native`):
    float64 on the CPU with the library loaded."""
    return precision == "float64" and native.enabled()


def _velocity_sum(p, table, gamma, e2):
    """The JAX velocity sum of one chunk with the end smoothing ``e2`` given (the native
    kernel's reference and tangent)."""
    f, cx, cy, cz = _components(p[:, 0:1], p[:, 1:2], p[:, 2:3], *table, e2)
    f = f * gamma
    return jnp.stack([jnp.sum(f * cx, 1), jnp.sum(f * cy, 1), jnp.sum(f * cz, 1)], -1)


def _segment_normalwash(p, n, table, e2):
    """The JAX per-segment normal wash ``[c, S]`` of one chunk (the native kernel's
    reference and tangent)."""
    f, cx, cy, cz = _components(p[:, 0:1], p[:, 1:2], p[:, 2:3], *table, e2)
    return f * (cx * n[:, 0:1] + cy * n[:, 1:2] + cz * n[:, 2:3])


def induced_velocity(points, a, b, gamma, rc2, budget: int = DEFAULT_BUDGET, devices=1,
                     precision="float64"):
    """Velocity at points of segments ``a -> b`` with strengths ``gamma`` (eq. 3.1).

    Shapes: ``points[P, 3], a, b [S, 3], gamma[S]`` or, for M instances at once,
    ``points[M, P, 3], a, b [M, S, 3], gamma[M, S]``. Returns ``[(M,) P, 3]``. Never
    materialises more than one chunk of the interaction array. ``precision``: the kernel's
    arithmetic, :data:`PRECISIONS` (eq. 3.6).
    """
    single, points, (a, b, gamma) = _batched(points, a, b, gamma)
    use_native = _native_kernel(precision)
    table = _tables(a, b, rc2, use_native)

    def chunk(pts, inst):
        (p,), (tab, g) = pts, inst
        if use_native:  # the compiled twin of the lines below (theory eq. 3.8)
            return native.velocity_chunk(p, tab, g, END_SMOOTHING**2 * rc2 + _TINY,
                                         _velocity_sum)
        f, cx, cy, cz = _chunk_kernel(p, tab, rc2, precision)
        f = f * g.astype(f.dtype)
        out = jnp.stack([jnp.sum(f * cx, 1), jnp.sum(f * cy, 1), jnp.sum(f * cz, 1)], -1)
        return out.astype(p.dtype)

    out = map_points(chunk, (points,), (table, gamma), budget, a.shape[1], devices=devices,
                     native=use_native)
    return out[0] if single else out


def gather_rings(ring_seg, ring_sign):
    """Ring assembly by a signed gather over ``ring_seg[R, 4]`` (any ring topology)."""
    sign = jnp.asarray(ring_sign, dtype=float)

    def rings(w):
        return jnp.sum(w[..., ring_seg] * sign, axis=-1)

    return rings


def fold_rows(r, W):
    """``o[..., c, k, t] = sum_j W[..., j, k] r[..., c, j nte + t]`` for rings ``r[..., c, nw
    * nte]`` (point c, row j, column t) and weights ``W[..., nw, K]`` (the same leading axes,
    no point axis): the wake influence folded with the shed-circulation weights (eq. 7.2)."""
    nw = W.shape[-2]
    return jnp.einsum("...cjt,...jk->...ckt", r.reshape(r.shape[:-1] + (nw, -1)), W)


def ring_normalwash(points, normals, a, b, rc2, rings, fold=None,
                    budget: int = DEFAULT_BUDGET, devices=1, precision="float64"):
    """Normal velocity per unit ring circulation ``[(M,) P, R]``, or with ``fold`` (weights
    ``[(M,) nw, K]``, per instance) the rings folded over their ``nw`` rows,
    :func:`fold_rows`, ``[(M,) P, K, R / nw]`` (eq. 7.2), chunk by chunk.

    Each unique segment is evaluated once; ``rings(w[c, S]) -> [c, R]`` assembles the ring
    influences (theory eq. 3.3): :meth:`GridTopology.rings_from_segments` for structured
    lattices (slicing), or :func:`gather_rings`. For a grid lattice on the compiled kernels
    the assembly (eq. 3.8b) and the fold (eq. 3.8f) run inside the compiled call.
    """
    single, points, (normals, a, b) = _batched(points, normals, a, b)
    fold_args = () if fold is None else (fold[None] if single else fold,)
    use_native = _native_kernel(precision)
    table = _tables(a, b, rc2, use_native)
    grid = getattr(rings, "__self__", None)  # a GridTopology's rings_from_segments
    fused = (use_native and getattr(rings, "__name__", "") == "rings_from_segments"
             and bool(getattr(grid, "blocks", ())))

    e2 = END_SMOOTHING**2 * rc2 + _TINY  # the compiled kernels' end smoothing (eq. 3.1a)

    def chunk(pts, inst):
        (p, n), (tab, *W) = pts, inst
        if fused and W:  # assembly and fold inside the compiled call (theory eq. 3.8f)
            return native.normalwash_rings_fold_chunk(p, n, tab, e2, grid, W[0], fold_rows,
                                                      _segment_normalwash)
        if fused:  # the ring assembly inside the compiled call (theory eq. 3.8b)
            r = native.normalwash_rings_chunk(p, n, tab, e2, grid, _segment_normalwash)
        else:
            if use_native:  # the compiled twin of the lines below (theory eq. 3.8)
                w = native.normalwash_chunk(p, n, tab, e2, _segment_normalwash)
            else:
                f, cx, cy, cz = _chunk_kernel(p, tab, rc2, precision)
                n = n.astype(f.dtype)
                w = (f * (cx * n[:, 0:1] + cy * n[:, 1:2] + cz * n[:, 2:3])).astype(p.dtype)
            r = rings(w)  # [c, R]: in float64 (in float32 the ring sums lose a digit)
        return r if not W else fold_rows(r, W[0])

    out = map_points(chunk, (points, normals), (table,) + fold_args, budget, a.shape[1],
                     devices=devices, native=use_native)
    return out[0] if single else out
