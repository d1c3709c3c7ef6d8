"""Pure kernels of the descriptor-matching metric: nearest neighbours, the ratio test, precision-recall.

Nothing here knows about plugins or shape contexts; geodesic distances come in through a callable
``exact_distance(sources, max_distance) -> (n,)`` (one multi-source exact run, ``inf`` beyond).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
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


def separated_groups(positions: np.ndarray, radius: float) -> list[np.ndarray]:
    """Split points into groups whose members are pairwise more than ``2 * radius`` apart in space.

    Greedy colouring of the graph of pairs within ``2 * radius``; indices into ``positions``.
    """
    positions = np.asarray(positions, dtype=np.float64).reshape(-1, 3)
    n = positions.shape[0]
    pairs = cKDTree(positions).query_pairs(2.0 * radius, output_type="ndarray")
    neighbours: list[list[int]] = [[] for _ in range(n)]
    for a, b in pairs:
        neighbours[a].append(int(b))
        neighbours[b].append(int(a))
    colour = np.full(n, -1, dtype=np.int64)
    for i in range(n):  # a loop over the (few hundred) sources, not over vertices
        taken = {int(colour[j]) for j in neighbours[i] if colour[j] >= 0}
        c = 0
        while c in taken:
            c += 1
        colour[i] = c
    return [np.flatnonzero(colour == c) for c in range(int(colour.max()) + 1)] if n else []


def correct_matches(matched: np.ndarray, truth: np.ndarray, positions: np.ndarray, radius: float,
                    exact_distance: ExactDistance) -> np.ndarray:
    """Whether each matched vertex lies within geodesic ``radius`` of its query's ground-truth vertex.

    ``matched`` and ``truth`` are vertex indices on the same shape (``positions`` its vertices).
    The matched vertices are run in groups more than ``2 * radius`` apart in space, one truncated
    multi-source run per group: their balls are disjoint, so a truth vertex reached within
    ``radius`` by a group's run, and within ``radius`` in space of its own matched vertex, is within
    ``radius`` of that vertex.
    """
    matched = np.asarray(matched, dtype=np.int64)
    truth = np.asarray(truth, dtype=np.int64)
    correct = np.zeros(matched.shape, dtype=bool)
    if matched.size == 0:
        return correct
    positions = np.asarray(positions, dtype=np.float64)
    sources, which = np.unique(matched, return_inverse=True)
    near_in_space = np.linalg.norm(positions[truth] - positions[matched], axis=1) <= radius
    for group in separated_groups(positions[sources], radius):
        field = exact_distance(sources[group], radius)
        mine = np.isin(which, group)
        correct[mine] = near_in_space[mine] & (field[truth[mine]] <= radius)
    return correct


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
