"""How to choose N, the lattice, the step, the wake length and the core radius: convergence
of the answers a user reads, one choice at a time from the defaults (docs/choosing.md).

Plunging wing: AR 4, k = 0.5, h = c/4 (the paper's case); first-harmonic lift amplitude
|CL_1| and mean CD against N, chordwise panels, spanwise panels, steps per period, wake
length and core radius. Rotor in axial climb (the paper's rotor: 2 blades, 45 deg pitch,
advance ratio 0.313): mean CT against spanwise panels, steps per revolution and wake
revolutions. Every row prints the value, its change from the finest setting and the solve
time (compile apart); writes convergence.png.

Run: python examples/convergence.py [--out DIR] [--quick]
(``--quick`` or FDUVLM_EXAMPLE_QUICK=1: two settings per study on small lattices, for the
tests)
"""

import argparse
import math
import os
import time
from pathlib import Path

import numpy as np

import fduvlm as f
from fduvlm.cases import plunging_wing_case, rotor_case


def wing(N=3, nc=4, ns=16, steps=24, periods=4, core=1e-3):
    """``steps=None``: the default step, the wake panel matched to the chordwise panel
    (|v| dt = c/nc, at most T/(8N); theory 6.2), and the default wake length."""
    T = 2 * math.pi  # omega = 1 rad/s at U = 1 m/s, c = 1 m, k = 0.5
    dt, rows = (None, None) if steps is None else (T / steps, steps * periods)
    return plunging_wing_case(span=4.0, chord=1.0, amplitude=0.25, k=0.5, velocity=1.0,
                              nc=nc, ns=ns, harmonics=N, dt=dt, rows=rows,
                              spacing_span="cosine").replace(core=core)


def rotor(ns=8, steps=36, revs=2):
    # the paper's rotor: R = 0.8 m, c = 0.2 m, 45 deg pitch, Omega = 10 rad/s, N = 2
    return rotor_case(nc=2, ns=ns, harmonics=2, rows=steps * revs, dt=2 * math.pi / 10.0 / steps)


def _cl1(r):
    return float(np.hypot(*np.asarray(r.fourier["CL"])[1:3]))


def run(make, values, key, outputs):
    rows = []
    for v in values:
        case = make(**{key: v})
        r = f.solve(case)
        rows.append((v, {k: fn(r) for k, fn in outputs.items()}, r.wall_time_s["solve"],
                     r.wall_time_s["compile"]))
    return rows


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", default="convergence_out")
    p.add_argument("--quick", action="store_true",
                   default=bool(os.environ.get("FDUVLM_EXAMPLE_QUICK")))
    args = p.parse_args(argv)
    q = args.quick
    wing_out = {"|CL_1|": _cl1, "CD_mean": lambda r: float(r.mean["CD"])}
    rotor_out = {"CT_mean": lambda r: float(r.mean["CT"])}
    small = dict(nc=2, ns=6, steps=12, periods=2) if q else {}

    def w(**kw):
        return wing(**{**small, **kw})

    def w_matched(**kw):  # the chordwise panel and the step refined together (the default)
        return wing(**{**small, **kw, "steps": None})

    studies = [
        ("wing", "N", w, "N", (1, 2) if q else (1, 2, 3, 4, 6), wing_out),
        ("wing", "chordwise panels, dt = c/(nc |v|)", w_matched, "nc",
         (1, 2) if q else (1, 2, 4, 8), wing_out),
        ("wing", "chordwise panels at dt = T/24", w, "nc", (2, 4) if q else (1, 2, 4, 8),
         wing_out),
        ("wing", "spanwise panels", w, "ns", (4, 6) if q else (4, 8, 16, 32), wing_out),
        ("wing", "steps per period", w, "steps", (12, 16) if q else (12, 24, 48, 96), wing_out),
        ("wing", "wake periods", w, "periods", (1, 2) if q else (1, 2, 4, 8), wing_out),
        ("wing", "core radius / c", w, "core", (1e-3, 1e-2) if q else (1e-4, 1e-3, 1e-2, 5e-2),
         wing_out),
        ("rotor", "spanwise panels", rotor, "ns", (4, 6) if q else (4, 8, 16), rotor_out),
        ("rotor", "steps per revolution", rotor, "steps", (12, 18) if q else (18, 36, 72),
         rotor_out),
        ("rotor", "wake revolutions", rotor, "revs", (1, 2) if q else (1, 2, 4, 8), rotor_out),
    ]
    results = []
    t0 = time.perf_counter()
    for body, label, make, key, values, outs in studies:
        rows = run(make, values, key, outs)
        results.append((body, label, rows))
        ref = rows[-1][1] if key != "core" else rows[1][1]  # core: against the default
        print(f"\n{body}: {label}")
        for v, vals, ts, tc in rows:
            cells = "  ".join(f"{k} {x:.6f} ({(x - ref[k]) / abs(ref[k]):+.2e})"
                              for k, x in vals.items())
            print(f"  {key} = {v:<8g} {cells}  solve {ts * 1e3:7.1f} ms (compile {tc:.1f} s)")
    print(f"\ntotal {time.perf_counter() - t0:.0f} s")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 5, figsize=(17, 6.5))
    for ax, (body, label, rows) in zip(axes.ravel(), results, strict=True):  # 10 studies
        name = next(iter(rows[0][1]))
        x = [r[0] for r in rows]
        y = [r[1][name] for r in rows]
        ax.plot(x, y, "o-")
        if label in ("core radius / c",) or max(x) / max(min(x), 1e-300) > 10:
            ax.set_xscale("log")
        ax.set_xlabel(label)
        ax.set_ylabel(f"{body} {name}")
        ax.ticklabel_format(axis="y", useOffset=False)
        ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(out / "convergence.png", dpi=110)
    plt.close(fig)
    print(f"wrote {out / 'convergence.png'}")
    return results


if __name__ == "__main__":
    main()
