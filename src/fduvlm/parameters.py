"""Named design parameters of a case: which float leaves of a :class:`~fduvlm.Case` an
outside optimiser (OpenMDAO, casadi) may set, with their units.

A :class:`Parameter` names a leaf by a path into the case, e.g. ``"omega"``,
``"flow.density"``, ``"surfaces[*].geometry.pitch"`` (every surface: all blades of a rotor
share it), ``"surfaces[0].geometry.twist"`` or ``"surfaces[*].motion.amplitude"``. Setting
parameters rebuilds the immutable case with traced values in those leaves, so the whole core
stays differentiable in them. No physics here.
"""

from __future__ import annotations

import dataclasses
import re
from dataclasses import dataclass

import jax.numpy as jnp
import numpy as np

from .errors import FduvlmInputError

_PART = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*)(?:\[(\*|\d+)\])?$")


@dataclass(frozen=True)
class Parameter:
    """A design parameter: ``name`` (the variable name outside), ``path`` into the case,
    ``units`` (an OpenMDAO unit string or None), ``shape`` of the leaf (``()`` scalar,
    ``(3,)`` a vector such as ``flow.velocity``)."""

    name: str
    path: str
    units: str | None = None
    shape: tuple = ()

    def validate(self):
        """Check the name (a Python identifier: it names an OpenMDAO input), the path (a
        string; where it leads is checked against a case by :func:`check`), the units (None
        or a unit OpenMDAO knows, where OpenMDAO is installed) and the shape (a tuple of
        positive integers); returns self or raises :class:`~fduvlm.FduvlmInputError`."""
        if not isinstance(self.name, str) or not self.name.isidentifier():
            raise FduvlmInputError("parameter.name", self.name,
                                   "must be a Python identifier (it names an OpenMDAO input)")
        if not isinstance(self.path, str) or not self.path:
            raise FduvlmInputError("parameter.path", self.path, "must be a path into the case, "
                                   "e.g. 'surfaces[0].geometry.twist'")
        if self.units is not None:
            if not isinstance(self.units, str):
                raise FduvlmInputError("parameter.units", self.units,
                                       "must be an OpenMDAO unit string or None")
            try:
                from openmdao.utils.units import valid_units
            except ImportError:  # pragma: no cover - without OpenMDAO units are not used
                valid_units = None
            if valid_units is not None and not valid_units(self.units):
                raise FduvlmInputError("parameter.units", self.units,
                                       "must be a unit OpenMDAO knows ('rad', 'deg', 'm', "
                                       "'m/s', 'rad/s', ...) or None")
        if not (isinstance(self.shape, tuple) and all(
                isinstance(n, int) and not isinstance(n, bool) and n > 0 for n in self.shape)):
            raise FduvlmInputError("parameter.shape", self.shape,
                                   "must be a tuple of positive integers (() for a scalar)")
        return self


# common parameters with their units (paths as the builders lay cases out)
def pitch(name="pitch"):
    """Collective pitch of every ``RotorBlade`` surface (rad)."""
    return Parameter(name, "surfaces[*].geometry.pitch", "rad")


def twist(name="twist"):
    """Linear twist of every surface, root to tip (rad)."""
    return Parameter(name, "surfaces[*].geometry.twist", "rad")


def chord(name="chord"):
    """Root chord of every ``RotorBlade`` surface (m)."""
    return Parameter(name, "surfaces[*].geometry.chord", "m")


def twist_distribution(n, name="twist_dist"):
    """Twist at ``n`` stations of every ``Wing`` surface (``Wing.twist_dist``, rad, added to
    the linear twist; the case's wings must carry a ``twist_dist`` of ``n`` values)."""
    return Parameter(name, "surfaces[*].geometry.twist_dist", "rad", (int(n),))


def chord_distribution(n, name="chord_dist"):
    """Chord factors at ``n`` stations of every ``Wing`` surface (``Wing.chord_dist``)."""
    return Parameter(name, "surfaces[*].geometry.chord_dist", None, (int(n),))


def dihedral_distribution(n, name="dihedral_dist"):
    """Dihedral at ``n`` stations of every ``Wing`` surface (``Wing.dihedral_dist``, rad,
    added to ``dihedral``)."""
    return Parameter(name, "surfaces[*].geometry.dihedral_dist", "rad", (int(n),))


def omega(name="omega"):
    """Angular frequency of the motion, or the rotor speed (rad/s)."""
    return Parameter(name, "omega", "rad/s")


def span(name="span"):
    """Span of wing surfaces (``Wing.span``)."""
    return Parameter(name, "surfaces[*].geometry.span", "m")


def amplitude(name="amplitude"):
    """Amplitude of a ``Plunge`` motion on every surface."""
    return Parameter(name, "surfaces[*].motion.amplitude", "m")


def incidence(name="incidence"):
    """Incidence (geometric angle of attack) of every ``Wing`` surface."""
    return Parameter(name, "surfaces[*].geometry.incidence", "rad")


def root_chord(name="root_chord"):
    """Root chord of every ``Wing`` surface (``chord`` is a rotor blade's)."""
    return Parameter(name, "surfaces[*].geometry.root_chord", "m")


def pitch_amplitude(name="pitch_amplitude", motion=None):
    """Amplitude of a ``Pitch`` motion on every surface (rad); ``motion`` k for the k-th
    motion of a ``Compose`` (as :func:`~fduvlm.plunge_pitch` builds: 0 pitch, 1 plunge)."""
    sub = "" if motion is None else f".motions[{int(motion)}]"
    return Parameter(name, f"surfaces[*].motion{sub}.amplitude", "rad")


def plunge_amplitude(name="plunge_amplitude", motion=None):
    """Amplitude of a ``Plunge`` motion on every surface (m); ``motion`` as in
    :func:`pitch_amplitude`."""
    sub = "" if motion is None else f".motions[{int(motion)}]"
    return Parameter(name, f"surfaces[*].motion{sub}.amplitude", "m")


def density(name="rho"):
    """Fluid density ``flow.density`` (kg/m^3)."""
    return Parameter(name, "flow.density", "kg/m**3")


def _parts(path):
    out = []
    for p in path.split("."):
        m = _PART.match(p)
        if m is None:
            raise FduvlmInputError("parameter.path", path,
                                   "dotted attribute names, each optionally indexed [i] or [*]")
        out.append((m.group(1), m.group(2)))
    return out


def _step(obj, part):
    """``(attribute value, selected indices or None)`` for one path part, checked."""
    attr, idx = part
    if not hasattr(obj, attr):
        names = ([f.name for f in dataclasses.fields(obj)] if dataclasses.is_dataclass(obj)
                 else [])
        raise FduvlmInputError("parameter.path", attr, f"an attribute of {type(obj).__name__}"
                               + (": one of " + ", ".join(names) if names else ""))
    v = getattr(obj, attr)
    if idx is None:
        return v, None
    if not isinstance(v, tuple):
        raise FduvlmInputError("parameter.path", attr, "only tuples may be indexed")
    sel = tuple(range(len(v))) if idx == "*" else (int(idx),)
    if not sel or any(i >= len(v) for i in sel):
        raise FduvlmInputError("parameter.path", f"{attr}[{idx}]", f"an index below {len(v)}")
    return v, sel


def _through(obj):
    """The whole geometry of a mirror-symmetric case's half (theory sec. 3.7): a path such
    as ``surfaces[0].geometry.twist`` names the same leaf with or without symmetry."""
    from .core.geometry import MirrorHalf

    return obj.full if isinstance(obj, MirrorHalf) else obj


def _get(obj, parts):
    if not parts:
        return obj
    v, sel = _step(_through(obj), parts[0])
    return _get(v if sel is None else v[sel[0]], parts[1:])


def _set(obj, parts, value):
    if _through(obj) is not obj:
        return dataclasses.replace(obj, full=_set(obj.full, parts, value))
    (attr, _), rest = parts[0], parts[1:]
    v, sel = _step(obj, parts[0])
    if sel is None:
        new = _set(v, rest, value) if rest else value
    else:
        new = tuple((_set(x, rest, value) if rest else value) if i in sel else x
                    for i, x in enumerate(v))
    return dataclasses.replace(obj, **{attr: new})


def value_of(case, param: Parameter):
    """The current value of ``param`` in ``case`` (numpy, shape ``param.shape``)."""
    parts = _parts(param.path)
    v = _get(case, parts)
    if v is None:
        raise FduvlmInputError(f"parameter {param.name!r}", param.path,
                               "a path to a float leaf of the case (this one is None)")
    owner = _through(_get(case, parts[:-1]))
    if parts[-1][0] in getattr(type(owner), "_static_fields", ()) or isinstance(v, bool | str):
        raise FduvlmInputError(f"parameter {param.name!r}", param.path,
                               "a path to a float leaf of the case (sizes, counts and options "
                               f"are static; this one holds {v!r})")
    try:
        a = np.asarray(v, dtype=float)
    except (TypeError, ValueError):
        raise FduvlmInputError(f"parameter {param.name!r}", param.path,
                               f"a path to a float leaf of the case, not a {type(v).__name__}"
                               ) from None
    if a.shape != tuple(param.shape):
        raise FduvlmInputError(f"parameter {param.name!r}.shape", param.shape,
                               f"the leaf's shape {a.shape}")
    return a


def apply(case, params, values):
    """``case`` with every ``params[i]`` set to ``values[i]`` (traced values allowed)."""
    for p, v in zip(params, values, strict=True):
        parts = _parts(p.path)
        v = jnp.reshape(v, p.shape)
        if isinstance(_get(case, parts), tuple):  # vectors are tuples of floats in a case
            v = tuple(v[i] for i in range(v.shape[0]))
        case = _set(case, parts, v)
    if any(p.path.startswith("surfaces") for p in params):  # motions may differ now (7.5a)
        case = dataclasses.replace(case, rigid_motion=None)
    return case


def check(case, params):
    """Validate names and paths; returns the initial values (list of numpy arrays)."""
    for p in params:
        if not isinstance(p, Parameter):
            raise FduvlmInputError("parameters", p, "fduvlm.parameters.Parameter entries")
        p.validate()
    names = [p.name for p in params]
    if len(set(names)) != len(names):
        raise FduvlmInputError("parameters", names, "distinct names")
    return [value_of(case, p) for p in params]
