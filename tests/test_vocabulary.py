"""No built-in plugin is named in ``shrecbench/core`` or ``shrecbench/cli``: the vocabulary comes from registrations.

The names come from the registry itself (every name the ``shrecbench`` distribution registers,
its methods, the factories' class names, the registered titles, the plugins' module names), so
the test cannot pass with an empty list. What counts as an occurrence:

* a dotted module name (``shrecbench.plugins.X``) anywhere in the source;
* a factory's class name as an identifier;
* any of the names as a whole word in a string literal or a comment (``-`` and ``_`` are part of
  a word; ``x.name``, an attribute of something else, is not the name). In a docstring or a
  comment, a word that is also an identifier of the same file's code refers to that code (a
  parameter ``scale``, ``np.random``) and is not counted.

The one exception: the protocols module declares the :class:`ShapePair` fields, whose names
(``scale``, a pair fact) the plugin layer owns.
"""

from __future__ import annotations

import io
import re
import tokenize
from dataclasses import dataclass, fields
from pathlib import Path

import pytest

from shrecbench.core.plugin.protocols import ShapePair
from shrecbench.core.plugin.registry import BUILTIN_DISTRIBUTION, Registry

ROOT = Path(__file__).resolve().parents[1]
SCANNED = [ROOT / "shrecbench" / "core", ROOT / "shrecbench" / "cli"]
PROTOCOLS = ROOT / "shrecbench" / "core" / "plugin" / "protocols.py"


@dataclass(frozen=True)
class Names:
    registered: frozenset[str]
    classes: frozenset[str]
    titles: frozenset[str]
    modules: frozenset[str]

    @property
    def words(self) -> frozenset[str]:
        return self.registered | self.classes | self.titles


def builtin_names(registry: Registry) -> Names:
    """Every name the built-in plugins register, with their factories' classes and their modules."""
    infos = [i for i in registry.infos() if i.distribution == BUILTIN_DISTRIBUTION]
    modules = set()
    for info in infos:
        for module in (info.module, getattr(info.factory, "__module__", "")):
            parts = module.split(".")
            modules.update(".".join(parts[:k]) for k in range(2, len(parts) + 1))
    return Names(
        frozenset({i.name for i in infos} | {i.method for i in infos}),
        frozenset(getattr(i.factory, "__name__", "") for i in infos) - {""},
        frozenset(getattr(i.facts, "title", "") for i in infos) - {""},
        frozenset(m for m in modules if m.startswith("shrecbench.plugins")),
    )


@pytest.fixture(scope="module")
def names() -> Names:
    return builtin_names(Registry.discover())


def _word(name: str) -> re.Pattern[str]:
    return re.compile(r"(?<![\w\-.])" + re.escape(name) + r"(?![\w\-])")


def _docstring_lines(tree_source: str) -> set[int]:
    """The first lines of the docstrings (module, class, function and attribute docstrings)."""
    import ast

    lines = set()
    for node in ast.walk(ast.parse(tree_source)):
        body = getattr(node, "body", None)
        if not isinstance(body, list):
            continue
        for statement in body:
            if isinstance(statement, ast.Expr) and isinstance(statement.value, ast.Constant) \
                    and isinstance(statement.value.value, str):
                lines.add(statement.lineno)
    return lines


def occurrences(source: str, names: Names, allowed: frozenset[str] = frozenset()) -> list[str]:
    """Where ``source`` names a built-in plugin: ``"line: what"`` for each occurrence."""
    found = [f"module {m}" for m in sorted(names.modules) if m in source]
    tokens = list(tokenize.generate_tokens(io.StringIO(source).readline))
    identifiers = {t.string for t in tokens if t.type == tokenize.NAME}
    docstrings = _docstring_lines(source)
    patterns = {n: _word(n) for n in names.words - allowed}
    for token in tokens:
        line = token.start[0]
        if token.type == tokenize.NAME and token.string in names.classes - allowed:
            found.append(f"{line}: identifier {token.string}")
        elif token.type in (tokenize.STRING, tokenize.COMMENT):
            prose = token.type == tokenize.COMMENT or line in docstrings
            for name, pattern in patterns.items():
                if pattern.search(token.string) and not (prose and name in identifiers):
                    found.append(f"{line}: {'prose' if prose else 'string'} {name!r}")
    return found


def test_the_names_come_from_every_kind_of_builtin_plugin(names):
    registry = Registry.discover()
    for kind in ("detector", "descriptor", "transformation", "metric"):
        builtin = {i.name for i in registry.infos(kind) if i.distribution == BUILTIN_DISTRIBUTION}
        assert builtin and builtin <= names.registered
    assert len(names.classes) >= 10 and len(names.titles) >= 9 and len(names.modules) >= 8


def source_files() -> list[Path]:
    return sorted(p for directory in SCANNED for p in directory.rglob("*.py"))


@pytest.mark.parametrize("path", source_files(), ids=lambda p: str(p.relative_to(ROOT)))
def test_core_and_cli_name_no_builtin_plugin(path, names):
    allowed = frozenset(f.name for f in fields(ShapePair)) if path == PROTOCOLS else frozenset()
    assert occurrences(path.read_text(), names, allowed) == []


def test_the_scan_catches_planted_occurrences(names):
    planted = {
        'if entry.klass == "scale":\n    pass\n': "string 'scale'",
        "MAIN = {'detector': 'repeatability'}\n": "string 'repeatability'",
        "from shrecbench.plugins.harris3d import Harris3D\n": "module shrecbench.plugins.harris3d",
        "x = Harris3D\n": "identifier Harris3D",
        "TITLES = ['Micro holes']\n": "string 'Micro holes'",
        "# run H1 first\nx = 1\n": "prose 'H1'",
        'def f():\n    """Ranks by descriptor-distance."""\n': "prose 'descriptor-distance'",
        'help_text = f"e.g. {x} or SI@fps:count=50"\n': "string 'SI'",
    }
    for source, expected in planted.items():
        found = occurrences(source, names)
        assert any(expected in f for f in found), (source, found)
    # what is not counted: another object's attribute, and prose about a name the file's code uses
    assert occurrences("import numpy as np\nrng = np.random.default_rng(0)\n", names) == []
    assert occurrences('def f(scale):\n    """Multiply by ``scale``."""\n    return scale\n', names) == []
    assert occurrences('def f(size):\n    """Multiply by ``scale``."""\n    return size\n', names) != []
