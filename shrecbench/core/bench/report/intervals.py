"""The two-level (cluster) bootstrap behind every interval of the report, in plain numpy.

The benchmark's shapes come in clusters: each null shape has its transformed shapes. A table cell
is the mean of a metric over the transformed shapes of one class and strengths (over all null
shapes). One bootstrap replicate of a cell (Davison and Hinkley 1997, section 3.8, "strategy 2"):

1. draw as many null shapes as there are, with replacement (the same draw for every cell of a
   table and for every setting compared, so a table's Average and a paired difference see one
   consistent resample of the null shapes);
2. for every null shape drawn, draw its shapes in the cell, as many as it has there, with
   replacement (a null drawn twice is resampled twice, independently);
3. take the mean over every shape drawn.

A replicate is a weighted mean of the cell's values, the weight of a shape being how often it was
drawn; :func:`two_level_weights` makes the weights, :func:`weighted_means` applies them to any
number of value rows at once (so settings compared on the same shapes share their resamples: a
*paired* bootstrap), :func:`percentile_interval` reads the interval off the replicates.
"""

from __future__ import annotations

import numpy as np

N_BOOT = 2000
"""Bootstrap replicates per interval."""

SEED = 0
"""Seed of the bootstrap's random generator: the same results give the same intervals."""

LEVEL = 0.95
"""Coverage of the percentile intervals."""


def null_draws(n_clusters: int, n_boot: int, rng: np.random.Generator) -> np.ndarray:
    """``(n_boot, n_clusters)`` cluster indices drawn uniformly with replacement (stage 1)."""
    if n_clusters < 1:
        raise ValueError("the bootstrap needs at least one null shape")
    return rng.integers(0, n_clusters, size=(n_boot, n_clusters))


def two_level_weights(clusters: np.ndarray, draws: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """How often each member was drawn in each replicate: ``(n_boot, m)`` counts.

    ``clusters`` ``(m,)`` holds each member's cluster index (``0 <= c < draws.shape[1]``);
    ``draws`` ``(n_boot, J)`` the clusters drawn in each replicate (:func:`null_draws`). Each drawn
    cluster contributes a resample, with replacement, of its own members, as many as it has; a
    drawn cluster with no member here contributes nothing.
    """
    clusters = np.asarray(clusters, dtype=np.int64)
    n_boot, n_clusters = draws.shape
    m = len(clusters)
    order = np.argsort(clusters, kind="stable")
    size = np.bincount(clusters, minlength=n_clusters)
    start = np.concatenate([[0], np.cumsum(size)[:-1]])
    n = size[draws]  # (B, J): members of each drawn cluster
    width = int(size.max()) if m else 0
    slot = np.arange(width)
    pick = np.floor(rng.random((n_boot, n_clusters, width)) * n[..., None]).astype(np.int64)
    valid = slot < n[..., None]
    member = order[np.minimum(start[draws][..., None] + pick, max(m - 1, 0))]
    replicate = np.broadcast_to(np.arange(n_boot)[:, None, None], valid.shape)
    flat = (replicate * m + member)[valid]
    return np.bincount(flat, minlength=n_boot * m).reshape(n_boot, m).astype(np.float64)


def weighted_means(values: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """Replicates of the mean of each row of ``values`` ``(k, m)`` under ``weights`` ``(B, m)``: ``(k, B)``.

    NaN values are left out (as pandas' ``mean`` does for the point estimate). Computed as offsets
    from each row's median, so a constant row gives exactly its value in every replicate (a
    zero-width interval); a replicate whose weights all fall on NaN values is NaN.
    """
    values = np.atleast_2d(np.asarray(values, dtype=np.float64))
    finite = np.isfinite(values)
    with np.errstate(invalid="ignore", divide="ignore"):
        centre = np.array([np.median(row[ok]) if ok.any() else np.nan for row, ok in zip(values, finite)])
        offsets = np.where(finite, values - centre[:, None], 0.0)
        total = weights @ finite.T.astype(np.float64)  # (B, k)
        means = centre[None, :] + (weights @ offsets.T) / total
    return np.where(total > 0, means, np.nan).T


def percentile_interval(replicates: np.ndarray, level: float = LEVEL) -> tuple[np.ndarray, np.ndarray]:
    """The percentile interval of ``replicates`` along their last axis (NaN replicates left out)."""
    if not 0 < level < 1:
        raise ValueError(f"level must be in (0, 1); got {level}")
    tail = 100 * (1 - level) / 2
    replicates = np.asarray(replicates, dtype=np.float64)
    empty = ~np.isfinite(replicates).any(axis=-1)
    safe = np.where(empty[..., None], 0.0, replicates)
    low, high = np.nanpercentile(safe, [tail, 100 - tail], axis=-1)
    return np.where(empty, np.nan, low), np.where(empty, np.nan, high)


def excludes_zero(low: np.ndarray | float, high: np.ndarray | float) -> np.ndarray:
    """Whether the interval ``[low, high]`` lies wholly on one side of 0 (NaN: no)."""
    low, high = np.asarray(low, dtype=np.float64), np.asarray(high, dtype=np.float64)
    return (low > 0) | (high < 0)
