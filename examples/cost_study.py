"""The paper's cost study (sec. III.C, fig. 3): induced-velocity tensor sizes of the
frequency-domain-inspired method and of a free-wake time-marching UVLM against the number of
wake panels, and beside them the measured wall time of both solvers over the same range.

Tensor sizes (paper): frequency [2N+1, nc+nw, ns, 3] per optimisation iteration, times 30
iterations; UVLM [nc(nw+1) + nw(nw+1)/2, ns, 3]. nc = 3, ns = 10, N = 1.
Measured: 30 x (frequency solve + induced velocity at every wake node and instance: the work
of one force-free objective evaluation, issue 4) against one free-wake marching run of nw steps
keeping every row (compiled calls, best of 2).
Run: python examples/cost_study.py [--out DIR] [--rows 25 50 100 200]
"""

import argparse
import math
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

import fduvlm as f
from fduvlm.cases import plunging_wing_case
from fduvlm.core.influence import lattice_velocity
from fduvlm.core.topology import case_topology
from fduvlm.reference import march

NC, NS, N, ITER = 3, 10, 1, 30


def sizes(nw):
    freq = (2 * N + 1) * (NC + nw) * NS * 3 * ITER
    uvlm = (NC * (nw + 1) + nw * (nw + 1) / 2) * NS * 3
    return freq, uvlm


def objective_work(case):
    """One frequency solve plus the velocity at all wake nodes of all instances."""
    sol = f.solve_case(case)
    v = lattice_velocity(case, case_topology(case), sol.wake_nodes, sol.bound_nodes,
                         sol.wake_nodes, sol.gamma,
                         sol.gamma_wake.reshape(sol.gamma.shape[0], -1))
    return jnp.sum(v**2)


def best(fn, n=2):
    ts = []
    for _ in range(n):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return min(ts)


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--out", default=".")
    p.add_argument("--rows", type=int, nargs="+", default=[25, 50, 100, 200])
    args = p.parse_args()
    nws = np.arange(1, 401)
    s = np.array([sizes(n) for n in nws])
    cross = nws[np.argmax(s[:, 0] < s[:, 1])]
    print(f"tensor-size crossover: {cross} wake panels (paper: about 175)")
    rows = []
    for nw in args.rows:
        case = plunging_wing_case(span=5.0, chord=1.0, amplitude=0.1, k=0.5, nc=NC, ns=NS,
                                  harmonics=N, rows=nw, dt=2 * math.pi / 25)
        obj = jax.jit(objective_work)
        jax.block_until_ready(obj(case))
        t_f = ITER * best(lambda case=case, obj=obj: jax.block_until_ready(obj(case)))
        march(case.replace(wake_rows=1), periods=max(1, -(-nw // 25)), wake="free",
              keep_all=True, progress=False)  # compile
        t_m = best(lambda case=case, nw=nw: march(case.replace(wake_rows=1),
                                                  periods=max(1, -(-nw // 25)), wake="free",
                                                  keep_all=True, progress=False))
        rows.append((nw, t_f, t_m))
        print(f"nw = {nw:4d}: frequency 30 objective evaluations {t_f:.3f} s, free-wake "
              f"marching {t_m:.3f} s, ratio {t_m / t_f:.2f}")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 2, figsize=(10, 3.8))
    ax[0].plot(nws, s[:, 0], label="frequency (30 iterations)")
    ax[0].plot(nws, s[:, 1], label="time-marching UVLM")
    ax[0].axvline(cross, color="0.5", ls="--", lw=0.8)
    ax[0].set_xlabel("wake panels nw")
    ax[0].set_ylabel("induced-velocity tensor size")
    ax[0].set_title(f"paper fig. 3 (crossover {cross})")
    ax[0].legend(fontsize=8)
    r = np.array(rows)
    ax[1].loglog(r[:, 0], r[:, 1], "o-", label="frequency, 30 evaluations")
    ax[1].loglog(r[:, 0], r[:, 2], "s-", label="free-wake marching")
    ax[1].set_xlabel("wake panels nw")
    ax[1].set_ylabel("wall time (s)")
    ax[1].set_title("measured (this machine)")
    ax[1].legend(fontsize=8)
    for a in ax:
        a.grid(alpha=0.3)
    fig.tight_layout()
    out = Path(args.out) / "cost_study.png"
    fig.savefig(out, dpi=120)
    print("wrote", out)


if __name__ == "__main__":
    main()
