"""The NMPC swing-up from seeded starts near hanging: on the model (with the estimate's noise
and a pendulum-mass mismatch) and as graph runs (``furuta study swing-up-starts``)."""
from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from control_nodes.ancillary_gain import scaled_plant
from control_nodes.min_time import CatchSet
from interfaces.plant_params import PlantParams
from interfaces.units import wrap_angle
from ros_ws.studies.closed_loop import simulate_closed_loop
from ros_ws.studies.runs import markdown_table, run_all, write_scenario

# the estimate's error on the model: per-sample white noise of the EKF's typical size
ESTIMATE_NOISE_STD = (0.002, 0.002, 0.05, 0.05)


def random_starts(count: int, seed: int) -> list[np.ndarray]:
    """Near hanging: θ0 and θ1 − π within ±0.5 rad, both rates within ±3 rad/s."""
    rng = np.random.default_rng(seed)
    return [np.array([rng.uniform(-0.5, 0.5), math.pi + rng.uniform(-0.5, 0.5),
                      rng.uniform(-3.0, 3.0), rng.uniform(-3.0, 3.0)]) for _ in range(count)]


@dataclass
class SwingUpRun:
    start: list[float]
    mass_scale: float
    caught_s: float | None          # first sample in the catch set
    peak_arm_rate_rad_s: float
    peak_torque_nm: float


def nmpc_swing_up_run(law, plant: PlantParams, start, mass_scale: float, catch: CatchSet,
                      seed: int, duration_s: float = 3.0) -> SwingUpRun:
    """One swing-up by ``law`` (an NmpcSwingUp, restarted: its phase and guess are chosen
    afresh at the first estimate) on the model with the pendulum mass scaled, answering a
    noisy estimate, until the catch set."""
    law.restart()
    rng = np.random.default_rng(seed)
    noise = np.array(ESTIMATE_NOISE_STD)

    def controller(t, z):
        return law.torque(z + rng.normal(size=4) * noise)

    def caught(t, z):
        return abs(wrap_angle(z[1])) <= catch.angle_rad and abs(z[3]) <= catch.rate_rad_s

    traj = simulate_closed_loop(controller, scaled_plant(plant, mass_scale), start, duration_s,
                                plant.control_period_s, substeps=5, stop=caught)
    done = caught(traj.t[-1], traj.z[-1])
    return SwingUpRun([float(v) for v in start], mass_scale,
                      float(traj.t[-1]) if done else None,
                      float(np.abs(traj.z[:, 2]).max()),
                      float(np.abs(traj.applied).max()) if len(traj.applied) else 0.0)


def swing_up_starts(out: Path, runs: int = 20, parallel: int = 2, seed: int = 20261215,
                    duration_s: float = 4.0) -> tuple[str, dict]:
    """``swing_up_nmpc`` from seeded starts near hanging (ros_ws.studies.swing_up.
    random_starts), each a graph run; (markdown, summary). Each run's bound 2 is the minimum
    time from its own start into the catch set."""
    out.mkdir(parents=True, exist_ok=True)
    starts = random_starts(runs, seed)
    jobs = []
    for i, start in enumerate(starts):
        name = f"start_{i:02d}"
        path = write_scenario(out / f"{name}.yaml", "swing_up_nmpc", duration_s=duration_s,
                               initial_state=[float(v) for v in start], seed=seed + i,
                               description=f"NMPC swing-up from random start {i}")
        jobs.append((path, out / name))
    metrics = run_all(jobs, parallel)
    text, summary = swing_up_starts_table(starts, metrics, seed)
    (out / "swing_up_starts.md").write_text(
        f"# NMPC swing-up from {runs} random starts near hanging (seed {seed}), graph, "
        f"lockstep\n\n" + text + "\n")
    (out / "swing_up_starts.json").write_text(json.dumps(summary, indent=2))
    return text, summary


def swing_up_starts_table(starts, metrics: list[dict], seed: int) -> tuple[str, dict]:
    """(markdown, summary) of the runs: caught means handed over and balanced to the end;
    re-activations (the stabiliser lost the bar and the swing-up caught it again) are
    counted beside."""
    rows, table = [], []
    for i, (start, m) in enumerate(zip(starts, metrics)):
        t, bound = m["swing_up_time_s"], m["swing_up_bound_s"]
        caught = t is not None and m["recovered"]
        rows.append({"start": [float(v) for v in start], "swing_up_time_s": t,
                     "swing_up_bound_s": bound, "caught": caught,
                     "swing_up_reactivations": m["swing_up_reactivations"],
                     "constraint_violations": m["constraint_violations"],
                     "handover_peak_theta1_rad": m["handover_peak_theta1_rad"],
                     "swing_up_step_us_p99": m["swing_up_step_us_p99"]})
        table.append([str(i), str(np.round(start, 2).tolist()),
                      "–" if t is None else f"{t:.2f}", "–" if bound is None else f"{bound:.3f}",
                      "–" if t is None or not bound else f"{t / bound:.2f}",
                      "yes" if caught else "no", str(m["swing_up_reactivations"]),
                      str(m["constraint_violations"])])
    times = [r["swing_up_time_s"] for r in rows if r["caught"]]
    again = sum(1 for r in rows if r["swing_up_reactivations"])
    summary = {"runs": len(rows), "seed": seed, "caught": len(times),
               "with_reactivation": again,
               "median_s": float(np.median(times)) if times else None,
               "max_s": max(times) if times else None, "rows": rows}
    text = markdown_table(["run", "start [θ0, θ1, θ̇0, θ̇1]", "hand-over s", "bound 2 s", "ratio",
                   "caught and balanced to the end", "re-activations", "violations"], table)
    text += f"\n\n{len(times)}/{len(rows)} caught ({again} after a re-activation)"
    if times:
        text += f"; hand-over median {summary['median_s']:.2f} s, max {summary['max_s']:.2f} s."
    return text, summary
