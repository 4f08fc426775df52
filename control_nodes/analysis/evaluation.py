"""Closed-loop evaluations on the model: the tube guarantee by Monte Carlo, push metrics."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from control_nodes.analysis.closed_loop import TipPush, Trajectory, simulate_closed_loop
from control_nodes.ancillary_gain import scaled_plant
from control_nodes.tnmpc import TubeNmpc
from interfaces.plant_params import PlantParams

VIOLATION_TOLERANCE = 1e-6   # round-off on a bound that is exactly reached is not a violation


@dataclass
class MonteCarloResult:
    runs: int = 0
    violations: int = 0                     # runs with any state or input outside Z, U
    active: int = 0                         # runs where the torque came within 20 % of its bound
    worst: dict = field(default_factory=lambda: {"arm_rate": 0.0, "torque": 0.0})
    recentres: int = 0


def tube_monte_carlo(controller: TubeNmpc, plant: PlantParams, runs: int, seed: int,
                     duration_s: float = 3.0) -> MonteCarloResult:
    """Seeded runs with W_e disturbances (half of them at box vertices) and mass mismatch.

    Every fourth run puts the mass at a vertex of its box (alternating ends); the others draw it
    inside. Initial states lie where the polytopic error model holds (moderate arm rates) and
    tip the pendulum far enough that the torque bound is active.
    """
    cfg = controller.config
    rng = np.random.default_rng(seed)
    lo, hi = cfg.box.pendulum_mass_scale
    limits = cfg.state_limits
    result = MonteCarloResult()
    for run in range(runs):
        scale = (lo if (run // 4) % 2 else hi) if run % 4 == 0 else rng.uniform(lo, hi)
        true_plant = scaled_plant(plant, scale)
        at_vertices = run % 2 == 0
        noise = rng.uniform(-1.0, 1.0, (int(round(duration_s / controller.ts)) + 1, 4))
        if at_vertices:
            noise = np.sign(noise)
        z0 = rng.uniform([-0.5, -0.25, -2.0, -0.5], [0.5, 0.25, 2.0, 0.5])
        controller.reset(0.0, z0)
        before = controller.recentre_count
        traj = simulate_closed_loop(lambda t, z: controller.step(t, z).u, true_plant, z0,
                                    duration_s, controller.ts,
                                    disturbance=lambda k, noise=noise: (
                                        noise[k] * cfg.disturbance_half))
        worst = {"arm_rate": np.abs(traj.z[:, 2]).max(), "torque": np.abs(traj.u).max()}
        for key, value in worst.items():
            result.worst[key] = max(result.worst[key], float(value))
        violated = (worst["arm_rate"] > limits[2] + VIOLATION_TOLERANCE
                    or worst["torque"] > cfg.torque_limit_nm + VIOLATION_TOLERANCE)
        result.violations += int(violated)
        result.active += int(worst["torque"] > 0.8 * cfg.torque_limit_nm)
        result.recentres += controller.recentre_count - before
        result.runs += 1
    return result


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
