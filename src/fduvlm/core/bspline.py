"""Clamped B-spline bases of wake age and span (theory sec. 13.1), built once with scipy and
applied as constant matrices in JAX."""

from __future__ import annotations

import numpy as np

from ..errors import FduvlmInputError, check_int


def clamped_knots(ncp: int, degree: int, cluster: float = 0.0) -> np.ndarray:
    """Clamped knot vector on [0, 1] for ``ncp`` control points. ``cluster`` >= 0 moves the
    interior knots toward 0 (the trailing edge) by ``u -> u^(1 + cluster)`` (eq. 13.1)."""
    ncp = check_int("wake.control_points", ncp, 1)
    degree = check_int("wake.degree", degree, 0)
    if degree >= ncp:
        degree = ncp - 1
    if cluster < 0 or not np.isfinite(cluster):
        raise FduvlmInputError("wake.knot_clustering", cluster, "must be a finite number >= 0")
    n_int = ncp - degree - 1
    u = np.linspace(0.0, 1.0, n_int + 2)[1:-1] ** (1.0 + cluster)
    return np.concatenate([np.zeros(degree + 1), u, np.ones(degree + 1)])


def basis(x, ncp: int, degree: int = 3, cluster: float = 0.0):
    """Values and x-derivatives of the ``ncp`` basis functions at ``x`` in [0, 1]:
    ``B[n, ncp]``, ``dB[n, ncp]`` (eq. 13.2). ``ncp = 1`` is the constant function."""
    x = np.asarray(x, dtype=float)
    if ncp == 1:
        return np.ones((x.size, 1)), np.zeros((x.size, 1))
    k = min(degree, ncp - 1)
    t = clamped_knots(ncp, k, cluster)
    B = np.empty((x.size, ncp))
    dB = np.empty((x.size, ncp))
    xx = np.clip(x, 0.0, 1.0 - 1e-14)  # right end belongs to the last interval
    from scipy.interpolate import BSpline  # here, not at import: 1 s of start-up otherwise

    for i in range(ncp):
        c = np.zeros(ncp)
        c[i] = 1.0
        s = BSpline(t, c, k)
        B[:, i] = s(xx)
        dB[:, i] = s.derivative()(xx) if k > 0 else 0.0
    B[x >= 1.0] = 0.0
    B[x >= 1.0, -1] = 1.0
    return B, dB
