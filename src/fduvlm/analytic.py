"""Closed-form references for verification (theory sec. 10)."""

from __future__ import annotations

import numpy as np
from scipy.special import hankel2


def theodorsen(k):
    """Theodorsen's function ``C(k) = H1(k) / (H1(k) + i H0(k))`` (Hankel, 2nd kind),
    k = omega b / U with b the semichord (eq. 10.1)."""
    k = np.asarray(k, dtype=float)
    h0 = hankel2(0, k)
    h1 = hankel2(1, k)
    return h1 / (h1 + 1j * h0)


def plunge_lift_amplitude(k, h_over_c):
    """Complex first-harmonic lift coefficient of a 2-D plate plunging as
    ``z(t) = h sin(omega t)`` (z up), ``CL(t) = Re(CL_hat e^{i omega t})`` (eq. 10.2):

        CL_hat = (z_hat / b) (pi k^2 - 2 pi i k C(k)),   z_hat = -i h,  b = c/2.
    """
    z_over_b = -1j * 2.0 * h_over_c
    return z_over_b * (np.pi * k**2 - 2j * np.pi * k * theodorsen(k))


def garrick_thrust_coefficient(k, h_over_c):
    """Mean thrust coefficient ``CT = -mean CD`` of a 2-D plate in pure plunge ``h sin wt``
    (Garrick 1936, eq. 10.3): ``CT = 4 pi k^2 (h/c)^2 (F^2 + G^2)`` with ``C = F + iG``
    (leading-edge suction included; chord-based, so that the quasi-steady limit k -> 0 is
    ``2 pi mean(alpha_eff^2)``)."""
    C = theodorsen(k)
    return 4.0 * np.pi * k**2 * h_over_c**2 * (C.real**2 + C.imag**2)


def garrick_power_coefficient(k, h_over_c):
    """Mean input power coefficient ``CPin = P / (q c U)`` of a 2-D plate in pure plunge
    ``h sin wt`` (Garrick 1936, eq. 10.3a): the work rate against the lift,
    ``P = -mean(L zdot) = q c U 4 pi k^2 (h/c)^2 F``; the propulsive efficiency is
    ``CT / CPin = (F^2 + G^2) / F`` (1 as k -> 0, 1/2 as k -> infinity)."""
    C = theodorsen(k)
    return 4.0 * np.pi * k**2 * h_over_c**2 * C.real


def elliptic_lift_slope(aspect_ratio):
    """Prandtl lifting-line lift slope of an elliptic wing, ``2 pi AR / (AR + 2)``."""
    return 2.0 * np.pi * aspect_ratio / (aspect_ratio + 2.0)


def helmbold_lift_slope(aspect_ratio):
    """Helmbold's low-aspect-ratio correction, ``2 pi AR / (2 + sqrt(AR^2 + 4))``."""
    return 2.0 * np.pi * aspect_ratio / (2.0 + np.sqrt(aspect_ratio**2 + 4.0))


def lifting_line_lift_slope(aspect_ratio, taper=1.0, n_terms=60):
    """Prandtl lifting-line lift slope of a straight, untwisted, trapezoidal wing by
    Glauert's Fourier method with a 2-D slope of 2 pi (eq. 10.4):

        sum_n A_n sin(n th) (1 + n mu / sin th) = mu alpha,  mu = pi c(th) / (2 b),
        CL = pi AR A_1.

    Symmetric loading: odd n only, collocated at ``n_terms`` stations on the half span.
    """
    n = 2 * np.arange(n_terms) + 1
    th = (np.arange(n_terms) + 0.5) * (0.5 * np.pi) / n_terms  # (0, pi/2)
    # chord c(th) for y = -(b/2) cos th, root chord cr, planform area S = b cr (1 + taper)/2
    b = 1.0
    cr = 2.0 * b / (aspect_ratio * (1.0 + taper))
    chord = cr * (1.0 - (1.0 - taper) * np.abs(np.cos(th)))
    mu = np.pi * chord / (2.0 * b)
    sin_nth = np.sin(np.outer(th, n))
    A = sin_nth * (1.0 + np.outer(mu / np.sin(th), n))
    coef = np.linalg.solve(A, mu)  # alpha = 1 rad
    return np.pi * aspect_ratio * coef[0]


def bemt_thrust_coefficient(theta, blades, chord_over_radius, root_cutout=0.2, climb_ratio=0.0,
                            lift_slope=2.0 * np.pi, tip_loss=True, n=400):
    """Blade-element momentum thrust coefficient of an untwisted, untapered rotor in hover or
    axial climb (eq. 10.5; Leishman, Principles of Helicopter Aerodynamics, eq. 3.121-3.125):
    annulus by annulus ``lambda = sqrt(a^2 + sigma C_la theta r / (8F)) - a``,
    ``a = sigma C_la / (16F) - lambda_c / 2``, Prandtl's tip loss ``F = (2/pi) arccos(exp(-f))``,
    ``f = (N_b / 2)(1 - r) / lambda`` iterated to a fixed point, and
    ``C_T = int sigma C_la / 2 (theta r^2 - lambda r) dr`` from the root cut-out to the tip
    (no drag, no root loss). ``theta`` in radians, ``climb_ratio = V_c / (Omega R)``."""
    sigma = blades * chord_over_radius / np.pi
    r = root_cutout + (1.0 - root_cutout) * (np.arange(n) + 0.5) / n
    dr = (1.0 - root_cutout) / n
    F = np.ones_like(r)

    def inflow(F):
        a = sigma * lift_slope / (16.0 * F) - climb_ratio / 2.0
        return np.sqrt(a**2 + sigma * lift_slope * theta * r / (8.0 * F)) - a

    lam = inflow(F)
    for _ in range(500 if tip_loss else 0):
        f = 0.5 * blades * (1.0 - r) / np.maximum(lam, 1e-12)
        F_new = 2.0 / np.pi * np.arccos(np.exp(-f))
        if np.max(np.abs(F_new - F)) < 1e-13:
            break
        F = 0.5 * (F + F_new)
        lam = inflow(F)
    return float(np.sum(0.5 * sigma * lift_slope * (theta * r**2 - lam * r)) * dr)
