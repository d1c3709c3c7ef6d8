"""Discrete Laplace-Beltrami operators as (stiffness, mass) pairs of sparse matrices.

Conventions: the stiffness ``S`` is symmetric positive semi-definite (``S @ 1 = 0``), the mass
``M`` symmetric positive definite on referenced vertices, and the Laplacian eigenproblem is
``S phi = lambda M phi`` with ``lambda >= 0``. (libigl's ``cotmatrix`` is ``-S``.)
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.spatial import cKDTree

from shrecbench.core.errors import MeshError
from shrecbench.core.geometry.validate import nonmanifold_edges
from shrecbench.core.geometry.basic import face_areas, face_edges
from shrecbench.core.geometry.fast_marching import local_fast_marching_distances


def _corner_cotangents(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Cotangent of the angle at each corner, ``(m, 3)``; corner c is opposite edge (c+1, c+2)."""
    cot = np.empty(faces.shape, dtype=np.float64)
    for c in range(3):
        a = vertices[faces[:, c]]
        b = vertices[faces[:, (c + 1) % 3]] - a
        d = vertices[faces[:, (c + 2) % 3]] - a
        cross = np.linalg.norm(np.cross(b, d), axis=1)
        dot = np.einsum("ij,ij->i", b, d)
        cot[:, c] = np.divide(dot, cross, out=np.zeros_like(dot), where=cross > 0)
    return cot


def cotangent_stiffness(vertices: np.ndarray, faces: np.ndarray) -> sp.csr_matrix:
    """Cotangent stiffness: ``S_ij = -(cot a_ij + cot b_ij) / 2`` off the diagonal, rows sum to 0."""
    n = vertices.shape[0]
    cot = _corner_cotangents(vertices, faces)
    rows, cols, vals = [], [], []
    for c in range(3):
        i, j = faces[:, (c + 1) % 3], faces[:, (c + 2) % 3]
        w = 0.5 * cot[:, c]
        rows += [i, j]
        cols += [j, i]
        vals += [-w, -w]
    rows, cols, vals = np.concatenate(rows), np.concatenate(cols), np.concatenate(vals)
    off = sp.csr_matrix((vals, (rows, cols)), shape=(n, n))
    diagonal = -np.asarray(off.sum(axis=1)).ravel()
    return (off + sp.diags(diagonal)).tocsr()


def lumped_mass(vertices: np.ndarray, faces: np.ndarray) -> sp.dia_matrix:
    """Barycentric lumped mass: each vertex gets a third of the area of its faces (diagonal)."""
    areas = face_areas(vertices, faces) / 3.0
    mass = np.bincount(faces.ravel(), weights=np.repeat(areas, 3), minlength=vertices.shape[0])
    return sp.diags(mass).tocsr()


def fem_mass(vertices: np.ndarray, faces: np.ndarray) -> sp.csr_matrix:
    """Consistent linear-FEM mass: per face ``A/12 * [[2,1,1],[1,2,1],[1,1,2]]``."""
    n = vertices.shape[0]
    areas = face_areas(vertices, faces)
    rows, cols, vals = [], [], []
    for a in range(3):
        for b in range(3):
            rows.append(faces[:, a])
            cols.append(faces[:, b])
            vals.append(areas * (2.0 if a == b else 1.0) / 12.0)
    return sp.csr_matrix(
        (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n)
    )


MESHLP_DISTANCES = ("fast-marching", "exact", "euclidean")
"""Distances in MeshLP's Gaussian: geodesic distance on the mesh by fast marching on the intrinsic
Delaunay triangulation (the default, :mod:`.fast_marching`; 10-15 times faster than exact, within
the tolerances that ``benchmarks/bench_fast_marching.py`` validates), exact geodesic distance (MMP,
the ``dtype='geodesic'`` of its authors' code), or straight-line distance in space (their
``'euclidean'``)."""


MESHLP_TIME_FACTOR = 1.0
"""MeshLP's default Gaussian time factor: ``t = factor * h^2``, ``h`` the mean edge length (its authors' code)."""

MESHLP_CUTOFF = 3.0
"""MeshLP's default neighbourhood radius, in units of ``sqrt(4 t)`` (its authors' code's ``rho``)."""

MESHLP_DISTANCE = MESHLP_DISTANCES[0]
"""MeshLP's default distance in its Gaussian here (``"fast-marching"``)."""


def meshlp_time(vertices: np.ndarray, faces: np.ndarray, factor: float = MESHLP_TIME_FACTOR) -> float:
    """The MeshLP kernel width ``t = factor * h^2``, ``h`` the mean edge length (its authors' choice of width)."""
    e = face_edges(faces)  # every side of every face (an interior edge counts twice)
    h = float(np.linalg.norm(vertices[e[:, 0]] - vertices[e[:, 1]], axis=1).mean())
    return factor * h * h


def local_geodesic_distances(
    vertices: np.ndarray, faces: np.ndarray, max_distance: float, name: str | None = None
) -> sp.csr_matrix:
    """Exact geodesic distance between every two distinct vertices at most ``max_distance`` apart.

    A symmetric sparse ``(n, n)`` matrix holding ``d(i, j)`` for ``0 < d(i, j) <= max_distance``
    (pairs farther apart, and the diagonal, are not stored): one exact (MMP) propagation from
    every vertex, stopped at ``max_distance`` (gdist's ``local_gdist_matrix``, Kirsanov's
    implementation, the one MeshLP's released code calls). The two directions of a pair agree to
    round-off; a pair is kept when both reached it, at the mean of the two.
    """
    import gdist

    if not (np.isfinite(max_distance) and max_distance > 0):
        raise ValueError(f"max_distance must be positive and finite, got {max_distance!r}")
    bad = nonmanifold_edges(faces)
    if bad.shape[0]:  # gdist aborts the process on such an edge
        raise MeshError(name, f"exact geodesics need a manifold mesh: {bad.shape[0]} edges are shared by more than two faces")
    tri = faces[(faces[:, 0] != faces[:, 1]) & (faces[:, 1] != faces[:, 2]) & (faces[:, 2] != faces[:, 0])]
    dist = sp.csr_matrix(
        gdist.local_gdist_matrix(
            np.ascontiguousarray(vertices, dtype=np.float64),
            np.ascontiguousarray(tri, dtype=np.int32),
            max_distance=float(max_distance),
        )
    )
    dist.setdiag(0.0)
    dist.data[~(dist.data <= max_distance)] = 0.0
    dist.eliminate_zeros()
    both = dist.multiply(dist.T > 0)
    return sp.csr_matrix(0.5 * (both + both.T))


def _meshlp_squared_distances(
    vertices: np.ndarray, faces: np.ndarray, radius: float, distance: str, name: str | None
) -> sp.csr_matrix:
    """``d(i, j)^2`` of the distinct vertex pairs within ``radius``: symmetric, canonical CSR (columns
    ascending, no diagonal)."""
    n = vertices.shape[0]
    if distance == "euclidean":
        pairs = cKDTree(vertices).query_pairs(radius, output_type="ndarray")
        d2 = np.sum((vertices[pairs[:, 0]] - vertices[pairs[:, 1]]) ** 2, axis=1)
        rows = np.concatenate([pairs[:, 0], pairs[:, 1]])
        cols = np.concatenate([pairs[:, 1], pairs[:, 0]])
        return sp.csr_matrix((np.concatenate([d2, d2]), (rows, cols)), shape=(n, n))
    if distance in ("fast-marching", "exact"):
        local = local_fast_marching_distances if distance == "fast-marching" else local_geodesic_distances
        dist = sp.csr_matrix(local(vertices, faces, radius, name=name))
        dist.sum_duplicates()  # canonical (a no-op on what both return)
        return sp.csr_matrix((dist.data**2, dist.indices, dist.indptr), shape=(n, n))
    raise ValueError(f"unknown MeshLP distance {distance!r}; known: {', '.join(MESHLP_DISTANCES)}")


def _laplacian_from_weights(weights: sp.csr_matrix, scale: float) -> sp.csr_matrix:
    """``(diag(W 1) - W) * scale`` for a canonical ``W`` without diagonal, assembled in place: the
    diagonal is slotted into each row of ``W``'s structure; zero entries are dropped. The same numbers,
    in the same order, as scipy's ``(sp.diags(W.sum(axis=1)) - W) * scale``."""
    n = weights.shape[0]
    indptr, indices = weights.indptr, weights.indices
    degree = np.asarray(weights.sum(axis=1)).ravel()
    row = np.repeat(np.arange(n), np.diff(indptr))
    right = indices > row  # right of the diagonal
    left_count = np.bincount(row[~right], minlength=n)
    out_indices = np.empty(indices.size + n, dtype=indices.dtype)
    out_data = np.empty(indices.size + n, dtype=np.float64)
    where = np.arange(indices.size) + row + right  # each earlier row gained one diagonal entry
    out_indices[where] = indices
    out_data[where] = (0.0 - weights.data) * scale
    diagonal = indptr[:-1] + np.arange(n) + left_count
    out_indices[diagonal] = np.arange(n)
    out_data[diagonal] = (degree - 0.0) * scale
    out = sp.csr_matrix((out_data, out_indices, indptr + np.arange(n + 1)), shape=(n, n))
    out.eliminate_zeros()
    return out


def meshlp_stiffness(
    vertices: np.ndarray,
    faces: np.ndarray,
    t: float,
    cutoff: float = MESHLP_CUTOFF,
    distance: str = MESHLP_DISTANCE,
    name: str | None = None,
) -> tuple[sp.csr_matrix, sp.csr_matrix]:
    """MeshLP operator of Belkin, Sun & Wang (2008) in symmetric generalized form.

    The mesh Laplacian is ``(L f)(p) = 1/(4 pi t^2) sum_q a_q exp(-d(p,q)^2 / 4t) (f(q) - f(p))``
    with ``a_q`` a third of the area of the faces around ``q``. With ``A = diag(a)`` and
    ``K_pq = exp(-d(p,q)^2/4t)`` this is ``-A^-1 S`` for the symmetric
    ``S = (diag(A K a) - A K A) / (4 pi t^2)``; returns ``(S, A)``. Vertices farther apart than
    ``cutoff * h`` with ``h = sqrt(4 t)`` do not interact: this is the authors' released code's
    neighbourhood (its ``rho``, default 3), where the Gaussian has fallen to ``exp(-9)``.

    ``distance`` is ``d`` (:data:`MESHLP_DISTANCES`): ``"fast-marching"`` (distance on the mesh by
    fast marching), ``"exact"`` (exact distance on the mesh, the code's ``dtype='geodesic'``) or
    ``"euclidean"`` (straight line, its default ``'euclidean'``). A
    straight line between two body parts that come close (arm and torso at an armpit, two thighs)
    is short where the surface path is long, so the Euclidean kernel couples them and the low
    spectrum follows the pose; the geodesic kernels do not (``docs/methods/heat_kernel.md``).

    ``A K A`` is formed entrywise on ``K``'s structure, ``(a_p K_pq) a_q``, and ``S`` assembled on it
    directly (the numbers of scipy's ``diags(a) @ K @ diags(a)``, in the same order, without its
    sparse products).
    """
    n = vertices.shape[0]
    mass = lumped_mass(vertices, faces)
    a = mass.diagonal()
    d2 = _meshlp_squared_distances(vertices, faces, cutoff * np.sqrt(4.0 * t), distance, name)
    row = np.repeat(np.arange(n), np.diff(d2.indptr))
    weighted = (a[row] * np.exp(-d2.data / (4.0 * t))) * a[d2.indices]
    weights = sp.csr_matrix((weighted, d2.indices, d2.indptr), shape=(n, n))
    if not weighted.all():  # zero mass: drop the zeros, as the sparse product did
        weights.eliminate_zeros()
    return _laplacian_from_weights(weights, 1 / (4.0 * np.pi * t * t)), mass
