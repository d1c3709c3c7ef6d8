"""Helpers for testing shrecbench and its plugins: test shapes and the plugin conformance kit.

A plugin author checks every name a distribution registers with one decorated test::

    from shrecbench.testing import parametrize_plugin_checks

    @parametrize_plugin_checks(distribution="my-distribution")
    def test_conformance(check):
        check()

or one plugin at a time with :func:`check_plugin`. The checks are listed in :data:`CHECKS` and
described in ``docs/writing-plugins.md`` ("Checking your plugin").
"""

from shrecbench.testing.checks import (
    CHECKS,
    Check,
    ConformanceError,
    NotApplicable,
    check_plugin,
    plugin_checks,
)
from shrecbench.testing.parametrize import parametrize_plugin_checks
from shrecbench.testing.shapes import (
    RigidMotion,
    grid_plane,
    horseshoe,
    icosphere,
    lumpy_sphere,
    permute_vertices,
    tosca_dir,
)

__all__ = [
    "CHECKS", "Check", "ConformanceError", "NotApplicable", "RigidMotion", "check_plugin", "grid_plane", "horseshoe",
    "icosphere", "lumpy_sphere", "parametrize_plugin_checks", "permute_vertices", "plugin_checks", "tosca_dir",
]
