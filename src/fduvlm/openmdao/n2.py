"""A static N2 (design structure matrix) picture of a problem: components on the diagonal,
the variables each passes to another above or below it. The interactive N2 is
``openmdao.api.n2``; this one is a PNG for documents."""

from __future__ import annotations

from collections import defaultdict


def connections(prob):
    """``{(source component, target component): [promoted variable names]}`` of a set-up
    problem; design inputs (the automatic IVC) appear as ``"design inputs"``."""
    from openmdao.core.component import Component

    comps = [s.pathname for s in prob.model.system_iter(typ=Component, recurse=True)]
    out = defaultdict(list)
    inputs = prob.model.list_inputs(out_stream=None, return_format="dict", prom_name=True)
    for abs_in, meta in inputs.items():
        tgt = abs_in.rsplit(".", 1)[0]
        src = prob.model.get_source(abs_in).rsplit(".", 1)[0]
        if src == "_auto_ivc":
            src = "design inputs"
        name = meta["prom_name"].rsplit(".", 1)[-1]
        if name not in out[(src, tgt)]:
            out[(src, tgt)].append(name)
    order = ["design inputs"] + [c for c in comps if c != "_auto_ivc"]
    return order, dict(out)


def n2_picture(prob, path, title="fduvlm UVLMGroup"):
    """Write the N2 picture of ``prob`` (after ``setup``/``final_setup``) to ``path``."""
    from ..io.plots import _plt, _save

    plt = _plt()
    order, conns = connections(prob)
    n = len(order)
    fig, ax = plt.subplots(figsize=(1.9 * n, 1.5 * n))
    for i, name in enumerate(order):
        ax.add_patch(plt.Rectangle((i, n - 1 - i), 1, 1, color="#3b6ea5"))
        ax.text(i + 0.5, n - 0.5 - i, name.split(".")[-1].replace("_", "\n"), ha="center",
                va="center", color="w", fontsize=8, weight="bold")
    for (s, t), names in conns.items():
        if s not in order or t not in order:
            continue
        i, j = order.index(s), order.index(t)
        ax.add_patch(plt.Rectangle((j, n - 1 - i), 1, 1, color="#d9e6f2"))
        ax.text(j + 0.5, n - 0.5 - i, "\n".join(names[:6]) + ("\n..." if len(names) > 6 else ""),
                ha="center", va="center", fontsize=5.5)
    ax.set_xlim(0, n)
    ax.set_ylim(0, n)
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])
    ax.set_title(title + "  (row: source, column: target)", fontsize=9)
    return _save(fig, path, 130)
