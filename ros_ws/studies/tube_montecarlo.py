"""``furuta montecarlo --model``: the tube's constraint guarantee by Monte Carlo on the model
(no graph), on a Dask cluster: a LocalCluster on this machine by default, or the scheduler at
``--scheduler ADDRESS``, so a user with a cluster can run 100,000 runs.

Runs are the seeded ``tube_run``s of ros_ws.studies.tube_montecarlo: run i of seed s is the
same on whichever worker computes it. They are sent in chunks; each worker builds the T-NMPC
once (module-level, compiled code from the cache) and keeps it. Disturbance levels:

* inside W (the random part of W_e, its vertices included, and the mass box: no violation is
  allowed), 1.5 W, 2 W and 4 W (violations expected, counted): the set the tube was designed
  for, added to the nominal model;
* ``mismatch``: no draw from W at all. The plant that runs has its pendulum mass and inertia
  scaled in [0.9, 1.1] and its arm friction in [0.5, 2]; the controller gets the estimator's
  estimate from the rig's sensor models on that plant (ros_ws.studies.model_estimate), its
  command acts after the rig's lockstep delay, and the campaign's push hits the tip at a random
  time in either direction. What the constraints do there is measured, not guaranteed (the
  certificate's mass box is narrower and pushes are outside W).
"""
from __future__ import annotations

import json
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from control_nodes.tnmpc import TubeNmpc
from interfaces.config import ConfigError
from interfaces.plant_params import PlantParams
from ros_ws.graph import progress
from ros_ws.studies.closed_loop import simulate_closed_loop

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
    return _outcome(controller, traj, reached, failed, softened, recentres, clips)


def _outcome(controller: TubeNmpc, traj, reached: list, failed: list, softened: list,
             recentres: int, clips: int) -> MonteCarloResult:
    """One run's result: a violation is a state outside Z, a torque request outside U, or a
    request the actuator clipped (asked beyond U)."""
    cfg = controller.config
    worst_state = np.abs(traj.z).max(axis=0)
    worst = dict(zip(WORST_KEYS, (*map(float, worst_state[1:]), float(np.abs(traj.u).max()))))
    violated = (np.any(worst_state > cfg.state_limits + VIOLATION_TOLERANCE)
                or worst["torque"] > cfg.torque_limit_nm + VIOLATION_TOLERANCE
                or controller.actuator_clips > clips)
    feasible = not softened[0]
    return MonteCarloResult(1, int(violated), int(any(reached)), worst,
                            controller.recentre_count - recentres, int(sum(failed)),
                            int(feasible), int(feasible and any(softened[1:])))


MISMATCH = "mismatch"          # the level drawn from the true mismatch, not from W
MISMATCH_NO_TUBE = "mismatch-no-tube"   # the same runs, the same nominal controller untubed
MASS_SCALE = (0.9, 1.1)
FRICTION_SCALE = (0.5, 2.0)
PUSH_WINDOW_S = (0.5, 1.5)


def mismatch_run(controller: TubeNmpc, plant: PlantParams, seed: int, index: int,
                 duration_s: float = 3.0) -> MonteCarloResult:
    """Run ``index`` of the mismatch level: a function of (seed, index) only. Mass, inertia
    and arm friction scaled (uniform in MASS_SCALE, FRICTION_SCALE), the estimate from the
    sensors on that plant, the rig's lockstep command delay, and the rig's push (its force,
    either direction) at a time uniform in PUSH_WINDOW_S; the initial states of tube_run."""
    from ros_ws.studies.closed_loop import TipPush
    from ros_ws.studies.model_estimate import ModelEstimate
    from ros_ws.studies.push_margins import mismatched_plant

    rng = np.random.default_rng([seed, index, 1])
    mass, inertia = rng.uniform(*MASS_SCALE, 2)
    true_plant = mismatched_plant(plant, {"mass": mass, "inertia": inertia,
                                          "friction": rng.uniform(*FRICTION_SCALE)})
    push = TipPush(rng.uniform(*PUSH_WINDOW_S), plant.push_duration_s,
                   plant.push_force_n * rng.choice((-1.0, 1.0)))
    z0 = rng.uniform([-0.5, -0.25, -2.0, -0.5], [0.5, 0.25, 2.0, 0.5])
    estimate = ModelEstimate(true_plant, plant, int(rng.integers(2**31)))
    controller.reset(0.0, z0)
    recentres = controller.recentre_count
    clips = controller.actuator_clips
    reached, failed, softened, acting = [], [], [], [0.0]

    def law(t, z):
        k = int(round(t / controller.ts))
        out = controller.step(t, estimate(k, z, acting[0]))
        reached.append(abs(out.u_ff + out.u_nm) >= 0.99 * out.input_upper_nm)
        failed.append(not out.success)
        softened.append(not out.success or out.slack > SLACK_TOLERANCE)
        acting[0] = min(max(out.u, -plant.torque_limit_nm), plant.torque_limit_nm)
        return out.u

    traj = simulate_closed_loop(law, true_plant, z0, duration_s, controller.ts,
                                pushes=[push], command_delay_s=plant.lockstep_command_delay_s)
    return _outcome(controller, traj, reached, failed, softened, recentres, clips)


def tube_monte_carlo(controller: TubeNmpc, plant: PlantParams, runs: int, seed: int,
                     duration_s: float = 3.0, w_scale: float | str = 1.0,
                     first: int = 0) -> MonteCarloResult:
    """Runs first .. first + runs − 1 of the seeded tube Monte Carlo (tube_run; mismatch_run
    for the level MISMATCH), summed."""
    result = MonteCarloResult()
    for index in range(first, first + runs):
        run = (mismatch_run(controller, plant, seed, index, duration_s)
               if w_scale in (MISMATCH, MISMATCH_NO_TUBE)
               else tube_run(controller, plant, seed, index, w_scale, duration_s))
        result = result.add(run)
    return result


RUNS = 1000                  # runs per disturbance level
W_SCALES = (1.0, 1.5, 2.0, 4.0, MISMATCH, MISMATCH_NO_TUBE)
SCHEDULER_TIMEOUT_S = 10.0
_CONTROLLER = {}


def _controller(tube: bool = True):
    """The worker's T-NMPC, or the same nominal controller without its tube (built on first
    use, kept for its later chunks)."""
    if tube not in _CONTROLLER:
        from control_nodes.tnmpc import TubeNmpc, load_tnmpc_config
        from interfaces.plant_params import load_plant_params

        plant = load_plant_params()
        _CONTROLLER[tube] = (TubeNmpc(plant, load_tnmpc_config(plant), tube=tube), plant)
    return _CONTROLLER[tube]


def run_chunk(seed: int, first: int, count: int, w_scale: float | str) -> MonteCarloResult:
    controller, plant = _controller(tube=w_scale != MISMATCH_NO_TUBE)
    return tube_monte_carlo(controller, plant, count, seed, w_scale=w_scale, first=first)


def model_monte_carlo(runs: int, seed: int = 0, scheduler: str | None = None,
                      w_scales=W_SCALES, chunk: int = 25, workers: int = 2) -> dict:
    """{w_scale: MonteCarloResult as a dict} over ``runs`` runs per disturbance level."""
    from dask.distributed import Client, LocalCluster, as_completed

    cluster = None
    if scheduler is None:
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                               dashboard_address=None, host="127.0.0.1")
    try:
        client = Client(scheduler or cluster, timeout=SCHEDULER_TIMEOUT_S)
    except (OSError, TimeoutError) as exc:
        if cluster is not None:
            cluster.close()
        raise ConfigError(f"montecarlo --model: no Dask scheduler answers at {scheduler!r} "
                          f"within {SCHEDULER_TIMEOUT_S:g} s ({type(exc).__name__})") from None
    try:
        futures = {}
        for scale in w_scales:
            for first in range(0, runs, chunk):
                future = client.submit(run_chunk, seed, first, min(chunk, runs - first), scale,
                                       pure=False)
                futures[future] = scale
        totals = {scale: MonteCarloResult() for scale in w_scales}
        done, start = 0, time.monotonic()
        for future in as_completed(futures):
            totals[futures[future]] = totals[futures[future]].add(future.result())
            done += 1
            progress.show(f"{done}/{len(futures)} chunks ({time.monotonic() - start:.0f} s)",
                          last=done == len(futures))
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    return {str(scale): vars(result) for scale, result in totals.items()}


def write(out: Path, results: dict, runs: int, seed: int) -> str:
    lines = [f"Tube Monte Carlo on the model: {runs} runs per disturbance level, seed {seed}",
             "", "| disturbance | runs | runs with a violation | tightened bound reached | "
             "re-centres | QP failures | feasible at start | of those, slack needed later | "
             "worst \\|θ1\\| rad | worst \\|θ̇0\\| rad/s | worst \\|θ̇1\\| rad/s | "
             "worst \\|τ\\| N·m |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for scale, r in results.items():
        label = {MISMATCH: "the true mismatch",
                 MISMATCH_NO_TUBE: "the true mismatch, no tube"}.get(
                     scale, "inside W" if scale == "1.0" else f"{scale} × W")
        w = r["worst"]
        lines.append(f"| {label} | {r['runs']} | {r['violations']} | {r['active']} | "
                     f"{r['recentres']} | {r['qp_failures']} | {r['feasible_at_start']} | "
                     f"{r['feasibility_lost']} | {w['theta1']:.3f} | {w['arm_rate']:.2f} | "
                     f"{w['pendulum_rate']:.2f} | {w['torque']:.2f} |")
    lines += ["", "Z: |θ1| ≤ the certified grid's end, |θ̇0| ≤ the arm-rate limit, |θ̇1| ≤ the "
              "tube's pendulum-rate bound, |τ| ≤ the torque limit (tnmpc.yaml). Recursive "
              "feasibility is measured: a run whose first QP needs no slack, and whose later QPs "
              "never do, stayed feasible with the terminal set Z̄_N throughout.", "",
              f"The true mismatch: no draw from W; pendulum mass and inertia × "
              f"[{MASS_SCALE[0]:g}, {MASS_SCALE[1]:g}], arm friction × [{FRICTION_SCALE[0]:g}, "
              f"{FRICTION_SCALE[1]:g}], the estimator's estimate from the sensors on that plant, "
              "the lockstep command delay and the rig's push at a random time in "
              f"[{PUSH_WINDOW_S[0]:g}, {PUSH_WINDOW_S[1]:g}] s, either way. Measured: outside "
              "what the tube is certified for."]
    text = "\n".join(lines)
    out.mkdir(parents=True, exist_ok=True)
    (out / "tube_montecarlo.json").write_text(json.dumps(
        {"runs_per_level": runs, "seed": seed, "levels": results}, indent=1))
    (out / "tube_montecarlo.md").write_text(text + "\n")
    return text
