"""shrecbench: the SHREC'10 feature detection and description benchmark."""

from importlib.metadata import PackageNotFoundError, version
from typing import Any

try:
    __version__ = version("shrecbench")
except PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0.0.0+unknown"

_API = ("evaluate", "compare", "table", "report", "register_plugin", "unregister_plugin")
"""The Python API (:mod:`shrecbench.api`), imported on first use so ``import shrecbench`` stays light."""

__all__ = ["__version__", "compare", "evaluate", "register_plugin", "report", "table", "unregister_plugin"]


def __getattr__(name: str) -> Any:
    if name in _API:
        from shrecbench import api

        return getattr(api, name)
    raise AttributeError(f"module 'shrecbench' has no attribute {name!r}")
