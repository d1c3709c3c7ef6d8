"""The SHREC'10 metrics on hand-built cases whose answers are known in closed form.

Flat triangulated squares are used where distances matter: on a flat convex patch the exact
polyhedral geodesic distance is the Euclidean distance, an independent reference.
"""

from __future__ import annotations

import numpy as np
import pytest

from shrecbench.core import Correspondence, Mesh, MethodOutput, ShapeContext, ShapePair, default_registry
from shrecbench.plugins.metrics import kernels
from shrecbench.plugins.metrics import voronoi_kernels as vk
from shrecbench.plugins.metrics.keys import GeodesicDiameter, NearestFeature
from shrecbench.testing import grid_plane, icosphere


def metric(name: str, **params):
    return default_registry().create("metric", name, params)


def pair_of(x: Mesh, y: Mesh, corr: Correspondence | None = None, scale: float = 1.0) -> ShapePair:
    corr = corr or Correspondence.identity(x.n_vertices)
    return ShapePair(ShapeContext(x), ShapeContext(y), corr, "test", 1, scale)


def detections(points) -> MethodOutput:
    return MethodOutput(points=np.asarray(points, dtype=np.int64))


def vertex_at(mesh: Mesh, x: float, y: float) -> int:
    return int(np.argmin(np.linalg.norm(mesh.vertices[:, :2] - [x, y], axis=1)))


def without_vertices(mesh: Mesh, remove: np.ndarray) -> tuple[Mesh, Correspondence]:
    """``mesh`` with the vertices in ``remove`` (and their faces) cut out, and the ground truth."""
    keep = np.ones(mesh.n_vertices, dtype=bool)
    keep[remove] = False
    faces = mesh.faces[keep[mesh.faces].all(axis=1)]
    used = np.zeros(mesh.n_vertices, dtype=bool)
    used[faces.ravel()] = True
    old = np.flatnonzero(used)
    new = np.full(mesh.n_vertices, -1)
    new[old] = np.arange(old.size)
    cut = Mesh.from_arrays(mesh.vertices[old], new[faces], name=mesh.name + "-cut")
    return cut, Correspondence(to_null=old, from_null=new)


@pytest.fixture(scope="module")
def plane():
    return grid_plane(41, size=40.0)  # spacing 1: vertex (i, j) at (i, j, 0)


# -- repeatability ----------------------------------------------------------------------------

def test_identity_gives_repeatability_one_and_distance_zero():
    sphere = icosphere(3)
    points = np.arange(0, sphere.n_vertices, 17)
    pair = pair_of(sphere, sphere)
    rep = metric("repeatability", radius_unit="absolute", radius=0.05).compute(pair, detections(points), detections(points))
    assert rep["repeatability"] == 1.0
    assert rep["repeatability_shape_to_null"] == rep["repeatability_null_to_shape"] == 1.0

    rng = np.random.default_rng(3)
    sparse = rng.normal(size=(points.size, 8))
    out = MethodOutput(points=points, descriptors=sparse)
    assert metric("descriptor-distance").compute(pair, out, out)["descriptor-distance"] == 0.0
    dense = MethodOutput(descriptors=rng.normal(size=(sphere.n_vertices, 5)), dense=True)
    assert metric("descriptor-distance").compute(pair, dense, dense)["descriptor-distance"] == 0.0


@pytest.mark.parametrize("ball", ["null", "shape", "literal"])
def test_features_moved_beyond_the_radius_are_not_repeatable(plane, ball):
    corners = [(5, 5), (5, 30), (30, 5), (30, 30)]
    px = [vertex_at(plane, a, b) for a, b in corners]
    near = [vertex_at(plane, a + 3, b + 4) for a, b in corners]  # 5.0 away: on the ball's rim
    far = [vertex_at(plane, a + 4, b + 4) for a, b in corners]  # 5.66 away
    pair = pair_of(plane, plane)
    m = metric("repeatability", radius_unit="absolute", radius=5.0 + 1e-9, ball=ball)
    assert m.compute(pair, detections(px), detections(near))["repeatability"] == 1.0
    assert m.compute(pair, detections(px), detections(far))["repeatability"] == 0.0
    half = near[:2] + far[2:]
    result = m.compute(pair, detections(px), detections(half))
    assert result["repeatability_shape_to_null"] == result["repeatability_null_to_shape"] == 0.5


def test_repeatability_matches_a_euclidean_reference_on_a_flat_patch(plane):
    rng = np.random.default_rng(7)
    px = rng.choice(plane.n_vertices, 40, replace=False)
    py = rng.choice(plane.n_vertices, 30, replace=False)
    radius = 3.5  # no two vertices of the unit grid are exactly 3.5 apart
    v = plane.vertices
    d = np.linalg.norm(v[py][:, None] - v[px][None], axis=2)  # (|F(Y)|, |F(X)|)
    expected_yx = (d.min(axis=1) <= radius).mean()
    expected_xy = (d.min(axis=0) <= radius).mean()
    result = metric("repeatability", radius_unit="absolute", radius=radius).compute(pair_of(plane, plane), detections(px), detections(py))
    assert result["repeatability_shape_to_null"] == pytest.approx(expected_yx, abs=1e-12)
    assert result["repeatability_null_to_shape"] == pytest.approx(expected_xy, abs=1e-12)
    assert result["repeatability"] == pytest.approx((expected_yx + expected_xy) / 2)
    assert 0.2 < expected_yx < 0.9 and 0.2 < expected_xy < 0.9  # the case is not trivial


@pytest.mark.parametrize("ball", ["null", "shape", "literal"])
def test_features_in_a_hole_are_ignored(plane, ball):
    hole = np.flatnonzero(np.linalg.norm(plane.vertices[:, :2] - [20, 20], axis=1) < 6)
    shape, corr = without_vertices(plane, hole)
    a, b, c = vertex_at(plane, 8, 8), vertex_at(plane, 32, 10), vertex_at(plane, 20, 20)  # c is in the hole
    px = [a, b, c]
    py = [corr.from_null[a], corr.from_null[b]]
    result = metric("repeatability", radius_unit="absolute", radius=5.0, ball=ball).compute(pair_of(plane, shape, corr), detections(px), detections(py))
    assert corr.from_null[c] == -1
    assert result["repeatability_null_to_shape"] == 1.0  # 2 of 2 counted, not 2 of 3
    assert result["repeatability"] == 1.0
    assert result["ignored_null_points"] == 1.0


@pytest.mark.parametrize("ball", ["null", "shape"])
def test_the_three_readings_of_the_ignore_rule_drop_features_near_a_hole(plane, ball):
    # a hole of Euclidean radius 6 at (20, 20); on the flat plane geodesic = Euclidean distance
    hole = np.flatnonzero(np.linalg.norm(plane.vertices[:, :2] - [20, 20], axis=1) < 6)
    shape, corr = without_vertices(plane, hole)
    far_x, near_x = vertex_at(plane, 5, 5), vertex_at(plane, 29, 20)  # near_x: 3 from the hole's rim
    far_y, near_y = vertex_at(plane, 35, 35), vertex_at(plane, 20, 29)  # features of Y, no feature of X near them
    px, py = [far_x, near_x], [corr.from_null[far_x], corr.from_null[far_y], corr.from_null[near_y]]
    expected = {  # (rep(Y,X), rep(X,Y), ignored Y, ignored X)
        "hole": (1 / 3, 1 / 2, 0, 0),
        "shape-near-hole": (1 / 2, 1 / 2, 1, 0),
        "near-hole": (1 / 2, 1.0, 1, 1),
    }
    for rule, (yx, xy, ignored_y, ignored_x) in expected.items():
        m = metric("repeatability", radius_unit="absolute", radius=5.0, ball=ball, ignore=rule)
        result = m.compute(pair_of(plane, shape, corr), detections(px), detections(py))
        assert result["repeatability_shape_to_null"] == pytest.approx(yx), rule
        assert result["repeatability_null_to_shape"] == pytest.approx(xy), rule
        assert (result["ignored_shape_points"], result["ignored_null_points"]) == (ignored_y, ignored_x), rule
    with pytest.raises(ValueError, match="ignore"):
        metric("repeatability", ignore="nowhere")


def test_shape_points_without_ground_truth_are_ignored(plane):
    corr = Correspondence(to_null=np.where(np.arange(plane.n_vertices) == 100, -1, np.arange(plane.n_vertices)),
                          from_null=np.arange(plane.n_vertices))
    px = [vertex_at(plane, 5, 5)]
    py = [vertex_at(plane, 5, 6), 100]
    result = metric("repeatability", radius_unit="absolute", radius=5.0).compute(pair_of(plane, plane, corr), detections(px), detections(py))
    assert result["repeatability_shape_to_null"] == 1.0
    assert result["ignored_shape_points"] == 1.0


@pytest.mark.parametrize("ball", ["null", "shape"])
def test_ball_on_a_scaled_shape_uses_the_null_shapes_units(plane, ball):
    scaled = plane.with_vertices(plane.vertices * 2.0)
    pair = pair_of(plane, scaled, scale=2.0)
    corners = [(5, 5), (5, 30), (30, 5), (30, 30)]
    px = [vertex_at(plane, a, b) for a, b in corners]
    moved_4 = [vertex_at(plane, a + 4, b) for a, b in corners]  # 4 null units = 8 units of Y
    moved_6 = [vertex_at(plane, a + 6, b) for a, b in corners]  # 6 null units = 12 units of Y
    m = metric("repeatability", radius_unit="absolute", radius=5.0, ball=ball)
    assert m.compute(pair, detections(px), detections(moved_4))["repeatability"] == 1.0
    assert m.compute(pair, detections(px), detections(moved_6))["repeatability"] == 0.0


def test_literal_ball_measures_r_in_the_scaled_shapes_own_units(plane):
    """rep(X,Y) with ball="literal": a ball of R units of Y (5 units of Y = 2.5 null units on Y = 2 X)."""
    scaled = plane.with_vertices(plane.vertices * 2.0)
    pair = pair_of(plane, scaled, scale=2.0)
    corners = [(5, 5), (5, 30), (30, 5), (30, 30)]
    px = [vertex_at(plane, a, b) for a, b in corners]
    moved_2 = [vertex_at(plane, a + 2, b) for a, b in corners]  # 2 null units = 4 units of Y: inside both balls
    moved_4 = [vertex_at(plane, a + 4, b) for a, b in corners]  # 4 null units = 8 units of Y: inside X's ball only
    m = metric("repeatability", radius_unit="absolute", radius=5.0, ball="literal")
    assert m.compute(pair, detections(px), detections(moved_2))["repeatability"] == 1.0
    result = m.compute(pair, detections(px), detections(moved_4))
    assert result["repeatability_shape_to_null"] == 1.0
    assert result["repeatability_null_to_shape"] == 0.0
    assert result["repeatability"] == 0.5


def test_a_shape_without_features_scores_zero_not_nothing(plane):
    result = metric("repeatability").compute(pair_of(plane, plane), detections([10, 500]), detections([]))
    assert np.isnan(result["repeatability_shape_to_null"])
    assert result["repeatability_null_to_shape"] == 0.0
    assert result["repeatability"] == 0.0


def test_radius_as_a_fraction_of_the_geodesic_diameter():
    sphere = icosphere(3)
    ctx = ShapeContext(sphere)
    diameter = ctx.get(GeodesicDiameter())
    assert diameter == pytest.approx(np.pi, rel=0.01)  # half a great circle of the unit sphere
    m = metric("repeatability", radius_fraction=0.1)
    assert m.radius_on(ctx) == pytest.approx(0.1 * diameter)


def test_geodesic_diameter_of_a_flat_rectangle_is_its_diagonal():
    u, v = np.meshgrid(np.linspace(0, 30, 31), np.linspace(0, 10, 11), indexing="ij")
    index = np.arange(31 * 11).reshape(31, 11)
    a, b, c, d = index[:-1, :-1].ravel(), index[1:, :-1].ravel(), index[1:, 1:].ravel(), index[:-1, 1:].ravel()
    faces = np.concatenate([np.column_stack([a, b, c]), np.column_stack([a, c, d])])
    rect = Mesh.from_arrays(np.column_stack([u.ravel(), v.ravel(), np.zeros(u.size)]), faces)
    assert ShapeContext(rect).get(GeodesicDiameter()) == pytest.approx(np.hypot(30, 10), rel=1e-9)


# -- descriptor distance ----------------------------------------------------------------------

def test_dense_distance_follows_the_ground_truth_and_has_closed_forms():
    sphere = icosphere(2)
    n = sphere.n_vertices
    perm = np.random.default_rng(0).permutation(n)  # vertex y of Y is vertex perm[y] of X
    shape = Mesh.from_arrays(sphere.vertices[perm], np.argsort(perm)[sphere.faces])
    corr = Correspondence(to_null=perm, from_null=np.argsort(perm))
    pair = pair_of(sphere, shape, corr)
    g = np.random.default_rng(1).normal(size=(n, 6))
    null = MethodOutput(descriptors=g, dense=True)
    m = metric("descriptor-distance")
    assert m.compute(pair, null, MethodOutput(descriptors=g[perm], dense=True))["descriptor-distance"] == pytest.approx(0, abs=1e-15)
    # ||2g - g|| / (||2g|| + ||g||) = 1/3 and ||-g - g|| / (2||g||) = 1 at every pair
    assert m.compute(pair, null, MethodOutput(descriptors=2 * g[perm], dense=True))["descriptor-distance"] == pytest.approx(1 / 3)
    assert m.compute(pair, null, MethodOutput(descriptors=-g[perm], dense=True))["descriptor-distance"] == pytest.approx(1.0)
    # without the ground truth (the identity assumed), the distance would not be 0
    wrong = pair_of(sphere, shape)
    assert m.compute(wrong, null, MethodOutput(descriptors=g[perm], dense=True))["descriptor-distance"] > 0.3


def test_dense_distance_averages_over_the_pairs_formed(plane):
    hole = np.flatnonzero(np.linalg.norm(plane.vertices[:, :2] - [20, 20], axis=1) < 6)
    shape, corr = without_vertices(plane, hole)
    g = np.ones((plane.n_vertices, 2))
    f = np.ones((shape.n_vertices, 2))
    f[: shape.n_vertices // 2] *= 3.0  # half the pairs at ||3 - 1|| / (3 + 1) = 0.5, half at 0
    result = metric("descriptor-distance").compute(
        pair_of(plane, shape, corr), MethodOutput(descriptors=g, dense=True), MethodOutput(descriptors=f, dense=True))
    assert result["pairs"] == shape.n_vertices
    assert result["descriptor-distance"] == pytest.approx(0.5 * (shape.n_vertices // 2) / shape.n_vertices)


def u_shape() -> Mesh:
    """A flat U: a 20 x 20 square with a slot 2 wide cut down from the top to y = 4."""
    plane = grid_plane(21, size=20.0)
    v = plane.vertices
    slot = np.flatnonzero((np.abs(v[:, 0] - 10) < 0.5) & (v[:, 1] > 4.5))
    shape, _ = without_vertices(plane, slot)
    return shape


def test_sparse_pairs_take_the_geodesically_nearest_feature_not_the_euclidean_nearest():
    u = u_shape()
    query = vertex_at(u, 9, 20)  # top of the left arm
    across = vertex_at(u, 11, 20)  # 2 away in space, about 34 along the surface (around the slot)
    below = vertex_at(u, 9, 14)  # 6 away, in space and along the surface
    px = np.array([across, below])
    g = np.array([[1.0, 0.0], [0.0, 1.0]])
    f = np.array([[0.0, 1.0]])  # equal to the descriptor at `below`
    pair = pair_of(u, u)
    result = metric("descriptor-distance").compute(
        pair, MethodOutput(points=px, descriptors=g), MethodOutput(points=np.array([query]), descriptors=f))
    assert result["descriptor-distance"] == 0.0  # pairing with `across` would give sqrt(2) / 2
    assert result["pairs"] == 1.0
    nearest = pair.null.get(NearestFeature(tuple(sorted(int(p) for p in px))))
    assert nearest[query] == below


def test_nearest_source_labels_match_brute_force_exact_geodesics():
    sphere = icosphere(3)
    ctx = ShapeContext(sphere)
    rng = np.random.default_rng(5)
    sources = np.sort(rng.choice(sphere.n_vertices, 25, replace=False))
    per_source = np.stack([ctx.geodesic_distance([s], memo=False) for s in sources])  # (25, n): the reference
    nearest = ctx.get(NearestFeature(tuple(int(s) for s in sources)))
    d_min = per_source.min(axis=0)
    chosen = per_source[np.searchsorted(sources, nearest), np.arange(sphere.n_vertices)]
    np.testing.assert_allclose(chosen, d_min, rtol=1e-9, atol=1e-12)
    # and the labels differ from the Euclidean-nearest labels somewhere (else the test proves little
    # about geodesics); on a sphere the two orders agree, so check on the U instead
    u = u_shape()
    uctx = ShapeContext(u)
    src = np.array(sorted({vertex_at(u, 11, 20), vertex_at(u, 9, 14), vertex_at(u, 2, 2), vertex_at(u, 18, 8)}))
    ref = np.stack([uctx.geodesic_distance([s], memo=False) for s in src])
    labels = uctx.get(NearestFeature(tuple(int(s) for s in src)))
    np.testing.assert_allclose(ref[np.searchsorted(src, labels), np.arange(u.n_vertices)], ref.min(axis=0), rtol=1e-9)
    euclid = np.argmin(np.linalg.norm(u.vertices[:, None] - u.vertices[src][None], axis=2), axis=1)
    assert (src[euclid] != labels).sum() > 10


def test_separated_batches_keep_balls_apart():
    rng = np.random.default_rng(2)
    positions = rng.uniform(0, 100, size=(300, 3))
    radii = rng.uniform(1, 6, size=300)
    batches = vk._separated_batches(positions, radii)
    assert sorted(np.concatenate(batches).tolist()) == list(range(300))
    assert len(batches) < 100  # groups, not one run per source
    for batch in batches:
        r = radii[batch].max()
        d = np.linalg.norm(positions[batch][:, None] - positions[batch][None], axis=2)
        np.fill_diagonal(d, np.inf)
        assert d.min() > 2 * r


def test_normalized_l2_is_zero_for_two_zero_vectors_and_symmetric():
    f = np.array([[0.0, 0.0], [1.0, 2.0], [3.0, -1.0]])
    g = np.array([[0.0, 0.0], [1.0, 2.0], [-3.0, 1.0]])
    np.testing.assert_allclose(kernels.normalized_l2(f, g), [0.0, 0.0, 1.0])
    np.testing.assert_allclose(kernels.normalized_l2(f, g), kernels.normalized_l2(g, f))


# -- the bounded ball test (kernels.within_radius) against one plain full-mesh exact run ------------

def _plain_ball_test(mesh: Mesh, sources: np.ndarray, queries: np.ndarray, radius: float) -> np.ndarray:
    """The reference: one multi-source exact run on the whole mesh, truncated at ``radius``."""
    from shrecbench.core.geometry.geodesic import exact_geodesic_distance

    field = exact_geodesic_distance(mesh.vertices, mesh.faces, sources, radius)
    return kernels.repeatable(field, queries, radius)


def _bounded_ball_test(mesh: Mesh, sources: np.ndarray, queries: np.ndarray, radius: float) -> tuple[np.ndarray, list[int]]:
    """:func:`kernels.within_radius` on ``mesh``, and the source count of each exact run it made."""
    from shrecbench.core import Adjacency
    from shrecbench.plugins.metrics.keys import LocalExact

    ctx = ShapeContext(mesh)
    local = ctx.get(LocalExact())
    runs: list[int] = []

    def recorded(src: np.ndarray, max_distance: float | None) -> np.ndarray:
        runs.append(int(np.asarray(src).size))
        return local(src, max_distance)

    hit = kernels.within_radius(mesh.vertices, ctx.get(Adjacency(weighted=True)), sources, queries, radius, recorded)
    return hit, runs


@pytest.mark.parametrize("radius", [0.12, 0.25])
def test_bounded_ball_test_equals_the_full_mesh_exact_run_on_a_lumpy_sphere(radius):
    from shrecbench.testing.shapes import lumpy_sphere

    mesh = lumpy_sphere(5)  # 10,242 vertices, jittered: the edge graph is a loose upper bound
    rng = np.random.default_rng(3)
    sources = rng.choice(mesh.n_vertices, 150, replace=False)
    queries = rng.choice(mesh.n_vertices, 400, replace=False)
    queries[::7] = -1  # no counterpart
    expected = _plain_ball_test(mesh, sources, queries, radius)
    hit, runs = _bounded_ball_test(mesh, sources, queries, radius)
    np.testing.assert_array_equal(hit, expected)
    assert 0 < expected.sum() < (queries >= 0).sum()  # both answers occur
    assert len(runs) == 1 and 0 < runs[0] < sources.size  # an exact run was needed, from fewer sources


def test_bounded_ball_test_equals_the_full_mesh_exact_run_on_tosca():
    from shrecbench.core import read_mesh
    from shrecbench.testing import tosca_dir

    root = tosca_dir()
    if root is None:
        pytest.skip("the TOSCA data are not here")
    mesh = read_mesh(root / "cat0.off")
    radius = 5 * ShapeContext(mesh).length_unit  # the paper's R = 5
    rng = np.random.default_rng(0)
    sources = rng.choice(mesh.n_vertices, 300, replace=False)
    near = np.unique(mesh.faces[np.isin(mesh.faces, sources).any(axis=1)])  # sources' 1-ring: sure hits
    queries = np.concatenate([rng.choice(mesh.n_vertices, 300, replace=False), rng.choice(near, 100)])
    expected = _plain_ball_test(mesh, sources, queries, radius)
    hit, runs = _bounded_ball_test(mesh, sources, queries, radius)
    np.testing.assert_array_equal(hit, expected)
    assert 0 < expected.sum() < queries.size and runs and runs[0] < sources.size


def test_within_radius_without_sources_or_counterparts_is_all_false(plane):
    from shrecbench.core import Adjacency

    ctx = ShapeContext(plane)
    graph = ctx.get(Adjacency(weighted=True))
    never = lambda src, r: pytest.fail("no exact run is needed")  # noqa: E731
    assert not kernels.within_radius(plane.vertices, graph, np.zeros(0, int), np.array([3, 5]), 2.0, never).any()
    assert not kernels.within_radius(plane.vertices, graph, np.array([3]), np.array([-1, -1]), 2.0, never).any()
