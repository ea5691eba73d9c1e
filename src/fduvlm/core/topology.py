"""Static index bookkeeping of a case's lattice (numpy, from the sizes; theory sec. 4.6,
7.1): the bound and wake segments and rings of every surface, the trailing edge, and the
per-surface views of concatenated node arrays. No physics, nothing traced."""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import jax.numpy as jnp
import numpy as np

from .lattice import GridTopology, grid_segments, materialize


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


def shape_runs(top: Topology):
    """Consecutive surfaces of one size in runs (theory 4.9): ``((k, nc, ns, bound node
    slice, wake node slice), ...)``."""
    out = []
    for (nc, ns), sl, wsl in zip(top.shapes, top.node_slices, top.wake_node_slices,
                                 strict=True):
        if out and out[-1][1:3] == [nc, ns]:
            out[-1][0] += 1
            out[-1][3] = slice(out[-1][3].start, sl.stop)
            out[-1][4] = slice(out[-1][4].start, wsl.stop)
        else:
            out.append([1, nc, ns, sl, wsl])
    return tuple(tuple(r) for r in out)


def bound_run_grids(top: Topology, nodes):
    """Bound ring nodes ``[..., Nn, 3]`` as per-run grids ``[..., k, nc+1, ns+1, 3]``."""
    lead = nodes.shape[:-2]
    return [nodes[..., sl, :].reshape(lead + (k, nc + 1, ns + 1, 3))
            for k, nc, ns, sl, _ in shape_runs(top)]


def wake_run_grids(top: Topology, nodes):
    """Wake nodes ``[..., Nw, 3]`` as per-run grids ``[..., k, nw+1, ns+1, 3]``."""
    lead = nodes.shape[:-2]
    return [nodes[..., sl, :].reshape(lead + (k, top.nw + 1, ns + 1, 3))
            for k, _, ns, _, sl in shape_runs(top)]


def join_runs(grids):
    """Inverse of :func:`bound_run_grids` / :func:`wake_run_grids` for per-run grids
    ``[..., k, rows, ns+1, 3]`` (any number of rows): ``[..., N, 3]``."""
    return jnp.concatenate([g.reshape(g.shape[:-4] + (-1, 3)) for g in grids], axis=-2)


def case_topology(case) -> Topology:
    return topology(tuple((s.nc, s.ns) for s in case.surfaces), case.n_wake_rows)


def _grid_blocks(top: GridTopology, n_nodes: int):
    """``((node offset, k, nr, ns), ...)`` when the segments of ``top`` are exactly its
    blocks' grid segments (:func:`~fduvlm.core.lattice.grid_segments`: spanwise row by row,
    then chordwise) over node grids stored one after the other, block by block (``k``
    consecutive blocks of one size in a run, taken at once); else None."""
    if not top.blocks:
        return None
    out, off = [], 0
    for _, k, nr, ns in top.block_runs():  # the runs of equal grids, with their node offsets
        out.append((off, k, nr, ns))
        off += k * (nr + 1) * (ns + 1)
    if off != n_nodes:
        return None
    out = tuple(out)
    idx = np.arange(n_nodes)[:, None]
    a, b = _sliced(idx, out)
    ok = (a.shape[0] == top.seg_a.size and np.array_equal(a[:, 0], top.seg_a)
          and np.array_equal(b[:, 0], top.seg_b))
    return out if ok else None


def _sliced(nodes, runs):
    """Segment ends of node grids stored block by block: each block's
    :func:`~fduvlm.core.lattice.grid_segments`, joined (numpy or JAX); a run of ``k`` blocks
    of one size is sliced at once, as ``[..., k, nr+1, ns+1, 3]`` grids."""
    xp = np if isinstance(nodes, np.ndarray) else jnp
    lead, c = nodes.shape[:-2], nodes.shape[-1]
    ends = []
    for off, k, nr, ns in runs:
        a, b = grid_segments(nodes[..., off:off + k * (nr + 1) * (ns + 1), :].reshape(
            lead + (k, nr + 1, ns + 1, c)))
        ends.append((a.reshape(lead + (-1, c)), b.reshape(lead + (-1, c))))
    return (xp.concatenate([e[0] for e in ends], axis=-2),
            xp.concatenate([e[1] for e in ends], axis=-2))


def segments(nodes, top: GridTopology):
    """Endpoints ``(a, b)`` ``[..., S, 3]`` of the segments of ``top`` from its nodes
    ``[..., N, 3]``, taken from the nodes computed once (:func:`materialize`): by slices of
    the node grids where the segments are their grid segments in order (checked against the
    index arrays), else gathered by index (XLA's gather and its transpose, a scatter, are
    slower than slices)."""
    nodes = materialize(nodes)
    blocks = _grid_blocks(top, nodes.shape[-2])
    if blocks is not None:
        return _sliced(nodes, blocks)
    return nodes[..., top.seg_a, :], nodes[..., top.seg_b, :]
