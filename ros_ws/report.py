"""``furuta report RUN_DIR``: metrics.json and a figure, from the run's bag only.

Figures follow the paper's Figs. 12–14: arm and pendulum angles and rates, torque, mode, with
the constraint lines and the T-NMPC's tube-tightened torque bound.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml
from rclpy.serialization import deserialize_message

from interfaces import contract as c
from ros_ws.bag.reader import BagReader

ARM_RATE_LIMIT_RAD_S = 15.0
TORQUE_LIMIT_NM = 10.0
ZONE_RAD = math.pi / 6
TRACKING_SETTLE_S = 0.5   # tracking bounds are taken after the start-up transient


def _ns(stamp) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def _wrap(a):
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


STABILISING = ("stabilize", "fallback")     # modes in which a stabiliser is in charge


@dataclass
class RunData:
    t: np.ndarray                    # truth sample times, s
    z: np.ndarray                    # true state
    applied: np.ndarray              # torque applied over the period ending at t
    cmd_t: np.ndarray
    cmd: np.ndarray
    proposals: dict[str, list[tuple[float, float]]] = field(default_factory=dict)
    events: list[tuple[float, str, str]] = field(default_factory=list)   # (t, mode, reason)
    solve_us: dict[str, list[float]] = field(default_factory=dict)
    tube_t: list[float] = field(default_factory=list)
    tube_u_upper: list[float] = field(default_factory=list)
    latency_ms: list[float] = field(default_factory=list)
    plant: dict = field(default_factory=dict)        # the plant's last diagnostics
    estimator: dict = field(default_factory=dict)    # the estimator's last, + degraded_episodes
    wall_s: float = 0.0
    sim_s: float = 0.0
    problem: str = ""


def load_run(bag_dir: Path) -> RunData:
    reader = BagReader(bag_dir)
    truth, cmds, events = [], [], []
    solve: dict[str, list[float]] = {}
    tube_t, tube_u = [], []
    sensor_wall: dict[int, int] = {}
    latency = []
    clock_wall = []
    proposals: dict[str, list[tuple[float, float]]] = {}
    plant_diag: dict = {}
    estimator_diag: dict = {}
    types = {c.absolute_name(t): t.type for t in c.ALL_TOPICS}
    for m in reader.messages():
        kind = types.get(m.topic)
        if kind is None:
            continue
        if m.topic == "/clock":
            clock_wall.append((m.log_time_ns, m.publish_time_ns))
            continue
        msg = deserialize_message(m.data, kind)
        if m.topic == c.absolute_name(c.TRUE_STATE):
            truth.append((_ns(msg.header.stamp) / 1e9, *msg.position, *msg.velocity, msg.effort[0]))
        elif m.topic == c.absolute_name(c.JOINT_STATES):
            sensor_wall[_ns(msg.header.stamp)] = m.publish_time_ns
        elif m.topic == c.absolute_name(c.COMMAND):
            ns = _ns(msg.header.stamp)
            cmds.append((ns / 1e9, msg.effort[0] if msg.effort else float("nan")))
            if ns in sensor_wall and m.publish_time_ns:
                latency.append((m.publish_time_ns - sensor_wall[ns]) / 1e6)
        elif m.topic == c.absolute_name(c.PLANT_DIAGNOSTICS):
            plant_diag = {kv.key: kv.value for kv in msg.status[0].values}
        elif m.topic == c.absolute_name(c.ESTIMATOR_DIAGNOSTICS):
            values = {kv.key: kv.value for kv in msg.status[0].values}
            if values.get("degraded") == "True" and estimator_diag.get("degraded") != "True":
                estimator_diag["degraded_episodes"] = estimator_diag.get("degraded_episodes", 0) + 1
            estimator_diag.update(values)
        elif m.topic == c.absolute_name(c.SUPERVISOR_EVENTS):
            values = {kv.key: kv.value for kv in msg.status[0].values}
            events.append((_ns(msg.header.stamp) / 1e9, values.get("mode", ""),
                           values.get("reason", "")))
        elif m.topic.startswith("/controllers/") and m.topic.endswith("/torque"):
            proposals.setdefault(m.topic.split("/")[2], []).append(
                (_ns(msg.header.stamp) / 1e9, msg.effort[0]))
        elif m.topic.startswith("/controllers/") and m.topic.endswith("/diagnostics"):
            name = m.topic.split("/")[2]
            values = {kv.key: kv.value for kv in msg.status[0].values}
            if values.get("active") == "True" or name == "swing_up":
                solve.setdefault(name, []).extend(
                    float(v) for v in values.get("solve_times_us", "").split())
            if "input_upper_nm" in values:
                tube_t.append(_ns(msg.header.stamp) / 1e9)
                tube_u.append(float(values["input_upper_nm"]))
    if not truth:
        from ros_ws.bag.writer import BagError

        raise BagError(f"{bag_dir}: no {c.TRUE_STATE.name} messages: not a run of this graph")
    a = np.array(truth)
    cmd = np.array(cmds) if cmds else np.zeros((0, 2))
    wall = sim = 0.0
    if len(clock_wall) > 1:
        sim = (clock_wall[-1][0] - clock_wall[0][0]) / 1e9
        wall = (clock_wall[-1][1] - clock_wall[0][1]) / 1e9
    return RunData(t=a[:, 0], z=a[:, 1:5], applied=a[:, 5], cmd_t=cmd[:, 0], cmd=cmd[:, 1],
                   proposals=proposals, events=events, solve_us=solve, tube_t=tube_t,
                   tube_u_upper=tube_u, latency_ms=latency, plant=plant_diag, estimator=estimator_diag, wall_s=wall,
                   sim_s=sim, problem=reader.contents.problem)


def _percentile(values, q):
    return float(np.percentile(values, q)) if len(values) else None


def compute_metrics(run: RunData, scenario: dict) -> dict:
    theta1 = _wrap(run.z[:, 1])
    hanging_start = abs(abs(float(_wrap(scenario["initial_state"][1]))) - math.pi) < 0.5
    stabilize = [e for e in run.events if e[1] == "stabilize"]
    captured = stabilize[0][0] if stabilize else None
    metrics: dict = {"scenario": scenario.get("name", ""), "stabilizer": scenario["stabilizer"]}
    metrics["swing_up_time_s"] = captured if hanging_start else None
    if hanging_start and captured is not None:
        before = run.t <= captured
        rate = run.z[before, 3]
        rate = rate[np.abs(rate) > 1e-3]
        metrics["swings"] = int(np.count_nonzero(np.diff(np.sign(rate)) != 0))
    else:
        metrics["swings"] = None
    pushes = scenario.get("pushes") or []
    start = pushes[0]["time_s"] if pushes else (captured or 0.0)
    after = run.t >= start
    if scenario["reference"]["type"] == "arm_oscillation":
        from control_nodes.reference import ArmOscillation
        from interfaces.plant_params import load_plant_params

        ref = ArmOscillation(load_plant_params(), math.radians(scenario["reference"]["amplitude_deg"]),
                             scenario["reference"]["period_s"])
        zr, _ = ref.at(run.t)
        settled = run.t >= TRACKING_SETTLE_S
        metrics["max_abs_tracking_error_deg"] = float(
            np.degrees(np.abs(run.z[settled, 0] - zr[settled, 0]).max()))
        metrics["max_abs_theta1_deg"] = float(np.degrees(np.abs(theta1[settled]).max()))
        metrics["max_abs_dtheta1_deg_s"] = float(np.degrees(np.abs(run.z[settled, 3]).max()))
        e_theta1 = theta1 - zr[:, 1]
    else:
        metrics["max_abs_tracking_error_deg"] = None
        e_theta1 = theta1
    metrics["max_abs_e_theta1_rad"] = float(np.abs(e_theta1[after]).max()) if after.any() else None
    metrics["max_abs_e_dtheta1_rad_s"] = (float(np.abs(run.z[after, 3]).max())
                                          if after.any() else None)
    in_stab = np.zeros(len(run.t), dtype=bool)
    mode, k = "swing_up", 0
    for i, t in enumerate(run.t):
        while k < len(run.events) and run.events[k][0] <= t:
            mode = run.events[k][1]
            k += 1
        in_stab[i] = mode in STABILISING
    violations = int(np.count_nonzero(in_stab & (np.abs(run.z[:, 2]) > ARM_RATE_LIMIT_RAD_S)))
    asked = run.proposals.get(scenario["stabilizer"], [])
    stab_times = run.t[in_stab]
    over = [t for t, u in asked if abs(u) > TORQUE_LIMIT_NM + 1e-9
            and len(stab_times) and np.min(np.abs(stab_times - t - 0.01)) < 1e-6]
    violations += len(over)
    metrics["constraint_violations"] = violations
    metrics["torque_requests_over_limit"] = len(over)
    metrics["mode_switches"] = len(run.events)
    metrics["swing_up_reactivations"] = sum(1 for e in run.events
                                            if e[1] == "swing_up" and captured is not None
                                            and e[0] > captured)
    metrics["safe_actions"] = sum(1 for e in run.events if e[1] == "safe")
    metrics["fallback_switches"] = sum(1 for e in run.events if e[1] == "fallback")
    metrics["recovered"] = bool(mode in STABILISING and abs(theta1[-1]) < 0.1)
    solve = run.solve_us.get(scenario["stabilizer"], [])
    metrics["solve_time_us_p50"] = _percentile(solve, 50)
    metrics["solve_time_us_p99"] = _percentile(solve, 99)
    # measured by the plant: its samples published -> the command for them arrived (wall)
    for q in ("50", "99"):
        value = run.plant.get(f"latency_ms_p{q}")
        metrics[f"sensor_to_command_latency_ms_p{q}"] = (float(value) if value not in (None, "nan")
                                                         else None)
    metrics["faults"] = _fault_counts(run)
    metrics["missed_periods"] = int(run.plant.get("missed_periods", 0))
    metrics["periods"] = int(run.plant.get("periods", 0))
    metrics["real_time_factor"] = run.sim_s / run.wall_s if run.wall_s > 0 else None
    return metrics


def _fault_counts(run: RunData) -> dict:
    """What the plant injected or rejected and what the estimator coasted over or rejected."""
    plant_keys = ("dropped", "corrupted", "blacked_out", "delayed_commands",
                  "watchdog_zeroed_periods", "rejected_nonfinite", "rejected_stamp_backwards",
                  "rejected_stamp_future", "lockstep_timeouts")
    out = {f"plant_{k}": int(run.plant[k]) for k in plant_keys if k in run.plant}
    for k in ("rejected_nonfinite", "rejected_late", "incomplete_periods", "coasted_periods",
              "degraded_episodes"):
        if k in run.estimator:
            out[f"estimator_{k}"] = int(run.estimator[k])
    return out


def plot_run(run: RunData, scenario: dict, path: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(5, 1, figsize=(9, 10), sharex=True)
    t = run.t
    th1_deg = np.degrees(_wrap(run.z[:, 1]))
    axes[0].plot(t, np.degrees(run.z[:, 0]), label=r"$\theta_0$")
    if scenario["reference"]["type"] == "arm_oscillation":
        from control_nodes.reference import ArmOscillation
        from interfaces.plant_params import load_plant_params

        ref = ArmOscillation(load_plant_params(), math.radians(scenario["reference"]["amplitude_deg"]),
                             scenario["reference"]["period_s"])
        axes[0].plot(t, np.degrees(ref.at(t)[0][:, 0]), "k--", lw=1, label="reference")
    axes[0].set_ylabel("arm angle (deg)")
    axes[1].plot(t, th1_deg, color="C1")
    for s in (-1, 1):
        axes[1].axhline(s * 30, color="g", ls=":", lw=1)
    axes[1].set_ylabel("pendulum angle (deg)")
    axes[2].plot(t, run.z[:, 2], color="C2")
    for s in (-1, 1):
        axes[2].axhline(s * ARM_RATE_LIMIT_RAD_S, color="g", ls=":", lw=1)
    axes[2].set_ylabel("arm rate (rad/s)")
    axes[3].plot(t, run.z[:, 3], color="C3")
    axes[3].set_ylabel("pendulum rate (rad/s)")
    axes[4].step(run.cmd_t, run.cmd, where="post", color="C4", lw=0.8, label="command")
    for s in (-1, 1):
        axes[4].axhline(s * TORQUE_LIMIT_NM, color="g", ls=":", lw=1)
    if run.tube_t:
        tt, uu = np.array(run.tube_t), np.array(run.tube_u_upper)
        axes[4].plot(tt, uu, "r--", lw=0.8, label="tube-tightened bound")
        axes[4].plot(tt, -uu, "r--", lw=0.8)
    axes[4].set_ylabel("torque (N m)")
    axes[4].set_xlabel("time (s)")
    for ax in axes:
        start = 0.0
        mode = "swing_up"
        for ev_t, ev_mode, _ in run.events + [(t[-1], "end", "")]:
            if mode == "stabilize":
                ax.axvspan(start, ev_t, color="0.9", lw=0)
            elif mode == "fallback":
                ax.axvspan(start, ev_t, color="#dde8ff", lw=0)
            elif mode == "safe":
                ax.axvspan(start, ev_t, color="#fdd", lw=0)
            start, mode = ev_t, ev_mode
        ax.grid(alpha=0.3)
    for p in scenario.get("pushes") or []:
        for ax in axes:
            ax.axvline(p["time_s"], color="m", lw=1, alpha=0.6)
    axes[0].legend(loc="upper right", fontsize=8)
    axes[4].legend(loc="upper right", fontsize=8)
    fig.suptitle(f"{scenario.get('name', '')}: {scenario.get('description', '')}\n"
                 "grey: stabiliser active, blue: fallback stabiliser, red: safe stop, "
                 "magenta: push", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def write_report(run_dir: str | Path) -> dict:
    run_dir = Path(run_dir)
    scenario_file = run_dir / "scenario.yaml"
    if not scenario_file.is_file():
        from interfaces.config import ConfigError

        raise ConfigError(f"{run_dir}: no scenario.yaml: not a run folder")
    scenario = yaml.safe_load(scenario_file.read_text())
    run = load_run(run_dir / "bag")
    metrics = compute_metrics(run, scenario)
    if run.problem:
        metrics["bag_warning"] = run.problem
    (run_dir / "metrics.json").write_text(json.dumps(metrics, indent=2))
    plot_run(run, scenario, run_dir / "figure.png")
    return metrics
