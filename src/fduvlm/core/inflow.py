"""Rotor wakes that carry their own induced inflow (theory sec. 15), pure JAX.

The prescribed wake (eq. 6.1) moves with the freestream only; a rotor in hover, slow climb or
edgewise flight would leave it in (or near) the disk plane, and its thrust would depend on the
wake length. Two models displace it by the rotor's own inflow, both written for a wake built
for a thrust coefficient ``c`` (eq. 15.1-15.4):

* ``"landgrebe"`` (hover and slow axial climb): Landgrebe's generalized wake - tip-vortex
  contraction ``r/R = A + (1 - A) exp(-Lambda psi)``, descent ``k1 psi`` to the first blade
  passage and ``k2`` beyond it, the inboard sheet descending in proportion to ``r/R``;
* ``"momentum"`` (edgewise / skewed flight, and the free wake's start, eq. 14.8): uniform
  Glauert inflow ``v_i = c (Omega R)^2 / (2 sqrt(V_p^2 + (V_c + v_i)^2))``, developing to
  ``2 v_i`` below the disk, with stream-tube contraction;
* ``"blended"`` (the band ``TRANSITION`` of advance ratios between the two, eq. 15.7a): both
  displacements weighted by a smooth step in ``mu``, so that the thrust is continuous (and
  differentiable) in the advance ratio where ``"auto"`` passes from one model to the other;
  and in the climb band ``CLIMB_FADE`` (eq. 15.7b) the displacement and the far wake's
  circulation faded by a smooth step in ``2 pi lambda_c`` to the freestream wake, which
  ``"auto"`` takes from ``2 pi lambda_c = 1``.

``c`` is the root of ``g(c) = c - CT(c)`` (eq. 15.5), the thrust of the harmonic solve on the
wake built for ``c``: found by the secant method and differentiated by the implicit function
theorem (``lax.custom_root``), so that the wake is consistent with the loads it gives.
"""

from __future__ import annotations

import dataclasses
import math

import jax
import jax.numpy as jnp
import numpy as np

from . import harmonic
from .stacking import concat_map
from .wake import prescribed_wake, wake_ages

MODELS = ("auto", "freestream", "landgrebe", "momentum", "blended")
TRANSITION = (0.0, 0.05)  # advance ratios of the Landgrebe-to-momentum blend (eq. 15.7a)
CLIMB_FADE = (0.5, 1.0)  # 2 pi lambda_c over which the inflow model fades out (eq. 15.7b)
LANDGREBE_A = 0.78  # Landgrebe (1972), tip-vortex contraction asymptote r/R
DEFAULT_FAR_REVOLUTIONS = 10  # far wake of an inflow model (eq. 15.6), in revolutions
DEFAULT_FAR_STEP = 3  # far rows are far_step steps apart
_TINY = 1e-12
START_LOADING = 0.06  # blade loading CT / sigma the thrust iteration starts from


# --- which model (numpy, concrete values; eq. 15.7) ---------------------------------------


def flight_ratios(velocity, axis, omega, radius):
    """Climb ratio ``lambda_c = V_c / (Omega R)`` (``V_c = -v . e``, climb positive) and
    in-plane advance ratio ``mu = |v - (v . e) e| / (Omega R)``."""
    v = np.asarray(velocity, dtype=float)
    e = np.asarray(axis, dtype=float)
    e = e / np.linalg.norm(e)
    tip = abs(float(omega)) * float(radius)
    va = float(v @ e)
    return -va / tip, float(np.linalg.norm(v - va * e)) / tip


def choose(case):
    """The wake model that ``inflow = "auto"`` stands for (eq. 15.7): wings and rotors whose
    freestream carries the wake at least one radius along the axis per revolution
    (``2 pi lambda_c >= 1``) keep the prescribed (freestream) wake; slower axial flight gets
    Landgrebe's wake at ``mu = 0``, edgewise flight the momentum wake (``mu >= 0.05``) and
    the band between their blend (eq. 15.7a), faded toward the freestream wake over
    ``0.5 < 2 pi lambda_c < 1`` (eq. 15.7b); descent at ``mu >= 0.05`` the momentum wake.
    A rotor in slow
    descent (``-1 < 2 pi lambda_c < 0``: the vortex-ring state, where neither model holds)
    is refused with what to set."""
    from ..errors import FduvlmInputError

    if case.rotor is None:
        return "freestream"
    lam_c, mu = flight_ratios(case.flow.velocity, case.rotor.axis, case.omega,
                              case.rotor.radius)
    if 2.0 * math.pi * lam_c >= 1.0:
        return "freestream"
    if lam_c < 0 and mu < 0.05:
        if 2.0 * math.pi * lam_c <= -1.0:
            return "freestream"
        raise FduvlmInputError(
            "flow.velocity", tuple(float(x) for x in np.asarray(case.flow.velocity, float)),
            f"a rotor in slow axial descent (V_c / (Omega R) = {lam_c:.3g}) flies through its "
            "own wake (vortex-ring state): no prescribed wake represents it. Set "
            "inflow = 'freestream' to accept the freestream-convected wake, or solve the "
            "periodic free wake (wake model 'free')")
    if lam_c < 0:
        return "momentum"
    if 2.0 * math.pi * lam_c > CLIMB_FADE[0]:
        return "blended"  # faded toward the freestream wake (eq. 15.7b)
    if mu >= TRANSITION[1]:
        return "momentum"
    return "landgrebe" if mu <= TRANSITION[0] + 1e-9 else "blended"  # round-off: axial


def default_far_rows(case, model):
    """Far rows of an inflow model (eq. 15.6): ``DEFAULT_FAR_REVOLUTIONS`` revolutions at
    ``DEFAULT_FAR_STEP`` steps a row; none for the freestream wake."""
    if model == "freestream":
        return 0
    T = 2.0 * math.pi / abs(float(case.omega))
    return int(math.ceil(DEFAULT_FAR_REVOLUTIONS * T / (case.far_step * float(case.dt))))


# --- geometry of the displaced wake (eq. 15.1-15.4) ---------------------------------------


def rotor_axes(case):
    """Hub, unit axis, climb speed ``V_c = -v . e`` and in-plane freestream of a rotor."""
    e = jnp.asarray(case.rotor.axis, dtype=float)
    e = e / jnp.linalg.norm(e)
    v = jnp.asarray(case.flow.velocity, dtype=float)
    v_c = -jnp.dot(v, e)
    v_p = v + v_c * e  # in-plane part of the freestream
    return jnp.asarray(case.rotor.hub, dtype=float), e, v_c, v_p


def solidity(case):
    """Thrust-weighted solidity ``sigma = N_b c_mean / (pi R)`` from the blades' chords."""
    chords = []
    from .cyclic import unwrap

    for s in case.surfaces:
        g = unwrap(s.geometry)  # a cyclic rotor's images are the first blade's (eq. 3.10)
        c0 = getattr(g, "chord", None)
        if c0 is None:
            return case.reference.area / (jnp.pi * case.rotor.radius**2)
        ct = c0 if getattr(g, "tip_chord", None) is None else g.tip_chord
        chords.append(0.5 * (c0 + ct))
    return sum(chords) / (jnp.pi * case.rotor.radius)


def blade_twist_deg(case):
    """Linear twist of the first blade, tip minus root, in degrees (0 if not a blade)."""
    return jnp.degrees(getattr(case.surfaces[0].geometry, "twist", 0.0))


def displaced(case, times, kappa, depth, radial_depth=None):
    """The prescribed wake of every surface with the rotor's inflow (eq. 15.1): a node of
    age ``a`` (steps) keeps its freestream path, its distance from the hub line that moves
    with the in-plane freestream is scaled by ``kappa[a]`` and it is moved
    ``depth[a] + radial_depth[a] r / R`` along ``-axis`` (``radial_depth``: Landgrebe's
    inboard sheet, descending in proportion to its radius).
    ``kappa, depth, radial_depth [nw+1]``; returns nodes ``[M, Nw, 3]``."""
    o, e, _, v_p = rotor_axes(case)
    ages = jnp.asarray(wake_ages(case))
    R = case.rotor.radius

    def one(s):
        X = prescribed_wake(s, times, case.dt, ages, case.omega, case.flow.velocity)
        drift = (ages * case.dt)[None, :, None, None] * v_p
        q = X - o - drift
        a = jnp.sum(q * e, -1, keepdims=True)
        perp = q - a * e
        d = depth[None, :, None, None]
        if radial_depth is not None:
            r = jnp.linalg.norm(perp, axis=-1, keepdims=True) / R
            d = d + radial_depth[None, :, None, None] * r
        x = o + drift + kappa[None, :, None, None] * perp + (a - d) * e
        return x.reshape(times.shape[0], -1, 3)

    return concat_map(one, case.surfaces, axis=1)


def rounded_ramp(s, w):
    """``max(s, 0)`` with its corner rounded over ``|s| < w`` (eq. 15.2a): ``(s + w)^2 / 4w``
    there, so that value and slope are continuous (C^1) and the slope at ``s = 0`` is 1/2."""
    inner = (s + w) ** 2 / (4.0 * w)
    return jnp.where(s <= -w, 0.0, jnp.where(s >= w, s, inner))


def landgrebe_shape(case, c):
    """Landgrebe's tip-vortex contraction ``kappa`` and descent ``depth`` (m) at the node
    ages for thrust coefficient ``c`` (eq. 15.2): wake age ``psi = |Omega| a dt``,
    ``kappa = A + (1 - A) exp(-Lambda psi)``, ``Lambda = 0.145 + 27 c``,
    ``depth / R = -k1 psi`` (``psi <= 2 pi / N_b``), ``-k1 2 pi / N_b - k2 (psi - 2 pi / N_b)``
    beyond (the corner rounded over one wake step, eq. 15.2a),
    ``k1 = -0.25 (c / sigma + 0.001 theta_tw)``,
    ``k2 = -(1.41 + 0.0141 theta_tw) sqrt(c / 2)`` (``theta_tw`` in degrees)."""
    ages = jnp.asarray(wake_ages(case))
    psi = jnp.abs(case.omega) * ages * case.dt
    cp = jnp.maximum(c, 0.0)
    tw = blade_twist_deg(case)
    k1 = -0.25 * (cp / solidity(case) + 0.001 * tw)
    k2 = -(1.41 + 0.0141 * tw) * jnp.sqrt(cp / 2.0 + _TINY**2)
    p1 = 2.0 * jnp.pi / len(case.surfaces)
    # the corner at the first blade passage, rounded over one wake step (eq. 15.2a): the
    # default step puts a node row exactly on it (36 steps a turn, N_b = 2, 3, 4, 6)
    z = k1 * psi + (k2 - k1) * rounded_ramp(psi - p1, 0.5 * jnp.abs(case.omega) * case.dt)
    kappa = LANDGREBE_A + (1.0 - LANDGREBE_A) * jnp.exp(-(0.145 + 27.0 * cp) * psi)
    return kappa, -z * case.rotor.radius


def glauert_inflow(case, c, iterations=30):
    """Induced velocity ``v_i`` (m/s) at the disk for thrust coefficient ``c`` (eq. 15.3):
    ``2 v_i sqrt(V_p^2 + (V_c + v_i)^2) = c (Omega R)^2`` (``V_c >= 0``), by Newton's method
    from the hover value, which lies above the root; hover ``sqrt(c/2) Omega R``."""
    _, _, v_c, v_p = rotor_axes(case)
    v_c = jnp.maximum(v_c, 0.0)
    vp2 = jnp.sum(v_p**2)
    rhs = jnp.maximum(c, 0.0) * (case.omega * case.rotor.radius) ** 2

    def body(_, v):
        s = jnp.sqrt(vp2 + (v_c + v) ** 2 + _TINY)
        f = 2.0 * v * s - rhs
        df = 2.0 * s + 2.0 * v * (v_c + v) / s
        return jnp.maximum(v - f / df, 0.0)

    return jax.lax.fori_loop(0, iterations, body, jnp.sqrt(rhs / 2.0 + _TINY))


def momentum_shape(case, v_i, n_sub=8):
    """Actuator-disk contraction and descent for induced velocity ``v_i`` (eq. 14.8 / 15.4):
    ``dz/ds = V_c + v(z)``, ``v(z) = v_i (1 + z / sqrt(R^2 + z^2))`` integrated with ``n_sub``
    sub-steps per step of age, ``kappa = sqrt((V_c + v_i) / (V_c + v(z)))``, and the induced
    part of the depth (the freestream part is already in the prescribed wake)."""
    _, _, v_c, _ = rotor_axes(case)
    v_c = jnp.maximum(v_c, 0.0)
    v_i = jnp.maximum(v_i, 0.0)
    R = case.rotor.radius
    ages = jnp.asarray(wake_ages(case))
    gaps = jnp.diff(ages) * case.dt

    def step(z, h):
        def sub(zz, _):
            return zz + h / n_sub * (v_c + v_i * (1 + zz / jnp.sqrt(R**2 + zz**2))), None

        z1, _ = jax.lax.scan(sub, z, None, length=n_sub)
        return z1, z1

    _, z = jax.lax.scan(step, jnp.asarray(0.0), gaps)
    z = jnp.concatenate([jnp.zeros(1), z])
    v_z = v_i * (1 + z / jnp.sqrt(R**2 + z**2))
    kappa = jnp.sqrt((v_c + v_i) / jnp.maximum(v_c + v_z, 1e-300))
    kappa = jnp.where(v_c + v_i > 0, kappa, 1.0)
    return kappa, z - v_c * ages * case.dt


def momentum_wake(case, v_i):
    """Wake nodes ``[M, Nw, 3]`` of the momentum model for induced velocity ``v_i``."""
    times = harmonic.instance_times(case.harmonics, case.omega)
    kappa, depth = momentum_shape(case, v_i)
    return displaced(case, times, kappa, depth)


def landgrebe_weight(case):
    """Weight of Landgrebe's wake in the blend (eq. 15.7a): 1 at ``mu <= TRANSITION[0]``, 0
    at ``mu >= TRANSITION[1]``, the smooth step ``1 - s^2 (3 - 2 s)`` of
    ``s = (mu - mu_0) / (mu_1 - mu_0)`` between (continuous slope at both ends); traced."""
    _, _, _, v_p = rotor_axes(case)
    mu = jnp.sqrt(jnp.sum(v_p**2) + _TINY**2) / (jnp.abs(case.omega) * case.rotor.radius)
    return _fade(mu, *TRANSITION)


def _fade(x, lo, hi):
    """The smooth step of eq. 15.7a-b: 1 at ``x <= lo``, 0 at ``x >= hi``, ``1 - s^2 (3 -
    2 s)`` of ``s = (x - lo) / (hi - lo)`` between (continuous slope at both ends)."""
    s = jnp.clip((x - lo) / (hi - lo), 0.0, 1.0)
    return 1.0 - s * s * (3.0 - 2.0 * s)


def climb_weight(case):
    """Weight of the inflow model against the freestream wake in climb (eq. 15.7b): 1 at
    ``2 pi lambda_c <= CLIMB_FADE[0]`` (and in descent), 0 at ``2 pi lambda_c >=
    CLIMB_FADE[1]``, the smooth step ``1 - s^2 (3 - 2 s)`` between; traced."""
    _, _, v_c, _ = rotor_axes(case)
    return _fade(2.0 * jnp.pi * v_c / (jnp.abs(case.omega) * case.rotor.radius), *CLIMB_FADE)


def inflow_wake(case, times, c):
    """Wake nodes ``[M, Nw, 3]`` of the case's inflow model for thrust coefficient ``c``:
    Landgrebe's (eq. 15.2), the momentum wake (15.3-15.4) or their blend (15.7a), the blend
    faded toward the freestream wake in climb (15.7b: ``kappa -> 1``, descent -> 0)."""
    if case.wake_model == "momentum":
        kappa, depth = momentum_shape(case, glauert_inflow(case, c))
        return displaced(case, times, kappa, depth)
    kl, dl = landgrebe_shape(case, c)
    if case.wake_model == "landgrebe":
        return displaced(case, times, kl, jnp.zeros_like(dl), radial_depth=dl)
    km, dm = momentum_shape(case, glauert_inflow(case, c))
    w, wc = landgrebe_weight(case), climb_weight(case)
    return displaced(case, times, 1.0 + wc * (w * kl + (1.0 - w) * km - 1.0),
                     wc * (1.0 - w) * dm, radial_depth=wc * w * dl)


def far_weight(case):
    """Factor of the far wake's shed circulation (eq. 15.7b): the climb weight for the
    blended model (at ``2 pi lambda_c = 1`` its far rings carry nothing, which is the
    freestream wake's truncation at ``wake_rows``), 1 otherwise."""
    if case.wake_model != "blended" or not case.far_rows or case.rotor is None:
        return None
    return climb_weight(case)


# --- the consistent thrust (eq. 15.5) -----------------------------------------------------


def has_thrust_root(case) -> bool:
    """True if ``case``'s own wake is a rotor inflow wake (eq. 15.1), built for the thrust
    coefficient that the solve gives (eq. 15.5): no wake shape, a model other than the
    freestream."""
    return case.wake_shape is None and case.wake_model != "freestream"


TOL, MAXITER = 1e-12, 30  # the thrust root's tolerance on |g| / max(|c|, 1e-6) and steps


def _secant(g, c0, aux0, tol=TOL, maxiter=MAXITER):
    """``(c, aux)``: the secant iterations of eq. 15.5 on ``g(c) -> (g, aux)`` from ``c0``,
    each step kept within a factor 4 of the last (the thrust stays positive: an in-plane
    wake, c <= 0, is the degenerate case this model replaces), in a ``lax.while_loop``;
    ``aux`` is the auxiliary output of the last evaluation (``aux0``: its zeros).

    Every evaluation of ``g`` - a whole solve - sits in the loop body, so that the program
    holds one copy of the solve, not three (the start and the fixed-point step were evaluated
    before the loop: a rotor's program was 2.6x larger, its tracing and compilation as much
    slower): trip 0 evaluates c0, trip 1 the fixed-point step c1 = clip(c0 - g0) = CT(c0),
    every later trip a secant step from the last two. Returns ``(c, aux, slope)``: ``slope``
    the last secant's ``dg/dc`` (1 where the last two iterates coincide)."""
    def cond(s):
        c_a, f_a, c_b, f_b, k, _ = s
        return (k < 2) | ((k < maxiter + 2)
                          & (jnp.abs(f_b) > tol * jnp.maximum(jnp.abs(c_b), 1e-6)))

    def body(s):
        c_a, f_a, c_b, f_b, k, _ = s
        den = f_b - f_a
        safe = jnp.abs(den) > 1e-300
        step = jnp.where(safe, c_b - f_b * (c_b - c_a) / jnp.where(safe, den, 1.0),
                         c_b - f_b)
        c_n = jnp.where(k == 0, c_b, jnp.where(k == 1, c_b - f_b, step))
        c_n = jnp.clip(c_n, 0.25 * c_b, 4.0 * c_b)  # thrust stays positive
        f_n, aux = g(c_n)
        return c_b, f_b, c_n, f_n, k + 1, aux

    zero = jnp.zeros_like(c0)
    out = jax.lax.while_loop(cond, body, (zero, zero, c0, zero, jnp.asarray(0), aux0))
    c_a, f_a, c_b, f_b = out[:4]
    dc = c_b - c_a
    safe = jnp.abs(dc) > 1e-300
    slope = jnp.where(safe, (f_b - f_a) / jnp.where(safe, dc, 1.0), 1.0)
    return c_b, out[5], slope


def _start(case):
    """The secant's start ``c0 = 0.06 sigma`` (eq. 15.5), no derivative."""
    return jax.lax.stop_gradient(START_LOADING * solidity(case))


def _ct(case, c):
    """The solution on the inflow wake built for the thrust coefficient ``c`` (eq. 15.1;
    its ``wake_thrust`` is ``c``)."""
    from .uvlm import solve_at

    return solve_at(case, None, c)


def wake_thrust(case, tol=TOL, maxiter=MAXITER):
    """The root ``c`` of ``g(c) = c - CT(c)`` (eq. 15.5) by :func:`_secant` from a blade
    loading ``c / sigma = 0.06``; derivatives by the implicit function theorem
    (``lax.custom_root``: one scalar tangent ``dg/dc`` per pass)."""
    def g(c):
        return c - _ct(case, c).mean["CT"]

    def secant(f, c0):
        return _secant(lambda c: (f(c), ()), c0, (), tol, maxiter)[0]

    def tangent_solve(lin, y):
        return y / lin(jnp.ones_like(y))

    return jax.lax.custom_root(g, _start(case), secant, tangent_solve)


@jax.custom_jvp
def inflow_solution(case):
    """The solution of a rotor on its inflow wake at the consistent thrust (eq. 15.5): the
    last secant evaluation itself (the root's solve is not run again after the loop: the
    program holds one copy of the solve and the answer costs one solve less). Its tangent,
    :func:`_inflow_solution_jvp`, is that of the solve at the root with the implicit-function
    ``dc``."""
    c0 = _start(case)
    aux0 = jax.tree_util.tree_map(lambda x: jnp.zeros(x.shape, x.dtype),
                                  jax.eval_shape(lambda c: _ct(case, c), c0))

    def g(c):
        sol = _ct(case, c)
        return c - sol.mean["CT"], sol

    _, sol, slope = _secant(g, c0, aux0)
    # the thrust feedback dC_T/dc = 1 - dg/dc at the root (eq. 15.5b), the secant's estimate
    return dataclasses.replace(sol, wake_feedback=jax.lax.stop_gradient(1.0 - slope))


@inflow_solution.defjvp
def _inflow_solution_jvp(primals, tangents):
    """Eq. 15.5's derivative with one linearisation of the solve ``S(p, c)`` at the root:
    ``t_p = dS[dp, 0]`` and ``t_c = dS[0, 1]``, ``dc = t_p.C_T / (1 - t_c.C_T)`` (the implicit
    function theorem for ``c = C_T(p, c)``) and ``dS/dp = t_p + dc t_c``. Only ``t_p`` is linear
    in ``dp``: reverse mode transposes the solve once (through :func:`wake_thrust`'s
    ``custom_root`` and a second solve at the root it transposed it twice)."""
    (case,), (dcase,) = primals, tangents
    c = wake_thrust(case)  # the root's value only: its dc is taken below
    sol, lin = jax.linearize(_ct, case, c)
    t_p = lin(dcase, jnp.zeros_like(c))
    t_c = lin(jax.tree_util.tree_map(jnp.zeros_like, dcase), jnp.ones_like(c))
    dc = t_p.mean["CT"] / (1.0 - t_c.mean["CT"])
    dsol = jax.tree_util.tree_map(lambda a, b: a + dc * b, t_p, t_c)
    # the thrust feedback (eq. 15.5b), here exact: t_c's C_T; a diagnostic without tangent
    fb = jax.lax.stop_gradient(t_c.mean["CT"])
    return (dataclasses.replace(sol, wake_feedback=fb),
            dataclasses.replace(dsol, wake_feedback=jnp.zeros_like(fb)))
