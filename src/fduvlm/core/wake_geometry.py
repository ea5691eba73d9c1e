"""The wake at the instances (theory sec. 6, 13, 15): node positions of the prescribed,
shaped (force-free) or inflow wake, the marker velocity of its nodes, and the weights of the
shed circulation (eq. 7.2). The core of the OpenMDAO ``wake_geometry`` stage."""

from __future__ import annotations

import jax.numpy as jnp

from . import harmonic
from .inflow import far_weight, has_thrust_root, inflow_wake
from .stacking import concat_map
from .wake import prescribed_wake, shaped_wake, wake_ages


def wake_nodes_and_velocity(case, times, thrust=None):
    """Wake nodes of all surfaces, concatenated ``[M, Nw, 3]``, and the marker velocity
    ``U = dX/dt + (1/dt) dX/deta`` of each node (eq. 6.1 / 13.3-13.5). The prescribed wake
    moves with the freestream, ``U = v_inf``; a rotor's inflow model (eq. 15.1) is built for
    the thrust coefficient ``thrust`` (its marker velocity is not defined: U = v_inf)."""
    if has_thrust_root(case):
        if thrust is None:
            raise ValueError("the inflow wake of a rotor needs its thrust coefficient "
                             "(core.inflow.wake_thrust)")
        x = inflow_wake(case, times, thrust)
        return x, jnp.broadcast_to(jnp.asarray(case.flow.velocity, dtype=x.dtype), x.shape)
    ages = wake_ages(case)

    def one(s):
        if case.wake_shape is None:
            x = prescribed_wake(s, times, case.dt, ages, case.omega, case.flow.velocity)
            u = jnp.broadcast_to(jnp.asarray(case.flow.velocity, dtype=x.dtype), x.shape)
        else:
            x, u = shaped_wake(s, case.wake_shape, times, case.dt, case.wake_rows, case.omega,
                               case.flow.velocity)
        return x.reshape(x.shape[0], -1, 3), u.reshape(u.shape[0], -1, 3)

    return concat_map(one, case.surfaces, axis=1)


def wake_nodes(case, times, thrust=None):
    """Wake nodes of all surfaces, concatenated: ``[M, Nw, 3]``."""
    return wake_nodes_and_velocity(case, times, thrust)[0]


def shed_weights(case, times):
    """``W[i, j, m]``: weight of ``G_TE(t_m)`` in wake row j at instance i (eq. 7.2),
    ``G_TE(t_i - a_(j+1) dt) = sum_m W_ijm G_TE(t_m)`` with ``a`` the node rows' ages
    (``a_j = j`` in the near wake, eq. 15.6 in the far wake); the far rows of a blended
    rotor wake scaled by :func:`~fduvlm.core.inflow.far_weight` (eq. 15.7b)."""
    ages = jnp.asarray(wake_ages(case))[1:]
    tau = times[:, None] - ages[None, :] * case.dt
    W = harmonic.interpolation_weights(tau, case.harmonics, case.omega)
    fade = far_weight(case)  # the blended rotor wake's far rows, faded in climb (eq. 15.7b)
    if fade is None:
        return W
    near = jnp.arange(W.shape[1]) < case.wake_rows
    return W * jnp.where(near, 1.0, fade)[None, :, None]


def wake_grids(top, nodes):
    """The wake nodes ``nodes[M, Nw, 3]`` (the layout of ``top``) per surface, each
    ``[M, nw + 1, ns + 1, 3]`` (numpy or JAX arrays alike)."""
    M = nodes.shape[0]
    return [nodes[:, wsl].reshape(M, top.nw + 1, ns + 1, 3)
            for (_, ns), wsl in zip(top.shapes, top.wake_node_slices, strict=True)]


def wake_length(grids, xp=jnp):
    """The wake's length of eq. 6.2b (m): the distance between the centroids of the first
    (trailing-edge) and the last node row of each surface's wake ``grids`` (per surface
    ``[M, rows, nodes, 3]``, :func:`wake_grids`), least over the surfaces and the instances.
    ``xp=numpy`` for the results' check (``fduvlm.api.wake_truncation``); traced inside a
    compiled solve (the OpenMDAO solve stage's check of an inflow wake, eq. 15.5a)."""
    least = []
    for W in grids:
        d = W[:, -1].mean(axis=1) - W[:, 0].mean(axis=1)  # [M, 3]
        least.append(xp.min(xp.sqrt(xp.sum(d * d, axis=-1))))
    return xp.min(xp.stack(least))
