"""Plots: coefficients over the period and the circulation map."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path, dpi=120):
    """Lay out, write and close ``fig``; returns the path."""
    import matplotlib.pyplot as plt

    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return Path(path)


def plot_coefficients(results, path, names=None):
    """Each coefficient's Fourier series over one period, with the instance values."""
    plt = _plt()
    names = names or [n for n in ("CL", "CD", "Cm", "CT", "CQ", "CP") if n in results.fourier]
    T = results.period
    t = np.linspace(0.0, T, 241)
    fig, axes = plt.subplots(len(names), 1, figsize=(7, 1.9 * len(names) + 0.6), sharex=True)
    axes = np.atleast_1d(axes)
    for ax, n in zip(axes, names, strict=True):
        ax.plot(t / T, results.coefficient(n, t), "-", lw=1.5, label="Fourier series")
        ax.plot(results.time / T, results.coefficients[n], "o", ms=5, label="instances")
        ax.axhline(results.mean[n], color="0.6", lw=0.8, ls="--", label="period mean")
        ax.set_ylabel(n)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8, loc="best")
    axes[0].set_title(f"{results.name} (N = {results.harmonics})", fontsize=10)
    axes[-1].set_xlabel("t / T")
    return _save(fig, path)


def plot_circulation(results, path):
    """Bound circulation of every surface at instance 0 (chordwise x spanwise map), and the
    trailing-edge circulation against the spanwise index at every instance."""
    plt = _plt()
    ns_surf = len(results.surface_gamma)
    fig, axes = plt.subplots(1 + ns_surf, 1, figsize=(7, 2.2 * (1 + ns_surf) + 0.4))
    axes = np.atleast_1d(axes)
    vmax = max(float(np.abs(g[0]).max()) for g in results.surface_gamma) or 1.0
    for ax, g, k in zip(axes[:-1], results.surface_gamma, range(ns_surf), strict=True):
        im = ax.imshow(g[0], aspect="auto", cmap="RdBu_r", vmin=-vmax, vmax=vmax,
                       origin="upper", interpolation="nearest")
        ax.set_ylabel("chordwise i")
        ax.set_title(f"surface {k}: bound circulation at t = 0 (m^2/s)", fontsize=9)
        fig.colorbar(im, ax=ax)
    ax = axes[-1]
    for i, t in enumerate(results.time):
        ax.plot(results.gamma_te[i], "-", lw=1.2, label=f"t/T = {t / results.period:.3f}")
    ax.set_xlabel("trailing-edge ring (surfaces concatenated)")
    ax.set_ylabel("Gamma_TE (m^2/s)")
    ax.grid(alpha=0.3)
    if len(results.time) <= 9:
        ax.legend(fontsize=7, ncol=3)
    return _save(fig, path)


def plot_wakes(named, path, instance=0, title=""):
    """3-D view of the wake sheets of several results (``[(label, results), ...]``)."""
    plt = _plt()
    fig = plt.figure(figsize=(5.2 * len(named), 4.4))
    for k, (label, res) in enumerate(named):
        ax = fig.add_subplot(1, len(named), k + 1, projection="3d")
        for w in res.wake_nodes:
            g = w[instance]
            ax.plot_wireframe(g[..., 0], g[..., 1], g[..., 2], lw=0.4, color=f"C{k}")
        for b in res.bound_nodes:
            g = b[instance]
            ax.plot_surface(g[..., 0], g[..., 1], g[..., 2], color="k")
        ax.set_title(label, fontsize=9)
        ax.set_xlabel("x")
        ax.set_ylabel("y")
        ax.set_zlabel("z")
    if title:
        fig.suptitle(title, fontsize=10)
    return _save(fig, path, 110)


def plot_series(series, path, ylabel, xlabel, title=""):
    """Line plot of ``[(label, x, y, style), ...]``."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6.5, 3.6))
    for label, x, y, style in series:
        ax.plot(x, y, style, label=label, ms=3)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    if title:
        ax.set_title(title, fontsize=10)
    return _save(fig, path)
