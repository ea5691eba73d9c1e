"""Float32 Biot-Savart kernel inside the float64 solve (theory eq. 3.6) against float64, side
by side in one process: the compiled solve and the reverse-mode gradient of mean CD with
respect to every float leaf, repeated calls (min of ``REPEATS``, alternating the two), and
how far the answers move.

Case: plunging wing, 8 x 32 panels, N = 3 (the issue's 8 x 32 measurement), k = 0.5.
Run: python benchmarks/bench_precision.py
"""

import jax
import numpy as np
from _side_by_side import side_by_side  # benchmarks/_side_by_side.py

import fduvlm as f
from fduvlm.cases import plunging_wing_case

REPEATS = 5


def main():
    case = plunging_wing_case(span=8.0, chord=1.0, amplitude=0.1, k=0.5, nc=8, ns=32,
                              harmonics=3, alpha=0.05)
    cases = {p: case.replace(precision=p) for p in ("float64", "float32")}
    solve = jax.jit(f.solve_case)
    grad = jax.jit(jax.grad(lambda c: f.solve_case(c).mean["CD"], allow_int=True))
    best, out = side_by_side(cases, {"solve": solve, "gradient": grad}, REPEATS)
    print(f"plunging wing 8 x 32, N = 3 ({case.n_instances} instances, {case.wake_rows} rows)")
    for k in ("solve", "gradient"):
        a, b = best["float64", k], best["float32", k]
        print(f"  {k:8s} float64 {a:7.3f} s   float32 {b:7.3f} s   speed-up {a / b:5.2f}x")
    s64, s32 = out["float64"][0], out["float32"][0]
    for k in ("CL", "CD", "Cm"):
        x, y = np.asarray(s64.fourier[k]), np.asarray(s32.fourier[k])
        print(f"  {k}: Fourier coefficients differ by {np.abs(x - y).max() / np.abs(x).max():.1e}"
              " of the largest")
    leaves64 = jax.tree_util.tree_flatten_with_path(out["float64"][1])[0]
    leaves32 = jax.tree_util.tree_leaves(out["float32"][1])
    rows = [(jax.tree_util.keystr(k), np.ravel(np.asarray(a, float)),
             np.ravel(np.asarray(b, float)))
            for (k, a), b in zip(leaves64, leaves32, strict=True)
            if np.issubdtype(np.asarray(a).dtype, np.floating)]
    scale = max(np.abs(a).max() for _, a, _ in rows)
    print(f"  gradient of mean CD ({sum(a.size for _, a, _ in rows)} inputs), per input: "
          "|float32 - float64| / max |gradient|, and relative to the entry itself")
    for name, a, b in rows:
        d = np.abs(a - b).max()
        print(f"    {name:55s} {d / scale:8.1e} {d / max(np.abs(a).max(), 1e-300):8.1e}")

if __name__ == "__main__":
    main()
