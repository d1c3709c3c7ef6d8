"""Unit-free defaults (docs/units.md): the same data set in other units gives the same results.

A data set is generated (``generate_dataset``) from a small null shape, the embedded data set's
cow (2,904 vertices, bounding-box diagonal 200: TOSCA-sized); copies of it scaled by 0.01 (a
cow in metres) and by 1000 are written with the same transformed shapes and ground truth, and
the runner (``evaluate``) scores every built-in setting on the three. The detected points must
be the same and every result value equal to 1e-6 relative. The copies scale the generated
shapes rather than regenerate them from a scaled null, so that what is tested is the methods
and the metrics (the generator of two classes is not scale-equivariant yet: see docs/units.md).
"""

from __future__ import annotations

import numpy as np
import pytest

from shrecbench.core import ShapeContext, default_registry
from shrecbench.core.bench.data.dataset import Dataset, DatasetWriter
from shrecbench.core.bench.data.default_data import default_null_shapes
from shrecbench.core.bench.data.generate import generate_dataset
from shrecbench.core.geometry.io import write_mesh
from shrecbench.core.bench.run.specs import MetricSpec
from shrecbench.core.bench.run.runner import evaluate_options as evaluate
from shrecbench.core.bench.run.store import ResultsStore
from shrecbench.core.bench.workers.registry import build_registry

DETECTORS = ("HK1", "HK2", "H1", "H2", "H3", "SP1", "SP2", "SP3", "random", "fps")
DESCRIPTORS = ("SHK1", "SHK2", "SI", "DHK1", "DHK2", "DHK3")
CLASSES = ("isometry", "holes", "scale", "sampling", "noise")
STRENGTHS = (1, 5)
FACTORS = (0.01, 1000.0)


def scaled_copy(source: Dataset, target, factor: float) -> None:
    """``source`` with every mesh's vertices multiplied by ``factor`` (same shapes, same ground truth)."""
    writer = DatasetWriter(target, seed=source.seed, generator={"name": "tests: scaled copy", "factor": factor})
    for name in source.nulls:
        null = source.load_null(name)
        writer.add_null(null.with_vertices(null.vertices * factor))
    for entry in source.shapes:
        mesh = source.load_shape(entry)
        writer.add_shape(entry.null, entry.klass, entry.strength, mesh.with_vertices(mesh.vertices * factor),
                         source.load_correspondence(entry), entry.seed, entry.plugin, entry.params, entry.info)
    writer.set_complete(True)


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """``{factor: (results frame, store, data directory)}`` for the cow data set at factors 1, 0.01 and 1000."""
    root = tmp_path_factory.mktemp("units")
    cow = next(m for m in default_null_shapes() if m.name == "cow")
    write_mesh(cow, root / "nulls" / "cow.off")
    report = generate_dataset(root / "nulls", root / "data-1", classes=CLASSES, strengths=STRENGTHS, seed=0, registry=build_registry())
    assert not report.failed
    base = Dataset.open(root / "data-1")
    out = {}
    for factor in (1.0, *FACTORS):
        data = root / "data-1" if factor == 1.0 else root / f"data-{factor:g}"
        if factor != 1.0:
            scaled_copy(base, data, factor)
        frame = evaluate(DETECTORS, DESCRIPTORS, data=data, out=root / f"out-{factor:g}", progress=False, jobs=2)
        out[factor] = (frame, ResultsStore(root / f"out-{factor:g}"), data)
    return out


def _values(frame, setting: str):
    rows = frame[(frame["setting"] == setting)]
    return rows.set_index(["shape", "metric", "value"])["score"].sort_index()


def _points(store: ResultsStore, setting: str) -> dict[str, list[int]]:
    return {r["shape"]: r["points"] for r in store.all_units() if r["setting"] == setting and r.get("points") is not None}


def _cases():
    for factor in FACTORS:
        for setting in DETECTORS + DESCRIPTORS:
            yield pytest.param(setting, factor, id=f"{setting}-x{factor:g}")


HARD_THRESHOLDS = ("SP1", "SP2", "SP3")
"""Salient points cut balls at 2.5 sigma and inhibit at the 85th percentile of a neighbourhood: a
rounding-level change of a distance (x0.01 is not exact in binary) can flip one such comparison.
Measured: SP3 on cow.sampling.1 at x0.01 finds 142 points against 141 (one extra, vertex 106).
For them the test allows 2% of the points (at least one) to differ and the values to move by 2%."""

FAST_MARCHING_DESCRIPTORS = ("SHK1", "SHK2")
"""SHK1/SHK2 on the MeshLP spectrum with fast-marching distances: the crossing test and the cut-off
of each propagation are comparisons that a rounding-level change of the simplified copy can flip,
so the operator, its spectrum and the descriptors move by a little more than rounding. Measured
(cow data set, x0.01 and x1000): descriptor distances within 2.8e-5 relative, the HK1/HK2 points
the same. For them the values may move by 1e-4 relative (the points must still be equal)."""


@pytest.mark.slow
@pytest.mark.timeout(1800)
@pytest.mark.parametrize(("setting", "factor"), list(_cases()))
def test_the_same_data_set_in_other_units_gives_the_same_results(runs, setting, factor):
    frame, store, _ = runs[1.0]
    other, other_store, _ = runs[factor]
    assert (frame.loc[frame["setting"] == setting, "status"] == "ok").all()
    assert (other.loc[other["setting"] == setting, "status"] == "ok").all()
    if setting in HARD_THRESHOLDS:
        mine_points, their_points = _points(store, setting), _points(other_store, setting)
        assert mine_points.keys() == their_points.keys()
        for shape, points in mine_points.items():
            assert len(set(points) ^ set(their_points[shape])) <= max(1, 0.02 * len(points)), shape
        mine, theirs = _values(frame, setting), _values(other, setting)
        length = mine.index.get_level_values("value").isin(["radius", "matching_radius"])
        np.testing.assert_allclose(theirs[length].to_numpy(), factor * mine[length].to_numpy(), rtol=1e-6)
        np.testing.assert_allclose(theirs[~length].to_numpy(), mine[~length].to_numpy(), rtol=0.02, atol=0.02)
        return
    assert _points(other_store, setting) == _points(store, setting)
    mine, theirs = _values(frame, setting), _values(other, setting)
    assert list(mine.index) == list(theirs.index)
    # lengths in the results (the radius in mesh units) scale with the data; everything else is equal
    length = mine.index.get_level_values("value").isin(["radius", "matching_radius"])
    np.testing.assert_allclose(theirs[length].to_numpy(), factor * mine[length].to_numpy(), rtol=1e-6)
    # (a distance of two equal images is rounding noise, ~1e-18: hence the absolute floor)
    rtol = 1e-4 if setting in FAST_MARCHING_DESCRIPTORS else 1e-6
    np.testing.assert_allclose(theirs[~length].to_numpy(), mine[~length].to_numpy(), rtol=rtol, atol=1e-12)
    if setting not in ("random", "fps") and setting in DETECTORS:
        assert frame.loc[(frame["setting"] == setting) & (frame["value"] == "repeatability"), "score"].notna().all()


@pytest.mark.slow
def test_random_points_on_a_cow_in_metres_score_as_at_tosca_size(runs):
    """The issue's symptom: R = 5 absolute on a shape in metres is larger than the shape, so every
    detector, ``random`` included, scored 100%. R = 5 TOSCA units gives the TOSCA-size score."""
    frame, metres = runs[1.0][0], runs[0.01][0]

    def mean_rep(f):
        rows = f[(f["setting"] == "random") & (f["value"] == "repeatability") & (f["class"] != "isometry")]
        return float(rows["score"].mean())

    tosca_size = mean_rep(frame)
    assert mean_rep(metres) == pytest.approx(tosca_size, rel=1e-9)
    # 100 area-uniform points: far from 1 on noise/holes (a shuffled draw, balls of ~0.4% of the area)
    assert tosca_size < 0.9
    radius = frame.loc[(frame["setting"] == "random") & (frame["value"] == "radius_tosca"), "score"]
    assert np.allclose(radius, 5.0)


@pytest.mark.slow
def test_an_absolute_radius_on_a_cow_in_metres_covers_the_cow(runs, tmp_path):
    """The old meaning (``radius_unit="absolute"``) stays available, and shows why it was changed."""
    frame = evaluate(["random"], data=runs[0.01][2], out=tmp_path / "abs", metrics=[MetricSpec.of("repeatability", {"radius_unit": "absolute"})],
                     classes=["noise"], progress=False)
    rep = frame.loc[frame["value"] == "repeatability", "score"]
    assert np.allclose(rep, 1.0)


def test_spin_image_bins_of_a_null_and_its_resampled_versions_are_equal(tmp_path):
    """Sampling class: bins from the shape's own size (the default) stay within 2% of the null
    shape's (resampling keeps the area), with the context's unit (the null's) they are equal; the
    per-mesh resolution (Johnson & Hebert's median edge) grows by more than 30%."""
    cow = next(m for m in default_null_shapes() if m.name == "cow")
    write_mesh(cow, tmp_path / "nulls" / "cow.off")
    generate_dataset(tmp_path / "nulls", tmp_path / "data", classes=["sampling"], strengths=[3, 5], seed=0, registry=build_registry())
    data = Dataset.open(tmp_path / "data")
    null_ctx = ShapeContext(data.load_null("cow"))
    registry = default_registry()
    scene = registry.create("descriptor", "SI")
    family = registry.create("descriptor", "SI", {"scene_unit": "context"})
    per_mesh = registry.create("descriptor", "SI", {"resolution": "median"})
    for entry in data.shapes:
        mesh = data.load_shape(entry)
        assert mesh.n_vertices < 0.6 * null_ctx.mesh.n_vertices  # really resampled
        ctx = ShapeContext(mesh, length_unit=null_ctx.length_unit)  # as the runner builds it
        assert scene.bin_length(ctx) == pytest.approx(scene.bin_length(null_ctx), rel=0.02)
        assert family.bin_length(ctx) == family.bin_length(null_ctx)
        assert per_mesh.bin_length(ctx) > 1.3 * per_mesh.bin_length(null_ctx)
    # 0.5 TOSCA units of a cow of bounding-box diagonal 200
    assert scene.bin_length(null_ctx) == pytest.approx(0.5 * np.sqrt(null_ctx.area) / 140)


def test_spin_images_of_a_resampled_sphere_agree_with_equal_bins():
    """A unit sphere at two samplings (icospheres 4 and 5, median edges 0.076 and 0.038): with the
    scene resolution (equal bins, 4 TOSCA units = 0.10 here) the unit-mass images at the pole
    agree; with bins from each mesh's own median edge they describe patches of different size."""
    from shrecbench.plugins.metrics.kernels import normalized_l2
    from shrecbench.testing import icosphere

    coarse, fine = icosphere(4), icosphere(5)
    unit = ShapeContext(coarse).length_unit  # the resampled shape keeps its null shape's unit
    registry = default_registry()
    distance = {}
    for resolution in ("scene", "median"):
        si = registry.create("descriptor", "SI", {"resolution": resolution, "normalize": "sum", "scene_resolution": 4.0})
        images = [si.describe(m, ShapeContext(m, length_unit=unit), np.array([int(np.argmax(m.vertices[:, 2]))]))
                  for m in (coarse, fine)]
        distance[resolution] = float(normalized_l2(images[0], images[1])[0])
    assert distance["scene"] < 0.05
    assert distance["median"] > 0.3


def test_repeatability_radius_is_in_tosca_units(tmp_path):
    """R = 5 TOSCA units on a plane of area 40^2 is 5 * 40 / 140 = 1.43 plane units: a feature moved
    by 1.3 is repeatable, one moved by 1.6 is not; both ways reported."""
    from shrecbench.core import Correspondence, MethodOutput, ShapePair
    from shrecbench.testing import grid_plane

    plane = grid_plane(201, size=40.0)  # spacing 0.2
    ctx = ShapeContext(plane)
    unit = 40.0 / 140.0
    assert ctx.length_unit == pytest.approx(unit)
    pair = ShapePair(ctx, ShapeContext(plane), Correspondence.identity(plane.n_vertices))

    def at(x, y):
        return int(np.argmin(np.linalg.norm(plane.vertices[:, :2] - [x, y], axis=1)))

    px = [at(10, 10), at(30, 30)]
    near, far = [at(11.2, 10.6), at(31.2, 30.6)], [at(11.6, 10.0), at(31.6, 30.0)]  # 1.34 and 1.6 away
    metric = default_registry().create("metric", "repeatability")
    points = lambda p: MethodOutput(points=np.asarray(p))  # noqa: E731
    result = metric.compute(pair, points(px), points(near))
    assert result["repeatability"] == 1.0
    assert result["radius"] == pytest.approx(5 * unit) and result["radius_tosca"] == pytest.approx(5.0)
    assert metric.compute(pair, points(px), points(far))["repeatability"] == 0.0
    absolute = default_registry().create("metric", "repeatability", {"radius": 1.5, "radius_unit": "absolute"})
    result = absolute.compute(pair, points(px), points(far))
    assert result["repeatability"] == 0.0 and result["radius"] == 1.5
    assert result["radius_tosca"] == pytest.approx(1.5 / unit)


def test_area_weighted_spin_images_match_a_weighted_brute_force_reference():
    """``weighting="area"``: each vertex adds its weight; checked point by point with the support angle."""
    from shrecbench.plugins.spin_image import kernels
    from shrecbench.testing import icosphere

    sphere = icosphere(3)
    rng = np.random.default_rng(5)
    vertices = sphere.vertices * rng.uniform(0.95, 1.05, (sphere.n_vertices, 1))
    normals = ShapeContext(sphere.with_vertices(vertices)).vertex_normals
    weights = rng.uniform(0.2, 3.0, sphere.n_vertices)
    got = kernels.spin_images(vertices, normals, np.array([3, 200]), 0.1, 9, 60.0, budget=500, weights=weights)
    for row, centre in enumerate((3, 200)):
        expected = np.zeros((9, 9))
        p, n = vertices[centre], normals[centre]
        for x, nx, w in zip(vertices, normals, weights):
            if n @ nx < np.cos(np.radians(60.0)):
                continue
            beta = float(n @ (x - p))
            alpha = float(np.sqrt(max(np.sum((x - p) ** 2) - beta**2, 0.0)))
            i_real, j_real = (0.4 - beta) / 0.1, alpha / 0.1
            if not (0 <= i_real <= 8 and 0 <= j_real <= 8):
                continue
            i, j = int(np.floor(i_real)), int(np.floor(j_real))
            b, a = i_real - i, j_real - j
            for di, dj, share in ((0, 0, (1 - a) * (1 - b)), (0, 1, a * (1 - b)), (1, 0, (1 - a) * b), (1, 1, a * b)):
                if i + di < 9 and j + dj < 9:
                    expected[i + di, j + dj] += w * share
        np.testing.assert_allclose(got[row], expected, atol=1e-12)
    ones = kernels.spin_images(vertices, normals, np.array([3]), 0.1, 9, 60.0, weights=np.ones(sphere.n_vertices))
    np.testing.assert_array_equal(ones, kernels.spin_images(vertices, normals, np.array([3]), 0.1, 9, 60.0))


def test_area_weighted_spin_images_of_a_resampled_sphere_agree_without_normalization():
    """Raw counts halve with a fourfold coarser sampling; area weights (a uniformly resampled mesh's
    counts) do not: the images of icospheres 4 and 5 agree unnormalized."""
    from shrecbench.plugins.metrics.kernels import normalized_l2
    from shrecbench.testing import icosphere

    coarse, fine = icosphere(4), icosphere(5)
    unit = ShapeContext(coarse).length_unit
    distance = {}
    for weighting in ("count", "area"):
        si = default_registry().create("descriptor", "SI", {"weighting": weighting, "scene_resolution": 4.0})
        images = [si.describe(m, ShapeContext(m, length_unit=unit), np.array([int(np.argmax(m.vertices[:, 2]))]))
                  for m in (coarse, fine)]
        distance[weighting] = float(normalized_l2(images[0], images[1])[0])
    assert distance["area"] < 0.05
    assert distance["count"] > 0.4  # (4 - 1) / (4 + 1) = 0.6 for four times the vertices


def test_the_report_states_r_in_tosca_units_and_in_each_null_shapes_units():
    import pandas as pd

    from shrecbench.core.bench.report.content import radius_fact
    from shrecbench.core.bench.run.vocabulary import default_vocabulary

    rows = [("michael1", "radius", 5.135), ("michael1", "radius_tosca", 5.0), ("cat0", "radius", 4.995),
            ("cat0", "radius_tosca", 5.0), ("cat0", "repeatability", 0.9)]
    frame = pd.DataFrame([("repeatability", *r) for r in rows], columns=["metric", "null", "value", "score"])
    text = radius_fact(frame, default_vocabulary())
    assert text.startswith("R = 5 TOSCA units = ")
    assert "5.135 on michael1" in text and "4.995 on cat0" in text
    assert radius_fact(frame[frame["value"] == "repeatability"], default_vocabulary()) == ""


@pytest.mark.parametrize("scale", [1.0, 1e-7, 1e5])
@pytest.mark.parametrize("scheme", ["regions", "batched"])
def test_nearest_feature_labels_do_not_depend_on_the_units(scale, scheme):
    """Sources at 0 and 2 on a flat strip, a vertex at 1.001: the nearest is the second source at
    every scale (ties are judged relative to the shape's length unit, not to one mesh unit)."""
    import scipy.sparse as sp

    from shrecbench.plugins.metrics import voronoi_kernels as vk

    x = np.array([0.0, 1.001, 2.0]) * scale
    positions = np.column_stack([np.tile(x, 2), np.repeat([0.0, scale], 3), np.zeros(6)])  # a 2 x 3 strip
    faces = np.array([[0, 1, 4], [0, 4, 3], [1, 2, 5], [1, 5, 4]])
    sources = np.array([0, 2])

    def euclid(points, src, max_distance=None):  # flat and convex: geodesic = straight line
        d = np.linalg.norm(points[:, None] - points[np.asarray(src)][None], axis=2).min(axis=1)
        return np.where(d <= (np.inf if max_distance is None else max_distance), d, np.inf)

    if scheme == "regions":
        labels = vk.nearest_source_labels(positions, faces, sources, euclid(positions, sources),
                                          lambda v, f, src, r: euclid(v, src, r), length_scale=scale)
    else:
        i, j = np.array([0, 1, 3, 4, 0, 1, 2, 0, 1]), np.array([1, 2, 4, 5, 3, 4, 5, 4, 5])
        graph = sp.csr_matrix((np.linalg.norm(positions[i] - positions[j], axis=1), (i, j)), shape=(6, 6))
        labels = vk.nearest_source_labels_batched(positions, sources, euclid(positions, sources), graph,
                                                  lambda src, r: euclid(positions, src, r), length_scale=scale)
    assert labels[:3].tolist() == [0, 1, 1]
