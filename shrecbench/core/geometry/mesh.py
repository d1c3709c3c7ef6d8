"""The immutable triangle mesh every other part of shrecbench works on."""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np


def _frozen(array: np.ndarray) -> bool:
    """Whether ``array`` is a view of an immutable ``bytes`` buffer (no flag can make it writable)."""
    base = array.base
    while isinstance(base, np.ndarray):
        base = base.base
    return isinstance(base, bytes)


def _readonly(array: np.ndarray, dtype: type) -> np.ndarray:
    """A C-contiguous array that nothing can write: a view of a private ``bytes`` copy.

    A read-only array that owns its buffer can be made writable again with
    ``setflags(write=True)``; a view of ``bytes`` cannot (numpy refuses), so a plugin cannot
    change the mesh the next plugin sees.
    """
    if isinstance(array, np.ndarray) and array.dtype == dtype and array.flags.c_contiguous and _frozen(array):
        return array
    data = np.ascontiguousarray(array, dtype=dtype)
    return np.frombuffer(data.tobytes(), dtype=dtype).reshape(data.shape)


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

    def __reduce__(self) -> tuple:
        """Pickle through the constructor, so an unpickled mesh (in a worker) is as unwritable."""
        return (self.__class__, (self.vertices, self.faces, self.name, self.source))

    def __repr__(self) -> str:
        return f"Mesh({self.name!r}, {self.n_vertices} vertices, {self.n_faces} faces)"
