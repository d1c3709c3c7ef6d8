"""The run's registry: the installed plugins plus the modules a run names (``--plugin``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from shrecbench.core.bench.workers.interrupts import is_own

if TYPE_CHECKING:
    from shrecbench.core.plugin.registry import Registry



def build_registry(plugins: tuple[str, ...] = ()) -> "Registry":
    """A fresh registry of the installed plugins plus the importable modules ``plugins``.

    A module of ``plugins`` that cannot be imported or fails to register is a :class:`PluginError`
    naming it (it was asked for by name), not a skipped plugin.
    """
    import importlib

    from shrecbench.core.errors import PluginError
    from shrecbench.core.plugin.registry import Registry

    from shrecbench.core.bench.workers import inprocess

    registry = Registry.discover()
    for name in plugins:
        local = inprocess.get(name)
        if local is not None:  # registered in this process (shrecbench.register_plugin), not importable
            registry.add_plugin(local, name)
            continue
        try:
            module = importlib.import_module(name)
        except BaseException as exc:  # noqa: BLE001 - any import error (a sys.exit too) is the user's module's
            if is_own(exc):
                raise
            text = str(exc).strip().splitlines()
            raise PluginError(f"--plugin {name}: cannot import it ({type(exc).__name__}: {text[0] if text else ''})") from None
        if not registry.add_plugin(module, name):
            raise PluginError(f"--plugin {name}: {registry.failures[-1].error}")
    return registry


_LAST: list[tuple[tuple[object, ...], "Registry"]] = []


def run_registry(plugins: tuple[str, ...], run: str) -> "Registry":
    """:func:`build_registry` of ``plugins``, built once per worker process for the run ``run`` (its results
    directory) and reused by that run's later jobs in the same process.

    The memo holds one registry, and is keyed on everything the build reads: the run, the plugin names,
    ``$SHRECBENCH_LOAD_PLUGINS``, the in-process plugin objects named and the entry-point lookup itself
    (replaced, e.g. by a test, means rebuilt). Plugin instances are still created fresh for each unit
    (:meth:`Registry.create`), so a job sees no object another job's plugin made.
    """
    import os
    from importlib import metadata

    from shrecbench.core.bench.workers import inprocess
    from shrecbench.core.plugin.registry import LOAD_PLUGINS_ENV

    key = (run, tuple(plugins), os.environ.get(LOAD_PLUGINS_ENV), tuple(id(inprocess.get(n)) for n in plugins),
           id(metadata.entry_points))
    if _LAST and _LAST[0][0] == key:
        return _LAST[0][1]
    registry = build_registry(plugins)
    _LAST[:] = [(key, registry)]
    return registry
