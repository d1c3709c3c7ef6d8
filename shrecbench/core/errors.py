"""Exceptions with messages a user can act on."""

from __future__ import annotations

from os import PathLike


class ShrecbenchError(Exception):
    """Base class of every error shrecbench raises on purpose."""


class MeshError(ShrecbenchError, ValueError):
    """A mesh file or mesh array is unusable; the message names the source and the problem."""

    def __init__(self, source: str | PathLike[str] | None, problem: str):
        self.source = None if source is None else str(source)
        self.problem = problem
        where = f"{self.source}: " if self.source else ""
        super().__init__(f"{where}{problem}")


class ParameterError(ShrecbenchError, ValueError):
    """A plugin parameter has an unknown name or a value outside what is allowed."""


class PluginError(ShrecbenchError):
    """A plugin is unknown, failed to load, or two plugins claim one name."""


class DatasetError(ShrecbenchError):
    """A data set directory is missing, incomplete or inconsistent."""


class UnsafePathError(ShrecbenchError, ValueError):
    """A path read from a data set or a cache would lead outside its root (absolute, ``..``, a symlink out)."""
