"""Stage 6: the force-free wake residual and objective (theory eq. 13.5-13.6)."""

from __future__ import annotations

import jax.numpy as jnp

from ..core.residual import residual_at, residual_terms, row_weights
from ..core.topology import case_topology
from ..core.uvlm import shed_circulation
from ..core.wake_geometry import shed_weights
from ._base import ExplicitStage, shaped, sizes, split


class WakeResidualComp(ExplicitStage):
    """Wake-node residual ``r = U - v_inf - v_ind`` and the dimensionless objective J.

    Option ``regularization``: the paper's r1..r6 as ``{family: weight}``.
    Inputs: ``gamma`` [M, P] m**2/s, ``bound_nodes`` [M, Nn, 3] m, ``wake_nodes`` and
    ``wake_velocity`` [M, Nw, 3] m and m/s, ``wake_cp`` [n_free] (if the wake is shaped),
    design parameters.
    Outputs: ``wake_residual`` [M, Nw, 3] m/s, the weighted residual ``w_eta r`` (zero on
    the truncated last node row, eq. 13.6), ``wake_objective`` [1].
    """

    def initialize(self):
        """Options: the case, its parameters and the ``regularization`` weights."""
        super().initialize()
        self.options.declare("regularization", default=None, types=(dict, type(None)),
                             recordable=False, desc="{family: weight}, the paper's r1..r6")

    def setup(self):
        """Declare the lattice, wake and circulation inputs and the residual and
        objective outputs."""
        n = sizes(self.case)
        M, P, Nn, Nw = n["M"], n["P"], n["Nn"], n["Nw"]
        self._shaped = shaped(self.case)
        self.add_input("gamma", shape=(M, P), units="m**2/s")
        self.add_input("bound_nodes", shape=(M, Nn, 3), units="m")
        self.add_input("wake_nodes", shape=(M, Nw, 3), units="m")
        self.add_input("wake_velocity", shape=(M, Nw, 3), units="m/s")
        if self._shaped:
            self.add_input("wake_cp", val=self.case.wake_shape.free_vector())
        self.add_parameter_inputs()
        self.add_output("wake_residual", shape=(M, Nw, 3), units="m/s")
        self.add_output("wake_objective", shape=(1,))

    def primal(self, *args):
        """Wake-node residual and the dimensionless objective J (eq. 13.6-13.6a)."""
        stage, params = split(args, self.n_params)
        G, nodes, X, U = stage[:4]
        case = self.case_with(params, stage[4] if self._shaped else None)
        te = case_topology(case).te
        Gw = shed_circulation(shed_weights(case, self.times(case)), G, te)
        r = residual_at(case, X, U, nodes, G, Gw.reshape(G.shape[0], -1))
        J = jnp.sum(residual_terms(case, r, self.options["regularization"]) ** 2)
        return row_weights(case)[None, :, None] * r, J.reshape(1)
