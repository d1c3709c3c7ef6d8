"""The nine transformation classes: ground truth both ways, strengths, and the properties the paper states."""

from __future__ import annotations

import numpy as np
import pytest

from shrecbench.core import Mesh, ShapeContext, default_registry, read_mesh
from shrecbench.core.bench.data.default_data import default_null_shapes
from shrecbench.core.geometry.basic import face_areas, unique_edges
from shrecbench.core.geometry.validate import inspect_mesh, nonmanifold_edges
from shrecbench.plugins.transformations import kernels
from shrecbench.testing import icosphere

IDENTITY_CLASSES = ("isometry", "scale", "localscale", "noise", "shotnoise")

CLASSES = ("isometry", "topology", "holes", "microholes", "scale", "localscale", "sampling", "noise", "shotnoise")
"""The built-in transformation classes, in the order they register (the paper's)."""


def transform(klass, mesh, strength, seed=0, ctx=None, poses=(), **params):
    transformation = default_registry().create("transformation", klass, params)
    return transformation.apply(mesh, strength, np.random.default_rng(seed), ctx or ShapeContext(mesh), poses)


@pytest.fixture(scope="module")
def defaults():
    return {mesh.name: mesh for mesh in default_null_shapes()}


@pytest.fixture(scope="module")
def cow(defaults):
    return defaults["cow"]


@pytest.fixture(scope="module")
def cow_ctx(cow):
    return ShapeContext(cow)


def test_the_nine_classes_are_registered_under_the_dataset_names():
    names = default_registry().names("transformation")
    assert set(CLASSES) <= set(names)
    for klass in CLASSES:
        with pytest.raises(ValueError, match="strength"):
            transform(klass, icosphere(2), 6)


@pytest.mark.parametrize("klass", CLASSES)
@pytest.mark.parametrize("strength", [1, 5])
def test_correspondence_is_valid_and_consistent_both_ways(klass, strength, cow, cow_ctx):
    result = transform(klass, cow, strength, seed=strength, ctx=cow_ctx)
    shape, corr = result.mesh, result.correspondence
    corr.check(cow.n_vertices, shape.n_vertices)
    assert (corr.to_null >= 0).all(), "every transformed vertex comes from a null vertex"
    has_image = corr.from_null >= 0
    # a null vertex with no counterpart exists only where vertices were removed
    assert (~has_image).sum() == (cow.n_vertices - shape.n_vertices if klass in ("holes", "microholes") else 0)
    back = corr.to_null[corr.from_null[has_image]]
    if klass in IDENTITY_CLASSES:
        assert np.array_equal(corr.to_null, np.arange(cow.n_vertices))
        assert np.array_equal(corr.from_null, np.arange(cow.n_vertices))
    elif klass in ("holes", "microholes"):
        assert np.array_equal(back, np.flatnonzero(has_image))  # exact inverse where defined
        assert np.array_equal(shape.vertices, cow.vertices[corr.to_null])
    elif klass == "topology":
        assert np.array_equal(corr.from_null[corr.to_null], np.arange(shape.n_vertices))
        moved = back != np.flatnonzero(has_image)  # the second corner of each weld maps to the merged vertex
        assert moved.sum() == 3 * result.info["welds"]
    else:  # sampling: nearest vertices, so a round trip ends near where it started
        assert np.mean(corr.from_null[corr.to_null] == np.arange(shape.n_vertices)) > 0.99
        spacing = ShapeContext(shape).edge_lengths.max()
        assert np.linalg.norm(cow.vertices[back] - cow.vertices[has_image], axis=1).max() <= spacing


@pytest.mark.parametrize("klass", CLASSES)
def test_the_same_seed_gives_the_same_shape(klass, cow):
    first = transform(klass, cow, 3, seed=11, ctx=ShapeContext(cow))
    second = transform(klass, cow, 3, seed=11, ctx=ShapeContext(cow))
    assert first.mesh.content_hash == second.mesh.content_hash
    assert np.array_equal(first.correspondence.to_null, second.correspondence.to_null)
    assert np.array_equal(first.correspondence.from_null, second.correspondence.from_null)


def test_scale_factors_are_exactly_the_papers(cow, cow_ctx):
    edges = unique_edges(cow.faces)
    for strength, factor in zip(range(1, 6), (0.5, 0.875, 1.25, 1.625, 2.0)):
        result = transform("scale", cow, strength, ctx=cow_ctx)
        assert result.info["scale"] == factor
        assert np.array_equal(result.mesh.vertices, factor * cow.vertices)
        before = np.linalg.norm(cow.vertices[edges[:, 0]] - cow.vertices[edges[:, 1]], axis=1)
        after = np.linalg.norm(result.mesh.vertices[edges[:, 0]] - result.mesh.vertices[edges[:, 1]], axis=1)
        assert np.allclose(after / before, factor, rtol=1e-12, atol=0)


@pytest.mark.parametrize("placement", [False, True])
def test_sampling_keeps_under_20_percent_with_small_correspondence_error(placement, cow, cow_ctx):
    result = transform("sampling", cow, 5, ctx=cow_ctx, optimal_placement=placement, keep_at_1=0.5)
    assert result.mesh.n_vertices < 0.2 * cow.n_vertices
    error = np.linalg.norm(result.mesh.vertices - cow.vertices[result.correspondence.to_null], axis=1)
    assert error.max() < 2 * cow_ctx.mean_edge_length
    if not placement:  # a subset of the original points, matched exactly
        assert error.max() == 0.0
    # the matched null vertex is the nearest one (an independent nearest-neighbour search)
    from scipy.spatial import cKDTree

    nearest_distance = cKDTree(cow.vertices).query(result.mesh.vertices)[0]
    same = np.isclose(error, nearest_distance, rtol=0, atol=1e-9 * cow_ctx.bbox_diagonal)
    assert same.mean() > 0.9  # it is the nearest corner of the closest triangle, nearly always the nearest vertex
    assert (error - nearest_distance).max() < cow_ctx.mean_edge_length
    found = inspect_mesh(result.mesh.vertices, result.mesh.faces)
    assert found.components == 1 and found.nonmanifold_edges == 0


def test_sampling_keeps_fewer_vertices_as_strength_grows(cow, cow_ctx):
    kept = [transform("sampling", cow, s, ctx=cow_ctx, keep_at_1=0.5).mesh.n_vertices for s in range(1, 6)]
    assert all(a > b for a, b in zip(kept, kept[1:]))
    assert abs(kept[0] / cow.n_vertices - 0.5) < 0.01


def tosca_unit(mesh):
    """Mesh units per TOSCA unit, from the triangles' areas: sqrt(area) / 140 (TOSCA's sqrt(area))."""
    return np.sqrt(face_areas(mesh.vertices, mesh.faces).sum()) / 140.0


def test_noise_variance_grows_linearly_with_strength():
    sphere = icosphere(5, radius=40.0)  # 10,242 vertices, 30,726 coordinates
    ctx = ShapeContext(sphere)
    sigma = 0.3  # TOSCA units at strength 1
    for strength in range(1, 6):
        result = transform("noise", sphere, strength, seed=strength, ctx=ctx, sigma=sigma)
        variance = np.var(result.mesh.vertices - sphere.vertices)
        # the sample variance of 30,726 normal draws is within 5% of the truth with overwhelming odds
        assert variance == pytest.approx(strength * (sigma * tosca_unit(sphere)) ** 2, rel=0.05)


def test_noise_is_relative_to_the_size_of_the_shape_not_to_its_triangles():
    coarse, fine = icosphere(3, radius=40.0), icosphere(5, radius=40.0)
    spread = [np.std(transform("noise", m, 2, seed=1).mesh.vertices - m.vertices) for m in (coarse, fine)]
    assert spread[0] == pytest.approx(spread[1], rel=0.05)  # same sphere, 16 times as many triangles
    big = Mesh(fine.vertices * 1000.0, fine.faces, name="big")
    moved = transform("noise", big, 2, seed=1).mesh.vertices - big.vertices
    assert np.allclose(moved, 1000.0 * (transform("noise", fine, 2, seed=1).mesh.vertices - fine.vertices))


def test_noise_along_normals_has_the_same_variance():
    sphere = icosphere(5)
    ctx = ShapeContext(sphere)
    result = transform("noise", sphere, 4, seed=3, ctx=ctx, direction="normal", sigma=0.3)
    displacement = result.mesh.vertices - sphere.vertices
    along = np.einsum("ij,ij->i", displacement, sphere.vertices)  # normals of the unit sphere are the positions
    std = 2 * 0.3 * tosca_unit(sphere)
    assert np.var(along) == pytest.approx(std**2, rel=0.05)
    # across the normal: only the (tiny) difference between vertex normals and the sphere's positions
    assert np.allclose(np.linalg.norm(np.cross(displacement, sphere.vertices), axis=1), 0, atol=5e-3 * std)


def test_shot_noise_displaces_a_growing_fraction_far_along_the_normal(cow, cow_ctx):
    moved = []
    for strength in (1, 5):
        result = transform("shotnoise", cow, strength, ctx=cow_ctx)
        displacement = np.linalg.norm(result.mesh.vertices - cow.vertices, axis=1)
        hit = displacement > 0
        moved.append(hit.mean())
        assert np.allclose(displacement[hit], 0.02 * np.sqrt(cow_ctx.area))
        assert displacement[hit].min() > 5 * cow_ctx.mean_edge_length / 10  # far compared to the noise class
    assert moved[1] > 4 * moved[0]


@pytest.mark.parametrize("klass", ["holes", "microholes"])
def test_holes_remove_a_growing_share_of_area_and_stay_one_manifold_component(klass, cow, cow_ctx):
    total = face_areas(cow.vertices, cow.faces).sum()
    lost = []
    for strength in range(1, 6):
        result = transform(klass, cow, strength, seed=7, ctx=cow_ctx)
        area = face_areas(result.mesh.vertices, result.mesh.faces).sum()
        lost.append(1 - area / total)
        assert result.info["removed_area"] == pytest.approx(lost[-1])
        found = inspect_mesh(result.mesh.vertices, result.mesh.faces)
        assert found.components == 1 and found.nonmanifold_edges == 0 and found.unreferenced_vertices == 0
        edges = kernels.boundary_edges(result.mesh.faces)
        assert np.bincount(edges.ravel()).max() == 2  # no pinched boundary vertex
    assert all(a < b for a, b in zip(lost, lost[1:])), lost
    assert lost[0] > 0


def test_big_holes_are_separate_disks(cow, cow_ctx):
    result = transform("holes", cow, 5, seed=2, ctx=cow_ctx)
    assert kernels.boundary_loops(result.mesh.n_vertices, result.mesh.faces) == result.info["holes"] == 5


def test_local_scale_grows_a_region_and_leaves_the_rest(cow, cow_ctx):
    result = transform("localscale", cow, 5, seed=4, ctx=cow_ctx, step=0.15)
    moved = np.linalg.norm(result.mesh.vertices - cow.vertices, axis=1) > 0
    region = cow.faces[moved[cow.faces].all(axis=1)]
    assert 0 < face_areas(cow.vertices, region).sum() < 0.5 * cow_ctx.area
    grown = face_areas(result.mesh.vertices, region).sum() / face_areas(cow.vertices, region).sum()
    assert 1.2 < grown < 1.75**2  # faces in the fall-off grow less than the full factor squared


def test_each_class_except_isometry_is_milder_at_strength_1_than_at_5(cow, cow_ctx):
    def change(klass, strength):
        result = transform(klass, cow, strength, seed=1, ctx=cow_ctx)
        if klass in ("holes", "microholes"):
            return result.info["removed_area"]
        if klass == "sampling":
            return 1 - result.mesh.n_vertices / cow.n_vertices
        if klass == "topology":
            return result.info["welds"] + result.info["max_gap"]
        return np.linalg.norm(result.mesh.vertices - cow.vertices, axis=1).mean()

    for klass in ("topology", "holes", "microholes", "localscale", "sampling", "noise", "shotnoise"):
        assert change(klass, 1) < change(klass, 5), klass


# -- topology ----------------------------------------------------------------------------------


def two_spheres(gap=0.1):
    """Two unit icospheres side by side, ``gap`` apart."""
    sphere = icosphere(3)
    v = np.vstack([sphere.vertices, sphere.vertices + [2.0 + gap, 0, 0]])
    f = np.vstack([sphere.faces, sphere.faces + sphere.n_vertices])
    return Mesh.from_arrays(v, f, name="two-spheres")


def euler_characteristic(mesh):
    return mesh.n_vertices - unique_edges(mesh.faces).shape[0] + mesh.n_faces


def test_welding_two_triangles_joins_two_spheres_into_one_sphere_and_two_into_a_torus():
    from scipy.spatial import cKDTree

    gap = 0.1
    mesh = two_spheres(gap)
    v, f = mesh.vertices, mesh.faces
    half = mesh.n_vertices // 2
    # sphere 2 is the mirror image of sphere 1 in the plane x = 1 + gap / 2 (icospheres are symmetric)
    mirror = cKDTree(v).query(v[:half] * [-1, 1, 1] + [2 + gap, 0, 0])[1]
    face_of = {tuple(sorted(face)): i for i, face in enumerate(f.tolist())}
    centroids = v[f].mean(axis=1)
    facing = np.flatnonzero((centroids[:, 0] > 0.9) & (centroids[:, 0] < 1.0))  # sphere 1's faces towards sphere 2
    first = facing[np.argmax(centroids[facing, 0])]
    second = facing[np.argmax(np.linalg.norm(centroids[facing] - centroids[first], axis=1))]

    def weld(faces_a):
        faces_b = np.array([face_of[tuple(sorted(mirror[f[i]].tolist()))] for i in faces_a])
        corners = kernels.match_face_corners(v, f[faces_a], f[faces_b])
        result = kernels.weld_triangle_pairs(v, f, corners, np.stack([faces_a, faces_b], axis=1))
        return Mesh.from_arrays(result.vertices, result.faces)

    assert euler_characteristic(mesh) == 4
    one = weld(np.array([first]))
    assert euler_characteristic(one) == 2  # the connected sum of two spheres is a sphere
    assert inspect_mesh(one.vertices, one.faces).components == 1
    assert nonmanifold_edges(one.faces).shape[0] == 0
    # exact geodesics cross the weld: far pole to far pole is about two half great circles
    ctx = ShapeContext(one)
    start, end = int(np.argmin(one.vertices[:, 0])), int(np.argmax(one.vertices[:, 0]))
    assert ctx.geodesic_distance([start])[end] == pytest.approx(2 * np.pi, rel=0.05)
    two = weld(np.array([first, second]))
    assert euler_characteristic(two) == 0  # two welds between two spheres make a torus
    assert nonmanifold_edges(two.faces).shape[0] == 0


@pytest.mark.slow
def test_topology_welds_shorten_geodesics_between_welded_parts_more_than_tenfold(michael1):
    null_ctx = ShapeContext(michael1)
    result = transform("topology", michael1, 3, seed=1, ctx=null_ctx)
    shape, corr = result.mesh, result.correspondence
    assert result.info["welds"] == 36  # 3 * 12
    found = inspect_mesh(shape.vertices, shape.faces)
    assert found.components == 1 and found.nonmanifold_edges == 0
    shape_ctx = ShapeContext(shape)
    neighbours = null_ctx.adjacency.tolil().rows
    pairs = result.info["pairs"].reshape(-1, 3, 2)[:, 0]  # the first corner pair of each weld
    shortened = 0
    for a, b in pairs[:4]:
        # a vertex next to each corner (not welded itself), on either side of the weld
        p = next(n for n in neighbours[a] if n not in pairs)
        q = next(n for n in neighbours[b] if n not in pairs)
        p2, w, q2 = shape.vertices[[corr.from_null[p], corr.from_null[a], corr.from_null[q]]]
        hop = np.linalg.norm(p2 - w) + np.linalg.norm(w - q2)  # the two edges through the welded vertex
        near = shape_ctx.geodesic_distance([corr.from_null[p]], max_distance=1.01 * hop, memo=False)[corr.from_null[q]]
        assert np.isfinite(near)
        far = null_ctx.geodesic_distance([p], max_distance=10 * near, memo=False)[q]
        shortened += bool(far > 10 * near)  # inf beyond the radius counts as farther
    assert shortened >= 2


def test_topology_bends_a_shape_without_close_parts_into_contact(defaults):
    bunny = defaults["bunny"]
    result = transform("topology", bunny, 2, seed=3)
    assert result.info["welds"] >= 1 and "bend" in result.info
    found = inspect_mesh(result.mesh.vertices, result.mesh.faces)
    assert found.components == 1 and found.nonmanifold_edges == 0
    with pytest.raises(ValueError, match="nothing can be welded"):
        transform("topology", bunny, 2, seed=3, bend_to_contact=False)


# -- isometry ----------------------------------------------------------------------------------


def test_generated_poses_bend_the_cow_nearly_isometrically(cow, cow_ctx):
    edges = unique_edges(cow.faces)
    seen = []
    for version in (1, 2):
        result = transform("isometry", cow, version, seed=version, ctx=cow_ctx)
        assert np.array_equal(result.mesh.faces, cow.faces)
        change = kernels.relative_edge_change(cow.vertices, result.mesh.vertices, edges)
        assert np.median(change) < 0.02
        assert result.info["edge_change_median"] == pytest.approx(np.median(change))
        displacement = np.linalg.norm(result.mesh.vertices - cow.vertices, axis=1)
        assert displacement.max() > 0.05 * cow_ctx.bbox_diagonal  # a limb really moved
        seen.append(result.mesh.content_hash)
    assert seen[0] != seen[1]


@pytest.mark.slow
def test_isometry_uses_the_poses_first_then_bends(tosca, michael1):
    poses = [read_mesh(tosca / f"michael{k}.off") for k in (2, 11, 12)]
    ctx = ShapeContext(michael1)
    edges = unique_edges(michael1.faces)
    for version in range(1, 6):
        result = transform("isometry", michael1, version, seed=version, ctx=ctx, poses=poses)
        if version <= 3:
            assert np.array_equal(result.mesh.vertices, poses[version - 1].vertices)
            assert result.info["pose"] == poses[version - 1].name
        else:
            assert result.info["source"] == "arap" and len(result.info["bends"]) == 2
        change = kernels.relative_edge_change(michael1.vertices, result.mesh.vertices, edges)
        assert np.median(change) < 0.02


def _in_millimetres(mesh):
    return Mesh(mesh.vertices * 1000.0, mesh.faces, name=mesh.name)


@pytest.mark.parametrize("name", ["cow", "bunny"])
def test_topology_gives_the_same_shape_in_metres_and_in_millimetres(name, defaults):
    # the default shapes are contact-poor, so this also covers the bend into contact
    mesh = defaults[name]
    for strength in (1, 4):
        small = transform("topology", mesh, strength, seed=5)
        big = transform("topology", _in_millimetres(mesh), strength, seed=5)
        assert small.info["welds"] == big.info["welds"]
        assert np.array_equal(small.mesh.faces, big.mesh.faces)
        assert np.allclose(big.mesh.vertices, 1000.0 * small.mesh.vertices, rtol=1e-9, atol=1e-9 * np.ptp(big.mesh.vertices))


def test_topology_welds_grow_with_the_strength_on_two_spheres_side_by_side():
    # two spheres 0.02 apart face each other over a cap with several qualifying pairs: strength s gets s welds
    mesh = two_spheres(0.02)
    counts = [transform("topology", mesh, s, seed=s, welds=1).info["welds"] for s in range(1, 6)]
    assert counts == [1, 2, 3, 4, 5]
    big = [transform("topology", _in_millimetres(mesh), s, seed=s, welds=1).info["welds"] for s in range(1, 6)]
    assert big == counts


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_compiled_weld_distance_test_matches_dijkstra_on_the_whole_graph(seed):
    # independent reference: SciPy's full (untruncated) Dijkstra distances between every pair
    from scipy.sparse.csgraph import dijkstra

    from shrecbench.core.geometry.basic import adjacency_matrix

    pytest.importorskip("numba")
    rng = np.random.default_rng(seed)
    sphere = icosphere(3)
    v = sphere.vertices * (1.0 + 0.2 * rng.standard_normal((sphere.n_vertices, 1)))
    edges = unique_edges(sphere.faces)
    graph = adjacency_matrix(v.shape[0], edges, np.linalg.norm(v[edges[:, 0]] - v[edges[:, 1]], axis=1))
    a = rng.integers(0, v.shape[0], 300)
    b = rng.integers(0, v.shape[0], 300)
    exact = dijkstra(graph, directed=False)[a, b]
    threshold = exact * rng.choice([0.5, 0.999, 1.0, 1.001, 2.0], a.size)  # below, at and above the distance
    expected = exact > threshold
    got = kernels.farther_than(graph, a, b, threshold, vertices=v, backend="numba")
    assert np.array_equal(got, expected)
    assert np.array_equal(kernels.farther_than(graph, a, b, threshold, backend="scipy"), expected)
    assert expected.any() and not expected.all()
