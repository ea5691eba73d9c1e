"""Stage 4: the harmonic circulation solve as an implicit component (theory sec. 7)."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import openmdao.api as om

from ..core.solve import (
    apply_operator,
    factor,
    solve_factored,
    solve_factored_transpose,
)
from ..core.topology import case_topology
from ._base import CaseStage, sizes


class CirculationComp(CaseStage, om.ImplicitComponent):
    """Bound circulations of all instances at once.

    Inputs: ``A`` [M, P, P] 1/m, ``C`` [M, P, M, nte] 1/m, ``b`` [M, P] m/s.
    Output: ``gamma`` [M, P] m**2/s. Residual (eq. 7.3): ``R = A_i G_i + sum_m C_im G_m[te]
    - b_i``. ``solve_nonlinear`` is the Schur-complement direct solve; ``linearize`` keeps
    its factors, ``solve_linear`` applies them (fwd) or their transpose (rev, the adjoint,
    eq. 7.7), so no Krylov iterations are needed around this component.
    """

    def setup(self):
        """Declare ``A``, ``C``, ``b`` and ``gamma`` and jit the factorisation and solves."""
        n = sizes(self.case)
        M, P, nte = n["M"], n["P"], n["nte"]
        self.add_input("A", shape=(M, P, P), units="1/m")
        self.add_input("C", shape=(M, P, M, nte), units="1/m")
        self.add_input("b", shape=(M, P), units="m/s")
        self.add_output("gamma", shape=(M, P), units="m**2/s")
        te = jnp.asarray(self.te)
        self._factor = jax.jit(lambda A, C: factor(A, C, te))
        self._fwd = jax.jit(solve_factored)
        self._rev = jax.jit(solve_factored_transpose)
        self._factors = None

    @property
    def te(self):
        """Global indices of the trailing-edge rings ``[nte]`` (static)."""
        return case_topology(self.case).te

    def primal(self, A, C, b, gamma):
        """The residual of eq. 7.3, ``L(A, C) gamma - b``."""
        return apply_operator(A, C, jnp.asarray(self.te), gamma) - b

    def apply_nonlinear(self, inputs, outputs, residuals, discrete_inputs=None,
                        discrete_outputs=None):
        """Residual of eq. 7.3 at the current inputs and outputs."""
        x = tuple(inputs.values()) + tuple(outputs.values())
        residuals.set_vals(self._jax_fns()["primal"](*x))

    def apply_linear(self, inputs, outputs, d_inputs, d_outputs, d_residuals, mode):
        """The residual's jvp (fwd) or vjp (rev) at the current point, jitted."""
        x = tuple(inputs.values()) + tuple(outputs.values())
        if mode == "fwd":
            dx = tuple(d_inputs.values()) + tuple(d_outputs.values())
            d_residuals.set_vals(self._products(None, x, mode, tangents=dx))
        else:
            key = (inputs.get_hash(), outputs.get_hash())
            d = self._products(key, x, mode, cotangents=tuple(d_residuals.values()))
            d_inputs.set_vals(d[:3])
            d_outputs.set_vals(d[3:])

    def _factors_for(self, inputs):
        key = inputs.get_hash()
        if self._factors is None or self._factors[0] != key:
            self._factors = (key, self._factor(inputs["A"], inputs["C"]))
        return self._factors[1]

    def solve_nonlinear(self, inputs, outputs):
        """``gamma`` by the direct Schur-complement solve (eq. 7.4-7.6)."""
        # the same Schur-complement solve as core.solve.harmonic_solve; its factors are kept
        # for linearize / solve_linear at this point
        outputs["gamma"] = self._fwd(self._factors_for(inputs), inputs["b"])

    def linearize(self, inputs, outputs, jacobian):
        """Factorise at this point (kept for :meth:`solve_linear`)."""
        self._factors_for(inputs)

    def solve_linear(self, d_outputs, d_residuals, mode):
        """Apply the kept factors (fwd) or their transpose (rev: the adjoint, eq. 7.7)."""
        if mode == "fwd":
            d_outputs["gamma"] = self._fwd(self._factors[1], d_residuals["gamma"])
        else:
            d_residuals["gamma"] = self._rev(self._factors[1], d_outputs["gamma"])
