"""Surfaces of one structure traced once (theory 4.9): the stacked lattice, wake and block
bookkeeping equal the per-surface loop, and a rotor's program does not grow with its blades."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import fduvlm as f
from fduvlm.cases import rotor_case
from fduvlm.core import harmonic, stacking
from fduvlm.core.bound_mesh import bound_state, surface_lattice
from fduvlm.core.lattice import GridTopology
from fduvlm.core.topology import topology
from fduvlm.core.wake import prescribed_wake, wake_ages
from fduvlm.core.wake_geometry import wake_nodes


def _rotor(blades, **kw):
    return rotor_case(radius=1.0, chord=0.1, blades=blades, pitch=math.radians(8.0),
                      omega=20.0, advance_ratio=0.1, flow="edgewise", nc=1, ns=3,
                      harmonics=1, rows=6, **kw)


def test_runs_group_surfaces_that_differ_only_in_values_and_names():
    r = _rotor(3)
    assert [s.name for s in r.surfaces] == sorted({s.name for s in r.surfaces})  # 3 names
    assert stacking.runs(r.surfaces) == [(0, 3)]
    wing = f.Surface(f.Wing(span=4.0, root_chord=1.0, nc=1, ns=3), name="w")
    other = f.Surface(f.Wing(span=4.0, root_chord=1.0, nc=1, ns=4), name="w2")
    assert stacking.runs((wing, *r.surfaces, other, other)) == [(0, 1), (1, 4), (4, 6)]
    st = stacking.stacked(r.surfaces)
    assert np.shape(st.geometry.azimuth) == (3,)
    np.testing.assert_allclose(np.asarray(st.geometry.azimuth),
                               [s.geometry.azimuth for s in r.surfaces])


def test_stacked_lattice_and_wake_equal_the_per_surface_loop():
    case = _rotor(3).replace(inflow="freestream")
    times = harmonic.instance_times(case.harmonics, case.omega)
    stacked_fn = jax.jit(bound_state)
    loop_fn = jax.jit(lambda c, t: [surface_lattice(s, t, c.omega) for s in c.surfaces])
    for t in times:
        got = stacked_fn(case, t)
        loop = loop_fn(case, t)
        for k, v in got.items():
            want = jnp.concatenate([d[k] for d in loop])
            assert v.shape == want.shape
            np.testing.assert_allclose(np.asarray(v), np.asarray(want), rtol=0, atol=1e-14)
    ages = wake_ages(case)
    want = jnp.concatenate([prescribed_wake(s, times, case.dt, ages, case.omega,
                                            case.flow.velocity).reshape(times.size, -1, 3)
                            for s in case.surfaces], axis=1)
    np.testing.assert_allclose(np.asarray(wake_nodes(case, times)), np.asarray(want),
                               rtol=0, atol=1e-14)
    # concat_map along an inner axis, with runs of one and several surfaces mixed
    wing = f.Surface(f.Wing(span=4.0, root_chord=1.0, nc=1, ns=3), name="w")
    surfaces = (wing, *case.surfaces, wing)

    def fn(s):
        return {"x": s.nodes_at(0.3, case.omega)[None]}  # [1, nc+1, ns+1, 3]: joined on axis 1

    got = stacking.concat_map(fn, surfaces, axis=1)["x"]
    want = jnp.concatenate([fn(s)["x"] for s in surfaces], axis=1)
    np.testing.assert_allclose(np.asarray(got), np.asarray(want), rtol=0, atol=1e-14)
    # each: the per-surface outputs, unstacked
    got = stacking.each(fn, surfaces)
    assert len(got) == len(surfaces)
    for g, s in zip(got, surfaces, strict=True):
        np.testing.assert_allclose(np.asarray(g["x"]), np.asarray(fn(s)["x"]), rtol=0,
                                   atol=1e-14)


def _index_forms(top: GridTopology, gamma, w):
    """Segment strengths and ring sums by the index arrays (eq. 3.3-3.4)."""
    S = top.seg_a.size
    strengths = np.zeros(gamma.shape[:-1] + (S,))
    for c in range(4):
        np.add.at(strengths, (..., top.ring_seg[:, c]), top.ring_sign[:, c] * gamma)
    rings = np.einsum("rc,...rc->...r", top.ring_sign, w[..., top.ring_seg])
    return strengths, rings


def test_block_runs_equal_the_index_gathers():
    rng = np.random.default_rng(0)
    # three equal blades, then a wing of another size, then two more equal grids
    shapes = ((2, 3), (2, 3), (2, 3), (1, 4), (2, 2), (2, 2))
    top = topology(shapes, 5)
    assert top.bound.block_runs() == ((0, 3, 2, 3), (51, 1, 1, 4), (64, 2, 2, 2))
    for grid in (top.bound, top.wake):  # the wake's rings are row-interleaved
        R = grid.ring_seg.shape[0]
        gamma = rng.normal(size=(2, R))
        w = rng.normal(size=(2, grid.seg_a.size))
        strengths, rings = _index_forms(grid, gamma, w)
        np.testing.assert_allclose(np.asarray(grid.segment_strengths(jnp.asarray(gamma))),
                                   strengths, rtol=0, atol=1e-14)
        np.testing.assert_allclose(np.asarray(grid.rings_from_segments(jnp.asarray(w))),
                                   rings, rtol=0, atol=1e-14)


def test_a_rotors_program_does_not_grow_with_its_blades():
    def equations(blades):
        case = _rotor(blades)
        times = harmonic.instance_times(case.harmonics, case.omega)

        def lattice_and_wake(c):
            return bound_state(c, times[0]), wake_nodes(c, times, jnp.asarray(0.01))

        return len(jax.make_jaxpr(lattice_and_wake)(case).jaxpr.eqns)

    two, six = equations(2), equations(6)
    # per blade only the stacking of its leaves (a few per leaf); a loop over the blades
    # would repeat the whole lattice and wake (several hundred equations a blade)
    assert six - two < 0.1 * two, (two, six)


def _singletons(surfaces):
    return [(i, i + 1) for i in range(len(surfaces))]


@pytest.mark.slow
def test_stacked_solves_equal_the_per_surface_solves(monkeypatch):
    """End to end: with every run cut to one surface (the per-surface program of 7d0f368), a
    rotor on its inflow wake, the gradient of a rotor's thrust, a biplane of two user meshes
    in plunge and the periodic free wake's residual and preconditioner give the stacked
    program's answers to round-off."""
    from fduvlm.core import freewake as fw
    from fduvlm.core.uvlm import solve_case

    rotor = _rotor(3)
    light = _rotor(2).replace(inflow="freestream")  # the gradient without the thrust root
    mesh = f.Wing(span=4.0, root_chord=1.0, nc=2, ns=4).nodes()
    pl = f.Plunge(0.2, (0.0, 0.0, 1.0))
    biplane = f.Case(
        (f.Surface(f.MeshGeometry.from_array(mesh), pl, name="lower"),
         f.Surface(f.MeshGeometry.from_array(np.asarray(mesh) + [0.3, 0.0, 1.0]), pl,
                   name="upper")),
        f.Flow((2.0, 0.0, 0.0), 1.2), omega=1.5, harmonics=1)
    free = fw.free_case(_rotor(2).replace(harmonics=0, flow=f.Flow((0.0, 0.0, -2.0), 1.225)))
    assert stacking.runs(biplane.surfaces) == [(0, 2)]

    def answers():
        out = {}
        for name, c in (("rotor", rotor), ("biplane", biplane)):
            s = jax.jit(lambda c: solve_case(c))(c)
            out[name] = (s.gamma, s.mean["CT"] if name == "rotor" else s.mean["CL"])
        g = jax.jit(jax.grad(lambda c: solve_case(c).mean["CT"]))(light)
        out["grad"] = jnp.concatenate([jnp.ravel(x) for x in jax.tree_util.tree_leaves(g)])
        Y = fw.prescribed_start(free)
        R = jax.jit(lambda c, y: fw.residual(c, y))(free, Y)
        out["free"] = (R, jax.jit(lambda c, r: fw.precondition(c)[0](r))(free, R))
        return jax.tree_util.tree_map(np.asarray, out)

    stacked = answers()
    monkeypatch.setattr(stacking, "runs", _singletons)
    monkeypatch.setattr(fw, "runs", _singletons)
    loop = answers()
    for k, v in stacked.items():
        for a, b in zip(jax.tree_util.tree_leaves(v), jax.tree_util.tree_leaves(loop[k]),
                        strict=True):
            np.testing.assert_allclose(a, b, rtol=0, atol=1e-11 * np.abs(b).max(), err_msg=k)
