"""Wake geometry (paper eq. 11, theory sec. 6 and 13): the prescribed wake (D = 1, c = 0) and
the B-spline-shaped wake of the force-free method."""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import jax
import jax.numpy as jnp
import numpy as np

from ..errors import FduvlmInputError, check_choice, check_int, check_positive, check_vector3
from .bspline import basis
from .geometry import pytree, rotate
from .lattice import ring_nodes


def trailing_edge(surface, t, omega):
    """The ring lattice's trailing row ``f(s, t)`` ``[ns+1, 3]`` (a quarter panel behind
    the geometric trailing edge): the paper's input x(xi, t)."""
    return ring_nodes(surface.nodes_at(t, omega))[-1]


def wake_ages(case):
    """Age of every wake node row in steps ``[nw_total + 1]`` (numpy): ``0 .. wake_rows``,
    then the ``far_rows`` rows of the far wake ``far_step`` steps apart (eq. 15.6)."""
    near = np.arange(case.wake_rows + 1, dtype=float)
    far = case.wake_rows + case.far_step * np.arange(1, (case.far_rows or 0) + 1, dtype=float)
    return np.concatenate([near, far])


def prescribed_wake(surface, times, dt, ages, omega, v_inf):
    """Wake nodes ``[M, nw+1, ns+1, 3]``: ``X_w(eta, s, t) = f(s, t - eta dt) + v_inf eta dt``
    (eq. 6.1), the convected history of the trailing edge; ``ages`` the node rows' ages eta
    in steps (``[nw+1]``, see :func:`wake_ages`) or the row count nw (ages ``0..nw``)."""
    eta = jnp.arange(ages + 1) if isinstance(ages, int) else jnp.asarray(ages)
    tau = times[:, None] - eta[None, :] * dt  # [M, nw+1]
    f = jax.vmap(jax.vmap(lambda tt: trailing_edge(surface, tt, omega)))(tau)
    return f + (eta * dt)[None, :, None, None] * jnp.asarray(v_inf, dtype=f.dtype)


# --- force-free wake parameterisation (paper eq. 11, theory sec. 13) -----------------------


FAMILIES = {"cartesian": ("Dx", "Dy", "Dz", "cx", "cy", "cz"),
            "cylindrical": ("Dr", "ca", "cpsi")}


def family_names(frame, harmonics=0):
    """The families of a frame and, for ``harmonics`` K > 0, their time-harmonic parts
    ``<base>_c<k>``, ``<base>_s<k>`` (k = 1..K; theory eq. 13.8)."""
    base = FAMILIES[frame]
    extra = tuple(f"{b}_{cs}{k}" for k in range(1, harmonics + 1) for b in base for cs in "cs")
    return base + extra


def default_free(frame, harmonics=0):
    """The families free by default: every base family and the shed-phase parts of the
    correction (c) families. The c parts add any first-harmonic displacement field
    (``eta c(eta, xi, tau)``); the D parts would only rescale the trailing-edge history once
    more at twice the frequency (theory 13.8)."""
    return FAMILIES[frame] + tuple(n for n in family_names(frame, harmonics)
                                   if "_" in n and n.startswith("c"))


def reference_value(name):
    """Control-point value of the prescribed wake: 1 for a D family, 0 otherwise."""
    return 1.0 if name.startswith("D") and "_" not in name else 0.0


@pytree(meta=("frame", "free", "ncp", "ncp_span", "degree", "cluster", "harmonics"))
@dataclass(frozen=True)
class WakeShape:
    """B-spline amplitude (D) and correction (c) families of wake age eta and span xi.

    ``control[name]`` holds ``[ncp, ncp_span]`` control points of every family of the frame
    (``ncp_span = 1``: the paper's 1-D form in eta; > 1: tensor product in (eta, xi)).
    Cartesian (eq. 13.3): ``X = o + D o (f - o) + v_inf eta dt + c eta``; cylindrical about
    ``origin`` (hub) and ``axis`` (eq. 13.4): radial scale ``Dr``, axial drift ``ca`` (m per
    row) and swirl ``cpsi`` (rad per row). ``free`` names the families an optimiser may change
    (default :func:`default_free`); the first eta-row of a D family is held at 1 so that the
    wake stays attached.
    ``harmonics`` K > 0 adds harmonic parts in the shed phase ``tau = t - eta dt`` to every
    family (eq. 13.8): ``F = F_0 + sum_k F_ck cos(k w tau) + F_sk sin(k w tau)``, named
    ``<F>_c<k>`` and ``<F>_s<k>``: the paper's families scale the trailing-edge history, so
    they cannot follow a wake deformation a quarter period out of phase with it (on a plunging
    wing two thirds of the prescribed-wake residual).
    """

    control: dict = field(default_factory=dict)
    origin: tuple = (0.0, 0.0, 0.0)
    axis: tuple = (0.0, 0.0, 1.0)
    frame: str = "cartesian"
    free: tuple = ()
    ncp: int = 8
    ncp_span: int = 1
    degree: int = 3
    cluster: float = 1.0
    harmonics: int = 0

    @classmethod
    def prescribed(cls, frame="cartesian", free=None, ncp=8, ncp_span=1, degree=None,
                   cluster=1.0, origin=(0.0, 0.0, 0.0), axis=(0.0, 0.0, 1.0), harmonics=0):
        """D = 1, c = 0 (and every harmonic part 0): the prescribed wake, as a start.
        ``degree`` of the B-splines in wake age: default cubic, or ``ncp - 1`` if fewer than
        four control points; a degree given must lie in 1..ncp - 1."""
        if degree is None:
            degree = min(3, ncp - 1) if isinstance(ncp, int) and ncp >= 2 else 3
        # every field but the families checked first (the default families need the frame)
        probe = cls({}, origin, axis, frame, (), ncp, ncp_span, degree, cluster, harmonics)
        probe.validate(controls=False)
        free = tuple(default_free(frame, harmonics) if free is None else free)
        ctrl = {n: jnp.full((ncp, ncp_span), reference_value(n))
                for n in family_names(frame, harmonics)}
        return replace(probe, control=ctrl, origin=tuple(origin), axis=tuple(axis),
                       free=free, cluster=float(cluster)).validate()

    def validate(self, controls=True):
        """The one check of every field (``prescribed`` and :meth:`Case.validate` call it):
        frame, control points (>= 2; span >= 1), harmonics >= 0, degree in 1..ncp - 1,
        knot clustering finite >= 0, origin and axis 3-vectors, the free families named once
        each from the frame's, and (``controls``) every family's control points an array
        ``[ncp, ncp_span]``; returns self or raises :class:`~fduvlm.FduvlmInputError`."""
        check_choice("wake.frame", self.frame, FAMILIES)
        ncp = check_int("wake.control_points", self.ncp, 2)
        check_int("wake.control_points_span", self.ncp_span, 1)
        check_int("wake.harmonics", self.harmonics, 0)
        degree = check_int("wake.degree", self.degree, 1)
        if degree > ncp - 1:
            raise FduvlmInputError("wake.degree", degree,
                                   f"must be at most control_points - 1 = {ncp - 1} (a B-spline "
                                   f"of {ncp} control points has degree <= {ncp - 1}); lower "
                                   "the degree or add control points")
        check_positive("wake.knot_clustering", self.cluster, allow_zero=True)
        check_vector3("wake.origin", self.origin)
        check_vector3("wake.axis", self.axis, nonzero=True)
        names = family_names(self.frame, self.harmonics)
        free = self.free
        if not isinstance(free, tuple):
            raise FduvlmInputError("wake.families", free, "must be a tuple of family names")
        for n in free:
            check_choice("wake.families", n, names)
        twice = sorted({n for n in free if free.count(n) > 1})
        if twice:
            raise FduvlmInputError("wake.families", list(free),
                                   f"lists {', '.join(twice)} more than once; name each family "
                                   "once")
        if controls:
            if not isinstance(self.control, dict):
                raise FduvlmInputError("wake_shape.control", self.control,
                                       "must be a dict {family: control points}")
            for n in names:
                c = self.control.get(n)
                if c is None or tuple(np.shape(c)) != (ncp, self.ncp_span):
                    raise FduvlmInputError(f"wake_shape.control[{n!r}]", c,
                                           f"must be an array [{ncp}, {self.ncp_span}]")
        return self

    def families(self):
        """The family names of this frame (and harmonics), e.g. ``Dx, Dy, Dz``."""
        return family_names(self.frame, self.harmonics)

    def at_time(self, fam, tau, omega):
        """Base families at shed time ``tau`` from their harmonic parts (eq. 13.8)."""
        if self.harmonics == 0:
            return fam
        out = {}
        for b in FAMILIES[self.frame]:
            v = fam[b]
            for k in range(1, self.harmonics + 1):
                v = (v + fam[f"{b}_c{k}"] * jnp.cos(k * omega * tau)
                     + fam[f"{b}_s{k}"] * jnp.sin(k * omega * tau))
            out[b] = v
        return out

    # design vector ---------------------------------------------------------------------
    def _free_slices(self, name):
        return (slice(1, None) if name.startswith("D") else slice(None)), slice(None)

    def free_vector(self):
        """The free control points (the families in ``free``) as one flat vector."""
        parts = [self.control[n][self._free_slices(n)].reshape(-1) for n in self.free]
        return jnp.concatenate(parts) if parts else jnp.zeros(0)

    def with_free_vector(self, x):
        """A copy with the free control points set from the flat vector ``x``."""
        ctrl = dict(self.control)
        off = 0
        for n in self.free:
            sl = self._free_slices(n)
            cur = ctrl[n]
            size = cur[sl].size
            ctrl[n] = cur.at[sl].set(x[off:off + size].reshape(cur[sl].shape))
            off += size
        return replace(self, control=ctrl)

    def n_free(self):
        """How many free control points (the length of :meth:`free_vector`)."""
        return int(self.free_vector().shape[0])

    # evaluation ------------------------------------------------------------------------
    def values(self, nw: int, ns: int):
        """Per family: value and eta-derivative (per row) at the nodes, ``[nw+1, ns+1]``."""
        eta = np.arange(nw + 1) / nw
        Be, dBe = basis(eta, self.ncp, self.degree, self.cluster)
        Bs, _ = basis(np.arange(ns + 1) / ns, self.ncp_span, self.degree, 0.0)
        Be, dBe, Bs = jnp.asarray(Be), jnp.asarray(dBe / nw), jnp.asarray(Bs)
        return {n: (Be @ P @ Bs.T, dBe @ P @ Bs.T) for n, P in self.control.items()}

    def transform(self, q, fam, eta):
        """Shaped offset from ``o`` of trailing-edge offsets ``q = f - o`` (eq. 13.3-13.4)."""
        if self.frame == "cartesian":
            D = jnp.stack([fam["Dx"], fam["Dy"], fam["Dz"]], -1)
            c = jnp.stack([fam["cx"], fam["cy"], fam["cz"]], -1)
            return D * q + c * eta[..., None]
        e3 = jnp.asarray(self.axis, dtype=float)
        e3 = e3 / jnp.linalg.norm(e3)
        qa = jnp.sum(q * e3, axis=-1, keepdims=True)
        qp = q - qa * e3
        rot = rotate(fam["Dr"][..., None] * qp, e3, (fam["cpsi"] * eta)[..., None])
        return rot + (qa + (fam["ca"] * eta)[..., None]) * e3


def shaped_wake(surface, shape: WakeShape, times, dt, nw: int, omega, v_inf):
    """Wake nodes ``[M, nw+1, ns+1, 3]`` of eq. 13.3/13.4 and the marker velocity
    ``U = dX/dt + (1/dt) dX/deta`` (eq. 13.5), by forward-mode autodiff in (eta, t) with the
    families expanded to first order about each node row."""
    ns = surface.ns
    vals = shape.values(nw, ns)
    eta = jnp.arange(nw + 1, dtype=float)
    o = jnp.asarray(shape.origin, dtype=float)
    v = jnp.asarray(v_inf, dtype=float)

    def nodes(ec, t):
        f = jax.vmap(lambda e: trailing_edge(surface, t - e * dt, omega))(ec)  # [nw+1, ns+1, 3]
        fam = {n: val + der * (ec - eta)[:, None] for n, (val, der) in vals.items()}
        fam = shape.at_time(fam, (t - ec * dt)[:, None], omega)  # shed phase (13.8)
        ecb = jnp.broadcast_to(ec[:, None], (nw + 1, ns + 1))
        return o + shape.transform(f - o, fam, ecb) + (ec * dt)[:, None, None] * v

    def one(t):
        return jax.jvp(nodes, (eta, t), (jnp.full_like(eta, 1.0 / dt), jnp.ones_like(t)))

    return jax.vmap(one)(times)


def check_shape_for(shape, surfaces):
    if shape is None:
        return
    if not isinstance(shape, WakeShape):
        raise FduvlmInputError("wake_shape", shape, "must be a fduvlm WakeShape or None")
    shape.validate()
