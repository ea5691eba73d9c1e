"""The tutorial scripts of the documentation run, on their reduced (``--quick``) sizes, and
give what their pages say (issue 14)."""

from tests.conftest import load_example


def test_steady_wing_tutorial_approaches_lifting_line(tmp_path):
    rows = load_example("steady_wing").main(["--quick", "--out", str(tmp_path)])
    assert (tmp_path / "steady_wing.png").stat().st_size > 10_000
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
