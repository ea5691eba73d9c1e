"""Fourier maps between the 2N+1 time instances and the harmonic coefficients.

Layout of a coefficient vector (paper eq. 5, theory eq. 2.1):
``[a0, a1, b1, ..., aN, bN]`` with ``x(t) = a0 + sum_k a_k cos(k w t) + b_k sin(k w t)``.
Instances ``t_i = i T / M``, ``M = 2N + 1`` (theory eq. 2.2).
"""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np


def n_instances(N: int) -> int:
    """Number of time instances ``M = 2N + 1``."""
    return 2 * int(N) + 1


def instance_times(N: int, omega, xp=jnp):
    """Time instances ``t_i = i T/M``, shape ``[M]`` (theory eq. 2.2); ``xp=numpy`` for
    concrete values without JAX."""
    M = n_instances(N)
    return xp.arange(M) * (2.0 * xp.pi / omega) / M


def basis(t, N: int, omega, xp=jnp):
    """Fourier basis ``P(t)`` (paper eq. 6): shape ``[..., M]``. ``xp``: the array module
    (``numpy`` evaluates concrete inputs without JAX, as :func:`evaluate` does)."""
    t = xp.asarray(t)
    if N == 0:
        return xp.ones(t.shape + (1,))
    k = xp.arange(1, N + 1)
    wt = omega * t[..., None] * k
    cs = xp.stack([xp.cos(wt), xp.sin(wt)], axis=-1).reshape(t.shape + (2 * N,))
    return xp.concatenate([xp.ones(t.shape + (1,)), cs], axis=-1)


def basis_dt(t, N: int, omega):
    """Time derivative of :func:`basis` (theory eq. 2.4): shape ``[..., M]``."""
    t = jnp.asarray(t)
    if N == 0:
        return jnp.zeros(t.shape + (1,))
    k = jnp.arange(1, N + 1)
    wt = omega * t[..., None] * k
    kw = omega * k
    cs = jnp.stack([-kw * jnp.sin(wt), kw * jnp.cos(wt)], axis=-1).reshape(t.shape + (2 * N,))
    return jnp.concatenate([jnp.zeros(t.shape + (1,)), cs], axis=-1)


def analysis_matrix(N: int) -> np.ndarray:
    """Matrix ``Q`` with ``coeffs = Q @ values_at_instances`` (inverse DFT, eq. 2.3).

    Independent of omega because ``omega t_i = 2 pi i / M``.
    """
    M = n_instances(N)
    phase = 2.0 * np.pi * np.arange(M) / M
    rows = [np.full(M, 1.0 / M)]
    for k in range(1, N + 1):
        rows.append(2.0 / M * np.cos(k * phase))
        rows.append(2.0 / M * np.sin(k * phase))
    return np.array(rows)


def to_fourier(values, N: int):
    """Fourier coefficients of samples at the instances (axis 0), eq. 2.3."""
    return jnp.tensordot(jnp.asarray(analysis_matrix(N)), values, axes=(1, 0))


def evaluate(coeffs, t, N: int, omega):
    """Evaluate a Fourier series (coefficients on axis 0) at times ``t``: ``[len(t), ...]``.
    Numpy inputs are evaluated with numpy (no JAX dispatch: a results file's plots)."""
    xp = np if all(isinstance(x, (np.ndarray, float, int, np.floating))
                   for x in (coeffs, t, omega)) else jnp
    return xp.tensordot(basis(t, N, omega, xp), coeffs, axes=(-1, 0))


def interpolation_weights(t, N: int, omega):
    """Trigonometric interpolation weights ``w[..., m]`` with ``x(t) = sum_m w_m x(t_m)``
    (eq. 2.5). Exact for band-limited signals of at most N harmonics."""
    return basis(t, N, omega) @ jnp.asarray(analysis_matrix(N))


def derivative_matrix(N: int, omega):
    """Spectral differentiation matrix ``D[i, m]``: ``xdot(t_i) = sum_m D_im x(t_m)`` (eq. 2.4)."""
    return basis_dt(instance_times(N, omega), N, omega) @ jnp.asarray(analysis_matrix(N))


def periodic_derivative_matrix(n: int, omega):
    """``D[i, m]`` differentiating ``n`` equally spaced samples of one period (spacing T/n)
    through their trigonometric interpolant (eq. 2.4 for any n; the Nyquist term of even n,
    which a sampled signal cannot resolve, is dropped). For odd n it is
    :func:`derivative_matrix` with ``N = (n - 1) / 2``."""
    k = np.fft.fftfreq(n, d=1.0 / n)
    if n % 2 == 0:
        k[n // 2] = 0.0
    F = np.fft.fft(np.eye(n), axis=0)
    D = np.real(np.fft.ifft(1j * k[:, None] * F, axis=0))
    return jnp.asarray(D) * omega
