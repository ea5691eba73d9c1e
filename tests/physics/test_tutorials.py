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
        assert abs(s20 / ll20 - 1) < 0.02, (planform, s20, ll20)  # 2 x 12 panels
        assert s4 < ll4 and abs(s4 / hb4 - 1) < 0.03  # low AR: below LL, near Helmbold
        assert s20 > s4
