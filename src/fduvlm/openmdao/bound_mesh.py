"""Stage 1: kinematics and the bound lattice at all 2N+1 instances (theory sec. 4-5)."""

from __future__ import annotations

from ..core.bound_mesh import bound_states
from ._base import ExplicitStage, sizes


class BoundMeshComp(ExplicitStage):
    """Bound ring lattice and its velocity at every instance from the design parameters.

    Inputs: the design parameters (units as declared).
    Outputs (M instances, Nn ring nodes, P rings):
    ``bound_nodes`` [M, Nn, 3] m, ``bound_nodes_dot`` [M, Nn, 3] m/s,
    ``colloc`` [M, P, 3] m, ``colloc_dot`` [M, P, 3] m/s, ``normal`` [M, P, 3],
    ``area`` [M, P] m**2, ``centroid`` [M, P, 3] m.
    """

    def setup(self):
        """Declare the parameter inputs and the bound-lattice outputs (shapes from the case)."""
        n = sizes(self.case)
        M, P, Nn = n["M"], n["P"], n["Nn"]
        self.add_parameter_inputs()
        self.add_output("bound_nodes", shape=(M, Nn, 3), units="m")
        self.add_output("bound_nodes_dot", shape=(M, Nn, 3), units="m/s")
        self.add_output("colloc", shape=(M, P, 3), units="m")
        self.add_output("colloc_dot", shape=(M, P, 3), units="m/s")
        self.add_output("normal", shape=(M, P, 3))
        self.add_output("area", shape=(M, P), units="m**2")
        self.add_output("centroid", shape=(M, P, 3), units="m")

    def primal(self, *params):
        """Bound lattice and its velocity at the instances for these parameter values
        (core: ``bound_mesh.bound_states``, theory sec. 4-5)."""
        case = self.case_with(params)
        geo, dot = bound_states(case, self.times(case))
        return (geo["nodes"], dot["nodes"], geo["colloc"], dot["colloc"], geo["normal"],
                geo["area"], geo["centroid"])
