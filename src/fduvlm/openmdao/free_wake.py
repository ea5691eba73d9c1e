"""Stage 2 (free wake): the periodic free wake as the root of the convection residual
(theory sec. 14), in place of the prescribed or B-spline wake geometry."""

from __future__ import annotations

import jax.numpy as jnp

from ..core.freewake import (
    DEFAULT_METHOD,
    METHODS,
    extended,
    extended_nodes,
    full_nodes,
    solve_wake,
)
from ._base import ExplicitStage, sizes


class FreeWakeComp(ExplicitStage):
    """Wake nodes of the converged periodic free wake (eq. 14.1) at every instance.

    Inputs: the design parameters (the trailing-edge history, the circulation and the induced
    velocities depend on them). Outputs: ``wake_nodes`` [M, Nw, 3] m, the root of eq. 14.1,
    and ``free_wake_residual`` [1], its final relative residual (eq. 14.3; compare with
    ``tolerance`` to see whether it converged). Options ``solver`` ("anderson" or "newton"),
    ``tolerance``, ``max_iterations``. Derivatives by the implicit function theorem (14.6):
    one GMRES solve per product, never through the iterations.
    """

    def initialize(self):
        """Options: the case, its parameters, and the free-wake ``solver``, ``tolerance``
        and ``max_iterations`` (:func:`fduvlm.freewake.solve_free`)."""
        super().initialize()
        self.options.declare("solver", default=DEFAULT_METHOD, values=METHODS)
        self.options.declare("tolerance", default=1e-10, types=float)
        self.options.declare("max_iterations", default=None, types=(int, type(None)))
        self.options.declare("far_rows", default=0, types=int, lower=0)

    def setup(self):
        """Declare the parameter inputs and ``wake_nodes`` [M, Nw, 3] (m) and the
        relative residual reached."""
        from ..core.freewake import free_case

        self.options["case"] = free_case(self.options["case"])  # no inflow model, far rows
        n = sizes(extended(self.case, self.options["far_rows"]))
        self.add_parameter_inputs()
        self.add_output("wake_nodes", shape=(n["M"], n["Nw"], 3), units="m")
        self.add_output("free_wake_residual", shape=(1,))

    def get_self_statics(self):
        """Static values of the jitted compute (the case and the solver options)."""
        o = self.options
        return super().get_self_statics() + (o["solver"], o["tolerance"], o["max_iterations"],
                                             o["far_rows"])

    def primal(self, *params):
        """Wake nodes of the converged periodic free wake (eq. 14.1) for these
        parameters; derivatives by the implicit function theorem (eq. 14.6)."""
        o = self.options
        case = self.case_with(params)
        Y, rep = solve_wake(case, method=o["solver"], tol=o["tolerance"],
                            maxiter=o["max_iterations"], far_rows=o["far_rows"])
        X = extended_nodes(case, full_nodes(case, self.times(case), Y), o["far_rows"])
        return X, jnp.reshape(rep["residual"], (1,))
