"""numba-compiled ball kernels of the salient-point detector: the Gaussian filters and the
inhibition counts, each pair of vertices within the largest radius visited once.

Imported only by :mod:`.kernels` when numba is importable (so ``import shrecbench`` never
imports numba); compiled on first use and cached on disk (``cache=True``). The vertices are
bucketed in a uniform grid (:func:`grid_order`) and renumbered cell by cell, so that each
vertex's later neighbours (:func:`_later_neighbours`) lie in a few contiguous runs.

Every floating-point sum runs in an order fixed by the grid order alone (no fast-math flags, no
reassociation), so the results are the same on any machine: on mirror-symmetric shapes a change of
round-off can flip a tie between mirror vertices and move a detected point.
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


LUT_BINS = 1024
"""Bins of :func:`radius_lut` over the squared distances up to the largest radius."""


@numba.njit(cache=True, nogil=True)
def radius_lut(squared: np.ndarray) -> np.ndarray:
    """For bin ``b`` of ``[0, squared[-1]]`` (``LUT_BINS`` equal bins), how many of the ascending
    ``squared`` radii lie below the bin before it: a lower bound of the index of the smallest
    radius that holds a squared distance of bin ``b`` (one bin of slack for the rounding of the bin
    index), from which :func:`_later_neighbours` steps up to it."""
    lut = np.zeros(LUT_BINS + 2, np.int64)
    radius2 = squared[squared.size - 1]
    for b in range(LUT_BINS + 2):
        bound = (b - 1) * radius2 / LUT_BINS
        k = 0
        while k < squared.size - 1 and squared[k] < bound:
            k += 1
        lut[b] = k
    return lut


@numba.njit(cache=True, nogil=True, inline="always")
def _later_candidates(
    p: int, points: np.ndarray, cells: np.ndarray, dims: np.ndarray, start: np.ndarray, reach: int,
    radius2: float, found: np.ndarray, found_d2: np.ndarray,
) -> int:
    """The points ``q > p`` (grid order) within squared distance ``radius2`` of ``p``, in the
    order of the grid, written to ``found`` with their squared distances in ``found_d2``; returns
    how many. The cells within ``reach`` cells of ``p``'s cover its ball (cell edge at least
    ``radius / reach``); along z they are one contiguous run of positions per (x, y) column.

    Branch-free: every candidate is written at the next free place and the count advances only
    for those inside (in place of a data-dependent branch at every candidate)."""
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
                found[count] = q
                found_d2[count] = d2
                count += d2 <= radius2
    return count


@numba.njit(cache=True, nogil=True, inline="always")
def _innermost(d2: float, squared: np.ndarray, lut: np.ndarray, to_bin: float) -> int:
    """The index of the smallest of the ascending squared radii ``squared`` that holds ``d2``
    (at most the largest): from ``lut`` (:func:`radius_lut`, ``to_bin = LUT_BINS / squared[-1]``)
    and a step or none up."""
    inner = lut[min(int(d2 * to_bin), LUT_BINS + 1)]
    while squared[inner] < d2:
        inner += 1
    return inner


@numba.njit(cache=True, nogil=True, inline="always")
def _later_neighbours(
    p: int, points: np.ndarray, cells: np.ndarray, dims: np.ndarray, start: np.ndarray, reach: int,
    squared: np.ndarray, lut: np.ndarray, found: np.ndarray, found_d2: np.ndarray, found_inner: np.ndarray,
) -> int:
    """:func:`_later_candidates` within the largest of the ascending squared radii ``squared``,
    with the index of the smallest radius that holds each in ``found_inner`` (:func:`_innermost`)."""
    radius2 = squared[squared.size - 1]
    to_bin = LUT_BINS / radius2
    count = _later_candidates(p, points, cells, dims, start, reach, radius2, found, found_d2)
    for t in range(count):
        found_inner[t] = _innermost(found_d2[t], squared, lut, to_bin)
    return count


EXP_RANGE = 0.8
""":func:`_weights` evaluates ``exp(-y)`` as ``P(y / 2^m)^(2^m)``, ``P`` the degree-17 Taylor
polynomial of ``exp(-f)``, with ``m`` the fewest halvings that bring every argument of the call
within ``[0, EXP_RANGE]`` (two for the default support of 2.5 sigma: ``y <= 2.5^2 / 2``). ``P``
errs there by less than ``0.8^18 / 18! / exp(-0.8) = 7e-18`` relative; the squarings multiply the
polynomial's rounding (about one ulp) by ``2^m``."""


def halvings(limit: float) -> int:
    """The ``m`` of :data:`EXP_RANGE` for arguments up to ``limit``."""
    return max(0, int(np.ceil(np.log2(max(limit, 1e-300) / EXP_RANGE))))


@numba.njit(cache=True, nogil=True)
def weights(d2: np.ndarray, m: int, factor: float, squarings: int, w: np.ndarray) -> None:
    """``w[t] = exp(-factor d2[t])`` for ``t < m``.

    Plain arithmetic in loops without branches or calls, so that they vectorize (the library's
    ``exp`` does not); no fast-math flags, so every operation is the IEEE one and the result the
    same on any machine. ``factor d2 / 2^squarings`` must lie in ``[0, EXP_RANGE]``."""
    scale = factor * 0.5**squarings
    for t in range(m):
        f = d2[t] * scale
        p = 1.0 / 355687428096000.0
        p = 1.0 / 20922789888000.0 - f * p
        p = 1.0 / 1307674368000.0 - f * p
        p = 1.0 / 87178291200.0 - f * p
        p = 1.0 / 6227020800.0 - f * p
        p = 1.0 / 479001600.0 - f * p
        p = 1.0 / 39916800.0 - f * p
        p = 1.0 / 3628800.0 - f * p
        p = 1.0 / 362880.0 - f * p
        p = 1.0 / 40320.0 - f * p
        p = 1.0 / 5040.0 - f * p
        p = 1.0 / 720.0 - f * p
        p = 1.0 / 120.0 - f * p
        p = 1.0 / 24.0 - f * p
        p = 1.0 / 6.0 - f * p
        p = 0.5 - f * p
        p = 1.0 - f * p
        w[t] = 1.0 - f * p
    for _ in range(squarings):
        for t in range(m):
            w[t] *= w[t]


@numba.njit(cache=True, nogil=True)
def gaussian_sums(
    points: np.ndarray, cells: np.ndarray, dims: np.ndarray, start: np.ndarray, reach: int,
    radii: np.ndarray, scales: np.ndarray, squarings: int,
) -> np.ndarray:
    """``(S, n, 4)``: for each radius ``radii[r]`` (ascending) and point (grid order), the sums of
    ``w [x, y, z, 1]`` over the points within the radius, ``w = exp(scales[r] |x' - x|^2)``
    (itself included, with weight 1). Each pair's weight is computed once and added to both ends.
    ``squarings``: :func:`halvings` of the largest ``-scales[r] radii[r]^2``.

    The sums of point ``p`` are, in this order: one term from each earlier neighbour (in grid
    order), ``p`` itself, and the sum (from zero) over its later neighbours sorted (stably, a
    counting sort) by the smallest radius that holds them, so that the pairs of radius ``r`` are a
    prefix of the list. For each radius, one vectorized loop computes the prefix's weights
    (:func:`weights`), and one loop adds them up and adds each to its neighbour's sums: radius-major,
    so that the neighbours' sums of a radius (32 bytes each, neighbours mostly adjacent in grid
    order) stay in cache."""
    n, size = points.shape[0], radii.size
    squared = radii * radii
    radius2 = squared[size - 1]
    to_bin = LUT_BINS / radius2
    lut = radius_lut(squared)
    out = np.zeros((size, n, 4))
    found, found_d2, found_inner = _buffers(n)
    sq, sd2, sx, sy, sz = np.empty(n, np.int64), np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    w = np.empty(n)
    ends = np.empty(size + 1, np.int64)
    for p in range(n):
        x, y, z = points[p, 0], points[p, 1], points[p, 2]
        for r in range(size):
            out[r, p, 0] += x
            out[r, p, 1] += y
            out[r, p, 2] += z
            out[r, p, 3] += 1.0
        count = _later_candidates(p, points, cells, dims, start, reach, radius2, found, found_d2)
        # Counting sort by the innermost radius: ends[r] = how many lie within radius r.
        ends[:] = 0
        for t in range(count):
            inner = _innermost(found_d2[t], squared, lut, to_bin)
            found_inner[t] = inner
            ends[inner + 1] += 1
        for r in range(size):
            ends[r + 1] += ends[r]
        for t in range(count):
            k = ends[found_inner[t]]
            ends[found_inner[t]] += 1
            q = found[t]
            sq[k], sd2[k] = q, found_d2[t]
            sx[k], sy[k], sz[k] = points[q, 0], points[q, 1], points[q, 2]
        for r in range(size):
            m = ends[r]
            if m == 0:
                continue
            weights(sd2, m, -scales[r], squarings, w)
            s0 = s1 = s2 = s3 = 0.0
            for t in range(m):
                q, wt = sq[t], w[t]
                s0 += wt * sx[t]
                s1 += wt * sy[t]
                s2 += wt * sz[t]
                s3 += wt
                out[r, q, 0] += wt * x
                out[r, q, 1] += wt * y
                out[r, q, 2] += wt * z
                out[r, q, 3] += wt
            out[r, p, 0] += s0
            out[r, p, 1] += s1
            out[r, p, 2] += s2
            out[r, p, 3] += s3
    return out


@numba.njit(cache=True, nogil=True)
def inhibition_counts(
    points: np.ndarray, cells: np.ndarray, dims: np.ndarray, start: np.ndarray, reach: int,
    radii: np.ndarray, maps: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """``(below, total)``, both ``(S, n)`` in grid order: for map ``maps[r]`` and radius
    ``radii[r]`` (ascending), how many other points lie within the radius of each point, and
    how many of those have a smaller value.

    Counts are integers, exact in any order: vertex-major (each vertex's values and counts
    contiguous), the comparisons branch-free, and the totals from a histogram of the innermost
    radius of each pair, cumulated over the radii at the end."""
    n, size = points.shape[0], radii.size
    squared = radii * radii
    lut = radius_lut(squared)
    values = np.ascontiguousarray(maps.T)
    below = np.zeros((n, size), np.int64)
    innermost = np.zeros((n, size), np.int64)  # pairs whose smallest holding radius is r
    found, found_d2, found_inner = _buffers(n)
    for p in range(n):
        count = _later_neighbours(p, points, cells, dims, start, reach, squared, lut, found, found_d2,
                                  found_inner)
        for t in range(count):
            q, inner = found[t], found_inner[t]
            innermost[p, inner] += 1
            innermost[q, inner] += 1
            for r in range(inner, size):
                vp, vq = values[p, r], values[q, r]
                below[p, r] += vq < vp
                below[q, r] += vp < vq
    total = np.empty((size, n))
    for p in range(n):
        running = 0
        for r in range(size):
            running += innermost[p, r]
            total[r, p] = running
    return below.T.astype(np.float64), total
