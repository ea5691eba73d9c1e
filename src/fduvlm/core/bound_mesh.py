"""The bound lattice at the instances (theory sec. 4-5): ring nodes, collocation points,
normals, areas and centroids and their time derivatives, and where each bound segment takes
its load (eq. 8.1a). The core of the OpenMDAO ``bound_mesh`` stage."""

from __future__ import annotations

import jax
import numpy as np

from .kinematics import positions_and_velocities
from .lattice import collocation_points, grid_centroids, panel_normals_areas, ring_nodes
from .stacking import concat_map
from .topology import Topology, bound_run_grids, join_runs


def surface_lattice(surface, t, omega):
    """One surface's bound lattice at time ``t``: ring nodes ``[Nn_s, 3]``, collocation
    points, normals, areas and ring centroids ``[P_s, ...]``."""
    X = surface.nodes_at(t, omega)
    R = ring_nodes(X)
    n, a = panel_normals_areas(X)
    return dict(nodes=R.reshape(-1, 3),
                colloc=collocation_points(X, surface.span_fractions()).reshape(-1, 3),
                normal=n.reshape(-1, 3), area=a.reshape(-1),
                centroid=grid_centroids(R).reshape(-1, 3))


def bound_state(case, t):
    """Concatenated bound lattice at time ``t``: ring nodes ``[Nn,3]``, collocation points,
    normals, areas and ring centroids ``[P, ...]``; surfaces of one structure (a rotor's
    blades) traced once (:func:`~fduvlm.core.stacking.concat_map`, theory 4.9)."""
    return concat_map(lambda s: surface_lattice(s, t, case.omega), case.surfaces)


def bound_states(case, times):
    """:func:`bound_state` and its time derivative at every time in ``times[M]``."""

    def one(t):
        return positions_and_velocities(lambda tt: bound_state(case, tt), t)

    return jax.vmap(one)(times)


def _per_ring(top: Topology, nodes, fn):
    """``fn`` of each surface's ring-node grid ``[..., nc+1, ns+1, 3]`` (one value ``[...,
    nc, ns, 3]`` a ring), the surfaces' rings concatenated ``[..., P, 3]``, from the ring
    nodes ``[..., Nn, 3]``; consecutive surfaces of one size as one ``[..., k, nc+1, ns+1,
    3]`` stack (theory 4.9)."""
    return join_runs([fn(g) for g in bound_run_grids(top, nodes)])


def ring_centroids(top: Topology, nodes):
    """Centroid of every bound ring ``[..., P, 3]`` (the mean of its four corners) from the
    ring nodes ``[..., Nn, 3]``: positions, or velocities (it is linear)."""
    return _per_ring(top, nodes, grid_centroids)


def _chords(R):
    edge = 0.5 * (R[..., :, :-1, :] + R[..., :, 1:, :])  # the rows' edge midpoints [.., nc+1, ns]
    return edge[..., 1:, :, :] - edge[..., :-1, :, :]


def ring_chords(top: Topology, nodes):
    """Chord vector of every bound ring ``[..., P, 3]``, from the midpoint of its leading
    edge to that of its trailing edge (the row ``i`` edge to the row ``i + 1`` edge of the
    ring grid, eq. 7.1b), from the ring nodes ``[..., Nn, 3]``."""
    return _per_ring(top, nodes, _chords)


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
