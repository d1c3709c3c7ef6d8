"""Harris 3D (H1-3) against independent references: quadrature, analytic quadrics and curvatures,
per-vertex least squares, breadth-first search, a sequential greedy scan, the paper's counts."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from scipy.sparse.csgraph import shortest_path
from scipy.spatial.transform import Rotation

from shrecbench.core import Mesh, ShapeContext, default_registry, read_mesh
from shrecbench.plugins.harris3d import kernels
from shrecbench.plugins.harris3d.keys import LocalQuadrics
from shrecbench.testing import check_plugin, grid_plane, icosphere

SETTINGS = ("harris3d", "H1", "H2", "H3")


def graph_mesh(n: int, size: float, height, jitter: float = 0.0, seed: int = 0) -> Mesh:
    """A grid over [-size/2, size/2]^2 lifted onto z = height(x, y)."""
    plane = grid_plane(n, size, jitter=jitter, seed=seed)
    xy = plane.vertices[:, :2] - size / 2
    return Mesh.from_arrays(np.column_stack([xy, height(xy[:, 0], xy[:, 1])]), plane.faces, name="graph")


def bumpy_sphere(subdivisions: int = 4) -> Mesh:
    """An icosphere with a smooth, asymmetric radial bump field (features with a clear ranking)."""
    sphere = icosphere(subdivisions)
    v = sphere.vertices
    x, y, z = v.T
    radius = 1 + 0.15 * np.sin(3 * x + 1) * np.cos(2 * y + 0.5) + 0.1 * z**3 + 0.05 * x * y
    return sphere.with_vertices(v * radius[:, None], name="bumpy")


def harris(mesh: Mesh, ctx: ShapeContext | None = None, **params) -> np.ndarray:
    detector = default_registry().create("detector", "harris3d", params)
    return detector.response(mesh, ctx or ShapeContext(mesh))


def fixed_ring_moments(mesh: Mesh, ctx: ShapeContext, k: int) -> kernels.NeighbourhoodMoments:
    return kernels.grow_neighbourhoods(ctx.adjacency, mesh.vertices, np.inf, k).moments


# -- closed forms -------------------------------------------------------------------------------


def test_gaussian_integrals_match_quadrature():
    """A, B, C and the window mass equal Gauss-Hermite quadrature of the paper's integrals."""
    rng = np.random.default_rng(3)
    coefficients = rng.normal(size=(20, 6))
    sigma = rng.uniform(0.2, 3.0, size=20)
    nodes, weights = np.polynomial.hermite_e.hermegauss(8)  # exact for these polynomial degrees
    A, B, C = kernels.structure_tensor(coefficients, sigma)
    for row in range(20):
        a, b, c, d, e, _ = coefficients[row]
        u, v = np.meshgrid(sigma[row] * nodes, sigma[row] * nodes, indexing="ij")
        w = np.outer(weights, weights) / (2 * np.pi)  # the unit-mass Gaussian of std sigma
        fu, fv = 2 * a * u + b * v + d, b * u + 2 * c * v + e
        assert A[row] == pytest.approx(np.sum(w * fu * fu), rel=1e-12)
        assert B[row] == pytest.approx(np.sum(w * fv * fv), rel=1e-12)
        assert C[row] == pytest.approx(np.sum(w * fu * fv), rel=1e-10, abs=1e-12)
        # SHREC'10's prefactor 1/(sqrt(2 pi) sigma) on the unnormalized window exp(-r^2 / 2 sigma^2)
        unnormalized = 2 * np.pi * sigma[row] ** 2 * np.sum(w)
        printed = unnormalized / (np.sqrt(2 * np.pi) * sigma[row])
        assert kernels.window_mass(sigma[row], "paper") == pytest.approx(printed)
    H = kernels.harris_response(A, B, C, 0.04)
    E = np.stack([np.stack([A, C], -1), np.stack([C, B], -1)], -2)
    assert H == pytest.approx(np.linalg.det(E) - 0.04 * np.trace(E, axis1=1, axis2=2) ** 2, rel=1e-9)


@pytest.mark.parametrize("k1, k2", [(1.0, 1.0), (0.8, -0.8), (1.2, 0.3)])
def test_quadric_apex_fit_and_response_are_exact(k1, k2):
    """At the apex of z = (k1 x^2 + k2 y^2) / 2 on a symmetric grid the fit is exact: gradient 0,
    Hessian eigenvalues {k1, k2}, and H = s^4 (k1^2 k2^2 - 0.04 (k1^2 + k2^2)^2), s = sigma."""
    mesh = graph_mesh(21, 0.5, lambda x, y: 0.5 * (k1 * x * x + k2 * y * y))
    apex = 21 * 10 + 10
    assert np.allclose(mesh.vertices[apex], 0)
    ctx = ShapeContext(mesh)
    fits = kernels.fit_quadrics(fixed_ring_moments(mesh, ctx, 2))
    a, b, c, d, e, _ = fits.coefficients[apex]
    assert abs(d) < 1e-12 and abs(e) < 1e-12
    hessian = np.linalg.eigvalsh([[2 * a, b], [b, 2 * c]])
    sign = np.sign(fits.frames[apex, 2, 2])  # the fitted normal may point down
    assert sorted(sign * hessian) == pytest.approx(sorted([k1, k2]), rel=1e-9)
    rings = ctx.rings(2)
    ring2 = rings.neighbours(apex)[rings.hops[rings.indptr[apex] : rings.indptr[apex + 1]] == 2]
    sigma = np.linalg.norm(mesh.vertices[ring2] - mesh.vertices[apex], axis=1).max() / 2  # d(x, R_2(x)) / 2
    response = harris(mesh, ctx, neighbourhood="rings", rings=2)[apex]
    expected = sigma**4 * (k1**2 * k2**2 - 0.04 * (k1**2 + k2**2) ** 2)
    assert response == pytest.approx(expected, rel=1e-9)


def test_fitted_hessian_matches_principal_curvatures_of_a_paraboloid():
    """Away from the apex the PCA frame is tilted; the fitted Hessian's eigenvalues approximate the
    principal curvatures 1/(R q^3) and 1/(R q) of z = r^2 / 2R (q = sqrt(1 + r^2/R^2))."""
    R = 1.0
    mesh = graph_mesh(161, 1.6, lambda x, y: (x * x + y * y) / (2 * R))
    ctx = ShapeContext(mesh)
    fits = kernels.fit_quadrics(fixed_ring_moments(mesh, ctx, 2))
    r = np.linalg.norm(mesh.vertices[:, :2], axis=1)
    inner = np.flatnonzero((r > 0.1) & (r < 0.6))
    a, b, c = fits.coefficients[inner, :3].T
    sign = np.sign(fits.frames[inner, 2, 2])
    hessian = np.stack([np.stack([2 * a, b], -1), np.stack([b, 2 * c], -1)], -2) * sign[:, None, None]
    fitted = np.linalg.eigvalsh(hessian)
    q = np.sqrt(1 + (r[inner] / R) ** 2)
    expected = np.sort(np.column_stack([1 / (R * q**3), 1 / (R * q)]), axis=1)
    assert np.abs(fitted - expected).max() < 0.02 * expected.max()


# -- batched kernels against a per-vertex reference ---------------------------------------------


def reference_quadric(local: np.ndarray) -> np.ndarray:
    """Least squares of z on (u^2, uv, v^2, u, v, 1) with lstsq, truncated for degenerate layouts."""
    radius = np.linalg.norm(local, axis=1).max()
    u, v, z = local.T / radius
    design = np.column_stack([u * u, u * v, v * v, u, v, np.ones_like(u)])
    fit = np.linalg.lstsq(design, z, rcond=None)[0]
    if np.abs(fit).max() > kernels.MAX_COEFFICIENT:
        fit = np.linalg.lstsq(design, z, rcond=np.sqrt(kernels.TRUNCATION))[0]
    return fit * np.array([1 / radius, 1 / radius, 1 / radius, 1, 1, radius])


def reference_response(vertices, neighbours, sigma, k=0.04, centre="vertex"):
    """One vertex, straightforwardly: PCA with numpy, least squares with lstsq, quadrature."""
    points = vertices[neighbours]
    _, V = np.linalg.eigh(np.cov(points.T, bias=True))
    frame = np.stack([V[:, 2], V[:, 1], V[:, 0]])
    origin = vertices[neighbours[0]] if centre == "vertex" else points.mean(axis=0)
    a, b, c, d, e, _ = reference_quadric((points - origin) @ frame.T)
    nodes, weights = np.polynomial.hermite_e.hermegauss(6)
    gu, gv = np.meshgrid(sigma * nodes, sigma * nodes, indexing="ij")
    gw = np.outer(weights, weights) / (2 * np.pi)
    fu, fv = 2 * a * gu + b * gv + d, b * gu + 2 * c * gv + e
    A, B, C = np.sum(gw * fu * fu), np.sum(gw * fv * fv), np.sum(gw * fu * fv)
    return A * B - C * C - k * (A + B) ** 2, A + B


@pytest.mark.parametrize("centre", ["vertex", "centroid"])
def test_batched_response_equals_per_vertex_reference(cat0, centre):
    ctx = ShapeContext(cat0)
    rings = ctx.rings(2)
    response = harris(cat0, ctx, neighbourhood="rings", rings=2, window_center=centre)
    _, sigma = ctx.get(LocalQuadrics("rings", 2.0, 0, centre))
    for vertex in np.random.default_rng(0).choice(cat0.n_vertices, 150, replace=False):
        expected, trace = reference_response(cat0.vertices, rings.neighbours(vertex), sigma[vertex], centre=centre)
        assert abs(response[vertex] - expected) <= 1e-7 * trace**2


def test_adaptive_response_equals_per_vertex_reference(cat0):
    ctx = ShapeContext(cat0)
    delta = 0.01 * ctx.bbox_diagonal
    rings, rho = kernels.adaptive_rings(ctx.adjacency, cat0.vertices, delta, 50)
    response = harris(cat0, ctx, neighbourhood="adaptive", delta=0.01)
    for vertex in np.random.default_rng(1).choice(cat0.n_vertices, 100, replace=False):
        expected, trace = reference_response(cat0.vertices, rings.neighbours(vertex), delta / rho[vertex])
        assert abs(response[vertex] - expected) <= 1e-7 * trace**2


def direct_moments(vertices: np.ndarray, indptr: np.ndarray, indices: np.ndarray) -> kernels.NeighbourhoodMoments:
    """Moments of CSR neighbourhoods summed straight from the offsets, each monomial x^i y^j z^k
    evaluated as a power product."""
    rows = np.repeat(np.arange(indptr.size - 1), np.diff(indptr))
    offsets = vertices[indices] - vertices[rows]
    starts = indptr[:-1]
    columns = [np.add.reduceat(offsets[:, 0] ** i * offsets[:, 1] ** j * offsets[:, 2] ** k, starts)
               for i, j, k in kernels._MONOMIALS]
    radius = np.maximum.reduceat(np.linalg.norm(offsets, axis=1), starts)
    return kernels.NeighbourhoodMoments(np.diff(indptr).astype(float), np.column_stack(columns), radius)


def assert_same_moments(fast, direct, tolerance=1e-12):
    assert np.array_equal(fast.count, direct.count)
    assert np.allclose(fast.radius, direct.radius, rtol=1e-12, atol=1e-15)
    degrees = np.array([sum(e) for e in kernels._MONOMIALS])
    scale = direct.count[:, None] * direct.radius[:, None] ** degrees  # the size of a central moment
    error = np.abs(fast.sums - direct.sums)
    assert np.all(error <= tolerance * scale + 1e-300), (error / np.where(scale > 0, scale, 1)).max()


def two_components() -> Mesh:
    """A jittered bumpy grid and, far from it, a tiny 3 x 3 grid (a component smaller than delta)."""
    big = graph_mesh(15, 1.0, lambda x, y: 0.2 * np.sin(4 * x) * y, jitter=0.3, seed=4)
    small = grid_plane(3, 0.05)
    vertices = np.vstack([big.vertices, small.vertices + [3.0, 0.0, 0.0]])
    return Mesh.from_arrays(vertices, np.vstack([big.faces, small.faces + big.n_vertices]), name="two")


@pytest.fixture(params=["numba", "scipy"])
def backend(request):
    """Run a test with the compiled kernel (skipped without numba) and with the scipy fallback."""
    if request.param == "numba":
        pytest.importorskip("numba")
    return request.param


def test_fixed_ring_moments_equal_direct_sums_over_the_context_rings(cat0, backend):
    """delta = inf gives the k-rings: the moments equal power products summed over ``ctx.rings(k)``
    (the core's breadth-first rings), rho = k and ``outer`` = d(x, R_k(x))."""
    ctx = ShapeContext(cat0)
    rings = ctx.rings(2)
    grown = kernels.grow_neighbourhoods(ctx.adjacency, cat0.vertices, np.inf, 2, backend)
    assert_same_moments(grown.moments, direct_moments(cat0.vertices, rings.indptr, rings.indices))
    assert np.all(grown.rho == 2)
    distance = np.linalg.norm(cat0.vertices[rings.indices] - cat0.vertices[rings.rows()], axis=1)
    outer = np.maximum.reduceat(np.where(rings.hops == 2, distance, 0.0), rings.indptr[:-1])
    assert np.array_equal(grown.outer, outer)


def test_adaptive_moments_equal_direct_sums_over_breadth_first_neighbourhoods(cat0, backend):
    """H1's neighbourhoods on cat0: both backends' moments equal direct sums over the rings
    :func:`kernels.adaptive_rings` lists (checked against breadth-first search below)."""
    ctx = ShapeContext(cat0)
    delta = 0.01 * ctx.bbox_diagonal
    rings, rho = kernels.adaptive_rings(ctx.adjacency, cat0.vertices, delta, 50)
    grown = kernels.grow_neighbourhoods(ctx.adjacency, cat0.vertices, delta, 50, backend)
    assert np.array_equal(grown.rho, rho) and rho.max() > 3
    assert_same_moments(grown.moments, direct_moments(cat0.vertices, rings.indptr, rings.indices))


@pytest.mark.parametrize("delta, max_k", [(0.2, 50), (0.5, 3)])
def test_adaptive_moments_on_small_components_and_capped_rings(backend, delta, max_k):
    """An exhausted component (growth stops when the rings run out) and rings capped at max_k."""
    mesh = two_components()
    ctx = ShapeContext(mesh)
    grown = kernels.grow_neighbourhoods(ctx.adjacency, mesh.vertices, delta, max_k, backend)
    rings, rho = kernels.adaptive_rings(ctx.adjacency, mesh.vertices, delta, max_k)
    assert np.array_equal(grown.rho, rho)
    assert_same_moments(grown.moments, direct_moments(mesh.vertices, rings.indptr, rings.indices))
    small = np.arange(225, 234)  # smaller than delta: growth stops when the grid is exhausted or at max_k
    hops = shortest_path(ctx.adjacency[small][:, small], unweighted=True, directed=False)
    assert np.array_equal(grown.rho[small], np.minimum(hops.max(axis=1), max_k))
    assert np.array_equal(grown.moments.count[small], (hops <= max_k).sum(axis=1))
    if max_k == 3:
        assert grown.rho.max() == 3


def test_frame_moments_equal_sums_over_rotated_points():
    """The moments the quadric fit reads in each PCA frame equal sums over the rotated points."""
    rng = np.random.default_rng(6)
    points = rng.normal(size=(5, 30, 3))
    frames = Rotation.random(5, random_state=7).as_matrix()
    sums = np.stack([(points[..., 0] ** i * points[..., 1] ** j * points[..., 2] ** k).sum(axis=1)
                     for i, j, k in kernels._MONOMIALS])  # (34, 5)
    moments = kernels._frame_moments(sums, frames)
    local = np.einsum("nij,npj->npi", frames, points)  # (u, v, z) of every point
    for (i, j, k), value in moments.items():
        expected = (local[..., 0] ** i * local[..., 1] ** j * local[..., 2] ** k).sum(axis=1)
        assert value == pytest.approx(expected, rel=1e-10, abs=1e-10)


def test_degenerate_layouts_get_a_bounded_truncated_fit():
    """Seven points on a cross (uv is nearly unobserved): plain least squares extrapolates wildly;
    the kernels fall back to the truncated (minimum-norm) fit, like lstsq with the same cut-off."""
    rng = np.random.default_rng(1)
    xy = np.array([[0, 0], [0.3, 0], [-0.3, 0], [0, 0.3], [0, -0.3], [0.6, 0], [0, 0.6]], dtype=float)
    xy[1:] += 1e-5 * rng.normal(size=(6, 2))
    points = np.column_stack([xy, 0.03 * rng.normal(size=7)])
    chunk = kernels.NeighbourhoodChunk(np.zeros(7, dtype=np.int64), np.arange(7), (points - points[0]).T.copy())
    fits = kernels.fit_quadrics(kernels.accumulate_moments([chunk], 1))
    offsets = points - points[0]
    _, vectors = np.linalg.eigh(np.cov(points.T, bias=True))
    local = offsets @ np.stack([vectors[:, 2], vectors[:, 1], vectors[:, 0]]).T
    radius = np.linalg.norm(local, axis=1).max()
    u, v, z = local.T / radius
    design = np.column_stack([u * u, u * v, v * v, u, v, np.ones_like(u)])
    assert np.abs(np.linalg.lstsq(design, z, rcond=None)[0]).max() > kernels.MAX_COEFFICIENT
    scaled = fits.coefficients[0] * [radius, radius, radius, 1, 1, 1 / radius]
    assert np.abs(scaled).max() < kernels.MAX_COEFFICIENT
    assert fits.coefficients[0] == pytest.approx(reference_quadric(local), rel=1e-6, abs=1e-9)


def test_adaptive_rings_match_breadth_first_search(backend):
    """rho(x) is the first k whose ring reaches delta (Euclidean max), and V_rho(x) all within rho
    hops: the sparse-product rings listed by ``adaptive_rings``, and the counts, reach and
    ``d(x, R_rho(x))`` of both backends of ``grow_neighbourhoods``."""
    mesh = graph_mesh(23, 1.0, lambda x, y: 0.3 * np.sin(3 * x) * y, jitter=0.35, seed=2)
    ctx = ShapeContext(mesh)
    hops = shortest_path(ctx.adjacency, unweighted=True, directed=False)
    delta = 0.15
    rings, rho = kernels.adaptive_rings(ctx.adjacency, mesh.vertices, delta, max_k=6)
    grown = kernels.grow_neighbourhoods(ctx.adjacency, mesh.vertices, delta, 6, backend)
    assert rho.max() > rho.min()  # the jitter makes the ring size vary
    for vertex in range(mesh.n_vertices):
        distance = np.linalg.norm(mesh.vertices - mesh.vertices[vertex], axis=1)
        expected = 6
        for k in range(1, 7):
            ring = hops[vertex] == k
            if not ring.any():
                expected = k - 1
                break
            if distance[ring].max() >= delta:
                expected = k
                break
        assert rho[vertex] == grown.rho[vertex] == expected
        members = hops[vertex] <= expected
        assert grown.moments.count[vertex] == members.sum()
        assert grown.moments.radius[vertex] == pytest.approx(distance[members].max(), rel=1e-14)
        assert grown.outer[vertex] == pytest.approx(distance[hops[vertex] == expected].max(), rel=1e-14)
        row = rings.neighbours(vertex)
        assert set(row.tolist()) == set(np.flatnonzero(members).tolist())
        row_hops = rings.hops[rings.indptr[vertex] : rings.indptr[vertex + 1]]
        assert np.array_equal(row_hops, hops[vertex, row])
        assert np.array_equal(np.lexsort((row, row_hops)), np.arange(row.size))  # by hop, then index
        assert row[0] == vertex


def test_backends_are_checked():
    mesh = grid_plane(4, 1.0)
    adjacency = ShapeContext(mesh).adjacency
    with pytest.raises(ValueError, match="backend"):
        kernels.grow_neighbourhoods(adjacency, mesh.vertices, 0.5, 3, backend="cython")
    with pytest.raises(ValueError, match="delta"):
        kernels.grow_neighbourhoods(adjacency, mesh.vertices, 0.0, 3)


def test_without_numba_auto_falls_back_and_numba_is_an_error(no_numba):
    mesh = grid_plane(4, 1.0)
    adjacency = ShapeContext(mesh).adjacency
    with pytest.raises(ImportError, match="numba"):
        kernels.grow_neighbourhoods(adjacency, mesh.vertices, 0.5, 3, backend="numba")
    fallback = kernels.grow_neighbourhoods(adjacency, mesh.vertices, 0.5, 3)
    reference = kernels.grow_neighbourhoods(adjacency, mesh.vertices, 0.5, 3, backend="scipy")
    assert fallback.rho.max() > 0 and np.array_equal(fallback.rho, reference.rho)


def test_importing_shrecbench_does_not_import_numba():
    """numba is imported only when the Harris neighbourhoods are first grown."""
    code = ("import sys, shrecbench, shrecbench.plugins.harris3d; from shrecbench.core import default_registry; "
            "default_registry(); assert 'numba' not in sys.modules, 'numba imported'")
    subprocess.run([sys.executable, "-c", code], check=True)


def test_flat_patch_has_zero_response_and_small_neighbourhoods_none():
    plane = grid_plane(12, 1.0)
    response = harris(plane, neighbourhood="rings", rings=1)
    corners = [0, 11, 132, 143]
    counts = np.diff(ShapeContext(plane).rings(1).indptr)
    small = counts < kernels.MIN_POINTS
    assert small[corners].any() and np.all(np.isneginf(response[small]))
    assert np.abs(response[~small]).max() < 1e-20


# -- invariances -------------------------------------------------------------------------------


def test_response_is_invariant_to_rigid_motion_and_uniform_scaling():
    mesh = bumpy_sphere(4)
    rotation = Rotation.from_euler("xyz", [0.3, -1.1, 2.0]).as_matrix()
    moved = mesh.with_vertices(3.7 * mesh.vertices @ rotation.T + [5.0, -2.0, 1.0])
    for neighbourhood in ("rings", "adaptive"):
        ctx, moved_ctx = ShapeContext(mesh), ShapeContext(moved)
        # delta relative to the diagonal: give the moved shape the same absolute delta (the
        # axis-aligned box of a rotated shape is not the rotated box) and check scaling alone too
        delta = 0.08
        moved_delta = delta * 3.7 * ctx.bbox_diagonal / moved_ctx.bbox_diagonal
        base = harris(mesh, ctx, neighbourhood=neighbourhood, delta=delta, rings=2)
        other = harris(moved, moved_ctx, neighbourhood=neighbourhood, delta=moved_delta, rings=2)
        scale = np.abs(base).max()
        assert np.abs(base - other).max() <= 1e-9 * scale
    scaled = mesh.with_vertices(0.01 * mesh.vertices - 4.0)
    base = harris(mesh, neighbourhood="adaptive", delta=0.05)
    other = harris(scaled, neighbourhood="adaptive", delta=0.05)
    assert np.abs(base - other).max() <= 1e-9 * np.abs(base).max()
    # with SHREC's printed prefactor the response scales by s^2 instead, so the ranking is the same
    base = harris(mesh, neighbourhood="adaptive", delta=0.05, normalization="paper")
    other = harris(scaled, neighbourhood="adaptive", delta=0.05, normalization="paper")
    assert np.abs(base * 0.01**2 - other).max() <= 1e-9 * np.abs(other).max()


def test_detected_points_survive_rigid_motion_and_scaling():
    mesh = bumpy_sphere(4)
    # a rotation that maps the axis-aligned box onto itself keeps every diagonal-relative size
    quarter = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    moved = mesh.with_vertices(2.5 * mesh.vertices @ quarter.T + [1.0, 2.0, 3.0])
    for name in ("H1", "H2", "H3"):
        detector = default_registry().create("detector", name)
        a = detector.detect(mesh, ShapeContext(mesh))
        b = detector.detect(moved, ShapeContext(moved))
        assert a.size > 0 and np.array_equal(a, b), name


# -- selection ---------------------------------------------------------------------------------


@pytest.mark.parametrize("fraction", [0.004, 0.01, 0.05])
def test_fraction_selection_returns_the_fraction(fraction):
    mesh = bumpy_sphere(4)  # 2562 vertices
    detector = default_registry().create("detector", "harris3d", {"fraction": fraction, "maxima_rings": 0})
    ctx = ShapeContext(mesh)
    points = detector.detect(mesh, ctx)
    assert points.size == int(fraction * mesh.n_vertices)
    response = detector.response(mesh, ctx)
    assert response[points].min() >= np.delete(response, points).max()


def test_fraction_selection_takes_the_strongest_local_maxima(cat0):
    detector = default_registry().create("detector", "H2")
    ctx = ShapeContext(cat0)
    points = detector.detect(cat0, ctx)
    assert points.size == int(detector.fraction * cat0.n_vertices)
    response = detector.response(cat0, ctx)
    adjacency = ctx.adjacency.tocsr()
    for p in points:  # each is a maximum of its 1-ring
        assert response[p] >= response[adjacency.indices[adjacency.indptr[p] : adjacency.indptr[p + 1]]].max()
    candidates = detector.candidates(cat0, ctx)
    rest = np.setdiff1d(candidates, points)
    assert response[points].min() >= response[rest].max()


def test_local_maxima_on_a_path():
    values = np.array([1.0, 3.0, 2.0, 2.0, 5.0, -np.inf])
    indptr = np.array([0, 1, 3, 5, 7, 9, 10])
    indices = np.array([1, 0, 2, 1, 3, 2, 4, 3, 5, 4])
    assert kernels.local_maxima(values, indptr, indices).tolist() == [False, True, False, False, True, False]


def sequential_clustering(points, values, candidates, radius):
    order = sorted(candidates, key=lambda i: (-values[i], i))
    accepted = []
    for i in order:
        if all(np.linalg.norm(points[i] - points[j]) >= radius for j in accepted):
            accepted.append(i)
    return np.array(accepted, dtype=np.int64)


@pytest.mark.parametrize("pair_budget", [kernels.CLUSTERING_PAIR_BUDGET, 0])  # conflict graph; ball scan
@pytest.mark.parametrize("seed", range(4))
def test_clustering_equals_the_sequential_greedy_scan(seed, pair_budget):
    rng = np.random.default_rng(seed)
    points = rng.uniform(0, 1, size=(600, 3))
    values = rng.normal(size=600)
    values[:50] = values[50]  # ties are broken by index in both
    candidates = np.sort(rng.choice(600, 400, replace=False))
    radius = 0.12
    chosen = kernels.select_clustering(points, values, candidates, radius, pair_budget=pair_budget)
    assert np.array_equal(chosen, sequential_clustering(points, values, candidates, radius))
    gaps = np.linalg.norm(points[chosen][:, None] - points[chosen][None], axis=2)
    assert gaps[~np.eye(chosen.size, dtype=bool)].min() >= radius


# -- plugins and the paper's settings ----------------------------------------------------------


@pytest.mark.parametrize("name", SETTINGS)
def test_settings_are_registered_and_conform(name):
    info = default_registry().get("detector", name)
    assert info.factory.__name__ == "Harris3D"
    check_plugin("detector", name, bumpy_sphere(3))


def test_h2_and_h3_share_one_response():
    mesh = bumpy_sphere(3)
    ctx = ShapeContext(mesh)
    for name in ("H2", "H3"):
        default_registry().create("detector", name).detect(mesh, ctx)
    assert ctx.computed["HarrisResponse"] == 1 and ctx.computed["LocalQuadrics"] == 1


@pytest.mark.slow
def test_point_counts_on_tosca_are_near_the_paper(tosca):
    """SHREC'10 reports 303, 303 and 151 points on average for H1, H2 and H3."""
    meshes = [read_mesh(tosca / f"{name}.off") for name in ("michael1", "victoria0", "cat0")]
    contexts = [ShapeContext(mesh) for mesh in meshes]
    for name, target in (("H1", 303), ("H2", 303), ("H3", 151)):
        detector = default_registry().create("detector", name)
        counts = [detector.detect(mesh, ctx).size for mesh, ctx in zip(meshes, contexts)]
        assert abs(np.mean(counts) - target) <= 0.1 * target, (name, counts)
