"""Deep comparison and fingerprints of plugin results: arrays, sparse matrices, meshes, dataclasses."""

from __future__ import annotations

import hashlib
import math
from collections.abc import Mapping
from dataclasses import fields, is_dataclass
from typing import Any

import numpy as np
import scipy.sparse as sp

from shrecbench.core.geometry.mesh import Mesh


def difference(a: Any, b: Any, where: str = "value") -> str | None:
    """``None`` when ``a`` and ``b`` are equal (NaN equals NaN), else a phrase saying where they differ."""
    if isinstance(a, Mesh) or isinstance(b, Mesh):
        if not (isinstance(a, Mesh) and isinstance(b, Mesh)):
            return f"{where}: a mesh and a {type(b if isinstance(a, Mesh) else a).__name__}"
        return difference(a.vertices, b.vertices, f"{where}.vertices") or difference(a.faces, b.faces, f"{where}.faces")
    if sp.issparse(a) or sp.issparse(b):
        if not (sp.issparse(a) and sp.issparse(b)):
            return f"{where}: a sparse matrix and a {type(b if sp.issparse(a) else a).__name__}"
        if a.shape != b.shape:
            return f"{where}: shapes {a.shape} and {b.shape}"
        return difference(a.toarray(), b.toarray(), where)
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        x, y = np.asarray(a), np.asarray(b)
        if x.shape != y.shape:
            return f"{where}: shapes {x.shape} and {y.shape}"
        if x.dtype != y.dtype and not (x.size == 0 and y.size == 0):
            return f"{where}: dtypes {x.dtype} and {y.dtype}"
        equal = np.array_equal(x, y, equal_nan=x.dtype.kind in "fc")
        if not equal:
            bad = int(np.count_nonzero(~_equal_elements(x, y)))
            return f"{where}: {bad} of {x.size} entries differ"
        return None
    if is_dataclass(a) and not isinstance(a, type):
        if type(a) is not type(b):
            return f"{where}: a {type(a).__name__} and a {type(b).__name__}"
        for f in fields(a):
            found = difference(getattr(a, f.name), getattr(b, f.name), f"{where}.{f.name}")
            if found:
                return found
        return None
    if isinstance(a, Mapping) and isinstance(b, Mapping):
        if set(a) != set(b):
            return f"{where}: keys {sorted(map(str, a))} and {sorted(map(str, b))}"
        for key in a:
            found = difference(a[key], b[key], f"{where}[{key!r}]")
            if found:
                return found
        return None
    if isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
        if len(a) != len(b):
            return f"{where}: lengths {len(a)} and {len(b)}"
        for i, (x, y) in enumerate(zip(a, b)):
            found = difference(x, y, f"{where}[{i}]")
            if found:
                return found
        return None
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return None
    try:
        return None if bool(a == b) else f"{where}: {a!r} and {b!r}"
    except Exception:  # noqa: BLE001 - objects without a meaningful equality
        return None if a is b else f"{where}: two {type(a).__name__} objects that do not compare"


def _equal_elements(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    if x.dtype.kind in "fc" and y.dtype.kind in "fc":
        return (x == y) | (np.isnan(x) & np.isnan(y))
    return np.asarray(x == y)


def fingerprint(value: Any, depth: int = 0) -> Any:
    """A comparable summary of every array, sparse matrix and scalar inside ``value`` (digests of the bytes).

    Objects the kit cannot look into (a k-d tree, a solver) are represented by their identity.
    """
    if depth > 20:
        return ("deep", id(value))
    if isinstance(value, np.ndarray):
        data = np.ascontiguousarray(value)
        return ("array", data.dtype.str, data.shape, hashlib.sha256(data.tobytes()).hexdigest())
    if sp.issparse(value):
        parts = [getattr(value, n) for n in ("data", "indices", "indptr", "row", "col", "offsets") if hasattr(value, n)]
        return ("sparse", value.format, value.shape, tuple(fingerprint(p, depth + 1) for p in parts))
    if isinstance(value, Mesh):
        return ("mesh", fingerprint(value.vertices), fingerprint(value.faces))
    if is_dataclass(value) and not isinstance(value, type):
        return (type(value).__name__, tuple(fingerprint(getattr(value, f.name), depth + 1) for f in fields(value)))
    if isinstance(value, Mapping):
        return ("map", tuple((repr(k), fingerprint(v, depth + 1)) for k, v in value.items()))
    if isinstance(value, (list, tuple)):
        return (type(value).__name__, tuple(fingerprint(v, depth + 1) for v in value))
    if isinstance(value, (int, float, str, bool, type(None), np.generic)):
        return ("scalar", repr(value))
    return ("object", type(value).__name__, id(value))


def close(a: np.ndarray, b: np.ndarray, rtol: float) -> str | None:
    """``None`` when two float arrays agree within ``rtol`` of their largest magnitude, else where not."""
    x, y = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    if x.shape != y.shape:
        return f"shapes {x.shape} and {y.shape}"
    scale = max(float(np.abs(x).max(initial=0.0)), float(np.abs(y).max(initial=0.0)), np.finfo(float).tiny)
    gap = np.abs(x - y)
    bad = gap > rtol * scale
    if bad.any():
        rows = np.unique(np.nonzero(bad)[0]) if bad.ndim > 1 else np.flatnonzero(bad)
        return (f"{rows.size} of {x.shape[0]} rows differ by more than {rtol:g} of the largest value "
                f"(largest difference {gap.max() / scale:.3g} of it)")
    return None
