"""The whole solve as one OpenMDAO stage: for cases the staged chain cannot hold, such as a
rotor whose wake carries its own inflow (theory sec. 15: the wake is built for the thrust it
produces, a root found inside the core's solve)."""

from __future__ import annotations

from ..core.uvlm import solve_case
from ._base import ExplicitStage
from .loads import add_load_outputs, load_values


class SolveComp(ExplicitStage):
    """:func:`fduvlm.solve_case` of the case with the design parameters set.

    Inputs: the design parameters. Outputs as :class:`LoadsComp`'s: ``force`` [M, 3] N,
    ``moment`` [M, 3] N*m, each coefficient at the instances and ``<name>_mean`` [1]; and
    ``wake_thrust`` [1], the thrust coefficient the rotor's inflow wake was built for (eq.
    15.5; 0 for the freestream wake). Derivatives are the core's: the implicit function
    theorem through the circulation solve (7.7) and the wake's thrust root (15.5).
    """

    def setup(self):
        """Declare the parameter inputs and the load outputs."""
        self.add_parameter_inputs()
        add_load_outputs(self, self.case.n_instances)
        self.add_output("wake_thrust", shape=(1,))

    def primal(self, *params):
        """The solve (theory sec. 7-8, 15) and its coefficients."""
        case = self.case_with(params)
        sol = solve_case(case)
        return (*load_values(case, sol.force, sol.moment, sol.coefficients),
                sol.wake_thrust.reshape(1))
