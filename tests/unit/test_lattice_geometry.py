import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import fduvlm as f
from fduvlm.core.geometry import collocation_fractions, rotor_frame, stations
from fduvlm.core.lattice import (
    GridTopology,
    collocation_points,
    panel_normals_areas,
    ring_nodes,
)


def test_wing_nodes_area_and_normals():
    w = f.Wing(span=6.0, root_chord=1.5, tip_chord=0.5, sweep=0.3, dihedral=0.1, nc=3, ns=8)
    X = w.nodes()
    assert X.shape == (4, 9, 3)
    n, a = panel_normals_areas(X)
    # planform area of the projected panels equals the trapezoid area / cos(dihedral)
    np.testing.assert_allclose(float(a.sum()), float(w.area) / math.cos(0.1), rtol=1e-12)
    assert np.all(np.asarray(n[..., 2]) > 0.9)  # lifting side is up
    # LE sweep: tip LE at |y| tan(sweep)
    np.testing.assert_allclose(X[0, -1, 0], 3.0 * math.tan(0.3), rtol=1e-12)


def test_elliptic_planform_area():
    w = f.Wing(span=10.0, root_chord=1.0, nc=4, ns=80, planform="elliptic",
               spacing_span="cosine")
    _, a = panel_normals_areas(w.nodes())
    np.testing.assert_allclose(float(a.sum()), math.pi / 4 * 10.0, rtol=2e-3)


def test_ring_lattice_quarter_chord_shift_and_collocation():
    w = f.Wing(span=2.0, root_chord=1.0, nc=4, ns=2)
    X = w.nodes()
    R = ring_nodes(X)
    np.testing.assert_allclose(R[:, 0, 0], [0.0625, 0.3125, 0.5625, 0.8125, 1.0625])
    C = collocation_points(X)
    np.testing.assert_allclose(C[:, 0, 0], [0.1875, 0.4375, 0.6875, 0.9375])


def test_collocation_sits_at_the_spacing_parameters_midpoint():
    """Eq. 4.7a: uniform spacing -> mid-span; cosine -> the node map at s_{j+1/2}."""
    np.testing.assert_allclose(collocation_fractions(7, "uniform", True), 0.5, rtol=0, atol=1e-15)
    for n, spacing, sym in ((12, "cosine", True), (9, "cosine", False), (12, "cosine-halves", True),
                            (7, "cosine-halves", True)):
        e = stations(n, spacing, sym)
        t = collocation_fractions(n, spacing, sym)
        y = e[:-1] + t * (e[1:] - e[:-1])
        s = (np.arange(n) + 0.5) / n
        if spacing == "cosine":
            expect = -np.cos(np.pi * s) if sym else 0.5 * (1 - np.cos(np.pi * s))
        else:
            u = 2 * s - 1
            expect = np.sign(u) * 0.5 * (1 - np.cos(np.pi * np.abs(u)))
        np.testing.assert_allclose(y, expect, rtol=0, atol=1e-14)
        assert np.all((t > 0) & (t < 1))
        if sym:  # mirror-symmetric lattice, mirror-symmetric points
            np.testing.assert_allclose(t, 1 - t[::-1], rtol=0, atol=1e-14)
    # cosine-halves: nodes clustered at the root too, 0 is a node for an even count
    e = stations(8, "cosine-halves", True)
    assert abs(e[4]) < 1e-15 and e[5] - e[4] < e[6] - e[5]
    # the points of a Wing's lattice are where the fractions say
    w = f.Wing(span=6.0, nc=2, ns=10, spacing_span="cosine")
    X = np.asarray(w.nodes())
    col = np.asarray(collocation_points(w.nodes(), w.span_fractions()))
    q = X[:-1] + 0.75 * (X[1:] - X[:-1])
    t = w.span_fractions()
    np.testing.assert_allclose(col, q[:, :-1] + t[None, :, None] * (q[:, 1:] - q[:, :-1]))
    assert f.MeshGeometry.from_array(X).span_fractions().tolist() == [0.5] * 10


def test_twist_chord_and_dihedral_distributions_at_stations():
    """Eq. 4.2a-b: distributions through stations reproduce the scalar forms they generalise
    exactly, pass through their values, and are a natural cubic spline between."""
    b = dict(span=6.0, root_chord=1.2, nc=2, ns=8)

    def nodes(**kw):
        return np.asarray(f.Wing(**b, **kw).validate().nodes())

    base = nodes()
    np.testing.assert_array_equal(nodes(twist_dist=(0.0, 0.0)), base)
    np.testing.assert_allclose(nodes(twist_dist=(0.0, -0.1)), nodes(twist=-0.1), atol=1e-15)
    np.testing.assert_allclose(nodes(chord_dist=(1.0, 0.5)), nodes(tip_chord=0.6), atol=1e-15)
    np.testing.assert_allclose(nodes(dihedral_dist=(0.1, 0.1)), nodes(dihedral=0.1), atol=1e-15)
    assert float(f.Wing(**b, chord_dist=[1.0, 0.5]).area) == pytest.approx(0.9 * 6.0, rel=1e-14)
    w = f.Wing(**b, twist_dist=np.array([0.0, -0.1]), dist_stations=np.array([0.0, 1.0]))
    assert isinstance(w.twist_dist, tuple) and w.dist_stations == (0.0, 1.0)
    np.testing.assert_allclose(np.asarray(jax.jit(lambda w: w.nodes())(w)), nodes(twist=-0.1),
                               atol=1e-15)
    # three stations: through the values at the nodes |eta| = 0, 0.5, 1, a cubic between
    tw = (0.0, 0.05, -0.1)
    X = nodes(twist_dist=tw, dist_stations=(0.0, 0.5, 1.0))
    theta = -np.arctan2(X[-1, :, 2] - X[0, :, 2], X[-1, :, 0] - X[0, :, 0])
    np.testing.assert_allclose(theta[[4, 6, 8]], tw, atol=1e-14)
    np.testing.assert_allclose(theta, theta[::-1], atol=1e-15)  # both halves
    from scipy.interpolate import CubicSpline

    np.testing.assert_allclose(theta[5], CubicSpline([0, 0.5, 1], tw, bc_type="natural")(0.25),
                               atol=1e-14)
    # chord factors scale the chord at the stations; the area integrates the spline
    w = f.Wing(**b, chord_dist=(1.0, 0.8, 0.5))
    X = np.asarray(w.nodes())
    np.testing.assert_allclose(np.linalg.norm(X[-1] - X[0], axis=-1)[[4, 6, 8]],
                               [1.2, 0.96, 0.6], atol=1e-14)
    from scipy.integrate import quad

    cs = CubicSpline([0, 0.5, 1], [1.0, 0.8, 0.5], bc_type="natural")
    assert float(w.area) == pytest.approx(6.0 * quad(lambda a: 1.2 * cs(a), 0, 1)[0], rel=1e-12)
    # dihedral: the height integrates tan(dihedral) outward from the root
    X = nodes(dihedral_dist=(0.0, 0.2))
    z = X[0, :, 2]
    assert z[4] == 0.0 and np.all(np.diff(z[4:]) > 0) and np.all(np.diff(np.diff(z[4:])) > 0)
    np.testing.assert_allclose(z, z[::-1], atol=1e-15)


def test_topology_rings_are_closed_loops_and_uniform_sheet_cancels():
    top = GridTopology.grid(3, 4)
    rng = np.random.default_rng(0)
    nodes = rng.normal(size=(4 * 5, 3))
    seg = nodes[top.seg_b] - nodes[top.seg_a]
    loop = np.einsum("rk,rkx->rx", top.ring_sign, seg[top.ring_seg])
    np.testing.assert_allclose(loop, 0.0, atol=1e-12)
    g = top.segment_strengths(jnp.ones(12))
    g = np.asarray(g)
    # a uniform sheet leaves only its boundary: interior segments carry zero
    n_span = 4 * 4
    span = g[:n_span].reshape(4, 4)
    chord = g[n_span:].reshape(3, 5)
    np.testing.assert_allclose(span[1:-1], 0.0)
    np.testing.assert_allclose(chord[:, 1:-1], 0.0)
    np.testing.assert_allclose(span[0], 1.0)
    np.testing.assert_allclose(span[-1], -1.0)


def test_sliced_ring_assembly_equals_signed_gather():
    from fduvlm.core.biot_savart import gather_rings
    from fduvlm.core.topology import topology

    rng = np.random.default_rng(3)
    for shapes, nw in ((((2, 3), (3, 5)), 4), (((1, 2),), 1)):
        top = topology(shapes, nw)
        for t in (top.bound, top.wake):
            w = jnp.asarray(rng.normal(size=(5, t.seg_a.size)))
            np.testing.assert_allclose(t.rings_from_segments(w),
                                       gather_rings(t.ring_seg, t.ring_sign)(w), atol=1e-14)
            g = jnp.asarray(rng.normal(size=(2, t.ring_seg.shape[0])))
            ref = np.zeros((2, t.seg_a.size))
            for r in range(t.ring_seg.shape[0]):
                for k in range(4):
                    ref[:, t.ring_seg[r, k]] += t.ring_sign[r, k] * np.asarray(g[:, r])
            np.testing.assert_allclose(t.segment_strengths(g), ref, atol=1e-14)


def test_sliced_segment_ends_equal_the_index_gather():
    """topology.segments takes the ends of a grid lattice's segments by slices of its node
    grids; they are the index arrays' ends exactly, values and derivatives, for several
    grids of different sizes (bound and wake); a topology whose nodes are not its grids in
    order (an extra node) falls back to the gather."""
    from fduvlm.core import topology as T

    rng = np.random.default_rng(5)
    for shapes, nw in ((((2, 3), (3, 5)), 4), (((1, 2),), 1)):
        top = T.topology(shapes, nw)
        for t in (top.bound, top.wake):
            n = int(max(t.seg_a.max(), t.seg_b.max())) + 1
            assert T._grid_blocks(t, n) is not None and T._grid_blocks(t, n + 1) is None
            x = jnp.asarray(rng.normal(size=(3, n, 3)))
            a, b = T.segments(x, t)
            np.testing.assert_array_equal(a, x[:, t.seg_a])
            np.testing.assert_array_equal(b, x[:, t.seg_b])
            ct = jnp.asarray(rng.normal(size=a.shape))
            grad = jax.grad(lambda y, t=t, ct=ct: jnp.sum(ct * (T.segments(y, t)[0]
                                                               - T.segments(y, t)[1])))(x)
            ref = jax.grad(lambda y, t=t, ct=ct: jnp.sum(ct * (y[:, t.seg_a]
                                                               - y[:, t.seg_b])))(x)
            np.testing.assert_allclose(grad, ref, rtol=0, atol=1e-14)
            xe = jnp.concatenate([x, x[:, :1]], 1)  # one node more: gathered by index
            np.testing.assert_array_equal(T.segments(xe, t)[0], x[:, t.seg_a])


def test_rotor_blade_geometry_and_frame():
    for axis in ([0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.3, -0.5, 0.8]):
        e1, e2, e3 = rotor_frame(jnp.asarray(axis))
        E = np.stack([e1, e2, e3])
        np.testing.assert_allclose(E @ E.T, np.eye(3), atol=1e-14)
        np.testing.assert_allclose(np.cross(e1, e2), e3, atol=1e-14)
    b = f.RotorBlade(radius=2.0, chord=0.2, pitch=0.3, root_cutout=0.25, nc=4, ns=4)
    X = np.asarray(b.nodes())
    r = np.linalg.norm(X[..., :2], axis=-1)
    np.testing.assert_allclose(r[1, [0, -1]], [0.5, 2.0], rtol=1e-12)  # quarter chord on e_r
    # leading edge ahead (+y at azimuth 0) and raised for positive pitch
    assert X[0, 0, 1] > 0 and X[0, 0, 2] > 0 and X[-1, 0, 2] < 0
    n, _ = panel_normals_areas(b.nodes())
    assert np.all(np.asarray(n[..., 2]) > 0.5)


@pytest.mark.parametrize("motion", [
    f.Plunge(0.2, (0.0, 0.3, 1.0), 0.4),
    f.Pitch(0.1, (0.25, 0.0, 0.0), (0.0, 1.0, 0.0), 0.2, 0.05),
    f.Rotation((0.0, 0.0, 0.0), (0.0, 0.0, 1.0)),
    f.plunge_pitch(0.1, 0.05, 1.2, (0.3, 0.0, 0.0)),
])
def test_motion_velocities_by_autodiff_match_finite_differences(motion):
    from fduvlm.core.kinematics import positions_and_velocities

    X0 = f.Wing(span=2.0, nc=2, ns=3).nodes()
    omega = 1.3

    def fn(t):
        return motion.apply(X0, t, omega)

    _, v = positions_and_velocities(fn, 0.7)
    h = 1e-6
    fd = (fn(0.7 + h) - fn(0.7 - h)) / (2 * h)
    np.testing.assert_allclose(v, fd, atol=1e-8)
    # periodic
    np.testing.assert_allclose(fn(0.7 + 2 * math.pi / omega), fn(0.7), atol=1e-12)


def test_sampled_motion_interpolates_trigonometrically():
    N, omega = 2, 1.1
    X0 = f.Wing(span=2.0, nc=2, ns=3).nodes()
    pl = f.Plunge(0.3)
    t = np.arange(2 * N + 1) * 2 * math.pi / omega / (2 * N + 1)
    samples = jnp.stack([pl.apply(X0, ti, omega) for ti in t])
    s = f.Sampled(samples, N)
    for tq in (0.1, -2.0, 5.3):
        np.testing.assert_allclose(s.apply(X0, tq, omega), pl.apply(X0, tq, omega), atol=1e-12)
    jax.jit(lambda tt: s.apply(X0, tt, omega))(0.3)


@pytest.mark.parametrize("search", ["cell list", "all pairs"])
def test_nearest_segment_equals_brute_force(search, monkeypatch):
    """The cell-list search (theory 3.2a) returns the brute-force minimum: at scales from
    1e-4 to 1e4, with zero-length segments (points: the overlap check's use), with the points
    far from every segment (the cell side grows until a pair is found), with one segment far
    longer than the rest (cut into pieces) and with pairs evaluated a few at a time. So does
    its path for few pairs (every pair at once)."""
    from fduvlm.core import lattice
    from fduvlm.core.lattice import nearest_segment

    monkeypatch.setattr(lattice, "BRUTE_PAIRS", 0 if search == "cell list" else 10**9)
    rng = np.random.default_rng(3)
    for n in range(60):
        scale = 10.0 ** rng.uniform(-4, 4)
        p = rng.normal(size=(int(rng.integers(1, 60)), 3)) * scale
        a = rng.normal(size=(int(rng.integers(1, 80)), 3)) * scale
        b = a + rng.normal(scale=rng.uniform(0.05, 2.0), size=a.shape) * scale
        if n % 3 == 1:
            b[: len(b) // 2] = a[: len(b) // 2]  # some zero-length segments
        if n % 5 == 2:
            b = a.copy()  # points only
        if n % 7 == 3:
            p = p + 100.0 * scale  # far from every segment
        if n % 4 == 0:
            b[0] = a[0] + 50.0 * scale * rng.normal(size=3)  # one long segment: cut in pieces
        ab = b - a
        t = np.clip(np.einsum("esk,sk->es", p[:, None] - a[None], ab)
                    / np.maximum(np.sum(ab * ab, -1), 1e-300), 0, 1)
        d = np.linalg.norm(p[:, None] - (a[None] + t[..., None] * ab[None]), axis=-1)
        got, e, s = nearest_segment(p, a, b, chunk=int(rng.integers(1, 500)))
        assert got == pytest.approx(d.min(), rel=1e-12, abs=1e-15)
        assert d[e, s] == pytest.approx(got, rel=1e-12, abs=1e-15)
    with pytest.raises(ValueError, match="at least one point"):
        nearest_segment(np.zeros((0, 3)), a, b)
    p[0, 1] = np.nan  # no endless search for a pair: no distance
    assert np.isnan(nearest_segment(p, a, b)[0])


def _brute_distances(p, a, b):
    ab = b - a
    t = np.clip(np.einsum("...esk,...sk->...es", p[..., :, None, :] - a[..., None, :, :], ab)
                / np.maximum(np.sum(ab * ab, -1), 1e-300)[..., None, :], 0, 1)
    return np.linalg.norm(p[..., :, None, :] - (a[..., None, :, :] + t[..., None]
                                                * ab[..., None, :, :]), axis=-1)


@pytest.mark.parametrize("pairs", ["all pairs", "bounded", "cell list"])
def test_nearest_segment_grouped_equals_brute_force(pairs, monkeypatch):
    """The proximity check's grouped search (theory 3.2a: segments of each instance
    against that instance's points only, each segment against its own point set, boxes
    bounding the pairs) returns the brute-force minimum over the allowed pairs: with point
    sets that leave some points out, unused segments (some non-finite: ignored), groups with
    no point, points far from every segment, scales 1e-4 to 1e4; on each of its paths (few
    pairs: every one; the box bound; the cell list on many candidates)."""
    from fduvlm.core import lattice
    from fduvlm.core.lattice import nearest_segment_grouped

    if pairs != "all pairs":  # the bound, not every pair, from the first pair on
        monkeypatch.setattr(lattice, "FEW_PAIRS", 0)
    if pairs == "cell list":
        monkeypatch.setattr(lattice, "GROUPED_PAIRS", 0)
    rng = np.random.default_rng(11)
    for n in range(60):
        M, E, S, K = (int(rng.integers(1, 5)), int(rng.integers(1, 30)),
                      int(rng.integers(1, 60)), int(rng.integers(1, 4)))
        scale = 10.0 ** rng.uniform(-4, 4)
        p = rng.normal(size=(M, E, 3)) * scale
        a = rng.normal(size=(M, S, 3)) * scale
        b = a + rng.normal(scale=rng.uniform(0.05, 2.0), size=a.shape) * scale
        if n % 3 == 1:
            b[:, : S // 2] = a[:, : S // 2]  # some zero-length segments
        if n % 7 == 3:
            p = p + 100.0 * scale  # far from every segment
        sets = rng.random((K, M, E)) < 0.7
        if n % 5 == 2:
            sets[:, 0] = False  # a group with no point
        which = rng.integers(-1, K, (M, S))
        a[which < 0] = np.where(rng.random((int((which < 0).sum()), 1)) < 0.3, np.nan,
                                a[which < 0])  # an unused segment's coordinates: not read
        d = _brute_distances(p, a, b)  # [M, E, S]
        ok = (which[:, None, :] >= 0) & np.take_along_axis(
            sets.transpose(1, 2, 0), np.maximum(which, 0)[:, None, :], axis=2)
        d = np.where(ok, d, np.inf)
        got = nearest_segment_grouped(p, sets, a, b, which)
        if not ok.any():
            assert got is None
            continue
        dist, g, e, s = got
        assert dist == pytest.approx(d.min(), rel=1e-12, abs=1e-15), n
        assert ok[g, e, s] and d[g, e, s] == pytest.approx(dist, rel=1e-12, abs=1e-15)
    # one point set as a mask: every used segment against every used point
    got = nearest_segment_grouped(p, sets[0], a, b, which >= 0)
    d = np.where((which[:, None, :] >= 0) & sets[0][:, :, None], _brute_distances(p, a, b),
                 np.inf)
    if got is not None:
        assert got[0] == pytest.approx(d.min(), rel=1e-12, abs=1e-15)
    p[0, 0, 1] = np.nan  # a used point that is not finite: no distance
    assert np.isnan(nearest_segment_grouped(p, np.ones((1, M, E), bool), a, b,
                                            np.zeros((M, S), int))[0])


def test_segments_touching_nodes_equals_brute_force():
    """The proximity check's "which segments end on these nodes" (api._touching, theory
    3.2a) searches only the ends inside the nodes' box: it equals the all-pairs test, with
    ends exactly on nodes, just inside and just outside the tolerance, on the box's faces,
    and with no end near any node."""
    from fduvlm.api import _touching

    def brute(a, b, nodes, tol):
        def on(x):
            d = x[:, :, None, :] - nodes[:, None]
            return (np.einsum("mskc,mskc->msk", d, d) < (tol * tol)[:, None, None]).any(2)

        return on(a) | on(b)

    rng = np.random.default_rng(5)
    hits = misses = 0
    for n in range(100):
        M, S, K = int(rng.integers(1, 4)), int(rng.integers(1, 60)), int(rng.integers(1, 9))
        nodes = rng.normal(size=(M, K, 3)) * 10.0 ** rng.uniform(-3, 3)
        tol = 1e-3 * np.ptp(nodes.reshape(M, -1), axis=1) + 1e-9
        a = rng.normal(size=(M, S, 3)) * np.abs(nodes).max()
        b = a + rng.normal(size=(M, S, 3))
        pick = np.take_along_axis(nodes, rng.integers(0, K, (M, S))[..., None], 1)
        near = rng.random((M, S)) < 0.5
        step = rng.normal(size=(M, S, 3))
        step *= (tol[:, None, None] * rng.choice([0.0, 0.999, 1.001], (M, S, 1))
                 / np.linalg.norm(step, axis=-1, keepdims=True))
        (a if n % 2 else b)[near] = (pick + step)[near]
        got = _touching(a, b, nodes, tol)
        assert np.array_equal(got, brute(a, b, nodes, tol)), n
        hits, misses = hits + int(got.sum()), misses + int((near & ~got).sum())
    assert hits > 500 and misses > 300  # both sides of the tolerance are exercised
def test_a_user_geometry_subclasses_the_base_and_others_are_refused():
    # a geometry of the user's own, written against fduvlm.Geometry (a frozen dataclass
    # registered as a pytree: its floats are differentiable leaves), solves as the same
    # nodes given as a MeshGeometry, and its float fields have derivatives
    from dataclasses import dataclass

    from fduvlm.core.geometry import pytree

    @pytree(meta=("nc", "ns", "name"))
    @dataclass(frozen=True)
    class Plate(f.Geometry):
        span: float = 4.0
        chord: float = 1.0
        nc: int = 1
        ns: int = 2
        name: str = "plate"

        def nodes(self):
            x = jnp.linspace(0.0, 1.0, self.nc + 1)[:, None] * self.chord
            y = jnp.linspace(-0.5, 0.5, self.ns + 1)[None, :] * self.span
            x, y = jnp.broadcast_arrays(x, y)
            return jnp.stack([x, y, jnp.zeros_like(x)], axis=-1)

    def case_of(g):
        return f.Case((f.Surface(g, f.Steady(), "plate"),), f.Flow((10.0, 0.0, 1.0)))

    plate = Plate()
    assert plate.span_fractions().tolist() == [0.5, 0.5]  # the base's mid-span default
    a = f.solve(case_of(plate))
    b = f.solve(case_of(f.MeshGeometry.from_array(np.asarray(plate.nodes()))))
    assert a.mean["CL"] == pytest.approx(b.mean["CL"], rel=1e-13)
    assert a.mean["CL"] > 0.05
    base = case_of(plate)  # defaults (reference, dt, rows) chosen once, then kept

    @jax.jit  # compiled: op by op the solve and its gradient took a minute
    def cl(s):
        return f.solve_case(base.replace(surfaces=(
            f.Surface(plate.replace(span=s), f.Steady(), "plate"),))).mean["CL"]

    g = jax.grad(cl)(4.0)
    h = 1e-5
    fd = (float(cl(4.0 + h)) - float(cl(4.0 - h))) / (2 * h)
    assert abs(float(g)) > 1e-3
    assert float(g) == pytest.approx(fd, rel=1e-6)

    class Duck:  # has nodes and validate, but is not a Geometry
        nc, ns, name = 1, 2, "duck"
        nodes, validate = plate.nodes, lambda self: self

    with pytest.raises(f.FduvlmInputError, match=r"^invalid Surface\.geometry = .*Duck"):
        case_of(Duck())


def test_static_floats_are_exactly_the_documented_ones():
    # every float field of the public types is a differentiable pytree leaf, except the
    # numerical settings the README names; a new static float fails here until documented
    import dataclasses
    import pathlib

    from fduvlm.cases import plunging_wing_case
    from fduvlm.core import kinematics as k

    case = plunging_wing_case(nc=1, ns=2, harmonics=1, rows=4).replace(
        core_radius=1e-3, wake_core=1e-3)
    samples = [case, case.surfaces[0], case.flow, case.reference, f.RotorReference(),
               f.Wing(twist_dist=(0.0, 0.1), dist_stations=(0.0, 1.0)), f.RotorBlade(),
               f.MeshGeometry.from_array(np.zeros((2, 2, 3)) + np.arange(2)[:, None, None]),
               k.Steady(), k.Plunge(), k.Pitch(), k.Rotation(),
               f.WakeShape.prescribed("cartesian", ncp=4)]

    def floaty(v):
        return isinstance(v, float) or (isinstance(v, tuple) and len(v) > 0 and all(
            isinstance(x, float) for x in v))

    static = {f"{type(o).__name__}.{fl.name}" for o in samples for fl in dataclasses.fields(o)
              if floaty(getattr(o, fl.name)) and fl.name in type(o)._static_fields}
    documented = {"Case.core", "Case.core_radius", "Case.wake_core", "Wing.dist_stations",
                  "WakeShape.cluster"}
    assert static == documented
    readme = (pathlib.Path(__file__).parents[2] / "README.md").read_text(encoding="utf-8")
    for name in documented:
        assert f"`{name}`" in readme, name
    # and the rest are leaves: d(mean CD)/d(Case.omega) exists on a plunging wing
    g = jax.jit(jax.grad(lambda c: f.solve_case(c).mean["CD"], allow_int=True))(
        plunging_wing_case(nc=1, ns=2, harmonics=1, rows=4))
    assert np.isfinite(float(g.omega)) and float(g.omega) != 0.0


def test_nodes_at_rest_is_the_geometrys_own_nodes_in_one_program():
    """The t = 0 nodes the defaults and checks take (one compiled program per geometry
    structure, numpy out) equal ``nodes()`` evaluated op by op, for a twisted, swept,
    dihedral wing with distributions, a rotor blade and a user mesh; a traced geometry gets
    its own tracer back; the motion at several times equals ``apply`` at each."""
    from fduvlm.core.geometry import MeshGeometry, RotorBlade, Wing, nodes_at_rest
    from fduvlm.core.kinematics import Plunge, positions_at

    wing = Wing(span=6.0, root_chord=1.2, tip_chord=0.5, sweep=0.3, dihedral=0.1, twist=-0.05,
                incidence=0.07, origin=(0.1, 0.0, 0.2), nc=3, ns=8, spacing_span="cosine",
                twist_dist=(0.0, -0.02, -0.06), chord_dist=(1.0, 0.9, 0.8))
    blade = RotorBlade(nc=2, ns=5)
    mesh = MeshGeometry.from_array(np.asarray(wing.nodes()) + 0.5)
    for g in (wing, blade, mesh):
        X = nodes_at_rest(g)
        assert isinstance(X, np.ndarray) and X.shape == (g.nc + 1, g.ns + 1, 3)
        np.testing.assert_allclose(X, np.asarray(g.nodes()), rtol=0, atol=1e-14)
    seen = []
    jax.jit(lambda s: seen.append(nodes_at_rest(wing.replace(span=s))) or 0.0)(5.0)
    assert isinstance(seen[0], jax.core.Tracer)
    m, X0, t = Plunge(amplitude=0.3), nodes_at_rest(wing), np.array([0.0, 0.2, 0.9])
    P = positions_at(m, X0, t, 4.0)
    for k in range(t.size):
        np.testing.assert_allclose(P[k], np.asarray(m.apply(jnp.asarray(X0), t[k], 4.0)),
                                   rtol=0, atol=1e-14)


def test_materialize_is_the_identity_and_a_fusion_boundary():
    """theory 3.9: ``materialize(x)`` is ``x`` bit for bit, its derivatives are the
    identity's (forward, reverse, under vmap), a leading NaN gives all NaN (the loop ran), and
    in the compiled segment endpoints of a rotating lattice (gathered or sliced) no sine or
    cosine is left (XLA had fused the kinematics into every gathered endpoint)."""
    import re

    from fduvlm.core.lattice import materialize

    x = jnp.asarray(np.random.default_rng(3).normal(size=(4, 5, 3)))
    y = jax.jit(materialize)(x)
    assert np.array_equal(np.asarray(y), np.asarray(x))
    t = jnp.ones_like(x)
    assert np.array_equal(np.asarray(jax.jvp(materialize, (x,), (t,))[1]), np.asarray(t))
    g = jax.grad(lambda v: jnp.sum(jnp.sin(materialize(v))))(x)
    np.testing.assert_array_equal(np.asarray(g), np.cos(np.asarray(x)))
    vm = jax.vmap(materialize)(x)
    assert np.array_equal(np.asarray(vm), np.asarray(x))
    bad = np.asarray(jax.jit(materialize)(x.at[0, 0, 0].set(jnp.nan)))
    assert np.isnan(bad).all()
    assert materialize(jnp.zeros((0, 3))).shape == (0, 3)

    # the compiled solve of a small edgewise rotor: fusions that compute segment endpoints
    # (an output of M x S x 3 values, S the bound or the wake segments, gathered or sliced)
    # recompute the kinematics' sines only without materialize
    from fduvlm.cases import rotor_case
    from fduvlm.core import geometry, topology
    from fduvlm.core.uvlm import solve_case

    r = rotor_case(radius=1.0, chord=0.1, blades=2, pitch=0.2, omega=20.0, advance_ratio=0.2,
                   flow="edgewise", nc=1, ns=2, harmonics=1, rows=9, dt=2 * math.pi / 540)
    case = r.replace(flow=f.Flow((4.0, 0.0, -1.0), r.flow.density), inflow="freestream")
    top = topology.case_topology(case)
    sizes = {3 * top.bound.seg_a.size * 3, 3 * top.wake.seg_a.size * 3}  # M = 3 instances

    def trig_gathers():
        jax.clear_caches()
        hlo = jax.jit(solve_case).lower(case).compile().as_text()
        n = 0
        for m in re.finditer(r"\n  %\S+ = (.*?) fusion\(.*?calls=(%[\w.\-]+)[^\n]*", hlo):
            i = hlo.find(m.group(2) + " (")
            body = hlo[i:hlo.find("\n}\n", i)]
            outs = [math.prod(int(d) for d in g.split(",") if d)
                    for g in re.findall(r"f64\[([\d,]*)\]", m.group(1))]
            n += bool(sizes & set(outs) and re.search(r" (sine|cosine)\(", body))
        return n

    assert trig_gathers() == 0
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(topology, "materialize", lambda v: v)
        mp.setattr(geometry, "materialize", lambda v: v)
        assert trig_gathers() > 0
    jax.clear_caches()
