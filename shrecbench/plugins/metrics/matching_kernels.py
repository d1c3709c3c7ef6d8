"""Pure kernels of the descriptor-matching metric: nearest neighbours, the ratio test, precision-recall.

Nothing here knows about plugins or shape contexts; geodesic distances come in through a callable
``exact_distance(sources, max_distance) -> (n,)`` (one multi-source exact run, ``inf`` beyond).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.spatial import cKDTree
from scipy.spatial.distance import cdist

ExactDistance = Callable[[np.ndarray, float | None], np.ndarray]


def nearest_neighbour_ratio(queries: np.ndarray, candidates: np.ndarray,
                            block_elements: int = 4_000_000) -> tuple[np.ndarray, np.ndarray]:
    """For each query row, the index of its nearest candidate row (L2) and the ratio ``d1 / d2``.

    ``d2`` is the distance to the second nearest candidate; with a single candidate the ratio is 0,
    and ``0 / 0`` (two candidates as near as can be) is 1. Ties go to the lower index. Exact
    distances (``cdist``), computed in blocks of queries of about ``block_elements`` entries.
    """
    queries = np.atleast_2d(np.asarray(queries, dtype=np.float64))
    candidates = np.atleast_2d(np.asarray(candidates, dtype=np.float64))
    if candidates.shape[0] == 0 or queries.shape[1] != candidates.shape[1]:
        raise ValueError(f"cannot match {queries.shape} descriptors against {candidates.shape}")
    n_q, n_c = queries.shape[0], candidates.shape[0]
    nearest = np.zeros(n_q, dtype=np.int64)
    ratio = np.zeros(n_q)
    step = max(1, block_elements // max(1, n_c))
    for lo in range(0, n_q, step):
        d = cdist(queries[lo : lo + step], candidates)
        first = np.argmin(d, axis=1)
        d1 = d[np.arange(d.shape[0]), first]
        nearest[lo : lo + step] = first
        if n_c == 1:
            continue
        d[np.arange(d.shape[0]), first] = np.inf
        d2 = d.min(axis=1)
        ratio[lo : lo + step] = np.divide(d1, d2, out=np.ones_like(d1), where=d2 > 0)
    return nearest, ratio


class LocalExactDistance:
    """Exact truncated geodesic runs on the part of a mesh that a run of radius ``r`` can reach.

    A path of length ``<= r`` from a source stays within ``r`` of it in space, so every face it
    crosses has its vertices within ``r + longest edge``: the run restricted to those faces gives
    the same distances up to ``r`` as on the whole mesh, at the cost of the neighbourhood only.
    ``exact(vertices, faces, sources, max_distance)`` is the full-mesh exact solver.
    """

    def __init__(self, vertices: np.ndarray, faces: np.ndarray,
                 exact: Callable[[np.ndarray, np.ndarray, np.ndarray, float], np.ndarray]):
        self.vertices = np.asarray(vertices, dtype=np.float64)
        self.faces = np.asarray(faces, dtype=np.int64)
        self.exact = exact
        edges = self.vertices[self.faces] - self.vertices[np.roll(self.faces, 1, axis=1)]
        self.longest_edge = float(np.linalg.norm(edges, axis=2).max()) if self.faces.size else 0.0
        self.tree = cKDTree(self.vertices)

    def __call__(self, sources: np.ndarray, max_distance: float | None) -> np.ndarray:
        if max_distance is None:
            raise ValueError("a local run needs a radius")
        sources = np.unique(np.asarray(sources, dtype=np.int64))
        reach = self.tree.query_ball_point(self.vertices[sources], float(max_distance) + self.longest_edge)
        inside = np.zeros(self.vertices.shape[0], dtype=bool)
        inside[np.concatenate([np.asarray(r, dtype=np.int64) for r in reach])] = True
        local_faces = self.faces[inside[self.faces].all(axis=1)]
        kept = np.unique(local_faces)
        local = np.full(self.vertices.shape[0], -1, dtype=np.int64)
        local[kept] = np.arange(kept.size)
        distance = np.full(self.vertices.shape[0], np.inf)
        distance[sources] = 0.0
        if local_faces.size:
            distance[kept] = self.exact(self.vertices[kept], local[local_faces], local[sources], float(max_distance))
        return distance


def balls(sources: np.ndarray, n_vertices: int, radius: float, exact_distance: ExactDistance) -> sp.csr_matrix:
    """Boolean ``(len(sources), n_vertices)``: row i marks the vertices within geodesic ``radius`` of ``sources[i]``.

    One truncated exact run per source (a loop over features, not over vertices).
    """
    rows = []
    for source in np.asarray(sources, dtype=np.int64):
        rows.append(np.flatnonzero(np.asarray(exact_distance(np.array([source]), radius)) <= radius))
    indptr = np.concatenate([[0], np.cumsum([r.size for r in rows])]).astype(np.int64)
    indices = np.concatenate(rows).astype(np.int64) if rows else np.zeros(0, dtype=np.int64)
    return sp.csr_matrix((np.ones(indices.size, dtype=bool), indices, indptr), shape=(len(rows), n_vertices))


def correct_matches(within: sp.csr_matrix, matched_rows: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """Whether the ground-truth vertex ``truth[q]`` lies in the ball of candidate ``matched_rows[q]`` (see :func:`balls`)."""
    matched_rows = np.asarray(matched_rows, dtype=np.int64)
    truth = np.asarray(truth, dtype=np.int64)
    if matched_rows.size == 0:
        return np.zeros(0, dtype=bool)
    return np.asarray(within[matched_rows, truth]).ravel().astype(bool)


@dataclass(frozen=True)
class PrecisionRecall:
    """The curve over the ratio thresholds (ascending), one point per distinct ratio."""

    thresholds: np.ndarray
    precision: np.ndarray
    recall: np.ndarray

    @property
    def auc(self) -> float:
        """Area under precision(recall): ``sum (r_k - r_{k-1}) p_k`` from ``r_0 = 0`` (step interpolation)."""
        if self.recall.size == 0:
            return float("nan")
        steps = np.diff(np.concatenate([[0.0], self.recall]))
        return float(np.sum(steps * self.precision))

    def best_f1(self) -> tuple[float, float, float, float]:
        """``(f1, precision, recall, threshold)`` at the threshold of the largest F1 (the smallest such)."""
        if self.recall.size == 0:
            return (float("nan"),) * 4
        total = self.precision + self.recall
        f1 = np.divide(2 * self.precision * self.recall, total, out=np.zeros_like(total), where=total > 0)
        k = int(np.argmax(f1))
        return float(f1[k]), float(self.precision[k]), float(self.recall[k]), float(self.thresholds[k])


def precision_recall(ratio: np.ndarray, correct: np.ndarray, relevant: int) -> PrecisionRecall:
    """Precision and recall of the matches accepted at ``ratio <= tau``, for every distinct ``tau``.

    Precision: correct accepted / accepted. Recall: correct accepted / ``relevant`` (the queries
    that have a correct match to find; SHOT's "corresponding features").
    """
    ratio = np.asarray(ratio, dtype=np.float64)
    correct = np.asarray(correct, dtype=bool)
    if ratio.size == 0 or relevant <= 0:
        empty = np.zeros(0)
        return PrecisionRecall(empty, empty, empty)
    order = np.argsort(ratio, kind="stable")
    sorted_ratio = ratio[order]
    hits = np.cumsum(correct[order])
    last = np.flatnonzero(np.append(np.diff(sorted_ratio) > 0, True))  # last index of each distinct ratio
    accepted = last + 1
    return PrecisionRecall(sorted_ratio[last], hits[last] / accepted, hits[last] / float(relevant))
