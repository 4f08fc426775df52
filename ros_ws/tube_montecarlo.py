"""``furuta montecarlo --model``: the tube's constraint guarantee by Monte Carlo on the model
(no graph), on a Dask cluster: a LocalCluster on this machine by default, or the scheduler at
``--scheduler ADDRESS``, so a user with a cluster can run 100,000 runs.

Runs are the seeded ``tube_run``s of control_nodes.analysis.evaluation: run i of seed s is the
same on whichever worker computes it. They are sent in chunks; each worker builds the T-NMPC
once (module-level, compiled code from the cache) and keeps it. Three disturbance levels:
inside W (the random part of W_e, its vertices included, and the mass box: no violation is
allowed), 1.5 W, 2 W and 4 W (violations expected, counted).
"""
from __future__ import annotations

import json
import time
from pathlib import Path

from control_nodes.analysis.evaluation import MonteCarloResult, tube_monte_carlo
from interfaces.config import ConfigError
from ros_ws import progress

W_SCALES = (1.0, 1.5, 2.0, 4.0)
SCHEDULER_TIMEOUT_S = 10.0
_CONTROLLER = {}


def _controller():
    """The worker's T-NMPC (built on first use, kept for its later chunks)."""
    if "c" not in _CONTROLLER:
        from control_nodes.tnmpc import TubeNmpc, load_tnmpc_config
        from interfaces.plant_params import load_plant_params

        plant = load_plant_params()
        _CONTROLLER["c"] = (TubeNmpc(plant, load_tnmpc_config(plant)), plant)
    return _CONTROLLER["c"]


def run_chunk(seed: int, first: int, count: int, w_scale: float) -> MonteCarloResult:
    controller, plant = _controller()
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
        label = "inside W" if float(scale) == 1.0 else f"{scale} × W"
        w = r["worst"]
        lines.append(f"| {label} | {r['runs']} | {r['violations']} | {r['active']} | "
                     f"{r['recentres']} | {r['qp_failures']} | {r['feasible_at_start']} | "
                     f"{r['feasibility_lost']} | {w['theta1']:.3f} | {w['arm_rate']:.2f} | "
                     f"{w['pendulum_rate']:.2f} | {w['torque']:.2f} |")
    lines += ["", "Z: |θ1| ≤ the certified grid's end, |θ̇0| ≤ the arm-rate limit, |θ̇1| ≤ the "
              "tube's pendulum-rate bound, |τ| ≤ the torque limit (tnmpc.yaml). Recursive "
              "feasibility is measured: a run whose first QP needs no slack, and whose later QPs "
              "never do, stayed feasible with the terminal set Z̄_N throughout."]
    text = "\n".join(lines)
    out.mkdir(parents=True, exist_ok=True)
    (out / "tube_montecarlo.json").write_text(json.dumps(
        {"runs_per_level": runs, "seed": seed, "levels": results}, indent=1))
    (out / "tube_montecarlo.md").write_text(text + "\n")
    return text
