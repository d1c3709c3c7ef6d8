"""The compiled salient kernels as they were before the branch-free search, the radius-major sums
and the vertex-major inhibition counts (shrecbench 0.2.0 before issue 20's fourth round): kept
here as the reference of ``bench_salient_filter.py``, verbatim but for the names and the disk cache.

:func:`previous_sums` returns ``(n, S, 4)``; :func:`previous_gaussian_sums` the ``(S, n, 4)`` of
the current :func:`shrecbench.plugins.salient.compiled.gaussian_sums`.
"""

from __future__ import annotations

import numba
import numpy as np

from shrecbench.plugins.salient import compiled


@numba.njit(nogil=True, inline="always")
def _later_neighbours(
    p: int, points: np.ndarray, cells: np.ndarray, dims: np.ndarray, start: np.ndarray, reach: int,
    squared: np.ndarray, lut: np.ndarray, found: np.ndarray, found_d2: np.ndarray, found_inner: np.ndarray,
) -> int:
    """The points ``q > p`` (grid order) within the largest of the ascending squared radii
    ``squared``: written to ``found``, with their squared distances in ``found_d2`` and the index
    of the smallest radius that holds them in ``found_inner`` (found from ``lut``,
    :func:`radius_lut` of ``squared``); returns how many. The cells within ``reach`` cells of
    ``p``'s cover its ball (cell edge at least ``radius / reach``); along z they are one
    contiguous run of positions per (x, y) column."""
    radius2 = squared[squared.size - 1]
    to_bin = compiled.LUT_BINS / radius2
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
                    inner = lut[min(int(d2 * to_bin), compiled.LUT_BINS + 1)]
                    while squared[inner] < d2:
                        inner += 1
                    found[count], found_d2[count], found_inner[count] = q, d2, inner
                    count += 1
    return count


@numba.njit(nogil=True)
def _weights(
    d2: np.ndarray, qx: np.ndarray, qy: np.ndarray, qz: np.ndarray, m: int, factor: float, squarings: int,
    w: np.ndarray,
) -> tuple[float, float, float, float]:
    """``w[t] = exp(-factor d2[t])`` for ``t < m`` and the sums of ``w [qx, qy, qz, 1]``.

    The weights come from plain arithmetic in loops without branches or calls, so that they
    vectorize (the library's ``exp`` does not); no fast-math flags, so every operation is the
    IEEE one and the result the same on any machine; the sums run in order.
    ``factor d2 / 2^squarings`` must lie in ``[0, EXP_RANGE]``."""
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
    sx = sy = sz = sw = 0.0
    for t in range(m):
        wt = w[t]
        sx += wt * qx[t]
        sy += wt * qy[t]
        sz += wt * qz[t]
        sw += wt
    return sx, sy, sz, sw


@numba.njit(nogil=True)
def previous_sums(
    points: np.ndarray, cells: np.ndarray, dims: np.ndarray, start: np.ndarray, reach: int,
    radii: np.ndarray, scales: np.ndarray, squarings: int,
) -> np.ndarray:
    """``(n, S, 4)``: for each point (grid order) and radius ``radii[r]`` (ascending), the sums of
    ``w [x, y, z, 1]`` over the points within the radius, ``w = exp(scales[r] |x' - x|^2)``
    (itself included, with weight 1). Each pair's weight is computed once and added to both ends.
    ``squarings``: :func:`halvings` of the largest ``-scales[r] radii[r]^2``.

    A point's later neighbours are sorted by the smallest radius that holds them, so that the
    pairs of radius ``r`` are a prefix of the list; the weights of a radius are then one
    vectorized loop (:func:`_weights`); the additions to the neighbours' sums then go pair by pair
    (each neighbour's sums are contiguous)."""
    n, size = points.shape[0], radii.size
    squared = radii * radii
    lut = compiled.radius_lut(squared)
    out = np.zeros((n, size, 4))
    found, found_d2, found_inner = compiled._buffers(n)
    sq, sin, sd2, sx, sy, sz = (np.empty(n, np.int64), np.empty(n, np.int64), np.empty(n), np.empty(n),
                                np.empty(n), np.empty(n))
    w = np.empty((size, n))
    ends = np.empty(size + 1, np.int64)
    for p in range(n):
        x, y, z = points[p, 0], points[p, 1], points[p, 2]
        for r in range(size):
            out[p, r, 0] += x
            out[p, r, 1] += y
            out[p, r, 2] += z
            out[p, r, 3] += 1.0
        count = _later_neighbours(p, points, cells, dims, start, reach, squared, lut, found, found_d2,
                                  found_inner)
        # Counting sort by the innermost radius: ends[r + 1] = how many lie within radius r.
        ends[:] = 0
        for t in range(count):
            ends[found_inner[t] + 1] += 1
        for r in range(size):
            ends[r + 1] += ends[r]
        for t in range(count):
            k = ends[found_inner[t]]
            ends[found_inner[t]] += 1
            q = found[t]
            sq[k], sin[k], sd2[k] = q, found_inner[t], found_d2[t]
            sx[k], sy[k], sz[k] = points[q, 0], points[q, 1], points[q, 2]
        for r in range(size):
            m = ends[r]
            if m > 0:
                wx, wy, wz, ww = _weights(sd2, sx, sy, sz, m, -scales[r], squarings, w[r])
                out[p, r, 0] += wx
                out[p, r, 1] += wy
                out[p, r, 2] += wz
                out[p, r, 3] += ww
        for t in range(count):
            q = sq[t]
            for r in range(sin[t], size):
                wt = w[r, t]
                out[q, r, 0] += wt * x
                out[q, r, 1] += wt * y
                out[q, r, 2] += wt * z
                out[q, r, 3] += wt
    return out


@numba.njit(nogil=True)
def previous_inhibition_counts(
    points: np.ndarray, cells: np.ndarray, dims: np.ndarray, start: np.ndarray, reach: int,
    radii: np.ndarray, maps: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """``(below, total)``, both ``(S, n)`` in grid order: for map ``maps[r]`` and radius
    ``radii[r]`` (ascending), how many other points lie within the radius of each point, and
    how many of those have a smaller value."""
    n, size = points.shape[0], radii.size
    squared = radii * radii
    lut = compiled.radius_lut(squared)
    below = np.zeros((size, n))
    total = np.zeros((size, n))
    found, found_d2, found_inner = compiled._buffers(n)
    for p in range(n):
        count = _later_neighbours(p, points, cells, dims, start, reach, squared, lut, found, found_d2,
                                  found_inner)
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


def previous_gaussian_sums(*args):  # type: ignore[no-untyped-def]
    """:func:`previous_sums` in the current layout ``(S, n, 4)`` (a view: no copy to time)."""
    return previous_sums(*args).transpose(1, 0, 2)
