"""Helpers for testing shrecbench and its plugins: analytic test shapes and a conformance check.

A plugin author can run :func:`check_plugin` on each registered name to test it the way the
project's own conformance test does.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from .core.geometry.mesh import Mesh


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
    here = Path(__file__).resolve().parents[1]
    candidates += [here.parent / "shared" / "data" / "tosca", here / ".." / "shared" / "data" / "tosca"]
    for candidate in candidates:
        if (candidate / "michael1.off").exists():
            return candidate.resolve()
    return None


def check_plugin(kind: str, name: str, mesh: Mesh | None = None, registry=None) -> None:  # type: ignore[no-untyped-def]
    """Build a registered detector or descriptor with its defaults and check its output on ``mesh``.

    Raises ``AssertionError`` with a message naming the plugin on the first violation; the checks
    are the runner's own (:func:`shrecbench.core.geometry.validate.check_points` and ``check_descriptors``).
    """
    from .core.geometry.context import ShapeContext
    from .core.plugin.registry import default_registry
    from .core.plugin.validate import OutputError, check_descriptors, check_points

    registry = registry or default_registry()
    info = registry.get(kind, name)
    mesh = mesh or icosphere(3)
    ctx = ShapeContext(mesh)
    try:
        if kind == "detector":
            check_points(registry.create(kind, name).detect(mesh, ctx), mesh.n_vertices, info.label)
        elif kind == "descriptor":
            vertices = None if info.dense else np.arange(0, mesh.n_vertices, max(1, mesh.n_vertices // 10))
            rows = mesh.n_vertices if vertices is None else vertices.size
            check_descriptors(registry.create(kind, name).describe(mesh, ctx, vertices), rows, info.label)
        else:
            raise ValueError(f"check_plugin checks detectors and descriptors, not {kind}s")
    except OutputError as exc:
        raise AssertionError(str(exc)) from None
