"""The published SHREC'10 results, shipped with the package, and how the paper pairs its settings.

* ``data/shrec10-tables.csv``: every value of the paper's Tables 1-8 (repeatability, percent)
  and 10-15 (descriptor distance), 700 rows ``table, setting, metric, class, strength, value``;
  ``strength`` ``s`` is the paper's column ``<=s`` (cumulative), ``class`` is the lower-case
  row title (``micro holes``, ``average``).
* ``data/shrec10-winners.csv``: Tables 9 and 16 (the winning setting per cell), transcribed from
  the paper, 100 rows ``table, kind, class, strength, winner``.

The 14 settings are run as the paper ran them: the detectors HK1, HK2, H1-H3, SP1-SP3; SHK1 on
HK1's points and SHK2 on HK2's (their registered detectors); SI on SP2's points, as the caption
of Table 12 says (Section 5 names SP1, but Table 12's average of 205 points is SP2's, Table 7);
DHK1-DHK3 dense.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache
from importlib import resources

import pandas as pd

from shrecbench.core.bench.dataset import CLASS_TITLES, CLASSES
from shrecbench.core.errors import ParameterError
from shrecbench.core.bench.report.tables import AVERAGE, STRENGTH_COLUMNS

TABLES_FILE = "shrec10-tables.csv"
WINNERS_FILE = "shrec10-winners.csv"


@dataclass(frozen=True)
class PaperSetting:
    """One of the paper's 14 settings: its name, kind, the setting run for it, its table number."""

    name: str
    kind: str
    spec: str
    table: int

    @property
    def dense(self) -> bool:
        return self.name.startswith("DHK")


SETTINGS: tuple[PaperSetting, ...] = (
    PaperSetting("HK1", "detector", "HK1", 1),
    PaperSetting("HK2", "detector", "HK2", 2),
    PaperSetting("H1", "detector", "H1", 3),
    PaperSetting("H2", "detector", "H2", 4),
    PaperSetting("H3", "detector", "H3", 5),
    PaperSetting("SP1", "detector", "SP1", 6),
    PaperSetting("SP2", "detector", "SP2", 7),
    PaperSetting("SP3", "detector", "SP3", 8),
    PaperSetting("SHK1", "descriptor", "SHK1", 10),
    PaperSetting("SHK2", "descriptor", "SHK2", 11),
    PaperSetting("SI", "descriptor", "SI@SP2", 12),
    PaperSetting("DHK1", "descriptor", "DHK1", 13),
    PaperSetting("DHK2", "descriptor", "DHK2", 14),
    PaperSetting("DHK3", "descriptor", "DHK3", 15),
)
"""The paper's settings in the order of its tables, each with the setting label shrecbench runs."""

BY_NAME = {s.name: s for s in SETTINGS}
WINNERS_TABLE = {"detector": 9, "descriptor": 16}
METRICS = ("repeatability", "descriptor-distance")
"""The paper's two metrics (Section 3); the reproduction computes only these."""
ROW_TITLES = {**{CLASS_TITLES[c].lower(): CLASS_TITLES[c] for c in CLASSES}, "average": AVERAGE}
"""The CSV's lower-case row names -> the report's row titles."""


def names(kind: str | None = None) -> list[str]:
    """The paper's setting names (of one kind), in table order."""
    return [s.name for s in SETTINGS if kind is None or s.kind == kind]


def select(settings: list[str] | tuple[str, ...] | None) -> list[PaperSetting]:
    """The paper settings named (all 14 by default), in table order; an unknown name is an error."""
    if not settings:
        return list(SETTINGS)
    unknown = [s for s in settings if s not in BY_NAME]
    if unknown:
        raise ParameterError(f"not a setting of the paper: {', '.join(unknown)} (known: {', '.join(BY_NAME)})")
    return [s for s in SETTINGS if s.name in settings]


def _read(file: str) -> pd.DataFrame:
    with resources.files("shrecbench.core.bench").joinpath("data", file).open("rb") as handle:
        return pd.read_csv(handle)


@cache
def _published() -> pd.DataFrame:
    return _read(TABLES_FILE)


@cache
def _winners() -> pd.DataFrame:
    return _read(WINNERS_FILE)


def published_values() -> pd.DataFrame:
    """Every published value (a copy): ``table, setting, metric, class, strength, value``."""
    return _published().copy()


def _layout(rows: pd.DataFrame, column: str) -> pd.DataFrame:
    table = pd.DataFrame(index=[CLASS_TITLES[c] for c in CLASSES] + [AVERAGE], columns=STRENGTH_COLUMNS,
                         dtype=float if column == "value" else object)
    for klass, strength, value in zip(rows["class"], rows["strength"], rows[column]):
        table.loc[ROW_TITLES[klass], STRENGTH_COLUMNS[int(strength) - 1]] = value
    return table


def published_table(setting: str) -> pd.DataFrame:
    """The published table of one setting in the report's layout (classes and Average by ``1, <=2, ..``)."""
    if setting not in BY_NAME:
        raise ParameterError(f"not a setting of the paper: {setting}")
    return _layout(_published()[_published()["setting"] == setting], "value")


def published_tables(settings: list[str] | None = None) -> dict[str, pd.DataFrame]:
    """Published tables of the named settings (default: all 14), keyed by the paper's name."""
    return {name: published_table(name) for name in (settings or names())}


def published_winners(kind: str) -> pd.DataFrame:
    """Table 9 (``detector``) or Table 16 (``descriptor``) in the report's layout."""
    rows = _winners()[_winners()["kind"] == kind]
    if rows.empty:
        raise ParameterError(f"no winners table for {kind!r}")
    return _layout(rows, "winner")
