"""The MDO rotor example on a small mesh: the all-at-once problem lowers the design
objective at the required thrust, the recorder holds the history, the N2 picture is drawn."""


import numpy as np
import openmdao.api as om
import pytest

from ..conftest import load_example


def example():
    return load_example("mdo_rotor")


@pytest.mark.slow
def test_small_mdo_rotor(tmp_path):
    ex = example()
    case = ex.make_case(ns=3, rows=12, ncp=4, ncp_span=2)
    rec = om.SqliteRecorder(str(tmp_path / "h.sql"))
    prob, ref = ex.build(case, maxiter=40, recorder=rec)
    prob.final_setup()
    from fduvlm.openmdao.n2 import connections, n2_picture

    order, conns = connections(prob)
    assert order[:3] == ["design inputs", "uvlm.bound_mesh", "uvlm.wake_geometry"]
    assert "gamma" in conns[("uvlm.circulation", "uvlm.loads")]
    import matplotlib.pyplot as plt

    import fduvlm.io.plots as plots

    figs = []  # the picture as drawn: one dark cell per stage on the diagonal, one light
    save = plots._save  # cell per connected pair, each named by what it carries
    plots._save = lambda fig, path, dpi=120: figs.append(fig) or save(fig, path, dpi)
    try:
        path = n2_picture(prob, tmp_path / "n2.png")
    finally:
        plots._save = save
    assert path.exists()
    (ax,) = figs[0].axes
    cells = [p for p in ax.patches if isinstance(p, plt.Rectangle)]
    pairs = [k for k in conns if k[0] in order and k[1] in order]
    n = len(order)
    diag = {(round(p.get_x()), round(p.get_y())) for p in cells
            if p.get_facecolor()[:3] == plt.matplotlib.colors.to_rgb("#3b6ea5")}
    assert diag == {(i, n - 1 - i) for i in range(n)}
    light = {(round(p.get_x()), round(p.get_y())) for p in cells
             if p.get_facecolor()[:3] == plt.matplotlib.colors.to_rgb("#d9e6f2")}
    assert light == {(order.index(t), n - 1 - order.index(s)) for s, t in pairs}
    texts = "\n".join(t.get_text() for t in ax.texts)
    assert "gamma" in texts and "bound\nmesh" in texts
    prob.run_model()
    f0 = float(prob["f"][0])
    np.testing.assert_allclose(f0, 2.0, rtol=1e-10)  # both terms normalised by their start
    result = prob.run_driver()
    prob.cleanup()
    assert result.success
    np.testing.assert_allclose(prob["CT_mean"], ref["CT0"], rtol=1e-6)
    assert float(prob["f"][0]) < 0.8 * f0
    assert float(prob["CP_mean"][0]) < ref["CP0"]
    assert float(prob["wake_objective"][0]) < ref["J0"]
    cr = om.CaseReader(str(tmp_path / "h.sql"))
    assert len(cr.list_cases("driver", out_stream=None)) >= 2
