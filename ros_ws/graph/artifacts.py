"""What a run leaves in its folder besides the bag: the scenario and parameters it ran with,
CPU and memory per node, the scheduling each node got, and the faults injected."""
from __future__ import annotations

import dataclasses
import json
import sys
from pathlib import Path

import yaml

from ros_ws.graph.processes import Graph
from ros_ws.graph.scenario import Scenario, write_parameters


def write_inputs(out_dir: Path, scenario: Scenario, params: dict) -> Path:
    """scenario.yaml and params.yaml (what every node was started with); the latter's path."""
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "scenario.yaml").write_text(
        yaml.safe_dump(dataclasses.asdict(scenario), sort_keys=False))
    return write_parameters(params, out_dir / "params.yaml")


def write_usage(out_dir: Path, wall_s: float, cpu_s: dict, memory: list[dict]) -> None:
    """cpu.json (wall time and CPU seconds per node) and memory.json (resident MB over time)."""
    (out_dir / "cpu.json").write_text(json.dumps({"wall_s": wall_s, "cpu_s": cpu_s}, indent=2))
    (out_dir / "memory.json").write_text(json.dumps(memory))


def write_fault_log(out_dir: Path, lines: list[str]) -> None:
    if lines:
        (out_dir / "faults.log").write_text("\n".join(lines) + "\n")


def record_scheduling(graph: Graph, when: str) -> None:
    """scheduling.json: what was asked and what each node got, at the start ("start") and at
    the end of the run ("end"); a real-time run whose loop nodes did not get SCHED_FIFO says so
    at the start (each node's log says why). A controller not in charge runs one priority
    below the others (control_nodes.ros.controller_node)."""
    path = graph.out_dir / "scheduling.json"
    got = graph.scheduling()
    asked = graph.realtime_priority
    record = json.loads(path.read_text()) if when == "end" and path.is_file() else \
        {"requested_fifo_priority": asked}
    record[when] = got
    path.write_text(json.dumps(record, indent=2))
    short = [n for n, how in got.items()
             if asked and n != "recorder" and not how.startswith("SCHED_FIFO ")]
    if short and when == "start":
        print(f"furuta run: real-time scheduling (SCHED_FIFO {asked}) not in effect for "
              f"{', '.join(short)}: {graph.last_log_line(short[0], 'real-time scheduling')}",
              file=sys.stderr, flush=True)


def recorded_rig(bag_dir: Path) -> str | None:
    """The rig a run's bag was recorded on, from the run folder's params.yaml (None where the
    bag has no run folder around it)."""
    params = Path(bag_dir).parent / "params.yaml"
    if not params.is_file():
        return None
    plant = (yaml.safe_load(params.read_text()) or {}).get("plant") or {}
    return (plant.get("ros__parameters") or {}).get("plant_file")


def recorded_design_rig(bag_dir: Path) -> str | None:
    """The rig a run's controllers were built from (its estimator's: the plant's own unless
    the run had a design rig), from params.yaml (None where there is none)."""
    params = Path(bag_dir).parent / "params.yaml"
    if not params.is_file():
        return None
    estimator = (yaml.safe_load(params.read_text()) or {}).get("estimator") or {}
    return (estimator.get("ros__parameters") or {}).get("plant_file")
