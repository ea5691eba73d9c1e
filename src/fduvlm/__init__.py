"""fduvlm: a frequency-domain-inspired unsteady vortex lattice method with exact gradients.

The public names below are loaded on first use (PEP 562), so that ``fduvlm --help``, the
list of examples and the case-file reader start without importing JAX. Importing anything
that computes turns on JAX's float64 mode and the persistent compilation cache
(:mod:`fduvlm._jaxsetup`); so does ``import fduvlm`` itself, through ``JAX_ENABLE_X64``, for
JAX arrays a user makes before the first solve.
"""

import os as _os
import sys as _sys

if "jax" in _sys.modules:  # already imported: switch it now
    _sys.modules["jax"].config.update("jax_enable_x64", True)
else:  # imported later (by the user or by fduvlm): float64 from the start
    _os.environ.setdefault("JAX_ENABLE_X64", "1")

_NAMES = {
    "solve": "api", "Results": "api",
    "Case": "core.case", "Flow": "core.case", "Reference": "core.case",
    "RotorReference": "core.case", "Surface": "core.case",
    "Geometry": "core.geometry", "MeshGeometry": "core.geometry",
    "RotorBlade": "core.geometry", "Wing": "core.geometry",
    "Compose": "core.kinematics", "Motion": "core.kinematics", "Pitch": "core.kinematics",
    "Plunge": "core.kinematics",
    "Rotation": "core.kinematics", "Sampled": "core.kinematics", "Steady": "core.kinematics",
    "UserMotion": "core.kinematics", "plunge_pitch": "core.kinematics",
    "Solution": "core.uvlm", "solve_case": "core.uvlm",
    "FduvlmInputError": "errors",
    "WakeShape": "core.wake", "solve_free": "freewake", "optimize_wake": "forcefree",
    "wake_objective": "core.residual:objective", "march": "reference", "march_results": "reference",
    "Parameter": "parameters",
}

__all__ = [
    "Case", "Flow", "Reference", "RotorReference", "Surface", "Wing", "RotorBlade",
    "Geometry", "MeshGeometry", "Motion", "Steady", "Plunge", "Pitch", "Rotation", "Compose",
    "Sampled", "UserMotion", "plunge_pitch", "Solution", "solve_case", "solve", "Results",
    "FduvlmInputError", "WakeShape", "solve_free", "optimize_wake", "wake_objective", "march",
    "march_results", "Parameter", "__version__",
]


def _version():
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("fduvlm")
    except PackageNotFoundError:  # pragma: no cover - a source tree without metadata
        return "unknown"


from ._lazy import lazy_names as _lazy_names  # noqa: E402

_getattr, __dir__ = _lazy_names(__name__, _NAMES, globals())


def __getattr__(name):
    if name == "__version__":
        v = globals()["__version__"] = _version()
        return v
    return _getattr(name)
