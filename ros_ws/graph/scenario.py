"""Scenarios (ros_ws/scenarios/*.yaml): initial state, duration, stabiliser, reference, pushes,
seed; and the per-run parameter file the launcher hands every node (--params-file).

A scenario is loaded for one rig (its plant file, ``paper`` by default): a push written as
``force_scale`` is that multiple of the rig's ``disturbance.push_force_n`` (the 6.2 push), so
the same scenario pushes every rig in proportion; ``force_n`` is an absolute force.

Sim-to-real: with a design rig (``design_plant_file``) the plant node runs the rig and every
other node is built from the design rig, as controllers designed from a rig file would run on
the real rig; the two must sense alike (the same sensors at the same rates)."""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from interfaces.config import ConfigError, Section, load_yaml
from interfaces.paths import GRAPH_FILE, SCENARIO_DIR, named_yaml
from interfaces.ros import contract as c
from interfaces.units import of_limit


@dataclass(frozen=True)
class TipPushSpec:
    time_s: float
    force_n: float          # tangential to the arm, at the tip
    duration_s: float


@dataclass(frozen=True)
class KillSpec:
    node: str
    time_s: float                 # simulated time of the SIGKILL
    restart_s: float | None = None


@dataclass(frozen=True)
class FaultSpec:
    """Injected faults (all optional): see sim_node.faults and the launcher's kills."""
    sensor_drop_fraction: float = 0.0
    sensor_nan_fraction: float = 0.0
    blackouts: list[list[float]] = field(default_factory=list)   # [time_s, duration_s]
    command_delay_ms: float = 0.0
    command_jitter_ms: float = 0.0
    kills: list[KillSpec] = field(default_factory=list)


KILLABLE = tuple(n for n in c.NODE_NAMES if n != "plant")   # the plant's exit ends the run


@dataclass(frozen=True)
class Scenario:
    name: str
    description: str
    duration_s: float
    initial_state: list[float]
    stabilizer: str
    reference: dict
    pushes: list[TipPushSpec] = field(default_factory=list)
    seed: int = 0
    source: str = ""
    fallback: str | None = None          # a second stabiliser the supervisor falls back to
    faults: FaultSpec = field(default_factory=FaultSpec)
    parameters: dict = field(default_factory=dict)   # node -> {parameter: value}, over graph.yaml
    plant_file: str = "paper"            # the rig every node is built for: name or rig file
    design_plant_file: str | None = None  # the rig the estimator, the controllers and the
                                          # supervisor are built from, if not plant_file

    @property
    def design_rig(self) -> str:
        """The rig file the nodes other than the plant (and the recorder) are built from."""
        return self.design_plant_file or self.plant_file

    @property
    def tracking(self) -> bool:
        return self.reference.get("type") == "arm_oscillation"

    @property
    def nodes(self) -> list[str]:
        """The run's nodes in start order (the plant last: it waits for its start call)."""
        backup = [self.fallback] if self.fallback else []
        return ["recorder", "estimator", "swing_up", self.stabilizer, *backup, "supervisor",
                "plant"]


def scenario_names() -> list[str]:
    return sorted(p.stem for p in SCENARIO_DIR.glob("*.yaml"))


def resolve(name_or_path: str) -> Path:
    try:
        return named_yaml(name_or_path, SCENARIO_DIR, "scenario", scenario_names())
    except ValueError as exc:
        raise ConfigError(str(exc)) from None


def load_scenario(name_or_path: str, seed: int | None = None,
                  plant_file: str | Path = "paper",
                  design_plant_file: str | Path | None = None) -> Scenario:
    """The scenario for the rig in ``plant_file`` (its pushes in newtons on that rig), its
    controllers built from ``design_plant_file`` if given."""
    from interfaces.plant_params import load_plant_params

    path = resolve(name_or_path)
    rig = load_plant_params(plant_file)
    if design_plant_file is not None:
        _same_senses(rig, load_plant_params(design_plant_file))
    rig_push_n = rig.push_force_n
    root = Section(load_yaml(path), str(path))
    description = root.raw("description", str)
    duration = root.number("duration_s", 0.01, 3600.0)
    z0 = root.numbers("initial_state", 4, -100.0, 100.0)
    if abs(z0[1]) > 2 * math.pi or abs(z0[2]) > 50 or abs(z0[3]) > 50:
        raise root.error("initial_state", f"= {z0} is outside |theta1| <= 2 pi, "
                         "|dtheta0|, |dtheta1| <= 50 rad/s")
    stabilizer = root.choice("stabilizer", c.STABILIZERS)
    ref = root.section("reference")
    kind = ref.choice("type", ("upright", "arm_oscillation"))
    reference = {"type": kind}
    if kind == "arm_oscillation":
        reference["amplitude_deg"] = ref.number("amplitude_deg", 0.0, 90.0)
        reference["period_s"] = ref.number("period_s", 0.1, 600.0)
    pushes = []
    for i, item in enumerate(root.raw("pushes", list)):
        p = Section(item, str(path), f"pushes[{i}].")
        if p.has("force_n") == p.has("force_scale"):
            raise p.error("force_n", "or 'force_scale' (x the rig's push_force_n): give one")
        force = (p.number("force_n", -100.0, 100.0) if p.has("force_n")
                 else of_limit(p.number("force_scale", -1000.0, 1000.0), rig_push_n))
        pushes.append(TipPushSpec(p.number("time_s", 0.0, duration), force,
                                  p.number("duration_s", 0.001, 10.0)))
        p.finish()
    value = root.integer("seed", 0, 2**31 - 1)
    fallback = root.choice("fallback", c.STABILIZERS) if root.has("fallback") else None
    if fallback == stabilizer:
        raise root.error("fallback", f"= {fallback!r} must differ from the stabilizer")
    faults = _faults(root.section("faults"), duration) if root.has("faults") else FaultSpec()
    parameters = root.raw("parameters", dict) if root.has("parameters") else {}
    for node, values in parameters.items():
        if node not in c.NODE_NAMES or not isinstance(values, dict):
            raise root.error("parameters", f"must map node names ({', '.join(c.NODE_NAMES)}) to "
                             f"parameter mappings, got {node!r}: {values!r}")
    root.finish()
    return Scenario(path.stem, description, duration, list(z0), stabilizer, reference,
                    pushes, value if seed is None else seed, str(path), fallback, faults,
                    parameters, str(plant_file),
                    None if design_plant_file is None else str(design_plant_file))


def _same_senses(rig, design) -> None:
    """ConfigError (one line) unless the design rig's nodes can run on the rig's topics: the
    same sensors, at the same rates, and the same control rate."""
    def senses(p):
        rates = {"encoder": p.encoder, "imu": p.imu, "rtk": p.rtk}
        return {"control": p.control_rate_hz,
                **{name: rates[name].rate_hz for name in p.sensors}}

    if senses(rig) != senses(design):
        raise ConfigError(f"--design-plant {design.source}: it senses {senses(design)} (Hz), "
                          f"the plant {rig.source} {senses(rig)}: controllers built for one rig "
                          "read the other's topics only if the two sense alike")


def _faults(sec: Section, duration: float) -> FaultSpec:
    def opt(key: str, lo: float, hi: float) -> float:
        return sec.number(key, lo, hi) if sec.has(key) else 0.0

    blackouts, kills = [], []
    for i, item in enumerate(sec.raw("blackouts", list) if sec.has("blackouts") else []):
        b = Section(item, sec.source, f"faults.blackouts[{i}].")
        blackouts.append([b.number("time_s", 0.0, duration), b.number("duration_s", 0.001, 60.0)])
        b.finish()
    for i, item in enumerate(sec.raw("kills", list) if sec.has("kills") else []):
        k = Section(item, sec.source, f"faults.kills[{i}].")
        node, at = k.choice("node", KILLABLE), k.number("time_s", 0.0, duration)
        restart = None
        if k.has("restart_s") and k.raw("restart_s", (int, float, type(None))) is not None:
            restart = k.number("restart_s", at, duration)
        kills.append(KillSpec(node, at, restart))
        k.finish()
    spec = FaultSpec(opt("sensor_drop_fraction", 0.0, 1.0), opt("sensor_nan_fraction", 0.0, 1.0),
                     blackouts, opt("command_delay_ms", 0.0, 1000.0),
                     opt("command_jitter_ms", 0.0, 1000.0), kills)
    if spec.command_jitter_ms > spec.command_delay_ms:
        raise sec.error("command_jitter_ms", f"= {spec.command_jitter_ms} must not exceed "
                        f"command_delay_ms ({spec.command_delay_ms})")
    return spec


# real time at normal priority: the slice (µs) the loop's nodes ask for, the kernel's smallest
LOOP_FAIR_SLICE_US = 100.0

def run_parameters(scenario: Scenario, bag_dir: Path, lockstep: bool = True,
                   graph_file: Path = GRAPH_FILE, realtime_priority: int = 0) -> dict:
    """Every node's parameters for this run: graph.yaml, then the scenario's values.

    realtime_priority (real-time runs only; 0: none) is the SCHED_FIFO priority of the loop's
    nodes, every node but the recorder, which stays at normal priority (niced) and catches up
    from its queues. In real time the loop's nodes also get the short slice LOOP_FAIR_SLICE_US,
    which they ask for when at normal priority (interfaces.scheduling.set_fair_slice)."""
    params = load_yaml(graph_file)
    for name, section in params.items():
        if not isinstance(section, dict) or "ros__parameters" not in section:
            raise ConfigError(f"{graph_file}: '{name}' must hold 'ros__parameters'")

    def node(name: str) -> dict:
        return params.setdefault(name, {"ros__parameters": {}})["ros__parameters"]

    for name in c.NODE_NAMES:           # every node models the same rig, or the design rig
        node(name)["plant_file"] = (scenario.plant_file if name in ("plant", "recorder")
                                    else scenario.design_rig)

    plant = node("plant")
    plant.update(initial_state=list(scenario.initial_state), duration_s=scenario.duration_s,
                 seed=scenario.seed, lockstep=lockstep, autostart=False, push_frame="arm_link")
    restarts = sorted(float(k.restart_s) for k in scenario.faults.kills
                      if k.restart_s is not None and k.restart_s < scenario.duration_s)
    if lockstep and restarts:      # held there until the restarted node has matched the graph
        plant["hold_times_s"] = restarts
    if scenario.pushes:
        plant["push_times_s"] = [float(p.time_s) for p in scenario.pushes]
        plant["push_forces_n"] = [float(v) for p in scenario.pushes for v in (0.0, p.force_n, 0.0)]
        plant["push_durations_s"] = [float(p.duration_s) for p in scenario.pushes]
    ref = scenario.reference
    reference = {"reference": ref["type"]}
    if "amplitude_deg" in ref:
        reference.update(reference_amplitude_deg=ref["amplitude_deg"],
                         reference_period_s=ref["period_s"])
    for name in c.STABILIZERS:
        node(name).update(reference)
    node("supervisor")["stabilizer"] = scenario.stabilizer
    if scenario.fallback:
        node("supervisor")["fallback"] = scenario.fallback
        node(scenario.fallback)["active_mode"] = "fallback"
    f = scenario.faults
    plant.update(sensor_drop_fraction=f.sensor_drop_fraction,
                 sensor_nan_fraction=f.sensor_nan_fraction,
                 command_delay_s=f.command_delay_ms / 1e3,
                 command_jitter_s=f.command_jitter_ms / 1e3)
    if f.blackouts:      # (a ROS parameter file cannot hold an empty list)
        plant.update(blackout_times_s=[float(b[0]) for b in f.blackouts],
                     blackout_durations_s=[float(b[1]) for b in f.blackouts])
    if not lockstep:   # wall-clock timeouts of the order of one control period
        node("supervisor").update(proposal_timeout_s=0.010, estimate_timeout_s=0.015,
                                  wait_while_alive=False)
        node("estimator")["wait_for_sensors_s"] = 0.004
        for name in c.LOOP_NODES:
            if realtime_priority:
                node(name)["realtime_priority"] = int(realtime_priority)
            # at normal priority (asked, or FIFO not granted): preempting at once when woken
            node(name)["fair_slice_us"] = LOOP_FAIR_SLICE_US
    # The estimator, controllers and supervisor act on message stamps only: no node clock
    # (use_sim_time would give each a /clock reader woken every period). The recorder takes
    # the bag's log time from /clock in lockstep.
    node("recorder").update(output=str(bag_dir), sim_time=lockstep)
    for name, values in scenario.parameters.items():     # the scenario's own overrides
        node(name).update(values)
    if "tnmpc_file" in node("tnmpc"):     # the supervisor's zone is checked against its region
        node("supervisor").setdefault("tnmpc_file", node("tnmpc")["tnmpc_file"])
    return params


def write_parameters(params: dict, path: Path) -> Path:
    path.write_text(yaml.safe_dump(params, sort_keys=False))
    return path
