"""A run's bag as arrays: the true state, commands, proposals, supervisor events, solve times,
the tube-tightened bound and the plant's and estimator's last diagnostics. Topics are matched
through the contract (interfaces.ros.contract), never by parsing their names."""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from rclpy.serialization import deserialize_message

from interfaces.ros import contract as c
from interfaces.units import ns_from_stamp
from ros_ws.bag.reader import BagReader
from ros_ws.bag.writer import BagError


@dataclass
class RunData:
    t: np.ndarray                    # truth sample times, s
    z: np.ndarray                    # true state
    applied: np.ndarray              # torque applied over the period ending at t
    cmd_t: np.ndarray
    cmd: np.ndarray
    proposals: dict[str, list[tuple[float, float]]] = field(default_factory=dict)
    events: list[tuple[float, str, str]] = field(default_factory=list)   # (t, mode, reason)
    # per controller, (p50, p99) of its solve times (µs) over each diagnostics window in charge
    solve_us: dict[str, list[tuple[float, float]]] = field(default_factory=dict)
    # the swing-up's windows whether in charge or not: (p50, p99, in charge)
    swing_up_us: list[tuple[float, float, bool]] = field(default_factory=list)
    tube_t: list[float] = field(default_factory=list)
    tube_u_upper: list[float] = field(default_factory=list)
    latency_ms: list[float] = field(default_factory=list)
    plant: dict = field(default_factory=dict)        # the plant's last diagnostics
    controllers: dict = field(default_factory=dict)  # each controller's last diagnostics
    estimator: dict = field(default_factory=dict)    # the estimator's last, + degraded_episodes
    wall_s: float = 0.0
    sim_s: float = 0.0
    problem: str = ""


def _values(msg) -> dict[str, str]:
    return {kv.key: kv.value for kv in msg.status[0].values}


def _seconds(msg) -> float:
    return ns_from_stamp(msg.header.stamp) / 1e9


class _Collector:
    """Reads the messages of one bag into lists, one handler per contract topic."""

    def __init__(self) -> None:
        self.truth: list[tuple] = []
        self.cmds: list[tuple[float, float]] = []
        self.events: list[tuple[float, str, str]] = []
        self.solve: dict[str, list[tuple[float, float]]] = {}
        self.swing_up: list[tuple[float, float, bool]] = []
        self.tube_t: list[float] = []
        self.tube_u: list[float] = []
        self.sensor_wall: dict[int, int] = {}
        self.latency: list[float] = []
        self.clock_wall: list[tuple[int, int]] = []
        self.proposals: dict[str, list[tuple[float, float]]] = {}
        self.plant: dict = {}
        self.controllers: dict[str, dict] = {}
        self.estimator: dict = {}
        self.handlers = {
            c.TRUE_STATE: self.on_truth, c.JOINT_STATES: self.on_encoders,
            c.COMMAND: self.on_command, c.DIAGNOSTICS: self.on_diagnostics,
            c.SUPERVISOR_EVENTS: self.on_event,
            **{topic: (lambda m, msg, n=name: self.on_proposal(n, msg))
               for name, topic in c.PROPOSALS.items()},
        }
        self.by_name = {c.absolute_name(t): t for t in self.handlers}

    def take(self, m) -> None:
        if m.topic == c.absolute_name(c.CLOCK):
            self.clock_wall.append((m.log_time_ns, m.publish_time_ns))
            return
        topic = self.by_name.get(m.topic)
        if topic is not None:
            self.handlers[topic](m, deserialize_message(m.data, topic.type))

    def on_truth(self, m, msg) -> None:
        self.truth.append((_seconds(msg), *msg.position, *msg.velocity, msg.effort[0]))

    def on_encoders(self, m, msg) -> None:
        self.sensor_wall[ns_from_stamp(msg.header.stamp)] = m.publish_time_ns

    def on_command(self, m, msg) -> None:
        ns = ns_from_stamp(msg.header.stamp)
        self.cmds.append((ns / 1e9, msg.effort[0] if msg.effort else float("nan")))
        if ns in self.sensor_wall and m.publish_time_ns:
            self.latency.append((m.publish_time_ns - self.sensor_wall[ns]) / 1e6)

    def on_diagnostics(self, m, msg) -> None:
        """/diagnostics: each node's status, told apart by its name."""
        name = msg.status[0].name
        if name == "plant":
            self.plant = _values(msg)
        elif name == "estimator":
            self.on_estimator(msg)
        elif name in c.CONTROLLERS:
            self.on_controller_diagnostics(name, msg)

    def on_estimator(self, msg) -> None:
        values = _values(msg)
        if values.get("degraded") == "True" and self.estimator.get("degraded") != "True":
            self.estimator["degraded_episodes"] = self.estimator.get("degraded_episodes", 0) + 1
        self.estimator.update(values)

    def on_event(self, m, msg) -> None:
        values = _values(msg)
        self.events.append((_seconds(msg), values.get("mode", ""), values.get("reason", "")))

    def on_proposal(self, name: str, msg) -> None:
        torque = msg.effort[0] if len(msg.effort) else float("nan")   # empty: no valid torque
        self.proposals.setdefault(name, []).append((_seconds(msg), torque))

    def on_controller_diagnostics(self, name: str, msg) -> None:
        values = _values(msg)
        self.controllers[name] = values
        if "solve_time_us_p50" in values:
            active = values.get("active") == "True"
            if active:
                self.solve.setdefault(name, []).append(
                    (float(values["solve_time_us_p50"]), float(values["solve_time_us_p99"])))
            if name == "swing_up":      # in charge or following: (p50, p99, in charge)
                self.swing_up.append((float(values["solve_time_us_p50"]),
                                      float(values["solve_time_us_p99"]), active))
        if "input_upper_nm" in values:
            self.tube_t.append(_seconds(msg))
            self.tube_u.append(float(values["input_upper_nm"]))


def load_run(bag_dir: Path) -> RunData:
    """The run recorded in ``bag_dir``; BagError if it holds no true state (not a run)."""
    reader = BagReader(bag_dir)
    got = _Collector()
    for m in reader.messages():
        got.take(m)
    if not got.truth:
        raise BagError(f"{bag_dir}: no {c.TRUE_STATE.name} messages: not a run of this graph")
    a = np.array(got.truth)
    cmd = np.array(got.cmds) if got.cmds else np.zeros((0, 2))
    wall = sim = 0.0
    if len(got.clock_wall) > 1:
        sim = (got.clock_wall[-1][0] - got.clock_wall[0][0]) / 1e9
        wall = (got.clock_wall[-1][1] - got.clock_wall[0][1]) / 1e9
    return RunData(t=a[:, 0], z=a[:, 1:5], applied=a[:, 5], cmd_t=cmd[:, 0], cmd=cmd[:, 1],
                   proposals=got.proposals, events=got.events, solve_us=got.solve,
                   swing_up_us=got.swing_up,
                   tube_t=got.tube_t, tube_u_upper=got.tube_u, latency_ms=got.latency,
                   plant=got.plant, controllers=got.controllers, estimator=got.estimator,
                   wall_s=wall, sim_s=sim,
                   problem=reader.contents.problem)
