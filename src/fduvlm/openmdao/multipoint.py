"""Several flight points of one design in one OpenMDAO model (issue 15): a rotor or a
flapping wing designed over hover/climb/cruise, or over several flight speeds, at once.

Each point is a :class:`UVLMGroup` with its own case (flow, motion, Ω and any other value
may differ; sizes too), inside an ``om.ParallelGroup`` named ``points`` — under MPI each
point runs on its own ranks, serially it runs in turn. The design parameters named in
``shared`` are one input of the multipoint group, promoted into every point; the other
variables of point ``name`` are ``points.<name>.<variable>`` (e.g.
``points.climb.CT_mean``). ``combine`` names outputs of the points (``CP_mean``,
``CD_mean``, …) whose weighted mean over the points the group outputs as
``<output>_weighted = sum_k w_k x_k / sum_k w_k`` (weights ``weights``, default equal). No
physics here: every point is the core's solve.
"""

from __future__ import annotations

import numpy as np
import openmdao.api as om

from .. import parameters as _params
from ..errors import FduvlmInputError
from .group import UVLMGroup


class MultipointGroup(om.Group):
    """K flight points of one geometry sharing design parameters (see the module text).

    Options: ``points`` (a dict ``{name: Case}``, in order), ``shared`` (the design
    parameters every point takes from one promoted input), ``local`` (``{name: parameters}``
    of one point only, as ``points.<name>.<parameter>``), ``combine`` (output names to
    average over the points), ``weights`` (``{name: weight}``, default 1 each) and
    ``point_options`` (extra :class:`UVLMGroup` options for every point, e.g.
    ``{"force_free": False}``).
    """

    def initialize(self):
        """Declare the options (see the class docstring)."""
        self.options.declare("points", types=dict, recordable=False,
                             desc="{name: fduvlm.Case} of the flight points")
        self.options.declare("shared", default=(), types=(tuple, list), recordable=False,
                             desc="design parameters shared by every point")
        self.options.declare("local", default=None, types=(dict, type(None)),
                             recordable=False, desc="{name: parameters} of one point")
        self.options.declare("combine", default=(), types=(tuple, list),
                             desc="outputs averaged over the points with the weights")
        self.options.declare("weights", default=None, types=(dict, type(None)),
                             desc="{name: weight} of the points in the combined outputs")
        self.options.declare("point_options", default=None, types=(dict, type(None)),
                             recordable=False, desc="extra UVLMGroup options for every point")

    def setup(self):
        """Add the points in a ParallelGroup, promote the shared parameters, set their
        defaults from the first point's case, and add the weighted means."""
        pts = self.options["points"]
        if not pts:
            raise FduvlmInputError("points", pts, "give at least one {name: Case}")
        for name in pts:
            if not (isinstance(name, str) and name.isidentifier()):
                raise FduvlmInputError("points", name, "point names must be identifiers")
        shared = tuple(self.options["shared"])
        local = dict(self.options["local"] or {})
        weights = dict(self.options["weights"] or {})
        for option, given in (("local", local), ("weights", weights)):
            if set(given) - set(pts):
                raise FduvlmInputError(option, sorted(set(given) - set(pts)),
                                       f"names must be points: {', '.join(pts)}")
        w = np.array([float(weights.get(n, 1.0)) for n in pts])
        if not (np.all(np.isfinite(w)) and np.all(w >= 0) and w.sum() > 0):
            raise FduvlmInputError("weights", weights, "must be >= 0 and not all zero")
        names = [p.name for p in shared]
        par = self.add_subsystem("points", om.ParallelGroup(), promotes_inputs=names)
        extra = dict(self.options["point_options"] or {})
        for name, case in pts.items():
            par.add_subsystem(name, UVLMGroup(case=case, parameters=shared + tuple(
                local.get(name, ())), **extra), promotes_inputs=names)
        first = next(iter(pts.values()))
        for p, v0 in zip(shared, _params.check(first, shared), strict=True):
            self.set_input_defaults(p.name, val=np.asarray(v0).reshape(p.shape or (1,)),
                                    units=p.units)
        combine = tuple(self.options["combine"])
        if combine:
            w = w / w.sum()
            self.add_subsystem("combine", om.ExecComp(
                [f"{q}_weighted = " + " + ".join(f"{float(wk)!r} * {q}_{n}" for wk, n in
                                                  zip(w, pts, strict=True))
                 for q in combine]), promotes_outputs=[f"{q}_weighted" for q in combine])
            for q in combine:
                for n in pts:
                    self.connect(f"points.{n}.{q}", f"combine.{q}_{n}")
