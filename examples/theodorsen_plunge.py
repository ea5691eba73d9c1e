"""Plunging wings of growing aspect ratio against Theodorsen and Garrick (2-D theory).

Prints |CL_hat|, phase and mean thrust per aspect ratio, their errors against theory, the
exact gradient of the mean thrust with respect to the reduced frequency beside a central
finite difference, and writes theodorsen_plunge.png.

Run: python examples/theodorsen_plunge.py [--out DIR]
"""

import argparse
import math
from pathlib import Path

import jax
import numpy as np

import fduvlm as f
from fduvlm.analytic import garrick_thrust_coefficient, plunge_lift_amplitude
from fduvlm.cases import plunging_wing_case

K, H = 0.5, 0.01


def solve(AR, k=K):
    case = plunging_wing_case(span=AR, chord=1.0, amplitude=H, k=k, velocity=1.0, nc=8, ns=16,
                              harmonics=1, spacing_span="cosine")
    return case, f.solve(case, f"AR {AR}")


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--out", default=".")
    args = p.parse_args()
    ref = plunge_lift_amplitude(K, H)
    ct_ref = garrick_thrust_coefficient(K, H)
    print(f"Theodorsen |CL| = {abs(ref):.5f}, phase {math.degrees(np.angle(ref)):.2f} deg; "
          f"Garrick CT = {ct_ref:.4e}")
    print(f"{'AR':>5} {'|CL|':>9} {'err':>7} {'phase':>8} {'dphase':>7} {'CT':>10} {'err':>7}")
    ars = [2.0, 4.0, 8.0, 16.0, 32.0]
    rows = []
    for AR in ars:
        _, r = solve(AR)
        four = r.fourier["CL"]
        c = four[1] - 1j * four[2]
        ct = -r.mean["CD"]
        rows.append((AR, abs(c), math.degrees(np.angle(c)), ct))
        print(f"{AR:5.0f} {abs(c):9.5f} {abs(c) / abs(ref) - 1:7.2%} "
              f"{math.degrees(np.angle(c)):8.2f} {math.degrees(np.angle(c / ref)):7.2f} "
              f"{ct:10.4e} {ct / ct_ref - 1:7.2%}")

    # exact gradient of the mean thrust with respect to k (through kinematics, wake and solve)
    case, _ = solve(8.0)

    def thrust(k):
        omega = 2.0 * k
        T = 2 * math.pi / omega
        return -f.solve_case(case.replace(omega=omega, dt=T / 25.0)).mean["CD"]

    g = float(jax.grad(thrust)(K))
    fd = float((thrust(K + 1e-5) - thrust(K - 1e-5)) / 2e-5)
    print(f"d CT / d k at AR 8: autodiff {g:.8e}, central FD {fd:.8e}, rel diff "
          f"{abs(g - fd) / abs(fd):.1e}")

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    a = np.array(rows)
    fig, ax = plt.subplots(1, 3, figsize=(11, 3.2))
    ax[0].semilogx(a[:, 0], a[:, 1], "o-", label="fduvlm")
    ax[0].axhline(abs(ref), color="k", ls="--", label="Theodorsen")
    ax[0].set_title("|CL| first harmonic")
    ax[1].semilogx(a[:, 0], a[:, 2], "o-")
    ax[1].axhline(math.degrees(np.angle(ref)), color="k", ls="--")
    ax[1].set_title("phase of CL (deg)")
    ax[2].semilogx(a[:, 0], a[:, 3], "o-")
    ax[2].axhline(ct_ref, color="k", ls="--", label="Garrick")
    ax[2].set_title("mean thrust coefficient")
    for x in ax:
        x.set_xlabel("aspect ratio")
        x.grid(alpha=0.3)
    ax[0].legend()
    fig.suptitle(f"plunging wing, k = {K}, h = {H} c")
    fig.tight_layout()
    Path(args.out).mkdir(parents=True, exist_ok=True)
    out = Path(args.out) / "theodorsen_plunge.png"
    fig.savefig(out, dpi=120)
    print("wrote", out)


if __name__ == "__main__":
    main()
