"""Fast-marching local geodesics (MeshLP's default distances) against closed forms and exact MMP."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

from shrecbench.core import MeshError, ShapeContext
from shrecbench.core.geometry import laplacian
from shrecbench.core.geometry.fast_marching import intrinsic_delaunay, local_fast_marching_distances
from shrecbench.testing.shapes import grid_plane


def pairs_of(matrix: sp.csr_matrix) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    coo = sp.triu(matrix, k=1).tocoo()
    return coo.row, coo.col, coo.data


def assert_exact_away_from_the_cutoff(values: np.ndarray, exact: np.ndarray, radius: float) -> None:
    """Exact (to round-off) below 0.8 of the radius; within 0.1% near it, where the update a vertex
    needs may come through a vertex beyond the radius, which the propagation never expands."""
    inner = exact <= 0.8 * radius
    assert inner.sum() > 0.3 * inner.size
    np.testing.assert_allclose(values[inner], exact[inner], rtol=1e-9)
    np.testing.assert_allclose(values[~inner], exact[~inner], rtol=1e-3)
    assert (values >= exact * (1 - 1e-9)).all()  # never shorter than the straight line


def prism(sides: int = 40, rows: int = 12, radius: float = 1.0, height: float = 1.5):
    """A polyhedral cylinder (no caps) and the positions of its vertices on the unrolled strip.

    Each strip between two neighbouring vertical edges is a flat rectangle of width
    ``2 radius sin(pi / sides)``, so the surface unrolls isometrically onto a periodic plane strip.
    """
    theta = 2 * np.pi * np.arange(sides) / sides
    z = np.linspace(0.0, height, rows)
    k, j = np.meshgrid(np.arange(sides), np.arange(rows), indexing="ij")
    vertices = np.column_stack([radius * np.cos(theta[k.ravel()]), radius * np.sin(theta[k.ravel()]), z[j.ravel()]])
    index = k * rows + j
    a, b = index[:, :-1], index[:, 1:]
    c, d = np.roll(index, -1, axis=0)[:, :-1], np.roll(index, -1, axis=0)[:, 1:]
    faces = np.concatenate([np.column_stack([a.ravel(), c.ravel(), d.ravel()]),
                            np.column_stack([a.ravel(), d.ravel(), b.ravel()])])
    chord = 2 * radius * np.sin(np.pi / sides)
    unrolled = np.column_stack([k.ravel() * chord, z[j.ravel()]])
    return vertices, faces, unrolled, sides * chord


def test_distances_on_a_plane_are_the_straight_lines():
    # A flat, convex patch of a jittered, stretched grid (many obtuse triangles): every geodesic is
    # the straight segment, and the unfolded point-source update reproduces it exactly.
    mesh = grid_plane(24, jitter=0.25, seed=3)
    vertices = mesh.vertices * np.array([3.0, 1.0, 1.0])
    a, b, c = (vertices[mesh.faces[:, i]] for i in range(3))
    assert (np.cross(b - a, c - a)[:, 2] > 0).all()  # no face folded over: the patch is flat and convex
    radius = 0.3
    distances = local_fast_marching_distances(vertices, mesh.faces, radius)
    rows, cols, values = pairs_of(distances)
    straight = np.linalg.norm(vertices[rows] - vertices[cols], axis=1)
    assert_exact_away_from_the_cutoff(values, straight, radius)
    expected = {(i, j) for i, j in zip(*np.nonzero(np.triu(np.linalg.norm(
        vertices[:, None] - vertices[None], axis=2) <= radius, k=1)))}
    assert set(zip(rows.tolist(), cols.tolist())) == expected


def test_distances_on_a_cylinder_are_the_unrolled_straight_lines():
    # Curved in space, developable: the closed form is the straight line on the unrolled strip
    # (the shorter way round), which the chord through space is not.
    vertices, faces, unrolled, circumference = prism()
    radius = 0.6
    distances = local_fast_marching_distances(vertices, faces, radius)
    rows, cols, values = pairs_of(distances)
    du = np.abs(unrolled[rows, 0] - unrolled[cols, 0])
    du = np.minimum(du, circumference - du)
    exact = np.hypot(du, unrolled[rows, 1] - unrolled[cols, 1])
    assert_exact_away_from_the_cutoff(values, exact, radius)
    chord = np.linalg.norm(vertices[rows] - vertices[cols], axis=1)
    assert (exact - chord).max() > 1e-3  # the test can tell a geodesic from a chord
    assert np.sum(exact <= radius * (1 - 1e-9)) <= values.size <= np.sum(exact <= radius * (1 + 1e-9))


def test_distances_on_a_curved_surface_follow_exact_mmp(sphere4):
    # Against an independent implementation of the exact polyhedral distance (gdist, MMP).
    radius = 0.35
    fast = local_fast_marching_distances(sphere4.vertices, sphere4.faces, radius)
    exact = laplacian.local_geodesic_distances(sphere4.vertices, sphere4.faces, radius)
    both = (fast > 0).multiply(exact > 0).tocoo()
    relative = np.asarray(fast[both.row, both.col]).ravel() / np.asarray(exact[both.row, both.col]).ravel() - 1
    assert np.median(np.abs(relative)) < 0.003
    assert np.abs(relative).max() < 0.05
    changed = (fast > 0).sum() + (exact > 0).sum() - 2 * both.nnz
    assert changed / (exact > 0).sum() < 0.02
    assert (fast != fast.T).nnz == 0


def test_compiled_and_plain_python_propagations_agree():
    mesh = grid_plane(9, jitter=0.3, seed=1)
    vertices = mesh.vertices + np.column_stack([np.zeros((81, 2)), 0.1 * np.sin(5 * mesh.vertices[:, 0])])
    plain = local_fast_marching_distances(vertices, mesh.faces, 0.4, backend="scipy")
    compiled = local_fast_marching_distances(vertices, mesh.faces, 0.4, backend="numba")
    assert plain.nnz == compiled.nnz > 0
    np.testing.assert_allclose(plain.toarray(), compiled.toarray(), rtol=1e-12, atol=0)


def igl_obtuse_share(vertices: np.ndarray, faces: np.ndarray) -> float:
    """Share of the input's triangles with an obtuse angle."""
    edge = np.stack([np.linalg.norm(vertices[faces[:, (c + 1) % 3]] - vertices[faces[:, (c + 2) % 3]], axis=1)
                     for c in range(3)], axis=1) ** 2
    return float(np.mean(2 * edge.max(axis=1) > edge.sum(axis=1)))


def test_intrinsic_delaunay_keeps_the_surface_and_removes_obtuse_angles_it_can():
    vertices, faces = grid_plane(12, jitter=0.25, seed=5).vertices, grid_plane(12, jitter=0.25, seed=5).faces
    new_faces, lengths, _ = intrinsic_delaunay(vertices, faces)
    assert new_faces.shape == faces.shape
    # every new edge of a flat patch is a straight segment between its two vertices
    for corner in range(3):
        a, b = new_faces[:, (corner + 1) % 3], new_faces[:, (corner + 2) % 3]
        np.testing.assert_allclose(lengths[:, corner], np.linalg.norm(vertices[a] - vertices[b], axis=1), rtol=1e-9)
    a, b, c = lengths[:, 0], lengths[:, 1], lengths[:, 2]
    heron = 0.25 * np.sqrt(np.maximum((a + b + c) * (-a + b + c) * (a - b + c) * (a + b - c), 0.0))
    assert heron.sum() == pytest.approx(1.0, rel=1e-9)
    # Delaunay: across every interior edge the two opposite angles sum to at most pi
    _, _, twin = intrinsic_delaunay(vertices, faces)
    cosine = (lengths[:, [1, 2, 0]] ** 2 + lengths[:, [2, 0, 1]] ** 2 - lengths**2) / (
        2 * lengths[:, [1, 2, 0]] * lengths[:, [2, 0, 1]])
    angle = np.arccos(np.clip(cosine, -1, 1)).ravel()  # angle[3 f + c] at corner c, opposite edge c
    inner = np.flatnonzero(twin >= 0)
    assert np.all(angle[inner] + angle[twin[inner]] <= np.pi + 1e-9)
    before = igl_obtuse_share(vertices, faces)
    assert np.mean(angle.reshape(-1, 3).max(axis=1) > np.pi / 2) <= before


def test_a_nonmanifold_mesh_is_refused_with_its_name():
    vertices = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1]], dtype=float)
    faces = np.array([[0, 1, 2], [0, 1, 3], [0, 1, 4]])
    with pytest.raises(MeshError, match="fin.off.*manifold"):
        local_fast_marching_distances(vertices, faces, 1.0, name="fin.off")


@pytest.mark.slow
def test_meshlp_on_a_simplified_tosca_shape_stays_within_the_stated_tolerances(cat0):
    # Issue 20's validation on the mesh MeshLP sees (cat0 simplified to 10,000 vertices, area 1):
    # distances against exact MMP, the first 20 nonzero eigenvalues within 1.5% of the exact
    # operator's, and the same HK2 point count (docs/performance.md, "Fast marching").
    from shrecbench.core import default_registry
    from shrecbench.plugins.heat_kernel.keys import HeatKernelSetup

    ctx = ShapeContext(cat0)
    setup = HeatKernelSetup()
    simplified = setup.shape(ctx)
    v, f = simplified.mesh.vertices, simplified.mesh.faces
    radius = 3.0 * np.sqrt(4.0 * laplacian.meshlp_time(v, f))
    fast = local_fast_marching_distances(v, f, radius)
    exact = laplacian.local_geodesic_distances(v, f, radius)
    both = (fast > 0).multiply(exact > 0).tocoo()
    relative = np.asarray(fast[both.row, both.col]).ravel() / np.asarray(exact[both.row, both.col]).ravel() - 1
    assert np.median(np.abs(relative)) < 0.003
    assert ((fast > 0).sum() + (exact > 0).sum() - 2 * both.nnz) / (exact > 0).sum() < 0.02
    values = {d: simplified.context.eigenpairs("meshlp", 21, 1.0, 3.0, d).values[1:] for d in ("exact", "fast-marching")}
    assert np.abs(values["fast-marching"] / values["exact"] - 1).max() < 0.015
    registry = default_registry()
    counts = {d: registry.create("detector", "HK2", {"meshlp_distance": d}).detect(cat0, ctx).size
              for d in ("exact", "fast-marching")}
    assert counts["exact"] == counts["fast-marching"] > 0


def _previous():  # type: ignore[no-untyped-def]
    """The kernels before the indexed heap and the linear symmetrisation (benchmarks/hk1_previous.py)."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "benchmarks" / "hk1_previous.py"
    spec = importlib.util.spec_from_file_location("hk1_previous", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _bumpy_grid(n: int = 14, seed: int = 2):  # type: ignore[no-untyped-def]
    mesh = grid_plane(n, jitter=0.3, seed=seed)
    v = mesh.vertices + np.column_stack([np.zeros((n * n, 2)), 0.15 * np.sin(4 * mesh.vertices[:, 0]) *
                                         np.cos(3 * mesh.vertices[:, 1])])
    return v, mesh.faces


@pytest.mark.parametrize("backend", ["numba", "scipy"])
def test_the_indexed_heap_gives_the_previous_distances_bit_for_bit(backend):
    # The decrease-key heap pops what the previous heapq of (distance, vertex) tuples popped and
    # the linear symmetrisation keeps the same pairs at the same means: the same matrix, exactly,
    # on obtuse-rich meshes (a jittered, curved grid; a lumpy sphere) where label correction acts.
    from shrecbench.testing.shapes import lumpy_sphere

    previous = _previous()
    sphere = lumpy_sphere(2, seed=4)
    for vertices, faces, radius in (_bumpy_grid() + (0.35,), (sphere.vertices, sphere.faces, 0.6)):
        now = local_fast_marching_distances(vertices, faces, radius, backend=backend)
        before = previous.local_fast_marching_distances(vertices, faces, radius, backend=backend)
        before.sort_indices()
        assert now.nnz == before.nnz > 10 * vertices.shape[0]
        np.testing.assert_array_equal(now.indptr, before.indptr)
        np.testing.assert_array_equal(now.indices, before.indices)
        np.testing.assert_array_equal(now.data, before.data)


def test_mutual_distances_keep_the_pairs_both_directions_reached_at_their_mean():
    # Against scipy's one_way.multiply(one_way.T > 0), then (both + both.T) / 2, on random one-way
    # rows: some pairs reached one way only, some at distance zero.
    from shrecbench.core.geometry import fast_marching_compiled
    from shrecbench.core.geometry.fast_marching import fast_marching_kernels

    rng = np.random.default_rng(7)
    n = 60
    dense = rng.uniform(0.1, 1.0, (n, n)) * (rng.uniform(size=(n, n)) < 0.3)
    dense[rng.uniform(size=(n, n)) < 0.02] = 0.0
    np.fill_diagonal(dense, 0.0)
    one_way = sp.csr_matrix(dense)
    zeros = rng.choice(one_way.nnz, 5, replace=False)
    one_way.data[zeros] = 0.0  # explicit zeros: reached at distance 0
    for kernels in (fast_marching_kernels(), fast_marching_compiled):
        indptr, indices, data = kernels.mutual_distances(one_way.indptr.astype(np.int64),
                                                         one_way.indices.astype(np.int64), one_way.data)
        got = sp.csr_matrix((data, indices, indptr), shape=(n, n))
        both = one_way.multiply(one_way.T > 0)
        want = sp.csr_matrix(0.5 * (both + both.T))
        want.sort_indices()
        assert got.has_sorted_indices and (got != got.T).nnz == 0
        np.testing.assert_array_equal(got.indptr, want.indptr)
        np.testing.assert_array_equal(got.indices, want.indices)
        np.testing.assert_array_equal(got.data, want.data)


@pytest.mark.slow
def test_the_meshlp_operator_of_a_simplified_tosca_shape_is_the_previous_one_bit_for_bit(cat0):
    from shrecbench.plugins.heat_kernel.keys import HeatKernelSetup

    simplified = HeatKernelSetup().shape(ShapeContext(cat0)).mesh
    v, f = simplified.vertices, simplified.faces
    t = laplacian.meshlp_time(v, f)
    now, mass = laplacian.meshlp_stiffness(v, f, t)
    before, before_mass = _previous().previous_meshlp_stiffness(v, f, t)
    before.sort_indices()
    assert now.nnz == before.nnz > 150 * v.shape[0]
    np.testing.assert_array_equal(now.indices, before.indices)
    np.testing.assert_array_equal(now.data, before.data)
    assert (mass != before_mass).nnz == 0
