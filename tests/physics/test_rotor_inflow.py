"""Rotor wakes that carry their own inflow (theory sec. 15): hover thrust independent of the
wake length, against blade-element momentum theory, consistent with its own loads, with
implicit-function gradients; the rule that picks the model; no in-plane wake in silence."""

import math
import re

import jax
import jax.numpy as jnp
import pytest

import fduvlm as f
from fduvlm.analytic import bemt_thrust_coefficient
from fduvlm.cases import plunging_wing_case, rotor_case
from fduvlm.core import inflow, uvlm
from fduvlm.errors import FduvlmInputError
from fduvlm.reference import march

OMEGA = 20.0
DT = 2 * math.pi / OMEGA / 36  # 10 deg of azimuth a step


def _hover(theta_deg, revs=2, **kw):
    return rotor_case(radius=1.0, chord=0.1, blades=2, pitch=math.radians(theta_deg),
                      omega=OMEGA, advance_ratio=0.0, nc=2, ns=8, harmonics=0,
                      rows=36 * revs, dt=DT, **kw)


@pytest.fixture(scope="module")
def hover_ct():
    """Mean CT of the 2-blade hover rotor (2 x 8 panels, N = 0) at theta 8 and 12 deg with
    2 revolutions of near wake (plus the default far wake)."""
    out = {}
    for th in (8.0, 12.0):
        res = f.solve(_hover(th))
        assert res.extra["wake"]["inflow"] == "landgrebe"
        assert res.extra["wake"]["converged"]
        out[th] = res.mean["CT"]
    return out


@pytest.mark.slow
def test_hover_thrust_does_not_depend_on_wake_length(hover_ct):
    """2 -> 12 revolutions of near wake changes CT by < 1% (the freestream wake of a
    hovering rotor lies in the disk: its CT fell 3x over the same range, issue 11)."""
    long = f.solve(_hover(8.0, revs=12)).mean["CT"]
    assert abs(long - hover_ct[8.0]) / long < 0.01


@pytest.mark.slow
def test_hover_thrust_against_blade_element_momentum(hover_ct):
    """Hover CT against BEMT with Prandtl's tip loss. The lattice sits above BEMT by about as
    much as it does in fast axial climb, where the wake is the freestream helix and no inflow
    model enters (theta 20 deg, lambda_c = 0.2: +12.8% at 2 x 8 panels): the hover model adds
    less than 5% to the lattice's own difference from BEMT."""
    climb = rotor_case(radius=1.0, chord=0.1, blades=2, pitch=math.radians(20.0), omega=OMEGA,
                       advance_ratio=0.2, nc=2, ns=8, harmonics=0, rows=36 * 8, dt=DT)
    assert climb.wake_model == "freestream"
    gap_climb = f.solve(climb).mean["CT"] / bemt_thrust_coefficient(
        math.radians(20.0), 2, 0.1, climb_ratio=0.2)
    for th, ct in hover_ct.items():
        gap = ct / bemt_thrust_coefficient(math.radians(th), 2, 0.1)
        assert 1.0 < gap < 1.16, (th, gap)
        assert abs(gap / gap_climb - 1.0) < 0.05, (th, gap, gap_climb)


@pytest.mark.slow
def test_cosine_blades_meet_blade_element_momentum():
    """With cosine radial spacing (collocated at the spacing parameter's midpoint, eq. 4.7a)
    the 2 x 8 lattice meets BEMT with tip loss: fast axial climb (freestream helix, no model)
    within 1% (measured 0.996), hover with the Landgrebe wake within 5% at 8 and 12 deg
    (1.018, 0.993). Uniform blades of 8 panels read 12-13% above (first-order spanwise error,
    docs/choosing.md)."""
    climb = rotor_case(radius=1.0, chord=0.1, blades=2, pitch=math.radians(20.0), omega=OMEGA,
                       advance_ratio=0.2, nc=2, ns=8, harmonics=0, rows=36 * 8, dt=DT,
                       spacing="cosine")
    ratio = f.solve(climb).mean["CT"] / bemt_thrust_coefficient(math.radians(20.0), 2, 0.1,
                                                                climb_ratio=0.2)
    assert abs(ratio - 1) < 0.01, ratio
    for th in (8.0, 12.0):
        res = f.solve(_hover(th, spacing="cosine"))
        assert res.extra["wake"]["inflow"] == "landgrebe" and res.extra["wake"]["converged"]
        ratio = res.mean["CT"] / bemt_thrust_coefficient(math.radians(th), 2, 0.1)
        assert abs(ratio - 1) < 0.05, (th, ratio)


def test_wake_through_a_blade_is_flagged_and_refused_when_strict():
    """Theory 3.2a: the issue's edgewise rotor (4 blades, mu 0.06) with the in-plane
    freestream wake puts a wake filament on the next blade (distance 0): warned, listed in
    results.json, refused with strict=True; the default momentum wake is clear of it."""
    from fduvlm.errors import FduvlmInputError

    def case(inflow):
        return rotor_case(radius=1.0, chord=0.1, blades=4, pitch=math.radians(8.0),
                          omega=20.0, advance_ratio=0.06, flow="edgewise", nc=3, ns=3,
                          harmonics=1, rows=72, inflow=inflow)

    with pytest.warns(RuntimeWarning, match="core radii"):
        res = f.solve(case("freestream"))
    p = res.extra["proximity"]
    assert p["flagged"] and p["core_radii"] < 1e-6 and p["wake_of"] != p["near"]
    assert any("core radii" in w for w in res.to_dict()["warnings"])
    with pytest.raises(FduvlmInputError, match="strict"):
        f.solve(case("freestream"), strict=True)
    clear = f.solve(case("auto")).extra["proximity"]
    assert not clear["flagged"] and clear["core_radii"] > 100


def _light(theta_deg):
    """A light 2-blade hover rotor (cosine 1 x 6 panels, N = 0) on its default Landgrebe
    wake (theory 15.5a)."""
    return rotor_case(radius=1.0, chord=0.1, blades=2, pitch=math.radians(theta_deg),
                      omega=OMEGA, advance_ratio=0.0, nc=1, ns=6, harmonics=0,
                      spacing="cosine")


@pytest.mark.parametrize("theta", [-2.0, 0.5])
def test_a_spurious_thrust_root_near_zero_thrust_is_refused(theta):
    """Theory 15.5a-b: near zero thrust the inflow wake stays in the disk and the thrust root
    is spurious (before: C_T = +3.7e-6 at -2 deg pitch, 4.2 x BEMT at 0.5 deg, returned with
    a warning that advised the inflow model already on). Its feedback dC_T/dc is -521 and
    2.8: refused, naming wake.inflow."""
    with pytest.raises(FduvlmInputError, match=r"inflow = .landgrebe.: .*spurious"):
        f.solve(_light(theta))


def test_an_inflow_wake_too_short_to_mean_anything_is_refused_and_a_short_one_warned():
    """Theory 15.5a: a rotor inflow wake whose end changes the loads by as much as the loads
    themselves (truncation estimate >= 1) is refused, naming the far rows that would lengthen
    it; a flagged one (above 2%) is warned about with the same advice, and the OpenMDAO
    stage's notes say the same."""
    from fduvlm import api

    case = _light(4.0)
    why = api.inflow_refusal(case, 1e-4, length=0.15)
    assert "too light" in why and re.search(r"far_rows >= \d+, now 120", why)
    assert api.inflow_refusal(case, 1e-4, length=1.2) is None  # 3%: warned, not refused
    notes = api.inflow_stage_notes(case, 1e-4, 1e-4, 1.2, 0.2)
    assert len(notes) == 1 and "lengthen the far wake (far_rows >=" in notes[0]
    assert api.inflow_stage_notes(case, 1e-4, 1e-4, 3.0, 0.2) == []


def test_the_thrust_feedback_is_the_derivative_and_a_spurious_root_is_refused():
    """Theory 15.5b: the thrust root's feedback dC_T/dc, from the secant's last slope, equals
    the derivative of the solve's C_T in the wake's thrust (a JVP, 1e-4) and is small at a
    sound root (0.20 at 8 deg); the 0.5 deg rotor with four times the far wake, long enough
    for the length rule (truncation estimate 0.7%), has a root at 4.2 x BEMT whose feedback
    is 2.9: refused as spurious."""
    case = _light(8.0)
    sol = jax.jit(uvlm.solve_case)(case)
    c = sol.wake_thrust
    _, exact = jax.jvp(lambda x: uvlm.solve_at(case, None, x).mean["CT"], (c,),
                       (jnp.ones_like(c),))
    assert float(sol.wake_feedback) == pytest.approx(float(exact), rel=1e-4)
    assert 0.0 < float(sol.wake_feedback) < 0.5
    light = _light(0.5)
    light = light.replace(far_rows=4 * light.far_rows)
    with pytest.raises(FduvlmInputError, match=r"spurious.*2\.9\d* times as fast"):
        f.solve(light)


def test_landgrebe_corner_is_rounded_over_one_wake_step():
    """Eq. 15.2a: the descent's corner at the first blade passage, max(s, 0) rounded over
    |s| < w, keeps its value and slope continuous and is the corner outside."""
    w = 0.1
    s = jnp.asarray([-0.3, -w, -0.05, 0.0, 0.05, w, 0.3])
    r = inflow.rounded_ramp(s, w)
    assert [float(r[k]) for k in (0, 1, 5, 6)] == [0.0, 0.0, w, 0.3]
    assert abs(float(r[3]) - w / 4) < 1e-15
    slope = jax.vmap(jax.grad(lambda x: inflow.rounded_ramp(x, w)))
    for edge, want in ((-w, 0.0), (w, 1.0)):
        left, right = slope(jnp.asarray([edge - 1e-9, edge + 1e-9]))
        assert abs(float(left) - want) < 1e-7 and abs(float(right) - want) < 1e-7
    assert abs(float(slope(jnp.asarray([0.0]))[0]) - 0.5) < 1e-15


@pytest.mark.slow
def test_hover_derivatives_in_omega_at_a_row_on_the_blade_passage():
    """Eq. 15.2a: at the built rotor speed a node row of the wake sits exactly on the first
    blade passage of Landgrebe's descent (18 steps a turn, 2 blades: row 9), where the descent
    had a corner; d(CT, CP)/d Omega there was a one-sided mix of the two slopes and disagreed
    with a central difference in sign (-1.2e-5 against +6.5e-6 on the cosine 2 x 8 rotor at
    8 deg). Rounded over one wake step, reverse mode equals the central difference."""
    from fduvlm import parameters as P

    case = rotor_case(radius=1.0, chord=0.1, blades=2, pitch=math.radians(8.0), omega=OMEGA,
                      advance_ratio=0.0, nc=1, ns=4, harmonics=0, rows=18, dt=2 * DT,
                      far_rows=24)

    @jax.jit
    def out(omega):
        m = f.solve_case(P.apply(case, [P.omega()], [omega])).mean
        return jnp.stack([m["CT"], m["CP"]])

    jac = jax.jit(jax.jacrev(out))(OMEGA)
    h = 1e-4
    fd = (out(OMEGA + h) - out(OMEGA - h)) / (2 * h)
    for k in range(2):
        assert abs(float(jac[k]) - float(fd[k])) < 1e-6 * abs(float(fd[k])), (jac, fd)


@pytest.mark.slow
def test_inflow_wake_is_consistent_and_differentiable():
    """The wake's thrust equals the solved mean CT (eq. 15.5), and d CT / d pitch through the
    thrust root (implicit function theorem) equals a central difference of converged solves."""
    def case_of(pitch):
        return rotor_case(radius=1.0, chord=0.1, blades=2, pitch=pitch, omega=OMEGA,
                          advance_ratio=0.0, nc=1, ns=4, harmonics=0, rows=18, dt=2 * DT,
                          far_rows=24)

    @jax.jit
    def ct(pitch):
        sol = f.solve_case(case_of(pitch))
        return sol.mean["CT"], sol.wake_thrust

    p0, h = math.radians(8.0), 1e-4
    c, c_wake = ct(p0)
    assert abs(float(c) - float(c_wake)) < 1e-12
    g = jax.grad(lambda p: ct(p)[0])(p0)
    fd = (ct(p0 + h)[0] - ct(p0 - h)[0]) / (2 * h)
    assert abs(float(g) - float(fd)) < 1e-6 * abs(float(fd))
    # the answer is the secant's last solve, not a solve after the loop: it equals the solve
    # on the wake of its own thrust, and forward mode (the custom JVP) equals reverse mode
    sol = jax.jit(f.solve_case)(case_of(p0))
    again = jax.jit(uvlm.solve_at)(case_of(p0), None, sol.wake_thrust)
    scale = float(jnp.max(jnp.abs(again.gamma)))
    assert float(jnp.max(jnp.abs(sol.gamma - again.gamma))) < 1e-13 * scale
    assert abs(float(sol.mean["CT"] - again.mean["CT"])) < 1e-15
    fwd = jax.jit(jax.jacfwd(lambda p: ct(p)[0]))(p0)
    assert abs(float(fwd) - float(g)) < 1e-12 * abs(float(g))
    # the one-linearisation tangent (eq. 15.5) equals the derivative of the solve at the
    # custom_root thrust (two transposed solves), for every output at once
    def at_root(p):
        c = case_of(p)
        return uvlm.solve_at(c, None, inflow.wake_thrust(c))

    probe = jax.random.normal(jax.random.PRNGKey(0), sol.gamma.shape)

    def scalar(s):
        return jnp.sum(probe * s.gamma) + s.mean["CT"] + s.mean["CQ"] + s.wake_thrust

    g_new = jax.jit(jax.grad(lambda p: scalar(f.solve_case(case_of(p)))))(p0)
    g_old = jax.jit(jax.grad(lambda p: scalar(at_root(p))))(p0)
    assert abs(float(g_new) - float(g_old)) < 1e-10 * abs(float(g_old))


def test_auto_rule_picks_the_wake_model():
    """Eq. 15.7: freestream where it carries the wake a radius a revolution along the axis,
    Landgrebe in hover and slow climb, momentum edgewise, an error in slow descent."""
    def model(mu, flow="axial"):
        return rotor_case(advance_ratio=mu, flow=flow, rows=4).wake_model

    assert model(0.313) == "freestream"  # the paper's rotor: unchanged
    assert model(0.0) == model(0.05) == "landgrebe"
    assert model(0.1) == "blended"  # eq. 15.7b: 0.5 < 2 pi lambda_c < 1 fades to freestream
    assert model(0.1, "edgewise") == "momentum"
    assert model(0.02, "edgewise") == "blended"  # eq. 15.7a: 0 < mu < 0.05
    assert model(0.05, "edgewise") == "momentum"
    assert model(-0.5) == "freestream"  # fast descent: the freestream takes the wake up
    with pytest.raises(FduvlmInputError, match="Flow.velocity.*vortex-ring"):
        rotor_case(advance_ratio=-0.05, rows=4)
    slow_descent = rotor_case(advance_ratio=-0.05, rows=4, inflow="freestream")
    assert slow_descent.wake_model == "freestream"
    wing = plunging_wing_case(harmonics=1, nc=1, ns=2, rows=4)
    assert wing.wake_model == "freestream" and wing.far_rows == 0
    hover = rotor_case(advance_ratio=0.0, rows=72)
    assert hover.far_rows == inflow.default_far_rows(hover, "landgrebe") > 0
    # a concrete change of the flow chooses again
    assert hover.replace(flow=f.Flow((0.0, 0.0, -5.0))).wake_model == "freestream"


def test_inflow_models_need_a_rotor_and_the_march_refuses_them():
    with pytest.raises(FduvlmInputError, match="wake.inflow"):
        plunging_wing_case(harmonics=1, nc=1, ns=2, rows=4).replace(
            inflow="landgrebe").validate()
    hover = rotor_case(advance_ratio=0.0, nc=1, ns=2, rows=4, harmonics=0)
    with pytest.raises(FduvlmInputError, match="wake.inflow"):
        march(hover, periods=1)


def test_zero_harmonics_on_a_moving_wing_is_refused():
    """N = 0 solves one instant: a moving wing must ask for harmonics; a rotor in axial flow
    is steady in its own frame and may use N = 0."""
    case = plunging_wing_case(harmonics=1, nc=1, ns=2, rows=4).replace(harmonics=0)
    with pytest.raises(FduvlmInputError, match="Case.harmonics.*moving"):
        case.validate()
    rotor_case(advance_ratio=0.313, harmonics=0, rows=4).validate()
    with pytest.raises(FduvlmInputError, match="solver.harmonics"):
        rotor_case(advance_ratio=0.1, flow="edgewise", harmonics=0, rows=4).validate()


def _edgewise(mu, inflow="auto"):
    """Issue 16's minimal edgewise rotor (4 blades, R = 1 m, c/R = 0.1, theta 8 deg, cut-out
    0.2, Omega = 20 rad/s, 3 x 3 panels, N = 1, 72 rows)."""
    return rotor_case(radius=1.0, chord=0.1, blades=4, pitch=math.radians(8.0), omega=OMEGA,
                      advance_ratio=mu, flow="edgewise", nc=3, ns=3, harmonics=1, rows=72,
                      inflow=inflow)


@pytest.mark.slow
def test_thrust_is_smooth_where_auto_passes_from_landgrebe_to_momentum():
    """Eq. 15.7a: "auto" passed from Landgrebe's wake to the momentum wake at mu = 0.05 with
    a jump of 8% in CT (9.69e-3 -> 8.92e-3 between mu 0.045 and 0.05 on this rotor), and
    Landgrebe's hover wake drifting edgewise is erratic (CT 9.8e-3, 1.9e-3, 9.4e-3 at mu
    0.04, 0.05, 0.06). The blend over 0 < mu < 0.05 is continuous: it equals Landgrebe at
    mu = 0 and the momentum wake at 0.05, CT is monotone across the band and continuous at
    both of its ends (the old switch: 0.0499 -> 0.0501 moves CT by < 1e-3 of itself; it
    jumped 8%), and its derivative in the speed is the implicit-function one (FD to 1e-5)."""
    mus = [0.0, 0.001, 0.01, 0.025, 0.0499, 0.0501]
    ct = dict(zip(mus, (f.solve(_edgewise(mu)).mean["CT"] for mu in mus), strict=True))
    assert [_edgewise(mu).wake_model for mu in (0.0, 0.03, 0.05)] == [
        "landgrebe", "blended", "momentum"]
    band = [ct[mu] for mu in mus[:5]]
    assert all(b > a for a, b in zip(band[:-1], band[1:], strict=True)), ct  # monotone
    assert abs(ct[0.0501] - ct[0.0499]) < 1e-3 * ct[0.0499], ct
    assert abs(ct[0.001] - ct[0.0]) < 1e-2 * ct[0.0], ct
    # the blend's ends are the two models
    hover = f.solve(_edgewise(0.0, "blended")).mean["CT"]
    landgrebe = f.solve(_edgewise(0.0, "landgrebe"))  # the program "auto" compiled at mu = 0
    assert landgrebe.wall_time_s["compile"] == 0.0
    assert landgrebe.extra["wake"]["inflow"] == "landgrebe"
    assert hover == pytest.approx(landgrebe.mean["CT"], rel=1e-10)
    edge = f.solve(_edgewise(0.05, "blended")).mean["CT"]
    assert edge == pytest.approx(f.solve(_edgewise(0.05, "momentum")).mean["CT"], rel=1e-12)
    # d CT / d (advance speed) through the weight and the thrust root
    base = _edgewise(0.025)

    @jax.jit
    def ct_of(v):
        return f.solve_case(base.replace(flow=f.Flow((v, 0.0, 0.0)), wake_model="blended",
                                         far_rows=base.far_rows)).mean["CT"]

    v0, h = float(base.flow.velocity[0]), 1e-4
    g = float(jax.grad(ct_of)(v0))
    fd = (float(ct_of(v0 + h)) - float(ct_of(v0 - h))) / (2 * h)
    assert abs(g - fd) < 1e-5 * abs(fd), (g, fd)


def _climbing(x, inflow="auto"):
    """A 2-blade rotor (R = 1 m, c/R = 0.1, theta 20 deg, cosine 1 x 6 panels, N = 0) in axial
    climb at ``2 pi lambda_c = x``."""
    return rotor_case(radius=1.0, chord=0.1, blades=2, pitch=math.radians(20.0), omega=OMEGA,
                      advance_ratio=x / (2 * math.pi), nc=1, ns=6, harmonics=0,
                      spacing="cosine", inflow=inflow)


@pytest.mark.slow
def test_thrust_is_continuous_where_auto_passes_from_landgrebe_to_the_freestream_wake():
    """Eq. 15.7b: "auto" passed from Landgrebe's wake (with its far wake) to the freestream
    wake (without) at 2 pi lambda_c = 1, a jump of 2.6% in CT on this rotor (5.0376e-3 ->
    4.9104e-3 from 0.9999 to 1.0001; 2.8% on 2 x 8 panels). The inflow
    model and its far wake's circulation now fade out over 0.5 < 2 pi lambda_c < 1: CT falls
    monotonically through the band, is continuous at both ends, equals the freestream wake
    exactly where the fade has ended, and its derivative in the climb speed is the
    implicit-function one through the weight (FD to 1e-5)."""
    xs = [0.4999, 0.5001, 0.75, 0.9999, 1.0001]
    ct = {x: f.solve(_climbing(x)).mean["CT"] for x in xs}
    assert [_climbing(x).wake_model for x in (0.4999, 0.75, 1.0001)] == [
        "landgrebe", "blended", "freestream"]
    band = [ct[x] for x in xs]
    assert all(b < a for a, b in zip(band[:-1], band[1:], strict=True)), ct  # monotone
    assert abs(ct[0.5001] - ct[0.4999]) < 1e-3 * ct[0.4999], ct
    assert abs(ct[1.0001] - ct[0.9999]) < 1e-3 * ct[0.9999], ct  # was 2.8%
    # past the band the blend is the freestream wake: its far rings carry nothing
    fs = f.solve(_climbing(1.05, "freestream")).mean["CT"]
    assert f.solve(_climbing(1.05, "blended")).mean["CT"] == pytest.approx(fs, rel=1e-12)
    assert f.solve(_climbing(0.4, "blended")).mean["CT"] == pytest.approx(
        f.solve(_climbing(0.4, "landgrebe")).mean["CT"], rel=1e-12)
    base = _climbing(0.75)

    @jax.jit
    def ct_of(v):
        return f.solve_case(base.replace(flow=f.Flow((0.0, 0.0, v)), wake_model="blended",
                                         far_rows=base.far_rows)).mean["CT"]

    v0, h = float(base.flow.velocity[2]), 1e-4
    g = float(jax.grad(ct_of)(v0))
    fd = (float(ct_of(v0 + h)) - float(ct_of(v0 - h))) / (2 * h)
    assert abs(g - fd) < 1e-5 * abs(fd), (g, fd)
