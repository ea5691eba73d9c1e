"""Side-by-side timing for the benchmarks: the same compiled functions on several variants of
a case in one process, compiled first, then repeated calls alternating the variants (min of
``repeats``), so that a busy machine slows them alike."""

import math
import time

import jax


def timed(fn, *args):
    """``(output, seconds)`` of one call, waited for."""
    t0 = time.perf_counter()
    out = jax.block_until_ready(fn(*args))
    return out, time.perf_counter() - t0


def least(fn, n=7):
    """The least time of ``n`` calls of ``fn()`` (each waited for): a call slowed by another
    job does not count."""
    return min(timed(fn)[1] for _ in range(n))


def alternating(fa, fb, n=7):
    """The least time of ``n`` calls of each of ``fa`` and ``fb`` (both called once first, to
    warm them), called in turn (a, b, a, b, ...) so that a machine that slows down or speeds
    up meanwhile slows both alike."""
    jax.block_until_ready(fa())
    jax.block_until_ready(fb())
    ta = tb = math.inf
    for _ in range(n):
        ta = min(ta, timed(fa)[1])
        tb = min(tb, timed(fb)[1])
    return ta, tb


def side_by_side(cases, fns, repeats=5):
    """``(best, out)``: ``best[variant, name]`` the least time of ``fns[name](cases[variant])``
    over ``repeats`` alternating calls, ``out[variant]`` the tuple of the first outputs."""
    best = {(p, k): math.inf for p in cases for k in fns}
    out = {p: tuple(timed(fn, c)[0] for fn in fns.values()) for p, c in cases.items()}
    for _ in range(repeats):
        for p, c in cases.items():
            for k, fn in fns.items():
                best[p, k] = min(best[p, k], timed(fn, c)[1])
    return best, out
