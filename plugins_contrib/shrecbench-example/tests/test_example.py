"""The example plugin is discovered through its entry point, conforms, and finds curvature peaks."""

import numpy as np

from shrecbench.core import Registry, ShapeContext
from shrecbench.testing import icosphere, parametrize_plugin_checks


def test_discovered_through_the_entry_point():
    info = Registry.discover().get("detector", "curvature-extrema")
    assert info.distribution == "shrecbench-example"


@parametrize_plugin_checks(distribution="shrecbench-example")
def test_conformance(check):
    """Every check of the conformance kit on every name this distribution registers."""
    check()


def test_finds_the_tip_of_a_bump():
    sphere = icosphere(4)
    tip = sphere.vertices[0]
    angle = np.arccos(np.clip(sphere.vertices @ tip, -1, 1))
    bump = sphere.with_vertices(sphere.vertices * (1 + 0.4 * np.exp(-(angle**2) / 0.02))[:, None])
    points = Registry.discover().create("detector", "curvature-extrema", {"count": 1}).detect(bump, ShapeContext(bump))
    assert int(points[0]) == 0
