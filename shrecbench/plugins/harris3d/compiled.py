"""numba-compiled kernel of the Harris neighbourhoods: rings and their moments in one pass.

Imported only by :func:`.kernels.grow_neighbourhoods` (so ``import shrecbench`` never imports
numba). Compiled on first use and cached on disk (``cache=True``).
"""

from __future__ import annotations

import numba
import numpy as np

MONOMIAL_COUNT = 34
"""Degree 1 to 4 monomials of three variables, ordered as ``kernels._MONOMIALS``."""


@numba.njit(cache=True, nogil=True, fastmath={"reassoc", "contract"})
def _sum_monomials(ox: np.ndarray, oy: np.ndarray, oz: np.ndarray, size: int, out: np.ndarray) -> None:
    """``out[m] = sum_i x_i^a y_i^b z_i^c`` over the first ``size`` offsets, for the 34
    monomials ``(a, b, c)`` of ``kernels._MONOMIALS`` (degree 1 to 4, each degree's exponents
    with ``a`` then ``b`` descending). The accumulators are scalars so that the loop vectorizes
    (``reassoc`` lets it reorder the additions)."""
    x1 = y1 = z1 = 0.0
    xx = xy = xz = yy = yz = zz = 0.0
    xxx = xxy = xxz = xyy = xyz = xzz = yyy = yyz = yzz = zzz = 0.0
    x4 = x3y = x3z = x2y2 = x2yz = x2z2 = xy3 = xy2z = xyz2 = xz3 = 0.0
    y4 = y3z = y2z2 = yz3 = z4 = 0.0
    for i in range(size):
        x, y, z = ox[i], oy[i], oz[i]
        pxx, pxy, pxz, pyy, pyz, pzz = x * x, x * y, x * z, y * y, y * z, z * z
        x1 += x
        y1 += y
        z1 += z
        xx += pxx
        xy += pxy
        xz += pxz
        yy += pyy
        yz += pyz
        zz += pzz
        xxx += x * pxx
        xxy += x * pxy
        xxz += x * pxz
        xyy += x * pyy
        xyz += x * pyz
        xzz += x * pzz
        yyy += y * pyy
        yyz += y * pyz
        yzz += y * pzz
        zzz += z * pzz
        x4 += pxx * pxx
        x3y += pxx * pxy
        x3z += pxx * pxz
        x2y2 += pxx * pyy
        x2yz += pxx * pyz
        x2z2 += pxx * pzz
        xy3 += pxy * pyy
        xy2z += pxy * pyz
        xyz2 += pxy * pzz
        xz3 += pxz * pzz
        y4 += pyy * pyy
        y3z += pyy * pyz
        y2z2 += pyy * pzz
        yz3 += pyz * pzz
        z4 += pzz * pzz
    values = (x1, y1, z1, xx, xy, xz, yy, yz, zz, xxx, xxy, xxz, xyy, xyz, xzz, yyy, yyz, yzz, zzz,
              x4, x3y, x3z, x2y2, x2yz, x2z2, xy3, xy2z, xyz2, xz3, y4, y3z, y2z2, yz3, z4)
    for m in range(MONOMIAL_COUNT):
        out[m] = values[m]


@numba.njit(cache=True, nogil=True)
def ring_neighbourhood_moments(
    indptr: np.ndarray, indices: np.ndarray, vertices: np.ndarray, delta: float, max_k: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The adaptive rings of every vertex, grown breadth-first, and their moments.

    Vertex ``x`` takes ring after ring of the graph ``(indptr, indices)`` (CSR, no self loops)
    until the ring ``k`` whose farthest point is at least ``delta`` from ``x`` (Euclidean), the
    rings run out, or ``k = max_k`` (``delta = inf`` gives the fixed ``max_k``-rings); its
    neighbourhood is ``x`` and every ring taken. Returns ``count`` ``(n,)`` (float), ``sums``
    ``(n, 34)`` (monomials of ``x' - x``, see :func:`_sum_monomials`), ``radius`` ``(n,)``
    (``max |x' - x|``), ``rho`` ``(n,)`` (the last ring taken that was not empty; 0 for an
    isolated vertex) and ``outer`` ``(n,)`` (the farthest point of that ring, ``d(x, R_rho(x))``).
    """
    n = vertices.shape[0]
    stamp = np.full(n, -1, np.int64)  # stamp[w] == x: w already reached from x
    members = np.empty(n, np.int64)
    ox, oy, oz = np.empty(n), np.empty(n), np.empty(n)
    count = np.empty(n)
    sums = np.empty((n, MONOMIAL_COUNT))
    radius = np.empty(n)
    rho = np.empty(n, np.int64)
    outer = np.zeros(n)
    for x in range(n):
        vx, vy, vz = vertices[x, 0], vertices[x, 1], vertices[x, 2]
        stamp[x] = x
        members[0] = x
        ox[0] = oy[0] = oz[0] = 0.0
        ring_start, end = 0, 1
        reach, last = 0.0, 0
        for hop in range(1, max_k + 1):
            ring_end = end
            farthest = -1.0
            for j in range(ring_start, ring_end):
                u = members[j]
                for e in range(indptr[u], indptr[u + 1]):
                    w = indices[e]
                    if stamp[w] != x:
                        stamp[w] = x
                        members[end] = w
                        dx, dy, dz = vertices[w, 0] - vx, vertices[w, 1] - vy, vertices[w, 2] - vz
                        ox[end], oy[end], oz[end] = dx, dy, dz
                        end += 1
                        farthest = max(farthest, dx * dx + dy * dy + dz * dz)
            if end == ring_end:
                break
            last = hop
            farthest = np.sqrt(farthest)
            outer[x] = farthest
            reach = max(reach, farthest)
            ring_start = ring_end
            if farthest >= delta:
                break
        count[x] = end
        radius[x] = reach
        rho[x] = last
        _sum_monomials(ox, oy, oz, end, sums[x])
    return count, sums, radius, rho, outer
