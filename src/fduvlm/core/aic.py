"""Per-instance geometry, wake and influence-coefficient assembly, vectorised over all
instances (theory sec. 7.1-7.2). Static topology is built with numpy from the sizes."""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import jax
import jax.numpy as jnp
import numpy as np

from . import harmonic
from .biot_savart import induced_velocity, ring_normalwash
from .inflow import inflow_wake
from .kinematics import positions_and_velocities
from .lattice import (
    GridTopology,
    collocation_points,
    grid_centroids,
    panel_normals_areas,
    ring_nodes,
)
from .wake import prescribed_wake, shaped_wake, wake_ages


@dataclass(frozen=True)
class Topology:
    """Static index structure of a case (bound and wake segments, rings, trailing edge)."""

    bound: GridTopology
    wake: GridTopology
    te: np.ndarray  # [nte] global bound-ring indices of the trailing-edge rings
    ring_slices: tuple  # per surface: slice into the P bound rings
    node_slices: tuple  # per surface: slice into the bound ring-node array
    wake_node_slices: tuple
    shapes: tuple  # per surface (nc, ns)
    nw: int

    @property
    def n_rings(self):
        return self.bound.ring_seg.shape[0]

    @property
    def nte(self):
        return self.te.size


@lru_cache(maxsize=64)
def topology(shapes: tuple, nw: int) -> Topology:
    """Build the topology for surfaces of ``shapes = ((nc, ns), ...)`` and ``nw`` wake rows."""
    b_tops, b_nodes, w_tops, w_nodes, w_order = [], [], [], [], []
    te, ring_sl, node_sl, wnode_sl = [], [], [], []
    nte = sum(ns for _, ns in shapes)
    r_off = n_off = wn_off = te_off = 0
    for nc, ns in shapes:
        b_tops.append(GridTopology.grid(nc, ns))
        nn = (nc + 1) * (ns + 1)
        b_nodes.append(nn)
        ring_sl.append(slice(r_off, r_off + nc * ns))
        node_sl.append(slice(n_off, n_off + nn))
        te.append(r_off + (nc - 1) * ns + np.arange(ns))
        w_tops.append(GridTopology.grid(nw, ns))
        wn = (nw + 1) * (ns + 1)
        w_nodes.append(wn)
        wnode_sl.append(slice(wn_off, wn_off + wn))
        j, s = np.meshgrid(np.arange(nw), np.arange(ns), indexing="ij")
        w_order.append((j * nte + te_off + s).ravel())
        r_off += nc * ns
        n_off += nn
        wn_off += wn
        te_off += ns
    return Topology(
        GridTopology.concatenate(b_tops, b_nodes),
        GridTopology.concatenate(w_tops, w_nodes, w_order),
        np.concatenate(te), tuple(ring_sl), tuple(node_sl), tuple(wnode_sl),
        tuple(shapes), nw)


def wake_grids(top: Topology, nodes):
    """Split wake nodes ``[..., Nw, 3]`` (global layout) into per-surface grids
    ``[..., nw+1, ns+1, 3]``."""
    lead = nodes.shape[:-2]
    return [nodes[..., sl, :].reshape(lead + (top.nw + 1, ns + 1, 3))
            for (_, ns), sl in zip(top.shapes, top.wake_node_slices, strict=True)]


def join_grids(grids):
    """Inverse of :func:`wake_grids` for per-surface grids ``[..., rows, ns+1, 3]`` (any
    number of rows): ``[..., N, 3]``."""
    return jnp.concatenate([g.reshape(g.shape[:-3] + (-1, 3)) for g in grids], axis=-2)


def ring_centroids(top: Topology, nodes):
    """Centroid of every bound ring ``[..., P, 3]`` (the mean of its four corners) from the
    ring nodes ``[..., Nn, 3]``: positions, or velocities (it is linear)."""
    out = []
    for (nc, ns), sl in zip(top.shapes, top.node_slices, strict=True):
        R = nodes[..., sl, :].reshape(nodes.shape[:-2] + (nc + 1, ns + 1, 3))
        out.append(grid_centroids(R).reshape(nodes.shape[:-2] + (-1, 3)))
    return jnp.concatenate(out, axis=-2)


def case_topology(case) -> Topology:
    return topology(tuple((s.nc, s.ns) for s in case.surfaces), case.n_wake_rows)


def bound_state(case, t):
    """Concatenated bound lattice at time ``t``: ring nodes ``[Nn,3]``, collocation points,
    normals, areas and ring centroids ``[P, ...]``."""
    nodes, col, nrm, area, cen = [], [], [], [], []
    for s in case.surfaces:
        X = s.nodes_at(t, case.omega)
        R = ring_nodes(X)
        n, a = panel_normals_areas(X)
        nodes.append(R.reshape(-1, 3))
        col.append(collocation_points(X, s.span_fractions()).reshape(-1, 3))
        nrm.append(n.reshape(-1, 3))
        area.append(a.reshape(-1))
        cen.append(grid_centroids(R).reshape(-1, 3))
    cat = jnp.concatenate
    return dict(nodes=cat(nodes), colloc=cat(col), normal=cat(nrm), area=cat(area),
                centroid=cat(cen))


def bound_states(case, times):
    """:func:`bound_state` and its time derivative at every time in ``times[M]``."""

    def one(t):
        return positions_and_velocities(lambda tt: bound_state(case, tt), t)

    return jax.vmap(one)(times)


def wake_nodes_and_velocity(case, times, thrust=None):
    """Wake nodes of all surfaces, concatenated ``[M, Nw, 3]``, and the marker velocity
    ``U = dX/dt + (1/dt) dX/deta`` of each node (eq. 6.1 / 13.3-13.5). The prescribed wake
    moves with the freestream, ``U = v_inf``; a rotor's inflow model (eq. 15.1) is built for
    the thrust coefficient ``thrust`` (its marker velocity is not defined: U = v_inf)."""
    if case.wake_shape is None and case.wake_model != "freestream":
        if thrust is None:
            raise ValueError("the inflow wake of a rotor needs its thrust coefficient "
                             "(core.inflow.wake_thrust)")
        x = inflow_wake(case, times, thrust)
        return x, jnp.broadcast_to(jnp.asarray(case.flow.velocity, dtype=x.dtype), x.shape)
    ages = wake_ages(case)
    xs, us = [], []
    for s in case.surfaces:
        if case.wake_shape is None:
            x = prescribed_wake(s, times, case.dt, ages, case.omega, case.flow.velocity)
            u = jnp.broadcast_to(jnp.asarray(case.flow.velocity, dtype=x.dtype), x.shape)
        else:
            x, u = shaped_wake(s, case.wake_shape, times, case.dt, case.wake_rows, case.omega,
                               case.flow.velocity)
        xs.append(x.reshape(x.shape[0], -1, 3))
        us.append(u.reshape(u.shape[0], -1, 3))
    return jnp.concatenate(xs, axis=1), jnp.concatenate(us, axis=1)


def wake_nodes(case, times, thrust=None):
    """Wake nodes of all surfaces, concatenated: ``[M, Nw, 3]``."""
    return wake_nodes_and_velocity(case, times, thrust)[0]


def shed_weights(case, times):
    """``W[i, j, m]``: weight of ``G_TE(t_m)`` in wake row j at instance i (eq. 7.2),
    ``G_TE(t_i - a_(j+1) dt) = sum_m W_ijm G_TE(t_m)`` with ``a`` the node rows' ages
    (``a_j = j`` in the near wake, eq. 15.6 in the far wake)."""
    ages = jnp.asarray(wake_ages(case))[1:]
    tau = times[:, None] - ages[None, :] * case.dt
    return harmonic.interpolation_weights(tau, case.harmonics, case.omega)


def core_radius_sq(case):
    """Vortex core radius squared ``rc^2`` (eq. 3.2): ``core_radius`` if set, else
    ``core * core_length`` (the lattice's mean chord; the reference chord for a case built
    from traced surfaces without a ``core_length``)."""
    if case.core_radius > 0:
        return case.core_radius**2
    length = case.core_length if case.core_length is not None else case.reference.chord
    return (case.core * length) ** 2


def wake_core_sq(case):
    """Core radius squared of the wake's segments (eq. 3.2c): ``wake_core * core_length``
    if ``wake_core`` is set (a tip vortex's physical core, 5-10% of the chord at formation),
    else the bound core (:func:`core_radius_sq`)."""
    if case.wake_core is None:
        return core_radius_sq(case)
    length = case.core_length if case.core_length is not None else case.reference.chord
    return (case.wake_core * length) ** 2


def _own_wake_core(case):
    """True if the wake's core differs from the bound one (``wake_core`` set)."""
    return case.wake_core is not None


def load_fractions(case):
    """Where each bound segment's load is evaluated, as a fraction of the way from its
    start to its end, ``[S]`` (numpy, static; eq. 8.1a): a spanwise segment of strip j at
    the strip's collocation fraction (eq. 4.7a: the spacing parameter's midpoint, 1/2 for
    uniform spacing), a chordwise segment at its midpoint. Segment order as
    :meth:`~fduvlm.core.lattice.GridTopology.grid`: the ``(nc+1) ns`` spanwise segments row
    by row, then the ``nc (ns+1)`` chordwise ones, surface after surface."""
    return np.concatenate([surface_load_fractions(s) for s in case.surfaces])


def surface_load_fractions(surface):
    """:func:`load_fractions` of one surface's segments ``[(nc+1) ns + nc (ns+1)]``."""
    nc, ns = surface.nc, surface.ns
    return np.concatenate([np.tile(np.asarray(surface.span_fractions(), dtype=float), nc + 1),
                           np.full(nc * (ns + 1), 0.5)])


def segments(nodes, top: GridTopology):
    return nodes[..., top.seg_a, :], nodes[..., top.seg_b, :]


MIRROR = np.array([1.0, -1.0, 1.0])  # the reflection R about the plane y = 0 (eq. 3.7)


def _with_images(case, points, *vectors):
    """``(k, points, vectors)``: for a mirror-symmetric case (theory sec. 3.7) the points
    ``[(M,) Q, 3]`` followed by their images ``R p`` (and each vector ``v`` by ``R v``) on the
    point axis, ``k = Q``; otherwise unchanged, ``k = None``."""
    if case.symmetry != "xz":
        return None, points, vectors
    ax = points.ndim - 2
    m = jnp.asarray(MIRROR, dtype=points.dtype)
    return (points.shape[ax], jnp.concatenate([points, points * m], ax),
            tuple(jnp.concatenate([v, v * m], ax) for v in vectors))


def segment_velocity(case, points, a, b, gamma, rc2=None):
    """Velocity at ``points[(M,) Q, 3]`` of segments ``a -> b`` of strengths ``gamma`` with the
    case's budget, devices and kernel precision and the core ``rc2`` (a scalar or one per
    segment; None: the bound core, eq. 3.1-3.2); a mirror-symmetric case adds their mirror
    image, ``v(p) + R v(R p)`` (eq. 3.7)."""
    k, pts, _ = _with_images(case, points)
    rc2 = core_radius_sq(case) if rc2 is None else rc2
    v = induced_velocity(pts, a, b, gamma, rc2, budget=case.memory_budget,
                         devices=case.devices, precision=case.precision)
    if k is None:
        return v
    ax = points.ndim - 2
    lo, hi = jnp.split(v, [k], axis=ax)
    return lo + hi * jnp.asarray(MIRROR, dtype=v.dtype)


def normalwash(case, points, normals, a, b, rings, post=None, post_args=(), rc2=None):
    """:func:`~fduvlm.core.biot_savart.ring_normalwash` with the case's budget, devices and
    kernel precision and the core ``rc2`` (None: the bound core); a mirror-symmetric case
    adds the image lattice's normal wash, ``n . R v(R p) = (R n) . v(R p)`` (eq. 3.7): the
    points and normals are mirrored, not the segments, and ``post`` (linear) may fold before
    the halves are summed."""
    k, pts, (nrm,) = _with_images(case, points, normals)
    rc2 = core_radius_sq(case) if rc2 is None else rc2
    w = ring_normalwash(pts, nrm, a, b, rc2, rings, post=post,
                        post_args=post_args, budget=case.memory_budget, devices=case.devices,
                        precision=case.precision)
    if k is None:
        return w
    lo, hi = jnp.split(w, [k], axis=points.ndim - 2)
    return lo + hi


def lattice_velocity(case, top: Topology, points, bound_nodes, wake_nodes, G, Gw):
    """Velocity induced by the whole lattice (bound and wake rings, eq. 3.1-3.4, with the
    mirror image of a symmetric case, eq. 3.7) at ``points[(M,) Q, 3]``; ``G[(M,) P]`` bound
    and ``Gw[(M,) nw*nte]`` wake ring circulations (row-interleaved). The one place where
    loads, the force-free residual and the free wake of the marching twin evaluate induced
    velocities."""
    ab, bb = segments(bound_nodes, top.bound)
    aw, bw = segments(wake_nodes, top.wake)
    ax = ab.ndim - 2
    rc2 = None
    if _own_wake_core(case):  # one core per segment: the bound's, then the wake's (eq. 3.2c)
        rc2 = jnp.concatenate([jnp.full(ab.shape[ax], core_radius_sq(case)),
                               jnp.full(aw.shape[ax], wake_core_sq(case))])
    return segment_velocity(
        case, points, jnp.concatenate([ab, aw], ax), jnp.concatenate([bb, bw], ax),
        jnp.concatenate([top.bound.segment_strengths(G), top.wake.segment_strengths(Gw)], -1),
        rc2)


def influence(case, top: Topology, geo, wnodes, W):
    """Bound AIC ``A[M, P, P]`` and folded wake influence ``C[M, P, M, nte]`` (eq. 7.1-7.2),
    all instances in one chunked map (with the mirror image of a symmetric case, eq. 3.7)."""
    nte, nw = top.nte, top.nw
    ab, bb = segments(geo["nodes"], top.bound)
    aw, bw = segments(wnodes, top.wake)
    A = normalwash(case, geo["colloc"], geo["normal"], ab, bb, top.bound.rings_from_segments)

    def fold(r, W_i):  # [c, nw*nte] (row-interleaved) -> [c, M, nte]
        return jnp.einsum("pjt,jm->pmt", r.reshape(r.shape[0], nw, nte), W_i)

    C = normalwash(case, geo["colloc"], geo["normal"], aw, bw, top.wake.rings_from_segments,
                   post=fold, post_args=(W,), rc2=wake_core_sq(case))
    return A, C


def rhs(case, geo, geo_dot):
    """Flow tangency right-hand side ``b_i = -(v_inf - xdot_i) . n_i`` ``[M, P]`` (eq. 7.1)."""
    v = jnp.asarray(case.flow.velocity, dtype=float) - geo_dot["colloc"]
    return -jnp.sum(v * geo["normal"], axis=-1)
