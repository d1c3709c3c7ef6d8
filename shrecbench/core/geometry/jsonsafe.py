"""The one JSON sanitizer: numpy values and containers as plain JSON types (manifests, results)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np


def jsonable(value: Any, *, nonfinite_as_text: bool = True) -> Any:
    """``value`` with what ``json`` cannot write made plain, recursively.

    Dicts get text keys, tuples become lists, numpy scalars Python numbers, numpy arrays (nested)
    lists. A non-finite Python float becomes its text (``"nan"``, ``"inf"``: standard JSON has no
    NaN) unless ``nonfinite_as_text`` is false, where ``json`` writes ``NaN``/``Infinity`` and
    reads them back as floats. Anything else is returned as it is (``json.dumps(...,
    default=str)`` then writes its text).
    """
    if isinstance(value, dict):
        return {str(k): jsonable(v, nonfinite_as_text=nonfinite_as_text) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v, nonfinite_as_text=nonfinite_as_text) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    if nonfinite_as_text and isinstance(value, float) and not math.isfinite(value):
        return str(value)
    return value
