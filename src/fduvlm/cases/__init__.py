"""Ready cases and the case-file reader (loaded on first use: listing the built-in cases
imports no JAX)."""

from importlib import import_module as _import_module

_NAMES = {
    "default_wake": "builders", "pitching_wing_case": "builders",
    "plunging_wing_case": "builders", "rotor_case": "builders", "rotor_surfaces": "builders",
    "steady_wing_case": "builders", "wing_reference": "builders",
    "load_case": "casefile", "parse_case": "casefile",
    "BUILTIN": "builtin", "builtin_case_path": "builtin",
}

__all__ = list(_NAMES)


def __getattr__(name):
    mod = _NAMES.get(name)
    if mod is None:
        raise AttributeError(f"module 'fduvlm.cases' has no attribute {name!r}")
    value = getattr(_import_module(f".{mod}", __name__), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(__all__))
