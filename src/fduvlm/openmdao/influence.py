"""Stage 3: influence coefficients of all instances and the flow-tangency right-hand side
(theory eq. 7.1-7.2), vectorised over instances and chunked."""

from __future__ import annotations

from ..core.influence import influence, rhs
from ..core.topology import case_topology
from ..core.wake_geometry import shed_weights
from ._base import ExplicitStage, sizes, split


class InfluenceComp(ExplicitStage):
    """Bound AIC, folded wake influence and right-hand side.

    Inputs: ``bound_nodes`` [M, Nn, 3] m, ``colloc`` [M, P, 3] m, ``colloc_dot`` [M, P, 3]
    m/s, ``normal`` [M, P, 3], ``wake_nodes`` [M, Nw, 3] m, design parameters (through the
    shed weights W(omega, dt) and the freestream).
    Outputs: ``A`` [M, P, P] 1/m, ``C`` [M, P, M, nte] 1/m, ``b`` [M, P] m/s.
    Derivatives are matrix-free (jvp/vjp through the chunked Biot-Savart): a dense Jacobian of
    these matrix-building stages would cost O(size of A x inputs).
    """

    def setup(self):
        """Declare the lattice and wake inputs and the ``A``, ``C``, ``b`` outputs."""
        n = sizes(self.case)
        M, P, Nn, Nw, nte = n["M"], n["P"], n["Nn"], n["Nw"], n["nte"]
        self.add_input("bound_nodes", shape=(M, Nn, 3), units="m")
        self.add_input("colloc", shape=(M, P, 3), units="m")
        self.add_input("colloc_dot", shape=(M, P, 3), units="m/s")
        self.add_input("normal", shape=(M, P, 3))
        self.add_input("wake_nodes", shape=(M, Nw, 3), units="m")
        self.add_parameter_inputs()
        self.add_output("A", shape=(M, P, P), units="1/m")
        self.add_output("C", shape=(M, P, M, nte), units="1/m")
        self.add_output("b", shape=(M, P), units="m/s")

    def primal(self, *args):
        """Bound AIC, folded wake influence and right-hand side (eq. 7.1-7.2)."""
        (nodes, colloc, colloc_dot, normal, wake), params = split(args, self.n_params)
        case = self.case_with(params)
        geo = dict(nodes=nodes, colloc=colloc, normal=normal)
        W = shed_weights(case, self.times(case))
        A, C = influence(case, case_topology(case), geo, wake, W, share=False)  # [M, P, P]
        return A, C, rhs(case, geo, dict(colloc=colloc_dot))
