"""The arm's actuator as the plant sees it: command validation, saturation and a watchdog."""
from __future__ import annotations

import math
from dataclasses import dataclass, field


@dataclass
class ActuatorCounters:
    accepted: int = 0
    rejected_nonfinite: int = 0
    rejected_stamp_backwards: int = 0
    rejected_stamp_future: int = 0
    clamped: int = 0
    watchdog_zeroed_periods: int = 0


@dataclass
class Actuator:
    """τ_applied = clamp(τ_cmd, ±torque_limit_nm) while the command is fresh, else 0.

    A command is fresh while now − stamp ≤ timeout_s. Non-finite torques are rejected (the
    torque becomes 0), commands whose stamp goes backwards or lies ahead of the plant clock by
    more than future_tolerance_s are rejected; every case is counted. Stamps come from the
    plant's own samples, so no command is ever rightly ahead of its clock: the tolerance is 0
    (a command stamped ahead would otherwise lock the supervisor's out as "backwards").
    """

    torque_limit_nm: float
    timeout_s: float
    future_tolerance_s: float = 0.0
    counters: ActuatorCounters = field(default_factory=ActuatorCounters)
    _torque_nm: float = 0.0
    _stamp_s: float = -math.inf
    _screened_s: float = -math.inf

    def screen(self, stamp_s: float, now_s: float) -> str:
        """The stamp checks of ``command`` for a command that will act later (a delay line):
        "" if it may go on, else the reason it is rejected (counted as in ``command``)."""
        if stamp_s < max(self._stamp_s, self._screened_s):
            self.counters.rejected_stamp_backwards += 1
            return f"stamp {stamp_s:.3f} s is older than the last command's"
        if stamp_s > now_s + self.future_tolerance_s:
            self.counters.rejected_stamp_future += 1
            return f"stamp {stamp_s:.3f} s is ahead of the plant clock {now_s:.3f} s"
        self._screened_s = stamp_s
        return ""

    def command(self, torque_nm: float, stamp_s: float, now_s: float) -> str:
        """Take a command; returns "" when accepted, else the reason it was rejected."""
        if stamp_s < self._stamp_s:
            self.counters.rejected_stamp_backwards += 1
            return f"stamp {stamp_s:.3f} s is older than the last command's {self._stamp_s:.3f} s"
        if stamp_s > now_s + self.future_tolerance_s:
            self.counters.rejected_stamp_future += 1
            return f"stamp {stamp_s:.3f} s is ahead of the plant clock {now_s:.3f} s"
        if not math.isfinite(torque_nm):
            self.counters.rejected_nonfinite += 1
            self._torque_nm, self._stamp_s = 0.0, stamp_s
            return f"non-finite torque {torque_nm!r}: applying 0 N*m"
        if abs(torque_nm) > self.torque_limit_nm:
            self.counters.clamped += 1
            torque_nm = math.copysign(self.torque_limit_nm, torque_nm)
        self.counters.accepted += 1
        self._torque_nm, self._stamp_s = torque_nm, stamp_s
        return ""

    @property
    def last_stamp_s(self) -> float:
        """Stamp of the last accepted command (−inf before the first)."""
        return self._stamp_s

    def fresh(self, now_s: float) -> bool:
        return now_s - self._stamp_s <= self.timeout_s + 1e-9

    def torque(self, now_s: float) -> float:
        """The torque to apply over the next period at plant time now_s."""
        if self.fresh(now_s):
            return self._torque_nm
        if self._stamp_s > -math.inf:
            self.counters.watchdog_zeroed_periods += 1
        return 0.0
