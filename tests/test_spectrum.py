"""Laplacian eigenpairs against independent references: the round sphere's closed-form spectrum,
LAPACK's dense generalized eigensolver, ARPACK, graph components, and the conventions the
module promises (ascending, M-orthonormal, sign-fixed, deterministic, zero-mass vertices)."""

from __future__ import annotations

import sys

import numpy as np
import pytest
import scipy.linalg as la
import scipy.sparse as sp
import scipy.sparse.linalg as sla
from scipy.sparse.csgraph import connected_components

from shrecbench.core.geometry import laplacian, spectrum
from shrecbench.testing import grid_plane, icosphere

MASSES = {"cotangent": laplacian.lumped_mass, "fem": laplacian.fem_mass}
needs_cholmod = pytest.mark.skipif(
    not spectrum.cholmod_available(), reason="scikit-sparse (the 'cholmod' factorization) is not installed"
)


def operators(vertices: np.ndarray, faces: np.ndarray, kind: str) -> tuple[sp.csr_matrix, sp.csr_matrix]:
    if kind.startswith("meshlp"):  # "meshlp-fast-marching", "meshlp-exact", "meshlp-euclidean"
        t = laplacian.meshlp_time(vertices, faces)
        return laplacian.meshlp_stiffness(vertices, faces, t, 3.0, kind.split("-", 1)[1])
    return laplacian.cotangent_stiffness(vertices, faces), MASSES[kind](vertices, faces)


def bumpy_sphere(subdivisions: int = 3, seed: int = 7) -> tuple[np.ndarray, np.ndarray]:
    """An icosphere with random radial bumps: no symmetry, so no repeated eigenvalues."""
    mesh = icosphere(subdivisions)
    rng = np.random.default_rng(seed)
    radius = 1.0 + 0.08 * rng.uniform(-1.0, 1.0, mesh.n_vertices)
    return mesh.vertices * radius[:, None], np.asarray(mesh.faces)


def dense_reference(stiffness: sp.spmatrix, mass: sp.spmatrix, k: int) -> tuple[np.ndarray, np.ndarray]:
    return la.eigh(stiffness.toarray(), mass.toarray(), subset_by_index=[0, k - 1])


def assert_same_pairs(values, vectors, ref_values, ref_vectors, mass) -> None:
    """Eigenvalues equal to 1e-9 of the largest; each eigenvector equal up to sign (non-degenerate)."""
    np.testing.assert_allclose(values, ref_values, rtol=0, atol=1e-9 * ref_values[-1])
    cosines = np.abs(np.einsum("ij,ij->j", vectors, mass @ ref_vectors))
    np.testing.assert_allclose(cosines, 1.0, atol=1e-6)


@pytest.mark.parametrize("kind", ["cotangent", "fem"])
def test_fine_sphere_has_eigenvalues_l_l_plus_1_with_multiplicity_2l_plus_1(kind):
    sphere = icosphere(5)  # 10,242 vertices: the block Lanczos path
    stiffness, mass = operators(sphere.vertices, sphere.faces, kind)
    degrees = 7
    stats: dict = {}
    values, _ = spectrum.laplacian_eigenpairs(stiffness, mass, degrees**2, stats=stats)
    assert stats["method"] == "block"
    assert values[0] == pytest.approx(0.0, abs=1e-10)
    start = 1
    for degree in range(1, degrees):
        shell = values[start:start + 2 * degree + 1]
        exact = degree * (degree + 1)
        assert np.all(np.abs(shell - exact) <= 0.01 * exact), (degree, shell)
        start += 2 * degree + 1


@pytest.mark.parametrize("kind", ["cotangent", "fem", "meshlp-fast-marching", "meshlp-exact", "meshlp-euclidean"])
def test_block_lanczos_equals_dense_lapack_on_a_small_mesh(kind):
    vertices, faces = bumpy_sphere(3)  # 642 vertices
    stiffness, mass = operators(vertices, faces, kind)
    k = 24
    ref_values, ref_vectors = dense_reference(stiffness, mass, k)
    stats: dict = {}
    values, vectors = spectrum.laplacian_eigenpairs(stiffness, mass, k, dense_below=0, stats=stats)
    assert stats["method"] == "block" and stats["restarts"] == 0
    assert_same_pairs(values, vectors, ref_values, ref_vectors, mass)


def test_thick_restart_converges_to_the_same_pairs():
    vertices, faces = bumpy_sphere(3)
    stiffness, mass = operators(vertices, faces, "cotangent")
    k = 30
    ref_values, ref_vectors = dense_reference(stiffness, mass, k)
    stats: dict = {}
    values, vectors = spectrum.laplacian_eigenpairs(stiffness, mass, k, dense_below=0, max_basis=56, stats=stats)
    assert stats["restarts"] > 0 and stats["basis"] <= 56
    assert_same_pairs(values, vectors, ref_values, ref_vectors, mass)


@pytest.mark.parametrize("kind", ["cotangent", "fem"])
def test_arpack_method_equals_dense_lapack(kind):
    vertices, faces = bumpy_sphere(3)
    stiffness, mass = operators(vertices, faces, kind)
    ref_values, ref_vectors = dense_reference(stiffness, mass, 12)
    values, vectors = spectrum.laplacian_eigenpairs(stiffness, mass, 12, method="arpack")
    assert_same_pairs(values, vectors, ref_values, ref_vectors, mass)


def eigsh_reference(stiffness: sp.spmatrix, mass: sp.spmatrix, k: int) -> tuple[np.ndarray, np.ndarray]:
    """scipy's ARPACK in shift-invert mode with its own SuperLU of ``S - sigma M``: no code of ours."""
    values, vectors = sla.eigsh(sp.csc_matrix(stiffness), k, sp.csc_matrix(mass), sigma=-1e-2, tol=0,
                                v0=np.ones(stiffness.shape[0]))
    order = np.argsort(values)
    return values[order], vectors[:, order]


@pytest.mark.parametrize("factorization", ["auto", "cholesky"])
@pytest.mark.parametrize("kind", ["cotangent", "fem"])
def test_block_lanczos_equals_scipy_eigsh(kind, factorization):
    """The default (``M`` kept times the newest blocks for the FEM mass, in-place BLAS updates,
    CHOLMOD's simplicial factor when scikit-sparse is there) against ARPACK on two small meshes."""
    for vertices, faces in (bumpy_sphere(3), bumpy_sphere(4, seed=11)):  # 642 and 2,562 vertices
        stiffness, mass = operators(vertices, faces, kind)
        k = 40
        ref_values, ref_vectors = eigsh_reference(stiffness, mass, k)
        stats: dict = {}
        values, vectors = spectrum.laplacian_eigenpairs(
            stiffness, mass, k, dense_below=0, stats=stats, factorization=factorization
        )
        assert stats["method"] == "block" and stats["restarts"] == 0
        np.testing.assert_allclose(values, ref_values, rtol=0, atol=1e-11 * ref_values[-1])
        cosines = np.abs(np.einsum("ij,ij->j", vectors, mass @ ref_vectors))
        np.testing.assert_allclose(cosines, 1.0, atol=1e-8)


def test_thick_restart_with_the_fem_mass_equals_scipy_eigsh():
    """After a restart the local window holds the kept Ritz vectors, whose ``M`` products are not kept:
    the path that multiplies by ``M`` again must give ARPACK's pairs too."""
    stiffness, mass = operators(*bumpy_sphere(3), "fem")
    k = 30
    ref_values, ref_vectors = eigsh_reference(stiffness, mass, k)
    stats: dict = {}
    values, vectors = spectrum.laplacian_eigenpairs(stiffness, mass, k, dense_below=0, max_basis=56, stats=stats)
    assert stats["restarts"] > 0
    np.testing.assert_allclose(values, ref_values, rtol=0, atol=1e-10 * ref_values[-1])
    cosines = np.abs(np.einsum("ij,ij->j", vectors, mass @ ref_vectors))
    np.testing.assert_allclose(cosines, 1.0, atol=1e-7)


@pytest.mark.parametrize("weighted", [False, True])
def test_op_of_inner_gives_the_iteration_of_op(weighted):
    """``block_lanczos`` with ``op_of_inner`` (``op`` from ``B x``) returns the pairs of the plain ``op``."""
    n, b, k = 300, 8, 12
    spectrum_values = 1.0 / (1.0 + np.arange(n)) ** 1.5
    weights = np.linspace(1.0, 2.0, n) if weighted else np.ones(n)

    def op(x):  # B-self-adjoint: B^-1 (diagonal) times a symmetric matrix
        return spectrum_values[:, None] * x

    def op_of_inner(bx):
        return spectrum_values[:, None] * (bx / weights[:, None])

    inner = (lambda x: weights[:, None] * x) if weighted else None
    locked = np.zeros((n, 0))
    plain, _, _ = spectrum.block_lanczos(op, inner, locked, k, b, 96, 1e-10, np.random.default_rng(0))
    fast, _, _ = spectrum.block_lanczos(op, inner, locked, k, b, 96, 1e-10, np.random.default_rng(0),
                                        op_of_inner=op_of_inner)
    np.testing.assert_allclose(np.abs(np.einsum("ij,ij->j", plain, weights[:, None] * fast)), 1.0, atol=1e-9)
    np.testing.assert_allclose(op(fast), fast * spectrum_values[:k], atol=1e-10)


@pytest.mark.parametrize("kind", ["cotangent", "fem"])
@pytest.mark.parametrize("method", ["block", "dense"])
def test_conventions_ascending_mass_orthonormal_sign_fixed(kind, method):
    vertices, faces = bumpy_sphere(3)
    stiffness, mass = operators(vertices, faces, kind)
    k = 20
    values, vectors = spectrum.laplacian_eigenpairs(stiffness, mass, k, method=method, dense_below=0)
    assert values.shape == (k,) and vectors.shape == (vertices.shape[0], k)
    assert np.all(np.diff(values) >= 0)
    np.testing.assert_allclose(vectors.T @ (mass @ vectors), np.eye(k), atol=1e-10)
    biggest = np.argmax(np.abs(vectors), axis=0)
    assert np.all(vectors[biggest, np.arange(k)] > 0)
    # the pairs solve the pencil: S x = lambda M x
    residual = stiffness @ vectors - (mass @ vectors) * values
    assert np.abs(residual).max() <= 1e-6 * abs(stiffness).max()


@pytest.mark.parametrize("kind", ["cotangent", "fem", "meshlp-fast-marching"])
def test_two_runs_are_identical(kind):
    sphere = icosphere(4)
    stiffness, mass = operators(sphere.vertices, sphere.faces, kind)
    first = spectrum.laplacian_eigenpairs(stiffness, mass, 30)
    second = spectrum.laplacian_eigenpairs(stiffness.copy(), mass.copy(), 30)
    assert np.array_equal(first[0], second[0])
    assert np.array_equal(first[1], second[1])


@pytest.mark.parametrize("kind", ["cotangent", "fem"])
def test_unreferenced_vertices_get_zero_and_change_nothing_else(kind):
    sphere = icosphere(4)
    vertices, faces = np.asarray(sphere.vertices), np.asarray(sphere.faces)
    at, extra = 100, 3  # three unreferenced vertices inserted in the middle
    padded = np.vstack([vertices[:at], np.full((extra, 3), 5.0), vertices[at:]])
    shifted = faces + extra * (faces >= at)
    clean_values, clean_vectors = spectrum.laplacian_eigenpairs(*operators(vertices, faces, kind), 20)
    stiffness, mass = operators(padded, shifted, kind)
    assert np.all(mass.diagonal()[at:at + extra] == 0)
    values, vectors = spectrum.laplacian_eigenpairs(stiffness, mass, 20)
    assert np.all(vectors[at:at + extra] == 0)
    referenced = np.r_[0:at, at + extra:padded.shape[0]]
    np.testing.assert_allclose(values, clean_values, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(vectors[referenced], clean_vectors, atol=1e-10)
    assert np.isfinite(vectors).all()


def test_every_component_has_its_zero_eigenvalue_even_beyond_the_block_size():
    pieces = [icosphere(3)] + [icosphere(1, radius=0.2) for _ in range(11)]
    vertices, faces, offset = [], [], 0
    for i, piece in enumerate(pieces):
        vertices.append(piece.vertices + [3.0 * i, 0.0, 0.0])
        faces.append(piece.faces + offset)
        offset += piece.n_vertices
    vertices, faces = np.vstack(vertices), np.vstack(faces)
    stiffness, mass = operators(vertices, faces, "cotangent")
    count, labels = connected_components(stiffness, directed=False)
    assert count == 12 > spectrum.BLOCK_SIZE
    k = 20
    stats: dict = {}
    values, vectors = spectrum.laplacian_eigenpairs(stiffness, mass, k, stats=stats)
    assert stats["method"] == "block"
    ref_values, _ = dense_reference(stiffness, mass, k)
    np.testing.assert_allclose(values, ref_values, rtol=0, atol=1e-9 * ref_values[-1])
    assert np.all(np.abs(values[:count]) < 1e-10) and values[count] > 1e-3
    # the null space is spanned by the component indicators
    indicators = (labels[:, None] == np.arange(count)).astype(float)
    null = vectors[:, :count]
    np.testing.assert_allclose(indicators @ np.linalg.lstsq(indicators, null, rcond=None)[0], null, atol=1e-10)


@pytest.mark.parametrize("weighted", [False, True])
def test_block_lanczos_goes_on_past_an_exhausted_krylov_space(weighted):
    """A diagonal operator with 5 distinct eigenvalues of multiplicity 40: the Krylov space of a
    block of 8 is exactly invariant after 5 blocks (40 vectors), where the zero residuals must not
    stop the iteration; it draws new directions and still returns exact top eigenvectors."""
    n, b, k = 200, 8, 8
    diagonal = np.repeat([5.0, 4.0, 3.0, 2.0, 1.0], 40)
    weights = np.linspace(1.0, 3.0, n) if weighted else np.ones(n)

    def op(x):
        return diagonal[:, None] * x

    inner = (lambda x: weights[:, None] * x) if weighted else None
    locked = np.zeros((n, 0))
    vectors, _, basis = spectrum.block_lanczos(op, inner, locked, k, b, 64, 1e-10, np.random.default_rng(0))
    assert basis > 40
    np.testing.assert_allclose(vectors.T @ (weights[:, None] * vectors), np.eye(k), atol=1e-10)
    np.testing.assert_allclose(op(vectors), 5.0 * vectors, atol=1e-10)


def test_null_vectors_are_only_found_where_the_rows_sum_to_zero():
    sphere = icosphere(2)
    stiffness, mass = operators(sphere.vertices, sphere.faces, "fem")
    null = spectrum.null_vectors(stiffness, mass)
    assert null.shape == (sphere.n_vertices, 1)
    np.testing.assert_allclose(null.T @ (mass @ null), [[1.0]])
    assert spectrum.null_vectors(stiffness + sp.identity(sphere.n_vertices), mass).shape[1] == 0


def test_bad_requests_are_refused_with_the_reason():
    sphere = icosphere(2)
    stiffness, mass = operators(sphere.vertices, sphere.faces, "cotangent")
    with pytest.raises(ValueError, match="k must be in"):
        spectrum.laplacian_eigenpairs(stiffness, mass, sphere.n_vertices)
    with pytest.raises(ValueError, match="must be negative"):
        spectrum.laplacian_eigenpairs(stiffness, mass, 5, sigma=0.5)
    with pytest.raises(ValueError, match="unknown eigensolver"):
        spectrum.laplacian_eigenpairs(stiffness, mass, 5, method="magic")


@pytest.mark.parametrize("factorization", [
    "cholesky", "superlu", pytest.param("cholmod", marks=needs_cholmod), pytest.param("simplicial", marks=needs_cholmod),
])
@pytest.mark.parametrize("kind", ["cotangent", "fem", "meshlp-fast-marching"])
def test_each_factorization_equals_dense_lapack(kind, factorization):
    vertices, faces = bumpy_sphere(3)
    stiffness, mass = operators(vertices, faces, kind)
    k = 24
    ref_values, ref_vectors = dense_reference(stiffness, mass, k)
    for power in (1, 2):
        stats: dict = {}
        values, vectors = spectrum.laplacian_eigenpairs(
            stiffness, mass, k, dense_below=0, power=power, factorization=factorization, stats=stats
        )
        assert stats["method"] == "block" and stats["factorization"] == factorization and stats["power"] == power
        assert_same_pairs(values, vectors, ref_values, ref_vectors, mass)
    values, vectors = spectrum.laplacian_eigenpairs(stiffness, mass, 12, method="arpack", factorization=factorization)
    assert_same_pairs(values, vectors, ref_values[:12], ref_vectors[:, :12], mass)


def test_dense_rowed_operators_default_to_superlu_and_power_one_with_the_same_pairs(monkeypatch):
    """MeshLP stores ~100+ entries a row: without CHOLMOD the defaults switch to SuperLU and power 1
    (fewer, dearer solves); the pairs equal the previous defaults' (cholespy, power 2) to round-off."""
    monkeypatch.setattr(spectrum, "cholmod_available", lambda: False)
    vertices, faces = bumpy_sphere(3)
    stiffness, mass = operators(vertices, faces, "meshlp-fast-marching")
    assert spectrum.dense_rowed(stiffness)
    k = 24
    new_stats: dict = {}
    values, vectors = spectrum.laplacian_eigenpairs(stiffness, mass, k, dense_below=0, stats=new_stats)
    assert (new_stats["factorization"], new_stats["power"]) == ("superlu", 1)
    old_values, old_vectors = spectrum.laplacian_eigenpairs(
        stiffness, mass, k, dense_below=0, factorization="cholesky", power=2
    )
    np.testing.assert_allclose(values, old_values, rtol=0, atol=1e-11 * old_values[-1])
    cosines = np.abs(np.einsum("ij,ij->j", vectors, mass @ old_vectors))
    np.testing.assert_allclose(cosines, 1.0, atol=1e-8)
    sparse_stats: dict = {}
    spectrum.laplacian_eigenpairs(*operators(vertices, faces, "cotangent"), k, dense_below=0, stats=sparse_stats)
    assert not spectrum.dense_rowed(operators(vertices, faces, "cotangent")[0])
    assert (sparse_stats["factorization"], sparse_stats["power"]) == ("cholesky", spectrum.POWER)  # no scikit-sparse


def test_superlu_factor_solves_like_numpy():
    rng = np.random.default_rng(3)
    n = 60
    basis = sp.random(n, n, density=0.1, random_state=4) + sp.identity(n)
    matrix = sp.csr_matrix(basis @ basis.T + 0.1 * sp.identity(n))  # SPD
    factor = spectrum.shifted_factor(matrix, "superlu")
    assert isinstance(factor, spectrum.ShiftedSuperLU)
    rhs = rng.standard_normal((n, 5))
    dense = matrix.toarray()
    np.testing.assert_allclose(factor.solve(rhs), np.linalg.solve(dense, rhs), rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(factor.solve(rhs[:, 0]), np.linalg.solve(dense, rhs[:, 0]), rtol=1e-10, atol=1e-12)
    assert factor.solves == 6
    with pytest.raises(ValueError, match="unknown factorization"):
        spectrum.shifted_factor(matrix, "magic")
    with pytest.raises(ValueError, match="unknown factorization"):
        spectrum.laplacian_eigenpairs(matrix, sp.identity(n), 5, factorization="magic")


@pytest.mark.parametrize("name", ["cholmod", "simplicial"])
def test_cholmod_solves_like_numpy(name):
    pytest.importorskip("sksparse.cholmod")
    rng = np.random.default_rng(3)
    n = 60
    basis = sp.random(n, n, density=0.1, random_state=4) + sp.identity(n)
    matrix = sp.csr_matrix(basis @ basis.T + 0.1 * sp.identity(n))  # SPD
    factor = spectrum.shifted_factor(matrix, name)
    assert isinstance(factor, spectrum.ShiftedCholmod) and factor.name == name
    rhs = rng.standard_normal((n, 5))
    dense = matrix.toarray()
    np.testing.assert_allclose(factor.solve(rhs), np.linalg.solve(dense, rhs), rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(factor.solve(rhs[:, 0]), np.linalg.solve(dense, rhs[:, 0]), rtol=1e-10, atol=1e-12)
    assert factor.solves == 6


@needs_cholmod
@pytest.mark.parametrize("kind", ["cotangent", "fem", "meshlp-fast-marching"])
def test_cholmod_gives_the_pairs_of_the_default_without_it(kind):
    """``cholmod`` (the default for MeshLP with scikit-sparse) and ``simplicial`` (the default for the
    others with it) give the pairs of the factorization the same operator takes without scikit-sparse
    (SuperLU for MeshLP, cholespy for the others), same power."""
    vertices, faces = bumpy_sphere(3)
    stiffness, mass = operators(vertices, faces, kind)
    fallback = "superlu" if spectrum.dense_rowed(stiffness) else "cholesky"
    k = 24
    stats: dict = {}
    default: dict = {}
    values, vectors = spectrum.laplacian_eigenpairs(stiffness, mass, k, dense_below=0, stats=default)
    assert default["factorization"] == ("cholmod" if kind.startswith("meshlp") else "simplicial")
    spectrum.laplacian_eigenpairs(stiffness, mass, k, dense_below=0, stats=stats, factorization="cholmod")
    old_stats: dict = {}
    old_values, old_vectors = spectrum.laplacian_eigenpairs(
        stiffness, mass, k, dense_below=0, factorization=fallback, stats=old_stats
    )
    assert old_stats["power"] == stats["power"] == default["power"]
    np.testing.assert_allclose(values[1:], old_values[1:], rtol=1e-12)
    cosines = np.abs(np.einsum("ij,ij->j", vectors, mass @ old_vectors))
    np.testing.assert_allclose(cosines, 1.0, atol=1e-8)


def test_cholmod_missing_is_an_error_when_named_and_a_fallback_under_auto(monkeypatch):
    n = 2 * spectrum.DENSE_ROWS_ABOVE
    matrix = sp.csr_matrix(sp.diags([-1.0, 2.5, -1.0], [-1, 0, 1], shape=(n, n)))
    spectrum.cholmod_available.cache_clear()
    monkeypatch.setitem(sys.modules, "sksparse", None)
    monkeypatch.setitem(sys.modules, "sksparse.cholmod", None)
    try:
        assert not spectrum.cholmod_available()
        for name in ("cholmod", "simplicial"):
            with pytest.raises(ImportError, match=f"'{name}' needs scikit-sparse"):
                spectrum.shifted_factor(matrix, name)
        assert spectrum.resolve_factorization(matrix) == "cholesky"
        dense_rowed = sp.csr_matrix(np.ones((n, n)) + n * np.eye(n))
        assert spectrum.resolve_factorization(dense_rowed) == "superlu"
        assert isinstance(spectrum.shifted_factor(matrix), spectrum.ShiftedCholesky)
    finally:
        spectrum.cholmod_available.cache_clear()


# -- warm start ------------------------------------------------------------------------------------


def assert_same_to_the_residual_bound(stiffness, mass, warm, cold, next_value: float) -> None:
    """Both solves meet ``|OP^p x - rho x|_M <= tol rho`` (OP = (S - sigma M)^-1 M): the bound that
    follows for their difference. An eigenvalue ``theta = (lambda - sigma)^-p`` of OP^p lies within
    ``tol theta`` of a Rayleigh quotient, so ``lambda - sigma`` within about ``tol / p`` relative;
    an eigenvector within ``tol theta / gap`` (Davis-Kahan), gap to the other ``theta``'s."""
    tol, p = spectrum.TOLERANCE, spectrum.POWER
    sigma = spectrum.default_shift(stiffness, mass)
    (wv, wx), (cv, cx) = warm, cold
    nonzero = cv > 1e-8 * cv[-1]
    bound = 2 * tol / p * (cv - sigma)  # both solves' errors, each within tol/p of lambda - sigma
    assert np.all(np.abs(wv - cv) <= bound + 1e-14 * cv[-1])
    theta = (np.append(cv, next_value) - sigma) ** -p
    for i in np.flatnonzero(nonzero):
        gap = np.min(np.abs(np.delete(theta, i) - theta[i]))
        across = wx[:, i] - float(wx[:, i] @ (mass @ cx[:, i])) * cx[:, i]  # the part of x off the cold vector
        assert np.sqrt(float(across @ (mass @ across))) <= 2 * tol * theta[i] / gap + 1e-10


def flat_rectangle(width: float = 1.0, height: float = 0.77, n: int = 36):
    mesh = grid_plane(n, jitter=0.2, seed=3)
    vertices = mesh.vertices * np.array([width, height, 1.0])
    return vertices, np.asarray(mesh.faces)


def test_warm_start_equals_the_cold_solve_on_a_flat_rectangle_and_both_the_closed_form():
    width, height, k = 1.0, 0.77, 24
    vertices, faces = flat_rectangle(width, height)
    assert vertices.shape[0] >= spectrum.DENSE_BELOW  # the Lanczos path, not the dense one
    stiffness, lumped, fem = (laplacian.cotangent_stiffness(vertices, faces), laplacian.lumped_mass(vertices, faces),
                              laplacian.fem_mass(vertices, faces))
    _, start = spectrum.laplacian_eigenpairs(stiffness, lumped, k)
    stats: dict = {}
    warm = spectrum.warm_eigenpairs(stiffness, fem, k, start, stats=stats)
    cold = spectrum.laplacian_eigenpairs(stiffness, fem, k + 1)
    assert stats["method"] == "block" and stats["start"] == "given"
    assert_same_to_the_residual_bound(stiffness, fem, warm, (cold[0][:k], cold[1][:, :k]), cold[0][k])
    # Neumann eigenvalues of the rectangle: pi^2 (i^2 / w^2 + j^2 / h^2)
    i, j = np.meshgrid(np.arange(12), np.arange(12))
    exact = np.sort((np.pi**2 * ((i / width) ** 2 + (j / height) ** 2)).ravel())[:k]
    np.testing.assert_allclose(warm[0][1:12], exact[1:12], rtol=0.03)
    assert abs(warm[0][0]) < 1e-9 * warm[0][-1]


def test_warm_start_from_a_poor_subspace_still_converges_to_the_same_pairs():
    vertices, faces = bumpy_sphere(4)
    stiffness, mass = operators(vertices, faces, "fem")
    k = 30
    poor = np.random.default_rng(5).standard_normal((vertices.shape[0], 10))  # random, fewer columns than k
    warm = spectrum.warm_eigenpairs(stiffness, mass, k, poor)
    cold = spectrum.laplacian_eigenpairs(stiffness, mass, k + 1)
    assert_same_to_the_residual_bound(stiffness, mass, warm, (cold[0][:k], cold[1][:, :k]), cold[0][k])
    values, _ = dense_reference(stiffness, mass, k)
    np.testing.assert_allclose(warm[0], values, rtol=0, atol=1e-9 * values[-1])


def test_warm_start_of_the_fem_spectrum_from_the_cotangent_one_on_a_tosca_mesh(cat0):
    v, f = cat0.vertices, cat0.faces
    stiffness, lumped, fem = laplacian.cotangent_stiffness(v, f), laplacian.lumped_mass(v, f), laplacian.fem_mass(v, f)
    k = 100
    _, start = spectrum.laplacian_eigenpairs(stiffness, lumped, k)
    warm = spectrum.warm_eigenpairs(stiffness, fem, k, start)
    cold = spectrum.laplacian_eigenpairs(stiffness, fem, k + 1)
    assert_same_to_the_residual_bound(stiffness, fem, warm, (cold[0][:k], cold[1][:, :k]), cold[0][k])
    np.testing.assert_allclose(warm[1].T @ (fem @ warm[1]), np.eye(k), atol=1e-10)


def test_warm_start_refuses_a_start_of_the_wrong_shape():
    sphere = icosphere(2)
    stiffness, mass = operators(sphere.vertices, sphere.faces, "fem")
    with pytest.raises(ValueError, match="start subspace"):
        spectrum.warm_eigenpairs(stiffness, mass, 5, np.ones(sphere.n_vertices))


# -- skipped convergence tests, the entrywise standard form (issue 20) ----------------------------------


@pytest.mark.parametrize("kind", ["cotangent", "fem", "meshlp-fast-marching"])
def test_skipped_convergence_tests_stop_at_the_same_step_with_the_same_pairs(kind, monkeypatch):
    """Testing convergence only where all pairs could have converged changes neither the stopping step nor one bit."""
    stiffness, mass = operators(*bumpy_sphere(4, seed=11), kind)  # 2,562 vertices
    skipping: dict = {}
    values, vectors = spectrum.laplacian_eigenpairs(stiffness, mass, 60, dense_below=0, stats=skipping)
    monkeypatch.setattr(spectrum, "CONVERGE_PER_BLOCK", 0)
    every: dict = {}
    ref_values, ref_vectors = spectrum.laplacian_eigenpairs(stiffness, mass, 60, dense_below=0, stats=every)
    assert skipping["basis"] == every["basis"] and skipping["solves"] == every["solves"]
    assert skipping["tests"] < every["tests"]
    np.testing.assert_array_equal(values, ref_values)
    np.testing.assert_array_equal(vectors, ref_vectors)


def test_meshlp_pairs_equal_scipy_eigsh():
    """HK1's path (MeshLP, lumped mass, power 1, the dense-rowed factorization, skipped tests) against ARPACK."""
    stiffness, mass = operators(*bumpy_sphere(4, seed=11), "meshlp-fast-marching")
    assert spectrum.dense_rowed(stiffness)
    k = 60
    ref_values, ref_vectors = eigsh_reference(stiffness, mass, k)
    stats: dict = {}
    values, vectors = spectrum.laplacian_eigenpairs(stiffness, mass, k, dense_below=0, stats=stats)
    assert stats["method"] == "block" and stats["power"] == 1 and stats["restarts"] == 0
    np.testing.assert_allclose(values, ref_values, rtol=0, atol=1e-11 * ref_values[-1])
    cosines = np.abs(np.einsum("ij,ij->j", vectors, mass @ ref_vectors))
    np.testing.assert_allclose(cosines, 1.0, atol=1e-8)


def test_pairs_meet_the_bound_when_more_converge_a_step_than_the_rule_assumes():
    """A gap so wide that every wanted pair converges in the first steps: the test skipped there costs
    steps, never accuracy (each returned pair within the residual bound)."""
    n, b, k, tol = 400, 8, 40, 1e-10
    values = np.concatenate([1.0 + np.linspace(0.0, 1.0, k), 1e-6 * np.linspace(1.0, 2.0, n - k)])

    def op(x):
        return values[:, None] * x

    trace: list = []
    ritz, _, _ = spectrum.block_lanczos(op, None, np.zeros((n, 0)), k, b, 200, tol, np.random.default_rng(0),
                                        converge_per_block=2, trace=trace)
    theta = np.einsum("ij,ij->j", ritz, op(ritz))
    residual = np.linalg.norm(op(ritz) - ritz * theta, axis=0)
    assert np.all(residual <= 1.01 * tol * theta)
    np.testing.assert_allclose(np.sort(theta), values[:k], rtol=1e-12)
    assert trace[-1][1] == 0 and len(trace) < (trace[-1][0] - k) // b + 1  # tests were skipped


@pytest.mark.parametrize("kind", ["cotangent", "meshlp-fast-marching"])
def test_scaled_shifted_matrix_is_scipys_expression_bit_for_bit(kind):
    stiffness, mass = operators(*bumpy_sphere(3), kind)
    inv_sqrt = 1.0 / np.sqrt(mass.diagonal())
    sigma = -0.7

    def reference(s):
        scaled = sp.diags(inv_sqrt) @ s @ sp.diags(inv_sqrt)
        return sp.csc_matrix((scaled + scaled.T) * 0.5 - sigma * sp.identity(s.shape[0]))

    cases = [stiffness]  # the fast path, then the fallbacks: a nonsymmetric pattern, a missing diagonal entry
    lopsided = stiffness.tolil()
    lopsided[0, 5] = 0.25
    cases.append(lopsided.tocsr())
    holed = stiffness.tolil()
    holed[3, 3] = 0.0
    holed = holed.tocsr()
    holed.eliminate_zeros()
    cases.append(holed)
    for s in cases:
        got, want = sp.csc_matrix(spectrum.scaled_shifted(sp.csr_matrix(s), inv_sqrt, sigma)), reference(s)
        got.sort_indices()
        assert np.array_equal(got.indptr, want.indptr) and np.array_equal(got.indices, want.indices)
        np.testing.assert_array_equal(got.data, want.data)
