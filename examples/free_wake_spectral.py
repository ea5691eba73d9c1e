"""Spectral convergence of the periodic free wake in N at a fixed step (theory 14.1).

A plunging wing (AR 4, 2 x 5 panels, k = 0.6, h = 0.1 c, alpha = 0) with dt = T/21 and a
wake of one period: the free-wake march (30 periods from rest) is the reference; the
periodic free wake is solved with N = 1..10 harmonics at the same dt and wake. The shift of
eq. 14.1 and the shed circulation (7.2) are trigonometric interpolants, so the difference
falls spectrally as long as the march's own periodic state is smooth in time, and reaches
round-off at M = 2N + 1 = 21 = T/dt, where the two are the same discrete system. (With
h = 0.3 c, alpha = 0.05 and two periods of wake the far rows deform strongly: at row 41 the
march's node heights carry harmonics 2-10 at 1e-2 of the first, and the difference stalls
at 2e-5 for N = 3..9 before round-off at N = 10; see docs/benchmarks.md.)

Run: python examples/free_wake_spectral.py [--out DIR] [--harmonics 1 2 ... 10]
"""

import argparse
import math
from pathlib import Path

import numpy as np

from fduvlm.cases import plunging_wing_case
from fduvlm.core import harmonic
from fduvlm.freewake import solve_free
from fduvlm.reference import march_results

STEPS = 21


def base_case(N=10, core=None):
    c = plunging_wing_case(span=4.0, chord=1.0, amplitude=0.1, k=0.6, nc=2, ns=5,
                           harmonics=N, rows=STEPS, dt=2 * math.pi / 1.2 / STEPS, alpha=0.0)
    return c if core is None else c.replace(core=core)


def errors(harmonics, periods=30, core=None):
    """Relative differences from the free march: trailing-edge circulation over the period
    (max norm) and the first-harmonic CL phasor."""
    ref, mr = march_results(base_case(core=core), periods=periods, wake="free", progress=False)
    t = ref.time
    g_ref = ref.gamma_te
    cl_ref = np.asarray(ref.fourier["CL"])[1:3]
    out = {}
    for N in harmonics:
        res = solve_free(base_case(N, core))
        gte = np.asarray(harmonic.evaluate(harmonic.to_fourier(res.gamma_te, N), t, N,
                                           res.omega))
        cl = np.asarray(res.fourier["CL"])[1:3]
        out[N] = dict(gamma=float(np.abs(gte - g_ref).max() / np.abs(g_ref).max()),
                      cl1=float(np.hypot(*(cl - cl_ref)) / np.hypot(*cl_ref)),
                      iterations=res.extra["wake"]["iterations"])
    return out


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--out", default="free_wake_spectral_out")
    p.add_argument("--harmonics", type=int, nargs="*", default=list(range(1, 11)))
    p.add_argument("--core", type=float, default=None,
                   help="vortex core radius / chord (default: the case's, 1e-3)")
    args = p.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    err = errors(args.harmonics, core=args.core)
    print(f"{'N':>3} {'M':>3} {'G_TE error':>11} {'CL_1 error':>11} {'iterations':>10}")
    for N, e in err.items():
        print(f"{N:>3} {2 * N + 1:>3} {e['gamma']:11.3e} {e['cl1']:11.3e} {e['iterations']:>10}")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5.5, 3.8))
    Ns = list(err)
    ax.semilogy(Ns, [err[n]["gamma"] for n in Ns], "o-", label="trailing-edge circulation")
    ax.semilogy(Ns, [err[n]["cl1"] for n in Ns], "s--", label="first-harmonic CL")
    ax.set_xlabel("harmonics N (M = 2N + 1 instances)")
    ax.set_ylabel("relative difference from the free march")
    ax.set_title(f"periodic free wake vs free march, dt = T/{STEPS}")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(out / "free_wake_spectral.png", dpi=120)
    plt.close(fig)
    print("wrote", out / "free_wake_spectral.png")


if __name__ == "__main__":
    main()
