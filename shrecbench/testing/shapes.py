"""Test shapes: analytic meshes, the kit's asymmetric ones, rigid motions and vertex permutations."""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from shrecbench.core.geometry.mesh import Mesh


def icosphere(subdivisions: int = 4, radius: float = 1.0) -> Mesh:
    """A unit icosphere (``10 * 4**s + 2`` vertices), vertices projected exactly onto the sphere."""
    t = (1.0 + 5**0.5) / 2.0
    vertices = np.array(
        [[-1, t, 0], [1, t, 0], [-1, -t, 0], [1, -t, 0], [0, -1, t], [0, 1, t],
         [0, -1, -t], [0, 1, -t], [t, 0, -1], [t, 0, 1], [-t, 0, -1], [-t, 0, 1]], dtype=float)
    faces = np.array(
        [[0, 11, 5], [0, 5, 1], [0, 1, 7], [0, 7, 10], [0, 10, 11], [1, 5, 9], [5, 11, 4], [11, 10, 2],
         [10, 7, 6], [7, 1, 8], [3, 9, 4], [3, 4, 2], [3, 2, 6], [3, 6, 8], [3, 8, 9], [4, 9, 5],
         [2, 4, 11], [6, 2, 10], [8, 6, 7], [9, 8, 1]], dtype=np.int64)
    for _ in range(subdivisions):
        edges = np.sort(np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]), axis=1)
        unique, inverse = np.unique(edges, axis=0, return_inverse=True)
        mids = vertices.shape[0] + inverse.reshape(3, -1).T  # midpoint index of edges (01, 12, 20)
        vertices = np.vstack([vertices, 0.5 * (vertices[unique[:, 0]] + vertices[unique[:, 1]])])
        a, b, c = faces.T
        ab, bc, ca = mids.T
        faces = np.concatenate([np.stack(x, axis=1) for x in ([a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca])])
    vertices = radius * vertices / np.linalg.norm(vertices, axis=1, keepdims=True)
    return Mesh.from_arrays(vertices, faces, name=f"icosphere{subdivisions}")


def grid_plane(n: int = 30, size: float = 1.0, jitter: float = 0.0, seed: int = 0) -> Mesh:
    """A flat ``n x n``-vertex triangulated square in the z = 0 plane, optionally jittered in-plane."""
    u, v = np.meshgrid(np.linspace(0, size, n), np.linspace(0, size, n), indexing="ij")
    vertices = np.column_stack([u.ravel(), v.ravel(), np.zeros(n * n)])
    if jitter:
        step = size / (n - 1)
        inner = ((u > 0) & (u < size) & (v > 0) & (v < size)).ravel()
        noise = np.random.default_rng(seed).uniform(-jitter, jitter, (inner.sum(), 2)) * step
        vertices[inner, :2] += noise
    index = np.arange(n * n).reshape(n, n)
    a, b, c, d = index[:-1, :-1].ravel(), index[1:, :-1].ravel(), index[1:, 1:].ravel(), index[:-1, 1:].ravel()
    faces = np.concatenate([np.column_stack([a, b, c]), np.column_stack([a, c, d])])
    return Mesh.from_arrays(vertices, faces, name=f"plane{n}")


def tosca_dir() -> Path | None:
    """The shared TOSCA subset (``$SHRECBENCH_TOSCA`` or ``../shared/data/tosca`` beside the checkout)."""
    env = os.environ.get("SHRECBENCH_TOSCA")
    candidates = [Path(env)] if env else []
    here = Path(__file__).resolve().parents[2]
    candidates += [here.parent / "shared" / "data" / "tosca", here / ".." / "shared" / "data" / "tosca"]
    for candidate in candidates:
        if (candidate / "michael1.off").exists():
            return candidate.resolve()
    return None


def _jittered(vertices: np.ndarray, faces: np.ndarray, amount: float, seed: int) -> np.ndarray:
    """``vertices`` moved by a seeded uniform displacement of ``amount`` mean edge lengths (breaks ties)."""
    edges = vertices[faces] - vertices[np.roll(faces, 1, axis=1)]
    step = float(np.linalg.norm(edges, axis=2).mean())
    return vertices + amount * step * np.random.default_rng(seed).uniform(-1, 1, vertices.shape)


def lumpy_sphere(subdivisions: int = 3, seed: int = 0) -> Mesh:
    """An icosphere with five smooth lumps of random size and place, jittered: no symmetry, no ties.

    The conformance kit's shape for detectors, descriptors and metrics (642 vertices at 3
    subdivisions): its features are generic, so a rotated or renumbered copy must give the same ones.
    """
    sphere = icosphere(subdivisions)
    v = sphere.vertices
    rng = np.random.default_rng(seed)
    centres = rng.normal(size=(5, 3))
    centres /= np.linalg.norm(centres, axis=1, keepdims=True)
    heights = rng.uniform(0.1, 0.35, 5)
    radius = 1 + (heights * np.exp(-((v[:, None, :] - centres[None]) ** 2).sum(-1) / 0.3)).sum(1)
    lumpy = _jittered(v * radius[:, None], sphere.faces, 0.05, seed)
    return Mesh.from_arrays(lumpy, sphere.faces, name=f"lumpy{subdivisions}")


def horseshoe(rows: int = 48, ring: int = 24, radius: float = 0.25, length: float = 6.0, arc: float = 300.0) -> Mesh:
    """A capped tube of varying radius bent along an ``arc``-degree circle, jittered (1,394 vertices).

    The conformance kit's shape for transformations: its two ends are protrusions a generated pose
    can bend (isometry) and they nearly meet, so parts far apart along the surface are close in
    space (topology). Closed, genus 0, one component, consistently oriented.
    """
    cap = np.linspace(0, np.pi / 2, 7)[1:]
    body = np.linspace(-length / 2, length / 2, rows)
    profile = np.array(
        [(-length / 2 - radius * np.cos(a), radius * np.sin(a)) for a in cap]
        + [(t, radius) for t in body[1:-1]]
        + [(length / 2 + radius * np.cos(a), radius * np.sin(a)) for a in cap[::-1]]
    )
    xs, rs = profile[:, 0], profile[:, 1] * (1 + 0.15 * np.sin(1.3 * profile[:, 0] + 0.4))
    phi = np.linspace(0, 2 * np.pi, ring, endpoint=False)
    rings = np.stack([np.repeat(xs, ring), np.outer(rs, np.cos(phi)).ravel(), np.outer(rs, np.sin(phi)).ravel()], 1)
    vertices = np.vstack([[-length / 2 - radius, 0, 0], rings, [length / 2 + radius, 0, 0]])
    index = 1 + np.arange(xs.size * ring).reshape(xs.size, ring)
    after = np.roll(index, -1, axis=1)
    a, b, c, d = index[:-1], after[:-1], after[1:], index[1:]
    faces = np.concatenate([
        np.stack([np.zeros(ring, dtype=np.int64), after[0], index[0]], 1),
        np.stack([a, c, d], -1).reshape(-1, 3),
        np.stack([a, b, c], -1).reshape(-1, 3),
        np.stack([np.full(ring, vertices.shape[0] - 1), index[-1], after[-1]], 1),
    ])
    bend = (length + 2 * radius) / np.radians(arc)
    x, y, z = vertices.T
    angle = x / bend
    bent = np.stack([(bend - y) * np.sin(angle), bend - (bend - y) * np.cos(angle), z + 0.05 * np.sin(2 * angle)], 1)
    return Mesh.from_arrays(_jittered(bent, faces, 0.05, 1), faces, name="horseshoe")


@dataclass(frozen=True)
class RigidMotion:
    """``x -> rotation @ x + translation``: a proper rotation (det +1) and a translation."""

    rotation: np.ndarray
    translation: np.ndarray

    @classmethod
    def random(cls, seed: int = 0, distance: float = 1.0) -> RigidMotion:
        """A seeded rotation (from the QR decomposition of a Gaussian matrix) and a shift of ``distance``."""
        rng = np.random.default_rng(seed)
        q, r = np.linalg.qr(rng.normal(size=(3, 3)))
        q = q * np.sign(np.diag(r))
        if np.linalg.det(q) < 0:
            q[:, 0] = -q[:, 0]
        shift = rng.normal(size=3)
        return cls(q, distance * shift / np.linalg.norm(shift))

    def points(self, points: np.ndarray) -> np.ndarray:
        return np.asarray(points) @ self.rotation.T + self.translation

    def mesh(self, mesh: Mesh) -> Mesh:
        """``mesh`` moved; same triangles, same name."""
        return mesh.with_vertices(self.points(mesh.vertices))


def permute_vertices(mesh: Mesh, seed: int = 0) -> tuple[Mesh, np.ndarray]:
    """``(renumbered, order)``: vertex ``i`` of ``renumbered`` is vertex ``order[i]`` of ``mesh``."""
    order = np.random.default_rng(seed).permutation(mesh.n_vertices)
    new_index = np.empty_like(order)
    new_index[order] = np.arange(order.size)
    return Mesh.from_arrays(mesh.vertices[order], new_index[mesh.faces], name=mesh.name), order
