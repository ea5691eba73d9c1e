"""Ready cases and the case-file reader (loaded on first use: listing the built-in cases
imports no JAX)."""

from .._lazy import lazy_names as _lazy_names

_NAMES = {
    "default_wake": "builders", "pitching_wing_case": "builders",
    "plunging_wing_case": "builders", "rotor_case": "builders", "rotor_surfaces": "builders",
    "steady_wing_case": "builders", "wing_reference": "builders",
    "load_case": "casefile", "parse_case": "casefile",
    "BUILTIN": "builtin", "builtin_case_path": "builtin",
}

__all__ = list(_NAMES)


__getattr__, __dir__ = _lazy_names(__name__, _NAMES, globals())
