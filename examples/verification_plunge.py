"""The paper's verification study (sec. IV.A, figs. 4-5): a plunging wing of amplitude c/4,
prescribed wake, CL and CD over two periods from the frequency method and the time-marching
twin, and the wake geometry.

Wing: span 8 m, chord 2 m (the paper's plunging wing, AR 4), 4 x 16 panels, freestream 1 m/s,
k = omega c / (2U) = 0.5, 25 steps per period, a wake of 4 periods (100 rows).
Run: python examples/verification_plunge.py [--out DIR]
"""

import argparse
import math
from pathlib import Path

import numpy as np

import fduvlm as f
from fduvlm.cases import plunging_wing_case
from fduvlm.reference import march_results

SPP = 25


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--out", default="verification_out")
    args = p.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)

    def case(N):
        return plunging_wing_case(span=8.0, chord=2.0, amplitude=0.5, k=0.5, velocity=1.0,
                                  nc=4, ns=16, harmonics=N, rows=4 * SPP,
                                  dt=2 * math.pi / 0.5 / SPP)

    exact = f.solve(case(12), "frequency N = 12 (M = T/dt)")  # equals the marching state
    low = f.solve(case(3), "frequency N = 3")
    m2, mr2 = march_results(case(12), "marching, 2 periods from rest", periods=2)
    m20, mr20 = march_results(case(12), "marching, 20 periods", periods=20)
    T = exact.period
    t2 = np.arange(2 * SPP) * T / SPP

    dg = np.abs(m20.gamma - exact.gamma).max() / np.abs(exact.gamma).max()
    print(f"circulation, marching periodic state vs frequency N = 12: {dg:.2e} (relative)")
    for name in ("CL", "CD"):
        d_exact = np.abs(m20.coefficients[name] - exact.coefficients[name]).max()
        d_low = np.abs(low.coefficient(name, m20.time) - m20.coefficients[name]).max()
        d_start = np.abs(m2.coefficients[name] - exact.coefficients[name]).max()
        scale = np.abs(exact.coefficients[name]).max()
        print(f"{name}: max |frequency N=12 - marching periodic| = {d_exact:.2e} "
              f"({d_exact / scale:.2%} of max |{name}|; spectral vs FD dG/dt)")
        print(f"{name}: max |frequency N=3  - marching periodic| = {d_low:.2e}")
        print(f"{name}: 2nd period from rest vs periodic: {d_start:.2e} (start-up transient)")
    print(f"mean CD: frequency {exact.mean['CD']:.5f}, marching {m20.mean['CD']:.5f}; "
          f"CL_1 amplitude: {np.hypot(*exact.fourier['CL'][1:3]):.5f} vs "
          f"{np.hypot(*m20.fourier['CL'][1:3]):.5f}")

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from fduvlm.core.loads import coefficients

    start = coefficients(case(12), mr2.force, mr2.moment, mr2.power)  # both periods from rest
    tt = np.linspace(0, 2 * T, 400)
    fig, ax = plt.subplots(2, 1, figsize=(7.5, 6), sharex=True)
    for a, name in zip(ax, ("CL", "CD"), strict=True):
        a.plot(tt / T, exact.coefficient(name, tt), "-", label="frequency, N = 12")
        a.plot(tt / T, low.coefficient(name, tt), ":", label="frequency, N = 3")
        a.plot(t2 / T, np.asarray(start[name]), "o", ms=3, label="time-marching from rest")
        a.set_ylabel(name)
        a.grid(alpha=0.3)
    ax[0].legend(fontsize=8)
    ax[1].set_xlabel("t / T")
    ax[0].set_title("plunging wing, h = c/4, k = 0.5, prescribed wake (paper fig. 5)")
    fig.tight_layout()
    fig.savefig(out / "verification_coefficients.png", dpi=120)
    plt.close(fig)

    # wake geometry at t = 0 (paper fig. 4): mid-span station and the whole sheet
    fig = plt.figure(figsize=(9, 3.8))
    a = fig.add_subplot(1, 2, 1)
    wf = exact.wake_nodes[0][0]
    wm = m20.wake_nodes[0][0]
    j = wf.shape[1] // 2
    a.plot(wf[:, j, 0], wf[:, j, 2], "-", label="frequency (eq. 6.1)")
    a.plot(wm[:, j, 0], wm[:, j, 2], "o", ms=2.5, label="time-marching")
    a.set_xlabel("x (m)")
    a.set_ylabel("z (m)")
    a.set_title("wake at mid-span, t = 0")
    a.legend(fontsize=8)
    a.grid(alpha=0.3)
    a3 = fig.add_subplot(1, 2, 2, projection="3d")
    a3.plot_surface(wf[..., 0], wf[..., 1], wf[..., 2], cmap="viridis", linewidth=0)
    b = exact.bound_nodes[0][0]
    a3.plot_surface(b[..., 0], b[..., 1], b[..., 2], color="k")
    a3.set_title("wake sheet (paper fig. 4)")
    fig.tight_layout()
    fig.savefig(out / "verification_wake.png", dpi=120)
    plt.close(fig)
    print("wrote", out / "verification_coefficients.png", out / "verification_wake.png")


if __name__ == "__main__":
    main()
