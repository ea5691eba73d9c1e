"""Stage 2: wake geometry from the B-spline control points (paper eq. 11, theory sec. 6, 13)."""

from __future__ import annotations

from ..core.wake_geometry import wake_nodes_and_velocity
from ._base import ExplicitStage, shaped, sizes


class WakeGeometryComp(ExplicitStage):
    """Wake nodes and marker velocities at every instance.

    Inputs: ``wake_cp`` [n_free] (the free control points of ``case.wake_shape``, in the
    order of :meth:`WakeShape.free_vector`; absent for a prescribed wake) and the design
    parameters (the trailing-edge history depends on them).
    Outputs: ``wake_nodes`` [M, Nw, 3] m, ``wake_velocity`` [M, Nw, 3] m/s
    (``U = dX/dt + (1/dt) dX/deta``, eq. 13.5).
    """

    def setup(self):
        """Declare the parameter (and wake control point) inputs and the wake node and
        marker velocity outputs."""
        n = sizes(self.case)
        self._shaped = shaped(self.case)
        if self._shaped:
            self.add_input("wake_cp", val=self.case.wake_shape.free_vector(),
                           desc="free wake control points")
        self.add_parameter_inputs()
        self.add_output("wake_nodes", shape=(n["M"], n["Nw"], 3), units="m")
        self.add_output("wake_velocity", shape=(n["M"], n["Nw"], 3), units="m/s")

    def primal(self, *args):
        """Wake nodes ``[M, Nw, 3]`` and marker velocities at the instances (eq. 6.1,
        13.3-13.5)."""
        cp, params = (args[0], args[1:]) if self._shaped else (None, args)
        case = self.case_with(params, cp)
        X, U = wake_nodes_and_velocity(case, self.times(case))
        return X, U
