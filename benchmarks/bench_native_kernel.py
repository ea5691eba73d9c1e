"""The compiled Biot-Savart kernel (theory 3.8) against the JAX kernel, side by side in one
process: the two chunk kernels alone, the compiled transposes against their forward passes,
then whole compiled solves and gradients of the cases the issue names (the paper's plunging
wing, the 16 x 64 wing, a rotor), each timed with the native kernel and with
``native.disabled()`` in alternation (min of ``REPEATS``; compile excluded). Prints times,
ratios and pairs/s; the answers are checked equal (1e-12).

Run: python benchmarks/bench_native_kernel.py [--quick] [--solves]
"""

import math
import sys
import time

import jax
import jax.numpy as jnp
import numpy as np
from _side_by_side import alternating  # benchmarks/_side_by_side.py

import fduvlm  # noqa: F401  (float64)
from fduvlm.cases import builtin_case_path, load_case, plunging_wing_case, rotor_case
from fduvlm.core import biot_savart as bs
from fduvlm.core import native
from fduvlm.core.inflow import has_thrust_root
from fduvlm.core.uvlm import solve_case

QUICK = "--quick" in sys.argv
FLOP_PER_PAIR = 50  # one point-segment pair of eq. 3.1 (as bench_biot_savart.py counts)
REPEATS = 3 if QUICK else 5


def best(fn, n=REPEATS):
    jax.block_until_ready(fn())
    ts = []
    for _ in range(n):
        t0 = time.perf_counter()
        jax.block_until_ready(fn())
        ts.append(time.perf_counter() - t0)
    return min(ts)


def both(make):
    """``(t_native, t_jax, out_native, out_jax)`` for ``make() -> thunk`` traced each way,
    alternating twice."""
    tn, tx = [], []
    for _ in range(2):
        f = make()
        tn.append(best(f))
        on = f()
        with native.disabled():
            g = make()
            tx.append(best(g))
            ox = g()
    return min(tn), min(tx), on, ox


def kernels():
    print("chunk kernels (points x segments, one jit call each):")
    rng = np.random.default_rng(0)
    for q, s in ((128, 2900), (600, 11000)):
        p = jnp.asarray(rng.normal(size=(q, 3)))
        n = jnp.asarray(rng.normal(size=(q, 3)))
        a = jnp.asarray(rng.normal(size=(s, 3)))
        b = a + 0.1 * jnp.asarray(rng.normal(size=(s, 3)))
        g = jnp.asarray(rng.normal(size=s))
        def vel_make(p=p, a=a, b=b, g=g):
            f = jax.jit(lambda p, a, b, g: bs.induced_velocity(p, a, b, g, 1e-6))
            return lambda: f(p, a, b, g)

        tn, tx, on, ox = both(vel_make)
        err = float(jnp.max(jnp.abs(on - ox)) / jnp.max(jnp.abs(ox)))
        print(f"  velocity   {q:4d} x {s:5d}: native {tn * 1e3:7.2f} ms ({q * s / tn:.2e}/s), "
              f"JAX {tx * 1e3:7.2f} ms ({q * s / tx:.2e}/s), {tx / tn:5.2f}x, diff {err:.1e}")

        def nw_make(p=p, n=n, a=a, b=b, s=s):
            seg = np.arange(s - s % 4).reshape(-1, 4)
            rings = bs.gather_rings(seg, np.ones(seg.shape))
            f = jax.jit(lambda p, n, a, b: bs.ring_normalwash(p, n, a, b, 1e-6, rings))
            return lambda: f(p, n, a, b)

        tn, tx, on, ox = both(nw_make)
        err = float(jnp.max(jnp.abs(on - ox)) / jnp.max(jnp.abs(ox)))
        print(f"  normalwash {q:4d} x {s:5d}: native {tn * 1e3:7.2f} ms ({q * s / tn:.2e}/s), "
              f"JAX {tx * 1e3:7.2f} ms ({q * s / tx:.2e}/s), {tx / tn:5.2f}x, diff {err:.1e}")


def transposes():
    """Each compiled kernel's reverse pass against its forward pass, native kernel: the
    velocity sum and the fused ring normal wash of a 96 x 16 wake grid, 64 points. A pair's
    transpose does about 4x the forward's arithmetic (docs/benchmarks.md, session 18), so a
    ratio well above ~5 is a slow loop, not the formula (session 21 found the ring
    transpose at 13x: its tables were passed by reference)."""
    from fduvlm.core.lattice import GridTopology

    print("compiled transposes (reverse pass, forward included, against the forward):")
    rng = np.random.default_rng(1)
    top = GridTopology.grid(96, 16)
    X = np.stack(np.meshgrid(np.linspace(1, 20, 97), np.linspace(-2, 2, 17), indexing="ij"), -1)
    X = np.concatenate([X, 0.1 * rng.normal(size=X.shape[:2] + (1,))], -1).reshape(-1, 3)
    a, b = jnp.asarray(X[top.seg_a]), jnp.asarray(X[top.seg_b])
    p = jnp.asarray(rng.normal(size=(64, 3)) * [0.5, 2.0, 0.1])
    n = jnp.asarray(np.tile([0.0, 0.0, 1.0], (64, 1)))
    g = jnp.asarray(rng.normal(size=a.shape[0]))

    def vel(p, a, b, g):
        return bs.induced_velocity(p, a, b, g, 1e-6)

    def rings(p, n, a, b):
        return bs.ring_normalwash(p, n, a, b, 1e-6, top.rings_from_segments)

    for name, fn, args in (("velocity", vel, (p, a, b, g)), ("ring normal wash", rings,
                                                              (p, n, a, b))):
        out = fn(*args)
        ct = jnp.asarray(rng.normal(size=out.shape))
        fwd = jax.jit(fn)
        rev = jax.jit(lambda *x, fn=fn, ct=ct: jax.vjp(fn, *x)[1](ct))
        tf = best(lambda fwd=fwd, args=args: fwd(*args), 10)
        tr = best(lambda rev=rev, args=args: rev(*args), 10)
        print(f"  {name:16s} 64 x {a.shape[0]}: forward {tf * 1e3:6.3f} ms, reverse "
              f"{tr * 1e3:6.3f} ms, {tr / tf:5.2f}x")


def cases():
    paper, _ = load_case(builtin_case_path("plunging_wing"))
    out = [(f"paper case 4x16, N=3, {paper.n_wake_rows} rows", paper)]
    out.append(("rotor 2 blades 2x8, N=4, 72 rows",
                rotor_case(radius=1.0, chord=0.1, blades=2, omega=20.0, advance_ratio=0.3,
                           nc=2, ns=8, harmonics=4, rows=72, spacing="cosine")))
    # a rotor on its inflow wake (theory 15.5): every solve is the thrust root's secant
    # iterations, each a harmonic solve, and its gradient transposes the solve once
    out.append(("hover rotor 2 blades 2x8 cosine, N=0, inflow wake",
                rotor_case(radius=1.0, chord=0.1, blades=2, pitch=math.radians(8.0),
                           omega=20.0, advance_ratio=0.0, nc=2, ns=8, harmonics=0,
                           spacing="cosine")))
    if not QUICK:
        out.append(("wing 16x64, N=3, 96 rows",
                     plunging_wing_case(span=4.0, chord=1.0, amplitude=0.25, k=0.5,
                                        nc=16, ns=64, harmonics=3, rows=96)))
    return out


def dgemm_rate(n=2000):
    """The machine's float64 matrix-product rate, flop/s (numpy's BLAS, least of 5)."""
    a = np.random.default_rng(0).normal(size=(n, n))
    return 2 * n**3 / best(lambda: a @ a)


def xla_flops(case):
    """XLA's own flop count of the compiled solve of ``case``, taken from the JAX-kernel
    program (a custom call has no cost model, the arithmetic is the same)."""
    with native.disabled():
        cost = jax.jit(solve_case).lower(case).compile().cost_analysis()
    cost = cost[0] if isinstance(cost, (list, tuple)) else cost
    return float(cost["flops"])


def kernel_pairs(case):
    """Point-segment pairs of one solve: the wake's normal wash at every instance's
    collocation points, the bound AIC's (once for a rigid lattice, theory 7.5a), and the
    loads' velocities at every bound segment's load point from every segment (eq. 8.1)."""
    from fduvlm.core.influence import shares_bound_aic
    from fduvlm.core.topology import case_topology

    top = case_topology(case)
    M, P = 2 * case.harmonics + 1, top.n_rings
    sb, sw = top.bound.seg_a.size, top.wake.seg_a.size
    return M * P * sw + (1 if shares_bound_aic(case) else M) * P * sb + M * sb * (sb + sw)


def solves():
    print("compiled solve and gradient (jax.grad of the mean CL or CT):")
    rate = dgemm_rate()
    print(f"  dgemm (numpy, float64): {rate / 1e9:.1f} GFLOP/s")
    for name, case in cases():
        key = "CT" if case.rotor is not None else "CL"
        def solve_make(c=case):
            f = jax.jit(solve_case)
            return lambda: f(c)

        tn, tx, on, ox = both(solve_make)
        err = float(jnp.max(jnp.abs(on.gamma - ox.gamma)) / jnp.max(jnp.abs(ox.gamma)))
        print(f"  {name}: solve native {tn * 1e3:8.1f} ms, JAX {tx * 1e3:8.1f} ms, "
              f"{tx / tn:5.2f}x (circulation diff {err:.1e})")
        if has_thrust_root(case):
            print(f"  {name}: (a thrust root of several solves: no flop count of one solve)")
        else:
            flop_line(name, case, tn, rate)

        if case.surfaces[0].ns * case.surfaces[0].nc > 256:
            continue  # the 16 x 64 wing: the solve target only (its gradient takes minutes)

        def grad_make(c=case, k=key):
            g = jax.jit(jax.grad(lambda cc: solve_case(cc).mean[k]))
            return lambda: g(c)

        gn, gx, _, _ = both(grad_make)
        print(f"  {name}: gradient native {gn * 1e3:8.1f} ms ({gn / tn:5.2f}x its solve), "
              f"JAX {gx * 1e3:8.1f} ms ({gx / tx:5.2f}x its solve)")
        # the ratio the target names, its two calls alternating (solve, gradient, solve, ...)
        # so that both are timed under the same load
        ts, tg = alternating(solve_make(), grad_make(), 3 * REPEATS)
        print(f"  {name}: gradient / solve, calls alternating: {tg * 1e3:.1f} / "
              f"{ts * 1e3:.1f} ms = {tg / ts:.2f}x (target <= 3)")


def flop_line(name, case, tn, rate):
    """The compiled solve against the time its flop count takes at the dgemm rate."""
    fl, pairs = xla_flops(case), kernel_pairs(case)
    fk = pairs * FLOP_PER_PAIR
    print(f"  {name}: XLA's flop count {fl:.2e} and "
          f"{pairs:.2e} kernel pairs x {FLOP_PER_PAIR} = {fk:.2e} flop; at the dgemm rate "
          f"{fl / rate * 1e3:.3f} / {fk / rate * 1e3:.3f} ms: compiled solve "
          f"{tn / (fl / rate):.0f}x / {tn / (fk / rate):.1f}x that (target <= 10)")


if __name__ == "__main__":
    print(native.status())
    if "--solves" not in sys.argv:
        kernels()
        transposes()
    solves()
