"""The report's 3D view of detected points: which points repeat (checked against distances computed here),
the records read as untrusted input, the page (no network script, the face limit, the legend), and the
view drawn by headless Chromium."""

from __future__ import annotations

import json
import re
import shutil

import numpy as np
import pandas as pd
import pytest
from scipy.spatial import cKDTree

import shrecbench
from shrecbench.testing.browser import find_chromium, screenshot
from shrecbench.core import Correspondence, Mesh, Param, hookimpl
from shrecbench.core.bench.data.dataset import Dataset, DatasetWriter
from shrecbench.core.bench.report import pointview, view3d
from shrecbench.core.bench.report.html import build_report
from shrecbench.core.bench.run import store as store_module
from shrecbench.core.bench.run.store import ResultsStore, record_digest
from shrecbench.core.bench.run.vocabulary import default_vocabulary
from shrecbench.core.bench.workers import inprocess
from shrecbench.testing import icosphere

RADIUS = 20.0
COUNT = 12


class Top:
    """The ``count`` highest vertices: the same indices on every copy of the sphere."""

    def __init__(self, count: int = COUNT):
        self.count = count

    def detect(self, mesh, ctx):
        return np.argsort(mesh.vertices[:, 2], kind="stable")[-self.count:]


class TopPlugin:
    @hookimpl
    def shrecbench_register_detectors(self, register):
        register("view-top", Top, version="1", summary="highest vertices", params=[Param("count", "points", low=1)])


def antipodes(vertices: np.ndarray) -> np.ndarray:
    distance, index = cKDTree(vertices).query(-vertices)
    assert distance.max() < 1e-9  # the icosphere is centrally symmetric
    return index


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    """A sphere; an identical copy (isometry 1); the same with every vertex's ground truth its antipode
    (isometry 2); the same with the highest vertex in a hole (noise 1). Evaluated with the top points."""
    root = tmp_path_factory.mktemp("view3d")
    sphere = icosphere(3, radius=RADIUS)
    writer = DatasetWriter(root / "data", seed=0, generator={"name": "tests"})
    writer.add_null(Mesh(sphere.vertices, sphere.faces, name="ball"))
    n = sphere.n_vertices
    far = antipodes(sphere.vertices)
    top = int(np.argmax(sphere.vertices[:, 2]))
    holed = np.arange(n)
    holed[top] = -1
    for klass, strength, corr in (("isometry", 1, Correspondence.identity(n)), ("isometry", 2, Correspondence(far, far)),
                                  ("noise", 1, Correspondence(holed, holed))):
        writer.add_shape("ball", klass, strength, sphere.with_vertices(sphere.vertices.copy()), corr, strength, {}, {}, {})
    out = root / "out"
    try:
        shrecbench.evaluate(detectors=["view-top"], data=root / "data", out=out, plugins=[TopPlugin()],
                            metrics=["repeatability"], progress=False)
    finally:
        for name in inprocess.names():
            inprocess.remove(name)
    return out


def views_of(results, choice, **options):
    store = ResultsStore(results)
    run = store.read_run()
    frame = pd.read_csv(results / "results.csv")
    return pointview.view_data(frame, store, run, Dataset.open(run["dataset"]), default_vocabulary(), choice, **options)


def expected_flags(mine: np.ndarray, others_on_mine: np.ndarray, radius: float) -> np.ndarray:
    """1 where a point of the other shape (mapped here) is at the same place, 0 where none is within ``radius``
    in space (so none within ``radius`` geodesically); the cases of this test are all one or the other."""
    distance = cKDTree(others_on_mine).query(mine)[0]
    assert ((distance < 1e-9) | (distance > radius)).all()
    return (distance < 1e-9).astype(np.int8)


def test_the_flags_are_those_of_the_distances(results):
    sphere = icosphere(3, radius=RADIUS)
    v = sphere.vertices
    area = np.linalg.norm(np.cross(v[sphere.faces[:, 1]] - v[sphere.faces[:, 0]],
                                   v[sphere.faces[:, 2]] - v[sphere.faces[:, 0]]), axis=1).sum() / 2
    radius = 5 * np.sqrt(area) / 140  # R = 5 TOSCA units of sqrt(area) / 140 (docs/units.md)
    top = np.argsort(v[:, 2], kind="stable")[-COUNT:]
    far = antipodes(v)

    (same,) = views_of(results, "isometry:1")
    points = same.settings[0]
    assert same.entry.id == "ball.isometry.1" and points.metric == "repeatability"
    assert sorted(points.null_points) == sorted(points.shape_points) == sorted(top)
    assert (points.null_flags == 1).all() and (points.shape_flags == 1).all()  # an identical copy: all repeated

    (moved,) = views_of(results, "isometry:2")
    points = moved.settings[0]
    # Y's points, taken to X by the ground truth, sit at the antipodes of X's points: none within R
    np.testing.assert_array_equal(points.shape_flags, expected_flags(v[far[points.shape_points]], v[top], radius))
    np.testing.assert_array_equal(points.null_flags, expected_flags(v[points.null_points], v[far[top]], radius))
    assert (points.null_flags == 0).all() and (points.shape_flags == 0).all()

    (holed,) = views_of(results, "noise")  # the class's middle (only) strength
    points = holed.settings[0]
    hole = int(np.argmax(v[:, 2]))
    assert points.null_flags[points.null_points == hole].tolist() == [-1]  # no counterpart: left out
    assert points.shape_flags[points.shape_points == hole].tolist() == [-1]
    assert (points.null_flags[points.null_points != hole] == 1).all()


def test_the_flags_agree_with_the_metrics_score(results):
    frame = pd.read_csv(results / "results.csv")
    for choice in ("isometry:1", "isometry:2", "noise:1"):
        (view,) = views_of(results, choice)
        flags = view.settings[0].shape_flags
        score = frame[(frame["shape"] == view.entry.id) & (frame["metric"] == "repeatability") &
                      (frame["value"] == "repeatability_shape_to_null")]["score"]
        assert score.iloc[0] == pytest.approx((flags == 1).sum() / (flags >= 0).sum())


def test_the_default_shape_is_the_first_class_at_the_middle_strength():
    units = pd.DataFrame({"shape": [f"n.{c}.{s}" for c, s in (("noise", 1), ("noise", 2), ("noise", 4), ("isometry", 5))],
                          "null": "n", "class": ["noise", "noise", "noise", "isometry"], "strength": [1, 2, 4, 5],
                          "setting": "A"})
    vocab = default_vocabulary()
    assert pointview.choose_shape(units, "n", None, vocab) == "n.isometry.5"  # isometry registers before noise
    assert pointview.choose_shape(units, "n", "noise", vocab) == "n.noise.2"  # 1, 2, 4: the middle one
    assert pointview.choose_shape(units, "n", "noise:4", vocab) == "n.noise.4"
    assert pointview.choose_shape(units, "n", "noise:3", vocab) is None
    full = pd.DataFrame({"shape": [f"n.noise.{s}" for s in range(1, 6)], "null": "n", "class": "noise",
                         "strength": range(1, 6), "setting": "A"})
    assert pointview.choose_shape(full, "n", None, vocab) == "n.noise.3"
    with pytest.raises(shrecbench.core.errors.ParameterError):
        pointview.parse_choice("noise:three")


def rewrite(path, change):
    record = json.loads(path.read_text())
    record.pop("digest")
    change(record)
    record["digest"] = record_digest(json.loads(json.dumps(record, sort_keys=True)))
    path.write_text(json.dumps(record, sort_keys=True))


def test_records_are_read_as_untrusted_input(results, tmp_path, monkeypatch, caplog):
    copy = tmp_path / "out"
    shutil.copytree(results, copy)
    (unit,) = (copy / "units" / "ball.isometry.1").glob("*.json")
    rewrite(unit, lambda r: r["repeated"].update(null_points=[10**9]))  # digest right, index out of the mesh
    assert views_of(copy, "isometry:1") == []
    assert "outside the mesh" in caplog.text
    rewrite(unit, lambda r: r["repeated"].update(null_points=r["points"], shape=[5] * len(r["points"])))
    assert views_of(copy, "isometry:1") == [] and "one of -1, 0, 1 per point" in caplog.text
    (other,) = (copy / "units" / "ball.isometry.2").glob("*.json")
    monkeypatch.setattr(store_module, "UNIT_MAX_BYTES", 100)
    monkeypatch.setattr(ResultsStore.stored_unit, "__defaults__", (100,))
    assert views_of(copy, "isometry:2") == [] and "over 100" in caplog.text
    monkeypatch.undo()
    outside = tmp_path / "elsewhere.json"
    other.rename(outside)
    other.symlink_to(outside)
    assert views_of(copy, "isometry:2") == [] and "leads out of the results directory" in caplog.text


def test_a_unit_without_flags_is_shown_as_such(results, tmp_path):
    copy = tmp_path / "out"
    shutil.copytree(results, copy)
    (unit,) = (copy / "units" / "ball.isometry.1").glob("*.json")
    rewrite(unit, lambda r: r.update(repeated=None))  # a record written before the flags were stored
    (view,) = views_of(copy, "isometry:1")
    assert view.settings[0].shape_flags is None and len(view.settings[0].shape_points) == COUNT
    assert [flag for flag, _ in view3d.groups(None, COUNT)] == [view3d.NO_FLAGS]


def test_the_page_embeds_plotly_limits_the_faces_and_has_the_legend(results, tmp_path):
    paths = build_report(results, tmp_path / "report", n_boot=50, view_shape="isometry:2", view_faces=300, installed=default_vocabulary())
    page = paths["html"].read_text()
    assert not re.search(r"<script[^>]*\bsrc\s*=", page, re.IGNORECASE)  # no script from anywhere: plotly.js is inline
    assert page.count("Plotly.newPlot(") == 1 and "view-top: not repeated" in page
    assert "at most 300 faces" in page
    (view,) = views_of(results, "isometry:2")
    fig = view3d.figure(view, max_faces=300)
    meshes = [t for t in fig.data if t.type == "mesh3d"]
    assert len(meshes) == 2 and all(0 < len(t.i) <= 300 for t in meshes)  # 1,280 faces decimated for display
    legend = {t.name for t in fig.data if t.type == "scatter3d" and t.showlegend is not False}
    assert legend == {"view-top: not repeated"}
    markdown = paths["markdown"].read_text()
    assert "## Detected points in 3D" in markdown and "figures/view3d-ball.png" in markdown
    from matplotlib.image import imread

    picture = imread(tmp_path / "report" / "figures" / "view3d-ball.png")[..., :3]
    red = np.abs(picture - np.array([0xD5, 0x5E, 0x00]) / 255).max(axis=2) < 0.05  # "not repeated" points
    green = np.abs(picture - np.array([0x00, 0x9E, 0x73]) / 255).max(axis=2) < 0.05
    assert red.sum() > 50 and green.sum() == 0


def view_box(image: np.ndarray) -> tuple[slice, slice]:
    """The inside of the 3D view's frame (its border colour #0969da) in a screenshot."""
    frame = np.abs(image - np.array([0x09, 0x69, 0xDA]) / 255).max(axis=2) < 0.02
    rows, columns = np.flatnonzero(frame.any(axis=1)), np.flatnonzero(frame.any(axis=0))
    assert rows.size and columns.size, "no 3D view frame in the screenshot"
    return slice(rows.min() + 3, rows.max() - 2), slice(columns.min() + 3, columns.max() - 2)


@pytest.mark.slow
@pytest.mark.skipif(find_chromium() is None, reason="no Chromium to open the report in")
def test_the_3d_view_is_drawn_in_headless_chromium(results, tmp_path):
    from matplotlib.image import imread

    paths = build_report(results, tmp_path / "report", n_boot=50, view_shape="isometry:1", installed=default_vocabulary())
    shot = tmp_path / "shot.png"
    screenshot(paths["html"], shot, 1280, 2400, timeout=180)
    image = imread(shot)[..., :3]
    rows, columns = view_box(image)
    inside = image[rows, columns]
    assert inside.shape[0] > 400  # the figure's 520 pixels, less its heading
    scenes = inside[:, : inside.shape[1] * 3 // 4]  # the two scenes (the legend is on the right)
    assert scenes.std() > 0.1  # not blank: a shaded mesh on white
    mesh = (scenes[..., 2] - scenes[..., 0] > 0.06) & (scenes.mean(axis=2) < 0.9)  # bluish grey, shaded
    green = np.abs(scenes - np.array([0x00, 0x9E, 0x73]) / 255).max(axis=2) < 0.08  # repeated points
    assert mesh.mean() > 0.05 and green.sum() > 20, (mesh.mean(), green.sum())


def test_repeated_after_compute_reuses_its_balls(monkeypatch):
    from shrecbench.core import MethodOutput, ShapeContext, ShapePair
    from shrecbench.plugins.metrics import repeatability

    sphere = icosphere(3, radius=RADIUS)
    null, shape = ShapeContext(sphere), ShapeContext(sphere.with_vertices(sphere.vertices.copy()))
    pair = ShapePair(null, shape, Correspondence.identity(sphere.n_vertices))
    top = np.argsort(sphere.vertices[:, 2], kind="stable")[-COUNT:]
    px, py = MethodOutput(points=top[::-1].copy()), MethodOutput(points=top[:6].copy())  # any order, a subset
    calls = []
    real = repeatability.within_radius
    monkeypatch.setattr(repeatability, "within_radius", lambda *a, **k: calls.append(1) or real(*a, **k))
    metric = repeatability.Repeatability(radius=5.0, radius_fraction=None, ball="null")
    values = metric.compute(pair, px, py)
    null_flags, shape_flags = metric.repeated(pair, px, py)
    assert len(calls) == 1  # the balls of compute, not a second time
    assert (shape_flags == 1).all()  # each of Y's points is one of X's
    # X's points repeat where one of Y's six is at the same vertex, or (geodesically) within R of it
    assert (null_flags[np.isin(px.points, py.points)] == 1).all()
    assert values["repeatability_null_to_shape"] == pytest.approx((null_flags == 1).mean())
    fresh = repeatability.Repeatability(radius=5.0, radius_fraction=None, ball="null").repeated(pair, px, py)  # without compute first
    assert [f.tolist() for f in fresh] == [null_flags.tolist(), shape_flags.tolist()] and len(calls) == 2
