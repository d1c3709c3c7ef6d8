"""Pure numerical kernels shared by the nine transformation classes (plain functions of arrays).

Vertex maps follow :class:`~shrecbench.core.Correspondence`: ``to_null[y]`` is the null vertex a
transformed vertex comes from, ``from_null[x]`` the transformed vertex a null vertex went to, ``-1``
where there is none.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components, dijkstra

from shrecbench.core import compiled_module
from shrecbench.core.geometry.basic import adjacency_matrix, edge_face_counts, face_edges


@dataclass(frozen=True)
class Reindexed:
    """A mesh cut out of (or merged from) another one, with the vertex maps both ways."""

    vertices: np.ndarray
    faces: np.ndarray
    to_null: np.ndarray
    from_null: np.ndarray


# -- small geometric helpers ---------------------------------------------------------------------


def smoothstep(t: np.ndarray) -> np.ndarray:
    """``3t^2 - 2t^3`` on ``t`` clipped to [0, 1]: 0 at 0, 1 at 1, flat at both ends."""
    t = np.clip(t, 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


def rotation_matrices(axis: np.ndarray, angles: np.ndarray) -> np.ndarray:
    """Rotations ``(k, 3, 3)`` by ``angles`` (radians) about the unit vector ``axis`` (Rodrigues)."""
    axis = np.asarray(axis, dtype=np.float64)
    axis = axis / np.linalg.norm(axis)
    k = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    angles = np.atleast_1d(np.asarray(angles, dtype=np.float64))
    return (
        np.eye(3)[None]
        + np.sin(angles)[:, None, None] * k[None]
        + (1.0 - np.cos(angles))[:, None, None] * (k @ k)[None]
    )


def orientation_sign(vertices: np.ndarray, faces: np.ndarray) -> float:
    """``+1`` if the faces' normals point out of the enclosed volume (signed volume >= 0), else ``-1``."""
    centred = vertices - vertices.mean(axis=0)
    v0, v1, v2 = centred[faces[:, 0]], centred[faces[:, 1]], centred[faces[:, 2]]
    volume = np.einsum("ij,ij->", v0, np.cross(v1, v2))
    return 1.0 if volume >= 0 else -1.0


def unit_face_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Unit normals ``(m, 3)`` of the faces (zero for degenerate faces)."""
    v0, v1, v2 = vertices[faces[:, 0]], vertices[faces[:, 1]], vertices[faces[:, 2]]
    normal = np.cross(v1 - v0, v2 - v0)
    length = np.linalg.norm(normal, axis=1, keepdims=True)
    return np.divide(normal, length, out=np.zeros_like(normal), where=length > 0)


def relative_edge_change(before: np.ndarray, after: np.ndarray, edges: np.ndarray) -> np.ndarray:
    """``|l_after / l_before - 1|`` for every edge of non-zero length."""
    l0 = np.linalg.norm(before[edges[:, 0]] - before[edges[:, 1]], axis=1)
    l1 = np.linalg.norm(after[edges[:, 0]] - after[edges[:, 1]], axis=1)
    keep = l0 > 0
    return np.abs(l1[keep] / l0[keep] - 1.0)


def area_weighted_choice(rng: np.random.Generator, weights: np.ndarray, size: int) -> np.ndarray:
    """``size`` distinct indices drawn with probability proportional to ``weights`` (sorted)."""
    p = np.asarray(weights, dtype=np.float64)
    p = p / p.sum()
    size = min(size, int(np.count_nonzero(p)))
    return np.sort(rng.choice(p.size, size=size, replace=False, p=p))


# -- graphs on the mesh --------------------------------------------------------------------------


def graph_distance(
    weighted_adjacency: sp.spmatrix, sources: np.ndarray | int, limit: float = np.inf
) -> tuple[np.ndarray, np.ndarray]:
    """Shortest edge-path length from every vertex to the nearest of ``sources``, and which source.

    One multi-source Dijkstra; vertices beyond ``limit`` get ``inf`` and source ``-1``. Edge paths
    run on the surface, so this is an upper bound of the geodesic distance (a few percent above it
    on a regular mesh).
    """
    src = np.atleast_1d(np.asarray(sources, dtype=np.int64))
    dist, _, nearest = dijkstra(
        weighted_adjacency, directed=False, indices=src, limit=limit, min_only=True, return_predecessors=True
    )
    return dist, np.asarray(nearest, dtype=np.int64)


def grow(adjacency: sp.spmatrix, mask: np.ndarray, rings: int) -> np.ndarray:
    """``mask`` grown by ``rings`` edge hops."""
    step = sp.csr_matrix(adjacency, dtype=bool)
    grown = np.asarray(mask, dtype=bool).copy()
    for _ in range(rings):
        grown |= step @ grown
    return grown


def face_components(n_vertices: int, faces: np.ndarray) -> np.ndarray:
    """Connected-component label of every vertex (through faces); unreferenced vertices get ``-1``."""
    rows = np.concatenate([faces[:, 0], faces[:, 1]])
    cols = np.concatenate([faces[:, 1], faces[:, 2]])
    graph = sp.coo_matrix((np.ones(rows.size, dtype=np.int8), (rows, cols)), shape=(n_vertices, n_vertices))
    labels = connected_components(graph, directed=False)[1]
    referenced = np.zeros(n_vertices, dtype=bool)
    referenced[faces.ravel()] = True
    return np.where(referenced, labels, -1)


def boundary_edges(faces: np.ndarray) -> np.ndarray:
    """Undirected edges ``(k, 2)`` used by exactly one face."""
    edges, counts = edge_face_counts(faces)
    return edges[counts == 1]


def boundary_loops(n_vertices: int, faces: np.ndarray) -> int:
    """How many connected chains the boundary edges of ``faces`` form (0 for a closed surface)."""
    edges = boundary_edges(faces)
    if edges.shape[0] == 0:
        return 0
    graph = sp.coo_matrix((np.ones(edges.shape[0]), (edges[:, 0], edges[:, 1])), shape=(n_vertices, n_vertices))
    labels = connected_components(graph, directed=False)[1]
    return int(np.unique(labels[np.unique(edges)]).size)


# -- cutting and merging, with the correspondence ------------------------------------------------


def remove_vertices(vertices: np.ndarray, faces: np.ndarray, remove: np.ndarray, clean: bool = True) -> Reindexed:
    """Delete the vertices in the boolean mask ``remove`` with every face touching them.

    Vertices left without a face are dropped too. With ``clean``, the cut is made manifold:
    vertices where the new boundary touches itself (more than two boundary edges) are removed as
    well, repeatedly, and only the largest connected component (by vertex count) is kept, so a
    hole never leaves a pinch point or a floating island behind.
    """
    n = vertices.shape[0]
    gone = np.asarray(remove, dtype=bool).copy()
    while True:
        kept_faces = faces[~gone[faces].any(axis=1)]
        if not clean:
            break
        edges = boundary_edges(kept_faces)
        count = np.bincount(edges.ravel(), minlength=n) if edges.size else np.zeros(n, dtype=np.int64)
        pinched = (count > 2) & ~gone
        if not pinched.any():
            break
        gone |= pinched
    if clean and kept_faces.shape[0]:
        labels = face_components(n, kept_faces)
        valid = labels >= 0
        if np.unique(labels[valid]).size > 1:
            largest = np.bincount(labels[valid]).argmax()
            gone |= labels != largest
            kept_faces = faces[~gone[faces].any(axis=1)]
    referenced = np.zeros(n, dtype=bool)
    referenced[kept_faces.ravel()] = True
    from_null = np.full(n, -1, dtype=np.int64)
    from_null[referenced] = np.arange(int(referenced.sum()))
    to_null = np.flatnonzero(referenced).astype(np.int64)
    return Reindexed(vertices[referenced], from_null[kept_faces], to_null, from_null)


def match_face_corners(vertices: np.ndarray, face_a: np.ndarray, face_b: np.ndarray) -> np.ndarray:
    """Pair the corners of facing triangles for welding: rows ``(a_i, b_i)``, ``(k, 3, 2)``.

    ``face_b``'s corners are taken in reversed order (the two triangles face each other, so for the
    weld to keep the surface orientable each shared edge must be traversed both ways) and
    rotated to the cyclic shift with the smallest total squared distance to ``face_a``.
    """
    reversed_b = face_b[:, [0, 2, 1]]
    shifts = np.stack([np.roll(reversed_b, -s, axis=1) for s in range(3)], axis=1)  # (k, 3, 3)
    cost = ((vertices[shifts] - vertices[face_a][:, None]) ** 2).sum(axis=(2, 3))
    best = shifts[np.arange(face_a.shape[0]), cost.argmin(axis=1)]
    return np.stack([face_a, best], axis=2)


def weld_triangle_pairs(vertices: np.ndarray, faces: np.ndarray, welds: np.ndarray, face_pairs: np.ndarray) -> Reindexed:
    """Weld facing triangles: merge each corner pair ``welds[k, i] = (a, b)`` into one vertex at the midpoint.

    ``face_pairs[k]`` are the two welded faces, which become one triangle traversed both ways and
    are deleted. The result is a manifold with one handle more per weld (each shared edge keeps
    exactly two faces), provided the welded triangles share no vertex and are not adjacent to
    each other. ``to_null`` of a merged vertex is its ``a``; ``from_null`` of both ``a`` and ``b``
    is the merged vertex.
    """
    n = vertices.shape[0]
    pairs = welds.reshape(-1, 2)
    a, b = pairs[:, 0], pairs[:, 1]
    target = np.arange(n)
    target[b] = a
    new_vertices = np.array(vertices, dtype=np.float64, copy=True)
    new_vertices[a] = 0.5 * (vertices[a] + vertices[b])
    keep_face = np.ones(faces.shape[0], dtype=bool)
    keep_face[face_pairs.ravel()] = False
    merged_faces = target[faces[keep_face]]
    keep_vertex = np.ones(n, dtype=bool)
    keep_vertex[b] = False
    old_to_new = np.full(n, -1, dtype=np.int64)
    old_to_new[keep_vertex] = np.arange(int(keep_vertex.sum()))
    from_null = old_to_new[target]
    return Reindexed(new_vertices[keep_vertex], old_to_new[merged_faces], np.flatnonzero(keep_vertex), from_null)


# -- nearest points ------------------------------------------------------------------------------


def _scene(vertices: np.ndarray, faces: np.ndarray):  # type: ignore[no-untyped-def]
    """An open3d ray-casting scene of the mesh (float32, centred on the vertex mean for precision)."""
    import open3d as o3d

    origin = vertices.mean(axis=0)
    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(
        o3d.core.Tensor(np.ascontiguousarray(vertices - origin, dtype=np.float32)),
        o3d.core.Tensor(np.ascontiguousarray(faces, dtype=np.uint32)),
    )
    return scene, origin


def closest_surface_vertices(vertices: np.ndarray, faces: np.ndarray, points: np.ndarray) -> np.ndarray:
    """For each point, the corner nearest to it of the triangle of ``(vertices, faces)`` closest to it.

    The closest triangle is found exactly on the surface (open3d's ray-casting scene, float32),
    so a point is never matched across a thin gap to a vertex of another part of the surface.
    """
    import open3d as o3d

    scene, origin = _scene(vertices, faces)
    query = o3d.core.Tensor(np.ascontiguousarray(points - origin, dtype=np.float32))
    triangle = scene.compute_closest_points(query)["primitive_ids"].numpy().astype(np.int64)
    corners = faces[triangle]
    distance = np.linalg.norm(vertices[corners] - points[:, None, :], axis=2)
    return corners[np.arange(points.shape[0]), distance.argmin(axis=1)]


def cast_rays(vertices: np.ndarray, faces: np.ndarray, origins: np.ndarray, directions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Distance to the first hit of each ray and the face hit (``inf`` and ``-1`` for a miss)."""
    import open3d as o3d

    scene, origin = _scene(vertices, faces)
    rays = np.hstack([origins - origin, directions]).astype(np.float32)
    answer = scene.cast_rays(o3d.core.Tensor(rays))
    t_hit = answer["t_hit"].numpy().astype(np.float64)
    hit = answer["primitive_ids"].numpy().astype(np.int64)
    miss = ~np.isfinite(t_hit)
    hit[miss] = -1
    return t_hit, np.where(hit == o3d.t.geometry.RaycastingScene.INVALID_ID, -1, hit)


# -- welds (topology) ---------------------------------------------------------------------------

DIJKSTRA_CHUNK = 128
"""Sources per truncated Dijkstra call when certifying surface distances (bounds the memory)."""


def weld_candidates(vertices: np.ndarray, faces: np.ndarray, max_gap: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Facing triangle pairs across a gap: ``(face, facing face, gap)`` for every face whose outward
    normal ray from its centroid first hits, within ``max_gap``, a face turned towards it."""
    sign = orientation_sign(vertices, faces)
    normals = sign * unit_face_normals(vertices, faces)
    centroids = vertices[faces].mean(axis=1)
    offset = 1e-6 * float(np.ptp(vertices, axis=0).max())
    t_hit, hit = cast_rays(vertices, faces, centroids + offset * normals, normals)
    ok = (hit >= 0) & (t_hit < max_gap)
    source = np.flatnonzero(ok)
    target = hit[ok]
    facing = np.einsum("ij,ij->i", normals[source], normals[target]) < 0
    keep = facing & (target != source)
    return source[keep], target[keep], t_hit[source[keep]] + offset


def surface_distance_lower_bound(landmarks: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``max_l |D[l, a] - D[l, b]|`` for each pair (``inf`` if a landmark reaches one but not the other)."""
    da, db = landmarks[:, a], landmarks[:, b]
    with np.errstate(invalid="ignore"):
        gap = np.abs(da - db)
    gap[np.isnan(gap)] = 0.0  # both unreachable from this landmark: no information
    return gap.max(axis=0)


def farther_than(weighted: sp.spmatrix, a: np.ndarray, b: np.ndarray, threshold: np.ndarray,
                 lower_bound: np.ndarray | None = None, vertices: np.ndarray | None = None,
                 backend: str = "auto") -> np.ndarray:
    """Whether the edge-path distance from ``a[i]`` to ``b[i]`` exceeds ``threshold[i]``, exactly.

    Pairs whose ``lower_bound`` already exceeds the threshold are certified without a search; the
    rest by a search from ``a`` truncated at the threshold. Given the ``vertices`` whose Euclidean
    edge lengths ``weighted`` holds and numba, one A* search per pair that stops at ``b`` and touches
    only what it visits (:func:`.compiled.farther_than`); else (or ``backend="scipy"``) SciPy's
    Dijkstra in chunks sorted by threshold. Both compute the distance as the same sums
    ``d[u] + w`` of edge lengths (``benchmarks/bench_weld_pool.py`` compares their verdicts).
    """
    far = np.zeros(a.size, dtype=bool) if lower_bound is None else lower_bound > threshold
    todo = np.flatnonzero(~far)
    compiled = compiled_module(f"{__package__}.compiled", backend) if vertices is not None else None
    if compiled is not None:
        graph = sp.csr_matrix(weighted)
        far[todo] = compiled.farther_than(graph.indptr.astype(np.int64), graph.indices.astype(np.int64),
                                          graph.data.astype(np.float64), np.ascontiguousarray(vertices, np.float64),
                                          np.asarray(a, np.int64)[todo],
                                          np.asarray(b, np.int64)[todo], np.asarray(threshold, np.float64)[todo])
        return far
    todo = todo[np.argsort(threshold[todo], kind="stable")]
    for start in range(0, todo.size, DIJKSTRA_CHUNK):
        rows = todo[start:start + DIJKSTRA_CHUNK]
        distance = dijkstra(weighted, directed=False, indices=a[rows], limit=float(threshold[rows].max()))
        far[rows] = distance[np.arange(rows.size), b[rows]] > threshold[rows]
    return far


def _longest_edge(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    corners = vertices[faces]
    return np.linalg.norm(corners - np.roll(corners, 1, axis=1), axis=2).max(axis=1)


@dataclass(frozen=True)
class WeldPool:
    """Every weld a shape offers, closest first: corner pairs ``(k, 3, 2)``, face pairs ``(k, 2)``,
    and gaps ``(k,)`` in units of sqrt(surface area) (so the order does not depend on the mesh's unit)."""

    corners: np.ndarray
    face_pairs: np.ndarray
    gaps: np.ndarray


def weld_pool(vertices: np.ndarray, faces: np.ndarray, edges: np.ndarray, landmarks: np.ndarray, unit: float,
              max_gap: float, min_ratio: float, min_distance: float, backend: str = "auto") -> WeldPool:
    """All facing triangle pairs of the whole shape that qualify for a weld (see :class:`Topology`).

    The faces are at most ``max_gap * unit`` apart along the normal ray from the centroid, their
    corners at most that plus the longest edge of the two triangles, and each of the three corner
    pairs more than ``min_ratio`` times the largest corner gap and more than ``min_distance * unit``
    apart along the surface (edge-path distance on ``vertices``; the ``landmarks`` lower bound
    certifies most pairs, a truncated search the rest; ``backend`` as for :func:`farther_than`).
    """
    source, target, _ = weld_candidates(vertices, faces, max_gap * unit)
    pair = np.sort(np.stack([source, target], axis=1), axis=1)
    _, first = np.unique(pair, axis=0, return_index=True)  # a -> b and b -> a are one candidate
    first = np.sort(first)
    source, target = source[first], target[first]
    corners = match_face_corners(vertices, faces[source], faces[target])  # (k, 3, 2)
    gaps = np.linalg.norm(vertices[corners[:, :, 0]] - vertices[corners[:, :, 1]], axis=2).max(axis=1)
    size = np.maximum(_longest_edge(vertices, faces[source]), _longest_edge(vertices, faces[target]))
    good = gaps <= max_gap * unit + size
    source, target, corners, gaps = source[good], target[good], corners[good], gaps[good]
    weighted = adjacency_matrix(vertices.shape[0], edges, np.linalg.norm(vertices[edges[:, 0]] - vertices[edges[:, 1]], axis=1))
    a, b = corners[:, :, 0].T.ravel(), corners[:, :, 1].T.ravel()  # corner i of every weld, i = 0, 1, 2
    threshold = np.tile(np.maximum(min_ratio * gaps, min_distance * unit), 3)
    bound = surface_distance_lower_bound(landmarks, a, b) if landmarks.shape[0] and a.size else None
    far = farther_than(weighted, a, b, threshold, bound, vertices, backend)
    far = far.reshape(3, -1).all(axis=0)
    relative = np.round(gaps[far] / unit, 9)  # rounded, so that a rescaled mesh keeps exact ties tied
    order = np.argsort(relative, kind="stable")
    return WeldPool(corners[far][order], np.stack([source, target], axis=1)[far][order], relative[order])


# -- holes ---------------------------------------------------------------------------------------


def separated_centres(
    rng: np.random.Generator, points: np.ndarray, weights: np.ndarray, count: int, separation: np.ndarray | float,
    tries: int = 20,
) -> np.ndarray:
    """Up to ``count`` vertex indices drawn with probability ``weights``, pairwise farther apart than
    ``separation`` (Euclidean; a scalar or one value per vertex, the larger of a pair's values counts).

    Candidates are drawn ``tries * count`` at once and accepted in order (a dart-throwing Poisson
    disk sample); fewer than ``count`` come back when the shape has no room for more.
    """
    n = points.shape[0]
    separation = np.broadcast_to(np.asarray(separation, dtype=np.float64), (n,))
    p = np.asarray(weights, dtype=np.float64)
    candidates = rng.choice(n, size=max(1, tries * count), replace=True, p=p / p.sum())
    chosen: list[int] = []
    for candidate in candidates:
        if len(chosen) == count:
            break
        if chosen:
            picked = np.asarray(chosen)
            gap = np.linalg.norm(points[picked] - points[candidate], axis=1)
            if np.any(gap <= np.maximum(separation[picked], separation[candidate])):
                continue
        chosen.append(int(candidate))
    return np.asarray(chosen, dtype=np.int64)


def disk_mask(weighted_adjacency: sp.spmatrix, centres: np.ndarray, radii: np.ndarray) -> np.ndarray:
    """Vertices within ``radii[i]`` (edge-path length) of their nearest centre ``centres[i]``; centres included."""
    centres = np.atleast_1d(np.asarray(centres, dtype=np.int64))
    radii = np.broadcast_to(np.asarray(radii, dtype=np.float64), centres.shape)
    distance, nearest = graph_distance(weighted_adjacency, centres, limit=float(radii.max()))
    radius_by_centre = np.zeros(weighted_adjacency.shape[0])
    radius_by_centre[centres] = radii
    reached = nearest >= 0
    radius_of = np.where(reached, radius_by_centre[np.where(reached, nearest, 0)], 0.0)
    mask = reached & (distance < radius_of)
    mask[centres] = True
    return mask


def local_edge_length(n_vertices: int, edges: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """Mean length of the edges at each vertex (0 for isolated vertices)."""
    total = np.bincount(edges.ravel(), weights=np.repeat(lengths, 2), minlength=n_vertices)
    count = np.bincount(edges.ravel(), minlength=n_vertices)
    return np.divide(total, count, out=np.zeros(n_vertices), where=count > 0)


# -- sub-level sets of a function on the vertices ------------------------------------------------


@dataclass(frozen=True)
class SublevelBoundary:
    """The boundary of the faces whose vertices all have ``value < threshold``."""

    loops: int
    length: float
    centroid: np.ndarray
    """Length-weighted centroid of the boundary edges (the centre of a limb's cross-section)."""


class SublevelSets:
    """Boundaries of the sub-level sets ``{faces: max vertex value < t}`` of a vertex function, for many ``t``.

    Each undirected edge lies on the boundary for ``t`` in ``(lo, hi]``, ``lo``/``hi`` the smallest
    and largest face value around it (``hi = inf`` on a boundary edge of the mesh), so each query
    only looks at the few edges selected by a vectorized comparison.
    """

    def __init__(self, vertices: np.ndarray, faces: np.ndarray, values: np.ndarray):
        self.vertices = vertices
        face_value = np.asarray(values, dtype=np.float64)[faces].max(axis=1)
        half = face_edges(faces)
        value = np.tile(face_value, 3)
        n = vertices.shape[0]
        keys = half[:, 0] * n + half[:, 1]
        order = np.lexsort((value, keys))
        keys, value, half = keys[order], value[order], half[order]
        start = np.flatnonzero(np.r_[True, keys[1:] != keys[:-1]])
        stop = np.r_[start[1:], keys.size]
        self.edges = half[start]
        self.lo = value[start]
        self.hi = np.where(stop - start >= 2, value[stop - 1], np.inf)
        self.lengths = np.linalg.norm(vertices[self.edges[:, 0]] - vertices[self.edges[:, 1]], axis=1)

    def boundary(self, threshold: float) -> SublevelBoundary:
        on = (self.lo < threshold) & (threshold <= self.hi)
        edges, lengths = self.edges[on], self.lengths[on]
        if edges.shape[0] == 0:
            return SublevelBoundary(0, 0.0, np.zeros(3))
        nodes, local = np.unique(edges, return_inverse=True)
        local = local.reshape(-1, 2)
        graph = sp.coo_matrix((np.ones(local.shape[0]), (local[:, 0], local[:, 1])), shape=(nodes.size, nodes.size))
        loops = int(connected_components(graph, directed=False)[0])
        mid = 0.5 * (self.vertices[edges[:, 0]] + self.vertices[edges[:, 1]])
        centroid = (mid * lengths[:, None]).sum(axis=0) / lengths.sum()
        return SublevelBoundary(loops, float(lengths.sum()), centroid)


@dataclass(frozen=True)
class Protrusion:
    """A limb-like part: its tip vertex and the edge-path distances from the tip at which it can bend."""

    tip: int
    joints: tuple[float, ...]


def farthest_tips(weighted_adjacency: sp.spmatrix, vertices: np.ndarray, count: int) -> tuple[list[int], list[np.ndarray]]:
    """``count`` farthest-point samples by edge-path distance (the first is the vertex farthest
    from the centroid), with the distance field of each."""
    first = int(np.argmax(np.linalg.norm(vertices - vertices.mean(axis=0), axis=1)))
    tips, fields = [first], [graph_distance(weighted_adjacency, first)[0]]
    nearest = fields[0].copy()
    for _ in range(count - 1):
        nxt = int(np.argmax(np.where(np.isfinite(nearest), nearest, -1.0)))
        if nearest[nxt] <= 0:
            break
        tips.append(nxt)
        fields.append(graph_distance(weighted_adjacency, nxt)[0])
        np.minimum(nearest, fields[-1], out=nearest)
    return tips, fields


def find_protrusions(
    vertices: np.ndarray, faces: np.ndarray, weighted_adjacency: sp.spmatrix, areas: np.ndarray, unit: float,
    candidates: int = 10, band: float = 0.3, joints: int = 16, shortest: float = 0.08, longest: float = 0.6,
    max_perimeter: float = 2.0, max_area: float = 0.25,
) -> tuple[list[Protrusion], list[np.ndarray]]:
    """Tips of limbs and the distances at which they can bend (joints), with each tip's distance field.

    Tips are ``candidates`` farthest-point samples. A distance ``L`` from a tip, tried on a
    geometric grid from ``shortest`` to ``longest`` times ``unit``, is a joint if at
    ``L * (1 - band)``, ``L`` and ``L * (1 + band)`` the region nearer to the tip has a single
    boundary loop shorter than ``max_perimeter * L`` (a tube's cross-section; a disk on a flat or
    saddle-shaped part has a perimeter near ``6 L``) and the region within ``L * (1 + band)``
    holds less than ``max_area`` of the area. A tip with at least one joint is a protrusion.
    """
    tips, fields = farthest_tips(weighted_adjacency, vertices, candidates)
    grid = unit * np.geomspace(shortest, longest, joints)
    limit = max_area * areas.sum()
    found, found_fields = [], []
    for tip, distance in zip(tips, fields):
        levels = SublevelSets(vertices, faces, distance)
        order = np.argsort(distance)
        sorted_distance, cumulative = distance[order], np.cumsum(areas[order])
        valid = []
        for joint in grid.tolist():
            reach = int(np.searchsorted(sorted_distance, joint * (1 + band)))
            if reach and cumulative[reach - 1] >= limit:
                break
            boundaries = [levels.boundary(joint * k) for k in (1 - band, 1.0, 1 + band)]
            if all(b.loops == 1 and b.length < max_perimeter * joint for b in boundaries):
                valid.append(float(joint))
        if valid:
            found.append(Protrusion(int(tip), tuple(valid)))
            found_fields.append(distance)
    return found, found_fields


def decimate(vertices: np.ndarray, faces: np.ndarray, face_targets: Sequence[int], optimal_placement: bool
             ) -> list[tuple[np.ndarray, np.ndarray]]:
    """Quadric edge collapse (Garland & Heckbert, pymeshlab) to each face count in turn.

    Each target continues from the previous result, so the five strengths cost about one
    decimation. Normals are kept from flipping and the topology (genus, boundaries) is kept.
    """
    import pymeshlab

    meshset = pymeshlab.MeshSet()
    meshset.add_mesh(pymeshlab.Mesh(vertex_matrix=vertices, face_matrix=faces.astype(np.int32)))
    results = []
    for target in face_targets:
        meshset.meshing_decimation_quadric_edge_collapse(
            targetfacenum=int(target), qualitythr=0.3, preserveboundary=True, preservenormal=True,
            preservetopology=True, optimalplacement=bool(optimal_placement), planarquadric=False, autoclean=True,
        )
        meshset.meshing_remove_unreferenced_vertices()
        current = meshset.current_mesh()
        results.append((current.vertex_matrix().astype(np.float64), current.face_matrix().astype(np.int64)))
    return results
