"""Prescribed periodic kinematics (theory sec. 5).

A motion maps body-frame nodes ``X0[..., 3]`` and a time ``t`` to positions at ``t``;
``omega`` is the case's angular frequency. Velocities are obtained by forward-mode
autodiff in ``t`` (never finite differences). All motions are periodic with period
``2 pi / omega``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import jax
import jax.numpy as jnp
import numpy as np

from ..errors import FduvlmInputError, check_angle, check_finite, check_vector3, owned
from . import harmonic
from .geometry import pytree, rotate


class Motion:
    """Base of every prescribed motion (theory sec. 5), as diffrax's ``AbstractTerm`` is of
    its terms: ``apply(X0, t, omega)`` gives the nodes ``X0[..., 3]`` at time ``t``,
    ``moving`` (a property) says whether the surface moves, ``validate()`` checks the fields
    and returns the motion. Every float field is a differentiable leaf; counts, callables and
    options are static."""

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        if "validate" in vars(cls):  # its errors name the inputs as this class's fields
            cls.validate = owned(vars(cls)["validate"])

    @property
    def moving(self) -> bool:
        """True: the surface moves (:class:`Steady` and :class:`Compose` say otherwise)."""
        return True

    def apply(self, X0, t, omega):  # pragma: no cover - every motion defines it
        """Nodes at time ``t`` (each motion's own)."""
        raise NotImplementedError(f"{type(self).__name__}.apply")

    def validate(self):
        """Check the fields; returns self (each motion checks its own)."""
        return self


@pytree()
@dataclass(frozen=True)
class Steady(Motion):
    """No motion."""

    def apply(self, X0, t, omega):
        """The nodes ``X0`` unchanged (no motion)."""
        return X0

    @property
    def moving(self):
        """False: a steady surface (N = 0 is exact for it)."""
        return False

    def validate(self):
        """Nothing to check; returns self."""
        return self


@pytree()
@dataclass(frozen=True)
class Plunge(Motion):
    """Translation ``h(t) = amplitude * sin(omega t + phase)`` along ``direction`` (eq. 5.1)."""

    amplitude: float = 0.1
    direction: tuple = (0.0, 0.0, 1.0)
    phase: float = 0.0

    def apply(self, X0, t, omega):
        """Nodes ``X0[..., 3]`` translated by ``h(t)`` along the unit ``direction`` (eq. 5.1)."""
        d = jnp.asarray(self.direction, dtype=float)
        d = d / jnp.linalg.norm(d)
        return X0 + self.amplitude * jnp.sin(omega * t + self.phase) * d


    def validate(self):
        """Check amplitude, direction (non-zero 3-vector) and phase; returns self
        or raises :class:`~fduvlm.FduvlmInputError`."""
        check_finite("motion.amplitude", self.amplitude)
        check_vector3("motion.direction", self.direction, nonzero=True)
        check_finite("motion.phase", self.phase)
        return self


@pytree()
@dataclass(frozen=True)
class Pitch(Motion):
    """Rotation ``theta(t) = mean + amplitude * sin(omega t + phase)`` about ``axis``
    through ``pivot`` (eq. 5.2). With axis +y and x downstream, positive is nose up."""

    amplitude: float = 0.05
    pivot: tuple = (0.25, 0.0, 0.0)
    axis: tuple = (0.0, 1.0, 0.0)
    phase: float = 0.0
    mean: float = 0.0

    def apply(self, X0, t, omega):
        """Nodes ``X0[..., 3]`` rotated by ``theta(t)`` about ``axis`` through ``pivot``
        (eq. 5.2)."""
        p = jnp.asarray(self.pivot, dtype=float)
        th = self.mean + self.amplitude * jnp.sin(omega * t + self.phase)
        return p + rotate(X0 - p, jnp.asarray(self.axis, dtype=float), th)


    def validate(self):
        """Check the amplitude and mean angle (at most 45 deg), axis, pivot and phase;
        returns self or raises :class:`~fduvlm.FduvlmInputError`."""
        check_angle("motion.amplitude", self.amplitude, 45.0)
        check_angle("motion.mean", self.mean, 45.0)
        check_vector3("motion.pivot", self.pivot)
        check_vector3("motion.axis", self.axis, nonzero=True)
        check_finite("motion.phase", self.phase)
        return self


@pytree()
@dataclass(frozen=True)
class Rotation(Motion):
    """Rigid rotation by ``omega t`` about ``axis`` through ``hub`` (rotors, eq. 5.3)."""

    hub: tuple = (0.0, 0.0, 0.0)
    axis: tuple = (0.0, 0.0, 1.0)

    def apply(self, X0, t, omega):
        """Nodes ``X0[..., 3]`` rotated by ``omega t`` about ``axis`` through ``hub`` (eq. 5.3)."""
        h = jnp.asarray(self.hub, dtype=float)
        return h + rotate(X0 - h, jnp.asarray(self.axis, dtype=float), omega * t)


    def validate(self):
        """Check the axis (non-zero 3-vector) and hub; returns self or raises
        :class:`~fduvlm.FduvlmInputError`."""
        check_vector3("motion.hub", self.hub)
        check_vector3("motion.axis", self.axis, nonzero=True)
        return self


@pytree()
@dataclass(frozen=True)
class Compose(Motion):
    """Apply several motions in order (e.g. pitch, then plunge: eq. 5.4)."""

    motions: tuple = ()

    def apply(self, X0, t, omega):
        """Apply every motion of ``motions`` in order to ``X0[..., 3]`` at time ``t`` (eq. 5.4)."""
        X = X0
        for m in self.motions:
            X = m.apply(X, t, omega)
        return X

    @property
    def moving(self):
        """True if any of the composed motions moves."""
        return any(m.moving for m in self.motions)

    def validate(self):
        """Validate every composed motion; returns self."""
        if not isinstance(self.motions, tuple | list) or not self.motions or not all(
                isinstance(m, Motion) for m in self.motions):
            raise FduvlmInputError("motion.motions", self.motions,
                                   "must be a non-empty tuple of motions (Plunge, Pitch, ...)")
        for m in self.motions:
            m.validate()
        return self


def plunge_pitch(plunge_amplitude, pitch_amplitude, phase, pivot, direction=(0.0, 0.0, 1.0)):
    """Combined plunge ``h sin(wt)`` and pitch ``theta sin(wt + phase)`` about ``pivot``."""
    return Compose((Pitch(pitch_amplitude, pivot, (0.0, 1.0, 0.0), phase),
                    Plunge(plunge_amplitude, direction)))


@pytree(meta=("fn",))
@dataclass(frozen=True)
class UserMotion(Motion):
    """A user callable ``fn(X0, t, omega) -> X`` (JAX-traceable, periodic in t)."""

    fn: Callable = None

    def apply(self, X0, t, omega):
        """The user's ``fn(X0, t, omega)``: node positions ``[..., 3]`` at time ``t``."""
        return self.fn(X0, t, omega)

    def validate(self):
        """Check that ``fn`` is callable; returns self."""
        if not callable(self.fn):
            raise FduvlmInputError("motion.fn", self.fn, "must be a callable (X0, t, omega) -> X")
        return self


@pytree(meta=("N",))
@dataclass(frozen=True)
class Sampled(Motion):
    """Displacements given only at the ``M = 2N+1`` instances, interpolated with the
    trigonometric interpolant (eq. 2.5) so that past times can be evaluated.

    ``samples[M, nc+1, ns+1, 3]`` are node positions; ``X0`` is ignored.
    """

    samples: jax.Array = field(default=None)
    N: int = 0

    def apply(self, X0, t, omega):
        """Node positions at time ``t``: the trigonometric interpolant (eq. 2.5) of the M
        sampled node arrays (``X0`` is not used)."""
        w = harmonic.interpolation_weights(t, self.N, omega)
        return jnp.tensordot(w, self.samples, axes=(-1, 0))

    def validate(self):
        """Check that ``samples`` has shape ``[2N+1, nc+1, ns+1, 3]`` and is finite; returns
        self or raises :class:`~fduvlm.FduvlmInputError`."""
        if isinstance(self.N, bool) or not isinstance(self.N, int | np.integer) or self.N < 0:
            raise FduvlmInputError("motion.N", self.N, "must be an integer >= 0 (the harmonics "
                                   "the samples are given for)")
        check_finite("motion.samples", self.samples)
        s = np.asarray(self.samples)
        if s.ndim != 4 or s.shape[0] != harmonic.n_instances(self.N) or s.shape[3] != 3:
            raise FduvlmInputError(
                "motion.samples", f"array of shape {s.shape}",
                f"must have shape [2N+1 = {harmonic.n_instances(self.N)}, nc+1, ns+1, 3]")
        check_finite("motion.samples", s)
        return self


RIGID_MOTIONS = (Steady, Plunge, Pitch, Rotation)  # a rigid-body map of the nodes at every t


def is_rigid(motion) -> bool:
    """True if ``motion`` maps the nodes by a rigid-body motion (rotation and translation) at
    every time, whatever its parameters: :class:`Steady`, :class:`Plunge`, :class:`Pitch`,
    :class:`Rotation` and any :class:`Compose` of them. A :class:`UserMotion` or
    :class:`Sampled` may deform the surface and is never taken as rigid (theory 7.5a)."""
    if isinstance(motion, Compose):
        return all(is_rigid(m) for m in motion.motions)
    return isinstance(motion, RIGID_MOTIONS)


def same_rigid_motion(motions) -> bool:
    """True if every motion of ``motions`` is rigid (:func:`is_rigid`) and they are one and
    the same map: the same types and, leaf by leaf, the same traced value (``is``) or equal
    concrete values. Then the whole lattice moves as one rigid body (theory 7.5a). Decided
    from the structure, never from traced values: two traced leaves that are different
    tracers count as different."""
    from ..errors import _is_traced

    motions = list(motions)
    if not motions or not all(is_rigid(m) for m in motions):
        return False
    leaves0, tree0 = jax.tree_util.tree_flatten(motions[0])
    for m in motions[1:]:
        leaves, tree = jax.tree_util.tree_flatten(m)
        if tree != tree0:
            return False
        for a, b in zip(leaves0, leaves, strict=True):
            if a is b:
                continue
            if _is_traced(a) or _is_traced(b):
                return False
            a, b = np.asarray(a), np.asarray(b)
            if a.shape != b.shape or not np.array_equal(a, b):
                return False
    return True


@jax.jit
def _positions_program(motion, X0, times, omega):
    return jax.vmap(lambda t: motion.apply(X0, t, omega))(times)


def positions_at(motion, X0, times, omega):
    """``motion`` applied to the nodes ``X0`` at every time of ``times[K]``: numpy
    ``[K, ...X0.shape]``, one compiled program per structure instead of eager operations
    (for the checks of concrete cases)."""
    return np.asarray(_positions_program(motion, jnp.asarray(X0, dtype=float),
                                         jnp.asarray(times, dtype=float), omega))


def positions_and_velocities(fn, t):
    """``(fn(t), d fn/dt)`` by forward-mode autodiff in ``t`` (eq. 5.5)."""
    t = jnp.asarray(t, dtype=float)
    return jax.jvp(fn, (t,), (jnp.ones_like(t),))
