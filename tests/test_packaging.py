"""The package's metadata agrees with itself: licence, citation, changelog, typing marker, lint set-up."""

from __future__ import annotations

import re
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())


def test_the_license_file_is_the_declared_spdx_licence():
    assert PROJECT["project"]["license"] == "MIT" and PROJECT["project"]["license-files"] == ["LICENSE"]
    text = (ROOT / "LICENSE").read_text()
    assert text.startswith("MIT License\n") and "Permission is hereby granted, free of charge" in text
    assert not [c for c in PROJECT["project"]["classifiers"] if c.startswith("License ::")]  # SPDX only (PEP 639)


@pytest.mark.parametrize("package", sorted(p.name for p in (ROOT / "plugins_contrib").iterdir() if (p / "pyproject.toml").exists()))
def test_each_contrib_package_ships_its_declared_licence(package):
    project = tomllib.loads((ROOT / "plugins_contrib" / package / "pyproject.toml").read_text())["project"]
    assert project["license"] == "MIT" and project["license-files"] == ["LICENSE"]
    assert (ROOT / "plugins_contrib" / package / "LICENSE").read_text() == (ROOT / "LICENSE").read_text()


def test_citation_cites_this_version_and_the_shrec10_paper():
    text = (ROOT / "CITATION.cff").read_text()
    assert re.search(r"^cff-version: 1\.2\.0$", text, re.M)
    assert re.search(rf"^version: {re.escape(PROJECT['project']['version'])}$", text, re.M)
    preferred = text[text.index("preferred-citation:"):]
    assert "title: \"SHREC'10 Track: Feature Detection and Description\"" in preferred
    assert re.search(r"^  year: 2010$", preferred, re.M) and "family-names: Bronstein" in preferred


def test_changelog_has_this_version():
    version = PROJECT["project"]["version"]
    headings = re.findall(r"^## \[([^\]]+)\]", (ROOT / "CHANGELOG.md").read_text(), re.M)
    assert version in headings


def test_the_package_ships_its_typing_marker():
    assert (ROOT / "shrecbench" / "py.typed").is_file()
    assert "py.typed" in PROJECT["tool"]["setuptools"]["package-data"]["shrecbench"]


def test_ruff_is_configured_installed_for_tests_and_run_by_ci():
    lint = PROJECT["tool"]["ruff"]["lint"]
    assert {"E4", "E7", "E9", "F"} <= set(lint["select"]) and not [r for r in lint["select"] if r.startswith("I")]
    assert any(d.startswith("ruff") for d in PROJECT["project"]["optional-dependencies"]["test"])
    ci = (ROOT / ".ci" / "run").read_text()
    assert ci.index("ruff check .") < ci.index("-m pytest")
