"""Generalized Laplacian eigenpairs ``S phi = lambda M phi``, smallest first.

The default method is a block Lanczos iteration on the shift-inverted operator
``OP = (S - sigma M)^-1 M`` raised to a small power ``p``, with the shifted matrix factored once
by a sparse Cholesky and every block of right-hand sides solved in one call. The factorization
(:data:`FACTORIZATIONS`) is the system's CHOLMOD through scikit-sparse (an optional acceleration)
when it can be imported: simplicial for the sparse-rowed operators, supernodal on the system's
BLAS for dense-rowed ones; without it cholespy's CHOLMOD, or SciPy's SuperLU for dense-rowed ones. Why not
ARPACK: on a 50,000-vertex mesh ARPACK's single-vector Lanczos spends most of its time
re-orthogonalizing each new vector against its whole basis with matrix-vector products, which
are bound by memory bandwidth; a block of ``b`` vectors does that work with matrix-matrix
products that read the basis once per block, and the power ``p = 2`` squares the spectral gaps so
the basis needed shrinks (by about ``1/sqrt(p)``) for a few more (cheap, blocked) solves. The
iteration is a full-reorthogonalization block Lanczos with thick restart; see ``docs/spectrum.md``.
Dense-rowed operators (MeshLP's, ~200 entries a row) default to power 1 (:data:`DENSE_ROWS_ABOVE`):
there a solve costs much more than orthogonalizing a vector.

Conventions (all methods):

* a diagonal (lumped) mass is folded into the standard form ``M^-1/2 S M^-1/2``; a consistent
  (FEM) mass is handled with ``M``-inner products;
* vertices no face references (zero mass) are left out of the solve and get zero in every
  eigenvector;
* the null space of ``S`` (the constant function on each connected component) is deflated
  exactly when ``S`` annihilates it, so a mesh with many components loses no zero eigenvalue;
* eigenvalues are Rayleigh quotients of the returned vectors, ascending; eigenvectors are
  ``M``-orthonormal (``phi.T @ M @ phi = I``); each sign is fixed so that the entry of largest
  magnitude is positive;
* results are deterministic: the start block comes from a fixed seed (or, in
  :func:`warm_eigenpairs`, from a given subspace and a fixed seed).
"""

from __future__ import annotations

import functools
import time
from collections.abc import Callable

import numpy as np
import scipy.linalg as la
import scipy.sparse as sp
import scipy.sparse.linalg as sla
from scipy.linalg.blas import dgemm
from scipy.sparse.csgraph import connected_components

START_VECTOR_SEED = 20100301
"""Seed of the Lanczos start vector/block (any fixed value makes runs reproducible)."""

METHODS = ("block", "arpack", "dense")
"""Eigensolvers: ``block`` (default), ``arpack`` (scipy's eigsh with the same factorization),
``dense`` (LAPACK on dense matrices; used automatically for small meshes)."""

BLOCK_SIZE = 8
"""Vectors per Lanczos block (more than the multiplicity of any eigenvalue of a typical mesh)."""

POWER = 2
"""Power of the shift-inverted operator applied per Lanczos step."""

TOLERANCE = 1e-9
"""Default relative residual ``|OP^p x - theta^p x| <= tol * theta^p`` of every returned pair."""

DENSE_BELOW = 1000
"""Operators with fewer rows than this are solved densely by LAPACK."""

FACTORIZATIONS = ("auto", "cholmod", "simplicial", "cholesky", "superlu")
"""Sparse factorizations of the shifted matrix: ``cholmod`` (CHOLMOD of the system's SuiteSparse
through scikit-sparse, its supernodal factor on the system's optimized BLAS; an ``ImportError``
without scikit-sparse), ``simplicial`` (the same CHOLMOD forced to its simplicial ``L D L^T``:
the fastest on the 7-entries-a-row cotangent and FEM operators, whose supernodes are too small
for BLAS to pay), ``cholesky`` (cholespy's CHOLMOD, whose wheel bundles the reference BLAS),
``superlu`` (scipy's SuperLU with symmetric-mode minimum degree and no pivoting, i.e. ``L D L^T``
of the SPD matrix: faster than cholespy to factor a matrix with many entries a row, slower to
solve with) or ``auto``: for a dense-rowed operator (:data:`DENSE_ROWS_ABOVE`) ``cholmod`` when
scikit-sparse can be imported (:func:`cholmod_available`), else ``superlu``; for the others
``simplicial`` when scikit-sparse can be imported, else ``cholesky`` (cholespy factors a
cotangent matrix about 3x slower and solves with it about as fast). All are exact to round-off;
see ``docs/spectrum.md`` and ``docs/performance.md``."""

DENSE_ROWS_ABOVE = 50
"""Operators with more stored entries a row than this (MeshLP: 180-220; cotangent, FEM: 7) are
dense-rowed: a solve costs much more than orthogonalizing a vector, so by default they take
:data:`POWER_DENSE_ROWS` and the ``cholmod`` factorization, or SuperLU without it (measured in
``benchmarks/bench_meshlp_eigensolve.py``)."""

POWER_DENSE_ROWS = 1
"""Default power of the shift-inverted operator for dense-rowed operators (fewer solves, a larger basis)."""

_RANK_EPS = 1e-12
"""A new Lanczos direction smaller than this times its pre-orthogonalization norm is dropped."""

_CHOLQR_RCOND = 1e-10
"""Blocks whose Gram matrix is better conditioned than this take the fast Cholesky QR."""

_MAX_RESTARTS = 100

CONVERGE_PER_BLOCK = 2
"""The block method tests convergence (an ``eigh`` of the projected matrix) only at a step where the pairs still
unconverged at its last test could all have converged at this many times the block size a step (4-6 at most
measured, for blocks of 8, on TOSCA's simplified MeshLP operators: ``docs/performance.md``), so it stops at the same step."""


@functools.cache
def _blas_controller():  # type: ignore[no-untyped-def]
    from threadpoolctl import ThreadpoolController

    return ThreadpoolController()


def _one_blas_thread():  # type: ignore[no-untyped-def]
    """Run small dense factorizations on one BLAS thread: threads only slow them (badly on a busy machine)."""
    return _blas_controller().limit(limits=1, user_api="blas")


@functools.cache
def cholmod_available() -> bool:
    """Whether scikit-sparse's CHOLMOD can be imported (the ``cholmod`` factorization)."""
    try:
        import sksparse.cholmod  # noqa: F401
    except ImportError:
        return False
    return True


class ShiftedCholmod:
    """:class:`ShiftedCholesky`'s interface over CHOLMOD of the system's SuiteSparse (scikit-sparse).

    The supernodal factor runs on the BLAS the system's ``libblas.so.3`` points to (OpenBLAS when
    ``libopenblas0-pthread`` is installed); CHOLMOD chooses the ordering (AMD, or METIS when AMD
    fills badly) and the supernodal or simplicial form itself, deterministically.
    """

    name = "cholmod"
    mode = "auto"

    def __init__(self, matrix: sp.spmatrix):
        try:
            from sksparse.cholmod import cholesky
        except ImportError as exc:
            raise ImportError(
                f"factorization {self.name!r} needs scikit-sparse built against the system SuiteSparse "
                f"(apt-get install libsuitesparse-dev; pip install 'scikit-sparse<0.5'): {exc}"
            ) from None
        start = time.perf_counter()
        self.n = matrix.shape[0]
        self._factor = cholesky(sp.csc_matrix(matrix, dtype=np.float64), mode=self.mode)
        self.factor_seconds = time.perf_counter() - start
        self.solves = 0
        self.solve_seconds = 0.0

    def solve(self, rhs: np.ndarray) -> np.ndarray:
        """``A^-1 rhs`` for a vector ``(n,)`` or a block ``(n, r)`` (one call for the block)."""
        start = time.perf_counter()
        out = self._factor(np.asfortranarray(rhs, dtype=np.float64))
        self.solves += 1 if rhs.ndim == 1 else rhs.shape[1]
        self.solve_seconds += time.perf_counter() - start
        return out

    def as_operator(self) -> sla.LinearOperator:
        return sla.LinearOperator((self.n, self.n), matvec=self.solve, matmat=self.solve, dtype=np.float64)


class ShiftedSimplicial(ShiftedCholmod):
    """:class:`ShiftedCholmod` forced to CHOLMOD's simplicial ``L D L^T`` (no supernodes, no BLAS in the factor)."""

    name = "simplicial"
    mode = "simplicial"


class ShiftedCholesky:
    """Factor ``A`` (symmetric positive definite) once with cholespy; ``solve`` many right-hand sides."""

    name = "cholesky"

    def __init__(self, matrix: sp.spmatrix):
        import cholespy

        start = time.perf_counter()
        coo = sp.coo_matrix(matrix)
        self.n = coo.shape[0]
        self._solver = cholespy.CholeskySolverD(
            self.n, coo.row.astype(np.int32), coo.col.astype(np.int32), coo.data.astype(np.float64),
            cholespy.MatrixType.COO,
        )
        self.factor_seconds = time.perf_counter() - start
        self.solves = 0
        self.solve_seconds = 0.0

    def solve(self, rhs: np.ndarray) -> np.ndarray:
        """``A^-1 rhs`` for a vector ``(n,)`` or a block ``(n, r)`` (one call for the block)."""
        start = time.perf_counter()
        rhs = np.ascontiguousarray(rhs, dtype=np.float64)
        out = np.zeros_like(rhs)
        self._solver.solve(rhs, out)
        self.solves += 1 if rhs.ndim == 1 else rhs.shape[1]
        self.solve_seconds += time.perf_counter() - start
        return out

    def as_operator(self) -> sla.LinearOperator:
        return sla.LinearOperator((self.n, self.n), matvec=self.solve, matmat=self.solve, dtype=np.float64)


class ShiftedSuperLU:
    """:class:`ShiftedCholesky`'s interface over scipy's SuperLU of an SPD matrix (symmetric mode, no pivoting)."""

    name = "superlu"

    def __init__(self, matrix: sp.spmatrix):
        start = time.perf_counter()
        self.n = matrix.shape[0]
        self._lu = sla.splu(
            sp.csc_matrix(matrix), permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
            options={"SymmetricMode": True},
        )
        self.factor_seconds = time.perf_counter() - start
        self.solves = 0
        self.solve_seconds = 0.0

    def solve(self, rhs: np.ndarray) -> np.ndarray:
        """``A^-1 rhs`` for a vector ``(n,)`` or a block ``(n, r)`` (one call for the block)."""
        start = time.perf_counter()
        out = self._lu.solve(np.asfortranarray(rhs, dtype=np.float64))
        self.solves += 1 if rhs.ndim == 1 else rhs.shape[1]
        self.solve_seconds += time.perf_counter() - start
        return out

    def as_operator(self) -> sla.LinearOperator:
        return sla.LinearOperator((self.n, self.n), matvec=self.solve, matmat=self.solve, dtype=np.float64)


def dense_rowed(matrix: sp.spmatrix) -> bool:
    """Whether ``matrix`` stores more than :data:`DENSE_ROWS_ABOVE` entries a row on average."""
    return bool(matrix.nnz > DENSE_ROWS_ABOVE * matrix.shape[0])


Factor = ShiftedCholmod | ShiftedCholesky | ShiftedSuperLU
_FACTORS: dict[str, type[Factor]] = {
    "cholmod": ShiftedCholmod, "simplicial": ShiftedSimplicial, "cholesky": ShiftedCholesky, "superlu": ShiftedSuperLU,
}


def resolve_factorization(matrix: sp.spmatrix, factorization: str = "auto") -> str:
    """The factorization ``auto`` (or a named one, checked) stands for on ``matrix``."""
    if factorization not in FACTORIZATIONS:
        raise ValueError(f"unknown factorization {factorization!r}; known: {', '.join(FACTORIZATIONS)}")
    if factorization != "auto":
        return factorization
    if not dense_rowed(matrix):
        return "simplicial" if cholmod_available() else "cholesky"
    return "cholmod" if cholmod_available() else "superlu"


def shifted_factor(matrix: sp.spmatrix, factorization: str = "auto") -> Factor:
    """The factorization :data:`FACTORIZATIONS` names of the SPD ``matrix``, ready to solve."""
    return _FACTORS[resolve_factorization(matrix, factorization)](matrix)


def default_shift(stiffness: sp.spmatrix, mass: sp.spmatrix) -> float:
    """A shift just below the spectrum, scaled to the surface: ``-2 pi / area``.

    By Weyl's law the k-th eigenvalue of a surface of area ``a`` is about ``4 pi k / a``, so
    this shift sits half a spectral gap below zero whatever the units of the shape.
    """
    area = float(mass.sum())
    return -2.0 * np.pi / area


def null_vectors(stiffness: sp.spmatrix, mass: sp.spmatrix, rtol: float = 1e-9) -> np.ndarray:
    """``M``-orthonormal basis ``(n, c)`` of the exact null space of ``S`` found by its components.

    The indicator of each connected component of the graph of ``S`` is a null vector when ``S``'s
    rows sum to zero there (as for every Laplacian); components where they do not (to ``rtol``
    of the largest diagonal entry) are skipped. ``M`` must be positive definite.
    """
    stiffness = sp.csr_matrix(stiffness)
    n = stiffness.shape[0]
    count, labels = connected_components(stiffness, directed=False)
    indicators = sp.csr_matrix((np.ones(n), (np.arange(n), labels)), shape=(n, count))
    row_sums = np.abs(stiffness @ indicators).max(axis=0).toarray().ravel()
    scale = max(float(np.abs(stiffness.diagonal()).max()), np.finfo(float).tiny)
    found = indicators[:, np.flatnonzero(row_sums <= rtol * scale)].toarray()
    if found.shape[1] == 0:
        return found
    gram = found.T @ (mass @ found)
    return la.solve_triangular(la.cholesky(gram, lower=True), found.T, lower=True).T


def laplacian_eigenpairs(
    stiffness: sp.spmatrix,
    mass: sp.spmatrix,
    k: int,
    sigma: float | None = None,
    tol: float | None = None,
    ncv: int | None = None,
    *,
    method: str = "block",
    block_size: int = BLOCK_SIZE,
    power: int | None = None,
    max_basis: int | None = None,
    dense_below: int = DENSE_BELOW,
    stats: dict | None = None,
    factorization: str = "auto",
    start_block: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """The ``k`` smallest eigenpairs: eigenvalues ``(k,)`` ascending, eigenvectors ``(n, k)``.

    ``sigma`` is the shift (negative; default :func:`default_shift`). ``tol`` is the relative
    residual of each pair (``block``: default :data:`TOLERANCE`; ``arpack``: default 0, machine
    precision). ``ncv`` is ARPACK's basis size. ``block_size``, ``power`` (default :data:`POWER`,
    :data:`POWER_DENSE_ROWS` for a dense-rowed operator) and ``max_basis`` (the basis size at
    which the block method restarts; default ``3k + 16 b``) tune the block method. Operators with fewer than ``dense_below`` rows are solved densely. If ``stats`` is a
    dict it receives counts of the work done (method, basis size, restarts, solves).
    ``factorization`` (:data:`FACTORIZATIONS`) factors the shifted matrix (``block`` and ``arpack``).
    ``start_block`` ``(n, block_size)`` replaces the fixed-seed Gaussian Lanczos start block (see
    :func:`warm_eigenpairs`); the other methods ignore it.
    """
    if method not in METHODS:
        raise ValueError(f"unknown eigensolver {method!r}; known: {', '.join(METHODS)}")
    if factorization not in FACTORIZATIONS:
        raise ValueError(f"unknown factorization {factorization!r}; known: {', '.join(FACTORIZATIONS)}")
    n = stiffness.shape[0]
    mass = sp.csr_matrix(mass)
    stiffness = sp.csr_matrix(stiffness)
    row_mass = np.asarray(abs(mass).sum(axis=1)).ravel()
    keep = np.flatnonzero(row_mass > 0)
    if keep.size < n:
        stiffness = stiffness[keep][:, keep]
        mass = mass[keep][:, keep]
    m = keep.size
    if start_block is not None:
        start_block = np.asarray(start_block, dtype=np.float64)
        if start_block.shape != (n, block_size):
            raise ValueError(f"start block of shape {start_block.shape}; expected ({n}, {block_size})")
        start_block = start_block[keep]
    if not 0 < k < m:
        raise ValueError(f"asked for {k} eigenpairs of a {m}-vertex operator; k must be in [1, {m - 1}]")
    if sigma is None:
        sigma = default_shift(stiffness, mass)
    if power is None:
        power = POWER_DENSE_ROWS if dense_rowed(stiffness) else POWER
    if not sigma < 0:
        raise ValueError(f"sigma={sigma} must be negative: the shifted operator is factored by Cholesky")
    if block_size < 1 or power < 1:
        raise ValueError(f"block_size={block_size} and power={power} must be at least 1")
    info: dict = {"method": method, "sigma": sigma, "start": "seed" if start_block is None else "given"}
    if method == "dense" or (method == "block" and m < dense_below):
        info["method"] = "dense"
        values, vectors = la.eigh(stiffness.toarray(), mass.toarray(), subset_by_index=[0, k - 1])
    elif method == "arpack":
        values, vectors = _arpack(
            stiffness, mass, k, sigma, 0.0 if tol is None else tol, ncv, info, factorization=factorization
        )
    else:
        values, vectors = _block(
            stiffness, mass, k, sigma, TOLERANCE if tol is None else tol, block_size, power, max_basis, info,
            factorization=factorization, start_block=start_block,
        )
        if values is None:  # no room for a Lanczos basis: small operator
            info["method"] = "dense"
            values, vectors = la.eigh(stiffness.toarray(), mass.toarray(), subset_by_index=[0, k - 1])
    if stats is not None:
        stats.update(info)
    order = np.argsort(values, kind="stable")
    values, vectors = values[order], vectors[:, order]
    biggest = np.argmax(np.abs(vectors), axis=0)
    signs = np.sign(vectors[biggest, np.arange(vectors.shape[1])])
    vectors = vectors * np.where(signs == 0, 1.0, signs)
    if keep.size < n:
        full = np.zeros((n, k))
        full[keep] = vectors
        vectors = full
    return values, vectors


def scaled_shifted(stiffness: sp.csr_matrix, inv_sqrt: np.ndarray, sigma: float) -> sp.spmatrix:
    """``(X + X^T) / 2 - sigma I`` for ``X = diag(inv_sqrt) S diag(inv_sqrt)``: the standard form's shifted matrix.

    For a canonical CSR ``S`` with a symmetric pattern, nonzero scaled entries and its whole diagonal stored
    (MeshLP's and the cotangent operators) the entries are computed on ``S``'s own structure, ``X``'s
    transpose read from one CSC conversion, and returned as CSC (the same arrays: the result is exactly
    symmetric); these are, in the same order, the numbers of scipy's sparse expression, which is the
    fallback for any other ``S``.
    """
    m = stiffness.shape[0]
    if stiffness.has_canonical_format:
        rows = np.repeat(np.arange(m), np.diff(stiffness.indptr))
        data = (inv_sqrt[rows] * stiffness.data) * inv_sqrt[stiffness.indices]
        scaled = sp.csr_matrix((data, stiffness.indices, stiffness.indptr), shape=stiffness.shape)
        transposed = scaled.tocsc()  # its arrays are X^T's CSR arrays
        diagonal = np.flatnonzero(stiffness.indices == rows)
        if (np.array_equal(transposed.indptr, scaled.indptr) and np.array_equal(transposed.indices, scaled.indices)
                and diagonal.size == m and np.all(data != 0)):
            total = data + transposed.data
            if np.all(total != 0):
                total *= 0.5
                total[diagonal] -= sigma
                if np.all(total[diagonal] != 0):
                    return sp.csc_matrix((total, scaled.indices, scaled.indptr), shape=stiffness.shape)
    scaled = sp.diags(inv_sqrt) @ stiffness @ sp.diags(inv_sqrt)
    return (scaled + scaled.T) * 0.5 - sigma * sp.identity(m)


def _is_diagonal(mass: sp.csr_matrix) -> bool:
    m = mass.shape[0]
    return mass.nnz == m and bool(np.all(mass.indices == np.arange(m)))


def _arpack(
    stiffness: sp.csr_matrix, mass: sp.csr_matrix, k: int, sigma: float, tol: float, ncv: int | None, info: dict,
    *, factorization: str = "auto",
) -> tuple[np.ndarray, np.ndarray]:
    """scipy's ARPACK in shift-invert mode, with the factorization :func:`shifted_factor` gives."""
    m = stiffness.shape[0]
    v0 = np.random.default_rng(START_VECTOR_SEED).standard_normal(m)
    if _is_diagonal(mass):
        inv_sqrt = 1.0 / np.sqrt(mass.diagonal())
        scaled = sp.diags(inv_sqrt) @ stiffness @ sp.diags(inv_sqrt)
        scaled = (scaled + scaled.T) * 0.5
        factor = shifted_factor(scaled - sigma * sp.identity(m), factorization)
        values, vectors = sla.eigsh(scaled, k, sigma=sigma, OPinv=factor.as_operator(), v0=v0, tol=tol, ncv=ncv)
        vectors = vectors * inv_sqrt[:, None]
    else:
        factor = shifted_factor(stiffness - sigma * mass, factorization)
        values, vectors = sla.eigsh(
            stiffness, k, mass, sigma=sigma, OPinv=factor.as_operator(), v0=v0, tol=tol, ncv=ncv
        )
    info.update(
        solves=factor.solves, factorization=factor.name, seconds_factor=round(factor.factor_seconds, 3),
        seconds_solves=round(factor.solve_seconds, 3),
    )
    return values, vectors


def _block(
    stiffness: sp.csr_matrix,
    mass: sp.csr_matrix,
    k: int,
    sigma: float,
    tol: float,
    b: int,
    p: int,
    max_basis: int | None,
    info: dict,
    *,
    factorization: str = "auto",
    start_block: np.ndarray | None = None,
) -> tuple[np.ndarray | None, np.ndarray | None]:
    """Block shift-invert Lanczos on the standard or ``M``-inner-product form; see the module doc."""
    m = stiffness.shape[0]
    diagonal = _is_diagonal(mass)
    null = null_vectors(stiffness, mass)[:, :k]
    wanted = k - null.shape[1]
    info.update(null_vectors=null.shape[1], block_size=b, power=p)
    if wanted == 0:
        vectors = null
    else:
        if max_basis is None:
            max_basis = 3 * wanted + 16 * b
        max_basis = min(max_basis, m - null.shape[1] - b) // b * b
        if max_basis < wanted + 3 * b:
            return None, None
        if diagonal:
            inv_sqrt = 1.0 / np.sqrt(mass.diagonal())
            factor = shifted_factor(scaled_shifted(stiffness, inv_sqrt, sigma), factorization)
            locked = null / inv_sqrt[:, None]

            def op(x: np.ndarray) -> np.ndarray:
                for _ in range(p):
                    x = factor.solve(x)
                return x

            inner = op_of_inner = None
            if start_block is not None:  # the iteration's vectors are M^1/2 times the eigenvectors
                start_block = start_block / inv_sqrt[:, None]
        else:
            factor = shifted_factor(stiffness - sigma * mass, factorization)
            locked = null

            def op(x: np.ndarray) -> np.ndarray:
                return op_of_inner(mass @ x)

            def op_of_inner(mx: np.ndarray) -> np.ndarray:
                x = factor.solve(mx)
                for _ in range(p - 1):
                    x = factor.solve(mass @ x)
                return x

            def inner(x: np.ndarray) -> np.ndarray:
                return mass @ x

        rng = np.random.default_rng(START_VECTOR_SEED)
        start = time.perf_counter()
        tests: list = []
        ritz, restarts, basis = block_lanczos(
            op, inner, locked, wanted, b, max_basis, tol, rng, start_block, op_of_inner=op_of_inner,
            converge_per_block=CONVERGE_PER_BLOCK * b, trace=tests,
        )
        lanczos = time.perf_counter() - start
        info.update(
            basis=basis, restarts=restarts, solves=factor.solves, max_basis=max_basis, tests=len(tests),
            factorization=factor.name,
            seconds_factor=round(factor.factor_seconds, 3), seconds_solves=round(factor.solve_seconds, 3),
            seconds_lanczos_rest=round(lanczos - factor.solve_seconds, 3),
        )
        if diagonal:
            ritz *= inv_sqrt[:, None]
        vectors = np.hstack([null, ritz])
    # Rayleigh quotients of the original pencil; unit M-norm
    norms = np.einsum("ij,ij->j", vectors, mass @ vectors)
    values = np.einsum("ij,ij->j", vectors, stiffness @ vectors) / norms
    return values, vectors / np.sqrt(norms)


def block_lanczos(
    op: Callable[[np.ndarray], np.ndarray],
    inner: Callable[[np.ndarray], np.ndarray] | None,
    locked: np.ndarray,
    k: int,
    b: int,
    max_basis: int,
    tol: float,
    rng: np.random.Generator,
    start: np.ndarray | None = None,
    *,
    op_of_inner: Callable[[np.ndarray], np.ndarray] | None = None,
    converge_per_block: int = 0,
    trace: list | None = None,
) -> tuple[np.ndarray, int, int]:
    """The ``k`` eigenvectors of largest eigenvalue of a ``B``-self-adjoint ``op``, ``B``-orthonormal.

    ``inner(x) = B x`` (``None`` for the identity); the iteration stays ``B``-orthogonal to the
    ``B``-orthonormal columns of ``locked``. Full reorthogonalization (a local pass against the
    last two blocks, then one against the whole basis), thick restart once the basis reaches
    ``max_basis`` columns. A pair is converged when its residual is at most ``tol`` times its
    Ritz value. ``start`` ``(n, b)`` is the start block (default: ``rng``'s standard normal draws).
    ``op_of_inner``, if given, computes ``op(x)`` from ``B x`` (``(S - sigma M)^-1 M x`` needs only
    ``M x``): the iteration keeps ``B`` times its newest blocks, so each step multiplies by ``B``
    3 times fewer. ``converge_per_block`` (0: test every step) skips the convergence test (an ``eigh``
    of the projected matrix) at steps where the pairs unconverged at the last test could not all have
    converged at that many a step; the stopping step is the same whenever the bound holds, and the
    returned pairs meet the residual bound in any case. ``trace``, a list, receives ``(basis size,
    unconverged pairs)`` of every test. Returns ``(vectors (n, k), restarts, basis columns at the end)``.
    """
    n, c = locked.shape
    basis = np.empty((n, c + max_basis), order="F")
    basis[:, :c] = locked
    t = np.zeros((max_basis, max_basis))
    first = rng.standard_normal((n, b)) if start is None else start
    q, _, _, b_new = _orthonormalize(first, inner, basis[:, :c], rng, passes=2)
    basis[:, c:c + b] = q
    b_prev: np.ndarray | None = None  # B times the block before the newest, while the local window is those two
    cur, local_lo, restarts, test_at = b, 0, 0, 0
    while True:
        blk = slice(cur - b, cur)
        newest = basis[:, c + cur - b:c + cur]
        w = np.asfortranarray(op_of_inner(b_new) if op_of_inner is not None else op(newest), dtype=np.float64)
        if np.may_share_memory(w, basis):  # updated in place below
            w = w.copy(order="F")
        bw = w if inner is None else np.asfortranarray(inner(w))
        scale = float(np.sqrt(np.max(np.einsum("ij,ij->j", w, bw))))
        local = basis[:, c + local_lo:c + cur]
        h_local = local.T @ bw
        w = _subtract_product(w, local, h_local)
        if inner is None:
            bw = w
        else:
            if local_lo == cur - b:  # the window is the newest block
                bw = _subtract_product(bw, b_new, h_local)
            elif local_lo == cur - 2 * b and b_prev is not None:
                bw = _subtract_product(_subtract_product(bw, b_prev, h_local[:b]), b_new, h_local[b:])
            else:  # after a restart the window holds the kept Ritz vectors
                bw = np.asfortranarray(inner(w))
        full = basis[:, :c + cur]
        h = dgemm(1.0, full, bw, trans_a=1)
        w = _subtract_product(w, full, h)
        h = h[c:]
        h[local_lo:cur] += h_local
        t[:cur, blk] = h
        t[blk, :cur] = h.T
        t[blk, blk] = 0.5 * (h[blk] + h[blk].T)
        with _one_blas_thread():
            q, r, rank, bq = _orthonormalize(w, inner, basis[:, :c + cur], rng, scale=scale)
        restart = cur + b > max_basis
        if restart or (cur >= k and cur >= test_at):
            with _one_blas_thread():
                theta, y = np.linalg.eigh(t[:cur, :cur])
            theta, y = theta[::-1], y[:, ::-1]
            residual = np.linalg.norm(r @ y[blk, :k], axis=0)
            missing = int(np.count_nonzero(residual > tol * np.abs(theta[:k])))
            if trace is not None:
                trace.append((cur, missing))
            # after a breakdown (an exactly invariant subspace) the zero residuals say nothing about
            # eigenvectors the start block missed: go on with the random directions drawn instead
            if cur >= k and rank == b and missing == 0:
                return basis[:, c:c + cur] @ y[:, :k], restarts, cur
            # fewer than ``converge_per_block`` pairs converge a block: no test before they can all have
            test_at = cur + b * max(1, missing // converge_per_block) if converge_per_block else 0
        if restart:
            if restarts == _MAX_RESTARTS:
                raise RuntimeError(
                    f"block Lanczos did not converge {k} eigenpairs in {restarts} restarts of a "
                    f"{max_basis}-vector basis; raise max_basis or tol"
                )
            keep = min(max_basis - 2 * b, k + max(b, (max_basis - k) // 2))
            kept = basis[:, c:c + cur] @ y[:, :keep]
            basis[:, c:c + keep] = kept
            basis[:, c + keep:c + keep + b] = q
            coupling = r @ y[blk, :keep]
            t[:] = 0.0
            t[np.arange(keep), np.arange(keep)] = theta[:keep]
            t[keep:keep + b, :keep] = coupling
            t[:keep, keep:keep + b] = coupling.T
            cur, local_lo, test_at = keep + b, 0, 0
            b_prev, b_new = None, bq
            restarts += 1
            continue
        basis[:, c + cur:c + cur + b] = q
        t[cur:cur + b, blk] = r
        t[blk, cur:cur + b] = r.T
        local_lo = cur - b
        cur += b
        b_prev, b_new = b_new, bq


def _subtract_product(w: np.ndarray, a: np.ndarray, h: np.ndarray) -> np.ndarray:
    """``w - a @ h``, in place when ``w`` is Fortran-ordered float64 (one BLAS ``dgemm``, no temporary)."""
    return dgemm(-1.0, a, h, 1.0, w, overwrite_c=1)


def _orthonormalize(
    w: np.ndarray,
    inner: Callable[[np.ndarray], np.ndarray] | None,
    basis: np.ndarray,
    rng: np.random.Generator,
    scale: float | None = None,
    passes: int = 0,
) -> tuple[np.ndarray, np.ndarray, int, np.ndarray]:
    """``w = q r`` with ``q`` ``B``-orthonormal, for ``w`` already ``B``-orthogonal to ``basis``; the rank; ``B q``.

    Well-conditioned blocks (the rule) take Cholesky QR twice. Otherwise ``w`` is orthogonalized
    against ``basis`` once more and factored rank-revealingly; its directions below
    ``_RANK_EPS * scale`` (an invariant subspace was found) are replaced by random ones orthogonal
    to ``basis`` and get zero rows in ``r``. ``passes`` first orthogonalizes ``w`` against
    ``basis`` that many times. ``B q`` is ``q`` itself when ``inner`` is ``None``.
    """
    bmul = (lambda x: x) if inner is None else inner
    for _ in range(passes):
        w = w - basis @ (basis.T @ bmul(w))
    b = w.shape[1]
    bw = bmul(w)
    gram = w.T @ bw
    d = np.linalg.eigvalsh(gram)
    if scale is None:
        scale = float(np.sqrt(d[-1]))
    if d[0] > max(_CHOLQR_RCOND * d[-1], (_RANK_EPS * scale) ** 2):  # condition below 1e5: CholQR2 is exact
        r = la.cholesky(gram)  # upper: w.T B w = r.T r
        q = w @ la.solve_triangular(r, np.eye(b))
        bq = bmul(q)
        again = la.cholesky(q.T @ bq)
        fix = la.solve_triangular(again, np.eye(b))
        q = q @ fix
        return q, again @ r, b, (q if inner is None else bq @ fix)
    w = w - basis @ (basis.T @ bmul(w))
    if inner is None:
        q, rr, piv = la.qr(w, mode="economic", pivoting=True)
        rank = int(np.sum(np.abs(np.diag(rr)) > _RANK_EPS * scale))
        r = np.empty_like(rr)
        r[:, piv] = rr
    else:  # SVQB then Cholesky QR in the B-inner product, dropping negligible directions
        d, u = np.linalg.eigh(w.T @ inner(w))
        rank = int(np.sum(d > (_RANK_EPS * scale) ** 2))
        d, u = d[::-1][:rank], u[:, ::-1][:, :rank]
        q = (w @ u) / np.sqrt(d)
        r = np.zeros((b, b))
        r[:rank] = np.sqrt(d)[:, None] * u.T
        if rank:
            g = la.cholesky(q.T @ inner(q))  # upper: q.T B q = g.T g
            q = la.solve_triangular(g, q.T, trans="T").T
            r[:rank] = g @ r[:rank]
        q = np.hstack([q, np.zeros((w.shape[0], b - rank))])
    if rank < b:
        r[rank:] = 0.0
        fill = rng.standard_normal((w.shape[0], b - rank))
        done = np.hstack([basis, q[:, :rank]])
        for _ in range(2):
            fill -= done @ (done.T @ bmul(fill))
        q[:, rank:] = _orthonormalize(fill, inner, done, rng)[0]
    return q, r, rank, bmul(q)


START_SPECTRA = ("cold", "cotangent")
"""Where a spectrum's Lanczos start block comes from: ``cold`` (Gaussian draws of :data:`START_VECTOR_SEED`) or
the eigenvectors of the ``cotangent`` Laplacian (lumped mass) of the same mesh (:func:`warm_eigenpairs`)."""


WARM_NOISE = 1e-2
"""Relative size of the fixed-seed Gaussian part of a warm start block (1e-4 to 1e-2 cost nothing on cat0, 1 gives the cold basis)."""


def warm_eigenpairs(
    stiffness: sp.spmatrix,
    mass: sp.spmatrix,
    k: int,
    start: np.ndarray,
    sigma: float | None = None,
    tol: float | None = None,
    *,
    block_size: int = BLOCK_SIZE,
    power: int = POWER,
    max_basis: int | None = None,
    dense_below: int = DENSE_BELOW,
    stats: dict | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """The ``k`` smallest eigenpairs, the Lanczos iteration seeded from a start subspace ``(n, s)``.

    ``start`` spans a guess of the wanted eigenvectors, e.g. those of a nearby operator (the
    cotangent Laplacian with lumped mass for the FEM mass). The block Lanczos iteration of
    :func:`laplacian_eigenpairs` then starts from ``start @ G`` (``G`` a fixed-seed Gaussian
    ``(s, block_size)``: every direction of the subspace with weight of order one) plus
    :data:`WARM_NOISE` of its norm in Gaussian directions (so that no eigenvector is left out of the
    Krylov space, as one of another symmetry class than the whole subspace would be on a
    symmetric mesh) instead of the cold Gaussian block, and stops on the same test, every pair's
    relative residual of ``OP^p`` at most ``tol`` (default :data:`TOLERANCE`); so the result is the cold solver's eigenpairs to the same
    bound, whatever ``start`` is (a poor one only costs more steps). All other arguments and
    conventions are those of :func:`laplacian_eigenpairs`.
    """
    start = np.asarray(start, dtype=np.float64)
    n = stiffness.shape[0]
    if start.ndim != 2 or start.shape[0] != n or start.shape[1] < 1:
        raise ValueError(f"start subspace of shape {start.shape} for a {n}-vertex operator; expected ({n}, s)")
    rng = np.random.default_rng(START_VECTOR_SEED)
    block = start @ rng.standard_normal((start.shape[1], block_size))
    noise = rng.standard_normal((n, block_size))
    size = np.linalg.norm(block, axis=0)
    block += noise * (WARM_NOISE * np.where(size > 0, size, 1.0) / np.linalg.norm(noise, axis=0))
    return laplacian_eigenpairs(
        stiffness, mass, k, sigma, tol, method="block", block_size=block_size, power=power, max_basis=max_basis,
        dense_below=dense_below, stats=stats, start_block=block,
    )
