"""Why a stored file could not be read, in one line fit for a warning.

numpy's error for a file holding pickled data advises loading it with ``allow_pickle=True`` or
``pickle.load()``: for a cache file anyone may have written, that is advice to run its code. The
line given here says what the file holds and that it is never loaded.
"""

from __future__ import annotations

PICKLE_WORDS = ("pickled", "allow_pickle", "pickle.load", "Object arrays cannot be loaded")
"""Words of numpy's messages about pickled (object) data."""

PICKLE_REASON = "it holds pickled (object) data, which is never loaded (it could run code)"


def reason(exc: BaseException) -> str:
    """``"Type: first line"`` of ``exc``; for numpy's refusal of pickled data, :data:`PICKLE_REASON` instead."""
    text = str(exc).strip()
    if isinstance(exc, ValueError) and any(word in text for word in PICKLE_WORDS):
        return f"{type(exc).__name__}: {PICKLE_REASON}"
    lines = text.splitlines()
    return f"{type(exc).__name__}: {lines[0] if lines else ''}"
