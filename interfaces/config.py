"""Strict YAML configuration reading: every error names the file, the key and what is allowed."""
from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import yaml


class ConfigError(ValueError):
    """A configuration file or value is invalid; the message is one line and says how to fix it."""


def load_yaml(path: str | Path) -> dict:
    """Read a YAML mapping from ``path`` or raise ConfigError naming the file."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"{path}: file not found")
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" (line {mark.line + 1})" if mark is not None else ""
        raise ConfigError(f"{path}: not valid YAML{where}") from None
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: expected a mapping at the top level")
    return data


class Section:
    """A view on one mapping of a config file that reads typed, range-checked values.

    Reading marks keys as used; ``finish()`` rejects keys nobody read (typos are errors).
    """

    def __init__(self, data: Mapping[str, Any], source: str, prefix: str = "") -> None:
        if not isinstance(data, Mapping):
            raise ConfigError(f"{source}: '{prefix.rstrip('.')}' must be a mapping")
        self._data = data
        self._source = source
        self._prefix = prefix
        self._used: set[str] = set()
        self._children: list[Section] = []

    def _key(self, key: str) -> str:
        return f"{self._prefix}{key}"

    def _raw(self, key: str) -> Any:
        if key not in self._data:
            raise ConfigError(f"{self._source}: missing key '{self._key(key)}'")
        self._used.add(key)
        return self._data[key]

    @property
    def source(self) -> str:
        return self._source

    def has(self, key: str) -> bool:
        """Is the (optional) key present?"""
        return key in self._data

    def section(self, key: str) -> Section:
        child = Section(self._raw(key), self._source, f"{self._key(key)}.")
        self._children.append(child)
        return child

    def number(self, key: str, lo: float, hi: float, *, lo_open: bool = False) -> float:
        """A finite real in [lo, hi] (or (lo, hi] with lo_open)."""
        value = self._raw(key)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(
                f"{self._source}: '{self._key(key)}' must be a number, got {value!r}")
        value = float(value)
        low_ok = value > lo if lo_open else value >= lo
        if not (math.isfinite(value) and low_ok and value <= hi):
            bracket = "(" if lo_open else "["
            raise ConfigError(
                f"{self._source}: '{self._key(key)}' = {value!r} is outside the allowed range "
                f"{bracket}{lo:g}, {hi:g}]")
        return value

    def positive(self, key: str, hi: float = math.inf) -> float:
        return self.number(key, 0.0, hi, lo_open=True)

    def integer(self, key: str, lo: int, hi: int) -> int:
        value = self._raw(key)
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(
                f"{self._source}: '{self._key(key)}' must be an integer, got {value!r}")
        if not lo <= value <= hi:
            raise ConfigError(
                f"{self._source}: '{self._key(key)}' = {value} is outside the allowed range "
                f"[{lo}, {hi}]")
        return value

    def raw(self, key: str, kind: type | tuple[type, ...]) -> Any:
        """A value of the given Python type(s), unchecked beyond that (lists, mappings, text)."""
        value = self._raw(key)
        kinds = kind if isinstance(kind, tuple) else (kind,)
        if not isinstance(value, kinds) or (isinstance(value, bool) and bool not in kinds):
            names = "/".join(k.__name__ for k in kinds)
            raise ConfigError(f"{self._source}: '{self._key(key)}' must be a {names}, "
                              f"got {value!r}")
        return value

    def numbers(self, key: str, length: int, lo: float = -math.inf,
                hi: float = math.inf) -> list[float]:
        """A list of exactly ``length`` finite reals in [lo, hi]."""
        values = self.raw(key, list)
        if len(values) != length or not all(
                isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
                and lo <= v <= hi for v in values):
            raise ConfigError(f"{self._source}: '{self._key(key)}' must be {length} numbers in "
                              f"[{lo:g}, {hi:g}], got {values!r}")
        return [float(v) for v in values]

    def boolean(self, key: str) -> bool:
        return bool(self.raw(key, bool))

    def choice(self, key: str, allowed: tuple[str, ...]) -> str:
        value = self._raw(key)
        if value not in allowed:
            raise ConfigError(f"{self._source}: '{self._key(key)}' = {value!r} is not one of "
                              f"{', '.join(allowed)}")
        return value

    def error(self, key: str, message: str) -> ConfigError:
        return ConfigError(f"{self._source}: '{self._key(key)}' {message}")

    def finish(self) -> None:
        """Raise on keys that were never read, in this section and every child."""
        unknown = sorted(set(self._data) - self._used)
        if unknown:
            raise ConfigError(
                f"{self._source}: unknown key '{self._key(str(unknown[0]))}' "
                f"(allowed: {', '.join(sorted(self._used))})")
        for child in self._children:
            child.finish()
