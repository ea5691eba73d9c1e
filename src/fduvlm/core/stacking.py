"""Surfaces of one structure computed together (theory 4.9): consecutive surfaces whose
pytrees differ only in their values (a rotor's blades, which differ in their azimuth) are
stacked along a new leading axis and their per-surface function traced once under
``jax.vmap``, instead of once per surface in a Python loop. The compiled program then holds
one copy of a blade's geometry, kinematics and wake however many blades the rotor has.
No physics here: the same values as the loop, in the same order."""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np


def _unnamed(x):
    """``x`` with every dataclass field called ``name`` (a static label: a surface's, its
    geometry's) set to "", so that surfaces that differ only in their labels compare equal."""
    if dataclasses.is_dataclass(x) and not isinstance(x, type):
        kw = {}
        for f in dataclasses.fields(x):
            v = getattr(x, f.name)
            kw[f.name] = "" if f.name == "name" and isinstance(v, str) else _unnamed(v)
        return dataclasses.replace(x, **kw) if kw else x
    if isinstance(x, tuple) and not hasattr(x, "_fields"):
        return tuple(_unnamed(v) for v in x)
    return x


def _signature(surface):
    """What must be equal for two surfaces to be stacked: the pytree structure (every static
    field but the names) and each leaf's shape."""
    leaves, tree = jax.tree_util.tree_flatten(_unnamed(surface))
    return tree, tuple(np.shape(v) for v in leaves)


def runs(surfaces):
    """The surfaces in consecutive runs of one signature: ``[(start, stop), ...]`` (static,
    from the structure only)."""
    out, start = [], 0
    sigs = [_signature(s) for s in surfaces]
    for i in range(1, len(sigs) + 1):
        if i == len(sigs) or sigs[i] != sigs[start]:
            out.append((start, i))
            start = i
    return out


def stacked(surfaces):
    """One surface whose every leaf is the leaves of ``surfaces`` stacked ``[k, ...]`` (the
    first surface's static fields; the surfaces must share a signature)."""
    template = _unnamed(surfaces[0])
    tree = jax.tree_util.tree_structure(template)
    leaves = [jax.tree_util.tree_leaves(_unnamed(s)) for s in surfaces]
    return jax.tree_util.tree_unflatten(
        tree, [jnp.stack([jnp.asarray(v) for v in vs]) for vs in zip(*leaves, strict=True)])


def _per_run(fn, surfaces):
    """``[(k, y), ...]`` for each run (:func:`runs`): ``y = fn(s)`` for a run of one surface
    (``k = 1``, as it is), else ``fn`` under ``vmap`` over the stacked run (leaves ``[k, ...]``)."""
    return [(b - a, fn(surfaces[a]) if b - a == 1 else jax.vmap(fn)(stacked(surfaces[a:b])))
            for a, b in runs(surfaces)]


def each(fn, surfaces):
    """``[fn(s) for s in surfaces]``, with ``fn`` traced once for each run of surfaces of
    one signature (:func:`runs`): ``vmap`` over the stacked run, its outputs unstacked."""
    out = []
    for k, y in _per_run(fn, surfaces):
        out.extend([y] if k == 1 else
                   [jax.tree_util.tree_map(lambda v, i=i: v[i], y) for i in range(k)])
    return out


def concat_map(fn, surfaces, axis=0):
    """``fn(surface)`` of every surface, each output leaf concatenated over the surfaces
    along ``axis`` (as ``jnp.concatenate([fn(s) for s in surfaces], axis)``), with ``fn``
    traced once for each run of surfaces of one signature (:func:`runs`): ``vmap`` over the
    stacked run, the run's axis merged into ``axis``. A run of one surface calls ``fn`` on it
    as it is."""

    def merge(v):
        ax = axis % (v.ndim - 1)
        v = jnp.moveaxis(v, 0, ax)
        return v.reshape(v.shape[:ax] + (-1,) + v.shape[ax + 2:])

    parts = [y if k == 1 else jax.tree_util.tree_map(merge, y)
             for k, y in _per_run(fn, surfaces)]
    if len(parts) == 1:
        return parts[0]
    return jax.tree_util.tree_map(lambda *v: jnp.concatenate(v, axis=axis), *parts)
