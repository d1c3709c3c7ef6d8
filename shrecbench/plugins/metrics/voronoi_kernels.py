"""Exact geodesic Voronoi labels: for every vertex, the geodesically nearest of a set of sources.

Pure kernels of arrays. The exact solver comes in as a callable
``exact(vertices, faces, sources, max_distance) -> (n,)`` (one multi-source MMP run on the mesh
given, ``inf`` beyond the radius), so that :func:`nearest_source_labels` can run it on submeshes.

:func:`nearest_source_labels` is the one the metrics use. :func:`nearest_source_labels_batched`
is the scheme it replaced (issue 20): the same labels at many times the cost; it is kept as the
reference of ``benchmarks/bench_nearest_feature.py`` and of the tests.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import dijkstra
from scipy.spatial import cKDTree

ExactDistance = Callable[[np.ndarray, float | None], np.ndarray]
"""``exact_distance(sources, max_distance)``: exact geodesic distance to the nearest source, ``inf`` beyond."""

ExactSolver = Callable[[np.ndarray, np.ndarray, np.ndarray, float], np.ndarray]
"""``exact(vertices, faces, sources, max_distance)``: an exact multi-source run on the mesh given."""


def _check(sources: np.ndarray) -> np.ndarray:
    sources = np.asarray(sources, dtype=np.int64)
    if sources.size == 0:
        raise ValueError("nearest_source_labels needs at least one source")
    if np.any(np.diff(sources) <= 0):
        raise ValueError("sources must be sorted and unique")
    return sources


def vertex_margin(positions: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Per vertex, twice the longest edge of the faces around it (``0`` for a vertex in no face).

    A point of a face lies within that face's longest edge of each of its corners.
    """
    positions = np.asarray(positions, dtype=np.float64)
    faces = np.asarray(faces, dtype=np.int64)
    margin = np.zeros(positions.shape[0])
    if faces.size:
        corners = positions[faces]
        longest = np.linalg.norm(corners - np.roll(corners, 1, axis=1), axis=2).max(axis=1)
        np.maximum.at(margin, faces.ravel(), np.repeat(2.0 * longest, 3))
    return margin


def _near_pairs(tree: cKDTree, points: np.ndarray, reach: np.ndarray,
                block_elements: int = 4_000_000) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every (point, tree point) within ``reach[point]``: point rows, tree indices, distances (by point, nearest first).

    ``k``-nearest queries in blocks of points of about ``block_elements`` entries.
    """
    counts = tree.query_ball_point(points, reach, return_length=True)
    rows, cols, dists = [], [], []
    step = max(1, block_elements // int(min(int(counts.max(initial=0)) + 1, tree.n)))
    for start in range(0, points.shape[0], step):
        stop = min(points.shape[0], start + step)
        k = int(min(int(counts[start:stop].max(initial=0)) + 1, tree.n))
        dist, index = tree.query(points[start:stop], k=np.arange(1, k + 1))
        row, col = np.nonzero(dist <= reach[start:stop, None])
        rows.append(row + start)
        cols.append(index[row, col])
        dists.append(dist[row, col])
    return np.concatenate(rows), np.concatenate(cols), np.concatenate(dists)


def _choose(vertex: np.ndarray, source: np.ndarray, value: np.ndarray, n: int, rtol: float,
            length_scale: float) -> tuple[np.ndarray, np.ndarray]:
    """Per vertex, the smallest ``value`` and the lowest ``source`` within the tie tolerance of it."""
    best = np.full(n, np.inf)
    np.minimum.at(best, vertex, value)
    tie = np.isfinite(value) & (value <= best[vertex] + rtol * np.maximum(length_scale, value))
    label = np.full(n, np.iinfo(np.int64).max)
    np.minimum.at(label, vertex[tie], source[tie])
    return best, label


def nearest_source_labels(
    positions: np.ndarray,
    faces: np.ndarray,
    sources: np.ndarray,
    distance: np.ndarray,
    exact: ExactSolver,
    rtol: float = 1e-9,
    length_scale: float = 1.0,
) -> np.ndarray:
    """For every vertex, the index (into ``sources``) of its geodesically nearest source; ``-1`` if unreachable.

    ``distance`` is the exact distance to the nearest source (one multi-source run), ``exact`` the
    exact solver (run here on submeshes). Ties go to the lower index: distances equal within
    ``rtol`` times the larger of the distance and ``length_scale`` (a length of the shape: its
    TOSCA unit) are ties, so the labels do not depend on the shape's units.

    Exact without a run from every source on the whole mesh. Write ``D`` for ``distance``,
    ``d_s`` for the distance from source ``s`` and ``f_s(p) = |p - s| - D(p)``.

    * Straight lines bound geodesics from below, so only a source with ``f_s(v) <= tol`` can be
      nearest to ``v``: a vertex with one such candidate (most of them) takes it, with no run.
    * For the others, each candidate source ``s`` is run once, to the largest ``D + 2 tol`` among
      them, on the faces having a corner ``a`` with ``f_s(a) <= margin(a) + 2 tol``
      (:func:`vertex_margin`) and every corner within that radius plus the longest edge of ``s`` in
      space (where a path that short can go). That submesh holds every shortest path from ``s`` to a vertex where
      ``s`` is nearest or ties: along such a path ``d_s - D`` never exceeds its value at the end
      (else another source would beat ``s`` there), so ``f_s <= tol`` on the path, and ``f_s`` is
      2-Lipschitz within a face (``|p - s|`` and ``D`` are 1-Lipschitz). On a submesh distances
      only grow, so a source that is not nearest stays not nearest.
    """
    positions = np.asarray(positions, dtype=np.float64)
    faces = np.asarray(faces, dtype=np.int64)
    sources = _check(sources)
    distance = np.asarray(distance, dtype=np.float64)
    n = positions.shape[0]
    labels = np.full(n, -1, dtype=np.int64)
    vertices = np.flatnonzero(np.isfinite(distance))
    if sources.size == 1 or vertices.size == 0:
        labels[vertices] = 0
        return labels
    d = distance[vertices]
    tol = rtol * np.maximum(length_scale, d)
    margin_all = vertex_margin(positions, faces)
    margin = margin_all[vertices]
    tree = cKDTree(positions[sources])
    # region pairs: (vertex, source) with f_s(v) <= margin(v) + 2 tol; candidates: f_s(v) <= 2 tol
    row, src, dist = _near_pairs(tree, positions[vertices], d + margin + 2.0 * rtol * max(length_scale, float(d.max())))
    candidate = dist <= d[row] + 2.0 * tol[row]
    count = np.bincount(row[candidate], minlength=vertices.size)
    _, nearest = tree.query(positions[vertices])
    labels[vertices] = nearest
    ambiguous = count[row] > 1
    runs = candidate & ambiguous
    if not runs.any():
        return labels
    edge = float(margin_all.max()) / 2.0
    value = _run_candidates(positions, faces, sources, vertices, d, tol, row, src, runs, exact, edge)
    best, chosen = _choose(row[runs], src[runs], value, vertices.size, rtol, length_scale)
    settle = np.flatnonzero(count > 1)
    if np.any(~(best[settle] <= d[settle] + tol[settle])):
        raise RuntimeError("nearest-source labels do not match the multi-source distance")
    labels[vertices[settle]] = chosen[settle]
    return labels


def _run_candidates(positions: np.ndarray, faces: np.ndarray, sources: np.ndarray, vertices: np.ndarray,
                    d: np.ndarray, tol: np.ndarray, row: np.ndarray, src: np.ndarray, runs: np.ndarray,
                    exact: ExactSolver, edge: float) -> np.ndarray:
    """The exact distance of each pair marked ``runs``: one truncated run per source on its region's faces.

    ``edge`` is the mesh's longest edge.
    """
    k = sources.size
    radius = np.zeros(k)
    np.maximum.at(radius, src[runs], d[row[runs]] + 2.0 * tol[row[runs]])
    # faces with a corner in the source's region, as a sparse (faces x sources) product
    region = sp.csr_matrix((np.ones(row.size), (vertices[row], src)), shape=(positions.shape[0], k))
    corner = sp.csr_matrix((np.ones(faces.size), (np.repeat(np.arange(faces.shape[0]), 3), faces.ravel())),
                           shape=(faces.shape[0], positions.shape[0]))
    face_of = (corner @ region).tocsc()
    face_of.sort_indices()
    pair = np.flatnonzero(runs)
    pair = pair[np.argsort(src[pair], kind="stable")]
    starts = np.searchsorted(src[pair], np.arange(k + 1))
    value = np.full(row.size, np.inf)
    local = np.full(positions.shape[0], -1, dtype=np.int64)
    for s in np.flatnonzero(radius > 0):
        mine = faces[face_of.indices[face_of.indptr[s] : face_of.indptr[s + 1]]]
        reach = np.linalg.norm(positions[mine] - positions[sources[s]], axis=2).max(axis=1)
        mine = mine[reach <= radius[s] + edge]  # a path no longer than the radius stays within it in space
        if mine.size == 0:  # a source in no face reaches no other vertex
            continue
        kept = np.unique(mine)
        local[kept] = np.arange(kept.size)
        run = np.asarray(exact(positions[kept], local[mine], local[sources[s : s + 1]], float(radius[s])))
        these = pair[starts[s] : starts[s + 1]]
        at = local[vertices[row[these]]]
        value[these] = np.where(at >= 0, run[np.maximum(at, 0)], np.inf)
        local[kept] = -1
    return value[runs]


def _separated_batches(positions: np.ndarray, radii: np.ndarray) -> list[np.ndarray]:
    """Group sources so that within a group every two are more than ``2 * max radius`` apart in space.

    Euclidean distance is a lower bound of geodesic distance, so the truncated geodesic balls of
    one group are disjoint and each vertex a group's run reaches is nearest (in space) to the
    source whose ball holds it.
    """
    order = np.argsort(-radii, kind="stable")
    batches: list[list[int]] = []
    batch_radius: list[float] = []
    batch_points: list[list[np.ndarray]] = []
    for index in order:
        p = positions[index]
        for b, members in enumerate(batches):
            pts = np.asarray(batch_points[b])
            if np.min(np.linalg.norm(pts - p, axis=1)) > 2.0 * batch_radius[b]:
                members.append(int(index))
                batch_points[b].append(p)
                break
        else:
            batches.append([int(index)])
            batch_radius.append(float(radii[index]))
            batch_points.append([p])
    return [np.asarray(b, dtype=np.int64) for b in batches]


def nearest_source_labels_batched(
    positions: np.ndarray,
    sources: np.ndarray,
    distance: np.ndarray,
    graph: sp.csr_matrix,
    exact_distance: ExactDistance,
    slack: float = 0.1,
    rtol: float = 1e-9,
    max_rounds: int = 20,
    length_scale: float = 1.0,
) -> np.ndarray:
    """The labels of :func:`nearest_source_labels` by the scheme used before issue 20 (for comparison).

    ``exact_distance`` runs on the whole mesh. Approximate cells from Dijkstra on the edge
    ``graph`` give each source a radius; sources are run in spatially separated groups (one
    truncated multi-source run per group, see :func:`_separated_batches`); every vertex whose
    best distance found does not match ``distance`` makes the radii grow and its candidates run
    again. Ties go to the lower index, within ``rtol`` times the larger of the distance and
    ``length_scale``.
    """
    positions = np.asarray(positions, dtype=np.float64)
    sources = _check(sources)
    distance = np.asarray(distance, dtype=np.float64)
    n = positions.shape[0]
    finite = np.isfinite(distance)
    labels = np.full(n, -1, dtype=np.int64)
    if sources.size == 1:
        labels[finite] = 0
        return labels
    step = float(graph.data.max()) if graph.nnz else 0.0
    _, _, graph_source = dijkstra(graph, directed=False, indices=sources, min_only=True, return_predecessors=True)
    approx = np.full(n, -1, dtype=np.int64)
    reached = graph_source >= 0
    approx[reached] = np.searchsorted(sources, graph_source[reached])
    radii = np.zeros(sources.size)
    ok = finite & (approx >= 0)
    np.maximum.at(radii, approx[ok], distance[ok])
    radii = radii * (1.0 + slack) + 2.0 * step
    best = np.full(n, np.inf)
    todo = np.arange(sources.size)
    for _ in range(max_rounds):
        for batch in _separated_batches(positions[sources[todo]], radii[todo]):
            members = todo[batch]
            d = np.asarray(exact_distance(sources[members], float(radii[members].max())), dtype=np.float64)
            hit = np.flatnonzero(np.isfinite(d))
            if hit.size == 0:
                continue
            if members.size == 1:
                candidate = np.full(hit.size, members[0])
            else:
                _, which = cKDTree(positions[sources[members]]).query(positions[hit])
                candidate = members[which]
            dv = d[hit]
            tol = rtol * np.maximum(length_scale, dv)
            better = (dv < best[hit] - tol) | ((np.abs(dv - best[hit]) <= tol) & (candidate < labels[hit]))
            best[hit[better]] = dv[better]
            labels[hit[better]] = candidate[better]
        mismatch = finite & ~(best <= distance + rtol * np.maximum(length_scale, distance))
        if not mismatch.any():
            return labels
        need = float(distance[mismatch].max()) * (1.0 + slack) + 2.0 * step
        todo = np.flatnonzero(radii < need)
        if todo.size == 0:  # every source already reaches that far: the runs disagree with `distance`
            raise RuntimeError("nearest-source labels do not match the multi-source distance")
        radii[todo] = need
    raise RuntimeError(f"nearest-source labels did not settle in {max_rounds} rounds")
