"""Pure kernels of the SHREC'10 metrics: plain functions of arrays (and of distance oracles).

Nothing here knows about plugins or shape contexts. Geodesic distances come in as arrays, or as
callables ``exact_distance(sources, max_distance) -> (n,)`` (one multi-source exact run,
``inf`` beyond the radius), so every function can be tested against closed forms.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import dijkstra
from scipy.spatial import cKDTree

ExactDistance = Callable[[np.ndarray, float | None], np.ndarray]
"""``exact_distance(sources, max_distance)``: exact geodesic distance to the nearest source, ``inf`` beyond."""


# -- repeatability ---------------------------------------------------------------------------------

def map_points(points: np.ndarray, mapping: np.ndarray) -> np.ndarray:
    """The images ``mapping[points]`` of feature points; ``-1`` where a point has no counterpart."""
    points = np.asarray(points, dtype=np.int64)
    if points.size == 0:
        return np.zeros(0, dtype=np.int64)
    return np.asarray(mapping, dtype=np.int64)[points]


def repeatable(distance_to_features: np.ndarray, queries: np.ndarray, radius: float) -> np.ndarray:
    """For each query vertex (``-1`` = no counterpart), whether a feature lies within ``radius``.

    ``distance_to_features`` is the geodesic distance from every vertex to the nearest feature
    (``inf`` beyond the radius). Queries without a counterpart are ``False``; callers drop them.
    """
    queries = np.asarray(queries, dtype=np.int64)
    hit = np.zeros(queries.shape, dtype=bool)
    valid = queries >= 0
    hit[valid] = np.asarray(distance_to_features)[queries[valid]] <= radius
    return hit


def within_radius(
    positions: np.ndarray,
    graph: sp.csr_matrix,
    sources: np.ndarray,
    queries: np.ndarray,
    radius: float,
    exact_distance: ExactDistance,
    rtol: float = 1e-9,
) -> np.ndarray:
    """For each query vertex (``-1`` = no counterpart), whether a source lies within exact geodesic ``radius``.

    The same answer as ``repeatable(exact_distance(sources, radius), queries, radius)`` without a
    run from every source: the straight-line distance is a lower bound of the geodesic one (no
    source within ``radius * (1 + rtol)`` in space: ``False``), the shortest path on the edge
    ``graph`` (edge lengths) an upper bound (within ``radius * (1 - rtol)``: ``True``); only the
    queries left undecided are settled by one exact run, truncated at ``radius``, from the
    sources within ``radius * (1 + rtol)`` of them in space (every source that can be within
    ``radius`` of them). ``rtol`` keeps round-off of the exact solver off the bounds.
    """
    positions = np.asarray(positions, dtype=np.float64)
    sources = np.unique(np.asarray(sources, dtype=np.int64))
    queries = np.asarray(queries, dtype=np.int64)
    hit = np.zeros(queries.shape, dtype=bool)
    valid = np.flatnonzero(queries >= 0)
    if sources.size == 0 or valid.size == 0:
        return hit
    q = queries[valid]
    tree = cKDTree(positions[sources])
    reach = float(radius) * (1.0 + rtol)
    maybe = tree.query_ball_point(positions[q], reach, return_length=True) > 0
    upper = dijkstra(graph, directed=False, indices=sources, min_only=True, limit=float(radius))
    sure = maybe & (upper[q] <= float(radius) * (1.0 - rtol))
    undecided = maybe & ~sure
    hit[valid[sure]] = True
    if undecided.any():
        near = tree.query_ball_point(positions[q[undecided]], reach)
        needed = sources[np.unique(np.concatenate([np.asarray(n, dtype=np.int64) for n in near]))]
        distance = np.asarray(exact_distance(needed, float(radius)), dtype=np.float64)
        hit[valid[undecided]] = distance[q[undecided]] <= radius
    return hit


def repeatability_fraction(distance_to_features: np.ndarray, queries: np.ndarray, radius: float) -> tuple[float, int]:
    """Share of the queries with a counterpart that are repeatable, and how many had one.

    ``nan`` when no query has a counterpart (0/0: nothing to measure in this direction).
    """
    return hit_fraction(repeatable(distance_to_features, queries, radius), queries)


def hit_fraction(hit: np.ndarray, queries: np.ndarray) -> tuple[float, int]:
    """Share of the queries with a counterpart (``queries >= 0``) that ``hit``, and how many had one; ``nan`` for 0/0."""
    valid = np.asarray(queries, dtype=np.int64) >= 0
    count = int(valid.sum())
    if count == 0:
        return float("nan"), 0
    return float(np.asarray(hit, dtype=bool)[valid].mean()), count


def point_flags(hit: np.ndarray, queries: np.ndarray) -> np.ndarray:
    """Per query: ``1`` hit, ``0`` missed, ``-1`` left out (``queries < 0``: no counterpart), as ``int8``."""
    flags = np.where(np.asarray(hit, dtype=bool), 1, 0).astype(np.int8)
    flags[np.asarray(queries, dtype=np.int64) < 0] = -1
    return flags


def combine_directions(shape_to_null: float, null_to_shape: float) -> float:
    """``(rep(Y,X) + rep(X,Y)) / 2``; a direction that is undefined (0/0) is left out; ``nan`` if both are."""
    values = [v for v in (shape_to_null, null_to_shape) if np.isfinite(v)]
    return float(np.mean(values)) if values else float("nan")


# -- descriptor distance ---------------------------------------------------------------------------

def normalized_l2(f: np.ndarray, g: np.ndarray) -> np.ndarray:
    """Row-wise ``||f - g|| / (||f|| + ||g||)`` in ``[0, 1]``; ``0`` where both rows are zero.

    Raises ``ValueError`` on NaN or infinite values (a NaN row would otherwise score a perfect 0).
    """
    f = np.asarray(f, dtype=np.float64)
    g = np.asarray(g, dtype=np.float64)
    if f.shape != g.shape:
        raise ValueError(f"descriptor arrays differ in shape: {f.shape} and {g.shape}")
    for name, values in (("transformed shape's", f), ("null shape's", g)):
        if not np.isfinite(values).all():
            bad = int((~np.isfinite(values)).any(axis=tuple(range(1, values.ndim))).sum()) if values.ndim > 1 else 0
            raise ValueError(f"the {name} descriptors hold NaN or infinite values ({bad} rows)")
    f = f.reshape(f.shape[0], -1)
    g = g.reshape(g.shape[0], -1)
    numerator = np.linalg.norm(f - g, axis=1)
    denominator = np.linalg.norm(f, axis=1) + np.linalg.norm(g, axis=1)
    return np.divide(numerator, denominator, out=np.zeros_like(numerator), where=denominator > 0)


def mean_normalized_l2(f: np.ndarray, g: np.ndarray) -> float:
    """Mean of :func:`normalized_l2` over the pairs given; ``nan`` when there are none."""
    if len(f) == 0:
        return float("nan")
    return float(normalized_l2(f, g).mean())


def geodesic_diameter(distance_from: Callable[[int], np.ndarray], start: int, max_sweeps: int = 4) -> float:
    """Geodesic diameter by repeated farthest-point sweeps (a lower bound, tight on most shapes).

    From ``start`` go to the farthest vertex, then keep jumping to the vertex farthest from the
    last one while the distance grows (at most ``max_sweeps`` runs). Vertices out of reach are ignored.
    """
    best = -np.inf
    current = int(start)
    for _ in range(max_sweeps):
        d = np.asarray(distance_from(current), dtype=np.float64)
        d = np.where(np.isfinite(d), d, -np.inf)
        far = int(np.argmax(d))
        if d[far] <= best:
            break
        best, current = float(d[far]), far
    return float(best)
