"""Chunk size of the Biot-Savart evaluation (theory sec. 3, ``biot_savart.chunk_size``):
the cache rule (at most ``CHUNK_PAIRS`` point-segment pairs a chunk) against the memory rule
alone (128 points a chunk within the budget: the rule before), side by side in one process.

For each case: the compiled solve and the reverse-mode gradient of mean CD with respect to
every float leaf (min of ``REPEATS`` alternating calls), a sweep of fixed chunk sizes, and
how far the answers move (they should not: the chunking only splits the points).
Cases: the paper's plunging wing (4 x 16 panels, N = 3, 80 rows) and an 8 x 32 plunging
wing at N = 3 (160 rows). ``kernel``: the induced-velocity kernel alone (7 instances, 600
points, 11000 segments, the 8 x 32 wing's loads stage in size): forward, its jvp in the
points, its reverse pass in the strengths only and in everything (points, ends, strengths).
Run: python benchmarks/bench_chunk_size.py [cases|kernel]
"""

import sys

import jax
import jax.numpy as jnp
import numpy as np
from _side_by_side import side_by_side  # benchmarks/_side_by_side.py

import fduvlm as f
from fduvlm.cases import plunging_wing_case
from fduvlm.core import biot_savart

REPEATS = 4


def variant(pairs, max_chunk):
    """Compiled solve and gradient under one chunk rule (the rule is read at trace time)."""
    def traced(fn):
        def run(case):
            old = biot_savart.CHUNK_PAIRS, biot_savart.MAX_CHUNK
            biot_savart.CHUNK_PAIRS, biot_savart.MAX_CHUNK = pairs, max_chunk
            try:
                return fn(case)
            finally:
                biot_savart.CHUNK_PAIRS, biot_savart.MAX_CHUNK = old
        return run

    solve = jax.jit(traced(lambda c: f.solve_case(c).fourier["CD"]))
    grad = jax.jit(traced(jax.grad(lambda c: f.solve_case(c).mean["CD"], allow_int=True)))
    return solve, grad


def compare(label, case):
    rules = {"memory rule (before)": (None, 128), "cache rule (now)": (biot_savart.CHUNK_PAIRS,
                                                                      128)}
    rules.update({f"fixed {c} points": (None, c) for c in (64, 32, 16, 8, 4)})
    fns = {}
    for name, (pairs, mc) in rules.items():
        s, g = variant(pairs, mc)
        fns[name + " solve"], fns[name + " gradient"] = s, g
    best, out = side_by_side({"case": case}, fns, REPEATS)
    print(f"{label}: {sum(s.nc * s.ns for s in case.surfaces)} panels, N = {case.harmonics},"
          f" {case.wake_rows} rows")
    ref_s, ref_g = best["case", "memory rule (before) solve"], best[
        "case", "memory rule (before) gradient"]
    names = list(fns)
    outs = dict(zip(names, out["case"], strict=True))
    cd0 = np.asarray(outs["memory rule (before) solve"])
    for name in rules:
        s, g = best["case", name + " solve"], best["case", name + " gradient"]
        cd = np.asarray(outs[name + " solve"])
        print(f"  {name:22s} solve {s:6.3f} s ({ref_s / s:4.2f}x)   gradient {g:6.3f} s "
              f"({ref_g / g:4.2f}x)   gradient/solve {g / s:4.2f}   CD Fourier coefficients "
              f"moved {np.abs(cd - cd0).max() / np.abs(cd0).max():.1e}")


def kernel():
    from fduvlm.core.biot_savart import induced_velocity

    rng = np.random.default_rng(0)
    M, P, S = 7, 600, 11000
    p = jnp.asarray(rng.normal(size=(M, P, 3)))
    a = jnp.asarray(rng.normal(size=(M, S, 3)))
    b = a + jnp.asarray(0.1 * rng.normal(size=(M, S, 3)))
    g = jnp.asarray(rng.normal(size=(M, S)))
    ct = jnp.asarray(rng.normal(size=(M, P, 3)))

    def v(p, a, b, g):
        return induced_velocity(p, a, b, g, 1e-6)

    def loss(p, a, b, g):
        return jnp.sum(v(p, a, b, g) * ct)

    fns = {"forward": jax.jit(v),
           "jvp in the points": jax.jit(lambda p, a, b, g: jax.jvp(
               lambda q: v(q, a, b, g), (p,), (ct,))[1]),
           "reverse in the strengths": jax.jit(jax.grad(loss, argnums=3)),
           "reverse in everything": jax.jit(jax.grad(loss, argnums=(0, 1, 2, 3)))}
    def packed(fn):
        return lambda x: fn(*x)

    best, _ = side_by_side({"k": (p, a, b, g)}, {k: packed(fn) for k, fn in fns.items()},
                           REPEATS)
    t0 = best["k", "forward"]
    print(f"kernel: {M} instances x {P} points x {S} segments ({M * P * S / t0:.3g} pairs/s)")
    for k in fns:
        print(f"  {k:26s} {best['k', k]:6.3f} s  ({best['k', k] / t0:4.2f}x the forward)")


if __name__ == "__main__":
    if sys.argv[1:] == ["kernel"]:
        kernel()
        sys.exit()
    compare("paper case", plunging_wing_case(span=4.0, chord=1.0, amplitude=0.25, k=0.5,
                                             nc=4, ns=16, harmonics=3, rows=80))
    compare("8 x 32", plunging_wing_case(span=8.0, chord=1.0, amplitude=0.1, k=0.5, nc=8,
                                         ns=32, harmonics=3, alpha=0.05))
