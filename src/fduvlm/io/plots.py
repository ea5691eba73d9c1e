"""Plots: coefficients over the period and the circulation map."""

from __future__ import annotations

from pathlib import Path

import numpy as np


class _Figures:
    """The two figure makers of pyplot that fduvlm uses (``subplots``, ``figure``) and
    ``Rectangle``, on :class:`matplotlib.figure.Figure` without pyplot: no pyplot import
    (0.45 s of a process's first plot, issue 12), no global figure state to close, nothing
    to pick a GUI backend for (a figure writes itself through Agg)."""

    def __init__(self):
        from matplotlib.figure import Figure
        from matplotlib.patches import Rectangle

        self._figure, self.Rectangle = Figure, Rectangle

    def figure(self, figsize=None):
        return self._figure(figsize=figsize)

    def subplots(self, nrows=1, ncols=1, figsize=None, **kwargs):
        fig = self._figure(figsize=figsize)
        return fig, fig.subplots(nrows, ncols, **kwargs)


def _plt():
    return _Figures()


def _save(fig, path, dpi=120):
    """Lay out and write ``fig``; returns the path. PNGs are written with zlib level 1 (the
    default 6 spent about 25 ms more a figure, for files 10% smaller; issue 12)."""
    fig.tight_layout()
    kwargs = {"pil_kwargs": {"compress_level": 1}} if str(path).lower().endswith(".png") else {}
    fig.savefig(path, dpi=dpi, **kwargs)
    return Path(path)


def _no_roundoff(ax, values):
    """Plain tick labels, and a flat series (a steady case: harmonics at round-off) drawn
    flat in a band of +-5% of its value, never its 1e-13 wiggle."""
    ax.ticklabel_format(axis="y", useOffset=False, style="plain")
    v = np.asarray(values, dtype=float)
    mid = float(np.mean(v))
    if np.ptp(v) <= 1e-9 * max(abs(mid), 1e-300):
        half = 0.05 * abs(mid) if mid != 0 else 1.0
        ax.set_ylim(mid - half, mid + half)
        return True
    return False


def coefficient_data(results, names=None):
    """What :func:`draw_coefficients` draws, as plain numbers (numpy, no solver objects: a
    plot process without JAX can draw it): each coefficient's Fourier series on 241 times of
    the period, its instance values and its mean; rotors CT, CQ, CP, wings CL, CD, Cm and the
    input power CPin."""
    from ..core.loads import ROTOR_COEFFICIENTS, WING_COEFFICIENTS

    rotor = "CT" in results.fourier
    default = ROTOR_COEFFICIENTS if rotor else tuple(k for k in WING_COEFFICIENTS if k != "CY")
    names = names or [n for n in default if n in results.fourier
                      and (n != "CPin" or np.any(results.coefficients[n] != 0))]
    T = results.period
    t = np.linspace(0.0, T, 241)
    return {"title": f"{results.name} (N = {results.harmonics})", "t": t / T,
            "instances": np.asarray(results.time) / T,
            "rows": [(n, np.asarray(results.coefficient(n, t)),
                      np.asarray(results.coefficients[n], float), float(results.mean[n]))
                     for n in names]}


def draw_coefficients(data, path):
    """Draw :func:`coefficient_data` into ``path``."""
    plt = _plt()
    rows = data["rows"]
    fig, axes = plt.subplots(len(rows), 1, figsize=(7, 1.9 * len(rows) + 0.6), sharex=True)
    axes = np.atleast_1d(axes)
    for ax, (n, series, values, mean) in zip(axes, rows, strict=True):
        if _no_roundoff(ax, np.concatenate([series, values])):
            series = np.full_like(series, mean)
        ax.plot(data["t"], series, "-", lw=1.5, label="Fourier series")
        ax.plot(data["instances"], values, "o", ms=5, label="instances")
        ax.axhline(mean, color="0.6", lw=0.8, ls="--", label="period mean")
        ax.set_ylabel(n)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8, loc="best")
    axes[0].set_title(data["title"], fontsize=10)
    axes[-1].set_xlabel("t / T")
    return _save(fig, path)


def plot_coefficients(results, path, names=None):
    """Each coefficient's Fourier series over one period, with the instance values; rotors
    CT, CQ, CP, wings CL, CD, Cm and the input power CPin."""
    return draw_coefficients(coefficient_data(results, names), path)


def spanwise_stations(results, k):
    """Spanwise coordinate (m) of surface k's strip centres at instance 0: the distance r from
    the rotor axis for a rotor, the lateral coordinate y for a wing; and its label."""
    X = np.asarray(results.bound_nodes[k][0])  # ring nodes [nc+1, ns+1, 3]
    le = 0.5 * (X[0, :-1] + X[0, 1:])
    rot = results.extra.get("rotor")
    if rot:
        e = np.asarray(rot["axis"], float)
        e = e / np.linalg.norm(e)
        q = le - np.asarray(rot["hub"], float)
        return np.linalg.norm(q - np.outer(q @ e, e), axis=-1), "r (m)"
    return le[:, 1], "y (m)"


def circulation_data(results):
    """What :func:`draw_circulation` draws, as plain numbers: per surface its spanwise
    stations and their label, its bound circulation at instance 0 and its trailing-edge
    circulation at every instance; the instances' t/T."""
    surfaces, off = [], 0
    for k, g in enumerate(results.surface_gamma):
        s, label = spanwise_stations(results, k)
        g = np.asarray(g)
        ns = g.shape[2]
        surfaces.append({"s": s, "label": label, "gamma0": g[0],
                         "gamma_te": np.asarray(results.gamma_te)[:, off:off + ns]})
        off += ns
    return {"surfaces": surfaces, "t": np.asarray(results.time) / results.period}


def draw_circulation(data, path):
    """Draw :func:`circulation_data` into ``path``: the bound circulation of every surface
    at instance 0 against the spanwise coordinate and the chordwise position (x/c of the
    panel row), and the trailing-edge circulation against the spanwise coordinate at every
    instance."""
    plt = _plt()
    surf = data["surfaces"]
    fig, axes = plt.subplots(1 + len(surf), 1, figsize=(7, 2.2 * (1 + len(surf)) + 0.4))
    axes = np.atleast_1d(axes)
    vmax = max(float(np.abs(d["gamma0"]).max()) for d in surf) or 1.0
    for k, (ax, d) in enumerate(zip(axes[:-1], surf, strict=True)):
        s, g0 = d["s"], d["gamma0"]
        nc = g0.shape[0]
        edges = np.concatenate([[s[0] - 0.5 * (s[1] - s[0]) if s.size > 1 else s[0] - 0.5],
                                0.5 * (s[1:] + s[:-1]),
                                [s[-1] + 0.5 * (s[-1] - s[-2]) if s.size > 1 else s[0] + 0.5]])
        im = ax.pcolormesh(edges, np.linspace(0.0, 1.0, nc + 1), g0, cmap="RdBu_r",
                           vmin=-vmax, vmax=vmax, shading="flat")
        ax.invert_yaxis()
        ax.set_ylabel("chordwise x/c")
        ax.set_xlabel(d["label"])
        ax.set_title(f"surface {k}: bound ring circulation at t = 0", fontsize=9)
        fig.colorbar(im, ax=ax, label="Gamma (m^2/s)")
    ax = axes[-1]
    for k, d in enumerate(surf):
        for i, t in enumerate(data["t"]):
            ax.plot(d["s"], d["gamma_te"][i], "-", lw=1.2, color=f"C{i % 10}",
                    label=f"t/T = {t:.3f}" if k == 0 else None)
    ax.set_xlabel(surf[-1]["label"])
    ax.set_ylabel("Gamma_TE (m^2/s)")
    ax.ticklabel_format(axis="y", useOffset=False)
    ax.grid(alpha=0.3)
    if len(data["t"]) <= 9:
        ax.legend(fontsize=7, ncol=3)
    return _save(fig, path)


def plot_circulation(results, path):
    """Bound circulation of every surface at instance 0 against the spanwise coordinate and
    the chordwise position (x/c of the panel row), and the trailing-edge circulation against
    the spanwise coordinate at every instance."""
    return draw_circulation(circulation_data(results), path)


def draw_figures(jobs):
    """Draw ``[(kind, data, path), ...]``, kind ``"coefficients"`` (data from
    :func:`coefficient_data`) or ``"circulation"`` (:func:`circulation_data`): what the
    command line's figures process does, and the run itself where that process fails."""
    draw = {"coefficients": draw_coefficients, "circulation": draw_circulation}
    for kind, data, path in jobs:
        draw[kind](data, path)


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
