"""Salient points (Castellani et al. 2008): kernels against brute force and closed forms, detector properties."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
from scipy.spatial import cKDTree
from scipy.spatial.distance import cdist

from shrecbench.core import Mesh, ShapeContext, default_registry
from shrecbench.plugins.salient import kernels
from shrecbench.core.geometry import neighbours
from shrecbench.plugins.salient.keys import InhibitedSaliency, ScaleMaps
from shrecbench.testing import check_plugin, icosphere


def path_adjacency(n: int) -> sp.csr_matrix:
    """Adjacency of the path graph 0 - 1 - ... - n-1."""
    i = np.arange(n - 1)
    return sp.csr_matrix((np.ones(2 * (n - 1)), (np.r_[i, i + 1], np.r_[i + 1, i])), shape=(n, n))


def bumpy_sphere(subdivisions: int = 4, height: float = 0.15, width: float = 0.08):
    """A unit icosphere with four sharp Gaussian bumps; returns the mesh and the bump-tip vertices."""
    sphere = icosphere(subdivisions)
    directions = np.array([[1, 0, 0], [0, 1, 0], [0, 0, 1], [-1, -1, -1]], dtype=float)
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    angles = np.arccos(np.clip(sphere.vertices @ directions.T, -1, 1))
    radius = 1 + height * np.exp(-(angles**2) / (2 * width**2)).sum(axis=1)
    mesh = Mesh.from_arrays(sphere.vertices * radius[:, None], sphere.faces, name="bumpy")
    return mesh, np.argmin(angles, axis=0)


@pytest.fixture(params=["numba", "scipy"])
def backend(request):
    """Run a kernel test with the compiled ball kernels (skipped without numba) and the scipy path."""
    if request.param == "numba":
        pytest.importorskip("numba")
    return request.param


# -- Gaussian filtering and DoG maps -------------------------------------------------------------


@pytest.mark.parametrize("coarse_grid", [False, True])
def test_gaussian_filter_matches_brute_force(backend, coarse_grid, monkeypatch):
    """Against a dense distance matrix. The scipy path gets a tiny pair budget (many chunks); the
    compiled one, with ``coarse_grid``, a cell limit that forces cells larger than the radius."""
    if coarse_grid:
        monkeypatch.setattr(kernels, "MAX_GRID_CELLS", 8)
    rng = np.random.default_rng(0)
    points = rng.normal(size=(400, 3))
    sigmas = [0.4, 0.1, 0.25]  # unsorted on purpose
    got = kernels.gaussian_filter_positions(points, sigmas, support=2.5, budget=500, backend=backend)
    d2 = cdist(points, points, "sqeuclidean")
    for index, sigma in enumerate(sigmas):
        w = np.exp(-d2 / (2 * sigma**2)) * (d2 <= (2.5 * sigma) ** 2)
        expected = (w @ points) / w.sum(axis=1, keepdims=True)
        np.testing.assert_allclose(got[index], expected, rtol=0, atol=(1e-12 if backend == "numba" else 1e-6) * sigma)


@pytest.mark.parametrize("support", [0.5, 2.5, 6.0])
def test_compiled_exponential_matches_the_library(support):
    """The compiled filters' vectorized ``exp(-y)`` (a Taylor polynomial of ``y / 2^m``, squared
    ``m`` times) against numpy's over the whole range a filter of this support asks for."""
    compiled = pytest.importorskip("shrecbench.plugins.salient.compiled")
    limit = support**2 / 2
    squarings = compiled.halvings(limit)
    assert limit / 2**squarings <= compiled.EXP_RANGE < 2 * limit / 2**squarings or squarings == 0
    y = np.r_[np.linspace(0, limit, 20001), np.random.default_rng(5).uniform(0, limit, 20000)]
    w = np.empty_like(y)
    compiled.weights(y, y.size, 1.0, squarings, w)
    np.testing.assert_allclose(w, np.exp(-y), rtol=2e-15 * 2**squarings, atol=0)


def test_radius_table_is_a_lower_bound_of_the_innermost_radius():
    compiled = pytest.importorskip("shrecbench.plugins.salient.compiled")
    radii = np.sort(np.r_[np.arange(1, 7), 2.5 * np.arange(1, 7)])
    squared = radii**2
    # Its Python form: the compiled one is only called from the kernels (called directly after a
    # kernel loaded it from numba's cache, numba raises "'descr' is NULL", numba issue 6130's kind).
    lut = compiled.radius_lut.py_func(squared)
    d2 = np.r_[squared, np.nextafter(squared, 0), np.random.default_rng(6).uniform(0, squared[-1], 100000)]
    d2 = d2[d2 <= squared[-1]]
    start = lut[np.minimum((d2 * (compiled.LUT_BINS / squared[-1])).astype(int), compiled.LUT_BINS + 1)]
    inner = np.searchsorted(squared, d2, side="left")  # the smallest radius with d2 <= radius^2
    assert np.all(start <= inner)
    assert np.mean(inner - start) < 0.1  # the table saves the search, not only bounds it


def _ordered_sums_reference(points, radii, scales, squarings, weights):
    """The documented order of the compiled Gaussian sums, in plain Python floats: for point ``p``
    and radius ``r`` (from zero) its earlier neighbours ``q < p`` in turn, then ``p`` itself, then
    the sum (from zero) of its later neighbours sorted by their innermost radius, then by ``q``."""
    n, size = points.shape[0], radii.size
    squared = radii * radii
    diff = points[None, :, :] - points[:, None, :]
    d2 = diff[:, :, 0] * diff[:, :, 0] + diff[:, :, 1] * diff[:, :, 1] + diff[:, :, 2] * diff[:, :, 2]
    inner = np.searchsorted(squared, d2, side="left")  # the smallest radius with d2 <= radius^2
    w = np.zeros((size, n, n))
    for r in range(size):  # the compiled exponential, run as Python (IEEE float64, no fusion)
        flat = np.ascontiguousarray(d2.ravel())
        out = np.empty_like(flat)
        weights(flat, flat.size, -scales[r], squarings, out)
        w[r] = out.reshape(n, n)
    homogeneous = np.column_stack([points, np.ones(n)]).tolist()
    sums = np.zeros((size, n, 4))
    for p in range(n):
        later = sorted((int(inner[p, q]), q) for q in range(p + 1, n) if inner[p, q] < size)
        for r in range(size):
            for c in range(4):
                acc = 0.0
                for q in range(p):
                    if inner[q, p] <= r:
                        acc += float(w[r, q, p]) * homogeneous[q][c]
                acc += homogeneous[p][c]
                terms = [float(w[r, p, q]) * homogeneous[q][c] for k, q in later if k <= r]
                if terms:
                    tail = 0.0
                    for term in terms:
                        tail += term
                    acc += tail
                sums[r, p, c] = acc
    return sums


def test_compiled_sums_follow_the_documented_order_bit_for_bit():
    """The compiled Gaussian sums are those of a fixed summation order that depends on the grid
    order alone (no reassociation, no fused multiply-add): bit for bit equal to that order summed
    in Python floats. This is what keeps the salient points of mirror-symmetric shapes, whose ties
    round-off decides, the same on every machine."""
    compiled = pytest.importorskip("shrecbench.plugins.salient.compiled")
    rng = np.random.default_rng(11)
    points = rng.normal(size=(90, 3))
    radii = np.array([0.5, 0.9, 1.4])
    sigmas = radii / 2.5
    scales = -0.5 / sigmas**2
    squarings = compiled.halvings(float(np.max(-scales * radii**2)))
    _, ordered, cells, dims, start, reach = kernels._grid(compiled, points, float(radii[-1]))
    got = compiled.gaussian_sums(ordered, cells, dims, start, reach, radii, scales, squarings)
    expected = _ordered_sums_reference(ordered, radii, scales, squarings, compiled.weights.py_func)
    assert np.count_nonzero(expected[:, :, 3] > 1) > 100  # most balls hold other points
    np.testing.assert_array_equal(got, expected)


def test_compiled_inhibition_counts_match_dense_distances():
    """Both counts, per map and radius (ascending, two of them equal), against a dense distance
    matrix, with many tied values (a tie dominates neither point)."""
    compiled = pytest.importorskip("shrecbench.plugins.salient.compiled")
    rng = np.random.default_rng(12)
    points = rng.uniform(size=(400, 3))
    radii = np.array([0.05, 0.11, 0.11, 0.2])
    _, ordered, cells, dims, start, reach = kernels._grid(compiled, points, float(radii[-1]))
    maps = np.ascontiguousarray(rng.integers(0, 5, size=(radii.size, 400)).astype(float))
    below, total = compiled.inhibition_counts(ordered, cells, dims, start, reach, radii, maps)
    d2 = cdist(ordered, ordered, "sqeuclidean")
    for r, radius in enumerate(radii):
        inside = (d2 <= radius**2) & ~np.eye(400, dtype=bool)
        np.testing.assert_array_equal(total[r], inside.sum(axis=1))
        np.testing.assert_array_equal(below[r], (inside & (maps[r][None, :] < maps[r][:, None])).sum(axis=1))
    assert total[-1].mean() > 5  # balls of several points


@pytest.mark.parametrize("support", [1.0, 6.0])
def test_gaussian_filter_of_other_supports_matches_brute_force(backend, support):
    """Supports whose exponentials take no squaring (1) and five (6, exp down to e^-18)."""
    points = np.random.default_rng(7).normal(size=(300, 3))
    sigmas = [0.3, 0.12]
    got = kernels.gaussian_filter_positions(points, sigmas, support=support, backend=backend)
    d2 = cdist(points, points, "sqeuclidean")
    for index, sigma in enumerate(sigmas):
        w = np.exp(-d2 / (2 * sigma**2)) * (d2 <= (support * sigma) ** 2)
        expected = (w @ points) / w.sum(axis=1, keepdims=True)
        np.testing.assert_allclose(got[index], expected, rtol=0, atol=(1e-12 if backend == "numba" else 1e-6) * sigma)


def test_ball_kernel_backends_are_checked():
    with pytest.raises(ValueError, match="backend"):
        kernels.gaussian_filter_positions(np.eye(3), [0.1], backend="cython")


def test_without_numba_auto_falls_back_and_numba_is_an_error(no_numba):
    points = np.eye(3)
    with pytest.raises(ImportError, match="numba"):
        kernels.gaussian_filter_positions(points, [0.1], backend="numba")
    np.testing.assert_allclose(kernels.gaussian_filter_positions(points, [0.1]), points[None])


def test_chunked_ball_queries_match_scipy_pairs():
    rng = np.random.default_rng(2)
    points = rng.uniform(size=(300, 3))
    tree = cKDTree(points)
    expected = {tuple(p) for p in tree.query_pairs(0.2, output_type="ndarray")}
    half = set()
    for chunk, local, cols, _ in neighbours.half_ball_chunks(tree, 0.2, budget=300):
        half.update((min(i, j), max(i, j)) for i, j in zip(chunk[local], cols))
    assert half == expected  # every unordered pair of distinct points once
    full = []
    for chunk, local, cols, _ in neighbours.ball_chunks(tree, 0.2, budget=300):
        full += list(zip(chunk[local], cols))
    assert len(full) == len(set(full)) == 2 * len(expected) + points.shape[0]  # both ways, and each point itself


def test_dog_maps_are_the_projected_difference_of_filters(backend):
    rng = np.random.default_rng(4)
    points = rng.normal(size=(300, 3))
    normals = points / np.linalg.norm(points, axis=1, keepdims=True)
    sigmas = 0.05 * np.arange(1, 7)
    maps = kernels.dog_scale_maps(points, normals, sigmas, k=2.5, support=2.5, backend=backend)
    fine = kernels.gaussian_filter_positions(points, sigmas, backend=backend)
    coarse = kernels.gaussian_filter_positions(points, 2.5 * sigmas, backend=backend)
    np.testing.assert_allclose(maps, np.einsum("snd,nd->sn", fine - coarse, normals), atol=1e-12)


def test_isolated_vertex_is_its_own_filter(backend):
    points = np.array([[0.0, 0, 0], [10.0, 0, 0], [10.1, 0, 0]])
    got = kernels.gaussian_filter_positions(points, [0.01, 0.1], backend=backend)
    np.testing.assert_allclose(got[0], points)  # nothing else within 2.5 * 0.01
    assert got[1][0].tolist() == [0.0, 0.0, 0.0]
    w = np.exp(-0.5)  # the other point is one sigma away
    np.testing.assert_allclose(got[1][1], [(10.0 + 10.1 * w) / (1 + w), 0, 0])


def test_dog_maps_of_a_sphere_are_constant_and_match_the_closed_form(sphere4, backend):
    """On a sphere of radius R sampled uniformly, the truncated Gaussian mean within rho = 2.5 sigma
    sits at R - C sigma^2 / R along the normal, C = (1 - e^-a (1 + a)) / (1 - e^-a), a = 2.5^2 / 2,
    so X_s = C (k^2 - 1) sigma_s^2 / R at every vertex."""
    ctx = ShapeContext(sphere4)
    sigmas = np.array([0.05, 0.08, 0.12])
    maps = kernels.dog_scale_maps(sphere4.vertices, ctx.vertex_normals, sigmas, k=2.5, support=2.5, backend=backend)
    a = 2.5**2 / 2
    c = (1 - np.exp(-a) * (1 + a)) / (1 - np.exp(-a))
    expected = c * (2.5**2 - 1) * sigmas**2
    for s in range(sigmas.size):
        assert abs(maps[s].mean() / expected[s] - 1) < 0.02
        # The icosphere's sampling density varies by a few percent: that is the discretization.
        assert maps[s].std() / maps[s].mean() < 0.08
        assert maps[s].min() > 0.8 * expected[s] and maps[s].max() < 1.2 * expected[s]


def test_dog_maps_are_rigid_motion_invariant():
    mesh, _ = bumpy_sphere(3)
    ctx = ShapeContext(mesh)
    rotation, _ = np.linalg.qr(np.random.default_rng(1).normal(size=(3, 3)))
    moved = mesh.with_vertices(mesh.vertices @ rotation.T + [3.0, -2.0, 5.0])
    sigmas = [0.05, 0.1]
    before = kernels.dog_scale_maps(mesh.vertices, ctx.vertex_normals, sigmas)
    after = kernels.dog_scale_maps(moved.vertices, ShapeContext(moved).vertex_normals, sigmas)
    np.testing.assert_allclose(after, before, atol=1e-9)


# -- normalization, inhibition, suppression --------------------------------------------------------


def test_itti_normalization_by_hand():
    values = np.array([2.0, 4.0, 2.0, 3.0, 2.0, 2.5, 2.0])  # range [2, 4] -> [0, 1]
    scaled = (values - 2) / 2
    # Local maxima of the path: 1 (1.0, global), 3 (0.5), 5 (0.25); mean of the others 0.375.
    expected = scaled * (1 - 0.375) ** 2
    np.testing.assert_allclose(kernels.itti_normalize(values, path_adjacency(7)), expected)
    doubled = kernels.itti_normalize(values, path_adjacency(7), value_range=2.0)
    np.testing.assert_allclose(doubled, 2 * scaled * (2 - 0.75) ** 2)
    assert not kernels.itti_normalize(np.full(5, 3.0), path_adjacency(5)).any()


def test_inhibition_keeps_values_above_the_fraction_of_their_ball(backend):
    points = np.column_stack([np.arange(7.0), np.zeros(7), np.zeros(7)])  # unit spacing on a line
    values = np.array([1.0, 5.0, 2.0, 3.0, 2.5, 0.5, 4.0])
    tree = cKDTree(points)
    got = kernels.inhibit(values[None], tree, [2.0], fraction=0.75, backend=backend)[0]
    # Ball of radius 2 = up to two neighbours on each side; keep if above >= 75% of them.
    keep = []
    for i in range(7):
        others = [values[j] for j in range(max(0, i - 2), min(7, i + 3)) if j != i]
        keep.append(np.mean([values[i] > v for v in others]) >= 0.75)
    np.testing.assert_array_equal(got, np.where(keep, values, 0))
    assert got[1] == 5.0 and got[0] == 0.0 and got[6] == 4.0


def test_inhibition_counts_ring_neighbours_outside_the_ball(backend):
    points = np.array([[0.0, 0, 0], [1.0, 0, 0], [2.0, 0, 0]])
    values = np.array([[1.0, 2.0, 3.0]])
    tree = cKDTree(points)
    alone = kernels.inhibit(values, tree, [0.5], fraction=0.85, backend=backend)  # nobody within 0.5: all kept
    np.testing.assert_array_equal(alone, values)
    ringed = kernels.inhibit(values, tree, [0.5], fraction=0.85, adjacency=path_adjacency(3), backend=backend)
    np.testing.assert_array_equal(ringed, [[0.0, 0.0, 3.0]])


def test_a_zero_inhibition_radius_leaves_only_the_ring(backend):
    """``inhibition_support = 0`` is allowed: the ball holds no other vertex, so the 1-ring alone
    decides (it once hung the grid of the compiled kernels, whose cells were zero-sized)."""
    points = np.array([[0.0, 0, 0], [1.0, 0, 0], [2.0, 0, 0]])
    values = np.array([[1.0, 2.0, 3.0]])
    tree = cKDTree(points)
    np.testing.assert_array_equal(kernels.inhibit(values, tree, [0.0], fraction=0.85, backend=backend), values)
    ringed = kernels.inhibit(values, tree, [0.0], fraction=0.85, adjacency=path_adjacency(3), backend=backend)
    np.testing.assert_array_equal(ringed, [[0.0, 0.0, 3.0]])


def test_inhibition_of_several_maps_matches_brute_force(backend):
    """Several maps, each with its own radius (unsorted), values with ties, against dense distances."""
    rng = np.random.default_rng(8)
    points = rng.uniform(size=(500, 3))
    maps = rng.integers(0, 6, size=(3, 500)).astype(float)  # many ties: equal values dominate nobody
    radii = [0.2, 0.08, 0.14]
    got = kernels.inhibit(maps, cKDTree(points), radii, fraction=0.6, backend=backend)
    d2 = cdist(points, points, "sqeuclidean")
    for index, radius in enumerate(radii):
        inside = (d2 <= radius**2) & ~np.eye(500, dtype=bool)
        below = (inside & (maps[index][None, :] < maps[index][:, None])).sum(axis=1)
        keep = below >= 0.6 * inside.sum(axis=1)
        np.testing.assert_array_equal(got[index], np.where(keep, maps[index], 0.0))


def test_component_suppression_keeps_one_maximum_per_nonzero_region_above_threshold():
    values = np.array([0, 1.0, 3.0, 2.0, 0, 0, 9.0, 0, 2.5, 2.0, 0, 0.5])
    path = path_adjacency(values.size)
    got = kernels.non_maximum_suppression(values, path, threshold=0.25, neighbourhood="component")
    # Components {1,2,3} max 3 at 2; {6} max 9; {8,9} max 2.5; {11} 0.5 < 0.25 * 9.
    np.testing.assert_array_equal(got, [2, 6, 8])
    rings = kernels.non_maximum_suppression(values, path, threshold=0.1, neighbourhood="ring")
    np.testing.assert_array_equal(rings, [2, 6, 8])  # 11 (0.5) is below 0.1 * 9 = 0.9
    assert kernels.non_maximum_suppression(np.zeros(4), path_adjacency(4)).size == 0


# -- the detector ---------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["SP1", "SP2", "SP3"])
def test_salient_points_include_the_bump_tips(name):
    mesh, tips = bumpy_sphere(4)
    ctx = ShapeContext(mesh)
    points = default_registry().create("detector", name).detect(mesh, ctx)
    distance = cdist(mesh.vertices[tips], mesh.vertices[points]).min(axis=1)
    assert np.all(distance <= 1.5 * ctx.mean_edge_length), distance
    if name == "SP1":
        assert points.size <= 2 * tips.size  # the sphere itself is not salient


def test_settings_share_the_scale_maps_and_are_presets():
    registry = default_registry()
    thresholds = [registry.get("detector", n).defaults()["threshold"] for n in ("SP1", "SP2", "SP3")]
    assert thresholds == sorted(thresholds, reverse=True) and thresholds[0] == 0.3
    mesh, _ = bumpy_sphere(3)
    ctx = ShapeContext(mesh)
    counts = [registry.create("detector", n).detect(mesh, ctx).size for n in ("SP1", "SP2", "SP3")]
    assert ctx.computed["ScaleMaps"] == 1 and ctx.computed["InhibitedSaliency"] == 1
    assert counts == sorted(counts)


def test_signed_and_absolute_projections_agree_on_a_convex_sphere(sphere4):
    ctx = ShapeContext(sphere4)
    signed = ctx.get(InhibitedSaliency(projection="signed"))
    absolute = ctx.get(InhibitedSaliency(projection="absolute"))
    maps = ctx.get(ScaleMaps())
    assert np.all(maps >= 0)  # DoG of a convex sphere is outward everywhere: the two agree
    np.testing.assert_allclose(signed, absolute)


def test_conformance():
    check_plugin("detector", "SP1", bumpy_sphere(3)[0])


@pytest.mark.slow
def test_tosca_cat_counts_grow_from_sp1_to_sp3(cat0):
    ctx = ShapeContext(cat0)
    counts = [default_registry().create("detector", n).detect(cat0, ctx).size for n in ("SP1", "SP2", "SP3")]
    assert counts[0] < counts[1] < counts[2]
    assert 20 <= counts[0] <= 300 and counts[2] <= 1500
