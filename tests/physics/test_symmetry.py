"""Mirror symmetry (theory eq. 3.7): the y >= 0 half with its image equals the whole lattice."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import fduvlm as f
from fduvlm import parameters as P
from fduvlm.cases import plunging_wing_case, rotor_case
from fduvlm.core.geometry import MirrorHalf
from fduvlm.core.residual import wake_residual
from fduvlm.reference import march

SOLVE = jax.jit(f.solve_case)


def _right(a, nc, ns):
    """The y >= 0 half of whole-lattice ring values ``a[..., nc*ns]``."""
    return np.asarray(a).reshape(a.shape[:-1] + (nc, ns))[..., ns // 2:]


def _assert_same(whole, half, rtol=1e-12):
    for k in whole.coefficients:
        w, h = np.asarray(whole.coefficients[k]), np.asarray(half.coefficients[k])
        scale = max(np.abs(np.asarray(whole.coefficients["CL"])).max(), 1e-3)
        np.testing.assert_allclose(h, w, rtol=0, atol=rtol * scale, err_msg=k)
    # forces to rtol of the largest force, moments to rtol of that force times the lattice's
    # extent (the whole lattice's own round-off yaw moment is 2e-12 of its pitching moment)
    F = np.abs(np.asarray(whole.force)).max()
    extent = np.ptp(np.asarray(whole.bound_nodes).reshape(-1, 3), axis=0).max()
    for k, scale in (("force", F), ("moment", F * extent)):
        w, h = np.asarray(getattr(whole, k)), np.asarray(getattr(half, k))
        np.testing.assert_allclose(h, w, rtol=0, atol=rtol * scale, err_msg=k)


def test_steady_swept_twisted_wing_half_equals_whole():
    w = f.Wing(span=6.0, root_chord=1.2, tip_chord=0.6, sweep=0.35, dihedral=0.12,
               twist=-0.06, incidence=0.08, nc=3, ns=10, spacing_span="cosine")
    whole = f.Case((f.Surface(w),), f.Flow((10.0, 0.0, 0.7), 1.2))
    half = f.Case((f.Surface(w),), f.Flow((10.0, 0.0, 0.7), 1.2), symmetry="xz")
    assert isinstance(half.surfaces[0].geometry, MirrorHalf)
    assert half.surfaces[0].ns == 5
    # defaults come from the whole lattice: the same reference, core, wake
    assert half.reference == whole.reference
    assert half.core_length == pytest.approx(whole.core_length, rel=1e-15)
    assert (half.dt, half.wake_rows) == (whole.dt, whole.wake_rows)
    sw, sh = SOLVE(whole.validate()), SOLVE(half.validate())
    _assert_same(sw, sh)
    assert abs(float(sh.mean["CY"])) == 0.0  # the image cancels the side force exactly
    np.testing.assert_allclose(np.asarray(sh.gamma).reshape(1, 3, 5), _right(sw.gamma, 3, 10),
                               rtol=0, atol=1e-12 * float(np.abs(sw.gamma).max()))
    assert half.replace(symmetry="none").surfaces == whole.surfaces  # and back
    # the gradient with respect to every float leaf of the case, those that break the symmetry
    # (origin[1], flow.velocity[1]: zero for the whole's symmetric outputs) included; round-off
    # of the two differs by up to 1.3e-11 of the largest entry
    def leaves(case):
        g = jax.jit(jax.grad(lambda c: f.solve_case(c).mean["CD"], allow_int=True))(case)
        return {jax.tree_util.keystr(k).replace(".full", ""): np.asarray(x, float)
                for k, x in jax.tree_util.tree_flatten_with_path(g)[0]
                if np.issubdtype(np.asarray(x).dtype, np.floating)}

    gw, gh = leaves(whole), leaves(half)
    assert gw.keys() == gh.keys() and len(gw) >= 15
    scale = max(np.abs(v).max() for v in gw.values())
    for k in gw:
        np.testing.assert_allclose(gh[k], gw[k], rtol=0, atol=1e-10 * scale, err_msg=k)
    assert abs(gw[".surfaces[0].geometry.sweep"]) > 1e-3 * scale


def test_plunging_pitching_wing_half_equals_whole_values_and_gradients():
    w = f.Wing(span=4.0, root_chord=1.0, incidence=0.05, twist=0.02, nc=2, ns=6,
               spacing_span="cosine-halves")
    motion = f.plunge_pitch(0.1, 0.05, math.pi / 2, (0.3, 0.0, 0.0))
    whole = f.Case((f.Surface(w, motion),), f.Flow((1.0, 0.0, 0.0), 1.225), omega=1.0,
                   harmonics=2, wake_rows=24, dt=2 * math.pi / 16)
    half = whole.replace(symmetry="xz").validate()
    sw, sh = SOLVE(whole), SOLVE(half)
    _assert_same(sw, sh)
    assert np.abs(np.asarray(sh.coefficients["CD"])).max() > 1e-3  # a moving, loaded case
    np.testing.assert_allclose(np.asarray(sh.gamma).reshape(5, 2, 3), _right(sw.gamma, 2, 6),
                               rtol=0, atol=1e-12 * float(np.abs(sw.gamma).max()))
    np.testing.assert_allclose(np.asarray(sh.mean["CPin"]), np.asarray(sw.mean["CPin"]),
                               rtol=1e-12)
    # the same parameter paths reach the whole geometry's leaves through the half
    params = [P.twist(), P.span(), P.pitch_amplitude(motion=0), P.plunge_amplitude(motion=1)]
    x0 = jnp.asarray(np.concatenate([np.ravel(v) for v in P.check(half, params)]))
    np.testing.assert_array_equal(x0, np.concatenate([np.ravel(v)
                                                      for v in P.check(whole, params)]))

    def grad(case):
        def J(x):
            s = f.solve_case(P.apply(case, params, list(x)))
            return jnp.stack([s.mean["CL"], s.mean["CD"], s.mean["CPin"]])
        return np.asarray(jax.jit(jax.jacrev(J))(x0))

    gw, gh = grad(whole), grad(half)
    np.testing.assert_allclose(gh, gw, rtol=0, atol=1e-11 * np.abs(gw).max())
    assert np.abs(gw).min() > 1e-6  # every derivative is a live one


@pytest.mark.slow
def test_marching_twin_with_free_wake_half_equals_whole():
    case = plunging_wing_case(span=3.0, chord=1.0, amplitude=0.1, k=0.5, nc=2, ns=4,
                              harmonics=1, rows=12, dt=2 * math.pi / 12, alpha=0.05)
    mw = march(case, periods=1, wake="free", progress=False)
    mh = march(case.replace(symmetry="xz"), periods=1, wake="free", progress=False)
    for k in ("force", "moment"):
        w, h = getattr(mw, k), getattr(mh, k)
        np.testing.assert_allclose(h, w, rtol=0, atol=1e-12 * np.abs(w).max(), err_msg=k)
    X = mw.wake_nodes.reshape(mw.wake_nodes.shape[0], -1, 5, 3)[:, :, 2:]
    np.testing.assert_allclose(mh.wake_nodes.reshape(X.shape), X, rtol=0, atol=1e-11)
    assert np.abs(mw.wake_nodes[..., 2] - mw.wake_nodes[0, :1, 2]).max() > 1e-3  # it moved


def test_force_free_residual_of_half_equals_whole():
    case = plunging_wing_case(span=3.0, chord=1.0, amplitude=0.1, k=0.5, nc=2, ns=4,
                              harmonics=1, rows=6, dt=0.4, alpha=0.05)
    half = case.replace(symmetry="xz")
    rw = np.asarray(wake_residual(case, f.solve_case(case)))
    rh = np.asarray(wake_residual(half, f.solve_case(half)))
    want = rw.reshape(rw.shape[0], 7, 5, 3)[:, :, 2:]
    np.testing.assert_allclose(rh.reshape(want.shape), want, rtol=0,
                               atol=1e-12 * np.abs(rw).max())


def _refused(case, *words):
    with pytest.raises(f.FduvlmInputError) as e:
        case.validate()
    msg = str(e.value)
    assert "solver.symmetry" in msg and "Case.symmetry" in msg, msg
    for w in words:
        assert w in msg, msg


def test_cases_that_are_not_mirror_symmetric_are_refused():
    w = f.Wing(span=4.0, nc=2, ns=6)
    flow = f.Flow((1.0, 0.0, 0.0))
    _refused(f.Case((f.Surface(w.replace(ns=7)),), flow, symmetry="xz"), "even number", "7")
    _refused(f.Case((f.Surface(w),), f.Flow((1.0, 0.1, 0.0)), symmetry="xz"), "sideslip")
    _refused(f.Case((f.Surface(w.replace(origin=(0.0, 0.5, 0.0))),), flow, symmetry="xz"),
             "not symmetric", "1 m")
    roll = f.Pitch(amplitude=0.1, axis=(1.0, 0.0, 0.0))
    _refused(f.Case((f.Surface(w, roll),), flow, omega=1.0, harmonics=1, symmetry="xz"),
             "its motion")
    side = f.Plunge(amplitude=0.1, direction=(0.0, 1.0, 0.0))
    _refused(f.Case((f.Surface(w, side),), flow, omega=1.0, harmonics=1, symmetry="xz"),
             "its motion")
    _refused(rotor_case(nc=1, ns=4, harmonics=0).replace(symmetry="xz"), "rotor")
    with pytest.raises(f.FduvlmInputError, match="Case.symmetry.*'none', 'xz'"):
        f.Case((f.Surface(w),), flow, symmetry="y").validate()
    # a plunge along z and a pitch about y are symmetric: accepted
    motion = f.plunge_pitch(0.05, 0.1, 0.0, (0.25, 0.0, 0.0))
    ok = f.Case((f.Surface(w, motion),), flow, omega=1.0, harmonics=1, symmetry="xz")
    assert ok.validate().surfaces[0].ns == 3


def test_case_file_key(tmp_path):
    from fduvlm.cases.casefile import load_case

    text = """
name = "half"
[flow]
velocity = [1.0, 0.0, 0.0]
[surface]
kind = "wing"
span = 4.0
chord = 1.0
panels_chordwise = 2
panels_spanwise = 6
[solver]
symmetry = "xz"
"""
    p = tmp_path / "half.toml"
    p.write_text(text)
    case = load_case(p)[0]
    assert case.symmetry == "xz" and case.surfaces[0].ns == 3
    p.write_text(text.replace('"xz"', '"left"'))
    with pytest.raises(f.FduvlmInputError, match="solver.symmetry"):
        load_case(p)


@pytest.mark.slow
def test_periodic_free_wake_half_equals_whole():
    """The periodic free wake (theory sec. 14) solved as a root on the half with its image:
    the whole's Fourier coefficients (measured: 6e-15, 1.1e-14, 3e-15 of the largest)."""
    import warnings

    from fduvlm.freewake import solve_free

    case = plunging_wing_case(span=3.0, chord=1.0, amplitude=0.1, k=0.5, nc=2, ns=4,
                              harmonics=1, rows=8, dt=0.5, alpha=0.05)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # the coarse wake's proximity
        whole = solve_free(case, "whole")
        half = solve_free(case.replace(symmetry="xz"), "half")
    whole, half = (r[0] if isinstance(r, tuple) else r for r in (whole, half))
    for k in ("CL", "CD", "Cm", "CPin"):
        a, b = np.asarray(whole.fourier[k]), np.asarray(half.fourier[k])
        np.testing.assert_allclose(b, a, rtol=0, atol=1e-12 * np.abs(a).max(), err_msg=k)
    assert half.to_dict()["mesh"]["panels_spanwise"] == 2


# --- a rotor's cyclic symmetry in axial flight (theory eq. 3.10) ----------------------------


def _shapes(case):
    """The shapes of the assembled ``A`` and ``C`` (``jax.eval_shape``: traced, not run;
    run eagerly the assembly compiled each of its ~900 operations on its own, 20 s)."""
    from fduvlm.core.uvlm import assemble

    return jax.eval_shape(lambda: {k: assemble(case, thrust=jnp.asarray(4e-3))[k]
                                   for k in ("A", "C")})


def _rotor_same(full, sym, rtol=1e-12, torque_by_thrust=False):
    """Circulation, rotor coefficients, force and moment of the cyclic solve against the
    whole rotor's (the in-plane components vanish by symmetry: their round-off is measured
    against the largest force and moment). ``torque_by_thrust``: CQ and CP against the
    largest CT, the scale of the forces whose in-plane parts make the torque (CQ = Q /
    (rho A (Omega R)^2 R): the round-off of Q is that of forces of the thrust's size times
    the radius)."""
    g = np.abs(np.asarray(full.gamma)).max()
    np.testing.assert_allclose(sym.gamma, full.gamma, rtol=0, atol=rtol * g)
    ct = np.abs(np.asarray(full.coefficients["CT"])).max()
    for k in ("CT", "CQ", "CP"):
        w = np.asarray(full.coefficients[k])
        scale = ct if torque_by_thrust and k != "CT" else np.abs(w).max()
        np.testing.assert_allclose(sym.coefficients[k], w, rtol=0, atol=rtol * scale,
                                   err_msg=k)
    for k in ("force", "moment"):
        w = np.asarray(getattr(full, k))
        np.testing.assert_allclose(getattr(sym, k), w, rtol=0, atol=rtol * np.abs(w).max(),
                                   err_msg=k)


@pytest.mark.slow
def test_rotor_blade_symmetry_equals_the_whole_rotor():
    """A 3-blade hovering rotor on its Landgrebe wake (N = 0, the thrust root of eq. 15.5)
    and a 2-blade tapered, twisted rotor in climb on its freestream wake (N = 1): the first
    blade's unknowns with the others as its images give the whole rotor's circulation,
    coefficients, force and moment (1e-12, 1e-10), from 1/N_b of the collocation points."""
    from fduvlm.core import cyclic

    hover = rotor_case(radius=1.0, chord=0.1, blades=3, pitch=math.radians(8.0), omega=20.0,
                       advance_ratio=0.0, nc=1, ns=4, harmonics=0, spacing="cosine")
    climb = rotor_case(radius=1.0, chord=0.1, tip_chord=0.06, twist=-0.2, blades=2,
                       pitch=0.6, omega=20.0, advance_ratio=0.3, nc=1, ns=4, harmonics=1,
                       inflow="freestream")
    # the circulation to 1e-12; the loads to 1e-10: the torque is a small part of forces
    # of the order of the lift, so the round-off of the turned lattice (its nodes 1 ulp from
    # the builder's blades) reaches CQ at 2e-11 (the whole rotor on the images, no
    # reduction: 2.2e-11; the whole rotor's own instances spread by 5e-12), and the hover
    # thrust root is converged to 1e-12 of c (eq. 15.5)
    for case in (hover, climb):
        sym = case.replace(symmetry="blades")
        full, half = SOLVE(case), SOLVE(sym)
        assert float(full.mean["CT"]) > 1e-3
        g = np.abs(np.asarray(full.gamma)).max()
        np.testing.assert_allclose(half.gamma, full.gamma, rtol=0, atol=1e-12 * g)
        _rotor_same(full, half, 1e-10)
        nb, P = len(case.surfaces), 4 * len(case.surfaces)
        s = _shapes(cyclic.view(sym))
        assert s["A"].shape[-2:] == (P // nb, P // nb) and s["C"].shape[1] == P // nb
        assert s["C"].shape[-1] == 4  # the first blade's trailing-edge strips


@pytest.mark.slow
def test_edgewise_rotor_blade_symmetry_equals_the_whole_rotor():
    """Theory 3.10d: in edgewise flight blade b carries the first blade's circulation b M /
    N_b instances later where N_b divides the M = 2N + 1 instances: a 3-blade rotor at mu =
    0.2 on its Glauert momentum wake (N = 1: M = 3; N = 4 in the gradient test below) and a
    5-blade tapered, twisted one (N = 2) give the whole rotor's circulation (1e-12) and loads
    (1e-10; the torque's round-off, as in axial flight) from the first blade's unknowns and
    loads, with every ring of the first blade coupled across the instances."""
    from fduvlm.core import cyclic

    base = dict(radius=1.0, chord=0.1, pitch=0.2, omega=20.0, advance_ratio=0.2,
                flow="edgewise", nc=1)
    cases = [rotor_case(blades=3, harmonics=1, ns=4, rows=24, **base),
             rotor_case(blades=5, harmonics=2, ns=3, rows=20, tip_chord=0.06, twist=-0.2,
                        spacing="cosine", **base)]
    for case in cases:
        assert case.wake_model == "momentum"
        sym = case.replace(symmetry="blades")
        assert cyclic.shifted(sym)
        full, half = SOLVE(case), SOLVE(sym)
        g = np.abs(np.asarray(full.gamma)).max()
        assert np.ptp(np.asarray(full.gamma), axis=0).max() > 0.05 * g  # unsteady blades
        # the loads to 1e-10, the torque against the thrust: CQ is 3% of CT here, and the
        # whole rotor's own instances spread by 2.8e-10 of CQ (1.2e-13) where the exact CQ
        # of 3 blades at M = 3 is the same at every instance, as the cyclic solve's is
        _rotor_same(full, half, 1e-10, torque_by_thrust=True)
        np.testing.assert_allclose(half.gamma, full.gamma, rtol=0, atol=1e-12 * g)
        M = case.n_instances
        s = _shapes(cyclic.view(sym))
        p0 = case.surfaces[0].ns
        assert s["C"].shape == (M, p0, M, p0)  # every ring of the first blade coupled


@pytest.mark.slow
def test_edgewise_rotor_blade_symmetry_gradients_are_the_whole_rotors():
    """d(mean CT, mean CP, the CT 3/rev amplitude's cosine part)/d(pitch, twist, omega) of
    the shifted cyclic solve (theory 3.10d) equal the whole rotor's to 1e-10."""
    case = rotor_case(radius=1.0, chord=0.1, blades=3, pitch=0.2, omega=20.0,
                      advance_ratio=0.2, flow="edgewise", nc=1, ns=3, harmonics=4, rows=18)
    params = [P.pitch(), P.twist(), P.omega()]
    x0 = jnp.asarray([0.2, -0.1, 20.0])

    def outputs(c):
        def fn(x):
            s = f.solve_case(P.apply(c, params, [x[0], x[1], x[2]]))
            return jnp.stack([s.mean["CT"], s.mean["CP"], s.fourier["CT"][5]])
        return jax.jit(jax.jacrev(fn))(x0)

    whole, sym = outputs(case), outputs(case.replace(symmetry="blades"))
    np.testing.assert_allclose(sym, whole, rtol=0, atol=1e-10 * np.abs(whole).max())
    assert np.abs(whole[2]).max() > 1e-6  # the blade-passage harmonic has a derivative


@pytest.mark.slow
def test_rotor_blade_symmetry_gradients_are_the_whole_rotors():
    """d(mean CT, mean CP)/d(collective pitch, twist, omega) of the cyclic solve equal the
    whole rotor's to 1e-10 (a parameter every blade shares); the other blades' own inputs are
    not read (the symmetric model's derivatives go through the first blade's, eq. 3.10)."""
    case = rotor_case(radius=1.0, chord=0.1, blades=3, pitch=0.3, omega=20.0,
                      advance_ratio=0.25, nc=1, ns=4, harmonics=0, inflow="freestream")
    params = [P.pitch(), P.twist(), P.omega()]
    x0 = jnp.asarray([0.3, -0.1, 20.0])

    def outputs(c):
        def fn(x):
            m = f.solve_case(P.apply(c, params, [x[0], x[1], x[2]])).mean
            return jnp.stack([m["CT"], m["CP"]])
        return jax.jit(jax.jacrev(fn))(x0)

    full, sym = outputs(case), outputs(case.replace(symmetry="blades"))
    np.testing.assert_allclose(sym, full, rtol=1e-10, atol=1e-10 * np.abs(full).max())
    assert np.all(np.abs(full) > 1e-8)

    def ct_of_second_blade_pitch(p):
        s = case.surfaces
        blade = f.Surface(s[1].geometry.replace(pitch=p), s[1].motion, s[1].name)
        c = case.replace(surfaces=(s[0], blade) + s[2:], symmetry="blades")
        return f.solve_case(c).mean["CT"]

    assert float(jax.jit(jax.grad(ct_of_second_blade_pitch))(0.3)) == 0.0


def test_rotor_cases_without_cyclic_symmetry_are_refused():
    base = dict(radius=1.0, chord=0.1, blades=3, pitch=0.2, omega=20.0, nc=1, ns=4,
                harmonics=0)
    hover = rotor_case(advance_ratio=0.0, **base)
    edge = rotor_case(advance_ratio=0.2, flow="edgewise", **{**base, "harmonics": 2})
    _refused(edge.replace(symmetry="blades"), "N_b = 3 divides 2N + 1", "N = 4 or 7")
    _refused(rotor_case(advance_ratio=0.2, flow="edgewise", **{**base, "blades": 2,
                                                                 "harmonics": 1}).replace(
        symmetry="blades"), "never holds for an even blade count")
    _refused(edge.replace(harmonics=1, symmetry="blades", inflow="freestream", far_rows=0,
                          wake_shape=f.WakeShape.prescribed("cylindrical", ncp=4)),
             "prescribed wake only")
    _refused(plunging_wing_case(harmonics=1).replace(symmetry="blades"), "rotors")
    _refused(rotor_case(advance_ratio=0.0, **{**base, "blades": 1}).replace(
        symmetry="blades"), "two or more")
    s = hover.surfaces
    moved = f.Surface(s[1].geometry.replace(azimuth=s[1].geometry.azimuth + 0.01),
                      s[1].motion, s[1].name)
    _refused(hover.replace(surfaces=(s[0], moved, s[2]), symmetry="blades"), "blade1",
             "2 pi b / N_b")
    _refused(hover.replace(surfaces=(s[0], s[2], s[1]), symmetry="blades"), "sense of rotation")
    climb = rotor_case(advance_ratio=0.3, inflow="freestream", **base)
    for shape, words in ((f.WakeShape.prescribed("cartesian", ncp=4), ("cylindrical",)),
                         (f.WakeShape.prescribed("cylindrical", ncp=4, origin=(0.1, 0.0, 0.0)),
                          ("rotor axis", "0.1 m off"))):
        _refused(climb.replace(wake_shape=shape, symmetry="blades"), *words)
    sym = climb.replace(symmetry="blades")
    with pytest.raises(f.FduvlmInputError, match="time-marching twin"):
        march(sym, periods=1)
    from fduvlm.freewake import solve_free

    with pytest.raises(f.FduvlmInputError, match="periodic free wake"):
        solve_free(sym.replace(harmonics=1))
    with pytest.raises(f.FduvlmInputError, match="a wake given to solve_case"):
        f.solve_case(sym, wake=jnp.zeros((1, 3 * 5 * sym.wake_rows, 3)))


def test_rotor_case_file_takes_blade_symmetry(tmp_path):
    from fduvlm.cases.casefile import load_case

    p = tmp_path / "hover.toml"
    p.write_text("""
name = "hover"
[flow]
velocity = [0.0, 0.0, 0.0]
[surface]
kind = "rotor"
radius = 1.0
chord = 0.1
blades = 3
pitch_deg = 8.0
panels_chordwise = 1
panels_spanwise = 4
[motion]
kind = "rotor"
omega = 20.0
[solver]
harmonics = 0
symmetry = "blades"
""")
    case = load_case(p)[0]
    assert case.symmetry == "blades" and len(case.validate().surfaces) == 3


@pytest.mark.slow
def test_rotor_blade_symmetry_force_free_objective_is_the_whole_rotors():
    """The force-free objective (eq. 13.6) of a climbing 2-blade rotor with a cylindrical
    tensor-product wake shape (its shed-phase parts too, 13.8), from the first blade's wake
    nodes (theory 3.10), equals the whole rotor's, and so does its gradient with respect to
    the free control points (1e-10); the force-free OpenMDAO group refuses it."""
    from fduvlm.core.residual import objective, objective_terms, wake_residual

    rotor = rotor_case(radius=1.0, chord=0.12, blades=2, pitch=0.25, omega=20.0,
                       advance_ratio=0.05, nc=1, ns=4, harmonics=1, rows=18,
                       inflow="freestream")
    shape = f.WakeShape.prescribed("cylindrical", ncp=4, ncp_span=2, harmonics=1)
    x0 = shape.free_vector() + 0.01 * jnp.sin(jnp.arange(shape.n_free()))

    def J(x, c):
        cc = c.replace(wake_shape=shape.with_free_vector(x))
        return objective(cc, f.solve_case(cc), {"Dr": 0.1})

    sym = rotor.replace(symmetry="blades")
    (a, ga), (b, gb) = (jax.jit(jax.value_and_grad(lambda x, c=c: J(x, c)))(x0)
                        for c in (rotor, sym))
    np.testing.assert_allclose(float(b), float(a), rtol=1e-10)
    np.testing.assert_allclose(gb, ga, rtol=0, atol=1e-10 * float(jnp.max(jnp.abs(ga))))
    c = sym.replace(wake_shape=shape.with_free_vector(x0))
    sol = SOLVE(c)
    assert wake_residual(c, sol).shape[1] == sol.wake_nodes.shape[1] // 2
    np.testing.assert_allclose(float(jnp.sum(objective_terms(c, sol, {"Dr": 0.1}) ** 2)),
                               float(a), rtol=1e-10)
    import openmdao.api as om

    from fduvlm.openmdao import UVLMGroup

    prob = om.Problem(reports=False)
    prob.model.add_subsystem("uvlm", UVLMGroup(case=c, parameters=()))
    with pytest.raises(f.FduvlmInputError, match="force-free group"):
        prob.setup()
