"""The tutorial scripts of the documentation run, on their reduced (``--quick``) sizes, and
give what their pages say (issue 14)."""

from tests.conftest import load_example


def test_steady_wing_tutorial_approaches_lifting_line(tmp_path, monkeypatch):
    import numpy as np

    import fduvlm.io.plots as plots

    figs = []  # the figure as drawn, captured where it would be written
    monkeypatch.setattr(plots, "_save", lambda fig, path, dpi=120: figs.append(fig) or path)
    rows = load_example("steady_wing").main(["--quick", "--out", str(tmp_path)])
    (ax,) = figs[0].axes
    assert ax.get_xlabel() == "aspect ratio" and "lift slope" in ax.get_ylabel()
    drawn = {ln.get_label(): (np.asarray(ln.get_xdata()), np.asarray(ln.get_ydata()))
             for ln in ax.lines}
    for planform in ("elliptic", "trapezoid"):  # the page's plot is the table it prints
        rs = [r for r in rows if r[0] == planform]
        for label, col in ((f"fduvlm, {planform}", 2), (f"lifting line, {planform}", 3)):
            np.testing.assert_array_equal(drawn[label][0], [r[1] for r in rs])
            np.testing.assert_array_equal(drawn[label][1], [r[col] for r in rs])
    np.testing.assert_array_equal(drawn["Helmbold"][1], [r[4] for r in rows[:2]])
    by = {(p, ar): (s, ll, hb) for p, ar, s, ll, hb, _ in rows}
    for planform in ("elliptic", "trapezoid"):
        s4, ll4, hb4 = by[(planform, 4.0)]
        s20, ll20, _ = by[(planform, 20.0)]
        # 2 x 12 panels; a lifting surface lies below lifting line at AR 20 (the lattice
        # converges from below, eq. 4.7a, to 1.2% (elliptic) and 2.0% (rectangular) under it)
        assert 0.97 < s20 / ll20 < 1.0, (planform, s20, ll20)
        assert s4 < ll4
        if planform == "elliptic":  # Helmbold's formula is for elliptic wings: below it,
            # within 6% at 2 x 12 (5.0%; 3.4% at 8 x 80, the lattice converged to 0.5%)
            assert 0.94 < s4 / hb4 < 1.0, (s4, hb4)
        else:  # a rectangular wing lifts less than the elliptic one of its aspect ratio
            assert s4 < by[("elliptic", 4.0)][0] and s20 < by[("elliptic", 20.0)][0]
        assert s20 > s4
