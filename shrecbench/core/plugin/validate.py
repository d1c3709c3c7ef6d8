"""The output contract of detectors and descriptors, checked by the runner and the conformance kit."""

from __future__ import annotations

import numpy as np


class OutputError(ValueError):
    """A detector or descriptor returned something the benchmark cannot score."""


def check_points(points: object, n_vertices: int, label: str) -> np.ndarray:
    """A detector's output as int64 vertex indices; :class:`OutputError` naming ``label`` if it is not valid.

    Valid: a 1-D array of integers in ``0..n_vertices-1``, no vertex twice. The runner and
    :func:`shrecbench.testing.check_plugin` both use this check.
    """
    array = np.asarray(points)
    if array.ndim != 1:
        raise OutputError(f"{label}: detect must return a 1-D array of vertex indices, got shape {array.shape}")
    if array.size and not np.issubdtype(array.dtype, np.integer):
        raise OutputError(f"{label}: detect must return integer vertex indices, got dtype {array.dtype}")
    array = array.astype(np.int64)
    if array.size and (array.min() < 0 or array.max() >= n_vertices):
        bad = array[(array < 0) | (array >= n_vertices)]
        raise OutputError(f"{label}: vertex index {int(bad[0])} out of range 0..{n_vertices - 1} "
                          f"({bad.size} such indices)")
    if np.unique(array).size != array.size:
        raise OutputError(f"{label}: detect returned {array.size - np.unique(array).size} repeated vertices")
    return array


def check_descriptors(values: object, rows: int, label: str) -> np.ndarray:
    """A descriptor's output as float64 ``(rows, d)``; :class:`OutputError` naming ``label`` if it is not valid.

    Valid: a 2-D array of real numbers (integer or float dtype) with ``rows`` rows, every value finite.
    """
    array = np.asarray(values)
    if array.dtype == object or not (np.issubdtype(array.dtype, np.floating) or np.issubdtype(array.dtype, np.integer)):
        raise OutputError(f"{label}: describe must return real numbers, got dtype {array.dtype}")
    if array.ndim != 2 or array.shape[0] != rows:
        raise OutputError(f"{label}: describe must return ({rows}, d) values, got shape {array.shape}")
    array = array.astype(np.float64)
    finite = np.isfinite(array)
    if not finite.all():
        bad = ~finite.all(axis=1)
        kinds = sorted({"NaN" if np.isnan(v) else "infinite" for v in array[~finite][:1000]})
        raise OutputError(f"{label}: {' and '.join(kinds)} descriptor values in {int(bad.sum())} of {rows} rows")
    return array
