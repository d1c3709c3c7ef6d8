"""The baseline detectors set a floor: farthest-point sampling repeats far better than random points."""

from __future__ import annotations

import numpy as np
import pytest

from shrecbench.core import Correspondence, MethodOutput, ShapeContext, ShapePair, default_registry, read_mesh


@pytest.mark.slow
def test_farthest_points_repeat_better_than_random_points_on_a_pose_pair(tosca):
    registry = default_registry()
    null, pose = read_mesh(tosca / "cat0.off"), read_mesh(tosca / "cat1.off")
    pair = ShapePair(ShapeContext(null), ShapeContext(pose), Correspondence.identity(null.n_vertices))
    metric = registry.create("metric", "repeatability")

    def score(name: str, count: int) -> float:
        detector = registry.create("detector", name, {"count": count})
        outputs = [MethodOutput(points=detector.detect(ctx.mesh, ctx)) for ctx in (pair.null, pair.shape)]
        return metric.compute(pair, *outputs)["repeatability"]

    for count in (10, 20):
        fps, rand = score("fps", count), score("random", count)
        # 10-20 area-uniform random points on a 19,564-area cat: a ball of radius 5 holds
        # ~0.4% of the area, so a random point of Y finds one of X's with probability ~4-8%.
        assert rand < 0.2
        assert fps > rand + 0.25


def test_random_draws_differ_between_shapes_but_repeat_for_one():
    from shrecbench.testing import icosphere

    sphere = icosphere(3)
    moved = sphere.with_vertices(sphere.vertices * [1.01, 1.0, 1.0])  # another shape (stretched)
    detector = default_registry().create("detector", "random", {"count": 20, "weighting": "vertex"})
    a = detector.detect(sphere, ShapeContext(sphere))
    assert np.array_equal(a, detector.detect(sphere, ShapeContext(sphere)))
    assert not np.array_equal(a, detector.detect(moved, ShapeContext(moved)))
    # the same shape in other units (its length unit follows): the same points
    for factor in (0.01, 1000.0):
        scaled = sphere.with_vertices(sphere.vertices * factor)
        assert np.array_equal(a, detector.detect(scaled, ShapeContext(scaled)))
    # but a scaled shape measured in the null's unit (the scale class) is another shape
    twice = sphere.with_vertices(sphere.vertices * 2.0)
    assert not np.array_equal(a, detector.detect(twice, ShapeContext(twice, length_unit=ShapeContext(sphere).length_unit)))
