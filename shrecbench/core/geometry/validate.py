"""Mesh checks: fatal problems raise :class:`MeshError`; survivable ones are reported.

Fatal (a :class:`MeshError` naming the source): no vertices, no faces, arrays of the wrong
shape, non-triangle faces, NaN or infinite coordinates, face indices out of range, zero total area.

Reported, not fatal (:func:`inspect_mesh` returns a :class:`MeshReport`; readers log it as a
warning): degenerate faces (repeated index or zero area), duplicate vertex positions,
unreferenced vertices, several connected components, edges shared by more than two faces,
non-manifold vertices (two fans of faces meeting at one vertex), inconsistently oriented
neighbouring faces (an edge both traverse the same way). Boundaries (edges of one face, counted in
loops) are counted but not a problem: some transformation classes make them on purpose.
Geometry code copes with all of them: zero-area faces contribute nothing to Laplacians and
areas, unreferenced vertices get zero mass (eigen-solvers regularize them, see
:mod:`shrecbench.core.geometry.spectrum`), and exact geodesics refuse non-manifold edges
with a clear error instead of letting the C++ library abort the process.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from shrecbench.core.errors import MeshError
from shrecbench.core.geometry.basic import edge_face_counts

log = logging.getLogger(__name__)


def check_arrays(vertices: object, faces: object, source: str | None) -> tuple[np.ndarray, np.ndarray]:
    """Convert to float64 ``(n, 3)`` / int64 ``(m, 3)`` and raise :class:`MeshError` on fatal problems."""
    try:
        v = np.asarray(vertices, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise MeshError(source, f"vertex coordinates are not numbers ({exc})") from None
    if v.ndim != 2 or v.shape[1] != 3:
        raise MeshError(source, f"vertices must have shape (n, 3), got {v.shape}")
    if v.shape[0] == 0:
        raise MeshError(source, "empty mesh: no vertices")
    bad = ~np.isfinite(v).all(axis=1)
    if bad.any():
        first = int(np.flatnonzero(bad)[0])
        raise MeshError(
            source, f"{int(bad.sum())} vertices have NaN or infinite coordinates (first: vertex {first})"
        )
    f = np.asarray(faces)
    if f.size == 0:
        raise MeshError(source, "mesh has no faces (a point cloud is not a surface)")
    if f.ndim != 2:
        raise MeshError(source, f"faces must have shape (m, 3), got {f.shape}")
    if f.shape[1] != 3:
        raise MeshError(source, f"faces must be triangles, got faces with {f.shape[1]} vertices")
    if not np.issubdtype(f.dtype, np.integer):
        if not np.all(np.mod(f, 1) == 0):
            raise MeshError(source, "face indices are not integers")
    f = f.astype(np.int64)
    out = (f < 0) | (f >= v.shape[0])
    if out.any():
        row = int(np.flatnonzero(out.any(axis=1))[0])
        raise MeshError(
            source,
            f"face index out of range: face {row} is {f[row].tolist()} but there are "
            f"{v.shape[0]} vertices (valid indices 0..{v.shape[0] - 1})",
        )
    doubled = np.linalg.norm(np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]]), axis=1)
    size = float(np.ptp(v, axis=0).max())
    if not (doubled > 1e-14 * size * size).any():
        raise MeshError(source, f"zero area: all {f.shape[0]} faces are degenerate (a surface needs area)")
    return v, f


def nonmanifold_edges(faces: np.ndarray) -> np.ndarray:
    """Undirected edges ``(k, 2)`` shared by more than two faces."""
    edges, counts = edge_face_counts(faces)
    return edges[counts > 2]


@dataclass
class MeshReport:
    """What :func:`inspect_mesh` found; ``ok`` is true when nothing was found."""

    source: str | None
    degenerate_faces: int = 0
    duplicate_vertices: int = 0
    unreferenced_vertices: int = 0
    components: int = 1
    nonmanifold_edges: int = 0
    nonmanifold_vertices: int = 0
    boundary_edges: int = 0
    boundary_loops: int = 0
    flipped_edges: int = 0
    notes: list[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return not self.notes

    def __str__(self) -> str:
        where = f"{self.source}: " if self.source else ""
        return where + ("; ".join(self.notes) if self.notes else "no problems found")


def inspect_mesh(vertices: np.ndarray, faces: np.ndarray, source: str | None = None) -> MeshReport:
    """Find the survivable problems of a mesh (arrays already passed :func:`check_arrays`)."""
    report = MeshReport(source)
    n = vertices.shape[0]
    repeated = (faces[:, 0] == faces[:, 1]) | (faces[:, 1] == faces[:, 2]) | (faces[:, 2] == faces[:, 0])
    e1 = vertices[faces[:, 1]] - vertices[faces[:, 0]]
    e2 = vertices[faces[:, 2]] - vertices[faces[:, 0]]
    area2 = np.linalg.norm(np.cross(e1, e2), axis=1)
    scale = max(float(np.ptp(vertices, axis=0).max()), np.finfo(float).tiny)
    report.degenerate_faces = int((repeated | (area2 <= 1e-14 * scale * scale)).sum())
    rows_as_bytes = np.ascontiguousarray(vertices).view(np.dtype((np.void, 3 * vertices.itemsize)))
    report.duplicate_vertices = n - int(np.unique(rows_as_bytes).shape[0])
    referenced = np.zeros(n, dtype=bool)
    referenced[faces.ravel()] = True
    report.unreferenced_vertices = int((~referenced).sum())
    rows = np.concatenate([faces[:, 0], faces[:, 1], faces[:, 2]])
    cols = np.concatenate([faces[:, 1], faces[:, 2], faces[:, 0]])
    graph = sp.coo_matrix((np.ones(rows.size), (rows, cols)), shape=(n, n))
    labels = connected_components(graph, directed=False)[1]
    report.components = int(np.unique(labels[referenced]).size)
    report.nonmanifold_edges = int(nonmanifold_edges(faces).shape[0])
    _topology(faces[~repeated], n, report)
    if report.degenerate_faces:
        report.notes.append(f"{report.degenerate_faces} degenerate faces (zero area)")
    if report.duplicate_vertices:
        report.notes.append(f"{report.duplicate_vertices} duplicate vertex positions")
    if report.unreferenced_vertices:
        report.notes.append(f"{report.unreferenced_vertices} vertices used by no face")
    if report.components > 1:
        report.notes.append(f"{report.components} connected components")
    if report.nonmanifold_edges:
        report.notes.append(f"{report.nonmanifold_edges} edges shared by more than two faces")
    if report.nonmanifold_vertices:
        report.notes.append(f"{report.nonmanifold_vertices} non-manifold vertices (several fans of faces meet there)")
    if report.flipped_edges:
        report.notes.append(f"inconsistent orientation: {report.flipped_edges} edges whose two faces traverse them "
                            "the same way (flipped faces)")
    return report


def _topology(faces: np.ndarray, n: int, report: MeshReport) -> None:
    """Boundary edges and loops, flipped neighbours and non-manifold vertices (vectorized)."""
    m = faces.shape[0]
    if m == 0:
        return
    tails = faces.ravel()  # corner c = 3 f + i: edge from faces[f, i] to faces[f, i+1]
    heads = faces[:, [1, 2, 0]].ravel()
    low, high = np.minimum(tails, heads), np.maximum(tails, heads)
    keys = low * n + high
    order = np.argsort(keys, kind="stable")
    unique, start, counts = np.unique(keys[order], return_index=True, return_counts=True)
    boundary = counts == 1
    report.boundary_edges = int(boundary.sum())
    if report.boundary_edges:
        b = unique[boundary]
        graph = sp.coo_matrix((np.ones(b.size), (b // n, b % n)), shape=(n, n))
        labels = connected_components(graph, directed=False)[1]
        report.boundary_loops = int(np.unique(labels[np.concatenate([b // n, b % n])]).size)
    pair = counts == 2
    first, second = order[start[pair]], order[start[pair] + 1]
    report.flipped_edges = int((tails[first] == tails[second]).sum())
    # corners (f, vertex) joined across each manifold edge; a vertex with several groups is non-manifold
    corner_of_tail = np.arange(3 * m)
    corner_of_head = 3 * (corner_of_tail // 3) + (corner_of_tail % 3 + 1) % 3
    low_corner = np.where(tails == low, corner_of_tail, corner_of_head)
    high_corner = np.where(tails == low, corner_of_head, corner_of_tail)
    rows = np.concatenate([low_corner[first], high_corner[first]])
    cols = np.concatenate([low_corner[second], high_corner[second]])
    graph = sp.coo_matrix((np.ones(rows.size), (rows, cols)), shape=(3 * m, 3 * m))
    labels = connected_components(graph, directed=False)[1]
    vertex_groups = np.unique(np.column_stack([tails, labels]), axis=0)
    fans = np.bincount(vertex_groups[:, 0], minlength=n)
    report.nonmanifold_vertices = int((fans > 1).sum())


def remove_unreferenced(vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Drop vertices no face uses; returns new vertices, new faces and old-to-new map (-1 if dropped)."""
    referenced = np.zeros(vertices.shape[0], dtype=bool)
    referenced[faces.ravel()] = True
    old_to_new = np.full(vertices.shape[0], -1, dtype=np.int64)
    old_to_new[referenced] = np.arange(int(referenced.sum()))
    return vertices[referenced], old_to_new[faces], old_to_new
