"""Faults the rig can suffer, injected by the plant: lost and corrupted sensor samples, sensor
blackouts and a transport delay between the controller and the actuator.

Plain Python with its own seeded generator, so a faulty run repeats bit for bit like any other.

* drop: each IMU and encoder sample is lost with probability ``drop_fraction``;
* corruption: each sensor sample has, with probability ``nan_fraction``, one field replaced by
  NaN or ±inf;
* blackout: no sensor sample at all in [start_s, start_s + duration_s);
* delay: the command stamped t_k takes effect at t_k + d_k, d_k = delay_s + U(−jitter_s,
  jitter_s) rounded to the physics step (a transport delay in the loop, in simulated time).
"""
from __future__ import annotations

import dataclasses
import math
from collections import deque
from dataclasses import dataclass, field

import numpy as np

from interfaces.config import ConfigError
from sim_node.sensors import EncoderReading, ImuReading

BAD_VALUES = (math.nan, math.inf, -math.inf)


@dataclass(frozen=True)
class FaultSettings:
    drop_fraction: float = 0.0
    nan_fraction: float = 0.0
    blackouts_s: tuple[tuple[float, float], ...] = ()   # (start_s, duration_s)
    delay_s: float = 0.0
    jitter_s: float = 0.0

    def __post_init__(self) -> None:
        for name in ("drop_fraction", "nan_fraction"):
            value = getattr(self, name)
            if not 0.0 <= value <= 1.0:
                raise ConfigError(f"fault '{name}' = {value} is outside [0, 1]")
        if not 0.0 <= self.jitter_s <= self.delay_s <= 1.0:
            raise ConfigError(f"faults need 0 <= jitter_s ({self.jitter_s}) <= delay_s "
                              f"({self.delay_s}) <= 1 s")
        for start, duration in self.blackouts_s:
            if start < 0.0 or duration <= 0.0:
                raise ConfigError(f"blackout ({start}, {duration}) needs start >= 0 and "
                                  "duration > 0 s")

    @property
    def any(self) -> bool:
        return bool(self.drop_fraction or self.nan_fraction or self.blackouts_s or self.delay_s)


@dataclass
class FaultCounters:
    dropped: int = 0
    corrupted: int = 0
    blacked_out: int = 0
    delayed_commands: int = 0


class SensorFaults:
    """Filters a period's sensor readings (the true state is never touched)."""

    def __init__(self, settings: FaultSettings, seed: int) -> None:
        self.settings = settings
        self.counters = FaultCounters()
        self._rng = np.random.default_rng(np.random.SeedSequence([seed, 0xFA17]))

    def blacked_out(self, now_s: float) -> bool:
        return any(start <= now_s < start + duration
                   for start, duration in self.settings.blackouts_s)

    def apply(self, reading, now_s: float):
        """The reading as delivered, or None when it is lost."""
        s = self.settings
        if s.blackouts_s and self.blacked_out(now_s):
            self.counters.blacked_out += 1
            return None
        if s.drop_fraction and isinstance(reading, (EncoderReading, ImuReading)) \
                and self._rng.random() < s.drop_fraction:
            self.counters.dropped += 1
            return None
        if s.nan_fraction and self._rng.random() < s.nan_fraction:
            self.counters.corrupted += 1
            return self._corrupt(reading)
        return reading

    def _corrupt(self, reading):
        arrays = [f.name for f in dataclasses.fields(reading)
                  if isinstance(getattr(reading, f.name), np.ndarray)]
        name = arrays[int(self._rng.integers(len(arrays)))]
        values = np.array(getattr(reading, name), dtype=float)
        values.flat[int(self._rng.integers(values.size))] = \
            BAD_VALUES[int(self._rng.integers(len(BAD_VALUES)))]
        return dataclasses.replace(reading, **{name: values})


@dataclass
class DelayLine:
    """Commands in flight: (apply_ns, torque_nm, stamp_s), released in order."""

    delay_s: float
    jitter_s: float
    step_ns: int
    seed: int
    _queue: deque = field(default_factory=deque)

    def __post_init__(self) -> None:
        self._rng = np.random.default_rng(np.random.SeedSequence([self.seed, 0xDE1A]))

    def send(self, torque_nm: float, stamp_ns: int, now_ns: int = 0) -> None:
        delay = self.delay_s + (self._rng.uniform(-self.jitter_s, self.jitter_s)
                                if self.jitter_s else 0.0)
        steps = max(0, round(delay * 1e9 / self.step_ns))
        apply_ns = max(stamp_ns + steps * self.step_ns,
                       self._queue[-1][0] if self._queue else 0, now_ns)
        self._queue.append((apply_ns, torque_nm, stamp_ns, now_ns))

    def due(self, now_ns: int) -> list[tuple[float, int, int]]:
        """(torque_nm, stamp_ns, sent at ns) of every command that takes effect by now_ns."""
        out = []
        while self._queue and self._queue[0][0] <= now_ns:
            _, torque, stamp, sent = self._queue.popleft()
            out.append((torque, stamp, sent))
        return out
