"""Euclidean ball queries over a mesh's vertices, in memory-bounded chunks (a pure kernel).

Both the salient-point filters and the spin images need, for many vertices, every vertex within
a radius; on a 50,000-vertex TOSCA mesh the largest of those balls hold thousands of vertices
each, too many pairs to hold at once. :func:`ball_chunks` hands them out chunk by chunk, through
scipy's :class:`~scipy.spatial.cKDTree` (a dual-tree query per chunk).
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
from scipy.spatial import cKDTree

PAIR_BUDGET = 4_000_000
"""Largest number of (query, neighbour) pairs one chunk holds (about 100 MB of work arrays)."""


def ball_chunks(
    tree: cKDTree,
    radius: float,
    queries: np.ndarray | None = None,
    budget: int = PAIR_BUDGET,
    max_chunk: int = 65535,
) -> Iterator[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]]:
    """All pairs ``(q, j)`` with ``|x_q - x_j| <= radius``, chunk by chunk of query vertices.

    ``queries`` index ``tree.data`` (every point, in the tree's spatially coherent leaf order,
    when ``None``). Yields ``(chunk, local, cols, distances)``: the query vertices of the chunk,
    and for each pair the position of its query in ``chunk``, its neighbour (an index into
    ``tree.data``) and their distance. Every query is its own neighbour (distance 0). A chunk
    holds at most about ``budget`` pairs (a single query with more is a chunk of its own) and at
    most ``max_chunk`` queries. The pairs of a chunk come in no particular order.
    """
    points = tree.data
    queries = np.asarray(tree.indices if queries is None else queries, dtype=np.int64)
    if queries.size == 0:
        return
    for start, stop in _chunk_bounds(tree, queries, radius, budget, max_chunk):
        chunk = queries[start:stop]
        pairs = cKDTree(points[chunk]).sparse_distance_matrix(tree, radius, output_type="ndarray")
        yield chunk, pairs["i"], pairs["j"], pairs["v"]


def half_ball_chunks(
    tree: cKDTree, radius: float, budget: int = PAIR_BUDGET, max_chunk: int = 65535
) -> Iterator[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]]:
    """Every unordered pair of distinct points within ``radius``, once, chunk by chunk.

    Points are visited in the tree's leaf order; a chunk's queries are paired only with the
    points after them in that order (a k-d tree of those is built per chunk), so each pair
    ``{i, j}`` comes once and no point comes paired with itself. Yields
    ``(chunk, local, cols, distances)`` like :func:`ball_chunks`; chunks are cut by the full
    ball sizes, so they hold at most about ``budget`` pairs.
    """
    points = tree.data
    order = np.asarray(tree.indices, dtype=np.int64)
    for start, stop in _chunk_bounds(tree, order, radius, budget, max_chunk):
        later = order[start:]  # the chunk's queries are later[: stop - start]
        pairs = cKDTree(points[later[: stop - start]]).sparse_distance_matrix(
            cKDTree(points[later]), radius, output_type="ndarray"
        )
        keep = pairs["j"] > pairs["i"]
        yield later[: stop - start], pairs["i"][keep], later[pairs["j"][keep]], pairs["v"][keep]


def _chunk_bounds(
    tree: cKDTree, queries: np.ndarray, radius: float, budget: int, max_chunk: int
) -> Iterator[tuple[int, int]]:
    """``(start, stop)`` of consecutive query chunks whose full balls hold about ``budget`` pairs."""
    counts = np.asarray(tree.query_ball_point(tree.data[queries], radius, return_length=True), dtype=np.int64)
    cumulative = np.cumsum(counts)
    start = 0
    while start < queries.size:
        base = cumulative[start - 1] if start else 0
        stop = int(np.searchsorted(cumulative, base + budget, side="right"))
        stop = min(max(stop, start + 1), start + max_chunk)
        yield start, stop
        start = stop


def sort_into_annuli(
    local: np.ndarray, cols: np.ndarray, distances: np.ndarray, radii: np.ndarray, n_queries: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Order a chunk's pairs by annulus (between consecutive ascending ``radii``), then by query.

    Pair ``p`` lies in annulus ``a`` when ``radii[a-1] < distances[p] <= radii[a]`` (pairs
    beyond the last radius are not expected). Returns ``(perm, counts, starts)``: ``perm`` sorts
    the pairs, ``counts[a, q]`` is the number of pairs of query ``q`` in annulus ``a``, and the
    sorted pairs of annulus ``a`` are ``perm[starts[a]:starts[a+1]]``, grouped by query (a CSR
    layout). One stable radix sort; ``len(radii) * n_queries`` must stay below 65,536.
    """
    n_annuli = int(np.asarray(radii).size)
    if n_annuli * n_queries >= 2**16:
        raise ValueError("too many annuli times queries for one chunk")
    annulus = np.searchsorted(radii, distances, side="left").astype(np.uint16)
    key = annulus * np.uint16(n_queries) + np.asarray(local).astype(np.uint16)
    perm = np.argsort(key, kind="stable")
    counts = np.bincount(key, minlength=n_annuli * n_queries).reshape(n_annuli, n_queries)
    starts = np.concatenate([[0], np.cumsum(counts.sum(axis=1))])
    return perm, counts, starts
