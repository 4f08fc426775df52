"""``furuta report RUN_DIR``: metrics.json and a figure, from the run's bag and parameters only.

``extract`` reads the bag into arrays, ``limits`` reads the limits the run is judged by from its
params.yaml, ``metrics`` computes one group of metrics per claim, ``figures`` draws the run.
"""
from __future__ import annotations

import json
from pathlib import Path

import yaml

from interfaces.config import ConfigError
from ros_ws.report.extract import RunData, load_run
from ros_ws.report.figures import plot_run
from ros_ws.report.limits import RunLimits, run_limits
from ros_ws.report.metrics import compute_metrics

__all__ = ["RunData", "RunLimits", "compute_metrics", "load_run", "plot_run", "run_limits",
           "write_report"]


def write_report(run_dir: str | Path) -> dict:
    """metrics.json and figure.png in ``run_dir``; the metrics."""
    run_dir = Path(run_dir)
    scenario_file = run_dir / "scenario.yaml"
    if not scenario_file.is_file():
        raise ConfigError(f"{run_dir}: no scenario.yaml: not a run folder")
    scenario = yaml.safe_load(scenario_file.read_text())
    limits = run_limits(run_dir)
    run = load_run(run_dir / "bag")
    metrics = compute_metrics(run, scenario, limits)
    if run.problem:
        metrics["bag_warning"] = run.problem
    (run_dir / "metrics.json").write_text(json.dumps(metrics, indent=2))
    plot_run(run, scenario, limits, run_dir / "figure.png")
    return metrics
