"""The plant as a whole, without ROS: physics, actuator, the rig's sensors and pushes on one
time base.

Time is kept as integer nanoseconds of simulation, so stamps are exact and runs repeat bit for
bit. One call to ``advance_period`` applies the actuator's torque for one control period
(``physics_steps_per_period`` PyBullet steps) and returns every sensor sample that fell due;
``update_torque`` then ``step`` do one physics step of it (a real-time loop calls them on the
wall clock). A command takes effect at the first physics step after it is given (after
``command_delay_s`` more: the computational delay lockstep models, plus any injected delay);
the delay from its samples' stamp to that step is kept in ``applied_delay_ms``.
"""
from __future__ import annotations

from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from interfaces.histogram import LatencyHistogram
from interfaces.plant_params import PlantParams
from interfaces.units import NS_PER_S
from sim_node.actuator import Actuator
from sim_node.faults import DelayLine, FaultSettings, SensorFaults
from sim_node.physics import PhysicsState, Push, PybulletPlant
from sim_node.sensors import (
    EncoderModel,
    EncoderReading,
    ImuModel,
    ImuReading,
    RtkModel,
    RtkReading,
)


@dataclass
class TrueState:
    position_rad: np.ndarray
    velocity_rad_s: np.ndarray
    effort_nm: np.ndarray


Reading = EncoderReading | ImuReading | RtkReading | TrueState


@dataclass
class Sample:
    stamp_ns: int
    reading: Reading


EFFECTS_KEPT = 1000


def _divisor(physics_rate_hz: float, rate_hz: float) -> int:
    return max(1, round(physics_rate_hz / rate_hz))


class PlantSimulation:
    """Physics + actuator + sensors. Sensor samples are taken at multiples of their periods."""

    def __init__(self, params: PlantParams, z0: Sequence[float], seed: int,
                 pushes: Sequence[Push] = (), faults: FaultSettings = FaultSettings(),
                 command_delay_s: float = 0.0) -> None:
        self.params = params
        self.physics = PybulletPlant(params, z0)
        self.actuator = Actuator(params.torque_limit_nm, params.command_timeout_s)
        self.encoder = EncoderModel(params.encoder, seed)
        # the rig's sensors only (its file's sensors section); each has its own noise stream
        self.imu = ImuModel(params.imu, params, seed) if params.imu else None
        self.rtk = RtkModel(params.rtk, params, seed) if params.rtk else None
        self.pushes: list[Push] = list(pushes)
        self.step_ns = round(NS_PER_S / params.physics_rate_hz)
        self.steps_per_period = params.physics_steps_per_period
        rate = params.physics_rate_hz
        self._div_encoder = _divisor(rate, params.encoder.rate_hz)
        self._div_imu = _divisor(rate, params.imu.rate_hz) if params.imu else 0
        self._div_rtk = _divisor(rate, params.rtk.rate_hz) if params.rtk else 0
        self._div_truth = self.steps_per_period
        self.step_index = 0
        self.applied_torque_nm = 0.0     # the command in force (N·m)
        self.shaft_torque_nm = 0.0       # what it gives on the shaft (a DC motor: less its
                                         # back-EMF); the encoder's effort reads it
        self.faults = SensorFaults(faults, seed)
        self.injected_delay = faults.delay_s > 0.0
        delay = faults.delay_s + command_delay_s
        self.delay_line = (DelayLine(delay, faults.jitter_s, self.step_ns, seed)
                           if delay > 0.0 else None)
        self.last_command_stamp_ns = -1
        self.applied_delay_ms = LatencyHistogram()   # command's stamp -> the step it acts from
        # the last commands: (stamp, plant time when given, plant time it acted from), ns
        self.effects: deque[tuple[int, int, int]] = deque(maxlen=EFFECTS_KEPT)
        self._taking_effect: list[tuple[int, int]] = []   # (stamp, given at) since the step
        self._arriving: deque[tuple[int, float, int]] = deque()   # (arrived, torque, stamp)

    @property
    def now_ns(self) -> int:
        return self.step_index * self.step_ns

    @property
    def now_s(self) -> float:
        return self.now_ns / NS_PER_S

    @property
    def period_ns(self) -> int:
        return self.steps_per_period * self.step_ns

    def push(self, force_n: Sequence[float], duration_s: float | None = None,
             frame: str = "world") -> Push:
        """Schedule a push on the tip starting now."""
        push = Push(self.now_s, duration_s or self.params.push_duration_s,
                    tuple(float(f) for f in force_n), frame)
        self.pushes.append(push)
        return push

    def command(self, torque_nm: float, stamp_ns: int, arrived_ns: int | None = None) -> str:
        """A torque command stamped stamp_ns: to the actuator now, or through the delay line.
        ``arrived_ns``: when it came, on the simulation's time base, if that is ahead of the
        physics (a real-time loop catching up after a stall): it acts from then, not from the
        step the physics happens to be at. Returns the actuator's reason for a rejection (""
        when accepted or in flight)."""
        later = arrived_ns is not None and arrived_ns > self.now_ns
        if self.delay_line is not None or later:
            # judged by its stamp when it comes (a stamp ahead of the clock now would no
            # longer be once the delay has passed), applied when the delay has
            reason = self.actuator.screen(stamp_ns / NS_PER_S, self.now_s)
            if not reason:
                arrived = arrived_ns if later else self.now_ns
                if self.delay_line is not None:
                    self.delay_line.send(torque_nm, stamp_ns, arrived)
                else:
                    self._arriving.append((arrived, torque_nm, stamp_ns))
                if self.injected_delay:
                    self.faults.counters.delayed_commands += 1
        else:
            reason = self.actuator.command(torque_nm, stamp_ns / NS_PER_S, self.now_s)
            if not reason:
                self._taking_effect.append((stamp_ns, self.now_ns))
        if not reason:
            self.last_command_stamp_ns = max(self.last_command_stamp_ns, stamp_ns)
        return reason

    def _samples(self, state: PhysicsState) -> list[Sample]:
        """Samples due at the current step; the encoder comes last (it paces the estimator).
        Sensor readings pass through the fault injection; the true state does not."""
        n, out = self.step_index, []
        if self.imu is not None and n % self._div_imu == 0:
            out.append(Sample(self.now_ns, self.imu.measure(state.z, state.ddq)))
        if self.rtk is not None and n % self._div_rtk == 0:
            out.append(Sample(self.now_ns, self.rtk.measure(state.z)))
        if self.faults.settings.any:
            out = [Sample(s.stamp_ns, r) for s in out
                   if (r := self.faults.apply(s.reading, self.now_s)) is not None]
        if n % self._div_truth == 0:
            out.append(Sample(self.now_ns, TrueState(state.q.copy(), state.dq.copy(),
                                                     np.array([self.applied_torque_nm, 0.0]))))
        if n % self._div_encoder == 0:
            reading = self.encoder.measure(state.q, self.shaft_torque_nm)
            if self.faults.settings.any:
                reading = self.faults.apply(reading, self.now_s)
            if reading is not None:
                out.append(Sample(self.now_ns, reading))
        return out

    def initial_samples(self) -> list[Sample]:
        return self._samples(self.physics.state)

    def advance_period(self) -> list[Sample]:
        """Apply the actuator's torque for one control period; return the samples taken."""
        samples: list[Sample] = []
        for _ in range(self.steps_per_period):
            self.update_torque()
            samples.extend(self.step())
        return samples

    def update_torque(self) -> None:
        """The torque for the next physics step: the actuator's at a period's start (its
        watchdog), or when a command has been given (or released by the delay line) since."""
        released = self.delay_line is not None and self._release_delayed()
        while self._arriving and self._arriving[0][0] <= self.now_ns:
            arrived, torque, stamp = self._arriving.popleft()
            if not self.actuator.command(torque, stamp / NS_PER_S, self.now_s):
                self._taking_effect.append((stamp, arrived))
            released = True
        if self.step_index % self.steps_per_period == 0 or released or self._taking_effect:
            self.applied_torque_nm = self.actuator.torque(self.now_s)
        for stamp, given_ns in self._taking_effect:
            self.applied_delay_ms.add((self.now_ns - stamp) / 1e6)
            self.effects.append((stamp, given_ns, self.now_ns))
        self._taking_effect.clear()

    def step(self) -> list[Sample]:
        """One physics step with the torque in force; the samples due at its end."""
        theta0 = float(self.physics.state.q[0])
        forces = [p.world_force(theta0) for p in self.pushes if p.active(self.now_s)]
        self.shaft_torque_nm = self.params.shaft_torque_nm(self.applied_torque_nm,
                                                           float(self.physics.state.dq[0]))
        state = self.physics.step(self.shaft_torque_nm, forces)
        self.step_index += 1
        return self._samples(state)

    def _release_delayed(self) -> bool:
        due = self.delay_line.due(self.now_ns)
        for torque, stamp, given_ns in due:
            if not self.actuator.command(torque, stamp / NS_PER_S, self.now_s):
                self._taking_effect.append((stamp, given_ns))
        return bool(due)

    @property
    def state(self) -> np.ndarray:
        """True [θ0, θ1, θ̇0, θ̇1]."""
        return self.physics.state.z

    def close(self) -> None:
        self.physics.close()
