"""Closed-loop evaluations on the model: the tube guarantee by Monte Carlo, push metrics."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from control_nodes.analysis.closed_loop import TipPush, Trajectory, simulate_closed_loop
from control_nodes.tnmpc import TubeNmpc
from interfaces.plant_params import PlantParams

VIOLATION_TOLERANCE = 1e-6   # round-off on a bound that is exactly reached is not a violation
SLACK_TOLERANCE = 1e-6       # a slack below this is the QP's round-off, not a softened row
WORST_KEYS = ("theta1", "arm_rate", "pendulum_rate", "torque")


@dataclass
class MonteCarloResult:
    runs: int = 0
    violations: int = 0        # runs with a state outside Z or a torque request outside U
    active: int = 0            # runs in which the tightened torque bound was reached
    worst: dict = field(default_factory=lambda: dict.fromkeys(WORST_KEYS, 0.0))
    recentres: int = 0
    qp_failures: int = 0
    # recursive feasibility: runs whose first QP was feasible with its slack at zero, and of
    # those the runs in which a later QP needed the slack (a softened state or terminal row)
    feasible_at_start: int = 0
    feasibility_lost: int = 0

    def add(self, other: MonteCarloResult) -> MonteCarloResult:
        worst = {k: max(self.worst[k], other.worst[k]) for k in self.worst}
        return MonteCarloResult(self.runs + other.runs, self.violations + other.violations,
                                self.active + other.active, worst,
                                self.recentres + other.recentres,
                                self.qp_failures + other.qp_failures,
                                self.feasible_at_start + other.feasible_at_start,
                                self.feasibility_lost + other.feasibility_lost)


def tube_run(controller: TubeNmpc, plant: PlantParams, seed: int, index: int,
             w_scale: float = 1.0, duration_s: float = 3.0) -> MonteCarloResult:
    """Run ``index`` of the seeded tube Monte Carlo: a function of (seed, index, w_scale) only,
    so it gives the same result on whichever machine or worker runs it.

    The plant is the nominal model and the disturbance an additive w_k in ``w_scale`` · W_e,
    the tube's whole disturbance set (its random part and the model mismatch over the region):
    at a vertex of that box every step in the even runs, uniform inside it in the odd ones.
    With ``w_scale`` ≤ 1 this is exactly what the tube is designed for. Initial states tip the
    pendulum far enough that the torque bound is reached.
    """
    cfg = controller.config
    rng = np.random.default_rng([seed, index])
    noise = rng.uniform(-1.0, 1.0, (int(round(duration_s / controller.ts)) + 1, 4))
    if index % 2 == 0:
        noise = np.sign(noise)
    z0 = rng.uniform([-0.5, -0.25, -2.0, -0.5], [0.5, 0.25, 2.0, 0.5])
    controller.reset(0.0, z0)
    recentres, clips = controller.recentre_count, controller.actuator_clips
    reached, failed, softened = [], [], []

    def law(t, z):
        out = controller.step(t, z)
        reached.append(abs(out.u_ff + out.u_nm) >= 0.99 * out.input_upper_nm)
        failed.append(not out.success)
        softened.append(not out.success or out.slack > SLACK_TOLERANCE)
        return out.u

    w_half = controller.sets.w_half * w_scale
    traj = simulate_closed_loop(law, plant, z0, duration_s, controller.ts,
                                disturbance=lambda k: noise[k] * w_half)
    worst_state = np.abs(traj.z).max(axis=0)
    worst = dict(zip(WORST_KEYS, (*map(float, worst_state[1:]), float(np.abs(traj.u).max()))))
    limits = cfg.state_limits
    violated = (np.any(worst_state > limits + VIOLATION_TOLERANCE)
                or worst["torque"] > cfg.torque_limit_nm + VIOLATION_TOLERANCE
                or controller.actuator_clips > clips)     # asked beyond U, clipped
    feasible = not softened[0]
    return MonteCarloResult(1, int(violated), int(any(reached)), worst,
                            controller.recentre_count - recentres, int(sum(failed)),
                            int(feasible), int(feasible and any(softened[1:])))


def tube_monte_carlo(controller: TubeNmpc, plant: PlantParams, runs: int, seed: int,
                     duration_s: float = 3.0, w_scale: float = 1.0,
                     first: int = 0) -> MonteCarloResult:
    """Runs first .. first + runs − 1 of the seeded tube Monte Carlo (tube_run), summed."""
    result = MonteCarloResult()
    for index in range(first, first + runs):
        result = result.add(tube_run(controller, plant, seed, index, w_scale, duration_s))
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
