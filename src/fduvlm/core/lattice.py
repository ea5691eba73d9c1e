"""Vortex-ring lattice built from panel nodes, and the static segment topology
(theory sec. 4.2 and 3.3).

Rings are shifted a quarter panel downstream; the last ring row ends a quarter of the last
panel behind the trailing edge. Collocation points at the panel 3/4-chord, spanwise at the
spacing parameter's midpoint (eq. 4.7a; mid-span for uniform spacing); normals from the panel
diagonals, pointing to the lifting side.
"""

from __future__ import annotations

from dataclasses import dataclass

import jax
import jax.numpy as jnp
import numpy as np

from ..errors import FduvlmInputError


@jax.custom_jvp
def materialize(x):
    """``x``, computed once into memory before its consumers read it (theory 3.9).

    XLA fuses an elementwise producer into each consumer and recomputes it per element read:
    the wake nodes' kinematics (a sine and a cosine per node coordinate) were evaluated again
    for every segment endpoint gathered from them (3.6 of a small rotor's 16.5 ms of
    operator time). XLA:CPU drops ``lax.optimization_barrier``; a ``while_loop`` whose trip
    count it cannot know is a boundary no fusion crosses. The loop runs only if ``x``'s
    first element is NaN, and then returns all NaN; otherwise it does not run and returns
    ``x`` bit for bit. The tangent is the identity (linear, so reverse mode transposes it)."""
    if x.size == 0:
        return x
    flag = jnp.isnan(x.ravel()[0]).astype(jnp.int32)

    def body(c):
        return jnp.full_like(c[0], jnp.nan), c[1] + 1

    return jax.lax.while_loop(lambda c: c[1] < flag, body, (x, jnp.int32(0)))[0]


@materialize.defjvp
def _materialize_jvp(primals, tangents):
    return materialize(primals[0]), tangents[0]


def ring_nodes(X):
    """Vortex-ring corner nodes ``[nc+1, ns+1, 3]`` from panel nodes ``X`` (eq. 4.6)."""
    inner = X[:-1] + 0.25 * (X[1:] - X[:-1])
    last = X[-1:] + 0.25 * (X[-1:] - X[-2:-1])
    return jnp.concatenate([inner, last], axis=0)


def collocation_points(X, span_fractions=None):
    """Panel collocation points ``[nc, ns, 3]`` (eq. 4.7): at 3/4 of the panel chord, and
    spanwise at ``span_fractions[ns]`` of the panel width (None: mid-span, 1/2)."""
    q = X[:-1] + 0.75 * (X[1:] - X[:-1])
    if span_fractions is None:
        return 0.5 * (q[:, :-1] + q[:, 1:])
    t = jnp.asarray(span_fractions, dtype=q.dtype)[None, :, None]
    return q[:, :-1] + t * (q[:, 1:] - q[:, :-1])


def panel_normals_areas(X):
    """Unit normals ``[nc, ns, 3]`` and areas ``[nc, ns]`` from the panel diagonals (eq. 4.8)."""
    d1 = X[1:, 1:] - X[:-1, :-1]
    d2 = X[:-1, 1:] - X[1:, :-1]
    c = jnp.cross(d1, d2)
    norm = jnp.linalg.norm(c, axis=-1)
    return c / norm[..., None], 0.5 * norm


def grid_centroids(R):
    """Centroids ``[..., nc, ns, 3]`` (the mean of the four corners) of the quadrilaterals of
    a node grid ``[..., nc+1, ns+1, 3]``; numpy in, numpy out (JAX in, JAX out)."""
    return 0.25 * (R[..., :-1, :-1, :] + R[..., 1:, :-1, :] + R[..., :-1, 1:, :]
                   + R[..., 1:, 1:, :])


def _areas(X):
    """Panel areas ``[..., nc, ns]`` of concrete node grids ``[..., nc+1, ns+1, 3]`` (half the
    diagonals' cross product)."""
    c = np.cross(X[..., 1:, 1:, :] - X[..., :-1, :-1, :], X[..., :-1, 1:, :] - X[..., 1:, :-1, :])
    return 0.5 * np.sqrt(dot3(c, c))


def _zero_area(X):
    """Panel areas ``[..., nc, ns]`` of node grids ``X[..., nc+1, ns+1, 3]`` and which are
    zero: at most 1e-12 of the squared largest extent of their own grid."""
    area = _areas(X)
    pts = X.reshape(X.shape[:-3] + (-1, 3))
    scale = np.maximum(np.ptp(pts, axis=-2).max(axis=-1), 1e-300)
    return area, area <= 1e-12 * (scale**2)[..., None, None]


def first_bad_panels(X):
    """The first instance of node grids ``X[M, nc+1, ns+1, 3]`` that :func:`check_panels`
    would refuse (a zero-area panel), or None: every instance in one pass."""
    bad = _zero_area(np.asarray(X))[1].reshape(len(X), -1).any(axis=1)
    return int(np.argmax(bad)) if bad.any() else None


def check_panels(X, name="surface"):
    """Reject zero-area panels in a concrete node array (before any solve)."""
    area, zero = _zero_area(np.asarray(X))
    bad = np.argwhere(zero)
    if bad.size:
        i, j = bad[0]
        raise FduvlmInputError(
            f"{name} panel ({i}, {j})", f"area {area[i, j]:.3e} m^2",
            "panels must have non-zero area; check chord, span and the node order")


def check_chord_order(X, v_rel, name="surface"):
    """Reject a lattice whose chordwise node order runs against the flow it sees: the wake is
    shed from the last chordwise row (eq. 6.1), so a mesh given trailing edge first would
    shed it from the leading edge — a solve that runs and is wrong. ``X[nc+1, ns+1, 3]``
    concrete nodes, ``v_rel[nc+1, ns+1, 3]`` the flow relative to them (``v_inf - xdot``).
    Refused only when the trailing edge is upstream at every station that sees flow (a
    retreating rotor blade in reverse flow has it upstream over part of its span, rightly);
    where the surface sees no flow at t = 0 the check is skipped."""
    chord = X[-1] - X[0]  # leading to trailing edge, per spanwise station
    v = v_rel[-1]
    speed = np.linalg.norm(v, axis=-1)
    length = np.linalg.norm(chord, axis=-1)  # 0 at an elliptic wing's tips
    seen = (speed > 1e-9 * max(float(speed.max()), 1e-300)) & (
        length > 1e-12 * max(float(length.max()), 1e-300))
    if not seen.any():
        return
    cos = np.sum(chord * v, -1)[seen] / (length[seen] * speed[seen])
    if np.all(cos < 0.0):
        raise FduvlmInputError(
            f"{name} chordwise node order", f"trailing edge upstream at "
            f"{int(np.sum(cos < 0.0))} of {cos.size} stations (mean cos {np.mean(cos):+.2f} "
            "between chord and relative flow)",
            "the first chordwise row must be the leading edge and the last the trailing edge, "
            "where the wake is shed: reverse the mesh's first axis (points[::-1])")


def check_overlap(grids, names):
    """Reject two surfaces whose panels lie on top of each other (coincident lattices make
    the influence matrix singular: two rings, one collocation point). ``grids``: concrete
    node arrays ``[nc+1, ns+1, 3]``; coincident means a panel centroid of one within 1e-6 of
    the smaller panel size of a panel centroid of the other."""
    if len(grids) < 2:
        return
    cen = [grid_centroids(X).reshape(-1, 3) for X in grids]
    size = [float(np.sqrt(_areas(X).min())) for X in grids]
    for a in range(len(grids)):
        for b in range(a + 1, len(grids)):
            tol = 1e-6 * min(size[a], size[b])
            d, _, _ = nearest_segment(cen[a], cen[b], cen[b])  # points as zero-length segments
            if d <= tol:
                raise FduvlmInputError(
                    f"{names[a]} and {names[b]}", f"panel centroids {d:.2e} m apart",
                    "two surfaces lie on top of each other (coincident lattices make the "
                    "influence matrix singular); move or remove one")


@dataclass(frozen=True)
class GridTopology:
    """Segments and rings of one structured ``[nr+1, ns+1]`` node grid (numpy, static).

    Spanwise segments ``(i, j)``: node (i, j) -> (i, j+1), i = 0..nr, j = 0..ns-1.
    Chordwise segments ``(i, j)``: node (i, j) -> (i+1, j), i = 0..nr-1, j = 0..ns.
    Ring (i, j) = +span(i, j) + chord(i, j+1) - span(i+1, j) - chord(i, j) (eq. 3.3).
    """

    seg_a: np.ndarray  # [S] node indices
    seg_b: np.ndarray
    ring_seg: np.ndarray  # [R, 4]
    ring_sign: np.ndarray  # [R, 4]
    trailing_span: np.ndarray  # [S] bool: spanwise segments of the last node row
    blocks: tuple = ()  # per grid: (first segment, nr, ns)
    rows_interleaved: bool = False  # ring order (row, grid, column) instead of (grid, row, col)

    @classmethod
    def grid(cls, nr: int, ns: int):
        node = np.arange((nr + 1) * (ns + 1)).reshape(nr + 1, ns + 1)
        span_a = node[:, :-1].ravel()
        span_b = node[:, 1:].ravel()
        n_span = span_a.size
        chord_a = node[:-1, :].ravel()
        chord_b = node[1:, :].ravel()
        sid = np.arange(n_span).reshape(nr + 1, ns)
        cid = n_span + np.arange(chord_a.size).reshape(nr, ns + 1)
        ring_seg = np.stack(
            [sid[:-1, :], cid[:, 1:], sid[1:, :], cid[:, :-1]], axis=-1).reshape(-1, 4)
        ring_sign = np.tile(np.array([1.0, 1.0, -1.0, -1.0]), (nr * ns, 1))
        trailing = np.zeros(n_span + chord_a.size, dtype=bool)
        trailing[sid[-1]] = True
        return cls(np.concatenate([span_a, chord_a]), np.concatenate([span_b, chord_b]),
                   ring_seg, ring_sign, trailing, ((0, nr, ns),))

    @staticmethod
    def concatenate(tops, node_counts, ring_order=None):
        """Join several grids into one flat topology (node and segment indices offset).

        ``ring_order`` (optional) gives, per grid, the global index of each of its rings.
        """
        sa, sb, rs, rsg, tr, blocks = [], [], [], [], [], []
        node_off = 0
        seg_off = 0
        for t, nn in zip(tops, node_counts, strict=True):
            blocks.extend((o + seg_off, nr, ns) for o, nr, ns in t.blocks)
            sa.append(t.seg_a + node_off)
            sb.append(t.seg_b + node_off)
            rs.append(t.ring_seg + seg_off)
            rsg.append(t.ring_sign)
            tr.append(t.trailing_span)
            node_off += nn
            seg_off += t.seg_a.size
        ring_seg = np.concatenate(rs)
        ring_sign = np.concatenate(rsg)
        if ring_order is not None:
            order = np.concatenate(ring_order)
            inv = np.empty_like(order)
            inv[order] = np.arange(order.size)
            ring_seg = ring_seg[inv]
            ring_sign = ring_sign[inv]
        return GridTopology(np.concatenate(sa), np.concatenate(sb), ring_seg, ring_sign,
                            np.concatenate(tr), tuple(blocks), ring_order is not None)

    def block_runs(self):
        """The grids in runs of equal size: ``((first segment, k, nr, ns), ...)``, ``k``
        consecutive grids of ``nr x ns`` rings (a rotor's blades: one run), so that the
        operations below act on each run at once (``[..., k, nr, ns]``) instead of on each
        grid in a Python loop (theory 4.9)."""
        out = []
        for off, nr, ns in self.blocks:
            if out and out[-1][2:] == [nr, ns] and off == out[-1][0] + out[-1][1] * (
                    (nr + 1) * ns + nr * (ns + 1)):
                out[-1][1] += 1
            else:
                out.append([off, 1, nr, ns])
        return tuple(tuple(r) for r in out)

    def _split_rings(self, x):
        """Ring values ``x[..., R]`` as per-run ``[..., k, nr, ns]`` arrays (:meth:`block_runs`)."""
        lead = x.shape[:-1]
        out, off = [], 0
        if self.rows_interleaved:
            nr = self.blocks[0][1]
            x = x.reshape(lead + (nr, -1))
            for _, k, _, ns in self.block_runs():
                part = x[..., off:off + k * ns].reshape(lead + (nr, k, ns))
                out.append(jnp.moveaxis(part, -2, -3))
                off += k * ns
            return out
        for _, k, nr, ns in self.block_runs():
            out.append(x[..., off:off + k * nr * ns].reshape(lead + (k, nr, ns)))
            off += k * nr * ns
        return out

    def _join_rings(self, parts):
        """Inverse of :meth:`_split_rings` for per-run ``[..., k, nr, ns]`` arrays."""
        lead = parts[0].shape[:-3]
        if self.rows_interleaved:
            return jnp.concatenate([jnp.moveaxis(p, -3, -2).reshape(
                p.shape[:-3] + (p.shape[-2], -1)) for p in parts], axis=-1).reshape(lead + (-1,))
        return jnp.concatenate([p.reshape(lead + (-1,)) for p in parts], axis=-1)

    def rings_from_segments(self, w):
        """Ring values from per-segment values ``w[..., S]`` (eq. 3.3) by slicing the
        structured blocks: ``ring = span(i,j) + chord(i,j+1) - span(i+1,j) - chord(i,j)``."""
        lead = w.shape[:-1]
        parts = []
        for off, k, nr, ns in self.block_runs():
            n_span = (nr + 1) * ns
            wb = w[..., off:off + k * (n_span + nr * (ns + 1))].reshape(lead + (k, -1))
            sp = wb[..., :n_span].reshape(lead + (k, nr + 1, ns))
            ch = wb[..., n_span:].reshape(lead + (k, nr, ns + 1))
            parts.append(sp[..., :-1, :] - sp[..., 1:, :] + ch[..., :, 1:] - ch[..., :, :-1])
        return self._join_rings(parts)

    def segment_strengths(self, gamma):
        """Net segment circulation from ring circulations ``gamma[..., R]`` (eq. 3.4):
        ``span(i,j) = G(i,j) - G(i-1,j)``, ``chord(i,j) = G(i,j-1) - G(i,j)`` (G = 0 outside)."""
        lead = gamma.shape[:-1]
        out = []
        nd = gamma.ndim  # the run axis k in front of each grid's (nr, ns)
        for G in self._split_rings(gamma):
            rows = jnp.pad(G, [(0, 0)] * nd + [(1, 1), (0, 0)])
            cols = jnp.pad(G, [(0, 0)] * nd + [(0, 0), (1, 1)])
            k = G.shape[-3]
            out.append(jnp.concatenate(
                [(rows[..., 1:, :] - rows[..., :-1, :]).reshape(lead + (k, -1)),
                 (cols[..., :, :-1] - cols[..., :, 1:]).reshape(lead + (k, -1))],
                axis=-1).reshape(lead + (-1,)))
        return jnp.concatenate(out, axis=-1)


def grid_segments(R):
    """Endpoints ``(a, b)`` ``[..., S, 3]`` of every segment of a node grid
    ``R[..., nr+1, ns+1, 3]`` (leading axes: instances): its spanwise segments row by row,
    then its chordwise ones (numpy for a numpy grid, else JAX; ``R``'s last axis may have
    any length)."""
    xp = np if isinstance(R, np.ndarray) else jnp
    lead = R.shape[:-3] + (-1, R.shape[-1])
    a = xp.concatenate([R[..., :, :-1, :].reshape(lead), R[..., :-1, :, :].reshape(lead)], -2)
    b = xp.concatenate([R[..., :, 1:, :].reshape(lead), R[..., 1:, :, :].reshape(lead)], -2)
    return a, b


def dot3(x, y):
    """``sum(x * y, -1)`` over a trailing axis of 3, component by component (numpy's
    reduction over so short an axis is several times slower than three products)."""
    return x[..., 0] * y[..., 0] + x[..., 1] * y[..., 1] + x[..., 2] * y[..., 2]


def _point_segment_distance(p, a, b):
    """Distance from ``p[..., 3]`` to the segment ``a -> b`` (broadcast)."""
    ab = b - a
    pa = p - a
    t = np.clip(dot3(pa, ab) / np.maximum(dot3(ab, ab), 1e-300), 0.0, 1.0)
    r = pa - t[..., None] * ab
    return np.sqrt(dot3(r, r))


_NEIGHBOURS = np.stack(np.meshgrid(*[np.arange(-1, 2)] * 3, indexing="ij"), -1).reshape(-1, 3)


def _cell_pairs(points, mid, lo, c, chunk):
    """Every (point, segment) pair whose segment midpoint lies in one of the 27 cells of
    side ``c`` around the point's cell (cells of a grid anchored at ``lo``), as ``(e, s)``
    index arrays of about ``chunk`` pairs at a time (whole points per batch). A midpoint
    within ``c`` of the point along every axis is always among them."""
    ip = np.floor((points - lo) / c).astype(np.int64) + 1  # >= 1: a neighbour is >= 0
    im = np.floor((mid - lo) / c).astype(np.int64) + 1
    n = np.maximum(ip.max(0), im.max(0)) + 2
    key = lambda q: q[..., 0] + n[0] * (q[..., 1] + n[1] * q[..., 2])  # noqa: E731
    order = np.argsort(key(im), kind="stable")
    sk = key(im)[order]
    pk = key(ip[:, None, :] + _NEIGHBOURS[None])  # [P, 27]
    start = np.searchsorted(sk, pk, "left")
    count = np.searchsorted(sk, pk, "right") - start
    per_point = np.cumsum(count.sum(axis=1))
    first = 0
    while first < len(points):
        done = per_point[first - 1] if first else 0
        last = max(first + 1, int(np.searchsorted(per_point, done + chunk, "right")))
        st, ct = start[first:last].ravel(), count[first:last].ravel()
        total = int(ct.sum())
        e = np.repeat(np.repeat(np.arange(first, last), len(_NEIGHBOURS)), ct)
        ramp = np.arange(total) - np.repeat(np.cumsum(ct) - ct, ct)
        yield e, order[np.repeat(st, ct) + ramp]
        first = last


def _pieces(a, b, extent, cap):
    """Cut every segment longer than the 90th percentile of the lengths into equal pieces no
    longer than it (the distance to a segment is the least over its pieces), so that one long
    segment (a steady wake's single row, a far wake's coarse ring) does not set the cell size
    for all: ``(a', b', owner)``, at most about ``cap`` pieces."""
    half = 0.5 * np.linalg.norm(b - a, axis=-1)
    h0 = max(float(np.percentile(half, 90)), 1e-9 * extent, 1e-300)
    k = np.ceil(half / h0).astype(np.int64)
    while k.sum() > cap:
        h0 *= 2.0
        k = np.ceil(half / h0).astype(np.int64)
    k = np.maximum(k, 1)
    if k.max() == 1:
        return a, b, np.arange(len(a))
    owner = np.repeat(np.arange(len(a)), k)
    j = np.arange(int(k.sum())) - np.repeat(np.cumsum(k) - k, k)
    ab = (b - a)[owner]
    kk = k[owner][:, None]
    return a[owner] + (j[:, None] / kk) * ab, a[owner] + ((j[:, None] + 1) / kk) * ab, owner


def _box_gap(lo, hi, slo, shi):
    """Distance between axis-aligned boxes ``[lo, hi]`` and ``[slo, shi]`` (broadcast; 0
    where they overlap): no point of the one is nearer than this to any of the other."""
    gap = np.maximum(np.maximum(slo - hi, lo - shi), 0.0)
    return np.sqrt(dot3(gap, gap))


FEW_PAIRS = 1 << 15  # up to this many pairs nearest_segment_grouped evaluates them all
GROUPED_PAIRS = 1 << 20  # beyond this many candidate pairs it takes the cell list


def nearest_segment_grouped(points, pvalid, a, b, svalid):
    """Smallest distance from a point to a segment of the same group: ``points[M, E, 3]``,
    segments ``a[M, S] -> b[M, S]``; ``(d, i, e, s)`` with the group and the point's and the
    segment's index in it, ``None`` where no pair is to be measured (numpy, exact; theory
    3.2a). Which pairs: ``svalid[M, S]`` bool and ``pvalid[M, E]`` (every used segment
    against every used point of its group), or ``svalid`` ints and ``pvalid[K, M, E]``: a
    segment with ``svalid = k >= 0`` is measured against the points of set ``k`` (-1: not
    used), so that one search serves segments that see different points.

    Branch and bound on boxes: a segment's box is no nearer to its group's box of points
    than the gap between the two boxes, and that gap is a lower bound on the segment's
    distance to every point of the group. The exact distances of the few segments with the
    smallest gaps give an upper bound ``U``; only segments whose gap is at most ``U`` can hold
    the minimum, and they are evaluated against the points (a wake's segments are mostly far
    from the lattice: on the built-in rotor 126 of 12,150 are left). Beyond
    :data:`GROUPED_PAIRS` candidate pairs the cell list (:func:`nearest_segment`) searches
    each group's candidates. Non-finite coordinates of a used point or segment give
    ``(nan, 0, 0, 0)``."""
    points, a, b = (np.asarray(x, float) for x in (points, a, b))
    pvalid, svalid = np.asarray(pvalid, bool), np.asarray(svalid)
    if pvalid.ndim == 2:
        pvalid = pvalid[None]
        svalid = np.where(svalid.astype(bool), 0, -1)
    M, S = a.shape[:2]
    E = points.shape[1]
    nonempty = pvalid.any(axis=2)  # [K, M]: a segment whose point set is empty: nothing
    used = (svalid >= 0) & nonempty[np.maximum(svalid, 0), np.arange(M)[:, None]]
    if not used.any():
        return None
    anyp = pvalid.any(axis=0)  # [M, E]: used by some segment
    if not (np.isfinite(a).all() and np.isfinite(b).all() and np.isfinite(points).all()):
        if not (np.isfinite(a[used]).all() and np.isfinite(b[used]).all()
                and np.isfinite(points[anyp]).all()):
            return float("nan"), 0, 0, 0
    inf = np.inf

    def exact(idx):  # used segments (flat indices) against their points
        out = (inf, 0, 0, 0)
        step = max(1, (1 << 16) // E)  # bounded temporaries
        for k in range(0, len(idx), step):
            g, j = np.divmod(idx[k:k + step], S)
            d = _point_segment_distance(points[g], a[g, j][:, None], b[g, j][:, None])
            d = np.where(pvalid[svalid[g, j], g], d, inf)  # [C, E]
            c, e = divmod(int(np.argmin(d)), E)
            if d[c, e] < out[0]:
                out = (float(d[c, e]), int(g[c]), e, int(j[c]))
        return out

    if used.sum() * E <= FEW_PAIRS:  # few pairs: all of them
        return exact(np.flatnonzero(used))
    lo = np.where(anyp[..., None], points, inf).min(axis=1)[:, None]  # [M, 1, 3]
    hi = np.where(anyp[..., None], points, -inf).max(axis=1)[:, None]
    with np.errstate(invalid="ignore"):  # an unused non-finite segment: not a candidate
        gap = np.where(used, _box_gap(lo, hi, np.minimum(a, b), np.maximum(a, b)), inf)
    gap = gap.ravel()
    k0 = min(8, int(used.sum()))
    best = exact(np.argpartition(gap, k0 - 1)[:k0])
    # the bound with a margin for the gap's and the distance's own rounding
    cand = np.flatnonzero(gap <= best[0] * (1.0 + 1e-12))
    if len(cand) * E <= FEW_PAIRS:
        return min(best, exact(cand))
    if len(cand) * E <= GROUPED_PAIRS:
        return min(best, _leaf_search(points, pvalid, a, b, svalid, cand, best[0]))
    gc, jc = np.divmod(cand, S)
    kc = svalid[gc, jc]
    for g, k in sorted(set(zip(gc.tolist(), kc.tolist(), strict=True))):  # cell list,
        # group by group and set by set
        j = jc[(gc == g) & (kc == k)]
        use = np.flatnonzero(pvalid[k, g])
        d, e, i = nearest_segment(points[g, use], a[g, j], b[g, j])
        if (d, g, int(use[e])) < best[:3]:
            best = (d, g, int(use[e]), int(j[i]))
    return best


LEAF = 16  # points per leaf box of _leaf_search


def _leaf_search(points, pvalid, a, b, svalid, cand, bound):
    """The exact least distance of ``nearest_segment_grouped``'s candidate segments ``cand``
    (flat indices into ``[M, S]``) to their points, ``(d, g, e, s)``, evaluating only the
    pairs whose boxes are within ``bound``: each instance's points (per point set) are cut
    into leaves of :data:`LEAF` consecutive points (neighbours on the lattice: a spanwise
    strip's centres or segments) with their own boxes, and a candidate is measured against
    the points of the leaves no farther than ``bound`` from its box (a leaf's box gap is a
    lower bound on the distance to each of its points, as in the search above). On the
    benchmarks' edgewise rotor 2 of 3 of the candidates' pairs are left out."""
    M, S = a.shape[:2]
    E = points.shape[1]
    nl = -(-E // LEAF)
    pad = nl * LEAF - E
    P = np.concatenate([points, np.zeros((M, pad, 3))], axis=1).reshape(M, nl, LEAF, 3)
    V = np.concatenate([pvalid, np.zeros(pvalid.shape[:2] + (pad,), bool)], axis=2)
    V = V.reshape(V.shape[:2] + (nl, LEAF))  # [K, M, nl, LEAF]
    lo = np.where(V[..., None], P[None], np.inf).min(axis=3)  # [K, M, nl, 3]
    hi = np.where(V[..., None], P[None], -np.inf).max(axis=3)
    g, j = np.divmod(cand, S)
    k = svalid[g, j]
    sa, sb = a[g, j], b[g, j]  # [C, 3]
    with np.errstate(invalid="ignore"):  # an empty leaf's box: inf - inf, not a candidate
        gap = _box_gap(lo[k, g], hi[k, g], np.minimum(sa, sb)[:, None],
                       np.maximum(sa, sb)[:, None])  # [C, nl]
    c, leaf = np.nonzero(gap <= bound * (1.0 + 1e-12))
    out = (np.inf, 0, 0, 0)
    step = max(1, (1 << 16) // LEAF)  # bounded temporaries
    for q in range(0, len(c), step):
        cq, lq = c[q:q + step], leaf[q:q + step]
        d = _point_segment_distance(P[g[cq], lq], sa[cq][:, None], sb[cq][:, None])
        d = np.where(V[k[cq], g[cq], lq], d, np.inf)  # [Q, LEAF]
        r, t = divmod(int(np.argmin(d)), LEAF)
        if d[r, t] < out[0]:
            out = (float(d[r, t]), int(g[cq[r]]), int(lq[r]) * LEAF + t, int(j[cq[r]]))
    return out


BRUTE_PAIRS = 1 << 12  # up to this many (point, segment) pairs the search evaluates them all


def nearest_segment(points, a, b, chunk=1 << 18):
    """Smallest distance from any of ``points[E, 3]`` to any segment ``a[S] -> b[S]``, and
    the point's and the segment's index: ``(d, e, s)`` (numpy, exact; theory 3.2a).

    A cell list on the segment midpoints prunes the pairs: with cells of side ``c``, every
    segment whose midpoint lies within ``c`` of a point (along each axis) is found among the
    27 cells around the point's, and a segment of half-length ``h`` nearer than ``d`` has its
    midpoint within ``d + h``; so the least distance ``d`` found is exact once
    ``d + h_max <= c``, and otherwise one more pass with ``c = d + h_max`` makes it so
    (``c`` starts at ``2 h_max`` and doubles while no pair is found). Segments longer than
    most are cut into pieces first, so that ``h_max`` is a typical half-length; pairs are
    evaluated ``chunk`` at a time (bounded memory). Up to :data:`BRUTE_PAIRS` pairs the cell
    list costs more than it saves (the overlap check's few centroids: a 2-blade rotor's
    check 4.4 -> 2.5 ms; from about 2e4 pairs the cell list is faster): every pair is
    evaluated at once. Non-finite coordinates give
    ``(nan, 0, 0)``."""
    points, a, b = (np.asarray(x, float) for x in (points, a, b))
    if len(points) == 0 or len(a) == 0:
        raise ValueError("nearest_segment needs at least one point and one segment")
    if not (np.isfinite(points).all() and np.isfinite(a).all() and np.isfinite(b).all()):
        return float("nan"), 0, 0  # no distance to report (a solve that failed upstream)
    if len(points) * len(a) <= BRUTE_PAIRS:  # few pairs: all of them, in one evaluation
        d = _point_segment_distance(points[:, None], a[None], b[None])  # [E, S]
        k = int(np.argmin(d))
        return float(d.flat[k]), k // len(a), k % len(a)
    lo = np.minimum(points.min(0), np.minimum(a, b).min(0))
    extent = float(np.max(np.maximum(points.max(0), np.maximum(a, b).max(0)) - lo))
    a, b, owner = _pieces(a, b, extent, cap=4 * len(a) + 100_000)
    mid = 0.5 * (a + b)
    hmax = float(0.5 * np.linalg.norm(b - a, axis=-1).max())
    c = max(2.0 * hmax, 1e-6 * extent, 1e-300)
    if extent / c > 2.0**20:  # keep the cell keys within int64
        c = extent / 2.0**20
    best, be, bs = np.inf, 0, 0
    while True:
        for ek, sk in _cell_pairs(points, mid, lo, c, chunk):
            if len(ek) == 0:
                continue
            d = _point_segment_distance(points[ek], a[sk], b[sk])
            j = int(np.argmin(d))
            if d[j] < best:
                best, be, bs = float(d[j]), int(ek[j]), int(owner[sk[j]])
        if best + hmax <= c:
            return best, be, bs
        c = best + hmax if np.isfinite(best) else 2.0 * c
