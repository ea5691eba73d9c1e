"""Builders for common cases: wings, rotors, plunging and pitching wings."""

from __future__ import annotations

import math

import numpy as np

from ..core.case import Case, Flow, Surface
from ..core.defaults import default_wake, rotor_reference, wing_reference
from ..core.geometry import RotorBlade, Wing
from ..core.kinematics import Rotation, Steady
from ..errors import check_finite, check_int, check_rotor_omega


def steady_wing_case(span=8.0, chord=1.0, alpha=0.08726646259971647, nc=4, ns=16,
                     velocity=(10.0, 0.0, 0.0), density=1.225, **wing_kw) -> Case:
    """A steady wing at angle of attack ``alpha`` (rad, default 5 deg): the steady VLM."""
    w = Wing(span=span, root_chord=chord, incidence=alpha, nc=nc, ns=ns, **wing_kw)
    rows, dt = default_wake((Surface(w),), velocity, 1.0, False, 0)
    return Case((Surface(w, Steady(), "wing"),), Flow(tuple(velocity), density),
                wing_reference(w), omega=1.0, dt=dt, harmonics=0, wake_rows=rows)


def plunging_wing_case(span=4.0, chord=1.0, amplitude=0.05, k=0.5, velocity=1.0, nc=4, ns=16,
                       harmonics=1, rows=None, dt=None, alpha=0.0, density=1.225,
                       **wing_kw) -> Case:
    """A wing plunging as ``z = amplitude sin(omega t)`` at reduced frequency ``k``."""
    from ..core.kinematics import Plunge

    w = Wing(span=span, root_chord=chord, incidence=alpha, nc=nc, ns=ns, **wing_kw)
    omega = 2.0 * k * velocity / chord
    surf = (Surface(w, Plunge(amplitude), "wing"),)
    v = (float(velocity), 0.0, 0.0)
    rows, dt = default_wake(surf, v, omega, True, harmonics, rows=rows, dt=dt)
    return Case(surf, Flow(v, density), wing_reference(w), omega=omega, dt=dt,
                harmonics=harmonics, wake_rows=rows)


def pitching_wing_case(span=4.0, chord=1.0, amplitude=0.03490658503988659, k=0.5,
                       velocity=1.0, pivot=0.25, mean=0.0, phase=0.0, nc=4, ns=16,
                       harmonics=1, rows=None, dt=None, density=1.225, **wing_kw) -> Case:
    """A wing pitching as ``theta = mean + amplitude sin(omega t + phase)`` (rad, default 2 deg
    amplitude, nose up positive) at reduced frequency ``k = omega c / (2 |v|)`` about
    ``pivot``: a chord fraction of the root chord (default the quarter chord) or a point
    ``(x, y, z)`` in m."""
    from ..core.kinematics import Pitch

    w = Wing(span=span, root_chord=chord, nc=nc, ns=ns, **wing_kw)
    omega = 2.0 * k * velocity / chord
    if np.ndim(pivot) == 0:
        o = np.asarray(w.origin, dtype=float)
        pivot = tuple(o + np.array([float(pivot) * chord, 0.0, 0.0]))
    surf = (Surface(w, Pitch(amplitude, tuple(pivot), (0.0, 1.0, 0.0), phase, mean), "wing"),)
    v = (float(velocity), 0.0, 0.0)
    rows, dt = default_wake(surf, v, omega, True, harmonics, rows=rows, dt=dt)
    return Case(surf, Flow(v, density), wing_reference(w), omega=omega, dt=dt,
                harmonics=harmonics, wake_rows=rows)


def rotor_surfaces(radius=1.0, chord=0.1, blades=2, pitch=0.1, twist=0.0, root_cutout=0.2,
                   nc=2, ns=8, hub=(0.0, 0.0, 0.0), axis=(0.0, 0.0, 1.0), tip_chord=None,
                   spacing="uniform", spacing_chordwise="uniform", name="blade"):
    """``blades`` identical blades spaced evenly in azimuth, each its own lattice, all
    rotating about ``axis`` through ``hub``."""
    blades = check_int("surface.blades", blades, 1)
    rot = Rotation(tuple(hub), tuple(axis))
    out = []
    for b in range(blades):
        g = RotorBlade(radius=radius, chord=chord, tip_chord=tip_chord, pitch=pitch, twist=twist,
                       root_cutout=root_cutout, azimuth=2.0 * math.pi * b / blades,
                       hub=tuple(hub), axis=tuple(axis), nc=nc, ns=ns, spacing_span=spacing,
                       spacing_chord=spacing_chordwise, name=f"{name}{b}")
        out.append(Surface(g, rot, f"{name}{b}"))
    return tuple(out)


def rotor_case(radius=0.8, chord=0.2, blades=2, pitch=0.7853981633974483, omega=10.0,
               advance_ratio=0.313, flow="axial", nc=2, ns=8, harmonics=2, rows=None,
               dt=None, twist=0.0, root_cutout=0.2, density=1.225, axis=(0.0, 0.0, 1.0),
               hub=(0.0, 0.0, 0.0), inflow="auto", far_rows=None, far_step=3, tip_chord=None,
               spacing="uniform", spacing_chordwise="uniform") -> Case:
    """A rotor turning at ``omega`` about ``axis`` (default pitch 45 deg). ``flow`` =
    "axial" (climb: freestream ``-mu omega R`` along the axis) or "edgewise" (freestream
    along +x in the disk plane). ``inflow`` the wake model (theory sec. 15; "auto": the rule
    of eq. 15.7, Landgrebe's wake in hover and slow climb), ``far_rows`` / ``far_step`` its
    far wake (None: 10 revolutions, 3 steps a row); ``tip_chord``, ``spacing`` and
    ``spacing_chordwise`` as for :class:`~fduvlm.RotorBlade`."""
    check_rotor_omega("motion.omega", omega)
    check_finite("advance_ratio", advance_ratio)
    surfs = rotor_surfaces(radius, chord, blades, pitch, twist, root_cutout, nc, ns, hub, axis,
                           tip_chord, spacing, spacing_chordwise)
    a = np.asarray(axis, float) / np.linalg.norm(np.asarray(axis, float))
    V = advance_ratio * omega * radius
    if flow == "axial":
        v = tuple(-V * a)
    elif flow == "edgewise":
        v = (V, 0.0, 0.0)
    else:
        from ..errors import FduvlmInputError

        raise FduvlmInputError("flow", flow, "must be 'axial' or 'edgewise'")
    ref, rref = rotor_reference(radius, chord, blades, hub, axis, root_cutout)
    rows, dt = default_wake(surfs, v, omega, True, harmonics, rotor=True, rows=rows, dt=dt)
    return Case(surfs, Flow(v, density), ref, rref, omega=omega, dt=dt, harmonics=harmonics,
                wake_rows=rows, inflow=inflow, far_rows=far_rows, far_step=far_step)
