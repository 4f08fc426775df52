"""The whole graph: separate processes over Fast DDS, started by the launcher, in lockstep."""
from __future__ import annotations

import math
import os
import subprocess
import time

import numpy as np
import pytest
import yaml
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.serialization import deserialize_message
from rosgraph_msgs.msg import Clock

from interfaces.ros import contract as c
from ros_ws.bag.reader import BagReader
from ros_ws.graph import run
from ros_ws.graph.scenario import load_scenario
from support.bag_checks import check_bag
from support.graph_tools import spin_until
from support.runs import FURUTA, run_scenario, scenario_file


def test_swing_up_from_rest_and_balance(tmp_path):
    m = run_scenario(tmp_path, "swing_up", duration_s=6.0)
    # the bag as ROS tools read it: paired arrays, /diagnostics, the robot and its frames (the
    # tip by forward kinematics against the RTK fix), the rosbag2 Jazzy layout
    print(check_bag(tmp_path / "run_swing_up" / "bag"))
    print(f"\ngraph swing-up: {m['swing_up_time_s']} s, {m['swings']} reversals, "
          f"RTF {m['real_time_factor']:.2f}, "
          f"latency p99 {m['sensor_to_command_latency_ms_p99']:.1f} ms")
    assert m["swing_up_time_s"] is not None and m["swing_up_time_s"] < 3.0
    assert m["recovered"] and m["constraint_violations"] == 0
    assert m["swing_up_reactivations"] == 0 and m["safe_actions"] == 0


def test_nmpc_swing_up_within_the_target_and_again_after_a_push_out(tmp_path):
    """The NMPC swing-up (beyond the paper): from rest to the hand-over in at most 0.8 s, never
    sooner than the minimum time into the catch set; balanced by the T-NMPC; thrown out of
    the zone by the 6.1 push, swung up again and balanced to the end, within every
    constraint."""
    m = run_scenario(tmp_path, "nmpc", duration_s=5.0,
                     pushes=[{"time_s": 2.5, "force_n": 3.0, "duration_s": 0.1}],
                     parameters={"swing_up": {"controller": "nmpc"}})
    print(f"\ngraph NMPC swing-up: {m['swing_up_time_s']} s (bound 2: "
          f"{m['swing_up_bound_s']:.3f} s), step p50/p99 {m['swing_up_step_us_p50']:.0f}/"
          f"{m['swing_up_step_us_p99']:.0f} us; hand-over peak |theta1| "
          f"{m['handover_peak_theta1_rad']:.2f} rad, |u| {m['handover_peak_torque_nm']:.1f} N*m")
    assert m["swing_up_controller"] == "nmpc"
    assert m["swing_up_bound_s"] < m["swing_up_time_s"] <= 0.8
    assert m["swing_up_reactivations"] == 1 and m["recovered"]
    assert m["constraint_violations"] == 0 and m["safe_actions"] == 0


def test_push_inside_the_zone_does_not_reactivate_swing_up(tmp_path):
    m = run_scenario(tmp_path, "inside", duration_s=8.0,
                     pushes=[{"time_s": 5.0, "force_n": 0.4, "duration_s": 0.1}])
    assert m["swing_up_reactivations"] == 0 and m["recovered"]
    assert 0.05 < m["max_abs_e_theta1_rad"] < math.pi / 6


def test_push_out_of_the_zone_reactivates_swing_up_and_recovers(tmp_path):
    m = run_scenario(tmp_path, "outside", duration_s=14.0,
                     pushes=[{"time_s": 5.0, "force_n": 3.0, "duration_s": 0.1}])
    assert m["swing_up_reactivations"] >= 1 and m["recovered"]


def test_both_stabilisers_ride_out_the_campaign_push(tmp_path):
    from interfaces.plant_params import load_plant_params

    push = [{"time_s": 3.0, "force_n": load_plant_params().push_force_n, "duration_s": 0.1}]
    ours = run_scenario(tmp_path, "tn", duration_s=6.0, initial_state=[0.0] * 4, pushes=push)
    base = run_scenario(tmp_path, "lm", duration_s=6.0, initial_state=[0.0] * 4, pushes=push,
                        stabilizer="lmpc")
    print(f"\ngraph 6.2: T-NMPC {ours['max_abs_e_theta1_rad']:.3f} rad / "
          f"{ours['max_abs_e_dtheta1_rad_s']:.3f} rad/s, LMPC {base['max_abs_e_theta1_rad']:.3f}"
          f" / {base['max_abs_e_dtheta1_rad_s']:.3f}")
    assert ours["recovered"] and base["recovered"]
    assert ours["constraint_violations"] == 0 and ours["torque_requests_over_limit"] == 0


def test_the_second_rig_balances_and_rides_out_its_push_in_the_graph(tmp_path):
    """The QUBE-Servo 2, from its rig file alone (DC motor, its own LMI, tube and gains): the
    graph catches it from 0.1 rad and the T-NMPC rides out its 6.2 push (the scenario's
    force_scale x its push_force_n) within every constraint; every node got the rig. (The
    LMPC on the QUBE: tests/test_rigs.py on the model, and the QUBE's campaign.)"""
    from interfaces.paths import RIG_DIR
    from interfaces.plant_params import load_plant_params

    qube = RIG_DIR / "qube_servo2.yaml"
    ours = run_scenario(tmp_path, "qube_tn", plant_file=qube, duration_s=6.0,
                        initial_state=[0.0, 0.1, 0.0, 0.0],
                        pushes=[{"time_s": 3.0, "force_scale": 1.0, "duration_s": 0.1}])
    print(f"\nQUBE 6.2 ({ours['push_force_n']} N): T-NMPC {ours['max_abs_e_theta1_rad']:.3f} "
          f"rad, {ours['max_abs_e_dtheta1_rad_s']:.3f} rad/s")
    assert ours["push_force_n"] == load_plant_params(qube).push_force_n
    assert ours["recovered"] and ours["mode_switches"] == 1
    assert ours["constraint_violations"] == 0 and ours["torque_requests_over_limit"] == 0
    params = yaml.safe_load((tmp_path / "run_qube_tn" / "params.yaml").read_text())
    assert all(section["ros__parameters"]["plant_file"] == str(qube)
               for section in params.values())


def test_the_qube_swings_up_and_balances_on_its_encoders_alone(tmp_path):
    """The QUBE senses with its encoders only: its fuzzy swing-up from rest catches the bar
    within 2.5 s (real QUBEs swing up in about 2 s) and the T-NMPC balances it, on an
    estimate from the encoders alone; its bag holds the encoders' joint states and no IMU or
    RTK topic at all."""
    from interfaces.paths import RIG_DIR

    m = run_scenario(tmp_path, "qube_swing_up", plant_file=RIG_DIR / "qube_servo2.yaml",
                     duration_s=6.0)
    print(f"\nQUBE graph swing-up on its encoders: {m['swing_up_time_s']} s, "
          f"{m['swings']} reversals")
    assert m["swing_up_time_s"] is not None and m["swing_up_time_s"] < 2.5
    assert m["recovered"] and m["constraint_violations"] == 0 and m["safe_actions"] == 0
    reader = BagReader(tmp_path / "run_qube_swing_up" / "bag")
    written = {message.topic for message in reader.read_all()}
    assert {c.absolute_name(c.JOINT_STATES), c.absolute_name(c.ESTIMATE)} <= written
    assert not {c.absolute_name(c.IMU), c.absolute_name(c.RTK)} & set(reader.contents.topics)


# lockstep models the graph's computational delay as one fixed delay (plant.yaml's, in the
# campaign): given the delay a real-time run of the same scenario had (its median), lockstep
# answers the push as that run did: its 6.2 metrics within these (relative). The real run
# goes first: how long its commands take depends on the machine, and lockstep is told that.
LOCKSTEP_VS_REAL_TIME = {"max_abs_e_theta1_rad": 0.05, "max_abs_e_dtheta1_rad_s": 0.10}


def test_lockstep_and_real_time_agree_on_the_campaign_push(tmp_path):
    from interfaces.plant_params import load_plant_params

    push = [{"time_s": 3.0, "force_n": load_plant_params().push_force_n, "duration_s": 0.1}]
    real = run_scenario(tmp_path, "real", realtime=True, duration_s=6.0,
                        initial_state=[0.0] * 4, pushes=push)
    delay_s = real["applied_delay_ms_p50"] / 1e3
    lock = run_scenario(tmp_path, "lock", duration_s=6.0, initial_state=[0.0] * 4, pushes=push,
                        parameters={"plant": {"lockstep_command_delay_s": delay_s}})
    print(f"\n6.2, real time (applied delay p50 {real['applied_delay_ms_p50']:.1f} ms, p99 "
          f"{real['applied_delay_ms_p99']:.1f} ms) vs lockstep (delay "
          f"{lock['lockstep_command_delay_ms']:.1f} ms): "
          + ", ".join(f"{k} {real[k]:.4f} / {lock[k]:.4f}" for k in LOCKSTEP_VS_REAL_TIME))
    assert lock["lockstep_command_delay_ms"] == pytest.approx(delay_s * 1e3, abs=1.0)
    assert lock["recovered"] and real["recovered"]
    for key, tolerance in LOCKSTEP_VS_REAL_TIME.items():
        assert real[key] == pytest.approx(lock[key], rel=tolerance), key
    # the T-NMPC's step times cover every step in charge, wall and its thread's CPU time: CPU
    # time never exceeds the wall time it ran in, up to the rates of the two kernel clocks
    # (CLOCK_THREAD_CPUTIME_ID ran ~2 % fast of CLOCK_MONOTONIC on this virtual machine)
    for m in (lock, real):
        assert 0 < m["solve_cpu_us_p50"] <= 1.05 * m["solve_time_us_p50"]
        assert m["solve_cpu_us_p99"] <= 1.05 * m["solve_time_us_p99"]
        assert m["solve_time_us_p50"] <= m["solve_time_us_p99"]


def test_tracking_bounds_hold(tmp_path):
    m = run_scenario(tmp_path, "track", duration_s=8.0,
                     initial_state=[-math.radians(30.0), 0.0, 0.0, 0.0],
                     reference={"type": "arm_oscillation", "amplitude_deg": 30.0, "period_s": 4.0})
    assert m["max_abs_theta1_deg"] <= 2.5 and m["max_abs_dtheta1_deg_s"] <= 5.0
    assert m["max_abs_tracking_error_deg"] < 10.0


def test_stale_estimate_triggers_the_safe_action(ros_context):
    """The supervisor alone on a graph: the clock moves, no estimate comes."""
    from control_nodes.ros.supervisor_node import SupervisorNode

    sup = SupervisorNode(context=ros_context, parameter_overrides=[
        Parameter("estimate_timeout_s", value=0.05)])
    probe = Node("probe", context=ros_context)
    clock = probe.create_publisher(c.CLOCK.type, c.CLOCK.name, c.CLOCK.qos)
    commands, modes = [], []
    probe.create_subscription(c.COMMAND.type, c.COMMAND.name, commands.append, c.COMMAND.qos)
    probe.create_subscription(c.MODE.type, c.MODE.name, lambda m: modes.append(m.data), c.MODE.qos)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(sup)
    executor.add_node(probe)
    assert spin_until(executor, lambda: clock.get_subscription_count() > 0, 10.0)
    start = time.monotonic()
    clock.publish(Clock(clock=c.COMMAND.type().header.stamp.__class__(sec=2, nanosec=0)))
    assert spin_until(executor, lambda: bool(commands), 5.0)
    elapsed = time.monotonic() - start
    assert commands[0].effort[0] == 0.0
    assert commands[0].header.stamp.sec == 2  # the command for the period the plant waits on
    assert spin_until(executor, lambda: "safe" in modes, 2.0)
    assert elapsed < 1.0
    sup.destroy_node()
    probe.destroy_node()


def test_a_period_waiting_on_a_controller_found_dead_is_decided_at_once(ros_context):
    """Real time: the next period's estimate and proposals are in while the supervisor still
    waits for the dead stabiliser's answer to this one. Once the timeout decides this period
    (on the fallback), the next is decided at once, not after a timeout of its own."""
    from control_nodes.ros.supervisor_node import SupervisorNode
    from interfaces.ros.node import joint_state_cdr, torque_cdr

    timeout_s = 0.2
    sup = SupervisorNode(context=ros_context, parameter_overrides=[
        Parameter("fallback", value="lmpc"), Parameter("proposal_timeout_s", value=timeout_s),
        Parameter("wait_while_alive", value=False)])                   # real time
    probe = Node("probe", context=ros_context)
    commands = []
    probe.create_subscription(c.COMMAND.type, c.COMMAND.name,
                              lambda m: commands.append((m.header.stamp.nanosec,
                                                         time.monotonic())), c.COMMAND.qos)
    estimate = probe.create_publisher(c.ESTIMATE.type, c.ESTIMATE.name, c.ESTIMATE.qos)
    proposal = {name: probe.create_publisher(c.PROPOSALS[name].type, c.PROPOSALS[name].name,
                                             c.PROPOSALS[name].qos)
                for name in ("tnmpc", "lmpc", "swing_up")}
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(sup)
    executor.add_node(probe)
    assert spin_until(executor, lambda: all(p.get_subscription_count() > 0
                                            for p in (estimate, *proposal.values())), 10.0)
    upright = ([0.0, 0.0], [0.0, 0.0], [0.0, 0.0])
    estimate.publish(joint_state_cdr(0, *upright))                  # t = 0: all answer
    for name in proposal:
        proposal[name].publish(torque_cdr(0, 0.5))
    assert spin_until(executor, lambda: len(commands) == 1, 5.0)
    for ns in (10_000_000, 20_000_000):                             # the T-NMPC is gone
        estimate.publish(joint_state_cdr(ns, *upright))
        proposal["lmpc"].publish(torque_cdr(ns, 0.25))
        proposal["swing_up"].publish(torque_cdr(ns, 1.0))
    assert spin_until(executor, lambda: len(commands) == 3, 5.0), commands
    (first, t_first), (second, t_second) = commands[1], commands[2]
    assert (first, second) == (10_000_000, 20_000_000)
    assert t_second - t_first < timeout_s / 2
    sup.destroy_node()
    probe.destroy_node()


def test_invalid_parameter_file_stops_the_node(tmp_path, ros_domain):
    params = tmp_path / "bad.yaml"
    params.write_text(yaml.safe_dump({"tnmpc": {"ros__parameters": {"reference_period_s": -1.0}}}))
    env = dict(os.environ, ROS_DOMAIN_ID=str(ros_domain))
    result = subprocess.run([FURUTA, "node", "tnmpc", "--ros-args", "--params-file", str(params)],
                            capture_output=True, text=True, timeout=120, env=env)
    assert result.returncode == 2
    assert "parameter 'reference_period_s' = -1.0 is outside the allowed range" in result.stderr
    assert "Traceback" not in result.stderr
    bad = scenario_file(tmp_path, "bad", stabilizer="pid")
    result = subprocess.run([FURUTA, "run", bad], capture_output=True, text=True, timeout=60,
                            env=env)
    assert result.returncode == 1 and "'stabilizer' = 'pid' is not one of" in result.stderr
    result = subprocess.run([FURUTA, "run", "no_such_scenario"], capture_output=True, text=True,
                            timeout=60, env=env)
    assert result.returncode == 1 and "unknown scenario 'no_such_scenario'" in result.stderr


def test_replayed_sensors_reproduce_estimates_and_proposals(tmp_path, ros_context, ros_domain):
    """A run's sensor topics replayed (with /clock) into a fresh estimator and swing-up.
    Nothing is lost in a replay, so the estimator's grace for a missing sample is long: with
    its default (5 ms of wall clock after /clock passed a period) a test process starved that
    long would declare a sample on its way lost and coast, and the estimates would differ."""
    from control_nodes.ros.controller_node import SwingUpNode
    from control_nodes.ros.estimator_node import EstimatorNode

    scenario = load_scenario(scenario_file(tmp_path, "replay_src", duration_s=3.0))
    result = run(scenario, tmp_path / "src", progress=False)
    recorded = BagReader(result.bag_dir).read_all()

    def by_stamp(topic, kind):
        out = {}
        for m in recorded:
            if m.topic == c.absolute_name(topic):
                msg = deserialize_message(m.data, kind)
                out[msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec] = msg
        return out

    sim_time = [Parameter("use_sim_time", value=True)]
    est = EstimatorNode(context=ros_context,
                        parameter_overrides=[*sim_time, Parameter("clock_grace_s", value=0.5)])
    swing = SwingUpNode(context=ros_context, parameter_overrides=sim_time)
    got_est, got_prop = {}, {}
    probe = Node("replay_probe", context=ros_context)
    probe.create_subscription(c.ESTIMATE.type, c.ESTIMATE.name, lambda m: got_est.__setitem__(
        m.header.stamp.sec * 10**9 + m.header.stamp.nanosec, m), c.ESTIMATE.qos)
    probe.create_subscription(c.SWING_UP_TORQUE.type, c.SWING_UP_TORQUE.name,
                              lambda m: got_prop.__setitem__(
                                  m.header.stamp.sec * 10**9 + m.header.stamp.nanosec, m),
                              c.SWING_UP_TORQUE.qos)
    executor = SingleThreadedExecutor(context=ros_context)
    for n in (est, swing, probe):
        executor.add_node(n)
    env = dict(os.environ, ROS_DOMAIN_ID=str(ros_domain))
    player = subprocess.Popen([FURUTA, "bag", "replay", str(result.bag_dir), "--rate", "0.5",
                               "--topics",
                               "/sensors/joint_states", "/sensors/imu", "/sensors/rtk", "/clock",
                               "--wait-for-subscribers", "1"], env=env,
                              stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    while player.poll() is None:
        executor.spin_once(timeout_sec=0.005)
    spin_until(executor, lambda: False, 1.0)
    assert player.returncode == 0, player.stdout.read()
    want_est = by_stamp(c.ESTIMATE, c.ESTIMATE.type)
    want_prop = by_stamp(c.SWING_UP_TORQUE, c.SWING_UP_TORQUE.type)
    common = sorted(set(want_est) & set(got_est))
    diffs = [np.abs(np.subtract([*got_est[k].position, *got_est[k].velocity],
                                [*want_est[k].position, *want_est[k].velocity])).max()
             for k in common]
    first_bad = next((k for k, d in zip(common, diffs) if d > 0), None)
    print(f"\nreplay: {len(got_est)} of {len(want_est)} estimates, first stamps "
          f"{sorted(want_est)[:2]} / {sorted(got_est)[:2]}, first difference at {first_bad}")
    assert len(common) > 0.95 * len(want_est)
    worst = max(np.abs(np.subtract([*got_est[k].position, *got_est[k].velocity],
                                   [*want_est[k].position, *want_est[k].velocity])).max()
                for k in common)
    worst_u = max(abs(got_prop[k].effort[0] - want_prop[k].effort[0])
                  for k in sorted(set(want_prop) & set(got_prop)))
    print(f"\nreplay: {len(common)} estimates compared, largest difference {worst:.2e}; "
          f"proposals {worst_u:.2e} N*m")
    assert worst == 0.0 and worst_u == 0.0
    for n in (est, swing, probe):
        n.destroy_node()


def test_run_bag_opens_in_rosbags_and_mcap_with_every_topic(tmp_path):
    from mcap.reader import make_reader
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    scenario = load_scenario(scenario_file(tmp_path, "formats", duration_s=2.0))
    bag = run(scenario, tmp_path / "formats_run", progress=False).bag_dir
    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        seen = {}
        for con, _, raw in reader.messages():
            reader.deserialize(raw, con.msgtype)
            seen[con.topic] = seen.get(con.topic, 0) + 1
    expected = {"/clock", "/sensors/joint_states", "/sensors/imu", "/sensors/rtk",
                "/sim/true_state", "/plant/torque_command", "/estimator/state",
                "/controllers/swing_up/torque", "/controllers/tnmpc/torque", "/supervisor/mode"}
    assert expected <= set(seen)
    assert {c.TF_NAME, c.TF_STATIC_NAME, "/robot_description", "/diagnostics"} <= set(seen)
    with open(next(bag.glob("*.mcap")), "rb") as f:
        count = 0
        for schema, _, message in make_reader(f).iter_messages():
            if schema.name != c.TF_TYPE:         # rclpy's own classes, where installed
                deserialize_message(message.data, c.message_class(schema.name))
            count += 1
    assert count == sum(seen.values())
