"""Optional compiled kernels: a plugin's numba module, or its numpy/scipy fallback.

A loop numpy cannot express without materializing far more than it computes lives in a plugin's
``compiled`` module (numba). The plugin's kernels ask :func:`compiled_module` for it at call
time, so numba is imported only when such a kernel first runs, never by ``import shrecbench``.
"""

from __future__ import annotations

import importlib
from types import ModuleType

BACKENDS = ("auto", "numba", "scipy")
"""``numba``: the compiled kernels (an error without numba); ``scipy``: the fallback;
``auto``: numba when it can be imported, else the fallback."""


def compiled_module(name: str, backend: str = "auto") -> ModuleType | None:
    """The compiled-kernel module ``name`` (e.g. ``"mypackage.compiled"``) for ``backend``, or
    ``None`` when the fallback is to run. Raises ``ValueError`` for an unknown backend and
    ``ImportError`` when ``backend="numba"`` but the module cannot be imported."""
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {BACKENDS}, got {backend!r}")
    if backend == "scipy":
        return None
    try:
        return importlib.import_module(name)
    except ImportError as exc:
        if backend == "numba":
            raise ImportError(f"backend 'numba' needs numba (pip install numba): {exc}") from None
        return None
