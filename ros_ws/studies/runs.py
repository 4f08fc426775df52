"""Many graph runs at once: each an ordinary scenario file written into the study's folder, run
by the launcher in a process of its own on a domain id of its own, and reported from its bag;
the study then tabulates the metrics (delays, montecarlo, swing_up_starts)."""
from __future__ import annotations

import dataclasses
import multiprocessing
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from pathlib import Path

import yaml

from ros_ws.graph import progress
from ros_ws.graph.scenario import load_scenario


def write_scenario(path: Path, base: str, **changes) -> Path:
    scenario = dataclasses.replace(load_scenario(base), **changes)
    data = dataclasses.asdict(scenario)
    for key in ("name", "source", "plant_file", "design_plant_file"):   # (the paper's rig)
        data.pop(key)
    if not data["fallback"]:
        data.pop("fallback")
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def _run_one(scenario_file: str, out_dir: str, domain_id: int | None) -> dict:
    """In a worker process: one launcher run and its report, on ``domain_id`` or (None) a
    private one the run claims (not the shell's: the study's graphs run side by side)."""
    import os

    from ros_ws.graph import run
    from ros_ws.report import write_report

    env = dict(os.environ)
    env.pop("ROS_DOMAIN_ID", None)
    if domain_id is not None:
        env["ROS_DOMAIN_ID"] = str(domain_id)
    result = run(load_scenario(scenario_file), Path(out_dir), progress=False, env=env)
    return write_report(result.out_dir)


def _build_first(jobs: list[tuple[Path, Path]]) -> None:
    """What the jobs' nodes need, built once here: the graphs in parallel then find it in the
    cache rather than all building it at once."""
    from ros_ws.graph.build import ensure_built
    from ros_ws.graph.scenario import run_parameters

    for scenario_file, out in jobs:
        scenario = load_scenario(str(scenario_file))
        ensure_built(run_parameters(scenario, Path(out) / "bag"), scenario.nodes)


def run_all(jobs: list[tuple[Path, Path]], parallel: int) -> list[dict]:
    """Run (scenario file, out dir) jobs, ``parallel`` graphs at once, each on a domain id it
    claims on this machine while it runs (interfaces.ros_env.claim_private_domain): two graphs
    never share one, however the pool schedules them."""
    if jobs:
        progress.show(f"{len(jobs)} graph runs, {parallel} at once, into {jobs[0][1].parent}",
                      last=True)
    _build_first(jobs)
    results: list[dict | None] = [None] * len(jobs)
    context = multiprocessing.get_context("spawn")
    # at most ``parallel`` runs handed to the pool at a time: a run handed over starts at once,
    # so on Ctrl-C (which reaches the running graphs too) no queued run starts after it
    waiting = list(enumerate(jobs))[::-1]
    running: dict = {}
    with ProcessPoolExecutor(max_workers=parallel, mp_context=context) as pool:
        while waiting or running:
            while waiting and len(running) < parallel:
                i, (scenario, out) = waiting.pop()
                running[pool.submit(_run_one, str(scenario), str(out), None)] = i
            finished, _ = wait(running, return_when=FIRST_COMPLETED)
            for future in finished:
                results[running.pop(future)] = future.result()
                done = len(jobs) - len(waiting) - len(running)
                progress.show(f"{done} / {len(jobs)} runs done", last=done == len(jobs))
    return results


def markdown_table(header: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)
