"""Compensation of a known command delay: the controller answers for the state at which its
command will act, not the one it measured.

With a delay d, the command u_j computed from the samples at t_j acts on [t_j + d, t_{j+1} + d).
Before computing u_k, the torques still in flight over [t_k, t_k + d) are u_{k−i} on

    [t_k + d − i Ts, t_k + d − (i − 1) Ts) ∩ [t_k, t_k + d),   i = 1 … ⌈d / Ts⌉,

so ẑ(t_k + d) = Φ(ẑ_k) is the nominal model integrated (RK4, steps of at most 1 ms) through
those pieces, and the controller is asked for u_k at ẑ(t_k + d) (Smith-predictor style). The
commands in flight are the controller's own (saturated at the actuator limit, as the plant
applies them); while another controller is in charge they are not, and the prediction is off by
at most d worth of the difference until its own commands fill the delay again.
"""
from __future__ import annotations

import math
from collections import deque

import numpy as np

from interfaces.plant_model import rk4_step
from interfaces.plant_params import PlantParams

MAX_STEP_S = 1e-3


class DelayCompensation:
    def __init__(self, plant: PlantParams, sample_time_s: float, delay_s: float) -> None:
        if delay_s < 0.0 or not math.isfinite(delay_s):
            raise ValueError(f"command delay must be finite and >= 0, got {delay_s}")
        self.plant, self.ts, self.delay_s = plant, sample_time_s, delay_s
        self.pieces = math.ceil(delay_s / sample_time_s - 1e-9)
        self.in_flight: deque[float] = deque([0.0] * self.pieces, maxlen=max(self.pieces, 1))

    def reset(self, torque_nm: float = 0.0) -> None:
        """Forget the commands in flight (all ``torque_nm``)."""
        self.in_flight = deque([torque_nm] * self.pieces, maxlen=max(self.pieces, 1))

    def predict(self, z: np.ndarray) -> np.ndarray:
        """ẑ(t_k + d) from ẑ(t_k) under the torques in flight (z itself for d = 0)."""
        z = np.asarray(z, dtype=float)
        if self.delay_s == 0.0:
            return z
        d, ts = self.delay_s, self.ts
        history = list(self.in_flight)               # oldest first: u_{k−m} … u_{k−1}
        for i in range(self.pieces, 0, -1):
            start, end = max(0.0, d - i * ts), min(d, d - (i - 1) * ts)
            length = end - start
            if length <= 1e-12:
                continue
            steps = max(1, math.ceil(length / MAX_STEP_S - 1e-9))
            u = history[self.pieces - i]
            for _ in range(steps):
                z = rk4_step(z, u, length / steps, self.plant)
        return z

    def record(self, torque_nm: float) -> None:
        """The command just sent (u_k), as the plant will apply it."""
        if self.pieces:
            limit = self.plant.torque_limit_nm
            value = torque_nm if math.isfinite(torque_nm) else 0.0
            self.in_flight.append(min(max(value, -limit), limit))
