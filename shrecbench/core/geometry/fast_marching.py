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

The kernels are :func:`update_table` (each vertex's updates and their fixed geometry, once per
mesh), :func:`propagate_from_every_vertex` (the propagations, with an indexed heap) and
:func:`mutual_distances` (the pairs both directions reached, as CSR): plain Python over arrays,
run as they are (the fallback) or compiled by numba (:mod:`.fast_marching_compiled`, through
:func:`~shrecbench.core.geometry.backends.compiled_module`); both give the same numbers.
``docs/methods/heat_kernel.md`` states the update and ``benchmarks/bench_fast_marching.py``
validates it against the exact distances.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from shrecbench.core.errors import MeshError
from shrecbench.core.geometry.backends import compiled_module
from shrecbench.core.geometry.validate import nonmanifold_edges


def update_table(
    faces: np.ndarray,
    lengths: np.ndarray,
    n_real: int,
    incident_ptr: np.ndarray,
    incident_face: np.ndarray,
    incident_corner: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every update an expansion of a vertex makes, in the order it makes them, with its fixed geometry.

    ``faces`` ``(m, 3)`` and ``lengths`` ``(m, 3)`` (``lengths[f, c]`` the length of the edge opposite
    corner ``c``): the first ``n_real`` rows are the triangulation, the rest virtual triangles from
    :func:`split_obtuse_corners`, which only update their corner 0. ``incident_*`` list, for vertex
    ``v``, the faces and corners at ``incident_ptr[v]:incident_ptr[v + 1]``. Expanding ``v`` updates,
    for each incident slot (face ``f``, corner ``i``), corner ``k`` from the edge ``(v, j)`` and then
    ``j`` from ``(v, k)``. Returns ``(ptr (n + 1,), vertices (u, 2), geometry (u, 4))``: the updates of
    ``v`` are rows ``ptr[v]:ptr[v + 1]``, each ``(k, j)`` and ``(edge, |v j|, kx, ky)``: ``edge = |v k|``
    (``inf`` on a virtual triangle: no edge update), ``(kx, ky)`` the position of ``k`` with ``v`` at
    the origin and ``j`` at ``(|v j|, 0)``, ``ky = 0`` where no unfolded update is possible (``j`` is
    ``v`` or ``k``, ``|v j| = 0``, or a flat triangle). Updates that can change nothing are left out.
    Numba-compatible.
    """
    n = incident_ptr.shape[0] - 1
    capacity = 2 * incident_face.shape[0]
    out_vertices = np.empty((capacity, 2), dtype=np.int64)
    out_geometry = np.empty((capacity, 4), dtype=np.float64)
    ptr = np.zeros(n + 1, dtype=np.int64)
    size = 0
    for v in range(n):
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
                kx = 0.0
                ky = 0.0
                if j != v and j != k and vj > 0.0:
                    # unfold: v at (0, 0), j at (vj, 0), k above the axis
                    kx = (vk * vk - jk * jk + vj * vj) / (2.0 * vj)
                    ky2 = vk * vk - kx * kx
                    if ky2 > 0.0:
                        ky = np.sqrt(ky2)
                if virtual and ky == 0.0:
                    continue  # neither an edge update nor an unfolded one
                out_vertices[size, 0] = k
                out_vertices[size, 1] = j
                out_geometry[size, 0] = np.inf if virtual else vk
                out_geometry[size, 1] = vj
                out_geometry[size, 2] = kx
                out_geometry[size, 3] = ky
                size += 1
        ptr[v + 1] = size
    return ptr, out_vertices[:size], out_geometry[:size]


def propagate_from_every_vertex(
    update_ptr: np.ndarray,
    update_vertices: np.ndarray,
    update_geometry: np.ndarray,
    max_distance: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One fast-marching propagation from every vertex, stopped at ``max_distance``.

    The updates are :func:`update_table`'s. Returns the one-way distances as CSR rows, ``(ptr (n + 1,),
    target, distance)``: row ``s`` (``ptr[s]:ptr[s + 1]``) holds, targets ascending, every vertex the
    propagation from ``s`` reached at ``0 < distance <= max_distance`` (one direction per propagation).
    Only the vertices a propagation touched are reset after it, and its heap is a binary heap on two
    preallocated arrays ordered by ``(distance, vertex)``: it pops what a ``heapq`` of tuples would.
    Numba-compatible: the same function runs compiled or as plain Python.
    """
    n = update_ptr.shape[0] - 1
    distance = np.full(n, np.inf)
    settled = np.zeros(n, dtype=np.bool_)  # expanded at its current distance
    touched = np.empty(n, dtype=np.int64)
    reached = np.empty(n, dtype=np.int64)
    heap_key = np.empty(n, dtype=np.float64)  # the distances of the vertices in the heap
    heap_vertex = np.empty(n, dtype=np.int64)
    position = np.full(n, -1, dtype=np.int64)  # where a vertex is in the heap, -1: not in it
    capacity = 16 * n + 16
    ptr = np.zeros(n + 1, dtype=np.int64)
    out_target = np.empty(capacity, dtype=np.int64)
    out_distance = np.empty(capacity, dtype=np.float64)
    size = 0
    for source in range(n):
        distance[source] = 0.0
        touched[0] = source
        n_touched = 1
        heap_key[0] = 0.0
        heap_vertex[0] = source
        position[source] = 0
        heap_size = 1
        while heap_size > 0:
            value = heap_key[0]
            v = heap_vertex[0]
            position[v] = -1
            # pop the root: sift the last entry down from it
            heap_size -= 1
            if heap_size > 0:
                key = heap_key[heap_size]
                item = heap_vertex[heap_size]
                pos = 0
                while True:
                    child = 2 * pos + 1
                    if child >= heap_size:
                        break
                    right = child + 1
                    if right < heap_size and (heap_key[right] < heap_key[child] or (
                            heap_key[right] == heap_key[child] and heap_vertex[right] < heap_vertex[child])):
                        child = right
                    if heap_key[child] < key or (heap_key[child] == key and heap_vertex[child] < item):
                        heap_key[pos] = heap_key[child]
                        heap_vertex[pos] = heap_vertex[child]
                        position[heap_vertex[pos]] = pos
                        pos = child
                    else:
                        break
                heap_key[pos] = key
                heap_vertex[pos] = item
                position[item] = pos
            settled[v] = True
            for row in range(update_ptr[v], update_ptr[v + 1]):
                k = update_vertices[row, 0]
                j = update_vertices[row, 1]
                candidate = value + update_geometry[row, 0]  # the edge update (inf on a virtual triangle)
                ky = update_geometry[row, 3]
                # j must be settled (expanded at its current distance), as fast marching updates from
                # accepted vertices only: the unfolded update is not monotone, so a tentative,
                # too-long tj could give k too short
                if ky > 0.0 and settled[j]:
                    vj = update_geometry[row, 1]
                    kx = update_geometry[row, 2]
                    tj = distance[j]
                    # the source below the axis, T_v from v and T_j from j
                    sx = (value * value - tj * tj + vj * vj) / (2.0 * vj)
                    sy2 = value * value - sx * sx
                    if sy2 >= 0.0:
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
                    if candidate <= max_distance:  # into the heap, or up in it: sift up
                        pos = position[k]
                        if pos < 0:
                            pos = heap_size
                            heap_size += 1
                        while pos > 0:
                            parent = (pos - 1) // 2
                            if candidate < heap_key[parent] or (candidate == heap_key[parent] and k < heap_vertex[parent]):
                                heap_key[pos] = heap_key[parent]
                                heap_vertex[pos] = heap_vertex[parent]
                                position[heap_vertex[pos]] = pos
                                pos = parent
                            else:
                                break
                        heap_key[pos] = candidate
                        heap_vertex[pos] = k
                        position[k] = pos
        n_reached = 0
        for slot in range(n_touched):
            v = touched[slot]
            if v != source and distance[v] <= max_distance:
                reached[n_reached] = v
                n_reached += 1
        if size + n_reached > capacity:  # grow the outputs
            while size + n_reached > capacity:
                capacity *= 2
            grown_target = np.empty(capacity, dtype=np.int64)
            grown_target[:size] = out_target[:size]
            out_target = grown_target
            grown_distance = np.empty(capacity, dtype=np.float64)
            grown_distance[:size] = out_distance[:size]
            out_distance = grown_distance
        row_targets = np.sort(reached[:n_reached])
        for slot in range(n_reached):
            v = row_targets[slot]
            out_target[size] = v
            out_distance[size] = distance[v]
            size += 1
        ptr[source + 1] = size
        for slot in range(n_touched):
            v = touched[slot]
            distance[v] = np.inf
            settled[v] = False
    return ptr, out_target[:size], out_distance[:size]


def mutual_distances(ptr: np.ndarray, target: np.ndarray, distance: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The pairs both propagations reached, at the mean of the two directions, as a symmetric CSR matrix.

    ``(ptr, target, distance)`` are :func:`propagate_from_every_vertex`'s rows (targets ascending).
    Entry ``(i, j)`` is kept when row ``i`` holds ``j`` and row ``j`` holds ``i``, both at a positive
    distance, with value ``0.5 * (d_ij + d_ji)`` (the same number at ``(j, i)``). Returns ``(indptr,
    indices, data)`` in canonical form (columns ascending). Row ``i`` is found in row ``j`` by a
    cursor that only moves forward (rows are visited in order), so the whole pass is linear.
    Numba-compatible.
    """
    n = ptr.shape[0] - 1
    cursor = ptr[:-1].copy()
    out_ptr = np.zeros(n + 1, dtype=np.int64)
    out_indices = np.empty(target.shape[0], dtype=np.int64)
    out_data = np.empty(target.shape[0], dtype=np.float64)
    size = 0
    for i in range(n):
        for slot in range(ptr[i], ptr[i + 1]):
            j = target[slot]
            c = cursor[j]
            end = ptr[j + 1]
            while c < end and target[c] < i:
                c += 1
            cursor[j] = c
            if c < end and target[c] == i and distance[slot] > 0.0 and distance[c] > 0.0:
                out_indices[size] = j
                out_data[size] = 0.5 * (distance[slot] + distance[c])
                size += 1
        out_ptr[i + 1] = size
    return out_ptr, out_indices[:size], out_data[:size]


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

    return types.SimpleNamespace(split_obtuse_corners=split_obtuse_corners, update_table=update_table,
                                 propagate_from_every_vertex=propagate_from_every_vertex,
                                 mutual_distances=mutual_distances)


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
    table = kernels.update_table(all_faces, np.concatenate([idt_lengths, split_lengths]), idt_faces.shape[0],
                                 ptr, face, corner)
    one_way = kernels.propagate_from_every_vertex(*table, float(max_distance))
    indptr, indices, data = kernels.mutual_distances(*one_way)
    return sp.csr_matrix((data, indices, indptr), shape=(n, n))
