"""Declared plugin parameters: name, type, default, help, allowed values; validated with clear messages.

Messages follow scikit-learn's: they name the parameter, the plugin, the value given and what is
allowed, e.g. ``The 'count' parameter of detector 'my-detector' must be an int in the range [1, inf);
got -3.``
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from shrecbench.core.errors import ParameterError

_TYPE_NAMES = {int: "int", float: "float", str: "str", bool: "bool"}


@dataclass(frozen=True)
class Param:
    """One parameter of a plugin.

    ``type`` is one of ``int``, ``float``, ``str``, ``bool``. ``choices`` restricts the value to
    a set; ``low``/``high`` bound a number (inclusive unless ``low_open``/``high_open``);
    ``nullable`` admits ``None`` (e.g. "no limit").
    """

    name: str
    type: type
    default: Any
    help: str
    choices: tuple[Any, ...] | None = None
    low: float | None = None
    high: float | None = None
    low_open: bool = False
    high_open: bool = False
    nullable: bool = False

    def __post_init__(self) -> None:
        if self.type not in _TYPE_NAMES:
            raise TypeError(f"parameter {self.name!r}: type must be int, float, str or bool")

    def allowed(self) -> str:
        """A phrase saying which values are allowed."""
        kind = _TYPE_NAMES[self.type]
        if self.choices is not None:
            text = "one of " + ", ".join(repr(c) for c in self.choices)
        elif self.low is not None or self.high is not None:
            left = "(" if self.low_open or self.low is None else "["
            right = ")" if self.high_open or self.high is None else "]"
            low = "-inf" if self.low is None else f"{self.low:g}"
            high = "inf" if self.high is None else f"{self.high:g}"
            text = f"{'an' if kind == 'int' else 'a'} {kind} in the range {left}{low}, {high}{right}"
        else:
            text = f"{'an' if kind == 'int' else 'a'} {kind}"
        return text + (" or None" if self.nullable else "")

    def coerce(self, value: Any, owner: str) -> Any:
        """Convert ``value`` (possibly a string from the command line) and check it."""
        if value is None or (isinstance(value, str) and value.lower() == "none" and self.nullable):
            if self.nullable:
                return None
            self._fail(value, owner)
        converted = self._convert(value, owner)
        if self.choices is not None and converted not in self.choices:
            self._fail(value, owner)
        if isinstance(converted, (int, float)) and not isinstance(converted, bool):
            if isinstance(converted, float) and not math.isfinite(converted) and self.high is not None:
                self._fail(value, owner)
            if self.low is not None and (converted < self.low or (self.low_open and converted == self.low)):
                self._fail(value, owner)
            if self.high is not None and (converted > self.high or (self.high_open and converted == self.high)):
                self._fail(value, owner)
        return converted

    def _convert(self, value: Any, owner: str) -> Any:
        if self.type is bool:
            if isinstance(value, bool):
                return value
            if isinstance(value, str) and value.lower() in ("true", "yes", "1", "false", "no", "0"):
                return value.lower() in ("true", "yes", "1")
            self._fail(value, owner)
        if self.type is int:
            if isinstance(value, bool):
                self._fail(value, owner)
            if isinstance(value, int):
                return int(value)
            if isinstance(value, float) and value.is_integer():
                return int(value)
            if isinstance(value, str):
                try:
                    return int(value)
                except ValueError:
                    self._fail(value, owner)
            if hasattr(value, "__index__"):
                return int(value.__index__())
            self._fail(value, owner)
        if self.type is float:
            if isinstance(value, bool):
                self._fail(value, owner)
            try:
                result = float(value)
            except (TypeError, ValueError):
                self._fail(value, owner)
            if math.isnan(result):
                self._fail(value, owner)
            return result
        if not isinstance(value, str):
            self._fail(value, owner)
        return value

    def _fail(self, value: Any, owner: str) -> None:
        raise ParameterError(
            f"The {self.name!r} parameter of {owner} must be {self.allowed()}; got {value!r}."
        )


@dataclass(frozen=True)
class ParamSpec:
    """The ordered parameters of one plugin."""

    params: tuple[Param, ...] = field(default_factory=tuple)

    def __post_init__(self) -> None:
        names = [p.name for p in self.params]
        if len(set(names)) != len(names):
            raise TypeError(f"duplicate parameter names in {names}")

    @classmethod
    def of(cls, params: Iterable[Param] | "ParamSpec") -> "ParamSpec":
        return params if isinstance(params, ParamSpec) else cls(tuple(params))

    @property
    def names(self) -> list[str]:
        return [p.name for p in self.params]

    def __getitem__(self, name: str) -> Param:
        for param in self.params:
            if param.name == name:
                return param
        raise KeyError(name)

    def defaults(self) -> dict[str, Any]:
        return {p.name: p.default for p in self.params}

    def resolve(self, values: Mapping[str, Any] | None, owner: str) -> dict[str, Any]:
        """Defaults updated by ``values``; unknown names and bad values raise :class:`ParameterError`."""
        values = dict(values or {})
        unknown = sorted(set(values) - set(self.names))
        if unknown:
            known = ", ".join(repr(n) for n in self.names) or "none"
            raise ParameterError(
                f"{owner} has no parameter {unknown[0]!r}; its parameters are: {known}."
            )
        resolved = {}
        for param in self.params:
            value = values.get(param.name, param.default)
            resolved[param.name] = param.coerce(value, owner)
        return resolved


def parse_assignments(items: Sequence[str], what: str = "parameter") -> dict[str, str]:
    """Parse ``["k=v", ...]`` from the command line into a dict of strings."""
    result: dict[str, str] = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise ParameterError(f"a {what} must be given as NAME=VALUE; got {item!r}.")
        result[key.strip()] = value.strip()
    return result
