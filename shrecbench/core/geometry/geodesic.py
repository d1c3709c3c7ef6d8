"""Geodesic distances on triangle meshes.

* :func:`exact_geodesic_distance`: exact polyhedral distances (MMP algorithm, the ``gdist`` module
  of the ``tvb-gdist`` package) from a *set* of sources in one propagation, optionally stopped at
  a radius. This is what ball tests use.
* :class:`HeatGeodesicSolver`: the heat method (potpourri3d), factored once and queried many
  times; a few percent off, so only for uses that tolerate it (farthest-point selection).

gdist aborts the whole process on an edge shared by more than two faces, so the input is checked
first and refused with a :class:`MeshError`.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from shrecbench.core.errors import MeshError
from shrecbench.core.geometry.validate import nonmanifold_edges


def _as_sources(sources: np.ndarray | list[int] | int, n: int) -> np.ndarray:
    src = np.unique(np.atleast_1d(np.asarray(sources, dtype=np.int64)))
    if src.size == 0:
        raise ValueError("geodesic distance needs at least one source vertex")
    if src[0] < 0 or src[-1] >= n:
        raise ValueError(f"source vertex out of range: valid indices are 0..{n - 1}")
    return src


def exact_geodesic_distance(
    vertices: np.ndarray,
    faces: np.ndarray,
    sources: np.ndarray | list[int] | int,
    max_distance: float | None = None,
    name: str | None = None,
) -> np.ndarray:
    """Distance from every vertex to the nearest source, ``(n,)``; ``inf`` beyond ``max_distance``.

    Vertices in other connected components than every source are at ``inf``.
    """
    import gdist

    n = vertices.shape[0]
    src = _as_sources(sources, n)
    bad = nonmanifold_edges(faces)
    if bad.shape[0]:
        raise MeshError(
            name,
            f"exact geodesics need a manifold mesh: {bad.shape[0]} edges are shared by more than two "
            f"faces (first: {bad[0].tolist()})",
        )
    tri = faces[(faces[:, 0] != faces[:, 1]) & (faces[:, 1] != faces[:, 2]) & (faces[:, 2] != faces[:, 0])]
    kwargs = {} if max_distance is None else {"max_distance": float(max_distance)}
    dist = gdist.compute_gdist(
        np.ascontiguousarray(vertices, dtype=np.float64),
        np.ascontiguousarray(tri, dtype=np.int32),
        source_indices=src.astype(np.int32),
        **kwargs,
    )
    dist = np.asarray(dist, dtype=np.float64)
    limit = np.inf if max_distance is None else float(max_distance)
    dist[(dist >= 1e99) | (dist > limit)] = np.inf
    dist[src] = 0.0
    return dist


class HeatGeodesicSolver:
    """Heat-method distances (Crane et al. 2013, via potpourri3d): factor once, query many."""

    def __init__(self, vertices: np.ndarray, faces: np.ndarray, t_coef: float = 1.0):
        import potpourri3d as pp3d

        self._solver = pp3d.MeshHeatMethodDistanceSolver(
            np.ascontiguousarray(vertices, dtype=np.float64), np.ascontiguousarray(faces, dtype=np.int64), t_coef
        )
        self.n = vertices.shape[0]

    def distance(self, sources: np.ndarray | list[int] | int) -> np.ndarray:
        src = _as_sources(sources, self.n)
        if src.size == 1:
            return np.asarray(self._solver.compute_distance(int(src[0])), dtype=np.float64)
        return np.asarray(self._solver.compute_distance_multisource([int(s) for s in src]), dtype=np.float64)


def farthest_point_sampling(
    distance_from: Callable[[int], np.ndarray], n_vertices: int, count: int, first: int
) -> np.ndarray:
    """Greedy farthest-point selection given ``distance_from(vertex) -> (n,)`` distances.

    Unreached vertices (``inf``, another component) count as farthest, so every component is visited.
    """
    count = min(count, n_vertices)
    chosen = [int(first)]
    nearest = np.asarray(distance_from(first), dtype=np.float64).copy()
    for _ in range(count - 1):
        candidate = int(np.argmax(np.where(np.isnan(nearest), -1.0, nearest)))
        if nearest[candidate] <= 0:
            break
        chosen.append(candidate)
        np.minimum(nearest, distance_from(candidate), out=nearest)
    return np.asarray(chosen, dtype=np.int64)
