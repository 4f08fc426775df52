"""The limits a run is judged by, read from the run's own parameters (params.yaml): the
actuator's torque limit from the plant file the plant ran with, the state constraints from the
T-NMPC's constraint set Z (the arm rate; the pendulum's angle and rate, the certified region),
the catch zone from the supervisor's settings."""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path

import yaml

from control_nodes.ros.controller_node import SwingUpParameters
from control_nodes.supervisor import SupervisorSettings, resolve_rates
from control_nodes.tnmpc import DEFAULT_TNMPC_FILE, CertifiedRegion, load_tnmpc_config
from interfaces.plant_params import DEFAULT_PLANT_FILE, PlantParams, load_plant_params


@dataclass(frozen=True)
class RunLimits:
    plant: PlantParams
    torque_limit_nm: float
    arm_rate_limit_rad_s: float
    catch_angle_rad: float
    pendulum_angle_limit_rad: float
    pendulum_rate_limit_rad_s: float
    catch_rate_rad_s: float = math.nan      # resolved: the certified region's unless set
    swing_up_controller: str = ""


def _node(params: dict, name: str) -> dict:
    return (params.get(name) or {}).get("ros__parameters") or {}


def run_limits(run_dir: Path, plant_file: str | Path = DEFAULT_PLANT_FILE) -> RunLimits:
    """The limits of the run in ``run_dir`` (its params.yaml; the defaults, on the rig of
    ``plant_file``, where it has none)."""
    path = Path(run_dir) / "params.yaml"
    params = yaml.safe_load(path.read_text()) if path.is_file() else {}
    plant = load_plant_params(_node(params, "plant").get("plant_file", plant_file))
    tnmpc = load_tnmpc_config(plant, _node(params, "tnmpc").get("tnmpc_file",
                                                                DEFAULT_TNMPC_FILE))
    fields = {f.name for f in dataclasses.fields(SupervisorSettings)}
    designed = load_plant_params(_node(params, "supervisor").get("plant_file", plant.source))
    supervisor = resolve_rates(SupervisorSettings(**{
        k: v for k, v in _node(params, "supervisor").items() if k in fields}),
        CertifiedRegion.of(tnmpc).release_rate(math.nan),
        designed.estimate_error_half_widths[3])
    controller = _node(params, "swing_up").get("controller", SwingUpParameters.controller)
    return RunLimits(plant, plant.torque_limit_nm, float(tnmpc.state_limits[2]),
                     supervisor.catch_angle_rad, float(tnmpc.state_limits[1]),
                     float(tnmpc.state_limits[3]), supervisor.catch_rate_rad_s, controller)
