"""The frequency-domain-inspired UVLM pipeline (theory sec. 2-8), pure JAX:

    kinematics -> bound lattice -> wake geometry -> AIC (all instances) ->
    harmonic circulation solve -> loads / coefficients
"""

from __future__ import annotations

from dataclasses import dataclass

import jax
import jax.numpy as jnp
import numpy as np

from ..errors import _is_traced
from . import cyclic, harmonic
from .bound_mesh import bound_states
from .geometry import pytree
from .inflow import has_thrust_root, inflow_solution
from .influence import influence, onset_diagnostics, rhs, shares_bound_factor
from .loads import coefficients, forces_and_moments
from .solve import harmonic_solve
from .topology import case_topology
from .wake_geometry import shed_weights, wake_nodes


@pytree()
@dataclass(frozen=True)
class Solution:
    """Everything a solve produces (arrays; shapes in brackets, M instances).

    time[M]; gamma[M, P] bound ring circulations at the instances; gamma_hat[M, P] their
    Fourier coefficients (eq. 2.1 layout); gamma_wake[M, nw, nte]; force, moment [M, 3];
    coefficients / fourier / mean: dicts of [M], [M] and scalars; bound_nodes[M, Nn, 3]
    ring nodes; wake_nodes[M, Nw, 3]; wake_thrust: the thrust coefficient a rotor's inflow
    wake was built for (eq. 15.5; equal to mean CT at the root, 0 for the freestream wake);
    incidence: the largest kinematic incidence of a collocation point (rad, eq. 7.1a);
    reverse_flow[M]: the fraction of the lattice's area in reverse onset flow (eq. 7.1b);
    wake_feedback: ``dC_T/dc`` at the thrust root, the inflow wake's feedback on its own
    thrust (eq. 15.5b; ``|.| >= 1``: not a contraction, a spurious root; 0 for the
    freestream wake; no derivative).
    """

    time: jnp.ndarray
    gamma: jnp.ndarray
    gamma_hat: jnp.ndarray
    gamma_wake: jnp.ndarray
    force: jnp.ndarray
    moment: jnp.ndarray
    coefficients: dict
    fourier: dict
    mean: dict
    bound_nodes: jnp.ndarray
    wake_nodes: jnp.ndarray
    wake_thrust: jnp.ndarray = 0.0
    incidence: jnp.ndarray = 0.0
    reverse_flow: jnp.ndarray = 0.0
    wake_feedback: jnp.ndarray = 0.0


def assemble(case, wake=None, thrust=None):
    """Geometry, wake, weights, AIC and right-hand side of eq. 7.3 for all instances.

    ``wake[M, Nw, 3]``: wake nodes given explicitly (the periodic free wake, theory sec. 14);
    None: the case's own prescribed, inflow (for the thrust coefficient ``thrust``, eq.
    15.1) or shaped wake (eq. 6.1 / 13.3)."""
    top = case_topology(case)
    times = harmonic.instance_times(case.harmonics, case.omega)
    geo, geo_dot = bound_states(case, times)
    wn = wake_nodes(case, times, thrust) if wake is None else wake
    W = shed_weights(case, times)
    A, C = influence(case, top, geo, wn, W)
    b = rhs(case, geo, geo_dot)
    return dict(top=top, times=times, geo=geo, geo_dot=geo_dot, wake=wn, W=W, A=A, C=C, b=b)


def shed_circulation(W, G, te):
    """Wake ring circulations ``Gw[M, nw, nte]`` from the bound ones (eq. 7.2):
    ``Gw_ij = sum_m W_ijm G_m[te]``."""
    return jnp.einsum("ijm,mt->ijt", W, G[:, te])


def loads(case, top, geo, geo_dot, wake, W, G):
    """Loads of a solved circulation ``G[M, P]`` (eq. 8.1-8.6): returns ``(Gw[M, nw, nte],
    force[M, 3], moment[M, 3], coefficients)``; ``dG/dt`` is the exact spectral derivative
    (eq. 2.4). The one post-processing path of the solve and of the OpenMDAO loads stage."""
    Gw = shed_circulation(W, G, jnp.asarray(top.te))
    Gdot = harmonic.derivative_matrix(case.harmonics, case.omega) @ G
    force, moment, power = forces_and_moments(case, top, geo, geo_dot, wake, G,
                                       Gw.reshape(G.shape[0], -1), Gdot)
    return Gw, force, moment, coefficients(case, force, moment, power)


def entry_is_concrete(case) -> bool:
    """True when no leaf of ``case`` is a JAX tracer: the non-traced entry of a solve, where
    the values can be checked."""
    return not any(_is_traced(x) for x in jax.tree_util.tree_leaves(case))


def solve_case(case, wake=None) -> Solution:
    """Solve a :class:`~fduvlm.core.case.Case` (jit-able, differentiable); ``wake[M, Nw, 3]``
    replaces the case's wake geometry when given (see :func:`assemble`). A rotor with an
    inflow wake model (theory sec. 15) is solved with its wake consistent with its thrust:
    the root of eq. 15.5 (secant iterations, each a solve; implicit-function derivatives).

    Called with a concrete case (not under ``jax.jit``/``jax.grad``), it validates the case
    first (:meth:`Case.validate`, numpy, about a millisecond) and raises
    :class:`~fduvlm.FduvlmInputError` naming a bad input, then runs the compiled program of
    the case's structure (``jax.jit``: traced and compiled on the first call of a structure,
    loaded from the persistent compilation cache where an earlier process compiled it).
    Before, a concrete call ran op by op: JAX compiled each of the solve's ~500 operations
    on its own, 31 s on the first call of a small rotor against 4 s compiled (theory 7.8).
    Under ``jax.grad``, ``jax.jvp`` or ``jax.vmap`` called without ``jax.jit`` (tracers over
    concrete values) it runs compiled programs too (eq. 7.8a); under ``jax.jit`` it is part
    of the caller's program. Under a trace the values are tracers and were checked where the
    case was built. :func:`fduvlm.solve` checks more (the lattice at every instance, the
    wake's proximity)."""
    if wake is not None:  # a given wake need not be the first blade's repeated (eq. 3.10)
        cyclic.refuse(case, "a wake given to solve_case")
    if entry_is_concrete(case) and not _is_traced(wake):
        case.validate()
        return _compiled_solve(case, wake)
    if _unstaged(case, wake):  # jax.grad, jax.jvp, jax.vmap without jax.jit (eq. 7.8a)
        leaves, tree = jax.tree_util.tree_flatten(case)
        first, index, uniq = {}, [], []
        for x in leaves:  # one argument per distinct leaf (eq. 7.8a)
            k = _leaf_key(x)
            if k is None or k not in first:
                if k is not None:
                    first[k] = len(uniq)
                index.append(len(uniq))
                uniq.append(x)
            else:
                index.append(first[k])
        return _compiled_leaves(tuple(uniq), wake, tree=tree, index=tuple(index))
    return _solve(case, wake)


def _unstaged(*trees) -> bool:
    """True when the tracers among the leaves of ``trees`` are only transformations run
    eagerly over concrete values (``jax.grad``, ``jax.jvp``, ``jax.vmap`` called without
    ``jax.jit``): every tracer's primal (or batched value), followed down, is concrete. A
    staging trace (``jax.jit``) or a tracer of another kind answers False."""
    for x in jax.tree_util.tree_leaves(trees):
        while _is_traced(x):
            kind = type(x).__name__
            if kind in ("JVPTracer", "LinearizeTracer"):
                x = x.primal
            elif kind == "BatchTracer":
                x = x.val
            else:
                return False
    return True


def _leaf_key(x):
    """What makes two leaves one argument of the compiled solve of an unstaged
    transformation (eq. 7.8a): the same tracer, or equal concrete scalars of one type (bit
    for bit), as the solve's structural tests compare them (``same_rigid_motion``: ``is``
    for tracers, equality for values; theory 7.5a). Arrays keep their own argument."""
    if _is_traced(x):
        return ("tracer", id(x))
    if isinstance(x, bool | int | float) or (isinstance(x, np.ndarray | np.generic)
                                            and np.ndim(x) == 0):
        a = np.asarray(x)
        return ("value", type(x).__name__, a.dtype.str, a.tobytes())
    return None


def _solve_leaves(uniq, wake, tree, index):
    return _solve(jax.tree_util.tree_unflatten(tree, [uniq[i] for i in index]), wake)


_compiled_leaves = jax.jit(_solve_leaves, static_argnames=("tree", "index"))


def _solve(case, wake=None) -> Solution:
    """:func:`solve_case` without its concrete entry: the thrust root of an inflow wake
    (eq. 15.5) or the solve on the case's (or the given) wake."""
    if wake is None and has_thrust_root(case):
        return inflow_solution(case)
    return solve_at(case, wake, None)


# the program of a concrete call of solve_case, one a case structure (jit's own cache)
_compiled_solve = jax.jit(_solve)


def solve_at(case, wake=None, thrust=None) -> Solution:
    """:func:`solve_case` on a given wake ``wake[M, Nw, 3]`` or, for a rotor's inflow wake,
    on the one built for the thrust coefficient ``thrust`` (eq. 15.1; the thrust root, eq.
    15.5, calls it once per secant step), without the entry's validation."""
    case = cyclic.view(case)  # a rotor's cyclic symmetry: the first blade's images (3.10)
    s = assemble(case, wake, thrust)
    top = s["top"]
    N = case.harmonics
    te, b = jnp.asarray(top.te), s["b"]
    if cyclic.enabled(case):  # the first blade's unknowns, every blade's circulation (3.10a)
        nb = cyclic.blade_count(case)
        p0, nte0 = cyclic.first_blade(top, nb)
        # shifted (3.10d): every ring of the first blade is coupled across the instances
        te = jnp.arange(p0) if cyclic.shifted(case) else te[:nte0]
        b = b[:, :p0]
    G = harmonic_solve(s["A"], s["C"], te, b, case.devices, shares_bound_factor(case))
    if cyclic.shifted(case):
        G = cyclic.expand_shifted(G, nb, cyclic.shift_steps(case))
    elif cyclic.enabled(case):
        G = jnp.tile(G, (1, nb))
    Gw, force, moment, coef = loads(case, top, s["geo"], s["geo_dot"], s["wake"], s["W"], G)
    four = {k: harmonic.to_fourier(v, N) for k, v in coef.items()}
    mean = {k: v[0] for k, v in four.items()}
    return Solution(s["times"], G, harmonic.to_fourier(G, N), Gw, force, moment, coef, four,
                    mean, s["geo"]["nodes"], s["wake"],
                    jnp.asarray(0.0) if thrust is None else thrust,
                    *onset_diagnostics(case, top, s["geo"], s["geo_dot"], s["b"]),
                    jnp.asarray(0.0))


def diagnostics_at(case, times):
    """:func:`~fduvlm.core.influence.onset_diagnostics` of the lattice at ``times[M]``,
    without a solve: the time-marching twin's results take them here (jit-able;
    :func:`solve_case` takes them from its own lattice)."""
    geo, geo_dot = bound_states(case, times)
    return onset_diagnostics(case, case_topology(case), geo, geo_dot, rhs(case, geo, geo_dot))
