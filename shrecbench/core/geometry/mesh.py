"""The immutable triangle mesh every other part of shrecbench works on."""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np


def _readonly(array: np.ndarray, dtype: type) -> np.ndarray:
    """A C-contiguous read-only array that no other reference can write through."""
    if (
        isinstance(array, np.ndarray)
        and array.dtype == dtype
        and not array.flags.writeable
        and array.flags.c_contiguous
        and array.flags.owndata
    ):
        return array
    owned = np.array(array, dtype=dtype, order="C", copy=True)
    owned.setflags(write=False)
    return owned


@dataclass(frozen=True, eq=False)
class Mesh:
    """A triangle mesh: float64 vertices ``(n, 3)``, int64 faces ``(m, 3)``, a name.

    Both arrays are read-only, so a mesh can be shared between caches, threads and plugins
    without defensive copies. Construct through :func:`Mesh.from_arrays` (which validates)
    or :func:`shrecbench.core.geometry.io.read_mesh`.
    """

    vertices: np.ndarray
    faces: np.ndarray
    name: str = "mesh"
    source: str | None = field(default=None, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "vertices", _readonly(self.vertices, np.float64))
        object.__setattr__(self, "faces", _readonly(self.faces, np.int64))

    @classmethod
    def from_arrays(
        cls, vertices: np.ndarray, faces: np.ndarray, name: str = "mesh", source: str | None = None
    ) -> "Mesh":
        """Validate ``vertices`` and ``faces`` (see :mod:`shrecbench.core.geometry.validate`) and build a mesh."""
        from shrecbench.core.geometry.validate import check_arrays

        vertices, faces = check_arrays(vertices, faces, source or name)
        return cls(vertices, faces, name=name, source=source)

    @property
    def n_vertices(self) -> int:
        return int(self.vertices.shape[0])

    @property
    def n_faces(self) -> int:
        return int(self.faces.shape[0])

    @cached_property
    def content_hash(self) -> str:
        """SHA-256 of the geometry (vertices and faces, not the name): the disk-cache key."""
        digest = hashlib.sha256()
        digest.update(np.int64(self.vertices.shape[0]).tobytes())
        digest.update(np.ascontiguousarray(self.vertices, dtype="<f8").tobytes())
        digest.update(np.ascontiguousarray(self.faces, dtype="<i8").tobytes())
        return digest.hexdigest()

    def with_vertices(self, vertices: np.ndarray, name: str | None = None) -> "Mesh":
        """The same triangles on new vertex positions (a pose, a noisy copy, a scaled copy)."""
        vertices = np.asarray(vertices, dtype=np.float64)
        if vertices.shape != self.vertices.shape:
            raise ValueError(f"expected vertices of shape {self.vertices.shape}, got {vertices.shape}")
        return Mesh.from_arrays(vertices, self.faces, name=name or self.name)

    def __repr__(self) -> str:
        return f"Mesh({self.name!r}, {self.n_vertices} vertices, {self.n_faces} faces)"
