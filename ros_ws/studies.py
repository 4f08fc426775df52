"""Studies over many runs of the 6.2 test: transport delay, and a Monte Carlo of pushes.

``furuta delays``: the T-NMPC and the LMPC with a command delay of 2 ± 1 ms and of 10 ms.
``furuta montecarlo``: seeded pushes of random size and direction, each run by both
stabilisers, several graphs at once (each on a domain id of its own).

Every run is an ordinary scenario file written into the study's folder, run by the launcher
in its own process and reported from its bag; the study then tabulates the metrics.
"""
from __future__ import annotations

import dataclasses
import json
import multiprocessing
import random
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

import numpy as np
import yaml

from interfaces.ros_env import PRIVATE_DOMAIN_RANGE
from ros_ws import progress
from ros_ws.scenario import FaultSpec, TipPushSpec, load_scenario

DELAYS_MS = ((0.0, 0.0), (2.0, 1.0), (10.0, 0.0))     # (delay, jitter)


def _write_scenario(path: Path, base: str, **changes) -> Path:
    scenario = dataclasses.replace(load_scenario(base), **changes)
    data = dataclasses.asdict(scenario)
    for key in ("name", "source", "plant_file"):     # (the studies run on the paper's rig)
        data.pop(key)
    if not data["fallback"]:
        data.pop("fallback")
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def _run_one(scenario_file: str, out_dir: str, domain_id: int | None) -> dict:
    """In a worker process: one launcher run and its report."""
    import os

    from ros_ws.launcher import run
    from ros_ws.report import write_report

    env = dict(os.environ)
    if domain_id is not None:
        env["ROS_DOMAIN_ID"] = str(domain_id)
    result = run(load_scenario(scenario_file), Path(out_dir), progress=False, env=env)
    return write_report(result.out_dir)


def run_all(jobs: list[tuple[Path, Path]], parallel: int) -> list[dict]:
    """Run (scenario file, out dir) jobs, ``parallel`` graphs at once on distinct domain ids."""
    lo, hi = PRIVATE_DOMAIN_RANGE
    domains = random.SystemRandom().sample(range(lo, hi + 1), min(parallel, hi - lo + 1))
    results: list[dict | None] = [None] * len(jobs)
    done = 0
    context = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=parallel, mp_context=context) as pool:
        futures = {}
        for i, (scenario, out) in enumerate(jobs):
            futures[pool.submit(_run_one, str(scenario), str(out), domains[i % len(domains)])] = i
        for future in as_completed(futures):
            results[futures[future]] = future.result()
            done += 1
            progress.show(f"{done} / {len(jobs)} runs done", last=done == len(jobs))
    return results


def _table(header: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


# ---- transport delay ---------------------------------------------------------------------

def delay_study(out: Path, parallel: int = 1) -> tuple[str, list[dict]]:
    """The 6.2 test for both stabilisers at each delay; (markdown table, metrics rows)."""
    out.mkdir(parents=True, exist_ok=True)
    jobs, keys = [], []
    for stabilizer in ("tnmpc", "lmpc"):
        for delay, jitter in DELAYS_MS:
            name = f"{stabilizer}_delay_{delay:g}ms"
            path = _write_scenario(out / f"{name}.yaml", f"stabilize_{stabilizer}",
                                   faults=FaultSpec(command_delay_ms=delay,
                                                    command_jitter_ms=jitter),
                                   description=f"6.2 with a {delay:g} ± {jitter:g} ms delay")
            jobs.append((path, out / name))
            keys.append((stabilizer, delay, jitter))
    metrics = run_all(jobs, parallel)
    rows, table = [], []
    for (stabilizer, delay, jitter), m in zip(keys, metrics):
        held = m["recovered"] and m["swing_up_reactivations"] == 0
        rows.append({"stabilizer": stabilizer, "delay_ms": delay, "jitter_ms": jitter,
                     "held": held, **{k: m[k] for k in (
                         "max_abs_e_theta1_rad", "max_abs_e_dtheta1_rad_s",
                         "constraint_violations", "swing_up_reactivations")}})
        table.append([stabilizer.upper().replace("TNMPC", "T-NMPC"), f"{delay:g} ± {jitter:g}",
                      f"{m['max_abs_e_theta1_rad']:.3f}", f"{m['max_abs_e_dtheta1_rad_s']:.2f}",
                      str(m["constraint_violations"]),
                      "yes" if held else f"no ({m['swing_up_reactivations']} swing-up "
                                         "re-activation)"])
    text = _table(["stabiliser", "delay ms", "max \\|e_θ1\\| rad", "max \\|e_θ̇1\\| rad/s",
                   "violations", "held upright"], table)
    (out / "delays.md").write_text("# Command delay, 6.2 test (push 0.7 N × 0.1 s at 5 s)\n\n"
                                   + text + "\n")
    (out / "delays.json").write_text(json.dumps(rows, indent=2))
    return text, rows


# ---- Monte Carlo -------------------------------------------------------------------------

def monte_carlo(out: Path, samples: int = 10, parallel: int = 10, seed: int = 0,
                force_range_n: tuple[float, float] = (0.3, 0.8),
                duration_s: float = 10.0) -> tuple[str, dict]:
    """Paired runs: each push (size and direction from ``seed``) for the T-NMPC and the LMPC."""
    out.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(seed)
    pushes = [(float(rng.uniform(*force_range_n)) * float(rng.choice([-1.0, 1.0])),
               int(rng.integers(0, 2**31 - 1))) for _ in range(samples)]
    push_at = min(5.0, duration_s / 2)
    jobs = []
    for i, (force, noise_seed) in enumerate(pushes):
        for stabilizer in ("tnmpc", "lmpc"):
            name = f"{i:03d}_{stabilizer}"
            path = _write_scenario(out / f"{name}.yaml", f"stabilize_{stabilizer}",
                                   pushes=[TipPushSpec(push_at, force, 0.1)], seed=noise_seed,
                                   duration_s=duration_s,
                                   description=f"Monte Carlo {i}: push {force:+.3f} N")
            jobs.append((path, out / name))
    start = time.monotonic()
    metrics = run_all(jobs, parallel)
    wall = time.monotonic() - start
    by = {"tnmpc": metrics[0::2], "lmpc": metrics[1::2]}
    summary = {"samples": samples, "seed": seed, "parallel": parallel, "wall_s": wall,
               "pushes_n": [p[0] for p in pushes]}
    rows = []
    for name, runs in by.items():
        # a run whose bag lost its tail has no push metric: counted apart, not averaged in
        incomplete = sum(1 for m in runs if m["max_abs_e_theta1_rad"] is None)
        e = np.array([m["max_abs_e_theta1_rad"] for m in runs
                      if m["max_abs_e_theta1_rad"] is not None] or [np.nan])
        held = sum(1 for m in runs if m["recovered"] and m["swing_up_reactivations"] == 0)
        violations = sum(m["constraint_violations"] for m in runs)
        summary[name] = {"max_abs_e_theta1_rad": e.tolist(), "held": held,
                         "constraint_violations": violations, "incomplete_runs": incomplete}
        q = np.percentile(e, [0, 25, 50, 75, 100])
        rows.append([name.upper().replace("TNMPC", "T-NMPC"),
                     " / ".join(f"{v:.3f}" for v in q), f"{held} of {samples}", str(violations),
                     str(incomplete)])
    better = sum(1 for a, b in zip(by["tnmpc"], by["lmpc"])
                 if None not in (a["max_abs_e_theta1_rad"], b["max_abs_e_theta1_rad"])
                 and a["max_abs_e_theta1_rad"] < b["max_abs_e_theta1_rad"])
    summary["tnmpc_smaller_e_theta1"] = better
    text = _table(["stabiliser", "max \\|e_θ1\\| rad: min / q25 / median / q75 / max",
                   "held upright", "constraint violations", "incomplete bags"], rows)
    text += (f"\n\nT-NMPC below the LMPC in {better} of {samples} paired runs; pushes "
             f"{force_range_n[0]}–{force_range_n[1]} N either way, seed {seed}, {parallel} "
             f"graphs at once, {wall:.0f} s wall.")
    (out / "montecarlo.md").write_text("# Monte Carlo of the 6.2 push test\n\n" + text + "\n")
    (out / "montecarlo.json").write_text(json.dumps(summary, indent=2))
    return text, summary


# ---- NMPC swing-up from random starts ------------------------------------------------------

def swing_up_starts(out: Path, runs: int = 20, parallel: int = 2, seed: int = 20261215,
                    duration_s: float = 4.0) -> tuple[str, dict]:
    """``swing_up_nmpc`` from seeded starts near hanging (control_nodes.analysis.swing_up.
    random_starts), each a graph run; (markdown, summary). Each run's bound 2 is the minimum
    time from its own start into the catch set."""
    from control_nodes.analysis.swing_up import random_starts

    out.mkdir(parents=True, exist_ok=True)
    starts = random_starts(runs, seed)
    jobs = []
    for i, start in enumerate(starts):
        name = f"start_{i:02d}"
        path = _write_scenario(out / f"{name}.yaml", "swing_up_nmpc", duration_s=duration_s,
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
    text = _table(["run", "start [θ0, θ1, θ̇0, θ̇1]", "hand-over s", "bound 2 s", "ratio",
                   "caught and balanced to the end", "re-activations", "violations"], table)
    text += f"\n\n{len(times)}/{len(rows)} caught ({again} after a re-activation)"
    if times:
        text += f"; hand-over median {summary['median_s']:.2f} s, max {summary['max_s']:.2f} s."
    return text, summary
