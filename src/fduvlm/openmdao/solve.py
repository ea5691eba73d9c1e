"""The whole solve as one OpenMDAO stage: for cases the staged chain cannot hold, such as a
rotor whose wake carries its own inflow (theory sec. 15: the wake is built for the thrust it
produces, a root found inside the core's solve)."""

from __future__ import annotations

import warnings

import openmdao.api as om

from ..core.inflow import has_thrust_root
from ..core.topology import case_topology
from ..core.uvlm import solve_case
from ..core.wake_geometry import wake_grids, wake_length
from ._base import ExplicitStage
from .loads import add_load_outputs, load_values


class SolveComp(ExplicitStage):
    """:func:`fduvlm.solve_case` of the case with the design parameters set.

    Inputs: the design parameters. Outputs as :class:`LoadsComp`'s: ``force`` [M, 3] N,
    ``moment`` [M, 3] N*m, each coefficient at the instances and ``<name>_mean`` [1]; and
    ``wake_thrust`` [1], the thrust coefficient the rotor's inflow wake was built for (eq.
    15.5; 0 for the freestream wake), ``wake_length`` [1] m, the distance from its first
    node row to its last (eq. 6.2b), and ``wake_feedback`` [1], ``dC_T/dc`` at the thrust
    root (eq. 15.5b; no derivative). Derivatives are the core's: the implicit function
    theorem through the circulation solve (7.7) and the wake's thrust root (15.5).

    A rotor on an inflow wake that the model cannot represent -- no positive thrust, a
    spurious thrust root (``|dC_T/dc| >= 1``, eq. 15.5b) or a wake too short to mean
    anything (eq. 15.5a): the rules of :func:`fduvlm.solve` -- raises
    :class:`openmdao.api.AnalysisError` from ``compute``, so that a driver sees a failed point
    instead of a spurious root and its derivative; ``fduvlm.solve``'s warnings (a sensitive
    root, a short wake, a root that stopped short) are warned here too.
    """

    def setup(self):
        """Declare the parameter inputs and the load outputs."""
        self.add_parameter_inputs()
        add_load_outputs(self, self.case.n_instances)
        self.add_output("wake_thrust", shape=(1,))
        self.add_output("wake_length", shape=(1,), units="m")
        self.add_output("wake_feedback", shape=(1,))

    def primal(self, *params):
        """The solve (theory sec. 7-8, 15) and its coefficients."""
        case = self.case_with(params)
        sol = solve_case(case)
        return (*load_values(case, sol.force, sol.moment, sol.coefficients),
                sol.wake_thrust.reshape(1),
                wake_length(wake_grids(case_topology(case), sol.wake_nodes)).reshape(1),
                sol.wake_feedback.reshape(1))

    def compute(self, inputs, outputs, discrete_inputs=None, discrete_outputs=None):
        """The solve's outputs; an inflow wake the model cannot represent raises
        :class:`openmdao.api.AnalysisError` (eq. 15.5a)."""
        super().compute(inputs, outputs, discrete_inputs, discrete_outputs)
        from ..api import inflow_refusal, inflow_stage_notes

        if has_thrust_root(self.case):
            ct, c = outputs["CT_mean"][0], outputs["wake_thrust"][0]
            L, fb = outputs["wake_length"][0], outputs["wake_feedback"][0]
            why = inflow_refusal(self.case, ct, L, fb)
            if why:
                raise om.AnalysisError(f"{self.pathname}: {why}")
            for note in inflow_stage_notes(self.case, ct, c, L, fb):
                warnings.warn(f"{self.pathname}: {note}", RuntimeWarning, stacklevel=2)
