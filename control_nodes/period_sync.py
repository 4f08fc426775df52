"""Which control period the estimator can process next: sensor samples grouped by stamp.

Period t_k (a multiple of the control period) is ready when

* its encoder sample and every IMU / RTK sample due at t_k (from their rates; the kinds the
  rig has) are in, or
* the plant's clock has reached t_k and ``clock_grace_s`` of wall time has passed since (the
  plant publishes its clock after the period's samples: what has not come is lost), or
* ``wait_s`` of wall time has passed since the first sign of t_k (one of its samples).

So the estimate does not depend on the order in which topics happen to be delivered (a replay
reproduces it), a lost sample delays its period by at most the grace, and a period with no
sample at all (a blackout) still comes out once the clock has passed it. Periods come out in
stamp order; a sample for a period already out is late: rejected and counted.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

KINDS = ("imu", "rtk", "encoder")    # the order a period's samples are used in


@dataclass
class Period:
    stamp_ns: int
    samples: dict[str, Any] = field(default_factory=dict)   # kind -> payload
    first_seen_s: float = 0.0
    clock_seen_s: float | None = None

    @property
    def encoder(self):
        return self.samples.get("encoder")


class PeriodSync:
    def __init__(self, period_ns: int, rates_ns: dict[str, int], wait_s: float,
                 clock_grace_s: float) -> None:
        """rates_ns: the sample period of each kind the rig has ("imu", "rtk", "encoder"), in
        ns; a kind it has not is never waited for."""
        self.period_ns = period_ns
        self.rates_ns = dict(rates_ns)
        self.wait_s = wait_s
        self.clock_grace_s = clock_grace_s
        self.periods: dict[int, Period] = {}
        self.last_out_ns: int | None = None
        self.late = 0           # samples for a period already processed
        self.incomplete = 0     # periods processed with a sample missing

    def _period(self, stamp_ns: int, now_s: float) -> Period:
        period = self.periods.get(stamp_ns)
        if period is None:
            period = self.periods[stamp_ns] = Period(stamp_ns, first_seen_s=now_s)
        return period

    def add(self, kind: str, stamp_ns: int, payload: Any, now_s: float) -> bool:
        """Keep a sample; False (and counted) when its period is already out."""
        if self.last_out_ns is not None and stamp_ns <= self.last_out_ns:
            self.late += 1
            return False
        self._period(stamp_ns, now_s).samples[kind] = payload
        return True

    def clock(self, stamp_ns: int, now_s: float) -> None:
        """The plant's clock reached stamp_ns: every period up to it has been published."""
        start = (self.last_out_ns + self.period_ns if self.last_out_ns is not None
                 else stamp_ns - stamp_ns % self.period_ns)
        for ns in range(start, stamp_ns + 1, self.period_ns):
            period = self._period(ns, now_s)
            if period.clock_seen_s is None:
                period.clock_seen_s = now_s

    def expected(self, stamp_ns: int) -> list[str]:
        return [k for k in KINDS if k in self.rates_ns and stamp_ns % self.rates_ns[k] == 0]

    def complete(self, period: Period) -> bool:
        return all(k in period.samples for k in self.expected(period.stamp_ns))

    def _due(self, period: Period, now_s: float) -> bool:
        if self.complete(period):
            return True
        if period.clock_seen_s is not None and now_s - period.clock_seen_s >= self.clock_grace_s:
            return True
        return now_s - period.first_seen_s >= self.wait_s

    def ready(self, now_s: float) -> list[Period]:
        """The periods that can be processed now, oldest first (each handed out once)."""
        out = []
        while self.periods:
            stamp = min(self.periods)
            period = self.periods[stamp]
            if not self._due(period, now_s):
                break
            del self.periods[stamp]
            if not self.complete(period):
                self.incomplete += 1
            self.last_out_ns = stamp
            out.append(period)
        return out
