"""The built-in case files (no JAX: the CLI lists them without importing the solver)."""

from __future__ import annotations

from importlib import resources
from pathlib import Path

BUILTIN = {
    "plunging_wing": "plunging_wing.toml",
    "pitching_wing": "pitching_wing.toml",
    "steady_wing": "steady_wing.toml",
    "elliptic_wing": "elliptic_wing.toml",
    "rotor": "rotor.toml",
}


def builtin_case_path(name: str) -> Path:
    """Path of the built-in case file ``name`` (one of :data:`BUILTIN`)."""
    from ..errors import check_choice

    check_choice("example", name, BUILTIN)
    return Path(str(resources.files("fduvlm.cases") / "data" / BUILTIN[name]))
