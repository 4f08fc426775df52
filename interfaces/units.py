"""Small conversions every layer uses, written once: angle wrapping, time in nanoseconds and
fractions of a rig's limits."""
from __future__ import annotations

import math
from fractions import Fraction

import numpy as np

NS_PER_S = 1_000_000_000


def wrap_angle(angle):
    """The angle in [-π, π): (a + π) mod 2π − π; a float for a float, an array for an array."""
    if isinstance(angle, (int, float)):
        return (angle + math.pi) % (2.0 * math.pi) - math.pi
    return (np.asarray(angle, dtype=float) + np.pi) % (2.0 * np.pi) - np.pi


def ns_from_s(seconds: float) -> int:
    return round(seconds * NS_PER_S)


def ns_from_stamp(stamp) -> int:
    """Nanoseconds of a builtin_interfaces/Time (or anything with ``sec`` and ``nanosec``)."""
    return stamp.sec * NS_PER_S + stamp.nanosec


def of_limit(fraction: float, limit: float) -> float:
    """fraction × limit, with the fraction read as the decimal it is written as (0.4 × 15 = 6
    exactly): a configuration's fractions of a rig's limits give the round values they mean."""
    return float(Fraction(repr(float(fraction))) * Fraction(float(limit)))
