"""Batched spin images (Johnson & Hebert 1999) with bilinear binning (a pure kernel).

For an oriented point ``(p, n)`` a surface point ``x`` has the spin-map coordinates
``alpha = sqrt(|x - p|^2 - <n, x - p>^2)`` (distance from the normal line) and
``beta = <n, x - p>`` (signed height over the tangent plane). The image is a ``W x W`` array of
bins of size ``b``: column ``j`` sits at ``alpha = j b`` (``j = 0..W-1``) and row ``i`` at
``beta = (W - 1) b / 2 - i b``, so that ``alpha_max = (W - 1) b`` and
``beta_max = (W - 1) b / 2`` (Johnson & Hebert's ``i_max = 2 beta_max / b + 1``,
``j_max = alpha_max / b + 1``). With ``W`` odd the middle row is ``beta = 0``. Each point is
spread over the four bins around its ``(alpha, beta)`` with bilinear weights, as in the paper.
A point contributes only if the angle between its normal and ``n`` is at most the support angle.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from shrecbench.core.geometry.neighbours import PAIR_BUDGET, ball_chunks


def bilinear_accumulate(
    image_index: np.ndarray,
    alpha: np.ndarray,
    beta: np.ndarray,
    n_images: int,
    bin_size: float,
    image_width: int,
    weights: np.ndarray | None = None,
) -> np.ndarray:
    """Accumulate points into ``n_images`` spin images ``(n_images, W, W)`` with bilinear weights.

    Point ``p`` goes to image ``image_index[p]``; points outside ``0 <= alpha <= alpha_max``,
    ``|beta| <= beta_max`` are left out, and the share of a point that falls beyond the last row
    or column is dropped (Johnson & Hebert's images end there too).
    """
    w = int(image_width)
    half = (w - 1) / 2.0
    col = np.asarray(alpha, dtype=np.float64) / bin_size
    row = half - np.asarray(beta, dtype=np.float64) / bin_size
    inside = (col >= 0) & (col <= w - 1) & (row >= 0) & (row <= w - 1)
    col, row, image_index = col[inside], row[inside], np.asarray(image_index, dtype=np.int64)[inside]
    mass = np.ones(col.size) if weights is None else np.asarray(weights, dtype=np.float64)[inside]
    j, i = np.floor(col).astype(np.int64), np.floor(row).astype(np.int64)
    a, b = col - j, row - i
    flat = np.zeros(n_images * w * w)
    base = image_index * (w * w)
    for di, dj, share in ((0, 0, (1 - a) * (1 - b)), (0, 1, a * (1 - b)), (1, 0, (1 - a) * b), (1, 1, a * b)):
        ii, jj = i + di, j + dj
        ok = (ii < w) & (jj < w) & (share > 0)
        flat += np.bincount(base[ok] + ii[ok] * w + jj[ok], weights=(mass * share)[ok], minlength=flat.size)
    return flat.reshape(n_images, w, w)


def spin_images(
    vertices: np.ndarray,
    normals: np.ndarray,
    centres: np.ndarray,
    bin_size: float,
    image_width: int = 15,
    support_angle: float | None = 60.0,
    tree: cKDTree | None = None,
    budget: int = PAIR_BUDGET,
    weights: np.ndarray | None = None,
) -> np.ndarray:
    """Spin images of the oriented points ``(vertices[c], normals[c])`` for ``c`` in ``centres``.

    Every vertex within the image's support contributes (the centre included), if its normal is
    within ``support_angle`` degrees of the centre's normal (``None``: no angle limit). Returns
    ``(len(centres), W, W)`` bilinearly accumulated counts; rows go from ``beta = +beta_max``
    (row 0) to ``-beta_max``, columns from ``alpha = 0``. With ``weights`` ``(n,)`` each vertex
    adds its weight instead of 1 (e.g. its area: the counts of a uniformly resampled mesh).
    """
    vertices = np.asarray(vertices, dtype=np.float64)
    normals = np.asarray(normals, dtype=np.float64)
    centres = np.asarray(centres, dtype=np.int64).reshape(-1)
    if weights is not None:
        weights = np.asarray(weights, dtype=np.float64)
        if weights.shape != (vertices.shape[0],):
            raise ValueError(f"weights must have shape ({vertices.shape[0]},), got {weights.shape}")
    if bin_size <= 0 or image_width < 2:
        raise ValueError("bin_size must be positive and image_width at least 2")
    tree = cKDTree(vertices) if tree is None else tree
    w = int(image_width)
    alpha_max, beta_max = (w - 1) * bin_size, (w - 1) * bin_size / 2
    radius = float(np.hypot(alpha_max, beta_max))
    cos_limit = None if support_angle is None else float(np.cos(np.radians(support_angle)))
    if centres.size == 0:
        return np.zeros((0, w, w))
    unique, inverse = np.unique(centres, return_inverse=True)
    images = np.zeros((unique.size, w, w))
    position = np.empty(vertices.shape[0], dtype=np.int64)
    position[unique] = np.arange(unique.size)
    for chunk, local, cols, _ in ball_chunks(tree, radius, unique, budget=budget):
        rows = chunk[local]
        n_c = normals[rows]
        d = vertices[cols] - vertices[rows]
        beta = np.einsum("ij,ij->i", d, n_c)
        alpha = np.sqrt(np.maximum(np.einsum("ij,ij->i", d, d) - beta * beta, 0.0))
        if cos_limit is not None:
            keep = np.einsum("ij,ij->i", normals[cols], n_c) >= cos_limit
            local, alpha, beta, cols = local[keep], alpha[keep], beta[keep], cols[keep]
        mass = None if weights is None else weights[cols]
        images[position[chunk]] = bilinear_accumulate(local, alpha, beta, chunk.size, bin_size, w, mass)
    return images[inverse]
