"""User-facing solve: validation, JIT compilation (timed separately) and a Results object."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import jax
import numpy as np

from ._compile import compiled
from .core import harmonic
from .core.geometry import MeshGeometry
from .core.inflow import has_thrust_root
from .core.lattice import check_chord_order, check_overlap, check_panels, dot3, first_bad_panels
from .core.loads import ROTOR_COEFFICIENTS, WING_COEFFICIENTS
from .core.topology import case_topology
from .core.uvlm import solve_case
from .core.wake_geometry import wake_grids, wake_length
from .errors import FduvlmInputError, finite_or_raise

_SOLVE = jax.jit(solve_case)


def compiled_solver(case):
    """The compiled :func:`solve_case` for this case's structure, and its compile time (s)."""
    return compiled(_SOLVE, (case,), export="solve_case")


def trace_form(case):
    """The case as the compiled solve sees it: ``inflow`` (the user's choice, "auto" or a
    model name) set to the model it resolved to, ``wake_model``, which is all the core reads
    -- so that "auto" and the model it picks share one compiled program instead of tracing
    and compiling the same one twice. The results keep the user's case."""
    if not isinstance(case.wake_model, str) or case.inflow == case.wake_model:
        return case
    return case.replace(inflow=case.wake_model, wake_model=case.wake_model)


def _geometry_at_instances(case):
    """Panel nodes of every surface and their velocities (eq. 5.5) at the M instances:
    ``((X[M, nc+1, ns+1, 3], Xdot[M, ...]), ...)`` (a user motion is looked at where the
    solve will look at it)."""
    from .core.kinematics import positions_and_velocities
    from .core.stacking import each

    times = harmonic.instance_times(case.harmonics, case.omega)
    return tuple(each(lambda s: jax.vmap(lambda t: positions_and_velocities(
        lambda tt: s.nodes_at(tt, case.omega), t))(times), case.surfaces))


_GEOMETRY = jax.jit(_geometry_at_instances)


def check_case(case):
    """Validate every input and the geometry the solve will use: at every instance, nodes of
    the surface's shape, finite, with no zero-area panel (a user motion that collapses or
    blows up the lattice mid-period is caught here, not as NaN after the solve); at t = 0,
    the trailing edge of a user mesh (the last chordwise row, where the wake is shed)
    downstream of its leading edge in the flow it sees, and no two surfaces on top of each
    other. One compiled program for all surfaces and instances (cached by case structure),
    not eager JAX."""
    case.validate()
    exe, _ = compiled(_GEOMETRY, (case,), export="_geometry_at_instances")
    times = harmonic.instance_times(case.harmonics, float(case.omega), np)
    grids = []
    for k, (s, (X, Xdot)) in enumerate(zip(case.surfaces, exe(case), strict=True)):
        X, Xdot = np.asarray(X), np.asarray(Xdot)
        where = f"surfaces[{k}] ({s.name})"
        want = (times.size, s.nc + 1, s.ns + 1, 3)
        if X.shape != want:
            raise FduvlmInputError(f"{where} motion", f"nodes of shape {X.shape[1:]}",
                                   f"a motion must return the nodes' shape {want[1:]}")
        finite = (np.isfinite(X).reshape(times.size, -1).all(axis=1)
                  & np.isfinite(Xdot).reshape(times.size, -1).all(axis=1))
        if not finite.all():  # the first instance that is not
            i = int(np.argmin(finite))
            raise FduvlmInputError(
                f"{where} geometry", f"non-finite nodes or node velocities at instance "
                f"{i} (t = {times[i]:.6g} s)",
                "all geometry parameters must be finite, and a user motion finite and "
                "differentiable in t over the whole period")
        i = first_bad_panels(X)  # every instance at once; the first bad one's error
        if i is not None:
            check_panels(X[i], where if i == 0 else f"{where} at t = {times[i]:.6g} s")
        if isinstance(s.geometry, MeshGeometry):  # the builders' lattices are ordered
            check_chord_order(X[0], np.asarray(case.flow.velocity, dtype=float) - Xdot[0],
                              where)
        grids.append(X[0])
    check_overlap(grids, [f"surfaces[{k}] ({s.name})" for k, s in enumerate(case.surfaces)])
    return case


@dataclass
class Results:
    """Solution of a case as numpy arrays, with the Fourier series of every coefficient."""

    name: str
    method: str
    harmonics: int
    omega: float
    time: np.ndarray
    coefficients: dict
    fourier: dict
    mean: dict
    force: np.ndarray
    moment: np.ndarray
    gamma: np.ndarray
    gamma_te: np.ndarray
    gamma_wake: np.ndarray
    bound_nodes: list  # per surface [M, nc+1, ns+1, 3] ring nodes
    wake_nodes: list  # per surface [M, nw+1, ns+1, 3]
    surface_gamma: list  # per surface [M, nc, ns]
    surface_wake_gamma: list  # per surface [M, nw, ns]
    shapes: tuple
    wake_rows: int
    dt: float
    wall_time_s: dict = field(default_factory=dict)
    extra: dict = field(default_factory=dict)

    def coefficient(self, name, t):
        """Evaluate coefficient ``name`` at arbitrary times ``t`` from its Fourier series."""
        if name not in self.fourier:
            raise FduvlmInputError("coefficient name", name,
                                   "must be one of " + ", ".join(sorted(self.fourier)))
        from .errors import check_finite

        check_finite("t (s)", t)
        return np.asarray(harmonic.evaluate(np.asarray(self.fourier[name]),
                                            np.atleast_1d(np.asarray(t, float)),
                                            self.harmonics, self.omega))

    @property
    def period(self):
        """Period of the motion ``T = 2 pi / omega`` (s)."""
        return 2.0 * np.pi / self.omega

    def to_dict(self):
        """The JSON-ready dictionary written to results.json (lists, floats, nested
        dicts; keys in docs/case_files.md)."""
        nc = [s[0] for s in self.shapes]
        ns = [s[1] for s in self.shapes]
        uni = len(set(self.shapes)) == 1
        out = {
            "name": self.name,
            "method": self.method,
            "harmonics": self.harmonics,
            "omega": self.omega,
            "period": self.period,
            "time": self.time.tolist(),
            "coefficients": {k: np.asarray(v).tolist() for k, v in self.coefficients.items()},
            "mean": {k: float(v) for k, v in self.mean.items()},
            "fourier": {k: np.asarray(v).tolist() for k, v in self.fourier.items()},
            "force": self.force.tolist(),
            "moment": self.moment.tolist(),
            "mesh": {
                "panels_chordwise": nc[0] if uni else nc,
                "panels_spanwise": ns[0] if uni else ns,
                "wake_rows": self.wake_rows,
                "surfaces": len(self.shapes),
                "dt": self.dt,
            },
            "circulation": {"trailing_edge": self.gamma_te.tolist()},
            "wall_time_s": dict(self.wall_time_s),
        }
        out.update(self.extra)
        return out

    def _header(self, rotor):
        """The instances and the frequency: a steady wing is one instance and has no
        frequency; a rotor at N = 0 is steady in the frame that turns with it (theory 15.8)."""
        flow = self.extra
        if not self.harmonics and not rotor:
            return "steady (1 instance)"
        what = ("1 instance: steady in the rotating frame" if not self.harmonics
                else f"{2 * self.harmonics + 1} instances")
        out = f"N={self.harmonics} ({what}), omega={self.omega:.6g} rad/s"
        if "reduced_frequency" in flow:
            out += f", reduced frequency k={flow['reduced_frequency']:.4g}"
        if "advance_ratio" in flow:
            out += f", advance ratio mu={flow['advance_ratio']:.4g}"
        return out

    def summary(self):
        """One line per coefficient (mean and first-harmonic amplitude, or the value of a
        steady case; rotors print CT, CQ, CP, wings CL, CD, CY, Cm and a moving wing's CPin),
        the performance figures, the wake and wall times."""
        rotor = "CT" in self.mean
        lines = [f"{self.name}: method={self.method}, " + self._header(rotor)]
        names = ROTOR_COEFFICIENTS if rotor else tuple(
            k for k in WING_COEFFICIENTS if k in self.mean)
        # values below ROUND_OFF of the largest coefficient are round-off (a symmetric
        # case's side force, an axial rotor's harmonics): printed as 0, results.json keeps them
        floor = ROUND_OFF * max((float(np.max(np.abs(self.coefficients[k])))
                                 for k in names if k in self.coefficients), default=0.0)
        shown = []

        def fmt(x):
            if abs(x) <= floor:
                shown.append(x)
                return f"{'0':>13}"
            return f"{x + 0.0: .6e}"

        for k in names:
            v = float(self.mean[k])
            f = np.asarray(self.fourier[k])
            if k == "CPin" and not np.any(f):  # a steady surface does no work
                continue
            if self.harmonics:
                amp = float(np.hypot(f[1], f[2]))
                lines.append(f"  {k:>4}: mean {fmt(v)}   1st-harmonic amplitude "
                             f"{fmt(amp).strip()}")
            else:
                lines.append(f"  {k:>4}: {fmt(v)}")
        if shown:
            lines.append(f"  0: round-off, |x| <= {floor:.1e} ({ROUND_OFF:.0e} of the largest "
                         "coefficient; results.json keeps the values)")
        perf = self.extra.get("performance", {})
        if perf:
            lines.append("  " + ", ".join(f"{k.replace('_', ' ')} {v:.4g}"
                                          for k, v in perf.items()))
        wk = self.extra.get("wake", {})
        if wk.get("model") == "prescribed" and wk.get("inflow", "freestream") != "freestream":
            lines.append(f"  rotor wake: {wk['inflow']} (theory sec. 15), {wk['rows']} rows + "
                         f"{wk['far_rows']} far rows, built for CT = "
                         f"{wk['thrust_coefficient']:.6e} (|c - CT| = "
                         f"{wk['thrust_residual']:.1e}, feedback dCT/dc = "
                         f"{wk.get('thrust_feedback', 0.0):.3g})")
        w = self.wall_time_s
        if w:
            lines.append(f"  wall time: total {w.get('total', 0):.3f} s, compile "
                         f"{w.get('compile', 0):.3f} s, solve {w.get('solve', 0):.4f} s")
        return "\n".join(lines)


ROUND_OFF = 1e-10  # summary(): |x| below this share of the largest coefficient prints as 0

UNITS = {"time": "s", "period": "s", "omega": "rad/s", "dt": "s", "force": "N",
         "moment": "N m (about reference.point)", "circulation": "m^2/s",
         "coefficients": "1 (eq. 8.3-8.7)", "wall_time_s": "s", "wake_nodes": "m",
         "kinematic_incidence_deg": "deg (theory 7.1a)",
         "reverse_flow": "area_fraction 1, time_s s (theory 7.1b)"}


def units(case):
    """:data:`UNITS` for ``case``: the moment's entry says where its point is (eq. 8.2a)."""
    if not case.reference.point_moves:
        return UNITS
    return {**UNITS, "moment": "N m (about reference.point carried by the first surface's "
            "motion: reference.point_moves)"}


def flags(perf):
    """Warnings on physically impossible performance figures (theory 8.8): a figure of merit
    above 1 needs less induced power than a uniform actuator disk, which no wake can give;
    it means the lattice misses induced power (a prescribed wake that is not the one these
    loads would convect, theory 15.8)."""
    fm = perf.get("figure_of_merit")
    if fm is not None and fm > 1.0:
        return [f"figure of merit {fm:.3f} > 1 (the actuator-disk bound): the induced power is "
                "too low to be physical: the prescribed wake is not the one these loads would "
                "convect (light hover: the inflow of its inboard half is low, theory 15.8) or "
                "uniform radial spacing (first-order in the induced power: use cosine, theory "
                "8.1a); check the wake and a refinement"]
    return []


INCIDENCE_DEG = 50.0  # a kinematic incidence above this (degrees) is flagged (theory 7.1a)


def incidence_flags(deg):
    """Warnings on a kinematic incidence ``deg`` (degrees, :func:`~fduvlm.core.influence.
    kinematic_incidence`) above :data:`INCIDENCE_DEG` (theory 7.1a): far beyond the attached
    flow a vortex lattice models, most likely a motion larger or faster than meant (the
    incidences themselves are range-checked where they are given)."""
    if not deg > INCIDENCE_DEG:
        return []
    return [f"the onset flow (freestream and motion, before any induced velocity) meets a "
            f"panel at {deg:.0f} deg (theory 7.1a): far beyond the attached flow a vortex "
            "lattice models (real flows separate from about 15-25 deg); a motion larger or "
            "faster than meant (amplitude, frequency, their units)?"]


REVERSE_FLOW = 0.01  # a fraction of the lattice's area in reverse flow above this is flagged


def reverse_flow_report(fractions, times):
    """The largest fraction of the lattice's area in reverse onset flow over the instances
    (theory 7.1b; ``fractions[M]`` from :func:`~fduvlm.core.influence.reverse_flow`), the
    instance and its time; ``flagged`` above :data:`REVERSE_FLOW`."""
    f = np.asarray(fractions, float).reshape(-1)
    i = int(np.argmax(f))
    return {"area_fraction": float(f[i]), "instance": i, "time_s": float(np.asarray(times)[i]),
            "flagged": bool(f[i] > REVERSE_FLOW)}


def reverse_flow_flags(rep):
    """The warning of a flagged :func:`reverse_flow_report`."""
    if not rep["flagged"]:
        return []
    return [f"the onset flow runs from the trailing edge toward the leading edge over "
            f"{rep['area_fraction']:.1%} of the lattice's area at instance {rep['instance']} "
            f"(t = {rep['time_s']:.4g} s; theory 7.1b): the lattice sheds its wake and holds "
            "the Kutta condition at the trailing edge, which there is the edge the flow meets "
            "first (a retreating blade inboard of the advance ratio's radius, a wing flown "
            "backwards); the loads of those panels are not physical"]


REFERENCE_RATIO = 30.0  # a reference chord this many times the lattice's (or 1/that) is flagged


def reference_flags(case, grids):
    """Warnings on a reference that does not fit the lattice (theory 3.2b): a reference chord
    more than 30 times the lattice's own mean chord or less than 1/30 of it (an area beyond
    30**2 times the lattice's panel area), most likely a unit slip (mm or inches with the
    geometry in metres). The reference only scales the coefficients; the lattice and its
    vortex core (eq. 3.2) do not see it. ``grids``: the lattice's node grids at t = 0 (a
    solution's first instance, numpy: the geometry is not evaluated again)."""
    from .core.defaults import lattice_measures

    try:
        chord, area = lattice_measures(grids)
        own = {"chord": chord, "area": area}
    except Exception:  # a lattice that cannot be measured: nothing to compare with
        return []
    out = []
    for name, p in (("chord", 1), ("area", 2)):
        ref = float(getattr(case.reference, name))
        r = ref / own[name]
        if not REFERENCE_RATIO**-p <= r <= REFERENCE_RATIO**p:
            out.append(f"reference.{name} = {ref:.4g} is {r:.3g} times the lattice's own "
                       f"({own[name]:.4g}): a unit slip? The coefficients are scaled by it "
                       "(the forces are not)")
    return out


def performance(case, mean):
    """Period-mean performance figures (theory eq. 8.8, :func:`~fduvlm.core.loads.
    performance_figures`) where they mean something: for a moving wing the propulsive
    efficiency ``eta = -CD / CPin`` (thrust power over the input power of the motion) where
    it thrusts; for a rotor in axial flight (hover or climb: the freestream along its axis,
    ``Case.steady_in_rotor_frame``) with positive thrust and power the hover figure of merit
    ``FM = CT^1.5 / (sqrt(2) CP)`` and, in climb, the climb efficiency ``CT lambda_c / CP``.
    Edgewise, FM is not reported: its bound FM <= 1 is the hover actuator disk's, and the
    induced power of a disk falls with the advance ratio (Glauert), so a sound solve can
    exceed it there."""
    from .core.loads import performance_figures

    figs = {k: float(v) for k, v in performance_figures(
        case, {k: float(v) for k, v in mean.items()}).items()}
    out = {}
    if case.rotor is not None:
        if mean["CT"] > 0 and mean["CP"] > 0 and case.steady_in_rotor_frame(traced_ok=True):
            out["figure_of_merit"] = figs["figure_of_merit"]
            if figs["climb_efficiency"] > 0:
                out["climb_efficiency"] = figs["climb_efficiency"]
    elif case.moving and mean["CPin"] > 0 and mean["CD"] < 0:
        out["propulsive_efficiency"] = figs["propulsive_efficiency"]
    return out


def build_results(case, top, *, name, method, time, coefficients, fourier, force, moment,
                  gamma, gamma_wake, bound_nodes, wake_nodes, wall=None, extra=None):
    """The one constructor of :class:`Results` (the frequency solve's and the marching
    twin's): flat lattice arrays ``gamma[M, P]``, ``gamma_wake[M, nw, nte]``,
    ``bound_nodes[M, Nn, 3]``, ``wake_nodes[M, Nw, 3]`` in the layout of ``top``
    (:class:`~fduvlm.core.topology.Topology`) split per surface; the means are the
    zeroth Fourier coefficients; a mirror-symmetric case says what its arrays hold."""
    M = len(time)
    gamma, gw = np.asarray(gamma), np.asarray(gamma_wake)
    bound_all, wake_all = np.asarray(bound_nodes), np.asarray(wake_nodes)
    bn, sg, swg = [], [], []
    te_off = 0
    wn = wake_grids(top, wake_all)
    for (nc, ns), rs, nsl in zip(top.shapes, top.ring_slices, top.node_slices, strict=True):
        bn.append(bound_all[:, nsl].reshape(M, nc + 1, ns + 1, 3))
        sg.append(gamma[:, rs].reshape(M, nc, ns))
        swg.append(gw[:, :, te_off:te_off + ns])
        te_off += ns
    fourier = {k: np.asarray(v) for k, v in fourier.items()}
    return Results(
        name=name, method=method, harmonics=case.harmonics, omega=float(case.omega),
        time=np.asarray(time), coefficients={k: np.asarray(v) for k, v in coefficients.items()},
        fourier=fourier, mean={k: float(v[0]) for k, v in fourier.items()},
        force=np.asarray(force), moment=np.asarray(moment), gamma=gamma,
        gamma_te=gamma[:, top.te], gamma_wake=gw, bound_nodes=bn, wake_nodes=wn,
        surface_gamma=sg, surface_wake_gamma=swg, shapes=top.shapes, wake_rows=top.nw,
        dt=float(case.dt), wall_time_s=wall or {},
        extra={**_symmetry_note(case), **(extra or {})})


def results_from_solution(case, sol, name="case", wall=None, extra=None):
    """:class:`Results` of a frequency-method :class:`~fduvlm.core.uvlm.Solution`."""
    return build_results(
        case, case_topology(case), name=name, method="frequency", time=sol.time,
        coefficients=sol.coefficients, fourier=sol.fourier, force=sol.force,
        moment=sol.moment, gamma=sol.gamma, gamma_wake=sol.gamma_wake,
        bound_nodes=sol.bound_nodes, wake_nodes=sol.wake_nodes, wall=wall, extra=extra)


def _symmetry_note(case):
    """What a mirror-symmetric case's results hold (theory 3.7), or how a rotor with cyclic
    symmetry was solved (theory 3.10), for results.json."""
    if case.symmetry == "blades":
        return {"symmetry": {"blades": len(case.surfaces), "solved": "the first blade, the "
                             "others as its images (theory 3.10)", "lattice": "every blade: "
                             "circulation, nodes, VTK files and loads of the whole rotor"}}
    if case.symmetry != "xz":
        return {}
    return {"symmetry": {"plane": "y = 0", "lattice": "the y >= 0 half: mesh.panels_spanwise, "
                         "circulation, nodes and VTK files", "loads": "coefficients, forces, "
                         "moments and power of the whole, both halves"}}


def solve(case, name="case", validate=True, strict=False) -> Results:
    """Validate, compile (cached per case structure) and solve a case.

    ``wall_time_s`` reports ``compile`` (JIT compilation, 0 when cached), ``solve`` (the
    compiled solve alone, as a repeated call sees it) and ``total``. ``strict``: refuse an
    answer whose wake passes within a few core radii of a surface (theory 3.2a), or ends so
    close behind the lattice that its truncation changes the loads by more than 2% (theory
    6.2b), instead of warning.
    """
    t0 = time.perf_counter()
    if validate:
        check_case(case)
    traced = trace_form(case)
    fn, t_compile = compiled_solver(traced)
    t1 = time.perf_counter()
    sol = jax.block_until_ready(fn(traced))
    t_solve = time.perf_counter() - t1
    res = checked_results(case, sol, name, strict=strict)
    res.wall_time_s = {"total": time.perf_counter() - t0, "compile": t_compile, "solve": t_solve}
    return res


def flow_parameters(case):
    """Advance ratio (rotors) or reduced frequency (moving wings) for the results."""
    v = float(np.linalg.norm(np.asarray(case.flow.velocity)))
    if case.rotor is not None:
        return {"advance_ratio": v / (abs(float(case.omega)) * float(case.rotor.radius))}
    if case.moving:
        return {"reduced_frequency": float(case.omega) * float(case.reference.chord) / (2 * v)}
    return {}


def wake_report(case, sol):
    """The ``wake`` block of a prescribed-wake solve: the model (theory eq. 6.1 or sec. 15),
    its rows and, for a rotor's inflow model, the thrust coefficient the wake was built for
    and its consistency with the solved mean CT (eq. 15.5). Refuses an inflow model on a
    rotor that gives no thrust and warns when the consistency iteration stopped short."""
    import warnings

    rep = {"model": "prescribed" if case.wake_shape is None else "force-free",
           "inflow": case.wake_model, "rows": int(case.wake_rows),
           "far_rows": int(case.far_rows or 0), "far_step": int(case.far_step)}
    if case.wake_model == "freestream" or case.wake_shape is not None:
        return rep
    c = float(sol.wake_thrust)
    ct = float(sol.mean["CT"])
    gap = abs(c - ct)
    fb = float(sol.wake_feedback)
    rep.update(thrust_coefficient=c, thrust_residual=gap, converged=thrust_consistent(c, ct),
               thrust_feedback=fb)
    no_thrust = inflow_refusal(case, ct, feedback=fb)
    if no_thrust:
        raise FduvlmInputError("wake.inflow", case.wake_model, no_thrust)
    sensitive = feedback_note(case, fb)
    if sensitive:
        warnings.warn(sensitive, RuntimeWarning, stacklevel=3)
    if not rep["converged"]:
        warnings.warn(_stopped_short_note(case, c, ct), RuntimeWarning, stacklevel=3)
    return rep


def _stopped_short_note(case, c, ct):
    """The warning of a thrust iteration (eq. 15.5) that stopped short of its root."""
    return (f"the {case.wake_model} wake's thrust iteration stopped at |c - CT| = "
            f"{abs(float(c) - float(ct)):.3g} (CT = {float(ct):.6g}); the wake is not "
            "consistent with the loads")


def thrust_consistent(c, ct) -> bool:
    """True if the thrust coefficient ``c`` an inflow wake was built for equals the solved
    mean ``ct`` to 1e-9 of ``max(|ct|, 1e-6)`` (the root of eq. 15.5)."""
    return bool(abs(float(c) - float(ct)) <= 1e-9 * max(abs(float(ct)), 1e-6))


FEEDBACK_WARN = 0.5  # |dC_T/dc| at the thrust root above this is warned about (eq. 15.5b)


def feedback_note(case, feedback):
    """The warning of a thrust root whose feedback ``dC_T/dc`` (eq. 15.5b) is below 1 in size
    but above :data:`FEEDBACK_WARN`, or None."""
    fb = float(feedback)
    if not FEEDBACK_WARN < abs(fb) < 1.0:
        return None
    return (f"the {case.wake_model} wake's thrust root is sensitive: the solved thrust moves "
            f"{fb:.3g} times as fast as the thrust the wake is built for (dC_T/dc, theory "
            f"15.5b), so an error of the wake's descent moves CT {1.0 / (1.0 - fb):.3g} times "
            "as much as a consistent wake would; check it with more radial panels")


INFLOW_WAKE_END = 1.0  # an inflow wake whose end changes the loads this much is refused


def inflow_refusal(case, ct, length=None, feedback=None):
    """Why a rotor on an inflow wake model (sec. 15) cannot be represented, or None -- the
    one rule of :func:`fduvlm.solve` and the OpenMDAO solve stage: no positive mean thrust
    ``ct``; a thrust root that is not a contraction of the wake's feedback on its own thrust,
    ``|feedback| = |dC_T/dc| >= 1`` (eq. 15.5b: measured 2.8 at 0.5 deg pitch, -9.6 at 1 deg,
    -521 at -2 deg, 0.07-0.36 at the roots from 1.5 to 12 deg); or a wake whose ``length``
    (m, eq. 6.2b) leaves a truncation estimate of :data:`INFLOW_WAKE_END` or more -- its end
    changes the loads by as much as the loads themselves (eq. 15.5a). The wake's length is
    the model's, set by the thrust: near zero thrust the wake stays in the disk and the root
    of eq. 15.5 is spurious (C_T of the wrong sign at -2 deg, 4.2 and 0.05 x BEMT at 0.5 and
    1 deg on the rotor of theory 15.5a)."""
    ct = float(ct)
    if ct <= 0:
        return (f"the rotor gives no thrust (mean CT = {ct:.3g}): an inflow wake model convects "
                "the wake with the rotor's own thrust; set inflow = 'freestream' for this case")
    if feedback is not None and abs(float(feedback)) >= 1.0:
        return (f"the {case.wake_model} wake's thrust root (mean CT = {ct:.3g}) is spurious: "
                f"the solved thrust moves {float(feedback):.3g} times as fast as the thrust "
                "the wake is built for (dC_T/dc, theory 15.5b), so the root amplifies the "
                "wake's feedback on its own thrust instead of damping it (found near zero "
                "thrust, where the wake stays in the disk). Raise the thrust (pitch) or give "
                "the rotor a climb speed")
    if length is None or _truncation(case, float(length), 0.0, 0.0) < INFLOW_WAKE_END:
        return None
    return (f"the rotor's thrust (mean CT = {ct:.3g}) is too light for its {case.wake_model} "
            f"wake to leave the disk: the model convects the wake with the rotor's own thrust, "
            f"and its last row lies {float(length):.3g} m from its first, so that its end "
            "changes the loads by as much as the loads themselves (theory 6.2b, 15.5a); near "
            "zero thrust the wake stays in the disk and the thrust root is not reliable. Raise "
            "the thrust (pitch) or give the rotor a climb speed"
            + _far_rows_advice(case, length, ", or lengthen the far wake"))


def inflow_stage_notes(case, ct, c, length, feedback):
    """The warnings :func:`fduvlm.solve` gives a rotor on an inflow wake, for a stage that
    has only these numbers (the OpenMDAO solve stage): a sensitive root (eq. 15.5b), a
    flagged wake length (6.2b, with the far rows to add) and a thrust iteration that stopped
    short (15.5)."""
    notes = [feedback_note(case, feedback)]
    eps = _truncation(case, float(length), 0.0, 0.0)
    if eps > WAKE_TRUNCATION:
        notes.append(wake_truncation_note(case, {"length_m": float(length),
                                                 "truncation_estimate": eps}))
    if not thrust_consistent(c, ct):
        notes.append(_stopped_short_note(case, c, ct))
    return [n for n in notes if n]


def _far_rows_advice(case, length, lead):
    """``lead`` and the far rows (``far_rows >= n, now m``) that bring a rotor inflow wake of
    ``length`` (m) to a truncation estimate of :data:`WAKE_TRUNCATION_TARGET` (its length
    grows with its age beyond the first blade passage, eq. 15.2)."""
    far, step = int(case.far_rows or 0), int(case.far_step)
    age = int(case.wake_rows) + far * step
    need = age * _length_for(case, WAKE_TRUNCATION_TARGET, 0.0, 0.0) / max(float(length), 1e-300)
    more = max(far + 1, int(math.ceil((need - int(case.wake_rows)) / step)))
    return f"{lead} (far_rows >= {more}, now {far}) and check that the answer no longer moves"


WAKE_TRUNCATION = 0.02  # an estimated truncation effect above this is flagged (theory 6.2b)
WAKE_TRUNCATION_TARGET = 0.005  # the effect the suggested rows aim at


# the constants of eq. 6.2b: wings eps = K_WING c b / (L (b + K_SPAN L)), rotors
# eps = K_ROTOR (D / L)^2
K_WING, K_SPAN, K_ROTOR = 0.45, 4.3, 0.011


def _truncation(case, L, chord, extent):
    """The estimated relative effect on the loads of a wake that ends a distance ``L``
    behind the lattice (theory eq. 6.2b)."""
    if not L > 0.0:
        return float("inf")
    if case.rotor is not None:
        return K_ROTOR * (2.0 * float(case.rotor.radius) / L) ** 2
    return K_WING * chord * extent / (L * (extent + K_SPAN * L))


def _length_for(case, eps, chord, extent):
    """The wake length ``L`` at which the estimate (6.2b) equals ``eps``."""
    if case.rotor is not None:
        return 2.0 * float(case.rotor.radius) * math.sqrt(K_ROTOR / eps)
    # the positive root of K_SPAN L^2 + b L - K_WING c b / eps = 0
    b = extent
    return (-b + math.sqrt(b * b + 4.0 * K_SPAN * K_WING * chord * b / eps)) / (2.0 * K_SPAN)


def wake_truncation(case, res):
    """How far the wake reaches behind the lattice and what its end costs (theory 6.2b): the
    distance ``length_m`` between the centroids of the first (trailing-edge) and the last node
    row of each surface's wake, least over surfaces and instances, and the estimated relative
    effect of the truncation on the loads, ``truncation_estimate``; ``flagged`` above
    :data:`WAKE_TRUNCATION`, with ``rows_suggested`` (near rows for an estimate of
    :data:`WAKE_TRUNCATION_TARGET`) where the wake has no far rows."""
    from .core.defaults import lattice_measures

    L = float(wake_length([np.asarray(W, float) for W in res.wake_nodes], np))
    grids = [np.asarray(R[0], float) for R in res.bound_nodes]
    chord = lattice_measures(grids)[0]
    X = np.concatenate([g.reshape(-1, 3) for g in grids])
    if case.symmetry == "xz":  # the mirror half (theory 3.7)
        X = np.concatenate([X, X * np.array([1.0, -1.0, 1.0])])
    extent = float(np.ptp(X, axis=0).max())
    eps = _truncation(case, L, chord, extent)
    out = {"length_m": L, "truncation_estimate": eps, "flagged": bool(eps > WAKE_TRUNCATION)}
    # a wake whose last row lies within 1% of the lattice's size of its first (an in-plane
    # rotor wake of whole revolutions) does not get longer with more rows: no suggestion
    if L <= 0.01 * extent:
        out["ends_where_it_starts"] = True
    elif out["flagged"] and not (case.far_rows or 0):
        out["rows_suggested"] = int(math.ceil(
            case.wake_rows * _length_for(case, WAKE_TRUNCATION_TARGET, chord, extent) / L))
    return out


def wake_truncation_note(case, trunc):
    """The warning of a flagged :func:`wake_truncation`."""
    L, eps = trunc["length_m"], trunc["truncation_estimate"]
    where = ("ends where it starts (its last row lies within 1% of the lattice's size of its "
             "first: it does not move away from the lattice)" if trunc.get("ends_where_it_starts")
             else f"ends {L:.3g} m behind the trailing edge")
    size = f"about {eps:.1%}" if eps < 1.0 else "as much as the loads themselves"
    fix = (f"set wake.rows >= {trunc['rows_suggested']} (now {case.wake_rows}) for about "
           f"{WAKE_TRUNCATION_TARGET:.1%}" if "rows_suggested" in trunc
           else "the rotor's inflow wake is as long as its thrust carries it (theory 15.5a): "
           "raise the thrust" + _far_rows_advice(case, L, ", or lengthen the far wake")
           if has_thrust_root(case) and not trunc.get("ends_where_it_starts")
           else "a rotor in hover or slow climb needs its inflow model (wake.inflow = "
           "'auto'), which carries the wake out of the disk" if trunc.get("ends_where_it_starts")
           and case.rotor is not None
           else "lengthen it (wake.rows, wake.far_rows, or a rotor inflow model)")
    return (f"the wake {where}: its end changes the loads by {size} (an estimate for "
            f"the mean load, theory 6.2b; oscillating loads are less sensitive); {fix}")


PROXIMITY_CORES = 3.0  # a wake filament nearer than this many core radii is flagged


def _touching(a, b, nodes, tol):
    """Which segments ``a[M, S] -> b[M, S]`` have an end on one of ``nodes[M, K, 3]``
    (within ``tol[M]``), at each of M instances: ``[M, S]``. An end within ``tol`` of a node
    lies within ``tol`` of the nodes' box, so only the ends in that box (per instance) are
    compared with every node (exact; most of a wake's ends are outside it)."""
    tol = np.asarray(tol, float)
    lo = nodes.min(axis=1) - tol[:, None]  # [M, 3]
    hi = nodes.max(axis=1) + tol[:, None]
    t2 = tol * tol

    def on(x):
        out = np.zeros(x.shape[:2], bool)
        inside = np.ones(x.shape[:2], bool)
        for c in range(3):  # per component: numpy's .all over an axis of 3 is slow
            inside &= (x[..., c] >= lo[:, None, c]) & (x[..., c] <= hi[:, None, c])
        m, s = np.nonzero(inside)
        if len(m):
            d = x[m, s][:, None, :] - nodes[m]  # [candidates, K, 3]
            out[m, s] = (dot3(d, d) < t2[m][:, None]).any(axis=1)
        return out

    return on(a) | on(b)


def _extent(R):
    """Largest extent of each instance's grid ``R[M, ...]``: ``[M]``."""
    X = R.reshape(R.shape[0], -1, 3)
    return np.ptp(X, axis=1).max(axis=1)


def wake_proximity(case, res):
    """How close the wake comes to the points where the kernel is evaluated (theory 3.2a):
    the smallest distance between any wake filament (the trailing-edge line itself, which is
    bound, left out) and any panel centre (the collocation points' stand-in) or bound segment
    load point (where the loads take their velocity, eq. 8.1a; zero-length ones, at a
    pointed tip, carry none and are left out), over every instance; in metres, in wake core
    radii, and where. A filament within a few core radii of such a point makes the answer
    depend on the core model and on the wake's exact position. Left out as well: the
    lattice's own horseshoe corners, i.e. a trailing leg leaving the trailing edge against
    the load points of its own surface's bound segments that end on the trailing edge (the
    corner where every vortex lattice takes its loads; a narrow tip panel puts it within a
    few cores by construction, not because the wake came back)."""
    from .core.bound_mesh import surface_load_fractions
    from .core.influence import wake_core_sq
    from .core.lattice import grid_centroids, grid_segments, nearest_segment_grouped

    rc = float(np.sqrt(wake_core_sq(case)))  # the wake filaments' own core (eq. 3.2c)
    names = [s.name for s in case.surfaces]
    fractions = [np.asarray(surface_load_fractions(s), float)[:, None]  # load points 8.1a
                 for s in case.surfaces]
    # per surface, every instance at once: segments, zero-length ones, horseshoe corners
    pts, pok, corner, owner = [], [], [], []
    for k, R in enumerate(res.bound_nodes):
        R = np.asarray(R, float)
        a, b = grid_segments(R)
        ext = _extent(R)
        ab = b - a
        seg = np.sqrt(dot3(ab, ab)) > 1e-9 * ext[:, None]
        # a zero-length bound segment (a pointed tip's chord line) carries no load
        te = _touching(a, b, R[:, -1], 1e-9 * ext)
        cen = grid_centroids(R).reshape(R.shape[0], -1, 3)
        pts += [cen, a + fractions[k] * (b - a)]  # panel centres, load points (8.1a)
        pok += [np.ones(cen.shape[:2], bool), seg]
        corner += [np.zeros(cen.shape[:2], bool), te]
        owner += [np.full(cen.shape[1] + a.shape[1], k)]
    P, pok, corner = (np.concatenate(x, axis=1) for x in (pts, pok, corner))  # [M, E]
    owner = np.concatenate(owner)  # [E]: the same columns at every instance
    # one search: free filaments against every point (set 0), the trailing legs of surface
    # k against every point but its own horseshoe corners (set k + 1)
    wa, wb, which, wown = [], [], [], []
    for k, W in enumerate(res.wake_nodes):
        W = np.asarray(W, float)
        a, b = grid_segments(W)
        keep = np.ones(a.shape[1], bool)
        keep[:W.shape[2] - 1] = False  # row 0's spanwise segments: the bound TE line
        leg = keep & _touching(a, b, W[:, 0], 1e-12 * _extent(W))  # leaving the TE
        wa.append(a)
        wb.append(b)
        which.append(np.where(leg, k + 1, np.where(keep, 0, -1)))
        wown.append(np.full(a.shape[1], k))
    A, B, which = (np.concatenate(x, axis=1) for x in (wa, wb, which))  # [M, S(, 3)]
    wown = np.concatenate(wown)  # [S]
    sets = np.stack([pok] + [pok & ~(corner & (owner == k)) for k in range(len(wa))])
    hit = nearest_segment_grouped(P, sets, A, B, which)
    if hit is None:
        return None
    d, i, e, j = hit
    return {"distance_m": d, "core_radii": d / rc, "instance": i,
            "wake_of": names[int(wown[j])], "near": names[int(owner[e])],
            "core_radius_m": rc, "flagged": bool(d / rc < PROXIMITY_CORES)}


def checked_results(case, sol, name="case", extra=None, strict=False):
    """:class:`Results` of a solution, refusing non-finite circulation or forces; the wake
    proximity (:func:`wake_proximity`) in ``extra["proximity"]`` and the wake's length and
    truncation estimate (:func:`wake_truncation`) in ``extra["wake"]``, a warning when either
    is flagged (``strict``: an error instead)."""
    finite_or_raise("circulation", sol.gamma)
    finite_or_raise("forces", sol.force)
    extra = dict(extra or {})
    perf = performance(case, {k: float(v) for k, v in sol.mean.items()})
    if perf:
        extra["performance"] = perf
    extra["units"] = units(case)
    if case.rotor is not None:
        extra["rotor"] = {"radius": float(case.rotor.radius),
                          "hub": [float(x) for x in np.asarray(case.rotor.hub, float)],
                          "axis": [float(x) for x in np.asarray(case.rotor.axis, float)]}
    if "wake" not in extra:
        extra["wake"] = wake_report(case, sol)
    res = results_from_solution(case, sol, name, extra={**flow_parameters(case), **extra})
    return post_checks(case, res, perf, float(sol.incidence), np.asarray(sol.reverse_flow),
                       strict)


def post_checks(case, res, perf, incidence, reverse, strict=False):
    """The checks of a solved case's :class:`Results`, the frequency solve's and the time
    march's alike: the performance figures ``perf`` (8.8), the reference (3.2b), the
    kinematic ``incidence`` (rad, 7.1a), the reverse-flow fractions ``reverse[M]`` (7.1b),
    the wake's proximity (3.2a) and length (6.2b). Each records its value in ``res.extra``
    and warns when flagged (the wake's two raise with ``strict``). Returns ``res``."""
    # the lattice at t = 0 is the results' first instance (numpy; no geometry re-evaluated)
    deg = math.degrees(incidence)
    res.extra["kinematic_incidence_deg"] = deg
    rev = reverse_flow_report(reverse, res.time)
    res.extra["reverse_flow"] = rev
    notes = (flags(perf) + reference_flags(case, [R[0] for R in res.bound_nodes])
             + incidence_flags(deg) + reverse_flow_flags(rev))
    for n in notes:
        _warn(res, n)
    prox = wake_proximity(case, res)
    if prox is not None:
        res.extra["proximity"] = prox
        if prox["flagged"]:
            note = (f"the wake of {prox['wake_of']!r} passes {prox['distance_m']:.3g} m "
                    f"({prox['core_radii']:.2g} core radii) from a collocation point or bound "
                    f"segment of {prox['near']!r} at instance {prox['instance']}: the answer "
                    "there depends on the vortex core and the wake's exact position (theory "
                    "3.2a); use a free wake, move the surfaces apart or check a refinement")
            if strict:
                raise FduvlmInputError("strict", True, note)
            _warn(res, note)
    trunc = wake_truncation(case, res)
    if isinstance(res.extra.get("wake"), dict):
        res.extra["wake"].update(length_m=trunc["length_m"],
                                 truncation_estimate=trunc["truncation_estimate"])
    else:
        res.extra["wake"] = {"length_m": trunc["length_m"],
                             "truncation_estimate": trunc["truncation_estimate"]}
    if trunc["flagged"] and has_thrust_root(case):
        why = inflow_refusal(case, res.mean["CT"], trunc["length_m"])
        if why:
            raise FduvlmInputError("wake.inflow", case.wake_model, why)
    if trunc["flagged"]:
        note = wake_truncation_note(case, trunc)
        if strict:
            raise FduvlmInputError("wake.rows", int(case.wake_rows), note)
        _warn(res, note)
    return res


def _warn(res, note):
    """Warn with ``note`` (at the user's call: the first frame outside this package, the
    caller of :func:`solve`, ``march_results`` or the CLI) and list it in results.json
    ``warnings``."""
    import contextlib
    import sys
    import warnings

    here = str(Path(__file__).resolve().parent)
    wrappers = str(Path(contextlib.__file__).resolve())  # a context manager used as decorator

    def inside(frame):
        f = str(Path(frame.f_code.co_filename).resolve())
        return f.startswith(here) or f == wrappers

    level, frame = 2, sys._getframe(1)  # stacklevel 2: the caller of _warn
    while frame is not None and inside(frame):
        level, frame = level + 1, frame.f_back
    warnings.warn(note, RuntimeWarning, stacklevel=level)
    res.extra["warnings"] = res.extra.get("warnings", []) + [note]
