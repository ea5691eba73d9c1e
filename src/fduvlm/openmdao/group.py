"""The whole pipeline as one OpenMDAO group, in algorithm order (theory sec. 4-8, 13)."""

from __future__ import annotations

import numpy as np
import openmdao.api as om

from .. import parameters as _params
from ..core.case import Case
from ._base import shaped
from .bound_mesh import BoundMeshComp
from .circulation import CirculationComp
from .free_wake import FreeWakeComp
from .influence import InfluenceComp
from .loads import LoadsComp
from .solve import SolveComp
from .wake_geometry import WakeGeometryComp
from .wake_residual import WakeResidualComp


class UVLMGroup(om.Group):
    """kinematics -> wake geometry -> influence -> circulation -> loads (-> wake residual).

    Options: ``case`` (a :class:`fduvlm.Case`; with a ``wake_shape`` whose free families
    become the input ``wake_cp``), ``parameters`` (design parameters, promoted inputs shared
    by every stage), ``force_free`` (add the wake residual stage; default: whenever the case
    has a wake shape), ``regularization`` and ``free_wake`` (the periodic free wake of theory
    sec. 14, :class:`FreeWakeComp`, in place of the wake geometry stage, with
    ``free_wake_options``: solver, tolerance, max_iterations, far_rows) and ``staged``: None
    (default) chains the stages where they can hold the case and otherwise -- a rotor whose wake
    carries its own inflow (theory sec. 15) -- uses one :class:`SolveComp` with the same
    load outputs; False always the one stage, True always the chain (refusing an inflow
    model). Every variable is promoted by its name; the linear solver is
    :class:`om.LinearRunOnce` (the chain is feed-forward and the one implicit stage solves
    its own linear systems directly).
    """

    def initialize(self):
        """Options: ``case``, ``parameters`` (design inputs), ``force_free`` (add the
        wake residual stage), ``regularization``, ``free_wake`` and ``free_wake_options``."""
        self.options.declare("case", types=Case, recordable=False, desc="the fduvlm Case")
        self.options.declare("parameters", default=(), types=(tuple, list), recordable=False,
                             desc="design parameters (fduvlm.parameters.Parameter)")
        self.options.declare("force_free", default=None, types=(bool, type(None)))
        self.options.declare("regularization", default=None, types=(dict, type(None)),
                             recordable=False)
        self.options.declare("free_wake", default=False, types=bool)
        self.options.declare("free_wake_options", default=None, types=(dict, type(None)),
                             recordable=False)
        self.options.declare("staged", default=None, types=(bool, type(None)),
                             desc="True: the staged chain; False: one whole-solve stage; "
                                  "None: staged where the stages can hold the case")

    def setup(self):
        """Add and connect the stages for the case (or the one whole-solve stage, see the
        class docstring) and set the linear solver."""
        case = self.options["case"]
        case.validate()
        if self.options["free_wake"]:
            from ..core.freewake import free_case

            case = free_case(case)  # the free wake replaces a rotor's inflow model
        params = tuple(self.options["parameters"])
        kw = dict(case=case, parameters=params)
        ff = self.options["force_free"]
        if ff is None:
            ff = shaped(case)
        free = self.options["free_wake"]
        from ..core import cyclic
        from ..errors import FduvlmInputError

        whole = not free and not shaped(case) and (case.wake_model != "freestream"
                                                   or case.far_rows)
        staged = self.options["staged"]
        if staged and cyclic.enabled(case):
            cyclic.refuse(case, "the stages (staged=True): leave staged=None, one whole-solve "
                          "stage")
        if shaped(case) and cyclic.enabled(case):  # the force-free residual is a stage
            cyclic.refuse(case, "the force-free group (its wake residual is a stage of the "
                          "staged chain); fduvlm.forcefree.optimize_wake takes it")
        whole = whole or cyclic.enabled(case)
        if staged and whole:
            raise FduvlmInputError(
                "staged", True,
                f"the stages build the prescribed (freestream) wake; this case's wake is the "
                f"rotor inflow model {case.wake_model!r} (theory sec. 15), built for its own "
                "thrust inside the solve: leave staged=None (one whole-solve stage), or give "
                "the case inflow='freestream' and far_rows=0, a wake shape, or free_wake=True")
        if staged is False and (free or shaped(case)):
            raise FduvlmInputError("staged", False, "the free and force-free wakes are stages "
                                   "of their own: leave staged=None")
        if whole or staged is False:
            self.add_subsystem("solve", SolveComp(**kw), promotes=["*"])
            self._parameter_defaults(case, params)
            self.linear_solver = om.LinearRunOnce()
            return
        if free and shaped(case):
            raise FduvlmInputError("free_wake", True, "the periodic free wake replaces the "
                                   "case's wake shape: give a case with wake_shape = None")
        fw = dict(self.options["free_wake_options"] or {})
        wake = (("wake_geometry", FreeWakeComp, fw) if free
                else ("wake_geometry", WakeGeometryComp, {}))
        stages = [("bound_mesh", BoundMeshComp, {}), wake,
                  ("influence", InfluenceComp, {}), ("circulation", CirculationComp, {}),
                  ("loads", LoadsComp, {})]
        if ff and not free:
            stages.append(("wake_residual", WakeResidualComp,
                           {"regularization": self.options["regularization"]}))
        # the stages after a free wake with far rows see its free and far rows (eq. 14.9)
        from ..core.freewake import extended

        after = dict(kw, case=extended(case, int(fw.get("far_rows", 0)))) if free else kw
        for name, cls, extra in stages:
            own = kw if name in ("bound_mesh", "wake_geometry") else after
            self.add_subsystem(name, cls(**own, **extra), promotes=["*"])
        self._parameter_defaults(case, params)
        if shaped(case):
            self.set_input_defaults("wake_cp", val=np.asarray(case.wake_shape.free_vector()))
        self.linear_solver = om.LinearRunOnce()

    def _parameter_defaults(self, case, params):
        """The promoted design parameters start at the case's own values."""
        for p, v0 in zip(params, _params.check(case, params), strict=True):
            self.set_input_defaults(p.name, val=np.asarray(v0).reshape(p.shape or (1,)),
                                    units=p.units)
