"""Structured lifting-surface geometry (theory sec. 4).

Grid convention, stated once: node arrays are ``[nc+1, ns+1, 3]`` with i chordwise from the
leading to the trailing edge and j spanwise (left to right for a wing, root to tip for a
blade). With this order ``chord x span`` points to the lifting (upper) side.

Geometry objects are immutable pytrees: float fields are differentiable leaves, counts and
options are static.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields, replace

import jax
import jax.numpy as jnp
import numpy as np

from ..errors import (
    FduvlmInputError,
    _is_traced,
    check_angle,
    check_choice,
    check_finite,
    check_int,
    check_name,
    check_positive,
    check_range,
    check_scalar,
    check_vector3,
    owned,
)
from .lattice import materialize

SPACINGS = ("uniform", "cosine")
WING_SPACINGS = SPACINGS + ("cosine-halves",)


def pytree(meta=()):
    """Register a frozen dataclass as a pytree whose ``meta`` fields are static."""

    def wrap(cls):
        names = [f.name for f in fields(cls)]
        jax.tree_util.register_dataclass(
            cls,
            data_fields=[n for n in names if n not in meta],
            meta_fields=[n for n in names if n in meta],
        )
        cls._static_fields = tuple(meta)
        return cls

    return wrap


def _spacing_map(spacing: str, symmetric: bool):
    """The node coordinate as a function of the uniform spacing parameter ``s`` (eq. 4.1a):
    ``[0, 1]`` (or ``[-1, 1]`` if symmetric). "cosine": one cosine over the whole interval
    (clustered at both ends: a wing's tips, a blade's root and tip); "cosine-halves" (symmetric
    only): one cosine over each half, clustered at the root as well (AVL's ``Sspace = 1`` with
    ``YDUPLICATE``)."""

    def cosine(s):
        return 0.5 * (1.0 - np.cos(np.pi * s))

    if spacing == "cosine-halves":
        if not symmetric:
            raise ValueError("cosine-halves spacing needs a symmetric interval")
        return lambda s: np.sign(2.0 * s - 1.0) * cosine(np.abs(2.0 * s - 1.0))
    u = cosine if spacing == "cosine" else (lambda s: s)
    return (lambda s: 2.0 * u(s) - 1.0) if symmetric else u


def stations(n: int, spacing: str, symmetric: bool):
    """Parametric stations: ``[0, 1]`` (or ``[-1, 1]`` if symmetric), n panels (eq. 4.1a)."""
    return _spacing_map(spacing, symmetric)(np.arange(n + 1) / n)


def collocation_fractions(n: int, spacing: str, symmetric: bool):
    """Where each panel's collocation point lies between its two spanwise edges (eq. 4.7a):
    the image of the spacing parameter's midpoint ``s_{j+1/2}``, as a fraction of the panel
    width, ``[n]``. Uniform spacing: 1/2 (the geometric mid-span); cosine spacing: the
    parametric midpoint, as AVL and VortexLattice.jl place it (sec. 4, convergence study)."""
    if spacing == "uniform":
        return np.full(n, 0.5)  # exactly: (mid - edge) / width rounds to 0.5 +- 1e-16
    f = _spacing_map(spacing, symmetric)
    edges = f(np.arange(n + 1) / n)
    mid = f((np.arange(n) + 0.5) / n)
    return (mid - edges[:-1]) / (edges[1:] - edges[:-1])


def dist_stations(stations_, n: int):
    """Stations ``[n]`` of a distribution with ``n`` values in the half-span fraction
    ``|eta|`` (eq. 4.2a): the given tuple, or ``n`` evenly spaced from root (0) to tip (1)."""
    return np.linspace(0.0, 1.0, n) if stations_ is None else np.asarray(stations_, float)


def spline_weights(stations_, x):
    """``W[len(x), K]`` with ``W @ v`` the natural cubic spline through ``(stations_, v)``
    evaluated at ``x`` (eq. 4.2a); linear for two stations. Linear in the values, so a
    distribution stays a differentiable leaf and the weights are static (numpy)."""
    st = np.asarray(stations_, float)
    x = np.asarray(x, float)
    K = st.size
    if K == 2:
        t = (x - st[0]) / (st[1] - st[0])
        return np.stack([1.0 - t, t], axis=-1)
    from scipy.interpolate import CubicSpline

    return CubicSpline(st, np.eye(K), bc_type="natural", axis=0)(x)


def rotate(v, axis, angle):
    """Rodrigues rotation of vectors ``v[..., 3]`` about unit ``axis`` by ``angle`` (eq. 4.5)."""
    k = axis / jnp.linalg.norm(axis)
    # computed once: XLA would evaluate them again for every coordinate it fuses them into
    c, s = materialize(jnp.stack([jnp.cos(angle), jnp.sin(angle)]))
    kv = jnp.sum(v * k, axis=-1, keepdims=True)
    return v * c + jnp.cross(k, v) * s + k * kv * (1.0 - c)


@jax.jit
def _nodes_program(geometry):
    return geometry.nodes()


def nodes_at_rest(geometry):
    """The nodes ``[nc+1, ns+1, 3]`` of ``geometry`` at t = 0 as numpy (m), evaluated by one
    compiled program per geometry structure (``jax.jit``, cached) instead of op by op: eager
    JAX compiled each of the ~30 operations of a :class:`Wing`'s ``nodes()`` on its own, about
    1 s of a process's first case (issue 12's validation in numpy). A geometry with a traced
    leaf returns its own ``nodes()`` (a tracer), which the callers' ``np.asarray`` refuses as
    before."""
    if any(_is_traced(x) for x in jax.tree_util.tree_leaves(geometry)):
        return geometry.nodes()
    return np.asarray(_nodes_program(geometry), dtype=float)


class Geometry:
    """Base of every lifting-surface geometry (theory sec. 4), as :class:`~fduvlm.Motion` is
    of the motions: ``nc`` and ``ns`` (chordwise and spanwise panels, static), ``name``,
    ``nodes()`` the panel corner nodes ``[nc+1, ns+1, 3]`` at t = 0 in the grid convention
    of this module, ``span_fractions()`` where each spanwise panel's collocation point lies
    (eq. 4.7a; mid-span unless the geometry knows its spacing), ``validate()`` (checks the
    fields, returns self) and ``replace(**fields)``. A user geometry subclasses it as a
    frozen dataclass registered with :func:`pytree` (float fields are differentiable
    leaves, counts and options static); :class:`~fduvlm.Surface` accepts nothing else."""

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        if "validate" in vars(cls):  # its errors name the inputs as this class's fields
            cls.validate = owned(vars(cls)["validate"])

    def nodes(self):  # pragma: no cover - every geometry defines it
        """Panel corner nodes ``[nc+1, ns+1, 3]`` at t = 0 (each geometry's own)."""
        raise NotImplementedError(f"{type(self).__name__}.nodes")

    def span_fractions(self):
        """Collocation point of each spanwise panel as a fraction of its width (eq. 4.7a):
        the geometric mid-span, ``[ns]`` of 1/2, unless the geometry knows its spacing."""
        return np.full(self.ns, 0.5)

    def validate(self):
        """Check the fields; returns self (each geometry checks its own)."""
        return self

    def replace(self, **kw):
        """A copy with the given fields replaced (``dataclasses.replace``)."""
        return replace(self, **kw)


@pytree(meta=("nc", "ns", "spacing_chord", "spacing_span", "planform", "name",
              "dist_stations"))
@dataclass(frozen=True)
class Wing(Geometry):
    """Full-span wing, symmetric about its root chord.

    Parameters (SI, radians): span (full), root_chord, tip_chord (None: = root chord),
    sweep (leading edge), dihedral, twist (tip, linear from 0 at the root, nose up, about
    the local quarter chord), incidence (nose-up rotation about the root leading edge,
    i.e. the geometric angle of attack), origin (root leading edge).
    ``planform`` "trapezoid" or "elliptic" (straight quarter-chord line,
    ``c = c_root sqrt(1 - (2y/b)^2)``).

    Distributions at stations (eq. 4.2a, OpenAeroStruct's conventions): ``twist_dist``
    (rad, added to the linear twist), ``chord_dist`` (factors on the planform chord) and
    ``dihedral_dist`` (rad, added to ``dihedral``; the height is its integral), each a tuple
    of values at ``dist_stations`` (half-span fractions ``|2y/b|`` from 0 at the root to 1 at
    the tip; None: evenly spaced, as many as values), a natural cubic spline through them
    (two values: linear). Both halves are the same (the wing stays symmetric).
    """

    span: float = 8.0
    root_chord: float = 1.0
    tip_chord: float | None = None
    sweep: float = 0.0
    dihedral: float = 0.0
    twist: float = 0.0
    incidence: float = 0.0
    origin: tuple = (0.0, 0.0, 0.0)
    nc: int = 4
    ns: int = 16
    spacing_chord: str = "uniform"
    spacing_span: str = "uniform"
    planform: str = "trapezoid"
    name: str = "wing"
    twist_dist: tuple | None = None
    chord_dist: tuple | None = None
    dihedral_dist: tuple | None = None
    dist_stations: tuple | None = None

    def __post_init__(self):
        for k in ("twist_dist", "chord_dist", "dihedral_dist", "dist_stations"):
            v = getattr(self, k)
            if isinstance(v, list) or (isinstance(v, np.ndarray | jax.Array) and v.ndim == 1):
                # a tuple: hashable stations, one pytree leaf per value
                v = tuple(float(x) for x in v) if k == "dist_stations" else tuple(
                    v[i] for i in range(len(v)))
                object.__setattr__(self, k, v)

    def validate(self):
        """Check every field (span, chords, angles within their limits, panel counts,
        spacings, planform, distributions); returns self or raises
        :class:`~fduvlm.FduvlmInputError`."""
        check_name("surface.name", self.name)
        check_positive("surface.span", self.span)
        check_positive("surface.chord", self.root_chord)
        if self.tip_chord is not None:
            check_positive("surface.tip_chord", self.tip_chord, allow_zero=True)
        check_range("surface.sweep", self.sweep, -1.4, 1.4)
        check_range("surface.dihedral", self.dihedral, -1.4, 1.4)
        check_angle("surface.twist", self.twist, 45.0)
        check_angle("surface.incidence", self.incidence, 45.0)
        check_vector3("surface.origin", self.origin)
        check_int("surface.panels_chordwise", self.nc, 1)
        check_int("surface.panels_spanwise", self.ns, 1)
        check_choice("surface.spacing", self.spacing_span, WING_SPACINGS)
        check_choice("surface.spacing_chordwise", self.spacing_chord, SPACINGS)
        check_choice("surface.planform", self.planform, ("trapezoid", "elliptic"))
        if self.planform == "elliptic" and self.spacing_span == "uniform":
            raise FduvlmInputError(
                "surface.spacing", self.spacing_span,
                "an elliptic planform needs 'cosine' or 'cosine-halves' spanwise spacing "
                "(tip panels collapse)")
        self._check_dists()
        return self

    def _dists(self):
        return {k: getattr(self, k) for k in ("twist_dist", "chord_dist", "dihedral_dist")
                if getattr(self, k) is not None}

    def _check_dists(self):
        dists = self._dists()
        if self.dist_stations is not None:
            st = np.asarray(self.dist_stations, dtype=float) \
                if np.ndim(self.dist_stations) == 1 else None
            if (st is None or st.size < 2 or not np.all(np.isfinite(st))
                    or abs(st[0]) > 1e-12 or abs(st[-1] - 1.0) > 1e-12
                    or np.any(np.diff(st) <= 0)):
                raise FduvlmInputError(
                    "surface.dist_stations", self.dist_stations,
                    "at least two increasing half-span fractions from 0 (root) to 1 (tip)")
            if not dists:
                raise FduvlmInputError("surface.dist_stations", self.dist_stations,
                                       "stations need a twist_dist, chord_dist or dihedral_dist")
        limits = {"twist_dist": 45.0, "dihedral_dist": 80.0}
        for k, v in dists.items():
            if not isinstance(v, tuple | list) or len(v) < 2:
                raise FduvlmInputError(f"surface.{k}", v,
                                       "a tuple of at least two values (root to tip)")
            if self.dist_stations is not None and len(v) != len(self.dist_stations):
                raise FduvlmInputError(f"surface.{k}", f"{len(v)} values",
                                       f"one per station ({len(self.dist_stations)} "
                                       "dist_stations)")
            for i, x in enumerate(v):
                if k == "chord_dist":
                    check_positive(f"surface.chord_dist[{i}]", x)
                else:
                    check_angle(f"surface.{k}[{i}]", x, limits[k])
        return self

    @property
    def area(self):
        """Planform area (m^2): trapezoid ``(c_root + c_tip) b / 2``, or elliptic
        ``pi b c_root / 4``."""
        ct = self.root_chord if self.tip_chord is None else self.tip_chord
        if self.chord_dist is not None:  # Gauss-Legendre, 32 points per station interval
            st = dist_stations(self.dist_stations, len(self.chord_dist))
            g, w = np.polynomial.legendre.leggauss(32)
            lo, hi = st[:-1, None], st[1:, None]
            x = (0.5 * (lo + hi) + 0.5 * (hi - lo) * g).ravel()
            wx = (0.5 * (hi - lo) * w).ravel()
            return self.span * jnp.sum(wx * self._planform_chord(x)
                                       * self._dist_at("chord_dist", x))
        if self.planform == "elliptic":
            return jnp.pi / 4.0 * self.span * self.root_chord
        return 0.5 * (self.root_chord + ct) * self.span

    def _planform_chord(self, a):
        """Chord of the planform (before ``chord_dist``) at half-span fractions ``a = |eta|``."""
        cr = self.root_chord
        if self.planform == "elliptic":
            return cr * jnp.sqrt(jnp.clip(1.0 - jnp.asarray(a) ** 2, 0.0, None))
        ct = cr if self.tip_chord is None else self.tip_chord
        return cr + (ct - cr) * jnp.asarray(a)

    def _dist_at(self, name, a):
        """The distribution ``name`` at half-span fractions ``a`` (numpy), or None."""
        v = getattr(self, name)
        if v is None:
            return None
        W = spline_weights(dist_stations(self.dist_stations, len(v)), a)
        return jnp.asarray(W) @ jnp.stack([jnp.asarray(x, dtype=float) for x in v])

    @property
    def mean_chord(self):
        """Mean geometric chord ``area / span`` (m)."""
        return self.area / self.span

    def span_fractions(self):
        """Collocation point of each spanwise panel as a fraction of its width (eq. 4.7a)."""
        return collocation_fractions(self.ns, self.spacing_span, True)

    def nodes(self):
        """Panel corner nodes ``[nc+1, ns+1, 3]`` (eq. 4.1-4.3)."""
        xi = jnp.asarray(stations(self.nc, self.spacing_chord, False))
        eta = jnp.asarray(stations(self.ns, self.spacing_span, True))
        y = 0.5 * self.span * eta
        ay = jnp.abs(y)
        a = np.abs(np.asarray(stations(self.ns, self.spacing_span, True)))
        cr = self.root_chord
        chord = self._planform_chord(a)
        scale = self._dist_at("chord_dist", a)
        if scale is not None:
            chord = chord * scale
        if self.planform == "elliptic":
            x_le = 0.25 * (cr - chord)
        else:
            x_le = ay * jnp.tan(self.sweep)
        z = self._height(a)
        theta = self.twist * jnp.abs(eta)  # nose-up twist
        extra = self._dist_at("twist_dist", a)
        if extra is not None:
            theta = theta + extra
        dx = (xi[:, None] - 0.25) * chord[None, :]
        x = x_le[None, :] + 0.25 * chord[None, :] + dx * jnp.cos(theta)[None, :]
        zz = z[None, :] - dx * jnp.sin(theta)[None, :]
        yy = jnp.broadcast_to(y[None, :], x.shape)
        pts = jnp.stack([x, yy, zz], axis=-1)
        pts = rotate(pts, jnp.array([0.0, 1.0, 0.0]), self.incidence)
        return pts + jnp.asarray(self.origin, dtype=pts.dtype)

    def _height(self, a):
        """Dihedral height ``z`` at half-span fractions ``a``: ``|y| tan(dihedral)``, or with a
        ``dihedral_dist`` the trapezoidal integral of ``tan(dihedral + dist)`` from the root
        over the lattice stations (eq. 4.2b; exact for a constant dihedral)."""
        if self.dihedral_dist is None:
            return 0.5 * self.span * jnp.asarray(a) * jnp.tan(self.dihedral)
        g = np.unique(np.concatenate([[0.0], a]))
        slope = jnp.tan(self.dihedral + self._dist_at("dihedral_dist", g))
        dz = 0.25 * self.span * (slope[1:] + slope[:-1]) * np.diff(g)
        zg = jnp.concatenate([jnp.zeros(1), jnp.cumsum(dz)])
        return zg[np.searchsorted(g, a)]

@pytree(meta=("nc", "ns", "spacing_chord", "spacing_span", "name"))
@dataclass(frozen=True)
class RotorBlade(Geometry):
    """One rotor blade in the rotor frame (axis ``e3``), at azimuth ``azimuth`` at t = 0.

    Radial stations from ``root_cutout * radius`` to ``radius``; chord linear from
    ``chord`` (root) to ``tip_chord``; pitch ``pitch + twist * (r - r_root)/(R - r_root)``
    about the ``pitch_axis`` chord fraction, nose up (toward +axis) positive. The blade turns
    in the positive sense about ``axis``; its leading edge faces the direction of motion.
    """

    radius: float = 1.0
    chord: float = 0.1
    tip_chord: float | None = None
    pitch: float = 0.1
    twist: float = 0.0
    root_cutout: float = 0.2
    pitch_axis: float = 0.25
    azimuth: float = 0.0
    hub: tuple = (0.0, 0.0, 0.0)
    axis: tuple = (0.0, 0.0, 1.0)
    nc: int = 2
    ns: int = 8
    spacing_chord: str = "uniform"
    spacing_span: str = "uniform"
    name: str = "blade"

    def validate(self):
        """Check every field (radius, chords, cutout, pitch and twist within 70 deg,
        panel counts, spacings); returns self or raises :class:`~fduvlm.FduvlmInputError`."""
        check_name("surface.name", self.name)
        check_positive("surface.radius", self.radius)
        check_scalar("surface.azimuth", self.azimuth)
        check_positive("surface.chord", self.chord)
        if self.tip_chord is not None:
            check_positive("surface.tip_chord", self.tip_chord, allow_zero=True)
        check_range("surface.root_cutout", self.root_cutout, 0.0, 1.0, hi_open=True)
        check_range("surface.pitch_axis", self.pitch_axis, 0.0, 1.0)
        check_angle("surface.pitch", self.pitch, 70.0)
        check_angle("surface.twist", self.twist, 70.0)
        check_vector3("surface.hub", self.hub)
        check_vector3("surface.axis", self.axis, nonzero=True)
        check_int("surface.panels_chordwise", self.nc, 1)
        check_int("surface.panels_spanwise", self.ns, 1)
        check_choice("surface.spacing", self.spacing_span, SPACINGS)
        check_choice("surface.spacing_chordwise", self.spacing_chord, SPACINGS)
        return self

    def frame(self):
        """The rotor frame ``(e1, e2, e3)``, ``e3`` along the rotor axis (:func:`rotor_frame`)."""
        return rotor_frame(jnp.asarray(self.axis, dtype=float))

    def span_fractions(self):
        """Collocation point of each radial panel as a fraction of its width (eq. 4.7a)."""
        return collocation_fractions(self.ns, self.spacing_span, False)

    def nodes(self):
        """Panel corner nodes ``[nc+1, ns+1, 3]`` at t = 0 (eq. 4.4)."""
        xi = jnp.asarray(stations(self.nc, self.spacing_chord, False))
        u = jnp.asarray(stations(self.ns, self.spacing_span, False))
        r0 = self.root_cutout * self.radius
        r = r0 + (self.radius - r0) * u
        ct = self.chord if self.tip_chord is None else self.tip_chord
        c = self.chord + (ct - self.chord) * u
        theta = self.pitch + self.twist * u
        d = (xi[:, None] - self.pitch_axis) * c[None, :]
        # local frame: e_r = x, e_psi = y (direction of motion), axis = z
        x = jnp.broadcast_to(r[None, :], d.shape)
        y = -d * jnp.cos(theta)[None, :]
        z = -d * jnp.sin(theta)[None, :]
        loc = jnp.stack([x, y, z], axis=-1)
        loc = rotate(loc, jnp.array([0.0, 0.0, 1.0]), self.azimuth)
        e1, e2, e3 = self.frame()
        glob = loc[..., :1] * e1 + loc[..., 1:2] * e2 + loc[..., 2:] * e3
        return glob + jnp.asarray(self.hub, dtype=glob.dtype)

def rotor_frame(axis):
    """Right-handed frame ``(e1, e2, e3)`` with ``e3`` along ``axis`` (e1 from x, else y)."""
    e3 = axis / jnp.linalg.norm(axis)
    trial = jnp.where(jnp.abs(e3[0]) < 0.9, jnp.array([1.0, 0.0, 0.0]), jnp.array([0.0, 1.0, 0.0]))
    e1 = trial - jnp.dot(trial, e3) * e3
    e1 = e1 / jnp.linalg.norm(e1)
    e2 = jnp.cross(e3, e1)
    return e1, e2, e3


@pytree(meta=("nc", "ns", "name"))
@dataclass(frozen=True)
class MeshGeometry(Geometry):
    """A user-given node array ``[nc+1, ns+1, 3]`` (i chordwise LE->TE, j spanwise)."""

    points: jax.Array = field(default=None)
    nc: int = 0
    ns: int = 0
    name: str = "mesh"

    @classmethod
    def from_array(cls, points, name="mesh"):
        """Build from a node array ``points[nc+1, ns+1, 3]`` (m; i chordwise from the
        leading edge, j spanwise); refuses other shapes and non-finite values."""
        arr = np.asarray(points, dtype=float)
        if arr.ndim != 3 or arr.shape[2] != 3 or arr.shape[0] < 2 or arr.shape[1] < 2:
            raise FduvlmInputError(
                "mesh", f"array of shape {arr.shape}",
                "must have shape [nc+1, ns+1, 3] with nc, ns >= 1")
        check_finite("mesh", arr)
        return cls(jnp.asarray(arr), arr.shape[0] - 1, arr.shape[1] - 1, name)

    def validate(self):
        """Check the name, the panel counts and that ``points`` is a finite numeric array of
        shape ``[nc+1, ns+1, 3]`` (what :meth:`from_array` builds); returns self."""
        check_name("surface.name", self.name)
        check_int("mesh nc", self.nc, 1)
        check_int("mesh ns", self.ns, 1)
        if _is_traced(self.points):
            shape = tuple(self.points.shape)
        else:
            check_finite("mesh points", self.points)
            shape = np.shape(self.points)
        if shape != (self.nc + 1, self.ns + 1, 3):
            raise FduvlmInputError(
                "mesh points", f"array of shape {shape}",
                f"must have shape [nc+1, ns+1, 3] = [{self.nc + 1}, {self.ns + 1}, 3] (build "
                "the mesh with MeshGeometry.from_array)")
        return self

    def nodes(self):
        """The given panel corner nodes ``[nc+1, ns+1, 3]``."""
        return self.points


SYMMETRY_TOL = 1e-9  # relative to the lattice's extent: a node and its mirror image agree
MIRROR = np.array([1.0, -1.0, 1.0])  # the reflection R about the plane y = 0 (eq. 3.7)


@pytree(meta=("upper",))
@dataclass(frozen=True)
class MirrorHalf(Geometry):
    """The ``y >= 0`` half of a geometry symmetric about the plane ``y = 0`` (theory sec.
    3.7): what a mirror-symmetric case (``Case.symmetry = "xz"``) solves; the other half is
    its mirror image. ``full`` is the whole geometry as the user gave it (an even number of
    spanwise panels, its middle node line on the plane); ``upper``: the solved half is the
    nodes ``j >= ns/2`` (True: j runs toward +y) or ``j <= ns/2``. Built by the case, not by
    users (:class:`~fduvlm.core.case.Case` wraps and unwraps its surfaces)."""

    full: Geometry = None
    upper: bool = True

    @classmethod
    def of(cls, geometry):
        """Wrap ``geometry`` (its half with ``y >= 0``, found from its nodes where they are
        concrete; j toward +y where they are traced)."""
        upper = True
        try:
            X = nodes_at_rest(geometry)
            upper = bool(X[0, -1, 1] >= X[0, 0, 1])
        except Exception:  # traced nodes: a Wing's j runs toward +y
            pass
        return cls(geometry, upper)

    @property
    def nc(self):
        """Chordwise panels (those of the full geometry)."""
        return self.full.nc

    @property
    def ns(self):
        """Spanwise panels of the half: half those of the full geometry."""
        return self.full.ns // 2

    @property
    def name(self):
        """The full geometry's name."""
        return self.full.name

    def cut(self, X):
        """The solved half ``[..., nc+1, ns/2+1, 3]`` of full-lattice nodes ``X[..., nc+1,
        ns+1, 3]`` (positions at any time: the motion is applied to the whole geometry),
        taken from the lattice's symmetric part ``(X + R X')/2`` (``X'``: the nodes in
        reverse spanwise order), which is ``X`` itself for the symmetric lattices the case
        accepts (eq. 3.7d): so a derivative with respect to an input that breaks the symmetry
        (a lateral offset, a sideways plunge) is that of the whole lattice's symmetric
        outputs, zero, not that of a perturbation mirrored into both halves."""
        h = self.full.ns // 2
        X = 0.5 * (X + X[..., :, ::-1, :] * jnp.asarray(MIRROR, dtype=X.dtype))
        return X[..., :, h:, :] if self.upper else X[..., :, :h + 1, :]

    def nodes(self):
        """Panel corner nodes of the half ``[nc+1, ns/2+1, 3]`` at t = 0."""
        return self.cut(self.full.nodes())

    def span_fractions(self):
        """The full geometry's collocation fractions (eq. 4.7a) of the half's panels."""
        f = np.asarray(self.full.span_fractions())
        h = self.full.ns // 2
        return f[h:] if self.upper else f[:h]

    def validate(self):
        """Validate the full geometry, then check that it can be halved: an even number of
        spanwise panels, every node mirrored by another about ``y = 0`` and the middle node
        line on the plane (to 1e-9 of the lattice's extent); returns self."""
        self.full.validate()
        ns = self.full.ns
        if ns % 2:
            raise FduvlmInputError(
                "solver.symmetry", "xz", f"needs an even number of spanwise panels on every "
                f"surface (surface {self.name!r} has {ns}): the plane y = 0 must be a node line")
        X = self.full.nodes()
        if _is_traced(X):
            return self
        check_mirrored(np.asarray(X, dtype=float), f"surface {self.name!r}")
        return self


def check_mirrored(X, what):
    """Refuse nodes ``X[nc+1, ns+1, 3]`` that are not symmetric about ``y = 0`` (each node
    the mirror of node ``ns - j``, the middle line on the plane; :data:`SYMMETRY_TOL` of the
    extent): the mirror-symmetric solve would be silently wrong."""
    ext = max(float(np.max(np.ptp(X.reshape(-1, 3), axis=0))), 1e-300)
    img = X[:, ::-1] * MIRROR
    err = float(np.max(np.abs(X - img)))
    if err > SYMMETRY_TOL * ext:
        raise FduvlmInputError(
            "solver.symmetry", "xz",
            f"{what} is not symmetric about the plane y = 0: a node lies {err:.3g} m from the "
            "mirror image of its partner (give the whole, symmetric lattice centred on y = 0 "
            "in symmetric motion and flow, or symmetry = 'none')")
