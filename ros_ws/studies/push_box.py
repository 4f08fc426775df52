"""``furuta model push-box``: the box the T-NMPC's states and commands fill in the 6.2 push on
the model, and what a fixed quadratic metric can give over it.

The in-charge region (|θ1| ≤ 0.75 rad, |θ̇0| ≤ 15, |θ̇1| ≤ 6 rad/s, |u| ≤ 10 N·m) admits no
metric below ρ ≈ 1.18 (``furuta model obstruction``). The T-NMPC's own 6.2 run fills a much
smaller box. Over that box, at pendulum mass and inertia × 0.9 and 1.1 each, this reports:

* the rates proven impossible for any metric and any gains, even one gain per point, and the
  rate a metric with its best per-point gains reaches (``rate_bracket``);
* the least rate one metric P and one gain K reach at every point (``single_gain_rate``),
  which is the form a law that does not know the mass must take.

Each is reported for the error (θ1, θ̇0, θ̇1) and with θ0. All of this is on the Jacobians at
the grid's points (``GRID_COUNTS`` per axis times the four mass and inertia corners). Between
the points nothing is bounded. The gain found is not the one the T-NMPC applies. It shows
which region a certificate at ρ ≤ 0.99 could be sought for: the in-charge region cut down to
this box.
"""
from __future__ import annotations

import numpy as np

from control_nodes.certificate_limit import (
    MASS_INERTIA_SPREAD,
    JacobianGrid,
    jacobians,
    rate_bracket,
    single_gain_rate,
)
from control_nodes.tnmpc import TubeNmpc, load_tnmpc_config
from interfaces.plant_params import PlantParams
from interfaces.units import wrap_angle
from ros_ws.studies.closed_loop import TipPush, simulate_closed_loop
from ros_ws.studies.pareto import PUSH_AT_S, RUN_S

GRID_COUNTS = (3, 4, 4, 3)        # points on θ1 ∈ [0, max], θ̇0, θ̇1, u ∈ [−max, max]
AXES = ("|theta1| rad", "|dtheta0| rad/s", "|dtheta1| rad/s", "|u| N*m")


def push_box(plant: PlantParams) -> np.ndarray:
    """max |θ1|, |θ̇0|, |θ̇1| and |u| of the T-NMPC's runs through the 6.2 push at rest, both
    directions, with the lockstep command delay (the state measured exactly)."""
    controller = TubeNmpc(plant, load_tnmpc_config(plant))
    box = np.zeros(4)
    for sign in (1.0, -1.0):
        controller.reset(0.0, np.zeros(4))
        asked: list[float] = []

        def law(t, z, asked=asked):
            asked.append(controller.step(t, z).u)
            return asked[-1]

        traj = simulate_closed_loop(law, plant, np.zeros(4), PUSH_AT_S + RUN_S, controller.ts,
                                    pushes=[TipPush(PUSH_AT_S, plant.push_duration_s,
                                                    sign * plant.push_force_n)],
                                    command_delay_s=plant.lockstep_command_delay_s)
        box = np.maximum(box, [np.abs(wrap_angle(traj.z[:, 1])).max(),
                               np.abs(traj.z[:, 2]).max(), np.abs(traj.z[:, 3]).max(),
                               np.abs(asked).max()])
    return box


def box_rates(plant: PlantParams, box, sample_time_s: float, arm_angle: bool,
              counts: tuple[int, int, int, int] = GRID_COUNTS,
              spread: float = MASS_INERTIA_SPREAD) -> dict:
    """The bracket and the single gain's rate over ``box`` (|θ1|, |θ̇0|, |θ̇1|, |u|)."""
    grid = JacobianGrid(*map(float, box), spread, counts)
    jac = jacobians(plant, grid, sample_time_s, arm_angle)
    bracket = rate_bracket(jac, grid, sample_time_s, arm_angle, iterations=10)
    single = single_gain_rate(jac)
    return {"jacobians": len(jac), "excluded_up_to": bracket.excluded_rho,
            "metric_reaches": bracket.metric_rho,
            "single_gain_reaches": None if single is None else single[0],
            "single_gain": None if single is None else single[2].tolist()}


def _rate(value) -> str:
    return "-" if value is None else f"{value:.4f}"


def push_box_report(plant: PlantParams, show=lambda _: None) -> str:
    """The box, then one row per error set (the module docstring)."""
    ts = load_tnmpc_config(plant).nmpc.sample_time_s
    show("the 6.2 push on the model ...")
    box = push_box(plant)
    lines = [f"The T-NMPC through the 6.2 push ({plant.push_force_n:g} N for "
             f"{plant.push_duration_s:g} s on the tip, both directions, the lockstep delay "
             f"{1000 * plant.lockstep_command_delay_s:g} ms), on the model: "
             + ", ".join(f"{name} <= {value:.3g}" for name, value in zip(AXES, box)) + ".",
             "",
             f"Over that box, pendulum mass and inertia x {1 - MASS_INERTIA_SPREAD:g} and "
             f"{1 + MASS_INERTIA_SPREAD:g} each, "
             + " x ".join(map(str, GRID_COUNTS)) + " points on theta1, dtheta0, dtheta1, u "
             "(the corners included); rates per "
             "sample of ||A_i + B_i K||_P at the grid's points (between them nothing is "
             "bounded):", "",
             "| error | Jacobians | excluded for any metric and gains up to | a metric with "
             "per-point gains reaches | one metric and one gain reach |",
             "|---|---|---|---|---|"]
    for arm_angle in (False, True):
        show(f"rates with{'' if arm_angle else 'out'} theta0 ...")
        r = box_rates(plant, box, ts, arm_angle)
        error = "theta0, theta1, dtheta0, dtheta1" if arm_angle else "theta1, dtheta0, dtheta1"
        lines.append(f"| {error} | {r['jacobians']} | {_rate(r['excluded_up_to'])} | "
                     f"{_rate(r['metric_reaches'])} | {_rate(r['single_gain_reaches'])} |")
    return "\n".join(lines)
