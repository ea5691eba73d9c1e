"""Force-free wake residual and objective (paper eq. 12 made precise; theory sec. 13.5-13.6).

    r = dX_w/dt + (1/dt) dX_w/deta - v_inf - v_ind(X_w, t)          (13.5)

at every wake node and instance, v_ind from all bound and wake rings (same core). For the
prescribed wake r = -v_ind exactly. The objective (13.6) is

    J = sum_i,eta,s w_eta |r|^2 / (M * n_nodes * U_ref^2) + sum_fam reg_fam sum (p - p0)^2

with row weights w_eta (1, except the last node row: weight 0 -- it is the truncated end of the
wake, where the missing rows' induction dominates and no parameter can fix it), normalised by
the number of residuals and the reference speed so that J is dimensionless, and the paper's
regularisation r1..r6 on the control points (p0 = 1 for D families, 0 for c families).
"""

from __future__ import annotations

import jax.numpy as jnp

from . import cyclic, harmonic
from .influence import lattice_velocity
from .loads import reference_speed
from .topology import case_topology
from .wake import reference_value
from .wake_geometry import wake_nodes_and_velocity


def wake_residual(case, sol):
    """Residual ``r[M, Nw, 3]`` (eq. 13.5) for a solution ``sol`` of ``case``. A rotor with
    cyclic symmetry (theory eq. 3.10) gives the first blade's nodes only, ``[M, Nw/N_b, 3]``:
    every other blade's residual is its turn, of the same size."""
    case = cyclic.view(case)
    times = harmonic.instance_times(case.harmonics, case.omega)
    X, U = wake_nodes_and_velocity(case, times)
    at = cyclic.first_wake(case_topology(case)) if cyclic.enabled(case) else slice(None)
    return residual_at(case, X, U, sol.bound_nodes, sol.gamma,
                       sol.gamma_wake.reshape(X.shape[0], -1), at)


def residual_at(case, X, U, bound_nodes, G, Gw, at=slice(None)):
    """Eq. 13.5 from arrays: wake nodes ``X[M, Nw, 3]`` and marker velocities ``U``, bound
    ring nodes ``[M, Nn, 3]``, circulations ``G[M, P]`` and ``Gw[M, nw*nte]``; at the nodes
    ``at`` (a slice of the node axis; all by default)."""
    v = lattice_velocity(case, case_topology(case), X[:, at], bound_nodes, X, G, Gw)
    return U[:, at] - jnp.asarray(case.flow.velocity, dtype=float) - v


def row_weights(case):
    """``w[Nw]``: 1 for every node, 0 on the last node row of each surface (eq. 13.6)."""
    top = case_topology(case)
    out = []
    for (_, ns) in top.shapes:
        w = jnp.ones((top.nw + 1, ns + 1)).at[-1].set(0.0)
        out.append(w.reshape(-1))
    return jnp.concatenate(out)


def objective_terms(case, sol, reg=None):
    """The vector whose squared norm is J (eq. 13.6): the weighted, normalised residuals
    ``sqrt(w_eta) r / sqrt(M sum(w) U_ref^2)`` followed by ``sqrt(reg_fam) (p - p0)`` for every
    regularised family. Gauss-Newton works on it directly; :func:`objective` is its square."""
    return residual_terms(case, wake_residual(case, sol), reg)


def residual_terms(case, r, reg=None):
    """:func:`objective_terms` from a residual ``r[M, Nw, 3]`` already evaluated (a rotor
    with cyclic symmetry: the first blade's ``[M, Nw/N_b, 3]``, its terms scaled by
    ``sqrt(N_b)``, so that J is the whole rotor's, eq. 3.10)."""
    w = row_weights(case)
    u = reference_speed(case)
    scale = jnp.sqrt(r.shape[0] * jnp.sum(w)) * u
    if cyclic.enabled(case) and r.shape[1] < w.shape[0]:
        nb = cyclic.blade_count(case)
        w, scale = w[:r.shape[1]], scale / jnp.sqrt(float(nb))
    parts = [(jnp.sqrt(w)[None, :, None] * r).reshape(-1) / scale]
    if case.wake_shape is not None and reg:
        for n, P in case.wake_shape.control.items():
            # a weight may be traced (a jit argument): its presence decides, not its value
            if n in reg and not (isinstance(reg[n], (int, float)) and reg[n] <= 0):
                p0 = reference_value(n)
                parts.append(jnp.sqrt(reg[n]) * (P - p0).reshape(-1))
    return jnp.concatenate(parts)


def objective(case, sol, reg=None):
    """Dimensionless force-free objective J (eq. 13.6)."""
    return jnp.sum(objective_terms(case, sol, reg) ** 2)
