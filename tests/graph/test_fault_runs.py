"""Faults survived by the whole graph (every node a process, lockstep, through the launcher).

Each test runs a short scenario with a fault injected and checks what the pendulum did and
that the fault left its trace in the bag (mode, diagnostics, counters).
"""
from __future__ import annotations

import os
import threading

import numpy as np
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.serialization import deserialize_message

from interfaces.ros import contract as c
from interfaces.ros.node import joint_state_cdr, torque_cdr
from interfaces.units import ns_from_stamp
from ros_ws.bag.reader import BagReader, repair
from ros_ws.bag.recorder import serialized_stamp_ns
from ros_ws.graph import run
from ros_ws.graph.scenario import load_scenario
from ros_ws.report import write_report
from support.runs import scenario_file

UPRIGHT = [0.0, 0.05, 0.0, 0.0]


def fault_run(tmp_path, name, env=None, realtime=False, **fields):
    fields.setdefault("initial_state", UPRIGHT)
    fields.setdefault("duration_s", 6.0)
    scenario = load_scenario(scenario_file(tmp_path, name, **fields))
    result = run(scenario, tmp_path / f"run_{name}", progress=False, env=env, realtime=realtime)
    metrics = write_report(result.out_dir)
    print(f"\n{name}: {metrics['faults']}, max |theta1| {metrics['max_abs_e_theta1_rad']:.3f}, "
          f"safe {metrics['safe_actions']}, switches {metrics['mode_switches']}")
    return result, metrics


def messages(bag_dir, topic):
    kind = topic.type
    return [deserialize_message(m.data, kind)
            for m in BagReader(bag_dir).messages([c.absolute_name(topic)])]


def events(bag_dir):
    out = []
    for msg in messages(bag_dir, c.SUPERVISOR_EVENTS):
        values = {kv.key: kv.value for kv in msg.status[0].values}
        out.append((ns_from_stamp(msg.header.stamp) / 1e9, values["mode"], values["reason"]))
    return out


def all_finite(bag_dir, topic) -> bool:
    return all(np.all(np.isfinite([*m.position, *m.velocity, *m.effort]))
               for m in messages(bag_dir, topic))


def test_ten_percent_sensor_dropout_keeps_the_pendulum_up(tmp_path):
    result, m = fault_run(tmp_path, "drop10", faults={"sensor_drop_fraction": 0.1})
    f = m["faults"]
    assert 0.05 < f["plant_dropped"] / (2 * 601) < 0.15          # IMU and encoder samples
    assert f["estimator_coasted_periods"] > 20                   # encoder lost: coasting
    assert m["recovered"] and m["safe_actions"] == 0 and m["max_abs_e_theta1_rad"] < 0.1
    assert all_finite(result.bag_dir, c.ESTIMATE)


def test_half_the_sensor_data_lost_is_coasted_over_and_reported(tmp_path):
    result, m = fault_run(tmp_path, "drop50", faults={"sensor_drop_fraction": 0.5})
    f = m["faults"]
    assert 0.4 < f["plant_dropped"] / (2 * 601) < 0.6
    assert f["estimator_coasted_periods"] > 200
    assert len(messages(result.bag_dir, c.ESTIMATE)) == 601    # an estimate every period
    assert all_finite(result.bag_dir, c.ESTIMATE)


def test_sensor_blackout_leads_to_the_safe_action_and_recovery(tmp_path):
    result, m = fault_run(tmp_path, "blackout", duration_s=8.0,
                          faults={"blackouts": [{"time_s": 3.0, "duration_s": 0.2}]})
    assert m["faults"]["plant_blacked_out"] >= 2 * 20             # 20 periods of IMU + encoder
    assert m["faults"]["estimator_degraded_episodes"] >= 1
    evs = events(result.bag_dir)
    safe = [e for e in evs if e[1] == "safe"]
    assert safe and 3.0 <= safe[0][0] <= 3.2 and "degraded" in safe[0][2]
    assert any(e[1] == "stabilize" and e[0] > safe[0][0] for e in evs)   # caught again
    assert m["recovered"]


def test_non_finite_sensor_fields_are_rejected_and_never_reach_a_controller(tmp_path):
    result, m = fault_run(tmp_path, "nan", faults={"sensor_nan_fraction": 0.05})
    f = m["faults"]
    assert f["plant_corrupted"] > 30
    assert f["estimator_rejected_nonfinite"] == f["plant_corrupted"]
    assert all_finite(result.bag_dir, c.ESTIMATE)
    assert all_finite(result.bag_dir, c.COMMAND)
    # the filter starts from the first good encoder sample: a bad first one (this run's) means
    # no estimate and the safe action for t = 0 only, at once: the estimator says it has none,
    # and nobody waits for the estimate (the plant never steps on its lockstep timeout)
    safe = [e[0] for e in events(result.bag_dir) if e[1] == "safe"]
    assert m["recovered"] and safe == [0.0], safe
    assert f["plant_lockstep_timeouts"] == 0, f


class Intruder(Node):
    """Publishes stale sensor samples and torque commands nobody asked for."""

    def __init__(self, context) -> None:
        super().__init__("intruder", context=context)
        self.sensors = self.create_publisher(c.JOINT_STATES.type, c.JOINT_STATES.name,
                                             c.JOINT_STATES.qos)
        self.commands = self.create_publisher(c.COMMAND.type, c.COMMAND.name, c.COMMAND.qos)
        self.sim_ns = 0
        self.create_subscription(c.CLOCK.type, c.CLOCK.name,
                                 lambda m: setattr(self, "sim_ns", ns_from_stamp(m.clock)),
                                 c.CLOCK.qos)
        self.sent = 0

    def send(self) -> None:
        if self.sim_ns < 10**9:          # from t = 1 s on
            return
        self.sensors.publish(joint_state_cdr(0, [1.0, 1.0], [0.0, 0.0], [0.0, 0.0]))
        self.commands.publish(torque_cdr(0, 10.0))                     # stamp backwards
        self.commands.publish(torque_cdr(3_600 * 10**9, -10.0))        # far in the future
        self.sent += 1


def test_late_samples_and_foreign_commands_are_rejected_and_counted(tmp_path, ros_context,
                                                                     ros_domain):
    intruder = Intruder(ros_context)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(intruder)
    done = threading.Event()

    def pester():
        while not done.is_set():
            intruder.send()
            executor.spin_once(timeout_sec=0.02)

    thread = threading.Thread(target=pester, daemon=True)
    thread.start()
    try:
        result, m = fault_run(tmp_path, "intruder", duration_s=5.0,
                              env=dict(os.environ, ROS_DOMAIN_ID=str(ros_domain)))
    finally:
        done.set()
        thread.join()
        intruder.destroy_node()
    f = m["faults"]
    assert intruder.sent > 10
    assert f["estimator_rejected_late"] > 0
    assert f["plant_rejected_stamp_backwards"] > 0 and f["plant_rejected_stamp_future"] > 0
    assert m["recovered"] and m["max_abs_e_theta1_rad"] < 0.1
    diag = [m.status[0] for m in messages(result.bag_dir, c.DIAGNOSTICS)
            if m.status[0].name == "plant"][-1]
    values = {kv.key: kv.value for kv in diag.values}
    assert values["command_publishers"] == "2" and "publishers" in diag.message


def test_tnmpc_killed_mid_balance_falls_back_to_the_lmpc_and_hands_back(tmp_path):
    result, m = fault_run(tmp_path, "kill_tnmpc", duration_s=10.0, fallback="lmpc",
                          faults={"kills": [{"node": "tnmpc", "time_s": 3.0,
                                             "restart_s": 5.0}]})
    evs = events(result.bag_dir)
    fell = [e for e in evs if e[1] == "fallback"]
    assert fell and 3.0 <= fell[0][0] < 3.5, evs
    # in lockstep the node SIGKILLs itself on its first clock at 3.00 s (the launcher would
    # land the kill as late as a loaded machine lets it lag): it answers every period before
    # (or that one too), the fallback commands the first period it could not answer, and no
    # period goes without a command. (The bag may miss the dead node's last proposals: what a
    # SIGKILLed writer had not yet delivered to the recorder is gone with it.)
    log = (result.out_dir / "faults.log").read_text()
    assert 3.0 <= fell[0][0] <= 3.0 + 0.01 + 1e-9, fell
    stamps = sorted(ns_from_stamp(x.header.stamp) for x in messages(result.bag_dir, c.COMMAND))
    assert np.all(np.diff(stamps) == 10_000_000) and len(stamps) >= 999   # (the last may
    # be cut by the shutdown)
    # the plant held at 5.00 s until the restarted node had matched the graph: its first
    # proposal answers the first estimate after it, and each of its proposals reached the bag
    proposals = sorted(ns_from_stamp(x.header.stamp)
                       for x in messages(result.bag_dir, c.PROPOSALS["tnmpc"]))
    after = [t for t in proposals if t > 3_000_000_000]
    assert after[0] == 5_010_000_000 and np.all(np.diff(after) == 10_000_000), after[:3]
    back = [e for e in evs if e[1] == "stabilize" and e[0] > fell[0][0]]
    assert back and back[0][2] == "stabiliser back" and back[0][0] >= 5.01, back
    assert m["safe_actions"] == 0 and m["recovered"] and m["max_abs_e_theta1_rad"] < 0.15
    # one kill, one restart, the hold, and no message lost
    lines = log.splitlines()
    assert lines[:2] == ["t = 3.00 s: killed 'tnmpc' (SIGKILL, at its own clock)",
                         "t = 5.00 s: restarted 'tnmpc'"], log
    assert len(lines) == 3 and lines[2].startswith("t = 5.00 s: plant held ") and lines[2].endswith(
        "until the restarted 'tnmpc' had matched the graph"), log


def test_tnmpc_killed_in_real_time_the_lmpc_commands_within_a_period(tmp_path):
    """Real time: the supervisor's proposal timeout is one period (10 ms of wall clock), so
    once the T-NMPC is dead the LMPC commands about 10 ms after the samples, not 0.5 s
    (lockstep's timeout) later. When it died is read from the bag (the period after the
    T-NMPC's last proposal): the launcher, at normal priority beside the loop's SCHED_FIFO
    nodes, lands the kill as late as it lags the plant's clock (70 ms once), and faults.log
    has the launcher's view."""
    result, m = fault_run(tmp_path, "kill_tnmpc_rt", duration_s=5.0, fallback="lmpc",
                          realtime=True, faults={"kills": [{"node": "tnmpc", "time_s": 3.0}]})
    proposals = [ns_from_stamp(x.header.stamp) for x in messages(result.bag_dir, c.TNMPC_TORQUE)]
    unanswered_ns = max(proposals) + 10_000_000
    fell = [e for e in events(result.bag_dir) if e[1] == "fallback"]
    assert fell and 0.0 <= fell[0][0] - unanswered_ns / 1e9 <= 0.05, fell
    sent = {}            # stamp -> when (wall) the plant published the period's first sample
    for msg in BagReader(result.bag_dir).messages([c.absolute_name(c.IMU)]):
        sent[serialized_stamp_ns(msg.data)] = msg.publish_time_ns
    fallback_ns = round(fell[0][0] * 1e9)
    command = next(msg for msg in BagReader(result.bag_dir).messages(
        [c.absolute_name(c.COMMAND)]) if serialized_stamp_ns(msg.data) == fallback_ns)
    waited_ms = (command.publish_time_ns - sent[fallback_ns]) / 1e6
    print(f"last T-NMPC proposal {max(proposals) / 1e9:.2f} s, fallback from "
          f"{fell[0][0]:.2f} s, {waited_ms:.1f} ms")
    assert 9.0 <= waited_ms <= 20.0, waited_ms          # the 10 ms timeout, then at once
    stamps = sorted(ns_from_stamp(x.header.stamp) for x in messages(result.bag_dir, c.COMMAND))
    assert np.all(np.diff(stamps) == 10_000_000) and len(stamps) >= 499
    assert m["max_abs_e_theta1_rad"] < 0.15 and m["recovered"]


def test_supervisor_killed_the_plant_watchdog_zeroes_the_torque(tmp_path):
    result, m = fault_run(tmp_path, "kill_supervisor", duration_s=3.0,
                          faults={"kills": [{"node": "supervisor", "time_s": 2.0}]},
                          parameters={"plant": {"lockstep_timeout_s": 0.05}})
    commands = [ns_from_stamp(x.header.stamp) / 1e9 for x in messages(result.bag_dir, c.COMMAND)]
    last = max(commands)
    assert 1.9 <= last < 2.2
    truth = [(ns_from_stamp(x.header.stamp) / 1e9, x.effort[0])
             for x in messages(result.bag_dir, c.TRUE_STATE)]
    timeout = 0.05
    assert all(u == 0.0 for t, u in truth if t > last + timeout + 0.011)
    assert any(u != 0.0 for t, u in truth if last - 0.1 < t <= last)
    assert m["faults"]["plant_watchdog_zeroed_periods"] > 50


def test_recorder_killed_the_graph_goes_on_and_the_bag_is_recoverable(tmp_path):
    result, m = fault_run(tmp_path, "kill_recorder", duration_s=6.0,
                          faults={"kills": [{"node": "recorder", "time_s": 3.0}]})
    plant_log = (result.out_dir / "logs" / "plant.log").read_text()
    assert "finished 6.000 s of simulation" in plant_log
    assert result.exit_codes["supervisor"] == 0 and result.exit_codes["estimator"] == 0
    reader = BagReader(result.bag_dir)
    stamps = [m.log_time_ns / 1e9 for m in reader.messages([c.absolute_name(c.TRUE_STATE)])]
    assert reader.contents.problem                      # cut short, and said so
    assert 1.0 < max(stamps) <= 3.1
    target, contents = repair(result.bag_dir, tmp_path / "repaired")
    assert contents.topics[c.absolute_name(c.TRUE_STATE)].count == len(stamps)
    assert BagReader(target).contents.problem in (None, "")
