"""Exact geodesic Voronoi labels (NearestFeature's kernel) against independent references.

References: brute force (one exact MMP run per source on the whole mesh, then the argmin with
ties to the lower index) and, on flat convex squares, the Euclidean distance in closed form.
"""

from __future__ import annotations

import numpy as np
import pytest

from shrecbench.core import Adjacency, Mesh, ShapeContext
from shrecbench.core.geometry.geodesic import exact_geodesic_distance
from shrecbench.plugins.metrics import voronoi_kernels as vk
from shrecbench.testing import grid_plane, icosphere, lumpy_sphere

RTOL = 1e-9


def argmin_with_ties(per_source: np.ndarray, length_scale: float = 1.0) -> np.ndarray:
    """Per column, the lowest row within ``RTOL * max(length_scale, d)`` of the column's minimum; ``-1`` if all inf."""
    best = per_source.min(axis=0)
    tie = np.isfinite(per_source) & (per_source <= best + RTOL * np.maximum(length_scale, per_source))
    return np.where(np.isfinite(best), np.argmax(tie, axis=0), -1)


def brute_force(mesh: Mesh, sources: np.ndarray, length_scale: float = 1.0, radius: float | None = None) -> np.ndarray:
    """One exact run per source on the whole mesh (truncated at ``radius``, which must exceed every
    vertex's distance to its nearest source plus the tie tolerance), then :func:`argmin_with_ties`."""
    per = np.stack([exact_geodesic_distance(mesh.vertices, mesh.faces, [s], radius) for s in sources])
    return argmin_with_ties(per, length_scale)


class Counting:
    """The exact solver, remembering the vertex count of each mesh it is given."""

    def __init__(self) -> None:
        self.sizes: list[int] = []

    def __call__(self, vertices, faces, sources, radius):  # noqa: ANN001, ANN204
        self.sizes.append(vertices.shape[0])
        return exact_geodesic_distance(vertices, faces, sources, radius)


def labels(mesh: Mesh, sources: np.ndarray, solver=exact_geodesic_distance, length_scale: float = 1.0) -> np.ndarray:
    distance = exact_geodesic_distance(mesh.vertices, mesh.faces, sources)
    return vk.nearest_source_labels(mesh.vertices, mesh.faces, sources, distance, solver, length_scale=length_scale)


def batched_labels(mesh: Mesh, sources: np.ndarray) -> np.ndarray:
    distance = exact_geodesic_distance(mesh.vertices, mesh.faces, sources)
    graph = ShapeContext(mesh).get(Adjacency(weighted=True))
    full = lambda src, radius: exact_geodesic_distance(mesh.vertices, mesh.faces, src, radius)  # noqa: E731
    return vk.nearest_source_labels_batched(mesh.vertices, sources, distance, graph, full)


def u_shape() -> Mesh:
    """A flat U: a 20 x 20 square with a slot 2 wide cut down from the top to y = 4."""
    plane = grid_plane(21, size=20.0)
    v = plane.vertices
    keep = ~((np.abs(v[:, 0] - 10) < 0.5) & (v[:, 1] > 4.5))
    faces = plane.faces[keep[plane.faces].all(axis=1)]
    used = np.unique(faces)
    new = np.full(plane.n_vertices, -1)
    new[used] = np.arange(used.size)
    return Mesh.from_arrays(v[used], new[faces], name="u")


@pytest.mark.parametrize("count, seed", [(2, 0), (7, 1), (25, 2), (120, 3)])
def test_labels_equal_brute_force_on_a_lumpy_sphere(count, seed):
    mesh = lumpy_sphere(3, seed=seed)
    sources = np.sort(np.random.default_rng(seed).choice(mesh.n_vertices, count, replace=False))
    expected = brute_force(mesh, sources)
    solver = Counting()
    np.testing.assert_array_equal(labels(mesh, sources, solver), expected)
    np.testing.assert_array_equal(batched_labels(mesh, sources), expected)  # the scheme it replaced agrees
    assert solver.sizes and max(solver.sizes) < mesh.n_vertices  # every run on a submesh
    if count >= 25:
        assert max(solver.sizes) < mesh.n_vertices / 2  # a source's candidate region, not the whole mesh


def test_labels_follow_the_surface_round_a_slot_not_the_straight_line():
    u = u_shape()
    at = lambda x, y: int(np.argmin(np.linalg.norm(u.vertices[:, :2] - [x, y], axis=1)))  # noqa: E731
    sources = np.array(sorted({at(11, 20), at(9, 14), at(2, 2), at(18, 8), at(9, 20)}))
    expected = brute_force(u, sources)
    got = labels(u, sources)
    np.testing.assert_array_equal(got, expected)
    euclid = np.argmin(np.linalg.norm(u.vertices[:, None] - u.vertices[sources][None], axis=2), axis=1)
    assert (euclid != got).sum() > 10  # the straight line would label these wrongly


@pytest.mark.parametrize("scale", [1.0, 1e-6, 1e4])
def test_ties_go_to_the_lower_index_on_a_flat_square(scale):
    """Four sources placed symmetrically on a flat square (geodesic = Euclidean): vertices on the
    bisectors are exact ties and take the lowest-index source, at every scale of the mesh."""
    plane = grid_plane(21, size=20.0)
    mesh = Mesh.from_arrays(plane.vertices * scale, plane.faces, name="square")
    at = lambda x, y: int(np.argmin(np.linalg.norm(plane.vertices[:, :2] - [x, y], axis=1)))  # noqa: E731
    sources = np.array(sorted([at(5, 5), at(15, 5), at(5, 15), at(15, 15)]))
    euclid = np.linalg.norm(mesh.vertices[None] - mesh.vertices[sources][:, None], axis=2)
    expected = argmin_with_ties(euclid, scale)
    got = labels(mesh, sources, length_scale=scale)
    np.testing.assert_array_equal(got, expected)
    x, y = plane.vertices[:, 0], plane.vertices[:, 1]
    assert got[(x == 10) & (y == 10)].tolist() == [0]  # four-way tie at the centre
    assert ((got == 0) == ((x <= 10) & (y <= 10))).all()  # source 0 (lowest index) keeps both bisectors


def test_other_components_are_unreachable_and_close_ones_do_not_leak():
    """Three unit spheres 2.2 apart (0.2 between surfaces): sources on two, none on the third."""
    s = icosphere(2)
    n = s.n_vertices
    mesh = Mesh.from_arrays(np.vstack([s.vertices + [2.2 * k, 0, 0] for k in range(3)]),
                            np.vstack([s.faces + k * n for k in range(3)]), name="spheres")
    rng = np.random.default_rng(4)
    sources = np.sort(np.concatenate([rng.choice(n, 5, replace=False), n + rng.choice(n, 3, replace=False)]))
    got = labels(mesh, sources)
    np.testing.assert_array_equal(got, brute_force(mesh, sources))
    assert (got[2 * n :] == -1).all()
    assert (got[:n] < 5).all() and (got[n : 2 * n] >= 5).all()


def test_one_source_and_bad_sources():
    mesh = lumpy_sphere(2)
    assert (labels(mesh, np.array([7])) == 0).all()
    d = np.zeros(mesh.n_vertices)
    with pytest.raises(ValueError, match="at least one source"):
        vk.nearest_source_labels(mesh.vertices, mesh.faces, np.zeros(0, int), d, exact_geodesic_distance)
    with pytest.raises(ValueError, match="sorted and unique"):
        vk.nearest_source_labels(mesh.vertices, mesh.faces, np.array([5, 3]), d, exact_geodesic_distance)


def test_vertex_margin_is_twice_the_longest_edge_of_the_faces_around():
    vertices = np.array([[0.0, 0, 0], [3, 0, 0], [0, 4, 0], [3, 4, 0], [9, 9, 9]])
    faces = np.array([[0, 1, 2], [1, 3, 2]])  # hypotenuse 5 in both; vertex 4 in no face
    np.testing.assert_allclose(vk.vertex_margin(vertices, faces), [10, 10, 10, 10, 0])


def crop(mesh: Mesh, centre: int, count: int) -> Mesh:
    """The faces of ``mesh`` among the ``count`` vertices nearest to vertex ``centre`` in space."""
    keep = np.zeros(mesh.n_vertices, dtype=bool)
    keep[np.argsort(np.linalg.norm(mesh.vertices - mesh.vertices[centre], axis=1))[:count]] = True
    faces = mesh.faces[keep[mesh.faces].all(axis=1)]
    used = np.unique(faces)
    new = np.full(mesh.n_vertices, -1)
    new[used] = np.arange(used.size)
    return Mesh.from_arrays(mesh.vertices[used], new[faces], name=mesh.name + "-crop")


@pytest.mark.parametrize("centre, count", [(0, 5), (9000, 20)])
def test_labels_equal_brute_force_on_pieces_of_tosca_cat0(cat0, centre, count):
    """Real TOSCA geometry (irregular triangles, cut boundaries, pieces apart): 3,000 vertices of cat0."""
    piece = crop(cat0, centre, 3000)
    sources = np.sort(np.random.default_rng(centre).choice(piece.n_vertices, count, replace=False))
    unit = ShapeContext(cat0).length_unit
    got = labels(piece, sources, length_scale=unit)
    np.testing.assert_array_equal(got, brute_force(piece, sources, unit))
    assert np.unique(got[got >= 0]).size == sources.size


def test_near_pairs_in_blocks_equal_ball_queries():
    from scipy.spatial import cKDTree

    rng = np.random.default_rng(6)
    points, reach = rng.uniform(size=(400, 3)), rng.uniform(0, 0.4, 400)
    tree = cKDTree(rng.uniform(size=(60, 3)))
    expected = {(i, j) for i in range(400) for j in tree.query_ball_point(points[i], reach[i])}
    for block in (7, 4_000_000):
        row, col, dist = vk._near_pairs(tree, points, reach, block_elements=block)
        assert set(zip(row.tolist(), col.tolist())) == expected and len(row) == len(expected)
        np.testing.assert_allclose(dist, np.linalg.norm(points[row] - tree.data[col], axis=1))
