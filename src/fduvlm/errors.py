"""Input validation: every bad input raises :class:`FduvlmInputError` naming the
argument, the value received and what is allowed."""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np


class FduvlmInputError(ValueError):
    """A user input is invalid. The message names the argument, the value and the fix."""

    def __init__(self, name: str, value, allowed: str):
        self.name = name
        self.value = value
        self.allowed = allowed
        super().__init__(f"invalid {name} = {value!r}: {allowed}")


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

