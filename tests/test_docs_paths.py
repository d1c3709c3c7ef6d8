"""Every module path the documentation names exists: ``shrecbench/...`` (and ``tests/``, ``benchmarks/``,
...) files and folders, from the checkout or from the document's folder (a contrib package's README),
and dotted ``shrecbench.core...`` names (a module, or a module and the names defined in it)."""

from __future__ import annotations

import importlib
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = sorted([ROOT / "README.md", ROOT / "CHANGELOG.md", *(ROOT / "docs").rglob("*.md"), *(ROOT / "plugins_contrib").rglob("README.md")])

FILE = re.compile(r"(?<![\w./-])((?:shrecbench|plugins_contrib|tests|benchmarks|scripts)/[\w./-]*[\w/])")
DOTTED = re.compile(r"(?<![\w.])(shrecbench\.(?:core|plugins|cli|testing)(?:\.\w+)*)")


def named_paths(text: str) -> set[str]:
    return {m.rstrip("/.") for m in FILE.findall(text) if "..." not in m and "*" not in m}


def named_modules(text: str) -> set[str]:
    return set(DOTTED.findall(text))


def resolves(dotted: str) -> bool:
    """Whether ``dotted`` is a module, or a module followed by attributes defined in it."""
    parts = dotted.split(".")
    for cut in range(len(parts), 0, -1):
        try:
            target = importlib.import_module(".".join(parts[:cut]))
        except ImportError:
            continue
        for name in parts[cut:]:
            if not hasattr(target, name):
                return False
            target = getattr(target, name)
        return True
    return False


@pytest.mark.parametrize("doc", DOCS, ids=lambda p: str(p.relative_to(ROOT)))
def test_paths_named_in_the_docs_exist(doc: Path) -> None:
    text = doc.read_text()
    missing = sorted(p for p in named_paths(text) if not (ROOT / p).exists() and not (doc.parent / p).exists())
    unresolved = sorted(m for m in named_modules(text) if not resolves(m))
    where = doc.relative_to(ROOT)
    assert missing == [] and unresolved == [], f"{where}: no such file {missing}, no such module {unresolved}"


def test_the_scan_finds_paths_and_catches_a_wrong_one() -> None:
    text = ("Code: `shrecbench/plugins/harris3d/` and `shrecbench/core/geometry/basic.py`; "
            "`shrecbench.core.geometry.files.slug`, `shrecbench.core.nowhere`, `shrecbench/core/gone.py`.")
    assert named_paths(text) == {"shrecbench/plugins/harris3d", "shrecbench/core/geometry/basic.py",
                                 "shrecbench/core/gone.py"}
    assert not (ROOT / "shrecbench/core/gone.py").exists() and (ROOT / "shrecbench/plugins/harris3d").is_dir()
    assert resolves("shrecbench.core.geometry.files.slug") and not resolves("shrecbench.core.nowhere")
    assert not resolves("shrecbench.core.geometry.files.no_such_function")
