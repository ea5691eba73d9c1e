"""Input validation: every bad input raises :class:`FduvlmInputError` naming the
argument, the value received and what is allowed."""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

# The checks name an input by its case-file key; the Python names of the same input, added to
# the message so that a user of either finds their own (issue 13: the caller's terms).
_W, _B = "Wing", "RotorBlade"
PYTHON_NAMES = {
    "surface.name": "Surface.name, Wing.name, RotorBlade.name, MeshGeometry.name",
    "surface.span": f"{_W}.span", "surface.chord": f"{_W}.root_chord, {_B}.chord",
    "surface.tip_chord": f"{_W}.tip_chord, {_B}.tip_chord", "surface.sweep": f"{_W}.sweep",
    "surface.dihedral": f"{_W}.dihedral", "surface.twist": f"{_W}.twist, {_B}.twist",
    "surface.incidence": f"{_W}.incidence", "surface.origin": f"{_W}.origin",
    "surface.panels_chordwise": f"{_W}.nc, {_B}.nc", "surface.panels_spanwise":
    f"{_W}.ns, {_B}.ns", "surface.spacing": f"{_W}.spacing_span, {_B}.spacing_span",
    "surface.spacing_chordwise": f"{_W}.spacing_chord, {_B}.spacing_chord",
    "surface.planform": f"{_W}.planform", "surface.twist_dist": f"{_W}.twist_dist",
    "surface.chord_dist": f"{_W}.chord_dist", "surface.dihedral_dist": f"{_W}.dihedral_dist",
    "surface.dist_stations": f"{_W}.dist_stations", "surface.radius": f"{_B}.radius",
    "surface.root_cutout": f"{_B}.root_cutout", "surface.pitch": f"{_B}.pitch",
    "surface.pitch_axis": f"{_B}.pitch_axis", "surface.hub": f"{_B}.hub",
    "surface.axis": f"{_B}.axis", "surface.azimuth": f"{_B}.azimuth",
    "mesh points": "MeshGeometry.points", "mesh nc": "MeshGeometry.nc",
    "mesh ns": "MeshGeometry.ns", "flow.velocity": "Flow.velocity",
    "flow.density": "Flow.density", "reference.area": "Reference.area",
    "reference.chord": "Reference.chord", "reference.span": "Reference.span",
    "reference.point": "Reference.point", "reference.up": "Reference.up",
    "rotor.radius": "RotorReference.radius", "rotor.hub": "RotorReference.hub",
    "rotor.axis": "RotorReference.axis", "motion.omega": "Case.omega", "omega": "Case.omega",
    "surface.geometry": "Surface.geometry", "surface.motion": "Surface.motion",
    "solver.harmonics": "Case.harmonics", "wake.rows": "Case.wake_rows", "wake.dt": "Case.dt",
    "solver.core": "Case.core", "solver.core_radius": "Case.core_radius",
    "core_length": "Case.core_length", "memory_budget": "Case.memory_budget",
    "solver.devices": "Case.devices", "solver.precision": "Case.precision",
    "solver.symmetry": "Case.symmetry", "solver.wake_core": "Case.wake_core",
    "wake.inflow": "Case.inflow",
    "wake.far_rows": "Case.far_rows", "wake.far_step": "Case.far_step",
    "wake_shape": "Case.wake_shape", "surfaces": "Case.surfaces", "flow": "Case.flow",
    "reference": "Case.reference", "rotor": "Case.rotor",
    "motion.amplitude": "Plunge.amplitude, Pitch.amplitude",
    "motion.direction": "Plunge.direction", "motion.phase": "Plunge.phase, Pitch.phase",
    "motion.pivot": "Pitch.pivot", "motion.axis": "Pitch.axis, Rotation.axis",
    "motion.mean": "Pitch.mean", "motion.hub": "Rotation.hub",
    "motion.motions": "Compose.motions", "motion.samples": "Sampled.samples",
    "motion.N": "Sampled.N", "motion.fn": "UserMotion.fn",
}


class FduvlmInputError(ValueError):
    """A user input is invalid. The message names the argument (by its case-file key, with
    its Python names where they differ: :data:`PYTHON_NAMES`), the value and the fix."""

    def __init__(self, name: str, value, allowed: str):
        self.name = name
        self.value = value
        self.allowed = allowed
        py = PYTHON_NAMES.get(name.split("[")[0].split(" (")[0])
        tail = f" [Python: {py}]" if py else ""
        super().__init__(f"invalid {name} = {value!r}: {allowed}{tail}")


def _is_traced(x) -> bool:
    try:
        import jax

        return isinstance(x, jax.core.Tracer)
    except Exception:  # pragma: no cover
        return False


def _numeric(name: str, value):
    """``value`` as a float array; strings, booleans and other non-numbers are refused."""
    bad = (str, bytes, bool, np.bool_)
    if isinstance(value, bad) or (isinstance(value, (list, tuple))
                                  and any(isinstance(x, bad) for x in value)):
        raise FduvlmInputError(name, value, "must be a number (not a string or boolean)")
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise FduvlmInputError(name, value, "must be a number") from None
    if arr.dtype == object:  # pragma: no cover - ragged input
        raise FduvlmInputError(name, value, "must be a number")
    return arr


def check_finite(name: str, value):
    """Raise unless ``value`` (scalar or array) is numeric and finite. Traced values pass
    through."""
    if _is_traced(value):
        return value
    arr = _numeric(name, value)
    if not np.all(np.isfinite(arr)):
        raise FduvlmInputError(name, value, "must be finite (no NaN or inf)")
    return value


def check_scalar(name: str, value):
    """Raise unless ``value`` is one finite number (a 1-element array is not a scalar)."""
    check_finite(name, value)
    if not _is_traced(value) and np.ndim(value) != 0:
        raise FduvlmInputError(name, value, "must be a single number, not an array of shape "
                               f"{np.shape(value)}")
    return value


def check_positive(name: str, value, allow_zero: bool = False):
    check_scalar(name, value)
    if _is_traced(value):
        return value
    v = float(value)
    if (v < 0) if allow_zero else (v <= 0):
        raise FduvlmInputError(name, value, "must be >= 0" if allow_zero else "must be > 0")
    return value


def check_range(name: str, value, lo: float, hi: float, lo_open=False, hi_open=False):
    check_scalar(name, value)
    if _is_traced(value):
        return value
    v = float(value)
    bad = (v <= lo if lo_open else v < lo) or (v >= hi if hi_open else v > hi)
    if bad:
        lb = "(" if lo_open else "["
        rb = ")" if hi_open else "]"
        raise FduvlmInputError(name, value, f"must lie in {lb}{lo}, {hi}{rb}")
    return value


def check_angle(name: str, value, limit_deg: float):
    """Raise unless ``value`` (radians) is a finite scalar within +-``limit_deg`` degrees:
    beyond it the linear lattice (attached flow, small-angle wake) does not hold, and a value
    in degrees passed as radians lands there."""
    check_scalar(name, value)
    if _is_traced(value):
        return value
    v = float(value)
    if abs(v) > np.radians(limit_deg):
        raise FduvlmInputError(
            name, value, f"is {np.degrees(v):.4g} deg (the value is in radians): must lie "
            f"within +-{limit_deg:g} deg, the range of the linear lattice (degrees given as "
            "radians?)")
    return value


def check_int(name: str, value, minimum: int):
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        if isinstance(value, float) and value.is_integer():
            value = int(value)
        else:
            raise FduvlmInputError(name, value, f"must be an integer >= {minimum}")
    if value < minimum:
        raise FduvlmInputError(name, value, f"must be an integer >= {minimum}")
    return int(value)


def check_vector3(name: str, value, nonzero: bool = False):
    if _is_traced(value):
        if getattr(value, "shape", None) != (3,):
            raise FduvlmInputError(name, value, "must be 3 floats [x, y, z]")
        return value
    try:
        arr = _numeric(name, value)
    except FduvlmInputError:
        raise FduvlmInputError(name, value, "must be 3 floats [x, y, z]") from None
    if arr.shape != (3,):
        raise FduvlmInputError(name, value, "must be 3 floats [x, y, z]")
    check_finite(name, arr)
    if nonzero and float(np.linalg.norm(arr)) == 0.0:
        raise FduvlmInputError(name, value, "must be a non-zero vector")
    return value


def check_name(name: str, value):
    """A surface or case name (it labels results, plots and files): a non-empty string of at
    most 200 characters."""
    if not isinstance(value, str) or not value.strip() or len(value) > 200:
        raise FduvlmInputError(name, value, "must be a non-empty string of at most 200 "
                               "characters")
    return value


def check_choice(name: str, value, choices: Iterable[str]):
    choices = tuple(choices)
    if value not in choices:
        raise FduvlmInputError(name, value, "must be one of " + ", ".join(map(repr, choices)))
    return value


def finite_or_raise(name: str, arr):
    """Post-solve guard: a non-finite result is reported, never returned silently."""
    a = np.asarray(arr)
    if not np.all(np.isfinite(a)):
        n = int(np.sum(~np.isfinite(a)))
        raise FloatingPointError(
            f"{name}: {n} non-finite values in the solution; check the geometry for "
            "overlapping or degenerate panels and the vortex core size"
        )
    return arr

