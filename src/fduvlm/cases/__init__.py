"""Ready cases and the case-file reader."""

from .builders import (
    default_wake,
    pitching_wing_case,
    plunging_wing_case,
    rotor_case,
    rotor_surfaces,
    steady_wing_case,
    wing_reference,
)
from .casefile import BUILTIN, builtin_case_path, load_case, parse_case

__all__ = [
    "default_wake", "pitching_wing_case", "plunging_wing_case", "rotor_case", "rotor_surfaces",
    "steady_wing_case", "wing_reference", "load_case", "parse_case", "BUILTIN",
    "builtin_case_path",
]
