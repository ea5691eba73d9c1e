"""OpenMDAO components of fduvlm: one stage of the core per component, chained by
:class:`UVLMGroup` (``pip install 'fduvlm[openmdao]'``). Thin adapters: every component calls
``fduvlm.core``."""

from ._base import sizes
from .bound_mesh import BoundMeshComp
from .circulation import CirculationComp
from .free_wake import FreeWakeComp
from .group import UVLMGroup
from .influence import InfluenceComp
from .loads import LoadsComp
from .multipoint import MultipointGroup
from .solve import SolveComp
from .wake_geometry import WakeGeometryComp
from .wake_residual import WakeResidualComp

__all__ = ["BoundMeshComp", "CirculationComp", "FreeWakeComp", "InfluenceComp", "LoadsComp",
           "MultipointGroup", "SolveComp", "UVLMGroup", "sizes", "WakeGeometryComp",
           "WakeResidualComp"]
