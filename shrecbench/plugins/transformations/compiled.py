"""numba-compiled kernels of the transformations: point-to-point edge-path tests.

Imported only by :mod:`.kernels` when numba is importable (so ``import shrecbench`` never imports
numba); compiled on first use and cached on disk (``cache=True``).
"""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True, nogil=True)
def _heap_push(keys: np.ndarray, items: np.ndarray, size: int, key: float, item: int) -> int:
    i = size
    keys[i], items[i] = key, item
    while i > 0:
        parent = (i - 1) >> 1
        if keys[parent] <= keys[i]:
            break
        keys[parent], keys[i] = keys[i], keys[parent]
        items[parent], items[i] = items[i], items[parent]
        i = parent
    return size + 1


@numba.njit(cache=True, nogil=True)
def _heap_pop(keys: np.ndarray, items: np.ndarray, size: int) -> int:
    size -= 1
    keys[0], items[0] = keys[size], items[size]
    i = 0
    while True:
        left = 2 * i + 1
        if left >= size:
            break
        child = left
        if left + 1 < size and keys[left + 1] < keys[left]:
            child = left + 1
        if keys[i] <= keys[child]:
            break
        keys[child], keys[i] = keys[i], keys[child]
        items[child], items[i] = items[i], items[child]
        i = child
    return size


HEURISTIC_SHRINK = 1.0 - 1e-12
"""The straight-line lower bound of :func:`farther_than` is shrunk by this factor, so that its own
rounding can never make it exceed the edge-path distance it bounds."""


@numba.njit(cache=True, nogil=True)
def farther_than(indptr: np.ndarray, indices: np.ndarray, weights: np.ndarray, vertices: np.ndarray,
                 a: np.ndarray, b: np.ndarray, threshold: np.ndarray) -> np.ndarray:
    """Whether the edge-path distance from ``a[i]`` to ``b[i]`` exceeds ``threshold[i]``.

    ``weights`` are the edges' Euclidean lengths between ``vertices`` (so the straight line to
    ``b[i]`` is a consistent lower bound of the distance left). One A* search from ``a[i]``
    (Dijkstra ordered by distance so far plus that bound) on the CSR graph, stopped when ``b[i]``
    is settled or no vertex left can reach it within the threshold; only the vertices it touched
    are reset afterwards, so a pair costs what its search visits, not the size of the graph.
    """
    n = indptr.size - 1
    distance = np.full(n, np.inf)
    settled = np.zeros(n, np.bool_)
    touched = np.empty(n, np.int64)
    capacity = indices.size + 1
    keys = np.empty(capacity)
    items = np.empty(capacity, np.int64)
    far = np.ones(a.size, np.bool_)
    for p in range(a.size):
        source, target, limit = a[p], b[p], threshold[p]
        tx, ty, tz = vertices[target, 0], vertices[target, 1], vertices[target, 2]
        n_touched = 1
        touched[0] = source
        distance[source] = 0.0
        size = _heap_push(keys, items, 0, 0.0, source)
        while size > 0:
            f, u = keys[0], items[0]
            size = _heap_pop(keys, items, size)
            if settled[u]:
                continue
            if f > limit:
                break
            settled[u] = True
            if u == target:
                far[p] = distance[u] > limit
                break
            d = distance[u]
            for k in range(indptr[u], indptr[u + 1]):
                v = indices[k]
                if settled[v]:
                    continue
                candidate = d + weights[k]
                if candidate < distance[v]:
                    if distance[v] == np.inf:
                        touched[n_touched] = v
                        n_touched += 1
                    distance[v] = candidate
                    dx, dy, dz = vertices[v, 0] - tx, vertices[v, 1] - ty, vertices[v, 2] - tz
                    bound = np.sqrt(dx * dx + dy * dy + dz * dz) * HEURISTIC_SHRINK
                    size = _heap_push(keys, items, size, candidate + bound, v)
        for k in range(n_touched):
            distance[touched[k]] = np.inf
            settled[touched[k]] = False
    return far
