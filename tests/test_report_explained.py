"""The HTML report explains itself (issue 24, item 2): a heading naming the setting above each table,
a colour legend, winners captions that explain ``A/B``, ``≈`` and ``*``, and only the metrics the
run has in its header; and the legend is drawn, seen in a headless-Chromium screenshot."""

from __future__ import annotations

import re

import numpy as np
import pandas as pd
import pytest

from shrecbench.testing.browser import find_chromium, screenshot
from shrecbench.core.bench.report import content
from shrecbench.core.bench.report.html import render_html
from shrecbench.core.bench.run.vocabulary import default_vocabulary

CLASSES = ("isometry", "noise", "holes")


def frame_of(values: dict[str, float], kind: str = "detector", failed: dict[str, int] | None = None) -> pd.DataFrame:
    """Each setting's value (plus a little per-shape noise) on 3 nulls x 3 classes x strengths 1-2;
    ``failed[setting]`` of its first shapes failed."""
    metric = {"detector": "repeatability", "descriptor": "descriptor-distance"}[kind]
    rng = np.random.default_rng(0)
    rows = []
    for setting, value in values.items():
        for n, (null, klass, strength) in enumerate((f"n{j}", c, s) for j in range(3) for c in CLASSES for s in (1, 2)):
            bad = n < (failed or {}).get(setting, 0)
            common = {"shape": f"{null}.{klass}.{strength}", "null": null, "class": klass, "strength": strength,
                      "kind": kind, "method": setting.lower(), "setting": setting, "detector": "",
                      "n_points": 10, "status": "failed" if bad else "ok", "error": "RuntimeError: boom" if bad else ""}
            rows.append({**common, "metric": metric, "value": metric, "score": np.nan if bad else value + rng.normal(0, 0.01)})
            rows.append({**common, "metric": metric, "value": "radius", "score": np.nan if bad else 2.0})  # a raw value beside it
    return pd.DataFrame(rows)


RUN = {"methods": ["A", "B", "C"], "metrics": [{"name": "repeatability", "params": {}},
                                               {"name": "descriptor-distance", "params": {}}]}


@pytest.fixture(scope="module")
def page(tmp_path_factory):
    """A detector-only report: A clearly best, B and C equal (a tie), C incomplete."""
    frame = frame_of({"A": 0.9, "B": 0.5, "C": 0.5}, failed={"C": 2})
    figures = tmp_path_factory.mktemp("report") / "figures"
    figures.mkdir()
    report = content.build(frame, figures, None, RUN, renderings=False, n_boot=200, installed=default_vocabulary())
    text = render_html(report)
    (figures.parent / "report.html").write_text(text)
    return figures.parent / "report.html", text


def test_each_table_has_a_heading_naming_its_setting(page):
    _, text = page
    tables = re.findall(r'<figure class="table">(.*?)<table>', text, flags=re.S)
    assert tables[:3] == ["<h3>A</h3>", "<h3>B</h3>", "<h3>C</h3>"]
    assert "<h3>Winners</h3>" in text


def test_a_legend_says_what_the_colours_mean(page):
    _, text = page
    assert text.count('<p class="legend">') == 1  # one section: feature detection
    legend = text.split('<p class="legend">', 1)[1].split("</p>", 1)[0]
    assert "worst" in legend and "best" in legend and "higher is better" in legend and "95% interval" in legend


def test_the_winners_caption_explains_ties_equal_values_and_incomplete_marks(page):
    _, text = page
    winners = text.split("<h3>Winners</h3>", 1)[1]
    caption = winners.split("<figcaption>", 1)[1].split("</figcaption>", 1)[0]
    assert "A/B: A and B are equal at the 2 decimals shown" in caption
    assert "\u2248" in caption and "not significant" in caption
    assert "* after a name: that setting failed on some shapes" in caption
    assert "* incomplete (failed on some shapes): C." in caption


def test_the_marks_the_caption_explains_are_the_ones_the_cells_use(tmp_path):
    a = frame_of({"A": 0.9})
    b = a.assign(setting="B", method="b")  # equal on every shape: A/B
    c = frame_of({"C": 0.9}, failed={"C": 2})  # just below, noisy, incomplete: a tie with A/B
    c["score"] += np.random.default_rng(1).normal(0, 0.03, len(c)) - 0.002
    report = content.build(pd.concat([a, b, c], ignore_index=True), tmp_path, None, RUN, renderings=False, n_boot=200, installed=default_vocabulary())
    cells = set(report.sections[0].winners.frame.to_numpy().ravel())
    assert any("A/B" in cell for cell in cells), cells
    assert any("\u2248" in cell and "C*" in cell for cell in cells), cells


def test_the_header_lists_only_the_metrics_the_run_has(page):
    _, text = page
    facts = text.split('<dl class="facts">', 1)[1].split("</dl>", 1)[0]
    metrics = facts.split("<dt>Metrics</dt><dd>", 1)[1].split("</dd>", 1)[0]
    assert metrics.startswith("repeatability") and "descriptor-distance" not in metrics and "radius" not in metrics


def test_compare_names_only_the_metrics_a_setting_has():
    from shrecbench.core.bench.report.confidence import compare_settings
    from shrecbench.core.bench.run.vocabulary import default_vocabulary
    from shrecbench.core.errors import ParameterError

    with pytest.raises(ParameterError, match=r"has no values of metric 'descriptor-distance'; it has: repeatability$"):
        compare_settings(frame_of({"A": 0.9, "B": 0.5}), "A", "B", metric="descriptor-distance", n_boot=50,
                         vocab=default_vocabulary())


@pytest.mark.skipif(find_chromium() is None,
                    reason="no Chromium (scripts/setup.sh installs the apt package 'chromium'; not root and no sudo?)")
def test_the_legend_is_drawn_red_to_green_in_headless_chromium(page, tmp_path):
    from matplotlib.image import imread

    path, _ = page
    shot = tmp_path / "shot.png"
    screenshot(path, shot)
    image = (imread(shot)[..., :3] * 255).astype(int)
    red, green = np.array([237, 209, 209]), np.array([209, 237, 209])  # hsl(0/120, 60%, 88%), the scale's ends
    # the legend's scale: a row where a run of pixels goes from the red end to the green end, many colours between
    best = 0
    for row in image:
        pale = (row.min(axis=1) > 195) & (np.ptp(row, axis=1) > 8)
        near_red = np.abs(row - red).max(axis=1) <= 6
        near_green = np.abs(row - green).max(axis=1) <= 6
        if near_red.any() and near_green.any():
            left, right = np.argmax(near_red), len(row) - 1 - np.argmax(near_green[::-1])
            if right > left and pale[left:right + 1].mean() > 0.95:
                best = max(best, len(np.unique(row[left:right + 1], axis=0)))
    assert best > 40, best  # a gradient (table cells are flat colours)
