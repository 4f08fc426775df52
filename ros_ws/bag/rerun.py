"""``furuta rerun BAG``: a recorded log's sensors through fresh estimator, controller and
supervisor nodes, in lockstep with the log's own clock, into a new bag, compared with what was
recorded.

What a rig's log is for: the sensors are the log's (the commands no longer act on them: this is
open loop), the nodes are today's code with the run's parameters (``params.yaml`` beside the
bag) or changed ones (``--params FILE``, the graph's parameter-file format). For each recorded
period the driver publishes the encoder, IMU and RTK samples stamped t_k, then /clock t_k (the
plant's order), and waits until the last node of the chain has answered t_k (the supervisor's
command, else the last controller's proposal, else the estimate) before the next period, so
the re-run is deterministic whatever the machine: identical parameters give the recorded
estimates, proposals and commands exactly. The nodes share one process and executor.
"""
from __future__ import annotations

import json
import math
import time
from collections import defaultdict
from pathlib import Path

import numpy as np
import yaml

from control_nodes.interrupt import interrupt_at_safe_points
from interfaces.config import ConfigError
from interfaces.ros import contract as c
from interfaces.units import ns_from_stamp
from interfaces.wire import decode_joint_state
from ros_ws.bag.reader import BagReader
from ros_ws.graph import progress

SENSORS = (c.JOINT_STATES, c.IMU, c.RTK)
ANSWER_TIMEOUT_S = 30.0          # wall clock for one period's answer (the first compiles)
CHAINS = ("estimator", "swing_up", "tnmpc", "lmpc", "supervisor")


def _node_parameters(params_file: Path | None, bag: Path, extra: Path | None) -> dict:
    """{node: {parameter: value}}: the run's params.yaml, then ``extra`` on top."""
    merged: dict = defaultdict(dict)
    for path in (params_file, extra):
        if path is None or not Path(path).is_file():
            continue
        data = yaml.safe_load(Path(path).read_text()) or {}
        if not isinstance(data, dict):
            raise ConfigError(f"{path}: not a parameter file (node: ros__parameters: ...)")
        for node, section in data.items():
            values = (section or {}).get("ros__parameters") or {}
            merged[node].update(values)
    return merged


def _through(bag_topics: set[str], asked: list[str] | None, parameters: dict) -> list[str]:
    recorded = [n for n in c.CONTROLLERS if c.absolute_name(c.PROPOSALS[n]) in bag_topics]
    default = ["estimator", *recorded, "supervisor"]
    nodes = asked or default
    unknown = [n for n in nodes if n not in CHAINS]
    if unknown:
        raise ConfigError(f"rerun --through: unknown node {unknown[0]!r} (one of "
                          f"{', '.join(CHAINS)})")
    if "estimator" not in nodes:
        raise ConfigError("rerun --through: the chain starts at the estimator")
    if "supervisor" in nodes:
        stabilizer = parameters.get("supervisor", {}).get("stabilizer", "tnmpc")
        missing = [n for n in ("swing_up", stabilizer) if n not in nodes]
        if missing:
            raise ConfigError(f"rerun --through: the supervisor needs {missing[0]!r} too")
    return [n for n in CHAINS if n in nodes]


def rerun(bag: str | Path, out: Path, through: list[str] | None = None,
          params: Path | None = None) -> dict:
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.parameter import Parameter

    from interfaces.ros_env import private_domain_id
    from ros_ws.bag.recorder import RecorderNode
    from ros_ws.graph.nodes import node_class

    bag = Path(bag)
    reader = BagReader(bag)
    recorded = reader.read_all()
    topics = {name for name, info in reader.contents.topics.items() if info.count}
    if c.absolute_name(c.JOINT_STATES) not in topics:
        raise ConfigError(f"{bag}: no {c.JOINT_STATES.name} in the bag: nothing to re-run")
    parameters = _node_parameters(bag.parent / "params.yaml", bag, params)
    nodes = _through(topics, through, parameters)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)

    by_period: dict[int, list] = defaultdict(list)
    order = {c.absolute_name(t): i for i, t in enumerate(SENSORS)}
    for m in recorded:
        if m.topic in order:
            by_period[m.log_time_ns].append(m)
    periods = sorted(by_period)

    context = rclpy.Context()
    rclpy.init(context=context, domain_id=private_domain_id())
    made = []
    try:
        for name in nodes:
            overrides = [Parameter(k, value=v) for k, v in parameters.get(name, {}).items()]
            made.append(node_class(name)(context=context, parameter_overrides=overrides))
        rig = parameters.get("estimator", {}).get("plant_file")      # the run's rig
        recorder = RecorderNode(context=context, parameter_overrides=[
            Parameter("output", value=str(out / "bag")), Parameter("sim_time", value=True),
            *([Parameter("plant_file", value=str(rig))] if rig else [])])
        driver = Node("rerun", context=context)
        pubs = {c.absolute_name(t): driver.create_publisher(t.type, t.name, t.qos)
                for t in (*SENSORS, c.CLOCK)}
        answer_topic = (c.COMMAND if "supervisor" in nodes else
                        c.PROPOSALS[nodes[-1]] if nodes[-1] in c.CONTROLLERS else c.ESTIMATE)
        answered: set[int] = set()
        driver.create_subscription(answer_topic.type, answer_topic.name,
                                   lambda m: answered.add(ns_from_stamp(m.header.stamp)),
                                   answer_topic.qos)
        executor = SingleThreadedExecutor(context=context)
        for n in (*made, driver):
            executor.add_node(n)
        with interrupt_at_safe_points() as check:      # a Ctrl-C acts between spins
            def spin(timeout_s: float) -> None:
                check()
                executor.spin_once(timeout_sec=timeout_s)
                recorder.poll()

            deadline = time.monotonic() + 60.0
            # every input has the chain's reader and the recorder's
            while not all(p.get_subscription_count() >= 2 for p in pubs.values()) \
                    or driver.count_publishers(answer_topic.name) == 0:
                spin(0.05)
                if time.monotonic() > deadline:
                    raise ConfigError("rerun: the nodes did not come up within 60 s")
            from rosgraph_msgs.msg import Clock

            missing = 0
            start = time.monotonic()
            for i, ns in enumerate(periods):
                for m in sorted(by_period[ns], key=lambda m: order[m.topic]):
                    pubs[m.topic].publish(m.data)
                pubs[c.absolute_name(c.CLOCK)].publish(Clock(clock=_time(ns)))
                until = time.monotonic() + ANSWER_TIMEOUT_S
                while ns not in answered and time.monotonic() < until:
                    spin(0.01)
                missing += ns not in answered
                if i % 100 == 0:
                    progress.show(f"rerun: {i + 1}/{len(periods)} periods "
                                  f"({time.monotonic() - start:.0f} s)")
            progress.show(f"rerun: {len(periods)}/{len(periods)} periods", last=True)
            settle = time.monotonic() + 0.5
            while time.monotonic() < settle:
                spin(0.01)
        recorder.close()
    finally:
        for n in made:
            n.destroy_node()
        rclpy.shutdown(context=context)
    comparison = compare(recorded, BagReader(out / "bag").read_all(), nodes)
    comparison.update({"bag": str(bag), "through": nodes, "periods": len(periods),
                       "unanswered_periods": missing,
                       "params": str(params) if params else None})
    (out / "rerun.json").write_text(json.dumps(comparison, indent=1))
    (out / "rerun.md").write_text(table(comparison) + "\n")
    figure(recorded, BagReader(out / "bag").read_all(), out / "rerun.png")
    return comparison


def _time(ns: int):
    from builtin_interfaces.msg import Time

    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def _series(messages, topic: c.Topic, values) -> dict[int, np.ndarray]:
    name = c.absolute_name(topic)
    out = {}
    for m in messages:
        if m.topic == name:
            msg = decode_joint_state(m.data)
            out[msg.stamp_ns] = np.asarray(values(msg), dtype=float)
    return out


def _torque(msg):
    return [msg.effort[0] if len(msg.effort) else math.nan]


def _difference(x: np.ndarray, y: np.ndarray) -> float:
    """max |x − y|, a NaN (an empty effort: no torque) equal only to a NaN."""
    if x.shape != y.shape:
        return math.inf
    both = np.isnan(x) & np.isnan(y)
    d = np.where(both, 0.0, np.abs(x - y))
    return float(np.nan_to_num(d, nan=math.inf).max()) if len(d) else 0.0


def compare(recorded, rerun_messages, nodes: list[str]) -> dict:
    """Per topic: stamps in both, max and RMS difference (estimate: every position and
    velocity; proposals and command: the torque)."""
    topics = [("estimate", c.ESTIMATE, lambda m: [*m.position, *m.velocity])]
    topics += [(f"proposal {n}", c.PROPOSALS[n], _torque) for n in nodes if n in c.CONTROLLERS]
    if "supervisor" in nodes:
        topics.append(("command", c.COMMAND, _torque))
    rows = {}
    for label, topic, values in topics:
        a, b = _series(recorded, topic, values), _series(rerun_messages, topic, values)
        common = sorted(set(a) & set(b))
        diff = np.array([_difference(a[k], b[k]) for k in common])
        rows[label] = {"recorded": len(a), "rerun": len(b), "compared": len(common),
                       "max_abs_difference": float(diff.max()) if len(diff) else None,
                       "rms_difference": float(np.sqrt((diff ** 2).mean())) if len(diff)
                       else None}
    return {"topics": rows}


def _fmt(v) -> str:
    return "–" if v is None else f"{v:.3g}"


def table(comparison: dict) -> str:
    lines = [f"Re-run of {comparison['bag']} through {', '.join(comparison['through'])}: "
             f"{comparison['periods']} periods, {comparison['unanswered_periods']} unanswered",
             "", "| topic | recorded | re-run | compared | max \\|difference\\| | RMS |",
             "|---|---|---|---|---|---|"]
    for label, r in comparison["topics"].items():
        lines.append(f"| {label} | {r['recorded']} | {r['rerun']} | {r['compared']} | "
                     f"{_fmt(r['max_abs_difference'])} | {_fmt(r['rms_difference'])} |")
    return "\n".join(lines)


def figure(recorded, rerun_messages, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    topic = c.COMMAND if any(m.topic == c.absolute_name(c.COMMAND) for m in rerun_messages) \
        else c.ESTIMATE
    pick = _torque if topic is c.COMMAND else (lambda m: [m.position[1]])
    a, b = _series(recorded, topic, pick), _series(rerun_messages, topic, pick)
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(8, 5), sharex=True)
    for series, label, style in ((a, "recorded", "-"), (b, "re-run", "--")):
        keys = sorted(series)
        top.plot(np.array(keys) / 1e9, [series[k][0] for k in keys], style, label=label)
    common = sorted(set(a) & set(b))
    bottom.plot(np.array(common) / 1e9, [b[k][0] - a[k][0] for k in common])
    top.set_ylabel("command torque (N·m)" if topic is c.COMMAND else "θ1 estimate (rad)")
    bottom.set_ylabel("re-run − recorded")
    bottom.set_xlabel("time (s)")
    top.legend()
    for ax in (top, bottom):
        ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
