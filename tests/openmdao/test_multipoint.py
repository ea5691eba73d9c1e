"""Multipoint (issue 15): two flight points of one rotor share the design parameters; each
point's outputs equal its own solve and the weighted mean's reverse totals equal the JAX
gradient of the same mean (serial run; the points sit in an om.ParallelGroup)."""

import jax
import jax.numpy as jnp
import numpy as np
import openmdao.api as om
import pytest

from fduvlm import parameters as P
from fduvlm import solve_case
from fduvlm.cases import rotor_case
from fduvlm.errors import FduvlmInputError
from fduvlm.openmdao import MultipointGroup

SHARED = (P.pitch(), P.twist())
W = {"slow": 3.0, "fast": 1.0}


def _points():
    base = dict(nc=1, ns=3, harmonics=1, rows=8, blades=2)
    return {"slow": rotor_case(advance_ratio=0.25, **base).replace(core=0.05),
            "fast": rotor_case(advance_ratio=0.4, omega=12.0, **base).replace(core=0.05)}


def test_two_points_share_the_design_and_combine_exactly():
    pts = _points()
    prob = om.Problem(reports=False)
    prob.model.add_subsystem("mp", MultipointGroup(points=pts, shared=SHARED,
                                                   local={"fast": (P.omega(),)},
                                                   combine=("CP_mean", "CT_mean"), weights=W),
                             promotes=["*"])
    prob.setup(mode="rev")
    prob.set_val("pitch", 0.7)
    prob.set_val("twist", -0.1)
    prob.run_model()
    x = jnp.array([0.7, -0.1, 12.0])  # pitch, twist (shared), the fast point's omega

    def means(x):
        slow = solve_case(P.apply(pts["slow"], SHARED, [x[0], x[1]])).mean
        fast = solve_case(P.apply(pts["fast"], SHARED + (P.omega(),), [x[0], x[1], x[2]])).mean
        return {"slow": slow, "fast": fast}

    m = jax.jit(means)(x)
    for name in pts:
        for q in ("CT", "CP"):
            np.testing.assert_allclose(prob[f"points.{name}.{q}_mean"], m[name][q], rtol=1e-12)
    assert prob["points.slow.CT_mean"][0] != prob["points.fast.CT_mean"][0]

    def mean_cp(x):
        m = means(x)
        return (3.0 * m["slow"]["CP"] + 1.0 * m["fast"]["CP"]) / 4.0

    np.testing.assert_allclose(prob["CP_mean_weighted"], (3.0 * m["slow"]["CP"]
                                                         + m["fast"]["CP"]) / 4.0, rtol=1e-12)
    wrt = ["pitch", "twist", "points.fast.omega"]
    tot = prob.compute_totals(of=["CP_mean_weighted"], wrt=wrt)
    g = np.asarray(jax.jit(jax.grad(mean_cp))(x))  # jitted: eager reverse mode is slow
    np.testing.assert_allclose([tot["CP_mean_weighted", v][0, 0] for v in wrt], g, rtol=1e-10)


def test_multipoint_options_are_checked():
    pts = _points()
    for kw, match in ((dict(points={}), "at least one"),
                      (dict(points={"a b": pts["slow"]}), "identifiers"),
                      (dict(points=pts, local={"cruise": ()}), "names must be points"),
                      (dict(points=pts, weights={"slow": -1.0}), "not all zero")):
        prob = om.Problem(reports=False)
        prob.model.add_subsystem("mp", MultipointGroup(**kw))
        with pytest.raises(FduvlmInputError, match=match):
            prob.setup()


def test_hover_point_takes_the_whole_solve_stage_with_its_inflow_wake():
    """A hovering rotor's wake carries its own inflow (theory sec. 15), which the stages
    cannot hold: UVLMGroup then uses one SolveComp, so a hover point sits beside a climb point
    in one multipoint problem. Its CT equals the core's solve (the Landgrebe wake at its
    thrust root) and its reverse totals equal jax.grad through that root."""
    from fduvlm.openmdao import SolveComp, UVLMGroup

    base = dict(nc=1, ns=3, blades=2, radius=1.0, chord=0.1, pitch=0.14, omega=20.0)
    hover = rotor_case(advance_ratio=0.0, harmonics=0, rows=36, **base).replace(core=0.05)
    climb = rotor_case(advance_ratio=0.25, harmonics=0, rows=24, **base).replace(core=0.05)
    assert hover.wake_model == "landgrebe" and climb.wake_model == "freestream"
    pts = {"hover": hover, "climb": climb}
    prob = om.Problem(reports=False)
    prob.model.add_subsystem("mp", MultipointGroup(points=pts, shared=SHARED,
                                                   combine=("CP_mean",)), promotes=["*"])
    prob.setup(mode="rev")
    prob.run_model()
    assert isinstance(prob.model.mp.points.hover.solve, SolveComp)
    assert not hasattr(prob.model.mp.points.climb, "solve")  # the staged chain

    def ct_hover(x):
        return solve_case(P.apply(hover, SHARED, [x[0], x[1]])).mean["CT"]

    x = jnp.array([0.14, 0.0])
    ct = float(jax.jit(ct_hover)(x))
    np.testing.assert_allclose(prob["points.hover.CT_mean"], ct, rtol=1e-12)
    np.testing.assert_allclose(prob["points.hover.wake_thrust"], ct, rtol=1e-9)  # at its root
    tot = prob.compute_totals(of=["points.hover.CT_mean"], wrt=["pitch", "twist"])
    g = np.asarray(jax.jit(jax.grad(ct_hover))(x))
    np.testing.assert_allclose([tot["points.hover.CT_mean", v][0, 0] for v in ("pitch", "twist")],
                               g, rtol=1e-9)
    assert g[0] > 0  # more pitch, more thrust
    with pytest.raises(FduvlmInputError, match="staged"):
        p2 = om.Problem(reports=False)
        p2.model.add_subsystem("r", UVLMGroup(case=hover, staged=True))
        p2.setup()
