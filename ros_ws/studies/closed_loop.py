"""Closed-loop simulation on the model, without a graph: for tests, tuning and benchmarks.

The plant is the numpy model (RK4 with ``substeps`` per control period, torque held), possibly
with other parameters than the controller's (model mismatch), an additive per-period state
disturbance, and pushes on the pendulum tip.
"""
from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from interfaces.plant_model import generalized_force, rk4_step
from interfaces.plant_params import PlantParams
from interfaces.units import wrap_angle

Controller = Callable[[float, np.ndarray], float]


@dataclass(frozen=True)
class TipPush:
    """A horizontal force tangential to the arm, force_n (N), on the tip from start_s."""

    start_s: float
    duration_s: float
    force_n: float

    def active(self, t: float) -> bool:
        return self.start_s <= t < self.start_s + self.duration_s - 1e-12


@dataclass
class Trajectory:
    t: np.ndarray                 # s, one per control period (and the final time)
    z: np.ndarray                 # true state at t
    u: np.ndarray                 # commanded torque over [t_k, t_k+1), before saturation
    applied: np.ndarray = field(default_factory=lambda: np.zeros(0))


def simulate_closed_loop(controller: Controller, plant: PlantParams, z0: Sequence[float],
                         duration_s: float, ts: float, *, substeps: int = 10,
                         pushes: Sequence[TipPush] = (),
                         disturbance: Callable[[int], np.ndarray] | None = None,
                         stop: Callable[[float, np.ndarray], bool] | None = None,
                         command_delay_s: float = 0.0) -> Trajectory:
    """Run ``controller(t, z)`` at period ts on the plant; returns the sampled trajectory.

    command_delay_s: the torque computed from the state at t_k acts from t_k + delay (on the
    substep grid); until then the previous torque acts."""
    steps = int(round(duration_s / ts))
    h = ts / substeps
    z = np.asarray(z0, dtype=float).copy()
    ts_, zs, us, applied = [0.0], [z.copy()], [], []
    pending: list[tuple[float, float]] = []        # (acts from, torque)
    acting = 0.0
    for k in range(steps):
        t = k * ts
        u = float(controller(t, z))
        tau = min(max(u if math.isfinite(u) else 0.0, -plant.torque_limit_nm),
                  plant.torque_limit_nm)
        pending.append((t + command_delay_s, tau))
        for j in range(substeps):
            tj = t + j * h
            while pending and pending[0][0] <= tj + 1e-12:
                acting = pending.pop(0)[1]
            tau = acting
            force = sum(p.force_n for p in pushes if p.active(tj))
            q_ext = (0.0, 0.0)
            if force:
                t_hat = (-math.sin(z[0]), math.cos(z[0]), 0.0)
                q_ext = generalized_force(z, [force * v for v in t_hat], plant,
                                          plant.pendulum.length_m)
            z = rk4_step(z, tau, h, plant, q_ext)
        if disturbance is not None:
            z = z + disturbance(k)
        us.append(u)
        applied.append(tau)
        ts_.append((k + 1) * ts)
        zs.append(z.copy())
        if stop is not None and stop((k + 1) * ts, z):
            break
    return Trajectory(np.array(ts_), np.array(zs), np.array(us), np.array(applied))


def in_zone(z: np.ndarray, zone_rad: float = math.pi / 6) -> bool:
    return abs(wrap_angle(z[1])) <= zone_rad


def count_swings(theta1: np.ndarray) -> int:
    """Half-oscillations: sign changes of θ̇1 (from the sampled θ1)."""
    rate = np.diff(np.unwrap(theta1))
    rate = rate[np.abs(rate) > 1e-9]
    return int(np.count_nonzero(np.diff(np.sign(rate)) != 0))


@dataclass
class PushMetrics:
    """Paper 6.2: the largest |e_θ1| (rad) and |e_θ̇1| (rad/s) from the push on."""

    max_abs_e_theta1_rad: float
    max_abs_e_dtheta1_rad_s: float
    recovered: bool


def push_metrics(traj: Trajectory, push_start_s: float) -> PushMetrics:
    after = traj.t >= push_start_s
    z = traj.z[after]
    return PushMetrics(float(np.abs(z[:, 1]).max()), float(np.abs(z[:, 3]).max()),
                       bool(np.abs(traj.z[-1]).max() < 0.1))


def push_test(controller, plant: PlantParams, force_n: float, *, start_s: float = 5.0,
              duration_s: float = 10.0, push_s: float = 0.1) -> tuple[Trajectory, PushMetrics]:
    """Stabilise at upright, push the tip at start_s (the paper's 6.2 test)."""
    traj = simulate_closed_loop(controller, plant, [0.0, 0.0, 0.0, 0.0], duration_s, 0.01,
                                pushes=[TipPush(start_s, push_s, force_n)])
    return traj, push_metrics(traj, start_s)
