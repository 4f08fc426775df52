"""Settings as dataclasses whose fields carry their default, their allowed values and a
description: the one place a node parameter is defined.

A ROS node declares its parameters from these classes (``interfaces.ros.node.declare_settings``:
the default, the range and the description become the parameter's default and
``ParameterDescriptor``), and plain Python code builds the same classes directly; so a default
is written once, in the field, and ``graph.yaml`` holds overrides only.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import field
from typing import Any

from interfaces.config import ConfigError


def setting(default: Any, description: str, *, lo: float | None = None,
            hi: float | None = None, choices: tuple[str, ...] | None = None,
            length: int | None = None, element: type = float) -> Any:
    """A dataclass field with its allowed values: [lo, hi] for numbers (each element of a
    sequence), one of ``choices`` for text, exactly ``length`` elements for a sequence.
    ``element`` is the element type of a sequence (for an empty default)."""
    if isinstance(default, list):
        default = tuple(default)
    return field(default=default, metadata={
        "description": description, "lo": lo, "hi": hi, "choices": choices, "length": length,
        "element": element})


def spec(f: dataclasses.Field) -> dict:
    """The allowed values of a field made by ``setting`` (an empty spec for other fields)."""
    return {"description": "", "lo": None, "hi": None, "choices": None, "length": None,
            "element": float, **f.metadata}


def check_value(where: str, f: dataclasses.Field, value: Any) -> Any:
    """``value`` for field ``f`` if it is allowed (sequences as tuples), else ConfigError
    naming ``where`` (e.g. "node 'supervisor': parameter 'catch_angle_rad'")."""
    s = spec(f)
    if s["choices"] is not None and value not in s["choices"]:
        raise ConfigError(f"{where} = {value!r} is not one of "
                          f"{', '.join(repr(c) if c == '' else c for c in s['choices'])}")
    sequence = isinstance(value, (list, tuple)) or (
        not isinstance(value, (str, bytes)) and hasattr(value, "__len__"))
    values = list(value) if sequence else [value]
    if s["length"] is not None and len(values) != s["length"]:
        raise ConfigError(f"{where} needs {s['length']} values, got {len(values)}")
    lo, hi = s["lo"], s["hi"]
    if lo is not None or hi is not None:
        for v in values:
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) \
                    or (lo is not None and v < lo) or (hi is not None and v > hi):
                raise ConfigError(f"{where} = {value!r} is outside the allowed range "
                                  f"[{lo if lo is not None else '-inf'}, "
                                  f"{hi if hi is not None else 'inf'}]")
    return tuple(values) if sequence else value


def build(cls, values: dict, source: str):
    """An instance of the settings class ``cls`` from ``values`` (unknown keys refused, each
    value checked); ``source`` names where the values came from in errors."""
    known = {f.name: f for f in dataclasses.fields(cls)}
    unknown = sorted(set(values) - set(known))
    if unknown:
        raise ConfigError(f"{source}: unknown key '{unknown[0]}' (allowed: "
                          f"{', '.join(sorted(known))})")
    return cls(**{k: check_value(f"{source}: '{k}'", known[k], v) for k, v in values.items()})


def defaults(cls) -> dict:
    """{field: default} of a settings class."""
    return {f.name: f.default for f in dataclasses.fields(cls)}
