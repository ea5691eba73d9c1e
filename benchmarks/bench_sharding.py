"""The time instances sharded over devices (theory sec. 16): wall time of one case on 1 and
on D devices, side by side in one process, and the largest difference of the answers.

On a CPU the devices are made with ``XLA_FLAGS=--xla_force_host_platform_device_count=D``
(set here before jax is imported, D = 2 unless given); each device then runs its share of the
instances on its own thread. Cases:

* the issue's large case: plunging wing, 16 x 64 panels, N = 5 (M = 11 instances), prescribed
  wake (the builder's 320 rows): the compiled solve, first call and repeated (best of
  ``REPEAT``);
* a mid case, 8 x 32 panels, N = 5: the solve and its reverse-mode gradient of mean CD with
  respect to every float leaf of the case;
* the periodic free wake of the test plunging wing (2 x 8 panels, N = 4, 18 rows), where every
  residual evaluation is an M-instance circulation solve plus the induced velocity at every
  wake node.

Run: python benchmarks/bench_sharding.py [D]
"""

import os
import sys

D = int(sys.argv[1]) if len(sys.argv) > 1 else 2
if "xla_force_host_platform_device_count" not in os.environ.get("XLA_FLAGS", ""):
    os.environ["XLA_FLAGS"] = (os.environ.get("XLA_FLAGS", "")
                               + f" --xla_force_host_platform_device_count={D}")

import dataclasses  # noqa: E402
import time  # noqa: E402

import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

import fduvlm  # noqa: E402, F401  (x64 and the compile cache)
from fduvlm.cases import plunging_wing_case  # noqa: E402
from fduvlm.core.freewake import solve_case_free  # noqa: E402
from fduvlm.core.uvlm import solve_case  # noqa: E402

REPEAT = 1


def timed(fn, *args):
    t0 = time.perf_counter()
    out = jax.block_until_ready(fn(*args))
    first = time.perf_counter() - t0
    best = np.inf
    for _ in range(REPEAT):
        t0 = time.perf_counter()
        out = jax.block_until_ready(fn(*args))
        best = min(best, time.perf_counter() - t0)
    return out, first, best


def max_diff(a, b):
    """Largest difference over the largest value, all leaves together."""
    la, lb = jax.tree_util.tree_leaves(a), jax.tree_util.tree_leaves(b)
    scale = max(float(jnp.max(jnp.abs(x))) for x in la)
    return max(float(jnp.max(jnp.abs(x - y))) for x, y in zip(la, lb, strict=True)) / scale


def compare(label, case, fn):
    rows = {}
    for d in (1, D):
        c = dataclasses.replace(case, devices=d)
        rows[d] = timed(jax.jit(fn), c)
    (o1, f1, b1), (od, fd, bd) = rows[1], rows[D]
    print(f"{label:44s} 1 device {b1:8.3f} s | {D} devices {bd:8.3f} s | ratio {b1 / bd:5.2f}x"
          f" | first call {f1:6.1f} / {fd:6.1f} s | rel. diff {max_diff(o1, od):.1e}")


def main():
    print(f"jax {jax.__version__}, backend {jax.default_backend()}, devices {jax.device_count()}"
          f", {os.cpu_count()} CPU cores")
    if jax.device_count() < D:
        raise SystemExit(f"only {jax.device_count()} devices: set XLA_FLAGS before jax loads")
    big = plunging_wing_case(nc=16, ns=64, harmonics=5)
    g = big.surfaces[0].geometry
    print(f"large case: {g.nc} x {g.ns} panels, M = {2 * big.harmonics + 1},"
          f" {big.wake_rows} wake rows")
    compare("large case 16 x 64, solve (gamma)", big, lambda c: solve_case(c).gamma)
    mid = plunging_wing_case(nc=8, ns=32, harmonics=5)
    compare("mid case 8 x 32, solve (gamma)", mid, lambda c: solve_case(c).gamma)
    compare("mid case 8 x 32, d(mean CD)/d(all leaves)", mid,
            jax.grad(lambda c: solve_case(c).mean["CD"]))
    small = plunging_wing_case(nc=2, ns=8, harmonics=4, rows=18, amplitude=0.25, alpha=0.08)
    compare("free wake, plunging wing 2 x 8, N = 4 (nodes)", small,
            lambda c: solve_case_free(c, tol=1e-10)[0].wake_nodes)


if __name__ == "__main__":
    main()
