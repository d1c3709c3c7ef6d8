"""Pure kernels of the salient-point detector of Castellani et al. (2008).

Plain functions of arrays (vertex positions, normals, a CSR adjacency, a
:class:`scipy.spatial.cKDTree` of the vertices): Gaussian filtering of the vertex positions over
Euclidean balls, difference-of-Gaussians scale maps projected on the normals, Itti's map
normalization, the inhibition of non-dominant values, and non-maximum suppression.

Neighbourhoods are Euclidean balls, visited chunk by chunk of query vertices, each pair of
vertices once (:func:`~shrecbench.core.geometry.neighbours.half_ball_chunks`). Within a chunk
the Gaussian filter is a sparse matrix (rows = query vertices, columns = their neighbours,
Gaussian weights) times the homogeneous positions ``[x, y, z, 1]``: the first three columns of
the product are the weighted sums, the last the sum of the weights.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from shrecbench.core import compiled_module

from shrecbench.core.geometry.neighbours import PAIR_BUDGET, half_ball_chunks, sort_into_annuli

MAX_GRID_CELLS = 1 << 22
"""Largest dense grid the compiled kernels bucket the vertices in (its cell index takes 8 bytes
per cell; cells grow beyond that). The salient radii on michael1 need 17,010 and 252,858 cells."""


def _compiled(backend: str):  # type: ignore[no-untyped-def]
    """The ball kernels for ``backend`` (:data:`shrecbench.core.BACKENDS`): :mod:`.compiled`
    (each pair once in a uniform grid), or ``None`` for the chunked k-d tree queries and sparse
    products of this module."""
    return compiled_module(f"{__package__}.compiled", backend)


def _grid(compiled, vertices: np.ndarray, radius: float):  # type: ignore[no-untyped-def]
    """``(order, points, cells, dims, start, reach)``: the vertices bucketed in cells of edge
    ``radius / 2`` (coarser if that grid would exceed :data:`MAX_GRID_CELLS`), ``points`` the
    vertices in grid order, ``reach`` the cells to visit each way so that they cover a ball."""
    extent = vertices.max(axis=0) - vertices.min(axis=0) if vertices.size else np.zeros(3)
    size = radius / 2
    while np.prod(np.floor(extent / size) + 1) > MAX_GRID_CELLS:
        size *= 2
    reach = max(1, int(np.ceil(radius / size)))
    order, cells, dims, start = compiled.grid_order(vertices, size)
    return order, np.ascontiguousarray(vertices[order]), cells, dims, start, reach


def _positive_sigmas(sigmas: Sequence[float]) -> np.ndarray:
    sigmas = np.asarray(sigmas, dtype=np.float64)
    if sigmas.ndim != 1 or sigmas.size == 0 or np.any(~np.isfinite(sigmas)) or np.any(sigmas <= 0):
        raise ValueError("sigmas must be a non-empty list of positive numbers")
    return sigmas


def gaussian_filter_positions(
    vertices: np.ndarray,
    sigmas: Sequence[float],
    support: float = 2.5,
    tree: cKDTree | None = None,
    budget: int = PAIR_BUDGET,
    backend: str = "auto",
) -> np.ndarray:
    """Gaussian-weighted means of the vertex positions, one ``(n, 3)`` array per sigma.

    ``g(x, sigma) = sum_j w_j x_j / sum_j w_j`` with ``w_j = exp(-|x_j - x|^2 / (2 sigma^2))``
    over the vertices ``x_j`` within ``support * sigma`` of ``x`` (``x`` included). Returns
    ``(len(sigmas), n, 3)``.

    One neighbour search at the largest radius serves every sigma, and each pair of vertices is
    visited once (its weight counts for both ends). With numba (:func:`.compiled.gaussian_sums`)
    the pairs come from a uniform grid and each weight is a float64 exponential. The scipy path
    (``tree`` and ``budget`` serve it only) sorts a chunk's k-d tree pairs into the annuli
    between consecutive radii; each annulus is a CSR block ``B`` (rows = the chunk's vertices,
    columns = their later neighbours), and the filter at a sigma adds, over the blocks inside
    its radius weighted by its Gaussian (float32 exponentials), ``B @ [x, y, z, 1]`` to the rows
    and ``B.T @ [x, y, z, 1]`` to the columns.
    """
    vertices = np.ascontiguousarray(vertices, dtype=np.float64)
    sigmas = _positive_sigmas(sigmas)
    n = vertices.shape[0]
    order = np.argsort(sigmas)
    radii = support * sigmas[order]
    compiled = _compiled(backend)
    if compiled is not None:
        vertex_order, points, cells, dims, start, reach = _grid(compiled, vertices, float(radii[-1]))
        scales = -0.5 / sigmas[order] ** 2
        squarings = compiled.halvings(float(np.max(-scales * radii**2)))
        sums = compiled.gaussian_sums(points, cells, dims, start, reach, radii, scales, squarings)
        result = np.empty((sigmas.size, n, 3))
        result[np.ix_(order, vertex_order)] = sums[:, :, :3] / sums[:, :, 3:]
        return result
    tree = cKDTree(vertices) if tree is None else tree
    n_annuli = radii.size
    homogeneous = np.column_stack([vertices, np.ones(n)])
    out = np.repeat(homogeneous[None], sigmas.size, axis=0)  # every vertex weighs itself by 1
    index_type = np.int32 if n < 2**31 else np.int64
    max_chunk = max(1, (2**16 - 1) // n_annuli)
    present = np.zeros(n, dtype=bool)
    compact = np.zeros(n, dtype=index_type)
    for chunk, local, cols, dist in half_ball_chunks(tree, float(radii[-1]), budget=budget, max_chunk=max_chunk):
        m = chunk.size
        # Number the neighbours present in this chunk 0..u-1 so the products stay small.
        present[cols] = True
        touched = np.flatnonzero(present)
        present[touched] = False
        compact[touched] = np.arange(touched.size, dtype=index_type)
        perm, counts, starts = sort_into_annuli(local, cols, dist, radii, m)
        cols = compact[cols[perm]]
        d2 = (dist * dist).astype(np.float32)[perm]
        blocks = []
        for a in range(n_annuli):
            lo, hi = int(starts[a]), int(starts[a + 1])
            if hi > lo:
                indptr = np.zeros(m + 1, dtype=index_type)
                np.cumsum(counts[a], out=indptr[1:])
                block = sp.csr_matrix((np.ones(hi - lo), cols[lo:hi], indptr), shape=(m, touched.size))
                blocks.append((a, d2[lo:hi], block, block.T))
        rows_h, cols_h = homogeneous[chunk], homogeneous[touched]
        for rank, index in enumerate(order):
            # float32 exponentials are vectorized (several times faster than float64); their
            # relative error (1e-7) moves a filtered position by about 1e-7 of the ball radius.
            scale = np.float32(-0.5 / sigmas[index] ** 2)
            forward = np.zeros((m, 4))
            backward = np.zeros((touched.size, 4))
            for a, block_d2, block, transposed in blocks:
                if a <= rank:
                    block.data[:] = np.exp(block_d2 * scale)  # shared with the transpose
                    forward += block @ cols_h
                    backward += transposed @ rows_h
            out[index, chunk] += forward
            out[index, touched] += backward
    return out[:, :, :3] / out[:, :, 3:]


def dog_scale_maps(
    vertices: np.ndarray,
    normals: np.ndarray,
    sigmas: Sequence[float],
    k: float = 2.5,
    support: float = 2.5,
    tree: cKDTree | None = None,
    budget: int = PAIR_BUDGET,
    backend: str = "auto",
) -> np.ndarray:
    """Scale maps ``X_s(x) = <n(x), g(x, sigma_s) - g(x, k sigma_s)>``, shape ``(len(sigmas), n)``.

    Positive where the finer filter leaves the vertex further along its normal than the coarser
    one: at the tip of a protrusion when the normals point outwards. Sigmas shared between the
    two lists (e.g. ``5 eps = 2.5 * 2 eps``) are filtered once.
    """
    sigmas = _positive_sigmas(sigmas)
    both = np.concatenate([sigmas, k * sigmas])
    order = np.argsort(both)
    # Values equal up to rounding (k * sigma_a against sigma_b) are one filter.
    new = np.r_[True, np.diff(both[order]) > 1e-9 * both[order][1:]]
    inverse = np.empty(both.size, dtype=np.int64)
    inverse[order] = np.cumsum(new) - 1
    unique = both[order][new]
    filtered = gaussian_filter_positions(vertices, unique, support, tree, budget, backend)
    fine, coarse = filtered[inverse[: sigmas.size]], filtered[inverse[sigmas.size :]]
    return np.einsum("snd,nd->sn", fine - coarse, np.asarray(normals, dtype=np.float64))


def neighbour_max(values: np.ndarray, adjacency: sp.spmatrix) -> np.ndarray:
    """The largest value among each vertex's neighbours in ``adjacency`` (``-inf`` for none)."""
    adjacency = sp.csr_matrix(adjacency)
    result = np.full(values.shape[0], -np.inf)
    nonempty = np.diff(adjacency.indptr) > 0
    if adjacency.nnz:
        result[nonempty] = np.maximum.reduceat(values[adjacency.indices], adjacency.indptr[:-1][nonempty])
    return result


def local_maxima(values: np.ndarray, adjacency: sp.spmatrix) -> np.ndarray:
    """Boolean mask of the vertices whose value exceeds every neighbour's in ``adjacency``.

    ``adjacency`` must not list a vertex as its own neighbour.
    """
    return values > neighbour_max(values, adjacency)


def itti_normalize(values: np.ndarray, adjacency: sp.spmatrix, value_range: float = 1.0) -> np.ndarray:
    """Itti, Koch & Niebur (1998) map normalization on a mesh.

    The map is rescaled linearly to ``[0, value_range]``; with ``T`` its global maximum and
    ``t`` the mean of its other local maxima (over ``adjacency``), it is multiplied by
    ``(T - t)^2``, which promotes maps with a few strong peaks over maps with many comparable
    ones. A map whose only local maximum is the global one keeps ``T^2``; a constant map is zero.
    """
    values = np.asarray(values, dtype=np.float64)
    low, high = float(values.min()), float(values.max())
    if not high > low:
        return np.zeros_like(values)
    scaled = (values - low) * (value_range / (high - low))
    peaks = np.flatnonzero(local_maxima(scaled, adjacency))
    top = float(scaled.max())
    others = peaks[scaled[peaks] < top]
    mean_other = float(scaled[others].mean()) if others.size else 0.0
    return scaled * (top - mean_other) ** 2


def inhibit(
    maps: np.ndarray,
    tree: cKDTree,
    radii: Sequence[float],
    fraction: float = 0.85,
    adjacency: sp.spmatrix | None = None,
    budget: int = PAIR_BUDGET,
    backend: str = "auto",
) -> np.ndarray:
    """Zero, in each map, every value that does not dominate ``fraction`` of its neighbourhood.

    ``maps`` is ``(S, n)``; map ``s`` is judged over the Euclidean ball of radius ``radii[s]``
    around each vertex, plus its 1-ring in ``adjacency`` when given (so that no vertex is left
    without neighbours where edges are longer than the radius). A vertex keeps its value when
    that value is strictly greater than at least ``fraction`` of its neighbours' values (a vertex
    with no neighbour keeps it). One neighbour search at the largest radius serves every map
    (compiled, :func:`.compiled.inhibition_counts`, or chunked k-d tree queries).
    """
    maps = np.atleast_2d(np.asarray(maps, dtype=np.float64))
    radii = np.asarray(radii, dtype=np.float64)
    if radii.shape != (maps.shape[0],):
        raise ValueError("one radius per map is needed")
    n_maps, n = maps.shape
    order = np.argsort(radii)
    sorted_radii = radii[order]
    compiled = _compiled(backend)
    if sorted_radii[-1] <= 0:  # zero radii (inhibition_support = 0): the balls hold no other vertex
        below, total = np.zeros((n_maps, n)), np.zeros((n_maps, n))
    elif compiled is not None:
        points = np.ascontiguousarray(tree.data, dtype=np.float64)
        vertex_order, points, cells, dims, start, reach = _grid(compiled, points, float(sorted_radii[-1]))
        grid_below, grid_total = compiled.inhibition_counts(
            points, cells, dims, start, reach, sorted_radii, np.ascontiguousarray(maps[order][:, vertex_order]))
        below, total = np.empty((n_maps, n)), np.empty((n_maps, n))
        below[np.ix_(order, vertex_order)] = grid_below
        total[np.ix_(order, vertex_order)] = grid_total
    else:
        below, total = _ball_counts(maps, tree, sorted_radii, order, budget)
    if adjacency is not None:
        coo = sp.coo_matrix(adjacency)
        r, c = coo.row.astype(np.int64), coo.col.astype(np.int64)
        offsets = tree.data[r] - tree.data[c]
        d2 = np.einsum("ij,ij->i", offsets, offsets)
        for index in range(n_maps):
            outside = (d2 > radii[index] ** 2) & (r != c)  # ring neighbours the ball missed
            ro, co = r[outside], c[outside]
            values = maps[index]
            total[index] += np.bincount(ro, minlength=n)
            below[index] += np.bincount(ro, values[co] < values[ro], minlength=n)
    return np.where(below >= fraction * total, maps, 0.0)


def _ball_counts(
    maps: np.ndarray, tree: cKDTree, sorted_radii: np.ndarray, order: np.ndarray, budget: int
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`inhibit`'s ``(below, total)`` from chunked k-d tree pairs (the scipy path)."""
    n_maps, n = maps.shape
    below = np.zeros((n_maps, n))
    total = np.zeros((n_maps, n))
    max_chunk = max(1, (2**16 - 1) // n_maps)
    # Each pair {i, j} once: it counts as a neighbour of both, and is below one or neither.
    for chunk, local, cols, dist in half_ball_chunks(tree, float(sorted_radii[-1]), budget=budget, max_chunk=max_chunk):
        perm, _, starts = sort_into_annuli(local, cols, dist, sorted_radii, chunk.size)
        rows, cols = chunk[local[perm]], cols[perm]
        neighbours = np.zeros(n)
        for rank, index in enumerate(order):
            lo, hi = int(starts[rank]), int(starts[rank + 1])  # this map's radius takes annuli 0..rank
            neighbours += np.bincount(rows[lo:hi], minlength=n) + np.bincount(cols[lo:hi], minlength=n)
            total[index] += neighbours
            r, c = rows[:hi], cols[:hi]
            values = maps[index]
            vr, vc = values[r], values[c]
            below[index] += np.bincount(r, vc < vr, minlength=n) + np.bincount(c, vr < vc, minlength=n)
    return below, total


def non_maximum_suppression(
    values: np.ndarray,
    adjacency: sp.spmatrix,
    threshold: float = 0.3,
    neighbourhood: str = "component",
) -> np.ndarray:
    """Vertices that are local maxima of ``values`` and above ``threshold`` times its global maximum.

    ``neighbourhood="component"``: the neighbourhood of a vertex grows through ``adjacency``
    while it meets non-zero values (its connected component of non-zero vertices), so each
    component yields at most one point, its maximum (ties: the lowest index). ``"ring"``: a
    vertex is a maximum when it exceeds all its neighbours in ``adjacency`` (pass a k-ring matrix
    without its diagonal for k rings). Returns sorted vertex indices.
    """
    values = np.asarray(values, dtype=np.float64)
    top = float(values.max()) if values.size else 0.0
    if not top > 0:
        return np.zeros(0, dtype=np.int64)
    above = values > threshold * top
    if neighbourhood == "ring":
        return np.flatnonzero(above & local_maxima(values, adjacency))
    if neighbourhood != "component":
        raise ValueError(f"unknown neighbourhood {neighbourhood!r}; use 'component' or 'ring'")
    nonzero = np.flatnonzero(values != 0)
    sub = sp.csr_matrix(adjacency)[nonzero][:, nonzero]
    _, labels = connected_components(sub, directed=False)
    order = np.lexsort((nonzero, -values[nonzero], labels))
    first = np.ones(order.size, dtype=bool)
    first[1:] = labels[order][1:] != labels[order][:-1]
    winners = nonzero[order[first]]
    return np.sort(winners[above[winners]])
