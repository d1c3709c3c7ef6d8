"""k-ring neighbourhoods: the vertices within k edges of each vertex, with their hop counts."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp


@dataclass(frozen=True)
class KRings:
    """For every vertex, its k-ring in CSR layout.

    ``indices[indptr[i]:indptr[i+1]]`` are the vertices within ``k`` edges of ``i`` (``i``
    itself included) and ``hops`` at the same positions their edge distance from ``i``
    (0 for ``i``). Rows are sorted by hop count, then by index.
    """

    k: int
    indptr: np.ndarray
    indices: np.ndarray
    hops: np.ndarray

    def neighbours(self, vertex: int) -> np.ndarray:
        return self.indices[self.indptr[vertex] : self.indptr[vertex + 1]]

    def sizes(self) -> np.ndarray:
        return np.diff(self.indptr)

    def rows(self) -> np.ndarray:
        """The centre vertex of every stored entry (same length as ``indices``)."""
        return np.repeat(np.arange(self.indptr.size - 1), np.diff(self.indptr))

    def as_matrix(self) -> sp.csr_matrix:
        """Boolean CSR matrix: entry (i, j) is true when j is in the k-ring of i."""
        n = self.indptr.size - 1
        return sp.csr_matrix((np.ones(self.indices.size, dtype=bool), self.indices, self.indptr), shape=(n, n))


def k_rings(adjacency: sp.spmatrix, k: int) -> KRings:
    """Breadth-first k-rings of every vertex at once, by sparse boolean products."""
    if k < 0:
        raise ValueError(f"k must be >= 0, got {k}")
    n = adjacency.shape[0]
    step = (sp.csr_matrix(adjacency) != 0).astype(np.int8)
    reached = sp.identity(n, dtype=np.int8, format="csr")
    levels = [reached.tocoo()]
    frontier = reached
    for _ in range(k):
        grown = (frontier @ step).astype(bool).astype(np.int8)
        new = (grown - grown.multiply(reached)).tocsr()
        new.eliminate_zeros()
        if new.nnz == 0:
            break
        levels.append(new.tocoo())
        reached = (reached + new).tocsr()
        frontier = new
    rows = np.concatenate([lv.row for lv in levels])
    cols = np.concatenate([lv.col for lv in levels])
    hops = np.concatenate([np.full(lv.nnz, h, dtype=np.int32) for h, lv in enumerate(levels)])
    order = np.lexsort((cols, hops, rows))
    rows, cols, hops = rows[order], cols[order], hops[order]
    indptr = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(np.bincount(rows, minlength=n), out=indptr[1:])
    return KRings(k=k, indptr=indptr, indices=cols.astype(np.int64), hops=hops)
