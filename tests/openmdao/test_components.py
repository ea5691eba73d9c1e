"""OpenMDAO components: each one's partials and the group's reverse-mode totals against
finite differences, and exact equivalence with the core solve."""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import openmdao.api as om
import pytest
from openmdao.utils.assert_utils import assert_check_partials, assert_check_totals

from fduvlm import parameters as P
from fduvlm.core.residual import objective
from fduvlm.core.uvlm import solve_case
from fduvlm.errors import FduvlmInputError
from fduvlm.openmdao import UVLMGroup

from .conftest import PARAMS

STAGES = ("bound_mesh", "wake_geometry", "influence", "circulation", "loads", "wake_residual")


def problem(case, params=PARAMS, mode="rev", **kw):
    prob = om.Problem(reports=False)
    prob.model.add_subsystem("uvlm", UVLMGroup(case=case, parameters=params, **kw),
                             promotes=["*"])
    prob.setup(mode=mode)
    prob.run_model()
    return prob


@pytest.fixture(scope="module")
def rotor_prob(om_case):
    return problem(om_case, regularization={"Dr": 0.1})


def test_group_equals_core_solve(rotor_prob, om_case):
    sol = solve_case(om_case)
    np.testing.assert_allclose(rotor_prob["gamma"], sol.gamma, rtol=1e-10, atol=1e-10)
    for k in ("CT", "CQ", "CP", "CL", "CD"):
        np.testing.assert_allclose(rotor_prob[k], sol.coefficients[k], rtol=1e-10, atol=1e-10)
        np.testing.assert_allclose(rotor_prob[f"{k}_mean"], sol.mean[k], rtol=1e-10,
                                   atol=1e-10)
    # performance figures of the means (eq. 8.8), as the core reports them
    from fduvlm.api import performance

    perf = performance(om_case, {k: float(v) for k, v in sol.mean.items()})
    assert set(perf) == {"figure_of_merit", "climb_efficiency"}
    for k, v in perf.items():
        np.testing.assert_allclose(rotor_prob[k], v, rtol=1e-10)
    J = objective(om_case, sol, {"Dr": 0.1})
    np.testing.assert_allclose(rotor_prob["wake_objective"], J, rtol=1e-10)


@pytest.mark.parametrize("fixture, stage", [("rotor_prob", s) for s in STAGES]
                         + [("wing_prob", s) for s in STAGES[:5]])
def test_partials(request, fixture, stage):
    """Every stage's partials against central differences, on the rotor with its shaped wake
    and on the plunging wing (issue 13: not only the rotor)."""
    prob = request.getfixturevalue(fixture)
    data = prob.check_partials(includes=[f"uvlm.{stage}"], method="fd", form="central",
                               step=1e-6, compact_print=True, out_stream=None)
    assert data, f"no partials checked for {stage}"
    assert_check_partials(data, atol=2e-6, rtol=2e-5)


def test_totals_reverse(rotor_prob):
    data = rotor_prob.check_totals(of=["CT_mean", "CP_mean", "CT", "wake_objective",
                                       "figure_of_merit"],
                                   wrt=["pitch", "twist", "omega", "wake_cp"], method="fd",
                                   form="central", step=1e-6, out_stream=None)
    assert_check_totals(data, atol=1e-7, rtol=1e-5)


def test_totals_equal_jax_gradient(rotor_prob, om_case):
    tot = rotor_prob.compute_totals(of=["CT_mean"], wrt=["pitch", "twist", "omega"])

    def ct(x):
        return solve_case(P.apply(om_case, PARAMS, [x[0], x[1], x[2]])).mean["CT"]

    x0 = jnp.array([rotor_prob[p.name][0] for p in PARAMS])
    g = np.asarray(jax.jit(jax.grad(ct))(x0))  # compiled: op by op it took most of the test
    got = [tot["CT_mean", p.name][0, 0] for p in PARAMS]
    np.testing.assert_allclose(got, g, rtol=1e-10)


def test_wing_parameters_with_units(om_wing):
    params = (P.amplitude(), P.density(), P.Parameter("v_inf", "flow.velocity", "m/s", (3,)),
              P.span())
    prob = problem(om_wing, params)
    assert "wake_residual" not in [s.name for s in prob.model.uvlm.system_iter()]
    sol = solve_case(om_wing)
    np.testing.assert_allclose(prob["CL"], sol.coefficients["CL"], rtol=1e-10, atol=1e-10)
    np.testing.assert_allclose(prob["propulsive_efficiency"],
                               -prob["CD_mean"] / prob["CPin_mean"], rtol=1e-12)
    data = prob.check_totals(of=["CD_mean", "CL", "force", "propulsive_efficiency"],
                             wrt=["amplitude", "rho", "v_inf", "span"],
                             method="fd", form="central", step=1e-6, out_stream=None)
    assert_check_totals(data, atol=1e-7, rtol=1e-5)
    # units: the amplitude in cm moves the wing by the same metres
    prob2 = om.Problem(reports=False)
    ivc = prob2.model.add_subsystem("ivc", om.IndepVarComp())
    ivc.add_output("amp_cm", 10.0, units="cm")
    prob2.model.add_subsystem("uvlm", UVLMGroup(case=om_wing, parameters=params[:1]))
    prob2.model.connect("ivc.amp_cm", "uvlm.amplitude")
    prob2.setup()
    prob2.run_model()
    np.testing.assert_allclose(prob2["uvlm.CL"], prob["CL"], rtol=1e-12)


def test_bad_parameter_path(om_wing):
    with pytest.raises(FduvlmInputError, match="Parameter.path"):
        problem(om_wing, (P.Parameter("x", "surfaces[*].geometry.no_such_thing"),))
    with pytest.raises(FduvlmInputError, match="index below"):
        problem(om_wing, (P.Parameter("x", "surfaces[3].geometry.span", "m"),))
    with pytest.raises(FduvlmInputError, match="shape"):
        problem(om_wing, (P.Parameter("v", "flow.velocity", "m/s"),))
    with pytest.raises(FduvlmInputError, match="static"):
        problem(om_wing, (P.Parameter("n", "surfaces[0].geometry.ns"),))
    with pytest.raises(FduvlmInputError, match="not a Wing"):
        problem(om_wing, (P.Parameter("g", "surfaces[0].geometry"),))
    # an int given where a float belongs (density = 1) is still a parameter
    c_int = om_wing.replace(flow=dataclasses.replace(om_wing.flow, density=1))
    assert P.value_of(c_int, P.density()) == 1.0
    with pytest.raises(FduvlmInputError, match="distinct"):
        problem(om_wing, (P.pitch("a"), P.twist("a")))


def test_mirror_symmetric_wing_group_equals_whole(om_wing):
    """The stage components on the y >= 0 half of a symmetric wing (theory 3.7): outputs and
    reverse totals equal to the whole wing's (ns = 4: the half has 2 panels a side)."""
    whole = om_wing.replace(surfaces=tuple(
        dataclasses.replace(s, geometry=s.geometry.replace(ns=4)) for s in om_wing.surfaces))
    params = (P.amplitude(), P.twist(), P.density())
    probs = {k: problem(c, params) for k, c in (("whole", whole),
                                                 ("half", whole.replace(symmetry="xz")))}
    for k in ("CL", "CD", "Cm", "CPin"):
        np.testing.assert_allclose(probs["half"][f"{k}_mean"], probs["whole"][f"{k}_mean"],
                                   rtol=1e-12, atol=1e-14)
    assert probs["half"]["gamma"].shape[-1] * 2 == probs["whole"]["gamma"].shape[-1]
    tot = {k: p.compute_totals(["CD_mean", "CL_mean"], [q.name for q in params])
           for k, p in probs.items()}
    for key, val in tot["whole"].items():
        np.testing.assert_allclose(tot["half"][key], val, rtol=1e-10, atol=1e-13,
                                   err_msg=str(key))
    assert np.abs(tot["whole"][("CD_mean", "amplitude")]).max() > 1e-3


@pytest.fixture(scope="module")
def wing_prob(om_wing):
    return problem(om_wing, (P.amplitude(), P.twist(), P.density()))


def test_two_lifting_systems_in_one_problem(om_wing):
    """A wing and a tail, each a UVLMGroup added under its own name without promotion, beside
    the model's own variables named as the groups' (``CD_mean``, ``amplitude``): no name
    collides, one design variable drives both, and the totals of a sum equal the sum of each
    system's own totals."""
    tail = om_wing.replace(surfaces=tuple(
        dataclasses.replace(s, geometry=s.geometry.replace(span=1.5, root_chord=0.5,
                                                           origin=(4.0, 0.0, 0.3)))
        for s in om_wing.surfaces))
    params = (P.amplitude(),)
    prob = om.Problem(reports=False)
    m = prob.model
    ivc = m.add_subsystem("design", om.IndepVarComp(), promotes=["*"])
    ivc.add_output("amplitude", 0.1, units="m")
    m.add_subsystem("wing", UVLMGroup(case=om_wing, parameters=params))
    m.add_subsystem("tail", UVLMGroup(case=tail, parameters=params))
    m.connect("amplitude", ["wing.amplitude", "tail.amplitude"])
    m.add_subsystem("total", om.ExecComp("CD_mean = a + b"), promotes_outputs=["CD_mean"])
    m.connect("wing.CD_mean", "total.a")
    m.connect("tail.CD_mean", "total.b")
    prob.setup(mode="rev")
    prob.run_model()
    alone = {k: problem(c, params) for k, c in (("wing", om_wing), ("tail", tail))}
    for k, p in alone.items():
        np.testing.assert_allclose(prob[f"{k}.CD_mean"], p["CD_mean"], rtol=1e-12)
        assert abs(float(prob[f"{k}.CD_mean"][0])) > 1e-3
    np.testing.assert_allclose(prob["CD_mean"], prob["wing.CD_mean"] + prob["tail.CD_mean"])
    tot = prob.compute_totals(["CD_mean"], ["amplitude"])[("CD_mean", "amplitude")]
    parts = sum(p.compute_totals(["CD_mean"], ["amplitude"])[("CD_mean", "amplitude")]
                for p in alone.values())
    np.testing.assert_allclose(tot, parts, rtol=1e-10)
    assert abs(float(tot[0, 0])) > 1e-4


def test_options_are_typed(om_wing):
    """A case or parameters of the wrong kind are refused where they are given, naming the
    option (issue 13: typed options)."""
    with pytest.raises(TypeError, match="option 'case'.*'str'.*'Case'"):
        UVLMGroup(case="wing.toml")
    with pytest.raises(TypeError, match="option 'parameters'"):
        UVLMGroup(case=om_wing, parameters=P.amplitude())
    from fduvlm.openmdao.loads import LoadsComp

    with pytest.raises(TypeError, match="option 'case'"):
        LoadsComp(case=None)


def test_cyclic_rotor_is_one_whole_solve_stage_equal_to_the_whole_rotor():
    """A rotor with symmetry = "blades" (theory eq. 3.10) runs as the whole-solve stage: its
    mean CT and its reverse total d CT / d pitch equal the whole rotor's (1e-10); the staged
    chain, which solves every blade, refuses it."""
    from fduvlm.cases import rotor_case

    case = rotor_case(radius=1.0, chord=0.1, blades=3, pitch=0.3, omega=20.0,
                      advance_ratio=0.25, nc=1, ns=4, harmonics=0, inflow="freestream")
    out = []
    for c in (case, case.replace(symmetry="blades")):
        prob = problem(c, params=(P.pitch(),))
        t = prob.compute_totals(["CT_mean"], ["pitch"], driver_scaling=False)
        t = t[("CT_mean", "pitch")]
        out.append((float(prob["CT_mean"][0]), float(np.ravel(t)[0])))
    assert [type(s).__name__ for s in prob.model.uvlm.system_iter(recurse=False)] == [
        "SolveComp"]
    np.testing.assert_allclose(out[1], out[0], rtol=1e-10)
    with pytest.raises(FduvlmInputError, match="staged=True"):
        problem(case.replace(symmetry="blades"), params=(P.pitch(),), staged=True)


def test_solve_stage_fails_the_point_of_a_thrust_too_light_for_its_inflow_wake():
    """Theory 15.5a-b: the whole-solve stage of a hover rotor on its Landgrebe wake raises
    AnalysisError (a failed point for the driver) where fduvlm.solve refuses the case -- at
    -2 deg pitch its spurious thrust root was +3.7e-6, returned without a word before -- and
    solves it again when the driver moves back to 8 deg, with the wake's length and the
    root's feedback as outputs."""
    import math

    from fduvlm.cases import rotor_case

    case = rotor_case(radius=1.0, chord=0.1, blades=2, pitch=math.radians(8.0), omega=20.0,
                      advance_ratio=0.0, nc=1, ns=6, harmonics=0, spacing="cosine")
    prob = problem(case, params=(P.pitch(),))
    ct8 = float(prob["CT_mean"][0])
    assert ct8 == pytest.approx(float(solve_case(case).mean["CT"]), rel=1e-12)
    assert float(prob.get_val("wake_length", units="m")[0]) > 3.0
    assert 0.0 < float(prob["wake_feedback"][0]) < 0.5  # a sound root (theory 15.5b)
    prob.set_val("pitch", math.radians(-2.0))
    with pytest.raises(om.AnalysisError, match="landgrebe wake's thrust root .* is spurious"):
        prob.run_model()
    prob.set_val("pitch", math.radians(8.0))
    prob.run_model()
    assert float(prob["CT_mean"][0]) == pytest.approx(ct8, rel=1e-12)
