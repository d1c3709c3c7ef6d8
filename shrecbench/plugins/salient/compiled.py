"""numba-compiled ball kernels of the salient-point detector: the Gaussian filters and the
inhibition counts, each pair of vertices within the largest radius visited once.

Imported only by :mod:`.kernels` when numba is importable (so ``import shrecbench`` never
imports numba); compiled on first use and cached on disk (``cache=True``). The vertices are
bucketed in a uniform grid (:func:`grid_order`) and renumbered cell by cell, so that each
vertex's later neighbours (:func:`_later_neighbours`) lie in a few contiguous runs.
"""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True, nogil=True)
def grid_order(
    vertices: np.ndarray, size: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Cubic cells of edge ``size``: ``(order, cells, dims, start)``.

    ``order`` sorts the vertices by cell (x-major, then y, then z); ``cells`` ``(n, 3)`` holds the
    cell coordinates of ``vertices[order]``; ``dims`` the grid's extent in cells; the vertices of
    the cell with linear index ``c`` are positions ``start[c]:start[c + 1]`` of ``order``.
    """
    n = vertices.shape[0]
    low = np.empty(3)
    dims = np.empty(3, np.int64)
    for a in range(3):
        low[a] = vertices[:, a].min()
        dims[a] = int((vertices[:, a].max() - low[a]) / size) + 1
    cells = np.empty((n, 3), np.int64)
    keys = np.empty(n, np.int64)
    for i in range(n):
        for a in range(3):
            cells[i, a] = min(int((vertices[i, a] - low[a]) / size), dims[a] - 1)
        keys[i] = (cells[i, 0] * dims[1] + cells[i, 1]) * dims[2] + cells[i, 2]
    order = np.argsort(keys, kind="mergesort")
    start = np.searchsorted(keys[order], np.arange(dims[0] * dims[1] * dims[2] + 1))
    return order, cells[order].copy(), dims, start


@numba.njit(cache=True, nogil=True, inline="always")
def _buffers(n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Scratch for :func:`_later_neighbours`: ``found``, ``found_d2``, ``found_inner``."""
    return np.empty(n, np.int64), np.empty(n), np.empty(n, np.int64)


@numba.njit(cache=True, nogil=True, inline="always")
def _later_neighbours(
    p: int, points: np.ndarray, cells: np.ndarray, dims: np.ndarray, start: np.ndarray, reach: int,
    squared: np.ndarray, found: np.ndarray, found_d2: np.ndarray, found_inner: np.ndarray,
) -> int:
    """The points ``q > p`` (grid order) within the largest of the ascending squared radii
    ``squared``: written to ``found``, with their squared distances in ``found_d2`` and the index
    of the smallest radius that holds them in ``found_inner``; returns how many. The cells within
    ``reach`` cells of ``p``'s cover its ball (cell edge at least ``radius / reach``); along z
    they are one contiguous run of positions per (x, y) column."""
    radius2 = squared[squared.size - 1]
    ci, cj, ck = cells[p, 0], cells[p, 1], cells[p, 2]
    own = (ci * dims[1] + cj) * dims[2] + ck
    x, y, z = points[p, 0], points[p, 1], points[p, 2]
    count = 0
    for a in range(max(ci - reach, 0), min(ci + reach + 1, dims[0])):
        for b in range(max(cj - reach, 0), min(cj + reach + 1, dims[1])):
            column = (a * dims[1] + b) * dims[2]
            first, last = column + max(ck - reach, 0), column + min(ck + reach + 1, dims[2])
            if last <= own:
                continue  # every point of the run comes before p
            lo = p + 1 if first <= own else start[first]
            for q in range(lo, start[last]):
                dx, dy, dz = points[q, 0] - x, points[q, 1] - y, points[q, 2] - z
                d2 = dx * dx + dy * dy + dz * dz
                if d2 <= radius2:
                    inner = 0
                    while squared[inner] < d2:
                        inner += 1
                    found[count], found_d2[count], found_inner[count] = q, d2, inner
                    count += 1
    return count


@numba.njit(cache=True, nogil=True)
def gaussian_sums(
    points: np.ndarray, cells: np.ndarray, dims: np.ndarray, start: np.ndarray, reach: int,
    radii: np.ndarray, scales: np.ndarray,
) -> np.ndarray:
    """``(n, S, 4)``: for each point (grid order) and radius ``radii[r]`` (ascending), the sums of
    ``w [x, y, z, 1]`` over the points within the radius, ``w = exp(scales[r] |x' - x|^2)``
    (itself included, with weight 1). Each pair's weight is computed once and added to both ends."""
    n, size = points.shape[0], radii.size
    squared = radii * radii
    out = np.zeros((n, size, 4))
    found, found_d2, found_inner = _buffers(n)
    for p in range(n):
        x, y, z = points[p, 0], points[p, 1], points[p, 2]
        for r in range(size):
            out[p, r, 0] += x
            out[p, r, 1] += y
            out[p, r, 2] += z
            out[p, r, 3] += 1.0
        count = _later_neighbours(p, points, cells, dims, start, reach, squared, found, found_d2, found_inner)
        for t in range(count):
            q, d2 = found[t], found_d2[t]
            qx, qy, qz = points[q, 0], points[q, 1], points[q, 2]
            for r in range(found_inner[t], size):
                w = np.exp(d2 * scales[r])
                out[p, r, 0] += w * qx
                out[p, r, 1] += w * qy
                out[p, r, 2] += w * qz
                out[p, r, 3] += w
                out[q, r, 0] += w * x
                out[q, r, 1] += w * y
                out[q, r, 2] += w * z
                out[q, r, 3] += w
    return out


@numba.njit(cache=True, nogil=True)
def inhibition_counts(
    points: np.ndarray, cells: np.ndarray, dims: np.ndarray, start: np.ndarray, reach: int,
    radii: np.ndarray, maps: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """``(below, total)``, both ``(S, n)`` in grid order: for map ``maps[r]`` and radius
    ``radii[r]`` (ascending), how many other points lie within the radius of each point, and
    how many of those have a smaller value."""
    n, size = points.shape[0], radii.size
    squared = radii * radii
    below = np.zeros((size, n))
    total = np.zeros((size, n))
    found, found_d2, found_inner = _buffers(n)
    for p in range(n):
        count = _later_neighbours(p, points, cells, dims, start, reach, squared, found, found_d2, found_inner)
        for t in range(count):
            q = found[t]
            for r in range(found_inner[t], size):
                total[r, p] += 1.0
                total[r, q] += 1.0
                vp, vq = maps[r, p], maps[r, q]
                if vq < vp:
                    below[r, p] += 1.0
                elif vp < vq:
                    below[r, q] += 1.0
    return below, total
