"""Pure numerical kernels of the heat-kernel methods: plain functions of arrays, no plugin state.

* :func:`heat_kernel_signature` -- ``h_t(x, x) = sum_i exp(-lambda_i t) phi_i(x)^2`` from eigenpairs.
* :func:`heat_trace` -- ``sum_i exp(-lambda_i t)``, the integral of ``h_t(x, x)`` over the surface.
* :func:`log_sampled_times` -- Sun, Ovsjanikov & Guibas (2009): times between ``c/lambda_max``
  and ``c/lambda_2``, equally spaced in ``log t``.
* :func:`scale_invariant_hks` -- Bronstein & Kokkinos (2010): ``|F diff log h(alpha^tau)|``.
* :func:`ring_maxima` -- vertices whose value exceeds every other value in their neighbourhood.
* :func:`maxima_persistence` / :func:`persistent_maxima` -- 0-dimensional persistence of the
  maxima of a function on a graph (superlevel-set filtration).

Eigenvectors are taken M-orthonormal (``phi.T @ M @ phi = I``), as
:func:`shrecbench.core.geometry.spectrum.laplacian_eigenpairs` returns them, so that
``sum_i phi_i(x)^2`` is a density and ``h_t`` integrates to the heat trace.
"""

from __future__ import annotations

import numpy as np

FOUR_LN10 = 4.0 * np.log(10.0)
"""Sun et al.'s time-range constant: at ``t = 4 ln 10 / lambda`` the term ``exp(-lambda t)`` is 1e-4."""


def _as_spectrum(values: np.ndarray, vectors: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    values = np.asarray(values, dtype=np.float64).ravel()
    vectors = np.asarray(vectors, dtype=np.float64)
    if vectors.ndim != 2 or vectors.shape[1] != values.size:
        raise ValueError(f"eigenvectors {vectors.shape} do not match {values.size} eigenvalues")
    return values, vectors


def heat_kernel_signature(
    values: np.ndarray,
    vectors: np.ndarray,
    times: np.ndarray | float,
    include_constant: bool = True,
    block_rows: int = 16384,
) -> np.ndarray:
    """HKS ``(n, T)``: ``h_t(x, x) = sum_i exp(-lambda_i t) phi_i(x)^2`` for every row of ``vectors``.

    ``values`` ``(K,)`` ascending with ``values[0]`` the zero eigenvalue of the constant
    eigenfunction; ``include_constant=False`` leaves that first pair out (Sun et al.'s released
    code does, for its multi-scale descriptor). Negative round-off in eigenvalues is clipped to 0.
    Rows are processed in blocks of ``block_rows`` to bound memory.
    """
    values, vectors = _as_spectrum(values, vectors)
    times = np.atleast_1d(np.asarray(times, dtype=np.float64))
    if np.any(times <= 0):
        raise ValueError("heat kernel times must be positive")
    start = 0 if include_constant else 1
    decay = np.exp(-np.outer(np.clip(values[start:], 0.0, None), times))  # (K', T)
    out = np.empty((vectors.shape[0], times.size))
    for lo in range(0, vectors.shape[0], block_rows):
        block = vectors[lo : lo + block_rows, start:]
        out[lo : lo + block_rows] = (block * block) @ decay
    return out


def heat_trace(values: np.ndarray, times: np.ndarray | float, include_constant: bool = True) -> np.ndarray:
    """``Z(t) = sum_i exp(-lambda_i t)`` ``(T,)``: the surface integral of ``h_t(x, x)``."""
    values = np.clip(np.asarray(values, dtype=np.float64).ravel(), 0.0, None)
    times = np.atleast_1d(np.asarray(times, dtype=np.float64))
    start = 0 if include_constant else 1
    return np.exp(-np.outer(times, values[start:])).sum(axis=1)


def scaled_hks(
    values: np.ndarray, vectors: np.ndarray, times: np.ndarray, include_constant: bool = False
) -> np.ndarray:
    """Sun et al.'s scaled HKS: ``h_t(x, x) / Z(t)``, each time divided by its heat trace."""
    hks = heat_kernel_signature(values, vectors, times, include_constant)
    return hks / heat_trace(values, times, include_constant)[None, :]


def first_nonzero_eigenvalue(values: np.ndarray, rel_tol: float = 1e-8) -> float:
    """The smallest eigenvalue above ``rel_tol * max(values)`` (``lambda_2`` of a connected shape)."""
    values = np.asarray(values, dtype=np.float64).ravel()
    positive = values[values > rel_tol * values.max()]
    if positive.size == 0:
        raise ValueError("the spectrum has no nonzero eigenvalue")
    return float(positive.min())


def log_sampled_times(
    values: np.ndarray, count: int = 100, min_factor: float = FOUR_LN10, max_factor: float = FOUR_LN10
) -> np.ndarray:
    """``count`` times from ``min_factor / lambda_max`` to ``max_factor / lambda_2``, equally spaced in log.

    ``lambda_max`` is the largest eigenvalue given (``lambda_K`` of a K-term expansion) and
    ``lambda_2`` the first nonzero one. Sun et al. (2009) use ``4 ln 10`` at both ends.
    """
    if count < 1:
        raise ValueError("count must be >= 1")
    values = np.asarray(values, dtype=np.float64).ravel()
    t_min = min_factor / float(values.max())
    t_max = max_factor / first_nonzero_eigenvalue(values)
    if not 0 < t_min <= t_max:
        raise ValueError(f"empty time range [{t_min:g}, {t_max:g}]")
    return np.geomspace(t_min, t_max, count)


def scale_invariant_hks(hks: np.ndarray, n_frequencies: int = 6) -> np.ndarray:
    """Bronstein & Kokkinos (2010) SI-HKS from an HKS sampled at ``t = alpha^tau``, ``tau`` equally spaced.

    ``log`` turns the scaling ``h -> beta^-2 h(t / beta^2)`` into an additive constant and a
    shift in ``tau``; the finite difference along ``tau`` removes the constant, the magnitude of
    the discrete Fourier transform the shift. Returns the first ``n_frequencies`` magnitudes
    (the zero frequency first), ``(n, n_frequencies)``; the input is real, so they come from the
    real transform (``rfft``, a quarter of the complex one's time) unless more than half are asked.
    """
    hks = np.asarray(hks, dtype=np.float64)
    if hks.ndim != 2 or hks.shape[1] < 2:
        raise ValueError("SI-HKS needs an (n, T) HKS with T >= 2 time samples")
    if np.any(hks <= 0):
        raise ValueError("SI-HKS needs a positive HKS (include the constant eigenpair)")
    derivative = np.diff(np.log(hks), axis=1)
    if n_frequencies > derivative.shape[1]:
        raise ValueError(f"{n_frequencies} frequencies asked of {derivative.shape[1]} samples")
    if n_frequencies <= derivative.shape[1] // 2 + 1:
        return np.abs(np.fft.rfft(derivative, axis=1)[:, :n_frequencies])
    return np.abs(np.fft.fft(derivative, axis=1)[:, :n_frequencies])


def ring_maxima(values: np.ndarray, indptr: np.ndarray, indices: np.ndarray) -> np.ndarray:
    """Indices of the vertices whose value is strictly above every other value in their neighbourhood.

    The neighbourhood of ``i`` is ``indices[indptr[i]:indptr[i+1]]`` (CSR, ``i`` itself may be
    in it and is ignored), e.g. a :class:`~shrecbench.core.geometry.rings.KRings`. Vertices with
    an empty neighbourhood (isolated) are never maxima.
    """
    values = np.asarray(values, dtype=np.float64).ravel()
    indptr = np.asarray(indptr, dtype=np.int64)
    indices = np.asarray(indices, dtype=np.int64)
    n = indptr.size - 1
    rows = np.repeat(np.arange(n), np.diff(indptr))
    others = values[indices]
    others[indices == rows] = -np.inf
    sizes = np.diff(indptr)
    neighbour_max = np.full(n, np.inf)
    nonempty = sizes > 0
    neighbour_max[nonempty] = np.maximum.reduceat(others, indptr[:-1][nonempty])
    return np.flatnonzero(values > neighbour_max)


def _strict_ranks(values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(rank, order)`` of a strict total order on the vertices: by value, ties by index."""
    order = np.lexsort((np.arange(values.size), values))
    rank = np.empty(values.size, dtype=np.int64)
    rank[order] = np.arange(values.size)
    return rank, order


def _find(parent: np.ndarray, x: int) -> int:
    root = x
    while parent[root] != root:
        root = parent[root]
    while parent[x] != root:
        parent[x], x = root, parent[x]
    return root


def maxima_persistence(values: np.ndarray, edges: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """0-dimensional persistence of the maxima of ``values`` on a graph, superlevel-set filtration.

    Vertex ``i`` enters at level ``values[i]``, edge ``(i, j)`` at ``min(values[i], values[j])``
    (as levels decrease). Every connected component is born at a local maximum and dies when it
    merges into a component with a higher maximum (the elder rule); its persistence is
    ``birth - death``. Returns ``(maxima, persistence)``, sorted by vertex: the graph's local
    maxima (ties broken by vertex index) and their persistence, ``inf`` for the highest maximum of
    each connected component. Vertices on no edge are left out.

    Every vertex reaches its basin's maximum by steepest ascent inside any superlevel set that
    holds it, so the superlevel components are those of the *basin graph*: one node per maximum,
    an edge between adjacent basins at the highest ``min(values[i], values[j])`` over the edges
    between them. Steepest ascent is vectorized (pointer jumping); the union-find of the elder
    rule runs over basin pairs only (a few per maximum), not over vertices.
    """
    values = np.asarray(values, dtype=np.float64).ravel()
    n = values.size
    edges = np.asarray(edges, dtype=np.int64).reshape(-1, 2)
    edges = edges[edges[:, 0] != edges[:, 1]]
    if edges.size == 0:
        return np.empty(0, dtype=np.int64), np.empty(0)
    rank, order = _strict_ranks(values)
    used = np.zeros(n, dtype=bool)
    used[edges.ravel()] = True

    # steepest ascent: every vertex points to its highest neighbour when that one is higher
    rows = np.concatenate([edges[:, 0], edges[:, 1]])
    cols = np.concatenate([edges[:, 1], edges[:, 0]])
    best = np.full(n, -1, dtype=np.int64)
    np.maximum.at(best, rows, rank[cols])
    pointer = np.arange(n)
    up = best > rank
    pointer[up] = order[best[up]]
    while True:
        jumped = pointer[pointer]
        if np.array_equal(jumped, pointer):
            break
        pointer = jumped
    maxima = np.flatnonzero(used & (pointer == np.arange(n)))

    # basin graph: for each pair of adjacent basins, the highest edge between them (its saddle)
    a, b = pointer[edges[:, 0]], pointer[edges[:, 1]]
    cross = a != b
    lo, hi = np.minimum(a, b)[cross], np.maximum(a, b)[cross]
    saddle = np.minimum(rank[edges[cross, 0]], rank[edges[cross, 1]])
    by_pair = np.lexsort((-saddle, hi, lo))
    lo, hi, saddle = lo[by_pair], hi[by_pair], saddle[by_pair]
    first = np.ones(lo.size, dtype=bool)
    first[1:] = (lo[1:] != lo[:-1]) | (hi[1:] != hi[:-1])
    lo, hi, saddle = lo[first], hi[first], saddle[first]

    # elder rule: merge basins from the highest saddle down; the lower maximum dies
    persistence = np.full(n, np.inf)
    parent = np.arange(n)
    top = np.arange(n)  # the highest maximum of each component, at its root
    for k in np.argsort(-saddle, kind="stable"):
        ra, rb = _find(parent, int(lo[k])), _find(parent, int(hi[k]))
        if ra == rb:
            continue
        elder, younger = (top[ra], top[rb]) if rank[top[ra]] > rank[top[rb]] else (top[rb], top[ra])
        persistence[younger] = values[younger] - values[order[saddle[k]]]
        parent[rb] = ra
        top[ra] = elder
    return maxima, persistence[maxima]


def persistent_maxima(values: np.ndarray, edges: np.ndarray, alpha: float) -> np.ndarray:
    """The maxima of ``values`` on the graph whose persistence exceeds ``alpha`` (sorted indices).

    The highest maximum of each connected component (infinite persistence) is always kept.
    Zero-persistence pairs (a vertex tied with a neighbour) are never maxima.
    """
    maxima, persistence = maxima_persistence(values, edges)
    return maxima[(persistence > alpha) & (persistence > 0)]
