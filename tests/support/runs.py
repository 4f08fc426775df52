"""Scenario files and graph runs for the tests: a scenario written from a few fields, run by
the launcher and reported, with the checks every T-NMPC run must pass."""
from __future__ import annotations

import math
import sys
from pathlib import Path

import yaml

from ros_ws.graph import run
from ros_ws.graph.scenario import load_scenario
from ros_ws.report import write_report
from support import ROOT  # noqa: F401 (the tests import it from here too)

FURUTA = str(Path(sys.executable).parent / "furuta")
HANGING = [0.0, -math.pi, 0.0, 0.0]


def scenario_file(tmp_path: Path, name: str, **fields) -> str:
    data = {"description": name, "duration_s": 6.0, "initial_state": HANGING,
            "stabilizer": "tnmpc", "reference": {"type": "upright"}, "pushes": [], "seed": 7}
    data.update(fields)
    path = tmp_path / f"{name}.yaml"
    path.write_text(yaml.safe_dump(data))
    return str(path)


def run_scenario(tmp_path: Path, name: str, realtime: bool = False, plant_file=None,
                 **fields) -> dict:
    """One graph run and its metrics. Every T-NMPC run here (the campaign's T-NMPC scenarios,
    shortened) checks that the T-NMPC's torque never needed its final clip to the actuator
    limit (its own count, from its diagnostics in the bag): u = ū + sat_V(K e) stayed inside
    the limit by the tube's budget, as the certificate says, in every scenario."""
    rig = {} if plant_file is None else {"plant_file": plant_file}
    scenario = load_scenario(scenario_file(tmp_path, name, **fields), **rig)
    result = run(scenario, tmp_path / f"run_{name}", progress=False, realtime=realtime)
    metrics = write_report(result.out_dir)
    assert metrics["bag_complete"], metrics
    if scenario.stabilizer == "tnmpc":
        assert metrics["tnmpc_actuator_clips"] == 0, metrics
    return metrics
