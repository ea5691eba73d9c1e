"""Defaults a case takes when the user leaves them out (theory sec. 6.2, 8.3): the reference
quantities from the geometry and the wake step and length. Numpy, concrete values only; the
builders, the case-file reader and :class:`~fduvlm.core.case.Case` all call these."""

from __future__ import annotations

import math

import numpy as np

from ..errors import check_int, check_positive
from .geometry import nodes_at_rest


def wing_reference(wing, moment_fraction: float = 0.25):
    """Planform area, mean geometric chord, span; moments about the root quarter chord."""
    from .case import Reference

    o = np.asarray(wing.origin, dtype=float)
    return Reference(area=float(wing.area), chord=float(wing.mean_chord), span=float(wing.span),
                     point=tuple(o + np.array([moment_fraction * float(wing.root_chord), 0, 0])))


def rotor_reference(radius, chord, blades, hub=(0.0, 0.0, 0.0), axis=(0.0, 0.0, 1.0),
                    root_cutout=0.2):
    """Reference for wing-style coefficients of a rotor (blade area, blade chord) and the
    rotor reference for CT, CQ, CP."""
    from .case import Reference, RotorReference

    area = blades * chord * radius * (1.0 - root_cutout)
    up = tuple(np.asarray(axis, float) / np.linalg.norm(np.asarray(axis, float)))
    return (Reference(area=area, chord=chord, span=radius, point=tuple(hub), up=up),
            RotorReference(radius=radius, hub=tuple(hub), axis=tuple(axis)))


def _lateral_axis(velocity, up):
    v = np.asarray(velocity, dtype=float)
    u = np.asarray(up, dtype=float)
    u = u / np.linalg.norm(u)
    d = v / np.linalg.norm(v) if np.linalg.norm(v) > 0 else np.array([1.0, 0.0, 0.0])
    y = np.cross(u, d)
    return y / np.linalg.norm(y) if np.linalg.norm(y) > 1e-9 else np.array([0.0, 1.0, 0.0])


def surface_reference(surfaces, velocity, up=(0.0, 0.0, 1.0)):
    """The reference of a hand-built case (eq. 8.3): a single :class:`Wing` gives its own
    (:func:`wing_reference`); otherwise, from the nodes at t = 0, the area of every panel
    projected on the plane normal to ``up``, the span as the extent of all nodes along the
    lateral axis ``up x v_inf``, the mean geometric chord area / span, and the moment point
    at the quarter chord of the first surface's middle chord line."""
    from .case import Reference
    from .geometry import Wing

    if len(surfaces) == 1 and isinstance(surfaces[0].geometry, Wing):
        g = surfaces[0].geometry
        r = wing_reference(g)
        return Reference(r.area, r.chord, r.span, r.point, tuple(float(x) for x in up))
    u = np.asarray(up, dtype=float)
    u = u / np.linalg.norm(u)
    y = _lateral_axis(velocity, u)
    area, pts = 0.0, []
    for s in surfaces:
        X = nodes_at_rest(s.geometry)
        d1 = X[1:, 1:] - X[:-1, :-1]
        d2 = X[:-1, 1:] - X[1:, :-1]
        area += float(np.sum(np.abs(np.cross(d1, d2) @ u)) / 2.0)
        pts.append(X.reshape(-1, 3))
    P = np.concatenate(pts)
    span = float(np.ptp(P @ y))
    X0 = nodes_at_rest(surfaces[0].geometry)
    mid = X0[:, X0.shape[1] // 2]
    point = mid[0] + 0.25 * (mid[-1] - mid[0])
    return Reference(area=area, chord=area / span, span=span,
                     point=tuple(float(x) for x in point), up=tuple(float(x) for x in up))


def _strips(grids):
    """Every spanwise strip of every node grid ``[nc+1, ns+1, 3]`` (numpy): its panel area and
    its leading-to-trailing-edge distance (the mean of its two edges), as two flat arrays."""
    areas, chords = [], []
    for X in grids:
        X = np.asarray(X, dtype=float)
        d1 = X[1:, 1:] - X[:-1, :-1]
        d2 = X[:-1, 1:] - X[1:, :-1]
        areas.append(np.linalg.norm(np.cross(d1, d2), axis=-1).sum(axis=0) / 2.0)  # [ns]
        edge = np.linalg.norm(X[-1] - X[0], axis=-1)  # [ns+1]
        chords.append(0.5 * (edge[1:] + edge[:-1]))
    return np.concatenate(areas), np.concatenate(chords)


def lattice_measures(grids):
    """``(chord, area)`` of a lattice given as its node grids: the area-weighted mean chord
    ``sum_j A_j c_j / sum_j A_j`` (m) and the panel area ``sum_j A_j`` (m^2) over every
    spanwise strip j (area ``A_j``, leading-to-trailing-edge distance ``c_j``; eq. 3.2, 3.2b)."""
    a, c = _strips(grids)
    return float(np.sum(a * c) / np.sum(a)), float(np.sum(a))


def _nodes_at_rest(surfaces):
    return [nodes_at_rest(s.geometry) for s in surfaces]


def lattice_chord(surfaces):
    """The lattice's area-weighted mean chord at t = 0 (m; theory eq. 3.2), the length the
    default vortex core is a fraction of (:func:`lattice_measures`), the mean aerodynamic
    chord of a planar wing. It depends on the nodes only: not on the reference, the frame or
    the way the geometry is described (a :class:`Wing` and the same nodes as a mesh agree)."""
    return lattice_measures(_nodes_at_rest(surfaces))[0]


def lattice_area(surfaces):
    """The lattice's panel area at t = 0 (m^2; every surface, not projected: eq. 3.2b)."""
    return lattice_measures(_nodes_at_rest(surfaces))[1]


def surfaces_size(surfaces):
    """Largest extent of the lattice (m) and the chord of the first surface (m)."""
    P = np.concatenate([nodes_at_rest(s.geometry).reshape(-1, 3)
                        for s in surfaces])
    X0 = nodes_at_rest(surfaces[0].geometry)
    chord = float(np.max(np.linalg.norm(X0[-1] - X0[0], axis=-1)))
    return float(np.max(np.ptp(P, axis=0))), chord


def default_wake(surfaces, velocity, omega, moving, harmonics, rotor=False, rows=None,
                 dt=None, steps_per_period=None, whole_steps=False):
    """Wake rows and step (theory sec. 6.2).

    * given ``dt`` or ``steps_per_period`` (dt = T/steps): used as is;
    * moving wing: wake panel length matched to the chordwise bound panel, ``|v| dt = c/nc``
      (the Katz-Plotkin trailing-edge treatment is most accurate there), but at most
      ``T / (8 N)`` so that the shed wake resolves every harmonic at high reduced frequency;
      rows covering max(3 periods, 20 chords), at most 600;
    * rotor: 36 steps per revolution, 2 revolutions;
    * steady: one long row, ``dt = 50 * size / |v|`` with size the lattice's largest extent
      (the span of a wing, found from its nodes);
    * ``whole_steps`` (time-marching): a default dt is rounded to divide the period.
    """
    from .case import Flow

    Flow(tuple(velocity)).validate()
    check_positive("motion.omega", omega)
    vmag = float(np.linalg.norm(np.asarray(velocity, dtype=float)))
    T = 2.0 * math.pi / float(omega)
    if steps_per_period is not None:
        steps_per_period = check_int("wake.steps_per_period", steps_per_period, 1)
        dt = T / steps_per_period
    if not moving:
        if dt is None:
            dt = 50.0 * surfaces_size(surfaces)[0] / max(vmag, 1e-300) / (rows or 1)
        return (rows or 1), float(dt)
    if rotor:
        if dt is None:
            dt = T / 36
        if rows is None:
            rows = int(round(2 * T / dt))
        return int(rows), float(dt)
    if dt is None or rows is None:
        chord = surfaces_size(surfaces)[1]
    if dt is None:
        nc = surfaces[0].nc
        # the chordwise panel, but at least 8 steps per harmonic of the period (theory 6.2)
        dt = min(chord / nc / vmag, T / (8 * max(int(harmonics), 1)))
        if whole_steps:
            dt = T / max(1, round(T / dt))
    if rows is None:
        length = max(3 * T * vmag, 20 * chord)
        rows = int(min(600, math.ceil(length / (vmag * dt))))
    return int(rows), float(dt)
