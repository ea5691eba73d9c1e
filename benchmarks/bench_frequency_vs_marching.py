"""Frequency-domain solve vs time-marching UVLM: wall time to the same periodic answer.

"The same" = the CL first-harmonic amplitude (a 2-blade rotor has no 1/rev: CT's 2/rev, the
blade-passage harmonic) within 1e-3 relative of each method's
own converged value at the same dt and wake (frequency: M = T/dt instances, where it equals
the marching periodic state exactly; marching: 40 periods). The smallest N and the smallest
number of periods that reach it are found, and the shortest wake (whole periods of rows) with
which the frequency solve at that N still does - the march's wake is as long as it has
marched, at most the case's rows, so each method runs with the wake it needs; then both are
timed: first call (with JIT compilation) and repeated call (least of 9; the compiled solve
against the compiled march, neither with the results and checks of the user-facing calls),
side by side in one run, the repeated calls of the two methods alternating (a busy machine
slows both alike; before, each method's calls ran in a block of their own, minutes apart).

Run: python benchmarks/bench_frequency_vs_marching.py
"""

import math
import time

import jax
import numpy as np
from _side_by_side import alternating, least  # benchmarks/_side_by_side.py

import fduvlm as f
from fduvlm import _compile, api
from fduvlm.cases import plunging_wing_case, rotor_case
from fduvlm.reference import march, march_results

TOL = 1e-3
REPEAT = 9  # repeated calls: the least of 9, the two methods' calls alternating


def amp(res, name, k=1):
    four = np.asarray(res.fourier[name])
    return float(np.hypot(four[2 * k - 1], four[2 * k]))


def freq_amp(case, name, k=1):
    return amp(api.results_from_solution(case, jax.jit(f.solve_case)(case)), name, k)


def timed_frequency(case):
    """First call of ``f.solve`` (compilation included) and the compiled solve, warmed."""
    _compile.CACHE.clear()
    jax.clear_caches()
    t0 = time.perf_counter()
    r = f.solve(case)
    first = time.perf_counter() - t0
    # repeated: the compiled solve, the counterpart of march() (which returns raw arrays);
    # f.solve adds the results and the post-solve checks (proximity, reference, flags)
    solve = jax.jit(f.solve_case)
    jax.block_until_ready(solve(case).gamma)
    r.extra["api_repeated_s"] = least(lambda: f.solve(case, validate=False), REPEAT)
    return r, first, lambda: solve(case).gamma


def timed_marching(case, periods):
    """First call of the march (compilation included) and the march, warmed."""
    _compile.CACHE.clear()
    jax.clear_caches()
    t0 = time.perf_counter()
    r, _ = march_results(case, periods=periods, progress=False)
    first = time.perf_counter() - t0
    return r, first, lambda: march(case, periods=periods, progress=False)


def study(label, make, coef, n_exact, k=1):
    print(f"\n== {label} ==")
    ref_f = freq_amp(make(n_exact), coef, k)
    N_ok = None
    for N in range(k, n_exact + 1):
        e = abs(freq_amp(make(N), coef, k) / ref_f - 1)
        print(f"  frequency N = {N:2d}: |{coef}_{k}| error {e:.2e}")
        if e < TOL:
            N_ok = N
            break
    case_m = make(max(k, 1))
    ref_m = amp(march_results(case_m, periods=40, progress=False)[0], coef, k)
    p_ok = None
    for p in (1, 2, 3, 4, 6, 8, 10, 12, 16, 20, 25, 30):
        e = abs(amp(march_results(case_m, periods=p, progress=False)[0], coef, k) / ref_m - 1)
        print(f"  marching {p:2d} periods: |{coef}_{k}| error {e:.2e}")
        if e < TOL:
            p_ok = p
            break
    case_ok = make(N_ok)
    spp, full = steps_per_period(case_ok), case_ok.wake_rows
    rows_ok = full
    for rows in range(spp, full, spp):
        e = abs(freq_amp(make(N_ok, rows), coef, k) / ref_f - 1)
        print(f"  frequency N = {N_ok}, {rows} wake rows: |{coef}_{k}| error {e:.2e}")
        if e < TOL:
            rows_ok = rows
            break
    rf, f_first, f_run = timed_frequency(make(N_ok, rows_ok))
    rm, m_first, m_run = timed_marching(case_m, p_ok)
    f_rep, m_rep = alternating(f_run, m_run, REPEAT)
    # the same calls with each case's leaves on the device once (jax.device_put), as a caller
    # that repeats the solve keeps them: a call then moves no host scalars (61 leaves on the
    # rotor, about 0.13 ms a call of the frequency solve, once a period in the march)
    dev_f, dev_m = jax.device_put(make(N_ok, rows_ok)), jax.device_put(case_m)
    solve = jax.jit(f.solve_case)
    jax.block_until_ready(solve(dev_f).gamma)
    march(dev_m, periods=p_ok, progress=False)
    fd_rep, md_rep = alternating(lambda: solve(dev_f).gamma,
                                 lambda: march(dev_m, periods=p_ok, progress=False), REPEAT)
    print(f"  converged |{coef}_{k}|: frequency {ref_f:.6f}, marching {ref_m:.6f} "
          f"(differ by {abs(ref_f / ref_m - 1):.2e}: dG/dt spectral vs 2nd-order FD)")
    print(f"  frequency N = {N_ok}, {rows_ok} wake rows: first call {f_first:.3f} s, "
          f"repeated {f_rep * 1e3:.1f} ms "
          f"(f.solve with results and checks: {rf.extra['api_repeated_s'] * 1e3:.1f} ms)")
    print(f"  marching {p_ok} periods ({p_ok * rm.extra['steps_per_period']} steps, wake "
          f"{min(p_ok * rm.extra['steps_per_period'], full)} rows at the end): first call "
          f"{m_first:.3f} s, repeated {m_rep * 1e3:.1f} ms")
    print(f"  ratio marching/frequency: first call {m_first / f_first:.2f}x, "
          f"repeated {m_rep / f_rep:.2f}x (target >= 10x)")
    print(f"  the case on the device (jax.device_put once): frequency {fd_rep * 1e3:.1f} ms, "
          f"marching {md_rep * 1e3:.1f} ms, ratio {md_rep / fd_rep:.2f}x")


def steps_per_period(case):
    return int(round(2 * math.pi / abs(float(case.omega)) / float(case.dt)))


def main():
    print(f"devices: {jax.devices()}")

    def wing(N, rows=100):  # AR 4, 4 x 16 panels, k = 0.5, h = c/4, 25 steps per period, 4 periods
        return plunging_wing_case(span=4.0, chord=1.0, amplitude=0.25, k=0.5, nc=4, ns=16,
                                  harmonics=N, rows=rows, dt=2 * math.pi / 25)

    def rotor(N, rows=54):  # 2 blades, mu = 0.2 edgewise plus an inflow of 0.05 Omega R through the
        # disk (an in-plane prescribed wake would cut through the blades), 27 steps per
        # revolution, 2 revolutions of wake
        c = rotor_case(radius=1.0, chord=0.1, blades=2, pitch=0.2, omega=20.0,
                       advance_ratio=0.2, flow="edgewise", nc=2, ns=8, harmonics=N,
                       rows=rows, dt=2 * math.pi / 20 / 27)
        # the march's prescribed wake is the freestream one (theory 15.7)
        return c.replace(flow=f.Flow((4.0, 0.0, -1.0), c.flow.density), inflow="freestream")

    study("AR-4 plunging wing, 4x16, k = 0.5, h = c/4", wing, "CL", 12)
    study("2-blade rotor, mu = 0.2 with inflow, 2x8 per blade (CT 2/rev)", rotor, "CT", 13,
          k=2)


if __name__ == "__main__":
    main()
