"""Stage 5: Kutta-Joukowski loads and coefficients (theory sec. 8)."""

from __future__ import annotations

from ..core import harmonic
from ..core.loads import ROTOR_COEFFICIENTS, WING_COEFFICIENTS, performance_figures
from ..core.topology import case_topology
from ..core.uvlm import loads
from ..core.wake_geometry import shed_weights
from ._base import ExplicitStage, sizes, split


def coefficient_names(case):
    return WING_COEFFICIENTS + (ROTOR_COEFFICIENTS if case.rotor is not None else ())


def performance_names(case):
    """The performance outputs (eq. 8.8): a rotor's figure of merit and climb efficiency,
    a moving wing's propulsive efficiency, none for a steady wing."""
    if case.rotor is not None:
        return ("figure_of_merit", "climb_efficiency")
    return ("propulsive_efficiency",) if case.moving else ()


def add_load_outputs(comp, M):
    """Declare the load outputs of ``comp`` (shared by LoadsComp and SolveComp)."""
    comp.add_output("force", shape=(M, 3), units="N")
    comp.add_output("moment", shape=(M, 3), units="N*m")
    for k in coefficient_names(comp.case):
        comp.add_output(k, shape=(M,))
    for k in coefficient_names(comp.case):
        comp.add_output(f"{k}_mean", shape=(1,))
    for k in performance_names(comp.case):
        comp.add_output(k, shape=(1,))


def load_values(case, force, moment, coef):
    """The values of :func:`add_load_outputs`' outputs, in order."""
    names = coefficient_names(case)
    means = {k: harmonic.to_fourier(coef[k], case.harmonics)[:1] for k in names}
    perf = performance_figures(case, means)
    return (force, moment, *(coef[k] for k in names), *(means[k] for k in names),
            *(perf[k] for k in performance_names(case)))


class LoadsComp(ExplicitStage):
    """Forces, moments and coefficients at every instance and their period means.

    Inputs: ``gamma`` [M, P] m**2/s, ``bound_nodes`` [M, Nn, 3] m, ``bound_nodes_dot``
    [M, Nn, 3] m/s, ``normal`` [M, P, 3], ``area`` [M, P] m**2, ``centroid`` [M, P, 3] m,
    ``wake_nodes`` [M, Nw, 3] m, design parameters.
    Outputs: ``force`` [M, 3] N, ``moment`` [M, 3] N*m (about ``reference.point``), and for
    each of CL, CD, CY, Cm, CPin (input power, eq. 8.7; and CT, CQ, CP for a rotor)
    ``<name>`` [M] at the instances and ``<name>_mean`` [1], the period mean (the 0th
    Fourier coefficient, as in the core); the performance figures of the means (eq. 8.8)
    ``figure_of_merit`` and ``climb_efficiency`` [1] for a rotor, ``propulsive_efficiency``
    [1] for a moving wing.
    """

    def setup(self):
        """Declare the lattice, wake and circulation inputs and the force, moment and
        coefficient outputs (per instance and period means)."""
        n = sizes(self.case)
        M, P, Nn, Nw = n["M"], n["P"], n["Nn"], n["Nw"]
        self.add_input("gamma", shape=(M, P), units="m**2/s")
        self.add_input("bound_nodes", shape=(M, Nn, 3), units="m")
        self.add_input("bound_nodes_dot", shape=(M, Nn, 3), units="m/s")
        self.add_input("normal", shape=(M, P, 3))
        self.add_input("area", shape=(M, P), units="m**2")
        self.add_input("centroid", shape=(M, P, 3), units="m")
        self.add_input("wake_nodes", shape=(M, Nw, 3), units="m")
        self.add_parameter_inputs()
        add_load_outputs(self, M)

    def primal(self, *args):
        """Loads and coefficients of the solved circulation (eq. 8.1-8.7)."""
        (G, nodes, nodes_dot, normal, area, centroid, wake), params = split(args, self.n_params)
        case = self.case_with(params)
        top = case_topology(case)
        geo = dict(nodes=nodes, normal=normal, area=area, centroid=centroid)
        W = shed_weights(case, self.times(case))
        _, force, moment, coef = loads(case, top, geo, dict(nodes=nodes_dot), wake, W, G)
        return load_values(case, force, moment, coef)
