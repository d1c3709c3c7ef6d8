"""Reports: the paper's table layout, winners, Markdown and HTML, and the HTML in a real browser."""

from __future__ import annotations


import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner

from shrecbench.testing.browser import find_chromium, screenshot
from shrecbench.cli import main
from shrecbench.core import Correspondence, Mesh
from shrecbench.core.bench.data.dataset import DatasetWriter
from shrecbench.core.bench.report import tables
from shrecbench.core.bench.report.html import build_report
from shrecbench.testing import icosphere
from shrecbench.core.bench.run.vocabulary import default_vocabulary

CLASSES = ("isometry", "topology", "holes", "microholes", "scale", "localscale", "sampling", "noise", "shotnoise")
"""The built-in transformation classes, in the order they register (the paper's)."""
METRIC = {"detector": "repeatability", "descriptor": "descriptor-distance"}

# Table 1 of the paper (HK1), column "1": one value per class, and its Average row
TABLE1_COLUMN1 = [98.08, 97.44, 91.48, 98.08, 99.36, 98.08, 97.05, 95.30, 98.08]
TABLE1_AVERAGE1 = 96.99


def frame_of(values: dict, setting: str = "A", kind: str = "detector", nulls=("n1",), points: int = 10) -> pd.DataFrame:
    """A tidy frame with ``values[(class, strength)]`` (one per null, or a list with one per null)."""
    metric = METRIC[kind]
    rows = []
    for (klass, strength), value in values.items():
        per_null = value if isinstance(value, (list, tuple)) else [value] * len(nulls)
        for null, v in zip(nulls, per_null):
            rows.append({"shape": f"{null}.{klass}.{strength}", "null": null, "class": klass, "strength": strength,
                         "kind": kind, "method": setting.lower(), "setting": setting, "detector": "",
                         "metric": metric, "value": metric, "score": v, "n_points": points, "status": "ok", "error": ""})
    return pd.DataFrame(rows)


def test_the_average_row_is_the_mean_of_the_classes_as_in_the_papers_table_1():
    frame = frame_of({(c, 1): v / 100 for c, v in zip(CLASSES, TABLE1_COLUMN1)})
    table = tables.paper_table(frame, "A", vocab=default_vocabulary())
    assert list(table.columns) == ["1", "\u22642", "\u22643", "\u22644", "\u22645"]
    assert list(table.index) == ["Isometry", "Topology", "Holes", "Micro holes", "Scale", "Local scale", "Sampling",
                                 "Noise", "Shot noise", "Average"]
    assert round(table.loc["Average", "1"], 2) == TABLE1_AVERAGE1
    assert table.loc["Holes", "1"] == pytest.approx(91.48)


def test_columns_are_cumulative_over_strengths_and_average_over_null_shapes():
    values = {("noise", s): [0.1 * s, 0.1 * s + 0.2] for s in range(1, 6)}  # two nulls, 0.2 apart
    table = tables.paper_table(frame_of(values, nulls=("n1", "n2")), "A", vocab=default_vocabulary())
    for s, column in zip(range(1, 6), table.columns):
        expected = np.mean([0.1 * k + d for k in range(1, s + 1) for d in (0, 0.2)]) * 100
        assert table.loc["Noise", column] == pytest.approx(expected)
    assert np.isnan(table.loc["Isometry", "1"])
    assert table.loc["Average", "\u22645"] == pytest.approx(table.loc["Noise", "\u22645"])  # the only class


def test_descriptor_tables_are_not_scaled_and_winners_take_the_lowest():
    a = frame_of({("scale", 1): 0.05, ("noise", 1): 0.20}, setting="DHK1", kind="descriptor")
    b = frame_of({("scale", 1): 0.04, ("noise", 1): 0.2004}, setting="DHK2", kind="descriptor")
    frame = pd.concat([a, b], ignore_index=True)
    assert tables.paper_table(frame, "DHK1", vocab=default_vocabulary()).loc["Scale", "1"] == pytest.approx(0.05)
    winners = tables.winners_table(frame, ["DHK1", "DHK2"], vocab=default_vocabulary())
    assert winners.loc["Scale", "1"] == "DHK2"
    assert winners.loc["Noise", "1"] == "DHK1/DHK2"  # equal at the two decimals shown
    assert winners.loc["Isometry", "1"] == ""


def test_detector_winners_take_the_highest_and_captions_give_the_point_count():
    a = frame_of({("isometry", 1): 0.9, ("holes", 1): 0.5}, setting="H1", points=303)
    b = frame_of({("isometry", 1): 0.8, ("holes", 1): 0.7}, setting="HK2", points=9)
    frame = pd.concat([a, b], ignore_index=True)
    winners = tables.winners_table(frame, ["H1", "HK2"], vocab=default_vocabulary())
    assert winners.loc["Isometry", "1"] == "H1" and winners.loc["Holes", "1"] == "HK2"
    assert winners.loc["Average", "1"] == "HK2"  # (0.8 + 0.7) / 2 > (0.9 + 0.5) / 2
    assert tables.caption(frame, "H1", 3, vocab=default_vocabulary()).endswith("Average number of detected points: 303.")
    assert tables.caption(frame, "H1", 3, vocab=default_vocabulary()).startswith("Table 3: Repeatability of H1 (h1)")


def test_markdown_table_has_the_papers_columns():
    frame = frame_of({("isometry", 1): 0.98, ("isometry", 2): 0.99})
    text = tables.markdown_table(tables.paper_table(frame, "A", vocab=default_vocabulary()))
    lines = text.splitlines()
    assert lines[0] == "| Transform. | 1 | \u22642 | \u22643 | \u22644 | \u22645 |"
    assert lines[2] == "| Isometry | 98.00 | 98.50 |  |  |  |"  # strengths 3-5 not run: blank (issue 21, 9)
    assert lines[-1].startswith("| **Average** | 98.00 |")


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    """A small real run: a sphere, its rotated, scaled and noisy copies, two detectors and a descriptor."""
    root = tmp_path_factory.mktemp("report")
    writer = DatasetWriter(root / "data", seed=0, generator={"name": "tests"})
    sphere = icosphere(3, radius=20.0)
    writer.add_null(Mesh(sphere.vertices, sphere.faces, name="ball"))
    rng = np.random.default_rng(0)
    for klass in ("isometry", "scale", "noise"):
        for s in (1, 2, 3):
            v = sphere.vertices * (1 + 0.25 * s if klass == "scale" else 1.0)
            if klass == "noise":
                v = v + rng.normal(scale=0.15 * s, size=v.shape)
            writer.add_shape("ball", klass, s, sphere.with_vertices(v), Correspondence.identity(sphere.n_vertices), s,
                             {}, {}, {"scale": 1 + 0.25 * s} if klass == "scale" else {})
    out = root / "out"
    result = CliRunner().invoke(main, ["evaluate", "-d", "fps:count=20", "-d", "random:count=20,weighting=vertex",
                                       "-D", "SI@fps:count=20", "--data", str(root / "data"), "-o", str(out),
                                       "--no-progress", "--no-cache"])  # measured here, not reused from a cache
    assert result.exit_code == 0, result.output
    assert "fps:count=20" in result.output and "repeatability" in result.output
    return out


def test_report_writes_markdown_html_and_figures(results):
    result = CliRunner().invoke(main, ["report", str(results)])
    assert result.exit_code == 0, result.output
    md = (results / "report" / "report.md").read_text()
    page = (results / "report" / "report.html").read_text()
    # 3 settings + the detectors' winners, and SI again ranked by the matching metric (every metric its tables)
    assert md.count("| Transform. | 1 | \u22642 | \u22643 | \u22644 | \u22645 |") == 3 + 1 + 1
    assert "Table 1: Repeatability of fps:count=20 (fps), in percent. Average number of detected points: 20." in md
    assert "Robustness of SI@fps:count=20 (SI) based on features detected by fps:count=20" in md
    figures = sorted(p.name for p in (results / "report" / "figures").glob("*.png"))
    assert "detectors-by-strength.png" in figures and "descriptors-by-strength.png" in figures
    assert "descriptors-descriptor-matching-by-strength.png" in figures
    assert "Matching of SI@fps:count=20" in md
    assert any(name.startswith("points-fps_count=20") for name in figures)
    for name in figures:
        assert f"figures/{name}" in page
    assert page.count("<table>") == 3 + 1 + 1 + 1  # as the Markdown (one descriptor: no winners), and the costs
    # the cost table: per setting, its 9 finished shapes, median and p90 seconds, and the workers' measured peak memory
    units = pd.read_csv(results / "results.csv").drop_duplicates(["shape", "setting"])
    assert (units["peak_rss_mib"] > 10).all()  # a Python process with numpy holds more than 10 MiB
    costs = md.split("## Costs", 1)[1]
    assert "| setting | shapes | median s | p90 s | peak memory (MiB) |" in costs
    row = next(line for line in costs.splitlines() if line.startswith("| fps:count=20 |"))
    fps = units[units["setting"] == "fps:count=20"]
    assert row.split("|")[2].strip() == "9" and row.split("|")[3].strip() == f"{np.percentile(fps['seconds'], 50):.3g}"
    assert row.split("|")[5].strip() == f"{fps['peak_rss_mib'].max():.0f}"
    assert "<h2>Costs</h2>" in page and "wall seconds" in page


@pytest.mark.slow
@pytest.mark.skipif(find_chromium() is None, reason="no Chromium to open the report in")
def test_the_html_report_renders_in_headless_chromium(results):
    from matplotlib.image import imread

    build_report(results, installed=default_vocabulary())
    page = results / "report" / "report.html"
    shot = results / "report" / "screenshot.png"
    screenshot(page, shot, 1280, 2600)
    image = imread(shot)[..., :3]
    assert image.shape[:2] == (2600, 1280)
    ink = (image.mean(axis=2) < 0.5).mean()  # dark pixels: text, table rules, shapes
    colours = len(np.unique((image * 255).astype(np.uint8).reshape(-1, 3), axis=0))
    assert ink > 0.005 and colours > 200, (ink, colours)  # a page was drawn, with text and pictures
    top = image[:200].mean(axis=2)
    assert (top < 0.5).any()  # the title is at the top


def test_every_metric_scoring_a_kind_gets_its_own_ranked_tables(tmp_path):
    """Descriptor tables rank the normalized distance (lower is better, as the paper) and, beside them,
    the matching AUC (higher is better): on the same shapes A wins the first and B the second."""
    from shrecbench.core.bench.report import content

    def both(setting, distance, auc):
        frame = frame_of({("noise", 1): distance, ("scale", 1): distance}, setting=setting, kind="descriptor",
                         nulls=("n1", "n2", "n3"))
        matching = frame.assign(metric="descriptor-matching", value="descriptor-matching", score=auc)
        return pd.concat([frame, matching], ignore_index=True)

    frame = pd.concat([both("A", 0.05, 0.30), both("B", 0.25, 0.90)], ignore_index=True)
    report = content.build(frame, tmp_path / "figures", renderings=False, n_boot=200, installed=default_vocabulary())
    sections = [s for s in report.sections if s.kind == "descriptor"]
    assert [s.title for s in sections] == ["Feature description", "Feature description: descriptor matching"]
    first, second = (s.winners.frame for s in sections)
    assert first.loc["Noise", "1"] == "A" and second.loc["Noise", "1"] == "B"
    assert second.loc["Average", "1"] == "B"
    assert sections[1].tables[0].frame.loc["Noise", "1"] == pytest.approx(0.30)  # A, plain display: not scaled
    assert sections[1].tables[0].higher_is_better and not sections[0].tables[0].higher_is_better
    assert (tmp_path / "figures" / "descriptors-descriptor-matching-by-strength.png").exists()
