import jax.numpy as jnp
import numpy as np
import pytest

from fduvlm.core import harmonic


@pytest.mark.parametrize("N", [0, 1, 3, 6])
def test_analysis_inverts_basis(N):
    omega = 1.7
    P = np.asarray(harmonic.basis(harmonic.instance_times(N, omega), N, omega))
    Q = harmonic.analysis_matrix(N)
    np.testing.assert_allclose(Q @ P, np.eye(2 * N + 1), atol=1e-13)


@pytest.mark.parametrize("N", [1, 2, 5])
def test_interpolation_and_derivative_exact_for_band_limited(N):
    omega = 2.3
    rng = np.random.default_rng(N)
    c = rng.normal(size=2 * N + 1)
    t = harmonic.instance_times(N, omega)
    vals = harmonic.evaluate(jnp.asarray(c), t, N, omega)
    np.testing.assert_allclose(harmonic.to_fourier(vals, N), c, atol=1e-12)
    tq = jnp.linspace(-3.0, 7.0, 17)
    w = harmonic.interpolation_weights(tq, N, omega)
    np.testing.assert_allclose(w @ vals, harmonic.evaluate(jnp.asarray(c), tq, N, omega),
                               atol=1e-12)
    D = harmonic.derivative_matrix(N, omega)
    exact = harmonic.basis_dt(t, N, omega) @ c
    np.testing.assert_allclose(D @ vals, exact, atol=1e-11)
    # sum of weights is one (constants are interpolated exactly)
    np.testing.assert_allclose(np.sum(np.asarray(w), axis=-1), 1.0, atol=1e-13)


def test_steady_has_one_instance():
    assert harmonic.n_instances(0) == 1
    np.testing.assert_allclose(harmonic.derivative_matrix(0, 1.0), [[0.0]])
    np.testing.assert_allclose(harmonic.interpolation_weights(jnp.array([3.0]), 0, 1.0), [[1.0]])


@pytest.mark.parametrize("n", [5, 8, 13])
def test_periodic_derivative_matrix(n):
    """Odd n: the frequency method's own matrix; any n: exact below the Nyquist frequency."""
    omega = 1.3
    D = np.asarray(harmonic.periodic_derivative_matrix(n, omega))
    if n % 2:
        np.testing.assert_allclose(D, harmonic.derivative_matrix((n - 1) // 2, omega),
                                   atol=1e-12)
    t = np.arange(n) * 2 * np.pi / omega / n
    for k in range(0, (n - 1) // 2 + 1):
        x = np.cos(k * omega * t + 0.3)
        np.testing.assert_allclose(D @ x, -k * omega * np.sin(k * omega * t + 0.3), atol=1e-12)
