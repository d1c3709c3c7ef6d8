"""Pure, batched kernels of the 3D Harris detector (Sipiran & Bustos 2010; SHREC'10 H1-3).

Every function works on plain arrays for many vertices at once; no Python loop runs over the
vertices (loops run over ring levels and over pieces of entries; the one per-vertex loop is
compiled, in :mod:`.compiled`). The pipeline per
vertex ``x`` is

1. its neighbourhood: the fixed k-ring, or the adaptive rings of the paper, grown ring by ring
   until they reach delta;
2. the moments of the neighbourhood about ``x`` up to degree 4, in one compiled breadth-first
   pass per vertex that sums the offsets' monomials as it reaches them
   (:func:`grow_neighbourhoods`, numba; the sparse-product rings of :func:`ring_growth` with the
   entry-by-entry sums of :func:`accumulate_moments` are its reference and its fallback);
3. from them, the PCA frame (normal = least variance) and the least-squares quadric
   ``z = a u^2 + b uv + c v^2 + d u + e v + g`` in that frame, with the Gaussian window centred
   on ``x`` or on the centroid (:func:`fit_quadrics`);
4. the Gaussian-weighted integrals of the derivative products, in closed form
   (:func:`structure_tensor`), and the response ``det(E) - k tr(E)^2`` (:func:`harris_response`),

then the selection: the local maxima of the response (:func:`local_maxima`), either the strongest
given number of them (:func:`select_strongest`) or the greedy clustering of Sipiran & Bustos
(:func:`select_clustering`).
"""

from __future__ import annotations

import itertools
from collections.abc import Iterable, Iterator
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.spatial import cKDTree

from shrecbench.core import compiled_module
from shrecbench.core.geometry.rings import KRings

MIN_POINTS = 6
"""A quadric has six coefficients: smaller neighbourhoods get no response (as in Sipiran & Bustos)."""

_BASIS = ((2, 0), (1, 1), (0, 2), (1, 0), (0, 1), (0, 0))
"""Exponents (i, j) of the quadric's basis u^i v^j, in the order of its coefficients a..g."""


# -- neighbourhoods ------------------------------------------------------------------------------


@dataclass(frozen=True)
class NeighbourhoodChunk:
    """Some neighbourhood entries: vertex ``cols[i]`` belongs to the neighbourhood of ``rows[i]``.

    ``rows`` is non-decreasing; ``offsets`` ``(3, m)`` holds ``x_cols - x_rows``; ``hop`` is the
    ring these entries lie on, or ``None`` when the chunk mixes rings.
    """

    rows: np.ndarray
    cols: np.ndarray
    offsets: np.ndarray
    hop: int | None = None

    @property
    def distance(self) -> np.ndarray:
        return np.sqrt(np.einsum("ij,ij->j", self.offsets, self.offsets))


def _chunk(
    coords: np.ndarray, owners: np.ndarray, counts: np.ndarray, cols: np.ndarray, hop: int | None
) -> NeighbourhoodChunk:
    """Entries of the rows ``owners`` (sorted), ``counts[i]`` of them for ``owners[i]``."""
    offsets = np.take(coords, cols, axis=1)
    offsets -= np.repeat(np.take(coords, owners, axis=1), counts, axis=1)
    return NeighbourhoodChunk(np.repeat(owners, counts), cols, offsets, hop)


def _step_matrix(adjacency: sp.spmatrix) -> sp.csr_matrix:
    step = (sp.csr_matrix(adjacency) != 0).astype(bool)
    step.sort_indices()
    return step


@dataclass(frozen=True)
class RingLevel:
    """Ring ``hop`` of the rows still growing: ``ring`` ``(active.size, n)`` (boolean CSR) holds ring
    ``hop`` of row ``rows[active[i]]`` in its row ``i``, ``farthest`` its largest distance to that
    row's vertex (``-inf`` for an empty ring)."""

    hop: int
    active: np.ndarray
    ring: sp.csr_matrix
    farthest: np.ndarray


def ring_growth(
    step: sp.csr_matrix, vertices: np.ndarray, rows: np.ndarray, delta: float, max_k: int
) -> Iterator[RingLevel]:
    """The paper's adaptive rings of the vertices ``rows``, one level at a time, by sparse products.

    Vertex ``x`` grows its rings until ``rho(x)``, the smallest ``k`` for which
    ``d(x, R_k(x)) = max_{x' in R_k(x)} |x - x'| >= delta`` (``R_k`` the ring at exactly ``k``
    edges); growth also stops when the rings are exhausted (a small component) or at ``max_k``.
    Level ``k`` holds ring ``k`` of every row with ``rho >= k`` (each ring's columns sorted), so
    ``rho(x)`` is the last level that holds ``x``. ``vertices`` is ``(n, 3)``. All rows grow
    together: ring ``k + 1`` is the neighbours of ring ``k`` (one sparse product with the 0/1
    adjacency ``step``) minus rings ``k`` and ``k - 1``. This is the reference (and the fallback
    without numba) of the compiled :func:`grow_neighbourhoods`.
    """
    if delta <= 0 or max_k < 1:
        raise ValueError(f"need delta > 0 and max_k >= 1, got {delta} and {max_k}")
    return _scipy_levels(step, vertices, rows, delta, max_k)


def _scipy_levels(step, vertices, rows, delta, max_k) -> Iterator[RingLevel]:
    n, b = step.shape[0], rows.size
    active = np.arange(b)
    previous = sp.csr_matrix((b, n), dtype=bool)
    front = sp.csr_matrix((np.ones(b, dtype=bool), rows, np.arange(b + 1)), shape=(b, n))
    for hop in range(1, max_k + 1):
        # A ring's neighbours lie on the rings before, at and after it: exclude the first two.
        ring = ((front @ step) > (previous + front)).tocsr()
        ring.sort_indices()
        counts = np.diff(ring.indptr)
        offsets = np.take(vertices, ring.indices, axis=0)
        offsets -= np.repeat(np.take(vertices, rows[active], axis=0), counts, axis=0)
        nonempty = counts > 0
        farthest = np.full(active.size, -np.inf)
        if offsets.size:
            squared = offsets[:, 0] * offsets[:, 0] + offsets[:, 1] * offsets[:, 1] + offsets[:, 2] * offsets[:, 2]
            farthest[nonempty] = np.sqrt(np.maximum.reduceat(squared, ring.indptr[:-1][nonempty]))
        yield RingLevel(hop, active, ring, farthest)
        keep = np.flatnonzero(nonempty & (farthest < delta))
        if keep.size == 0:
            return
        previous, front, active = front[keep], ring[keep], active[keep]


def adaptive_levels(
    adjacency: sp.spmatrix, vertices: np.ndarray, delta: float, max_k: int
) -> Iterator[NeighbourhoodChunk]:
    """The adaptive rings of all vertices (:func:`ring_growth`) as chunks of entries, one per
    level, level 0 being every vertex itself."""
    vertices = np.ascontiguousarray(vertices, dtype=np.float64)
    n = vertices.shape[0]
    coords = np.ascontiguousarray(vertices.T)
    identity = np.arange(n)
    yield _chunk(coords, identity, np.ones(n, dtype=np.int64), identity, 0)
    for level in ring_growth(_step_matrix(adjacency), vertices, identity, delta, max_k):
        ring = level.ring
        yield _chunk(coords, level.active, np.diff(ring.indptr), ring.indices.astype(np.int64), level.hop)


def adaptive_rings(
    adjacency: sp.spmatrix, vertices: np.ndarray, delta: float, max_k: int
) -> tuple[KRings, np.ndarray]:
    """The adaptive neighbourhoods as :class:`KRings` (rows sorted by hop, then index) and ``rho``."""
    n = adjacency.shape[0]
    levels = []
    for chunk in adaptive_levels(adjacency, vertices, delta, max_k):
        order = np.lexsort((chunk.cols, chunk.rows))
        levels.append((chunk.rows[order], chunk.cols[order]))
    per_level = [np.bincount(rows, minlength=n) for rows, _ in levels]
    rho = np.zeros(n, dtype=np.int64)
    for hop, count in enumerate(per_level):
        rho[count > 0] = hop
    indptr = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(np.sum(per_level, axis=0), out=indptr[1:])
    indices = np.empty(indptr[-1], dtype=np.int64)
    hops = np.empty(indptr[-1], dtype=np.int32)
    cursor = indptr[:-1].copy()
    for hop, ((rows, cols), count) in enumerate(zip(levels, per_level)):
        start = np.zeros(n + 1, dtype=np.int64)
        np.cumsum(count, out=start[1:])
        dest = cursor[rows] + (np.arange(rows.size) - start[rows])
        indices[dest] = cols
        hops[dest] = hop
        cursor += count
    return KRings(k=int(rho.max(initial=0)), indptr=indptr, indices=indices, hops=hops), rho


# -- moments -------------------------------------------------------------------------------------


def _exponents(degree: int) -> list[tuple[int, int, int]]:
    return [(i, j, degree - i - j) for i in range(degree, -1, -1) for j in range(degree - i, -1, -1)]


_MONOMIALS = tuple(e for degree in range(1, 5) for e in _exponents(degree))
"""Exponents ``(i, j, k)`` of the monomials ``x^i y^j z^k`` of degree 1 to 4 (34 of them)."""
_MONOMIAL_INDEX = {e: i for i, e in enumerate(_MONOMIALS)}
_DEGREE_BLOCKS = {d: slice(_MONOMIALS.index(_exponents(d)[0]), _MONOMIALS.index(_exponents(d)[-1]) + 1)
                  for d in range(1, 5)}
"""The columns of each degree in :data:`_MONOMIALS` (ordered as :func:`_exponents`)."""


def _tensor_index(degree: int) -> np.ndarray:
    """For every multi-index of a symmetric 3^degree tensor, the monomial that holds its value."""
    index = np.empty((3,) * degree, dtype=np.int64)
    for multi in itertools.product(range(3), repeat=degree):
        index[multi] = _MONOMIAL_INDEX[(multi.count(0), multi.count(1), multi.count(2))]
    return index


_TENSOR_INDEX = {degree: _tensor_index(degree) for degree in range(1, 5)}


@dataclass(frozen=True)
class NeighbourhoodMoments:
    """Raw moments of every neighbourhood about its own vertex ``x``.

    ``count`` ``(n,)`` is the number of points, ``sums`` ``(n, 34)`` the sums of the monomials of
    :data:`_MONOMIALS` of ``x' - x`` over the neighbourhood, ``radius`` ``(n,)`` ``max |x' - x|``.
    Everything the PCA and the quadric fit need is a function of these (rotation acts on the
    moment tensors), so a neighbourhood's points are visited once.
    """

    count: np.ndarray
    sums: np.ndarray
    radius: np.ndarray


def _monomial_plan() -> list[tuple[int, int, int]]:
    """How to build each monomial row of :data:`_MONOMIALS` as the product of two earlier rows
    (``-1`` marks x, y, z themselves): ``(row, left, right)``."""
    plan, seen = [], {}
    for row, e in enumerate(_MONOMIALS):
        degree = sum(e)
        if degree == 1:
            plan.append((row, -1, -1))
        else:
            low = 1 if degree < 4 else 2
            for left_e, left in seen.items():
                right_e = tuple(p - q for p, q in zip(e, left_e))
                if sum(left_e) == low and min(right_e) >= 0 and right_e in seen:
                    plan.append((row, left, seen[right_e]))
                    break
            else:
                raise AssertionError(f"no product plan for {e}")
        seen[e] = row
    return plan


_PLAN = _monomial_plan()


def accumulate_moments(
    chunks: Iterable[NeighbourhoodChunk], n: int, piece_entries: int = 1 << 15
) -> NeighbourhoodMoments:
    """The moments summed directly from the offsets ``x' - x`` of every entry.

    Each chunk is cut into pieces of ``piece_entries``; a piece's monomials fill one
    ``(34, m)`` block (degree-3 and -4 rows are products of earlier rows) that a single
    ``reduceat`` sums per vertex. Offsets are taken about each vertex itself: no cancellation.
    """
    count = np.zeros(n)
    sums = np.zeros((len(_MONOMIALS), n))
    radius2 = np.zeros(n)
    block = np.empty((len(_MONOMIALS), piece_entries))
    squares = [_MONOMIAL_INDEX[e] for e in ((2, 0, 0), (0, 2, 0), (0, 0, 2))]
    for chunk in chunks:
        for lo in range(0, chunk.rows.size, piece_entries):
            rows = chunk.rows[lo : lo + piece_entries]
            m = rows.size
            mono = block[:, :m]
            mono[:3] = chunk.offsets[:, lo : lo + m]
            for row, left, right in _PLAN[3:]:
                np.multiply(mono[left], mono[right], out=mono[row])
            starts = np.flatnonzero(np.concatenate([[True], rows[1:] != rows[:-1]]))
            owners = rows[starts]  # distinct within a piece: rows are sorted
            count[owners] += np.diff(np.append(starts, m))
            sums[:, owners] += np.add.reduceat(mono, starts, axis=1)
            reach = np.maximum.reduceat(mono[squares[0]] + mono[squares[1]] + mono[squares[2]], starts)
            radius2[owners] = np.maximum(radius2[owners], reach)
    return NeighbourhoodMoments(count, np.ascontiguousarray(sums.T), np.sqrt(radius2))


def _compiled(backend: str):  # type: ignore[no-untyped-def]
    """The numba module of this plugin for ``backend`` (:data:`shrecbench.core.BACKENDS`), or ``None``."""
    return compiled_module(f"{__package__}.compiled", backend)


@dataclass(frozen=True)
class GrownNeighbourhoods:
    """Ring neighbourhoods of every vertex: their ``moments``, ``rho`` ``(n,)`` (the outermost
    ring each holds, 0 for an isolated vertex) and ``outer`` ``(n,)`` (``d(x, R_rho(x))``, the
    farthest point of that ring from ``x``)."""

    moments: NeighbourhoodMoments
    rho: np.ndarray
    outer: np.ndarray


def grow_neighbourhoods(
    adjacency: sp.spmatrix, vertices: np.ndarray, delta: float, max_k: int, backend: str = "auto"
) -> GrownNeighbourhoods:
    """The rings of :func:`ring_growth` of every vertex (the paper's adaptive neighbourhoods;
    with ``delta = inf`` the fixed ``max_k``-rings) and their moments.

    With numba, one compiled breadth-first pass per vertex grows its rings and sums the monomials
    of the offsets as it reaches them (:func:`.compiled.ring_neighbourhood_moments`); the scipy
    backend grows all rows together by sparse products and sums entry by entry. Both take the
    offsets about ``x`` itself (no shift, no cancellation) and agree to rounding (tested).
    ``backend`` is one of :data:`shrecbench.core.BACKENDS`.
    """
    if delta <= 0 or max_k < 1:
        raise ValueError(f"need delta > 0 and max_k >= 1, got {delta} and {max_k}")
    compiled = _compiled(backend)
    vertices = np.ascontiguousarray(vertices, dtype=np.float64)
    if compiled is not None:
        step = _step_matrix(adjacency)
        count, sums, radius, rho, outer = compiled.ring_neighbourhood_moments(
            step.indptr.astype(np.int64, copy=False), step.indices.astype(np.int64, copy=False),
            vertices, float(delta), int(max_k))
        return GrownNeighbourhoods(NeighbourhoodMoments(count, sums, radius), rho, outer)
    n = vertices.shape[0]
    rho, outer, chunks = np.zeros(n, dtype=np.int64), np.zeros(n), []
    for chunk in adaptive_levels(adjacency, vertices, delta, max_k):
        if chunk.hop and chunk.rows.size:
            starts = np.flatnonzero(np.concatenate([[True], chunk.rows[1:] != chunk.rows[:-1]]))
            rho[chunk.rows[starts]] = chunk.hop
            outer[chunk.rows[starts]] = np.maximum.reduceat(chunk.distance, starts)
        chunks.append(chunk)
    return GrownNeighbourhoods(accumulate_moments(chunks, n), rho, outer)


@dataclass(frozen=True)
class QuadricFits:
    """Per-vertex local fits. ``coefficients`` ``(n, 6)`` are ``(a, b, c, d, e, g)`` of
    ``z = a u^2 + b uv + c v^2 + d u + e v + g`` in mesh units, in the frame ``frames`` ``(n, 3, 3)``
    (rows: the axes u, v and the normal z) with the origin at the window centre; ``counts`` ``(n,)``
    are the neighbourhood sizes and ``valid`` the rows with at least :data:`MIN_POINTS` points."""

    coefficients: np.ndarray
    frames: np.ndarray
    counts: np.ndarray
    valid: np.ndarray


MAX_COEFFICIENT = 100.0
"""In coordinates scaled to the unit ball the data satisfy ``|z| <= 1``: a quadric coefficient
above this is extrapolation from a degenerate point layout, and the fit is redone truncated."""

TRUNCATION = 1e-6
"""Relative eigenvalue cut-off of the normal matrix in such a truncated (minimum-norm) fit."""


def fit_quadrics(moments: NeighbourhoodMoments, window_center: str = "vertex") -> QuadricFits:
    """PCA frames and least-squares quadrics of every neighbourhood, batched over the vertices.

    The covariance about the centroid gives the frame (batched ``eigh``; the eigenvector of the
    smallest eigenvalue is the normal z). The moments, scaled by the neighbourhood radius for
    conditioning, are rotated into that frame (:func:`_frame_moments`), which gives the 6x6
    normal equations of the quadric with the origin at ``x``. A degenerate layout (points nearly
    on a line or a conic) makes that system ill-conditioned; where the solution has a scaled
    coefficient above :data:`MAX_COEFFICIENT` it is replaced by the minimum-norm solution with
    eigenvalues below :data:`TRUNCATION` times the largest dropped (:func:`_solve_truncated`).
    With ``window_center="centroid"`` the same surface is re-expanded about the centroid's projection.
    """
    if window_center not in ("vertex", "centroid"):
        raise ValueError(f"window_center must be 'vertex' or 'centroid', got {window_center!r}")
    count = moments.count
    n = count.size
    safe_count = np.maximum(count, 1.0)
    radius = np.where(moments.radius > 0, moments.radius, 1.0)
    degrees = np.array([sum(e) for e in _MONOMIALS])
    scaled_sums = moments.sums / radius[:, None] ** degrees  # moments of (x' - x) / radius
    mean = scaled_sums[:, _TENSOR_INDEX[1]] / safe_count[:, None]
    cov = scaled_sums[:, _TENSOR_INDEX[2]] / safe_count[:, None, None] - mean[:, :, None] * mean[:, None, :]
    _, vectors = np.linalg.eigh(cov)  # ascending eigenvalues: column 0 is the normal
    frames = np.stack([vectors[:, :, 2], vectors[:, :, 1], vectors[:, :, 0]], axis=1)
    rotated = _frame_moments(np.ascontiguousarray(scaled_sums.T), frames)

    def moment(i: int, j: int, k: int = 0) -> np.ndarray:  # sum of u^i v^j z^k, scaled
        return count if i + j + k == 0 else rotated[(i, j, k)]

    normal = np.stack([np.stack([moment(p[0] + q[0], p[1] + q[1]) for q in _BASIS], axis=1) for p in _BASIS], axis=1)
    rhs = np.stack([moment(p[0], p[1], 1) for p in _BASIS], axis=1)
    scaled = _solve_ridge(normal, rhs)
    wild = ~(np.abs(scaled).max(axis=1) <= MAX_COEFFICIENT)
    if wild.any():
        scaled[wild] = _solve_truncated(normal[wild], rhs[wild], TRUNCATION)
    # Back from coordinates divided by the radius r to mesh units: z = r f(u / r, v / r).
    inverse, ones = 1 / radius, np.ones(n)
    coefficients = scaled * np.column_stack([inverse, inverse, inverse, ones, ones, radius])
    if window_center == "centroid":
        shift = np.einsum("nij,nj->ni", frames, mean * radius[:, None])
        coefficients = recentre(coefficients, shift[:, 0], shift[:, 1])
    valid = count >= MIN_POINTS
    coefficients[~valid] = 0.0
    return QuadricFits(coefficients, frames, count.astype(np.int64), valid)


def _contraction_index(degree: int) -> np.ndarray:
    """``(3, T_{d-1})``: row ``[a][i]`` is the degree-``d`` monomial ``x_a`` times the ``i``-th of degree ``d - 1``."""
    index = {e: i for i, e in enumerate(_exponents(degree))}
    return np.array([[index[tuple(p + (q == axis) for q, p in enumerate(e))] for e in _exponents(degree - 1)]
                     for axis in range(3)])


_CONTRACTION_INDEX = {degree: _contraction_index(degree) for degree in range(1, 5)}
_FIT_EXPONENTS = tuple((i, j, 0) for i in range(5) for j in range(5 - i) if i + j > 0) + tuple(
    (i, j, 1) for i in range(3) for j in range(3 - i))
"""The frame moments ``sum u^i v^j z^k`` the quadric fit needs (besides the count)."""


def _frame_moments(sums: np.ndarray, frames: np.ndarray) -> dict[tuple[int, int, int], np.ndarray]:
    """``sum u^i v^j z^k`` for :data:`_FIT_EXPONENTS`, from the sums ``(34, n)`` (rows
    :data:`_MONOMIALS`) in mesh axes and the frames ``(n, 3, 3)`` (rows u, v, z).

    One frame coordinate at a time: ``sum (f . p) p^b = sum_a f_a sum p^(b + e_a)`` turns sums of
    degree ``m`` into sums of degree ``m - 1`` weighted by that coordinate; the partial results
    are shared between the exponents.
    """
    axes = [np.ascontiguousarray(frames[:, f, :].T) for f in range(3)]  # (mesh axis, n) per frame axis
    cache: dict[tuple[int, tuple[int, int, int]], np.ndarray] = {}

    def weighted(degree: int, e: tuple[int, int, int]) -> np.ndarray:  # (T_{degree - |e|}, n)
        if (degree, e) not in cache:
            if sum(e) == 0:
                cache[degree, e] = sums[_DEGREE_BLOCKS[degree]]
            else:
                f = next(a for a in range(3) if e[a])
                lower = tuple(p - (q == f) for q, p in enumerate(e))
                table, index = weighted(degree, lower), _CONTRACTION_INDEX[degree - sum(lower)]
                cache[degree, e] = sum(axes[f][a] * table[index[a]] for a in range(3))
        return cache[degree, e]

    return {e: weighted(sum(e), e)[0] for e in _FIT_EXPONENTS}


def recentre(coefficients: np.ndarray, du: np.ndarray, dv: np.ndarray) -> np.ndarray:
    """The coefficients of the same quadric with the origin moved to ``(du, dv)``."""
    a, b, c, d, e, g = coefficients.T
    return np.column_stack([
        a, b, c,
        d + 2 * a * du + b * dv,
        e + b * du + 2 * c * dv,
        g + a * du * du + b * du * dv + c * dv * dv + d * du + e * dv,
    ])


def _solve_ridge(matrix: np.ndarray, rhs: np.ndarray, ridge: float = 1e-14) -> np.ndarray:
    """Batched solution of symmetric PSD systems, with a ridge of ``ridge * trace / size`` that
    only keeps exactly singular systems (too few distinct points) solvable."""
    size = matrix.shape[1]
    trace = np.trace(matrix, axis1=1, axis2=2)
    regular = matrix + (ridge * trace / size)[:, None, None] * np.eye(size)
    return np.linalg.solve(regular, rhs[..., None])[..., 0]


def _solve_truncated(matrix: np.ndarray, rhs: np.ndarray, rcond: float) -> np.ndarray:
    """Batched minimum-norm solutions of symmetric PSD systems, eigenvalues under ``rcond`` x max dropped."""
    values, vectors = np.linalg.eigh(matrix)
    keep = values > rcond * values[:, -1:]
    inverse = np.where(keep, 1.0 / np.where(keep, values, 1.0), 0.0)
    return np.einsum("nij,nj->ni", vectors, np.einsum("nji,nj->ni", vectors, rhs) * inverse)


# -- the Harris operator -------------------------------------------------------------------------


def structure_tensor(coefficients: np.ndarray, sigma: np.ndarray | float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``A, B, C`` of ``E``: the unit-mass Gaussian averages of ``f_u^2``, ``f_v^2``, ``f_u f_v``.

    With ``f = a u^2 + b uv + c v^2 + d u + e v + g`` and the window
    ``exp(-(u^2 + v^2) / 2 sigma^2) / (2 pi sigma^2)`` centred at the origin, the integrals over
    the plane are ``A = d^2 + sigma^2 (4a^2 + b^2)``, ``B = e^2 + sigma^2 (b^2 + 4c^2)``,
    ``C = de + 2 sigma^2 b (a + c)``. Multiply by :func:`window_mass` for another normalization.
    """
    a, b, c, d, e = (coefficients[:, i] for i in range(5))
    s2 = np.asarray(sigma, dtype=np.float64) ** 2
    return d * d + s2 * (4 * a * a + b * b), e * e + s2 * (b * b + 4 * c * c), d * e + 2 * s2 * b * (a + c)


def window_mass(sigma: np.ndarray | float, normalization: str) -> np.ndarray | float:
    """The integral of the Gaussian window: 1 for ``"unit"``; ``sqrt(2 pi) sigma`` for ``"paper"``,
    the prefactor ``1 / (sqrt(2 pi) sigma)`` printed in SHREC'10 times ``2 pi sigma^2``."""
    if normalization == "unit":
        return 1.0
    if normalization == "paper":
        return np.sqrt(2 * np.pi) * np.asarray(sigma, dtype=np.float64)
    raise ValueError(f"normalization must be 'unit' or 'paper', got {normalization!r}")


def harris_response(a: np.ndarray, b: np.ndarray, c: np.ndarray, k: float = 0.04) -> np.ndarray:
    """``det(E) - k tr(E)^2`` for ``E = [[a, c], [c, b]]``."""
    return a * b - c * c - k * (a + b) ** 2


# -- selection -----------------------------------------------------------------------------------


def local_maxima(values: np.ndarray, indptr: np.ndarray, indices: np.ndarray) -> np.ndarray:
    """Vertices whose finite value is at least that of every neighbour in the CSR lists (a mask).

    Ties count as maxima (as in Sipiran & Bustos); a vertex without neighbours is a maximum.
    """
    n = values.size
    counts = np.diff(indptr)
    neighbour_max = np.full(n, -np.inf)
    nonempty = counts > 0
    if indices.size:
        neighbour_max[nonempty] = np.maximum.reduceat(values[indices], indptr[:-1][nonempty])
    return np.isfinite(values) & (values >= neighbour_max)


def strength_order(values: np.ndarray, candidates: np.ndarray) -> np.ndarray:
    """``candidates`` sorted by decreasing value, ties by increasing index (deterministic)."""
    candidates = np.asarray(candidates, dtype=np.int64)
    return candidates[np.lexsort((candidates, -values[candidates]))]


def select_strongest(values: np.ndarray, candidates: np.ndarray, count: int) -> np.ndarray:
    """The ``count`` candidates of highest value (all of them if there are fewer), strongest first."""
    return strength_order(values, candidates)[: max(0, int(count))]


CLUSTERING_PAIR_BUDGET = 5_000_000
"""Conflict pairs (estimated) above which :func:`select_clustering` scans sequentially instead of
building the conflict graph: the graph's memory grows with the pairs, which grow with the square
of the candidate count at a radius fixed relative to the shape (H3 on an 840k-vertex mesh: 20 GB)."""


def select_clustering(
    points: np.ndarray, values: np.ndarray, candidates: np.ndarray, radius: float,
    pair_budget: int = CLUSTERING_PAIR_BUDGET,
) -> np.ndarray:
    """Sipiran & Bustos's clustering: candidates by decreasing value, each dropped when it lies
    closer than ``radius`` (Euclidean) to one already accepted. Returns the accepted, strongest first.

    Two exact ways to the sequential greedy scan's result, chosen by the conflict pairs (closer
    than ``radius``) a sample of the candidates predicts: up to ``pair_budget`` pairs, parallel
    rounds over the conflict graph (a remaining candidate stronger than all its remaining
    neighbours is accepted and its neighbours are removed); beyond, the scan itself, one k-d tree
    ball query per *accepted* candidate (crowded balls accept few), in memory linear in the
    candidates.
    """
    order = strength_order(values, candidates)
    m = order.size
    if m == 0:
        return order
    pts = np.asarray(points, dtype=np.float64)[order]
    tree = cKDTree(pts)
    sample = pts[:: max(1, m // 1000)]
    expected_pairs = 0.5 * m * (float(np.sum(tree.query_ball_point(sample, radius, return_length=True))) / len(sample))
    if expected_pairs > pair_budget:
        return order[_clustering_scan(tree, pts, radius)]
    pairs = tree.query_pairs(radius, output_type="ndarray")
    if pairs.size:
        gap = np.linalg.norm(pts[pairs[:, 0]] - pts[pairs[:, 1]], axis=1)
        pairs = pairs[gap < radius]
    # rank = position in ``order``: a smaller rank is a stronger candidate.
    first = np.concatenate([pairs[:, 0], pairs[:, 1]])
    second = np.concatenate([pairs[:, 1], pairs[:, 0]])
    state = np.zeros(m, dtype=np.int8)  # 0 undecided, 1 accepted, -1 dropped
    while True:
        undecided = state == 0
        if not undecided.any():
            break
        live = undecided[first] & undecided[second]
        best_rival = np.full(m, m, dtype=np.int64)
        np.minimum.at(best_rival, first[live], second[live])
        accept = undecided & (np.arange(m) < best_rival)
        state[accept] = 1
        hit = accept[first] & (state[second] == 0)
        state[second[hit]] = -1
    return order[state == 1]


def _clustering_scan(tree: cKDTree, pts: np.ndarray, radius: float) -> np.ndarray:
    """The sequential greedy scan over ``pts`` (strongest first): ranks of the accepted. One ball query
    per accepted candidate; a loop over the accepted only, which a crowded radius keeps few."""
    alive = np.ones(pts.shape[0], dtype=bool)
    accepted = []
    start = 0
    while True:
        rest = alive[start:]
        if not rest.any():
            break
        i = start + int(rest.argmax())  # the strongest candidate no accepted one is near
        accepted.append(i)
        alive[i] = False
        near = np.asarray(tree.query_ball_point(pts[i], radius), dtype=np.int64)
        near = near[np.linalg.norm(pts[near] - pts[i], axis=1) < radius]
        alive[near] = False
        start = i + 1
    return np.asarray(accepted, dtype=np.int64)
