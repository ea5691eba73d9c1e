"""Periodic free wake solved as a root (theory sec. 14): exact equivalence with the free-wake
march at M = T/dt, Newton's quadratic convergence, Anderson relaxation to the same root,
implicit-function gradients against central differences, reports that never hide a failure."""

import dataclasses
import json
import math
import warnings

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import fduvlm as f
from fduvlm.cases import plunging_wing_case, rotor_case
from fduvlm.core import freewake as fw
from fduvlm.freewake import solve_free
from fduvlm.reference import march_results

M = 9  # instances = steps per period: the trigonometric shift is the exact next instance


def _wing():
    return plunging_wing_case(span=4.0, chord=1.0, amplitude=0.25, k=0.5, nc=2, ns=4,
                              harmonics=4, rows=18, dt=2 * math.pi / M, alpha=0.08)


def _rotor():
    return rotor_case(radius=1.0, chord=0.15, blades=2, pitch=0.25, omega=10.0,
                      advance_ratio=0.1, nc=1, ns=4, harmonics=4, rows=18,
                      dt=2 * math.pi / 10 / M)


def _first_harmonic(res, name):
    four = np.asarray(res.fourier[name])
    return four[1] + 1j * four[2]


def _assert_equals_free_march(case, coeff, method):
    free = solve_free(case, method=method)
    w = free.extra["wake"]
    assert w["converged"] and w["residual"] <= 1e-10, w
    assert w["iterations"] <= (15 if method == "newton" else 200), w
    march, mr = march_results(case, periods=40, wake="free", progress=False)
    g = mr.gamma
    # the march has reached its periodic state
    assert np.abs(g[-M:] - g[-2 * M:-M]).max() <= 1e-12 * np.abs(g).max()
    for a, b in zip(free.wake_nodes, march.wake_nodes, strict=True):
        assert np.abs(a - b).max() <= 1e-8 * np.abs(b).max()
    te = np.abs(free.gamma_te - march.gamma_te).max() / np.abs(march.gamma_te).max()
    assert te <= 1e-8, te
    m_free, m_march = free.mean[coeff], march.mean[coeff]
    assert abs(m_free - m_march) <= 1e-8 * abs(m_march), (m_free, m_march)
    h_free, h_march = _first_harmonic(free, coeff), _first_harmonic(march, coeff)
    assert abs(h_free - h_march) <= 1e-8 * max(abs(h_march), abs(m_march))
    # and the free wake is not the prescribed one: the check above has something to check
    pres = f.solve(case)
    assert abs(pres.mean[coeff] - m_march) > 1e-4 * abs(m_march)
    return free, march


@pytest.mark.slow
def test_periodic_free_wake_equals_free_march_plunging_wing():
    free, _ = _assert_equals_free_march(_wing(), "CL", "newton")
    hist = np.asarray(free.extra["wake"]["residual_history"])
    print("Newton relative residuals (plunging wing):", hist)
    # quadratic near the root: once below 1e-2, each step at most ~ the square of the last
    # (round-off, ~1e-15, excluded)
    pairs = [(a, b) for a, b in zip(hist[:-1], hist[1:], strict=True) if a < 1e-2 and b > 1e-13]
    assert pairs and all(b <= 10 * a**2 for a, b in pairs), hist


@pytest.mark.slow
def test_periodic_free_wake_equals_free_march_climbing_rotor():
    free, march = _assert_equals_free_march(_rotor(), "CT", "anderson")
    print("Anderson relative residuals (rotor):", free.extra["wake"]["residual_history"])
    # the wake of a 2-blade rotor in climb contracts: tip trailer inside the tip after
    # one revolution, as in the march
    tip = free.wake_nodes[0][0, M, -1]
    assert np.hypot(tip[0], tip[1]) < 0.99
    # N = 0: steady in the rotating frame, one instance, time shifts by rotation (eq. 14.10):
    # the same root at t = 0 (before, N = 0 convected the rows without turning them)
    zero = solve_free(_rotor().replace(harmonics=0))
    assert zero.extra["wake"]["converged"] and zero.gamma_te.shape[0] == 1
    for a, b in zip(zero.wake_nodes, march.wake_nodes, strict=True):
        assert np.abs(a[0] - b[0]).max() <= 1e-8 * np.abs(b).max()
    assert np.abs(zero.gamma_te[0] - march.gamma_te[0]).max() <= 1e-8 * np.abs(
        march.gamma_te).max()
    assert abs(zero.mean["CT"] - march.mean["CT"]) <= 1e-8 * march.mean["CT"]


@pytest.mark.slow
def test_anderson_relaxation_reaches_the_newton_root():
    case = _wing()
    a = solve_free(case, method="anderson", maxiter=60)
    n = solve_free(case, method="newton")
    wa = a.extra["wake"]
    assert wa["converged"] and wa["iterations"] > n.extra["wake"]["iterations"]
    for x, y in zip(a.wake_nodes, n.wake_nodes, strict=True):
        assert np.abs(x - y).max() <= 1e-8 * np.abs(y).max()
    # a tolerance it cannot reach: stops, says so, returns finite numbers
    with pytest.warns(UserWarning, match="did not converge"):
        b = solve_free(case, method="anderson", maxiter=60, tol=1e-300)
    wb = b.extra["wake"]
    assert not wb["converged"] and np.isfinite(wb["residual"]) and wb["iterations"] == 60
    # stopped short, it returns its best iterate and that iterate's residual
    assert wb["residual"] == min(wb["residual_history"])


def test_unreachable_tolerance_and_non_finite_start_are_reported():
    case = _wing()
    with pytest.warns(UserWarning, match="did not converge"):
        r = solve_free(case, tol=1e-300, method="newton")
    w = r.extra["wake"]
    assert not w["converged"] and np.isfinite(w["residual"]) and w["residual"] < 1e-12
    assert all(np.isfinite(w["residual_history"]))
    bad = jnp.full_like(fw.prescribed_start(case), jnp.nan)
    with pytest.raises(FloatingPointError, match="non-finite"):
        solve_free(case, start=bad, method="newton")
    with pytest.raises(f.FduvlmInputError, match="start"):
        solve_free(case, start=bad[:, :-1], method="newton")
    with pytest.raises(f.FduvlmInputError, match="wake.solver"):
        solve_free(case, method="picard")
    with pytest.raises(f.FduvlmInputError, match="wake.tolerance"):
        solve_free(case, tol=0.0)
    from fduvlm.cases import steady_wing_case

    with pytest.raises(f.FduvlmInputError, match="wake.model"):
        solve_free(steady_wing_case(nc=1, ns=2))


def _fd_check(fun, p, h):
    g = np.asarray(jax.grad(fun)(jnp.asarray(p)))
    for i in range(len(p)):
        e = np.zeros(len(p))
        e[i] = h[i]
        fd = (float(fun(jnp.asarray(p + e))) - float(fun(jnp.asarray(p - e)))) / (2 * h[i])
        assert abs(g[i] - fd) <= 1e-6 * abs(fd), (i, g[i], fd)
    return g


@pytest.mark.slow
def test_free_wake_gradients_match_central_differences():
    # rotor: mean CT w.r.t. blade pitch (geometry leaf) and climb speed (flow leaf), at
    # N = 0 (the rotating-frame shifts of eq. 14.10, traced; N >= 1 is the wing's below)
    rotor = _rotor().replace(harmonics=0)

    def ct(p):
        surfs = tuple(dataclasses.replace(s, geometry=dataclasses.replace(s.geometry, pitch=p[0]))
                      for s in rotor.surfaces)
        c = rotor.replace(surfaces=surfs, flow=f.Flow((0.0, 0.0, -p[1]), rotor.flow.density))
        return fw.solve_case_free(c)[0].mean["CT"]

    g = _fd_check(ct, np.array([0.25, 1.0]), [1e-5, 1e-4])
    assert g[0] > 0 and g[1] < 0  # more pitch, more thrust; faster climb, less
    # wing: mean CD w.r.t. plunge amplitude (motion leaf) and span (geometry leaf)
    wing = _wing()

    def cd(p):
        s = wing.surfaces[0]
        s = dataclasses.replace(s, geometry=dataclasses.replace(s.geometry, span=p[1]),
                                motion=f.Plunge(p[0]))
        return fw.solve_case_free(wing.replace(surfaces=(s,)))[0].mean["CD"]

    _fd_check(cd, np.array([0.25, 4.0]), [1e-5, 1e-4])


@pytest.mark.slow
def test_case_file_free_wake_writes_the_wake_report(tmp_path):
    from fduvlm.cli import main

    toml = tmp_path / "free.toml"
    toml.write_text("""
name = "free_plunge"
[flow]
velocity = [1.0, 0.0, 0.0]
density = 1.225
[surface]
kind = "wing"
span = 4.0
chord = 1.0
alpha_deg = 4.0
panels_chordwise = 2
panels_spanwise = 4
[motion]
kind = "plunge"
amplitude = 0.25
omega = 1.0
[solver]
harmonics = 4
[wake]
model = "free"
rows = 18
steps_per_period = 9
""")
    assert main(["run", str(toml), "-o", str(tmp_path / "out"), "--no-vtk", "--no-plots"]) == 0
    data = json.loads((tmp_path / "out" / "results.json").read_text())
    w = data["wake"]
    for k in ("model", "method", "iterations", "residual_history", "converged",
              "wall_time_s"):
        assert k in w
    assert w["model"] == "free" and w["method"] == "frequency" and w["converged"]
    assert w["residual_history"][-1] <= 1e-10
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        bad = toml.read_text().replace('model = "free"', 'model = "prescribed"\nsolver = "newton"')
        toml.write_text(bad)
        assert main(["run", str(toml), "-o", str(tmp_path / "o2"), "--no-vtk",
                     "--no-plots"]) == 2


@pytest.mark.slow
def test_far_wake_stands_in_for_the_missing_rows():
    """Eq. 14.9: 18 free rows + 18 far-wake rows give the thrust of 36 free rows (measured
    0.1%), where the truncated 18-row wake is 2.6% high."""
    base = _rotor()
    short = solve_free(base).mean["CT"]
    far = solve_free(base, far_rows=18)
    long_ = solve_free(base.replace(wake_rows=36)).mean["CT"]
    assert far.extra["wake"]["converged"] and far.extra["wake"]["far_rows"] == 18
    assert far.wake_rows == 36 and far.wake_nodes[0].shape[1] == 37
    assert abs(far.mean["CT"] - long_) < 0.1 * abs(short - long_), (short, far.mean["CT"], long_)


@pytest.mark.slow
def test_difference_from_the_free_march_falls_spectrally_with_harmonics():
    """dt = T/21 (examples/free_wake_spectral.py, a symmetric plunge: odd harmonics): the
    trailing-edge circulation's difference from the free march falls at least 10x per two
    harmonics from N = 1 to 5 (measured 5.5e-4, 4.5e-6, 2.7e-7; N = 7: 3.7e-8, 7x), the
    first-harmonic CL's from 2.7e-4 to below 1e-7 (it levels at 1e-8 from N = 3), and both
    reach round-off at M = 21 = T/dt."""
    from ..conftest import load_example

    ex = load_example("free_wake_spectral")
    err = ex.errors((1, 3, 5, 10))
    print({N: (e["gamma"], e["cl1"]) for N, e in err.items()})
    for a, b in ((1, 3), (3, 5)):
        assert err[b]["gamma"] < 0.1 * err[a]["gamma"], err
    assert err[3]["cl1"] < 0.1 * err[1]["cl1"] and err[5]["cl1"] < 1e-7, err
    assert err[10]["gamma"] < 1e-10 and err[10]["cl1"] < 1e-10, err


@pytest.mark.slow
def test_hover_that_does_not_converge_says_so():
    """Hover (theory sec. 14, end): the periodic root is not reached; the solve must say so --
    a warning, converged = false, the best iterate's finite residual -- and return finite loads."""
    case = rotor_case(radius=1.0, chord=0.1, blades=2, pitch=math.radians(8), omega=20.0,
                      advance_ratio=0.0, nc=1, ns=4, harmonics=0, rows=18,
                      dt=2 * math.pi / 20 / M)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # the figure-of-merit flag
        with pytest.warns(UserWarning, match="did not converge"):
            r = solve_free(case, maxiter=40, far_rows=M)
    w = r.extra["wake"]
    assert not w["converged"] and w["iterations"] == 40
    assert np.all(np.isfinite(w["residual_history"])) and w["residual"] > w["tolerance"]
    assert w["residual"] == min(w["residual_history"])
    assert np.isfinite(r.mean["CT"]) and r.mean["CT"] > 0
