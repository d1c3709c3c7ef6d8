"""Per-face and per-vertex quantities of a triangle mesh."""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp


def face_normals_unnormalized(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Cross products of the face edges: direction of the normal, length twice the area."""
    v0, v1, v2 = vertices[faces[:, 0]], vertices[faces[:, 1]], vertices[faces[:, 2]]
    return np.cross(v1 - v0, v2 - v0)


def face_areas(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Area of each face, ``(m,)``."""
    return 0.5 * np.linalg.norm(face_normals_unnormalized(vertices, faces), axis=1)


def vertex_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Area-weighted unit vertex normals ``(n, 3)``; zero for vertices without faces."""
    weighted = face_normals_unnormalized(vertices, faces)
    normals = np.zeros_like(vertices)
    for corner in range(3):
        np.add.at(normals, faces[:, corner], weighted)
    length = np.linalg.norm(normals, axis=1, keepdims=True)
    return np.divide(normals, length, out=np.zeros_like(normals), where=length > 0)


def face_edges(faces: np.ndarray) -> np.ndarray:
    """The three sides of every face as undirected edges ``(3m, 2)``, each row ``(i, j)`` with ``i <= j``:
    the sides 01 of all faces, then the sides 12, then the sides 20 (side ``k`` of face ``f`` is row ``k m + f``)."""
    tails = np.concatenate([faces[:, 0], faces[:, 1], faces[:, 2]])
    heads = np.concatenate([faces[:, 1], faces[:, 2], faces[:, 0]])
    return np.column_stack([np.minimum(tails, heads), np.maximum(tails, heads)])


def edge_face_counts(faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The distinct undirected edges ``(e, 2)`` of the faces (rows ``i <= j``, sorted) and how many face
    sides each one is: 1 on a boundary, 2 inside a manifold surface, more on a non-manifold edge."""
    edges = face_edges(np.asarray(faces, dtype=np.int64))
    if edges.shape[0] == 0:
        return edges, np.zeros(0, dtype=np.int64)
    n = int(edges.max()) + 1
    keys, counts = np.unique(edges[:, 0] * n + edges[:, 1], return_counts=True)
    return np.column_stack([keys // n, keys % n]), counts


def unique_edges(faces: np.ndarray) -> np.ndarray:
    """Undirected edges ``(e, 2)`` with ``i < j``, sorted (the sides of degenerate faces that join a
    vertex to itself are left out)."""
    edges = edge_face_counts(faces)[0]
    return edges[edges[:, 0] != edges[:, 1]]


def edge_lengths(vertices: np.ndarray, edges: np.ndarray) -> np.ndarray:
    """Length of each edge ``(e,)``."""
    return np.linalg.norm(vertices[edges[:, 0]] - vertices[edges[:, 1]], axis=1)


def adjacency_matrix(n_vertices: int, edges: np.ndarray, weights: np.ndarray | None = None) -> sp.csr_matrix:
    """Symmetric vertex adjacency (1 or the given edge weights), CSR ``(n, n)``."""
    data = np.ones(edges.shape[0]) if weights is None else np.asarray(weights, dtype=float)
    rows = np.concatenate([edges[:, 0], edges[:, 1]])
    cols = np.concatenate([edges[:, 1], edges[:, 0]])
    return sp.csr_matrix((np.concatenate([data, data]), (rows, cols)), shape=(n_vertices, n_vertices))


def bounding_box_diagonal(vertices: np.ndarray) -> float:
    """Length of the diagonal of the axis-aligned bounding box."""
    return float(np.linalg.norm(vertices.max(axis=0) - vertices.min(axis=0)))
