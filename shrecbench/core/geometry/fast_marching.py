"""Local geodesic distances by fast marching on the intrinsic Delaunay triangulation.

MeshLP needs, for every vertex, the geodesic distance to every vertex within a small radius
(a few edge lengths). :func:`local_fast_marching_distances` gets them with one fast-marching
propagation from each vertex, stopped at the radius, instead of one exact (MMP) propagation:

1. **Intrinsic Delaunay triangulation** (Fisher et al. 2007, libigl's
   ``intrinsic_delaunay_triangulation``): the same surface, the same vertices, edges flipped
   until every edge is Delaunay. Simplified meshes are full of obtuse triangles (up to 173
   degrees), which break fast marching's causality; on the intrinsic Delaunay triangulation
   they are rare, and every edge is still a geodesic segment of the surface.
2. **Obtuse corners split** (Kimmel & Sethian 1998, section 4): the few obtuse corners left get
   two virtual triangles each, from a vertex found by unfolding the triangles across the far
   edge into the corner's plane until one lies in the section where both new angles are at most
   90 degrees (:func:`split_obtuse_corners`); they only update the obtuse corner.
3. **Fast marching with label correction** (Kimmel & Sethian 1998, the first-order update on a
   triangle, here with a point source unfolded into the triangle's plane): a vertex ``C`` of a
   triangle ``ABC`` whose vertex ``A`` is being expanded and whose vertex ``B`` is settled gets
   the distance from the *virtual source* ``S``, the point of the unfolded plane at ``T_A`` from
   ``A`` and ``T_B`` from ``B`` on the far side of ``AB``: ``T_C = |S - C|``, taken only when the
   segment ``SC`` crosses the edge ``AB`` (the update is then upwind); besides, on real edges,
   ``T_A + |AC|``. A distance is exact on a developable patch, where the planar-front update of
   the original method errs near the source. A vertex whose distance decreases after it was
   expanded is unsettled and expanded again (label correction), so the result is a fixed point of
   the updates.

The propagation loop is :func:`propagate_from_every_vertex`: plain Python over arrays, run as it
is (the fallback) or compiled by numba (:mod:`.fast_marching_compiled`, through
:func:`~shrecbench.core.geometry.backends.compiled_module`); both give the same numbers.
``docs/methods/heat_kernel.md`` states the update and ``benchmarks/bench_fast_marching.py``
validates it against the exact distances.
"""

from __future__ import annotations

import heapq

import numpy as np
import scipy.sparse as sp

from shrecbench.core.errors import MeshError
from shrecbench.core.geometry.backends import compiled_module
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


MAX_UNFOLDINGS = 10
"""How many triangles :func:`split_obtuse_corners` unfolds at most to find a splitting vertex."""


def split_obtuse_corners(
    faces: np.ndarray, lengths: np.ndarray, twin: np.ndarray, max_unfoldings: int
) -> tuple[np.ndarray, np.ndarray]:
    """Kimmel & Sethian's (1998) split of every obtuse angle: two virtual triangles per obtuse corner.

    For an obtuse corner ``C`` of face ``ABC``, the triangles across ``AB`` are unfolded into the
    plane of ``ABC``, one after another (crossing the next edge that the section lies behind), until
    a vertex ``D`` lies in the section of ``C`` where both angles ``ACD`` and ``DCB`` are at most 90
    degrees; ``CAD`` and ``CDB``, with their sides measured in the unfolding, then update ``C`` as
    acute triangles would. ``twin[3 f + c]`` is the half-edge ``3 g + d`` across the edge opposite
    corner ``c`` of face ``f`` (``-1`` on a boundary). Returns ``(faces (k, 3), lengths (k, 3))`` of
    the virtual triangles, corner 0 their ``C``; a corner whose search leaves the mesh, meets a
    repeated vertex or takes more than ``max_unfoldings`` steps gets none. Numba-compatible.
    """
    m = faces.shape[0]
    out_faces = np.empty((2 * m, 3), dtype=np.int64)
    out_lengths = np.empty((2 * m, 3), dtype=np.float64)
    size = 0
    for f in range(m):
        for c in range(3):
            ca, cb, ab = lengths[f, (c + 2) % 3], lengths[f, (c + 1) % 3], lengths[f, c]
            if ca <= 0.0 or cb <= 0.0 or ab <= 0.0 or ca * ca + cb * cb >= ab * ab:
                continue  # not obtuse at C (or degenerate)
            # the plane of ABC: C at the origin, A on the positive x axis, B above it
            theta = np.arccos(max(-1.0, min(1.0, (ca * ca + cb * cb - ab * ab) / (2.0 * ca * cb))))
            ax, ay = ca, 0.0
            bx, by = cb * np.cos(theta), cb * np.sin(theta)
            vertex_a, vertex_b = faces[f, (c + 1) % 3], faces[f, (c + 2) % 3]
            px, py, qx, qy = ax, ay, bx, by  # the edge crossed next: P on A's side, Q on B's side
            rx, ry = 0.0, 0.0  # the apex of the triangle before the edge (C first): D goes on the other side
            vertex_p, vertex_q = vertex_a, vertex_b
            half = 3 * f + c
            found = -1
            dx = dy = 0.0
            for _ in range(max_unfoldings):
                across = twin[half]
                if across < 0 or vertex_p == vertex_q:
                    break
                g, corner_d = across // 3, across % 3
                first, second = faces[g, (corner_d + 1) % 3], faces[g, (corner_d + 2) % 3]
                if first == vertex_p and second == vertex_q:
                    corner_p, corner_q = (corner_d + 1) % 3, (corner_d + 2) % 3
                elif first == vertex_q and second == vertex_p:
                    corner_p, corner_q = (corner_d + 2) % 3, (corner_d + 1) % 3
                else:
                    break
                pd, qd = lengths[g, corner_q], lengths[g, corner_p]
                ex, ey = qx - px, qy - py
                pq = np.sqrt(ex * ex + ey * ey)
                if pq <= 0.0:
                    break
                ex, ey = ex / pq, ey / pq
                along = (pd * pd - qd * qd + pq * pq) / (2.0 * pq)
                off = np.sqrt(max(pd * pd - along * along, 0.0))
                nx, ny = -ey, ex  # the normal of PQ away from the previous apex
                if nx * (rx - px) + ny * (ry - py) > 0.0:
                    nx, ny = -nx, -ny
                dx, dy = px + along * ex + off * nx, py + along * ey + off * ny
                phi = np.arctan2(dy, dx)  # the angle of CD from CA (CB is at theta)
                if theta - 0.5 * np.pi <= phi <= 0.5 * np.pi:
                    found = faces[g, corner_d]
                    break
                if phi < theta - 0.5 * np.pi:  # the section lies behind the edge D-Q
                    half = 3 * g + corner_p
                    rx, ry = px, py
                    px, py, vertex_p = dx, dy, faces[g, corner_d]
                else:  # behind the edge P-D
                    half = 3 * g + corner_q
                    rx, ry = qx, qy
                    qx, qy, vertex_q = dx, dy, faces[g, corner_d]
            if found < 0:
                continue
            vertex_c = faces[f, c]
            cd = np.sqrt(dx * dx + dy * dy)
            ad = np.sqrt((dx - ax) * (dx - ax) + (dy - ay) * (dy - ay))
            bd = np.sqrt((dx - bx) * (dx - bx) + (dy - by) * (dy - by))
            out_faces[size, 0], out_faces[size, 1], out_faces[size, 2] = vertex_c, vertex_a, found
            out_lengths[size, 0], out_lengths[size, 1], out_lengths[size, 2] = ad, cd, ca
            out_faces[size + 1, 0], out_faces[size + 1, 1], out_faces[size + 1, 2] = vertex_c, found, vertex_b
            out_lengths[size + 1, 0], out_lengths[size + 1, 1], out_lengths[size + 1, 2] = bd, cb, cd
            size += 2
    return out_faces[:size], out_lengths[:size]


def _twins(faces: np.ndarray, edge_map: np.ndarray) -> np.ndarray:
    """``twin[3 f + c]``: the half-edge across the edge opposite corner ``c`` of ``f``, ``-1`` on a boundary.

    ``edge_map`` is libigl's ``EMAP`` (half-edge ``f + m c`` to its undirected edge), which tells the
    edges of an intrinsic triangulation apart even where two join the same two vertices.
    """
    m = faces.shape[0]
    half = np.arange(3 * m)
    ours = 3 * (half % m) + half // m  # igl's f + m c as 3 f + c
    order = np.argsort(edge_map, kind="stable")
    sorted_edges = edge_map[order]
    twin = np.full(3 * m, -1, dtype=np.int64)
    pair = np.flatnonzero(sorted_edges[1:] == sorted_edges[:-1])
    first, second = ours[order[pair]], ours[order[pair + 1]]
    twin[first], twin[second] = second, first
    return twin


def intrinsic_delaunay(vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(faces, lengths, twin)`` of the intrinsic Delaunay triangulation of the surface (libigl, Fisher et al. 2007).

    ``lengths[f, c]`` is the length of the edge opposite corner ``c`` of ``faces[f]``; ``twin`` as in
    :func:`split_obtuse_corners`. The vertices are the input's; combinatorially the faces may
    repeat a vertex (the geometry stays well defined).
    """
    import igl

    f = np.ascontiguousarray(faces, dtype=np.int64)
    lengths = igl.edge_lengths(np.ascontiguousarray(vertices, dtype=np.float64), f)
    new_lengths, new_faces, _, _, edge_map, _ = igl.intrinsic_delaunay_triangulation(lengths, f)
    new_faces = np.ascontiguousarray(new_faces, dtype=np.int64)
    return new_faces, np.ascontiguousarray(new_lengths, dtype=np.float64), _twins(new_faces, np.asarray(edge_map))


def _incidence(faces: np.ndarray, n: int, skip_first_corner_from: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """For each vertex, its ``(face, corner)`` slots: CSR ``(ptr (n+1,), face, corner)``; from face
    ``skip_first_corner_from`` on (the virtual triangles), corner 0 has no slot (it is only updated)."""
    slot = np.arange(faces.size)
    keep = ~((slot // 3 >= skip_first_corner_from) & (slot % 3 == 0))
    slot = slot[keep]
    owner = faces.ravel()[keep]
    order = np.argsort(owner, kind="stable")
    ptr = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(np.bincount(owner, minlength=n), out=ptr[1:])
    return ptr, (slot[order] // 3).astype(np.int64), (slot[order] % 3).astype(np.int64)


def fast_marching_kernels():  # noqa: ANN201 (a module-like namespace)
    """The plain-Python kernels, as the fallback of :mod:`.fast_marching_compiled` (same names)."""
    import types

    return types.SimpleNamespace(split_obtuse_corners=split_obtuse_corners,
                                 propagate_from_every_vertex=propagate_from_every_vertex)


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
    kernels = fast_marching_kernels() if compiled is None else compiled
    split_faces, split_lengths = kernels.split_obtuse_corners(idt_faces, idt_lengths, twin, MAX_UNFOLDINGS)
    all_faces = np.concatenate([idt_faces, split_faces])
    ptr, face, corner = _incidence(all_faces, n, skip_first_corner_from=idt_faces.shape[0])
    source, target, dist = kernels.propagate_from_every_vertex(
        all_faces, np.concatenate([idt_lengths, split_lengths]), idt_faces.shape[0], ptr, face, corner,
        float(max_distance))
    one_way = sp.csr_matrix((dist, (source, target)), shape=(n, n))
    both = one_way.multiply(one_way.T > 0)
    return sp.csr_matrix(0.5 * (both + both.T))
