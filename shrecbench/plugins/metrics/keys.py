"""Shape-context keys of the metrics: geodesic nearest-feature labels, the geodesic diameter and
the matching metric's candidate balls, the correspondence curve's truncated source distances.

All persist in the context's disk cache, so a null shape's labels and balls are computed once and
read by every worker that scores one of its transformed shapes.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np
import scipy.sparse as sp

from shrecbench.core import Adjacency, ArrayKey, Key, ShapeContext
from shrecbench.core.geometry.geodesic import exact_geodesic_distance

from . import correspondence_kernels as ck
from . import kernels
from . import matching_kernels as mk
from . import voronoi_kernels as vk


@dataclass(frozen=True)
class NearestFeature(ArrayKey):
    """For each vertex, the geodesically nearest of ``sources`` (sorted vertex indices); ``-1`` if unreachable."""

    sources: tuple[int, ...]
    version: ClassVar[int] = 2  # 2: ties within 1e-9 of the shape's TOSCA unit, not of 1 mesh unit

    def compute(self, ctx: ShapeContext) -> np.ndarray:
        sources = np.asarray(self.sources, dtype=np.int64)
        index = vk.nearest_source_labels(ctx.mesh.vertices, ctx.mesh.faces, sources, ctx.geodesic_distance(sources),
                                         exact_geodesic_distance, length_scale=ctx.length_unit)
        return np.where(index >= 0, sources[np.maximum(index, 0)], -1)


@dataclass(frozen=True)
class LocalExact(Key):
    """The shape's truncated exact-geodesic solver on the faces a run can reach (:class:`~.matching_kernels.LocalExactDistance`)."""

    def compute(self, ctx: ShapeContext) -> mk.LocalExactDistance:
        return mk.LocalExactDistance(ctx.mesh.vertices, ctx.mesh.faces, exact_geodesic_distance)


def within_radius(ctx: ShapeContext, sources: np.ndarray, queries: np.ndarray, radius: float) -> np.ndarray:
    """:func:`~.kernels.within_radius` on a shape: whether each query has a source within exact geodesic ``radius``."""
    return kernels.within_radius(ctx.mesh.vertices, ctx.get(Adjacency(weighted=True)), sources, queries, radius,
                                 ctx.get(LocalExact()))


@dataclass(frozen=True)
class GeodesicDiameter(Key):
    """Exact-geodesic diameter by farthest-point sweeps from the vertex farthest from the centroid."""

    max_sweeps: int = 4
    persist: ClassVar[bool] = True

    def compute(self, ctx: ShapeContext) -> float:
        v = ctx.mesh.vertices
        start = int(np.argmax(np.linalg.norm(v - v.mean(axis=0), axis=1)))
        return kernels.geodesic_diameter(lambda s: ctx.geodesic_distance([s], memo=False), start, self.max_sweeps)

    def pack(self, value: float) -> dict[str, np.ndarray]:
        return {"diameter": np.array([value])}

    def unpack(self, arrays: dict[str, np.ndarray]) -> float:
        return float(arrays["diameter"][0])


@dataclass(frozen=True)
class CandidateBalls(Key):
    """Boolean CSR ``(len(sources), n)``: the vertices within exact geodesic ``radius`` of each source.

    One truncated run per source on the faces it can reach (:class:`~.matching_kernels.LocalExactDistance`);
    computed once per null shape and candidate set, kept in the disk cache, read by every pair.
    """

    sources: tuple[int, ...]
    radius: float
    persist: ClassVar[bool] = True

    def compute(self, ctx: ShapeContext) -> sp.csr_matrix:
        local = mk.LocalExactDistance(ctx.mesh.vertices, ctx.mesh.faces, exact_geodesic_distance)
        return mk.balls(np.asarray(self.sources, dtype=np.int64), ctx.mesh.n_vertices, self.radius, local)

    def pack(self, value: sp.csr_matrix) -> dict[str, np.ndarray]:
        return {"indptr": value.indptr, "indices": value.indices, "shape": np.array(value.shape)}

    def unpack(self, arrays: dict[str, np.ndarray]) -> sp.csr_matrix:
        indices = arrays["indices"]
        return sp.csr_matrix((np.ones(indices.size, dtype=bool), indices, arrays["indptr"]), shape=tuple(arrays["shape"]))


@dataclass(frozen=True)
class SourceDistances(Key):
    """Float32 CSR ``(len(sources), n)``: exact geodesic distance from each source to the vertices within ``radius``.

    One truncated local run per source (as :class:`CandidateBalls`), absent entries lie beyond
    ``radius`` (read them with :func:`~.correspondence_kernels.lookup`, which gives ``inf``).
    Computed once per null shape and source set, kept in the disk cache, read by every pair.
    """

    sources: tuple[int, ...]
    radius: float
    persist: ClassVar[bool] = True

    def compute(self, ctx: ShapeContext) -> sp.csr_matrix:
        local = mk.LocalExactDistance(ctx.mesh.vertices, ctx.mesh.faces, exact_geodesic_distance)
        rows = [local(np.array([s]), self.radius) for s in self.sources]
        return ck.truncated_table(rows, ctx.mesh.n_vertices, self.radius)

    def pack(self, value: sp.csr_matrix) -> dict[str, np.ndarray]:
        return {"indptr": value.indptr, "indices": value.indices, "data": value.data, "shape": np.array(value.shape)}

    def unpack(self, arrays: dict[str, np.ndarray]) -> sp.csr_matrix:
        return sp.csr_matrix((arrays["data"], arrays["indices"], arrays["indptr"]), shape=tuple(arrays["shape"]))
