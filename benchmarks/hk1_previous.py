"""The HK1 pipeline's kernels as they were before the ``hk1-fast`` change, frozen as the oracle of
``benchmarks/bench_hk1_unit.py`` and ``tests/test_fast_marching.py`` (the new code must give the same numbers).

The fast-marching propagation (a ``heapq`` list heap, the triangle's sides read from ``faces`` and
``lengths`` at every update, one ``(source, target, distance)`` triple a pair), its sparse
symmetrisation (``one_way.multiply(one_way.T > 0)``, then ``(both + both.T) / 2``), and MeshLP's
assembly from those pairs through scipy's sparse products (``diag(a) K diag(a)``), copied unchanged.
Not used by the library.
"""

from __future__ import annotations

import heapq

import numpy as np
import scipy.sparse as sp

from shrecbench.core.errors import MeshError
from shrecbench.core.geometry.backends import compiled_module
from shrecbench.core.geometry.fast_marching import MAX_UNFOLDINGS, _incidence, intrinsic_delaunay, split_obtuse_corners
from shrecbench.core.geometry.laplacian import MESHLP_CUTOFF, lumped_mass
from shrecbench.core.geometry.validate import nonmanifold_edges


def propagate_from_every_vertex(
    faces: np.ndarray,
    lengths: np.ndarray,
    n_real: int,
    incident_ptr: np.ndarray,
    incident_face: np.ndarray,
    incident_corner: np.ndarray,
    max_distance: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One fast-marching propagation from every vertex, stopped at ``max_distance``.

    ``faces`` ``(m, 3)`` and ``lengths`` ``(m, 3)`` (``lengths[f, c]`` the length of the edge opposite
    corner ``c``): the first ``n_real`` rows are the triangulation, the rest virtual triangles from
    :func:`split_obtuse_corners`, which only update their corner 0. ``incident_*`` list, for vertex
    ``v``, the faces and corners at ``incident_ptr[v]:incident_ptr[v + 1]``. Returns ``(source, target,
    distance)`` of every pair with ``0 < distance <= max_distance``, one direction per propagation.
    Numba-compatible: the same function runs compiled or as plain Python.
    """
    n = incident_ptr.shape[0] - 1
    distance = np.full(n, np.inf)
    settled = np.zeros(n, dtype=np.bool_)  # expanded at its current distance
    touched = np.empty(n, dtype=np.int64)
    capacity = 16 * n + 16
    out_source = np.empty(capacity, dtype=np.int64)
    out_target = np.empty(capacity, dtype=np.int64)
    out_distance = np.empty(capacity, dtype=np.float64)
    size = 0
    for source in range(n):
        distance[source] = 0.0
        touched[0] = source
        n_touched = 1
        heap = [(0.0, source)]
        while len(heap) > 0:
            value, v = heapq.heappop(heap)
            if value > distance[v] or value > max_distance:
                continue  # stale entry, or beyond the radius: not expanded
            settled[v] = True
            for slot in range(incident_ptr[v], incident_ptr[v + 1]):
                f = incident_face[slot]
                i = incident_corner[slot]
                for side in range(2):  # update corner k from the edge (v, j), then j from (v, k)
                    corner_j = (i + 1 + side) % 3
                    corner_k = (i + 2 - side) % 3
                    j = faces[f, corner_j]
                    k = faces[f, corner_k]
                    virtual = f >= n_real
                    if k == v or (virtual and corner_k != 0):
                        continue
                    # the three sides: |v j| is opposite corner k, |v k| opposite j, |j k| opposite i
                    vj = lengths[f, corner_k]
                    vk = lengths[f, corner_j]
                    jk = lengths[f, i]
                    candidate = np.inf if virtual else value + vk  # the edge update (real edges only)
                    tj = distance[j]
                    # j must be settled (expanded at its current distance), as fast marching updates from
                    # accepted vertices only: the unfolded update is not monotone, so a tentative,
                    # too-long tj could give k too short
                    if j != v and j != k and settled[j] and vj > 0.0:
                        # unfold: v at (0, 0), j at (vj, 0), k above the axis, the source below
                        kx = (vk * vk - jk * jk + vj * vj) / (2.0 * vj)
                        ky2 = vk * vk - kx * kx
                        sx = (value * value - tj * tj + vj * vj) / (2.0 * vj)
                        sy2 = value * value - sx * sx
                        if ky2 > 0.0 and sy2 >= 0.0:
                            ky = np.sqrt(ky2)
                            sy = -np.sqrt(sy2)
                            cross = sx + (kx - sx) * (-sy) / (ky - sy)  # where S-K meets the axis
                            if 0.0 <= cross <= vj:
                                through = np.sqrt((kx - sx) * (kx - sx) + (ky - sy) * (ky - sy))
                                if through < candidate:
                                    candidate = through
                    if candidate < distance[k]:
                        if distance[k] == np.inf:
                            touched[n_touched] = k
                            n_touched += 1
                        distance[k] = candidate
                        settled[k] = False
                        if candidate <= max_distance:
                            heapq.heappush(heap, (candidate, k))
        for slot in range(n_touched):
            v = touched[slot]
            if v != source and distance[v] <= max_distance:
                if size == capacity:  # grow the three outputs (no helper: numba compiles this one function)
                    capacity *= 2
                    grown_source = np.empty(capacity, dtype=np.int64)
                    grown_source[:size] = out_source[:size]
                    out_source = grown_source
                    grown_target = np.empty(capacity, dtype=np.int64)
                    grown_target[:size] = out_target[:size]
                    out_target = grown_target
                    grown_distance = np.empty(capacity, dtype=np.float64)
                    grown_distance[:size] = out_distance[:size]
                    out_distance = grown_distance
                out_source[size] = source
                out_target[size] = v
                out_distance[size] = distance[v]
                size += 1
            distance[v] = np.inf
            settled[v] = False
    return out_source[:size], out_target[:size], out_distance[:size]


def local_fast_marching_distances(
    vertices: np.ndarray,
    faces: np.ndarray,
    max_distance: float,
    backend: str = "auto",
    name: str | None = None,
) -> sp.csr_matrix:
    """Geodesic distance, by fast marching, between every two distinct vertices at most ``max_distance`` apart.

    A symmetric sparse ``(n, n)`` matrix like
    :func:`~shrecbench.core.geometry.laplacian.local_geodesic_distances` (the exact one): a pair is
    kept when both propagations reached it within ``max_distance``, at the mean of the two
    directions. ``backend`` is one of :data:`~shrecbench.core.geometry.backends.BACKENDS`
    (``"scipy"`` runs the plain-Python loop: the same numbers, much slower).
    """
    if not (np.isfinite(max_distance) and max_distance > 0):
        raise ValueError(f"max_distance must be positive and finite, got {max_distance!r}")
    bad = nonmanifold_edges(faces)
    if bad.shape[0]:  # the intrinsic edge flips need every edge between at most two faces
        raise MeshError(name, f"fast-marching geodesics need a manifold mesh: {bad.shape[0]} edges are shared by "
                              "more than two faces")
    n = vertices.shape[0]
    tri = faces[(faces[:, 0] != faces[:, 1]) & (faces[:, 1] != faces[:, 2]) & (faces[:, 2] != faces[:, 0])]
    idt_faces, idt_lengths, twin = intrinsic_delaunay(vertices, tri)
    compiled = compiled_module("shrecbench.core.geometry.fast_marching_compiled", backend)
    split = split_obtuse_corners if compiled is None else compiled.split_obtuse_corners  # unchanged
    propagate = propagate_from_every_vertex if compiled is None else _compiled_propagate()
    split_faces, split_lengths = split(idt_faces, idt_lengths, twin, MAX_UNFOLDINGS)
    all_faces = np.concatenate([idt_faces, split_faces])
    ptr, face, corner = _incidence(all_faces, n, skip_first_corner_from=idt_faces.shape[0])
    source, target, dist = propagate(
        all_faces, np.concatenate([idt_lengths, split_lengths]), idt_faces.shape[0], ptr, face, corner,
        float(max_distance))
    one_way = sp.csr_matrix((dist, (source, target)), shape=(n, n))
    both = one_way.multiply(one_way.T > 0)
    return sp.csr_matrix(0.5 * (both + both.T))


def _compiled_propagate():  # noqa: ANN202
    """The previous propagation compiled by numba (not cached on disk: this file is loaded by path too)."""
    import numba

    global _COMPILED
    if _COMPILED is None:
        _COMPILED = numba.njit(nogil=True)(propagate_from_every_vertex)
    return _COMPILED


_COMPILED = None


def previous_meshlp_pairs(
    vertices: np.ndarray, faces: np.ndarray, radius: float
) -> tuple[np.ndarray, np.ndarray]:
    """The previous ``laplacian._meshlp_pairs`` for ``distance="fast-marching"``."""
    upper = sp.triu(local_fast_marching_distances(vertices, faces, radius), k=1).tocoo()
    return np.column_stack([upper.row, upper.col]).astype(np.int64), upper.data**2


def previous_meshlp_stiffness(
    vertices: np.ndarray, faces: np.ndarray, t: float, cutoff: float = MESHLP_CUTOFF,
    distance: str = "fast-marching", name: str | None = None,
) -> tuple[sp.csr_matrix, sp.csr_matrix]:
    """The previous ``laplacian.meshlp_stiffness`` with fast-marching distances, unchanged (same signature)."""
    if distance != "fast-marching":
        raise ValueError(f"the frozen previous operator is the fast-marching one, not {distance!r}")
    n = vertices.shape[0]
    mass = lumped_mass(vertices, faces)
    a = mass.diagonal()
    pairs, d2 = previous_meshlp_pairs(vertices, faces, cutoff * np.sqrt(4.0 * t))
    k = np.exp(-d2 / (4.0 * t))
    rows = np.concatenate([pairs[:, 0], pairs[:, 1]])
    cols = np.concatenate([pairs[:, 1], pairs[:, 0]])
    kernel = sp.csr_matrix((np.concatenate([k, k]), (rows, cols)), shape=(n, n))
    weighted = sp.diags(a) @ kernel @ sp.diags(a)
    degree = np.asarray(weighted.sum(axis=1)).ravel()
    stiffness = (sp.diags(degree) - weighted) / (4.0 * np.pi * t * t)
    return stiffness.tocsr(), mass
