"""Geometry kernels against independent references: libigl, closed forms, breadth-first search."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.sparse.csgraph import shortest_path

from shrecbench.core import Mesh, MeshError, ShapeContext
from shrecbench.core.geometry import basic, laplacian
from shrecbench.core.geometry.geodesic import exact_geodesic_distance
from shrecbench.testing import grid_plane, icosphere


def test_cotangent_and_mass_matrices_equal_libigl(cat0):
    igl = pytest.importorskip("igl")
    v, f = cat0.vertices, cat0.faces
    stiffness = laplacian.cotangent_stiffness(v, f)
    reference = -igl.cotmatrix(v, f)  # libigl's Laplacian is negative semi-definite
    assert abs(stiffness - reference).max() <= 1e-9 * abs(reference).max()
    lumped = laplacian.lumped_mass(v, f)
    ref_lumped = igl.massmatrix(v, f, igl.MASSMATRIX_TYPE_BARYCENTRIC)
    assert abs(lumped - ref_lumped).max() <= 1e-12 * ref_lumped.max()
    full = laplacian.fem_mass(v, f)
    ref_full = igl.massmatrix(v, f, igl.MASSMATRIX_TYPE_FULL)
    assert abs(full - ref_full).max() <= 1e-12 * ref_full.max()


def test_stiffness_annihilates_constants_and_mass_sums_to_area(sphere4):
    v, f = sphere4.vertices, sphere4.faces
    s = laplacian.cotangent_stiffness(v, f)
    assert np.abs(s @ np.ones(v.shape[0])).max() < 1e-10
    area = basic.face_areas(v, f).sum()
    assert laplacian.lumped_mass(v, f).sum() == pytest.approx(area)
    assert laplacian.fem_mass(v, f).sum() == pytest.approx(area)
    assert area == pytest.approx(4 * np.pi, rel=2e-3)  # an inscribed polyhedron, slightly smaller


def test_meshlp_is_symmetric_psd_and_kills_constants(sphere4):
    t = laplacian.meshlp_time(sphere4.vertices, sphere4.faces)
    s, m = laplacian.meshlp_stiffness(sphere4.vertices, sphere4.faces, t)
    assert abs(s - s.T).max() < 1e-12 * abs(s).max()
    assert np.abs(s @ np.ones(s.shape[0])).max() < 1e-8 * abs(s).max()
    x = np.random.default_rng(1).standard_normal(s.shape[0])
    assert x @ (s @ x) > 0


def test_vertex_normals_of_a_sphere_are_radial(sphere4):
    normals = basic.vertex_normals(sphere4.vertices, sphere4.faces)
    cosine = np.einsum("ij,ij->i", normals, sphere4.vertices)
    assert np.all(cosine > 0.999)


def test_k_rings_match_breadth_first_search():
    mesh = icosphere(2)
    ctx = ShapeContext(mesh)
    hops = shortest_path(ctx.adjacency, unweighted=True, directed=False)
    r = ctx.rings(3)
    for vertex in range(0, mesh.n_vertices, 7):
        start, stop = r.indptr[vertex], r.indptr[vertex + 1]
        expected = np.flatnonzero(hops[vertex] <= 3)
        assert set(r.indices[start:stop].tolist()) == set(expected.tolist())
        assert np.array_equal(r.hops[start:stop], hops[vertex, r.indices[start:stop]].astype(int))
    assert r.indices[r.indptr[5]] == 5 and r.hops[r.indptr[5]] == 0


def test_geodesics_on_a_plane_are_euclidean():
    plane = grid_plane(25, jitter=0.3)
    distance = exact_geodesic_distance(plane.vertices, plane.faces, [312])
    euclid = np.linalg.norm(plane.vertices - plane.vertices[312], axis=1)
    np.testing.assert_allclose(distance, euclid, rtol=1e-9, atol=1e-12)


def test_geodesics_on_a_sphere_match_great_circles():
    sphere = icosphere(5)
    ctx = ShapeContext(sphere)
    source = 0
    distance = ctx.geodesic_distance([source])
    p = sphere.vertices
    great_circle = np.arccos(np.clip(p @ p[source], -1, 1))
    far = great_circle > 2 * ctx.mean_edge_length
    relative = np.abs(distance[far] - great_circle[far]) / great_circle[far]
    assert relative.max() < 0.01


def test_multi_source_is_the_minimum_and_truncation_keeps_the_ball(sphere4):
    ctx = ShapeContext(sphere4)
    sources = [3, 400, 1500]
    together = ctx.geodesic_distance(sources)
    apart = np.min([ctx.geodesic_distance([s], memo=False) for s in sources], axis=0)
    np.testing.assert_allclose(together, apart, atol=1e-12)
    truncated = ctx.geodesic_distance(sources, max_distance=0.3)
    inside = together <= 0.3 - 1e-9
    np.testing.assert_allclose(truncated[inside], together[inside], atol=1e-12)
    assert np.all(np.isinf(truncated[together > 0.3 + 1e-9]))


def test_exact_geodesics_refuse_nonmanifold_meshes_instead_of_aborting():
    vertices = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1]], dtype=float)
    faces = np.array([[0, 1, 2], [1, 0, 3], [0, 1, 4]])
    ctx = ShapeContext(Mesh.from_arrays(vertices, faces, name="fin"))
    with pytest.raises(MeshError, match="shared by more than two faces"):
        ctx.geodesic_distance([0])


def test_zero_mass_vertices_do_not_break_the_spectrum():
    sphere = icosphere(2)
    vertices = np.vstack([sphere.vertices, [[3.0, 3.0, 3.0]]])  # an unreferenced vertex
    ctx = ShapeContext(Mesh.from_arrays(vertices, sphere.faces))
    spectrum = ctx.eigenpairs("cotangent", 4)
    assert spectrum.values[0] == pytest.approx(0.0, abs=1e-8)
    assert np.all(spectrum.vectors[-1] == 0)


# -- the one edge enumeration (basic.face_edges / edge_face_counts / unique_edges) --------------------

def test_edges_of_a_closed_sphere_match_euler_and_trimesh():
    import trimesh

    for subdivisions in (0, 2):
        mesh = icosphere(subdivisions)
        m = mesh.faces.shape[0]
        sides = basic.face_edges(mesh.faces)
        assert sides.shape == (3 * m, 2) and (sides[:, 0] <= sides[:, 1]).all()
        edges, counts = basic.edge_face_counts(mesh.faces)
        assert edges.shape[0] == 3 * m // 2 and (counts == 2).all()  # closed: every edge on two faces
        assert mesh.n_vertices - edges.shape[0] + m == 2  # Euler characteristic of a sphere
        reference = trimesh.Trimesh(mesh.vertices, mesh.faces, process=False).edges_unique
        expected = np.unique(np.sort(reference, axis=1), axis=0)
        np.testing.assert_array_equal(basic.unique_edges(mesh.faces), expected)
        np.testing.assert_array_equal(edges, expected)


def test_face_edges_rows_are_the_sides_01_then_12_then_20():
    faces = np.array([[0, 1, 2], [3, 2, 1]])
    # face 0: (0, 1), (1, 2), (2, 0); face 1: (3, 2), (2, 1), (1, 3); rows sorted, sides 01 first
    np.testing.assert_array_equal(basic.face_edges(faces), [[0, 1], [2, 3], [1, 2], [1, 2], [0, 2], [1, 3]])


def test_edge_counts_of_a_plane_a_fin_and_a_degenerate_face():
    n = 5
    plane = grid_plane(n)
    edges, counts = basic.edge_face_counts(plane.faces)
    assert edges.shape[0] == 2 * n * (n - 1) + (n - 1) ** 2  # the grid's rows and columns, a diagonal per cell
    assert (counts == 1).sum() == 4 * (n - 1) and set(counts.tolist()) == {1, 2}
    # three triangles on the edge (0, 1): one non-manifold edge with three faces
    fin = np.array([[0, 1, 2], [1, 0, 3], [0, 1, 4]])
    edges, counts = basic.edge_face_counts(fin)
    np.testing.assert_array_equal(edges[counts == 3], [[0, 1]])
    assert (counts[~np.all(edges == [0, 1], axis=1)] == 1).all()
    # a face joining a vertex to itself: the side (2, 2) is counted, unique_edges leaves it out
    degenerate = np.array([[0, 1, 2], [2, 2, 3]])
    assert [2, 2] in basic.edge_face_counts(degenerate)[0].tolist()
    np.testing.assert_array_equal(basic.unique_edges(degenerate), [[0, 1], [0, 2], [1, 2], [2, 3]])
    empty = basic.edge_face_counts(np.zeros((0, 3), dtype=np.int64))
    assert empty[0].shape == (0, 2) and empty[1].shape == (0,)


@pytest.mark.parametrize("distance", laplacian.MESHLP_DISTANCES)
def test_meshlp_assembly_is_scipys_sparse_expression_bit_for_bit(distance):
    # S = (diag(A K a) - A K A) / (4 pi t^2) assembled entrywise must be the number scipy's sparse
    # products give, entry for entry, with an unreferenced (zero-mass) vertex whose zeros are dropped.
    import scipy.sparse as sp

    from shrecbench.testing.shapes import lumpy_sphere

    mesh = lumpy_sphere(2, seed=1)
    vertices = np.vstack([mesh.vertices, [[0.0, 0.0, 0.0]]])  # the last vertex is in no face
    faces = mesh.faces
    t = laplacian.meshlp_time(vertices, faces, 2.0)
    stiffness, mass = laplacian.meshlp_stiffness(vertices, faces, t, 3.0, distance)
    a = mass.diagonal()
    d2 = laplacian._meshlp_squared_distances(vertices, faces, 3.0 * np.sqrt(4.0 * t), distance, None)
    kernel = sp.csr_matrix((np.exp(-d2.data / (4.0 * t)), d2.indices, d2.indptr), shape=d2.shape)
    weighted = sp.diags(a) @ kernel @ sp.diags(a)
    want = (sp.diags(np.asarray(weighted.sum(axis=1)).ravel()) - weighted) / (4.0 * np.pi * t * t)
    want = sp.csr_matrix(want)
    want.sort_indices()
    assert stiffness.has_sorted_indices and stiffness.nnz == want.nnz > 20 * vertices.shape[0]
    np.testing.assert_array_equal(stiffness.indptr, want.indptr)
    np.testing.assert_array_equal(stiffness.indices, want.indices)
    np.testing.assert_array_equal(stiffness.data, want.data)
    assert stiffness[-1].nnz == 0  # the unreferenced vertex interacts with nothing
