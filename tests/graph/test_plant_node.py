"""The plant node on a real Fast DDS graph, driven by an rclpy executor in this process."""
from __future__ import annotations

import math
import os
import subprocess
import sys

import numpy as np
import pytest
from geometry_msgs.msg import WrenchStamped
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from sensor_msgs.msg import JointState

from interfaces.config import ConfigError
from interfaces.ros import contract as c
from interfaces.units import ns_from_stamp
from support.graph_tools import (
    Collector,
    drain,
    make_plant,
    peers_matched,
    run_plant,
    spin_until,
    start_plant,
)

SENSOR_TOPICS = (c.CLOCK, c.JOINT_STATES, c.IMU, c.RTK, c.TRUE_STATE)
HANGING = [0.0, math.pi, 0.0, 0.0]


def rate_hz(stamps: list[float]) -> float:
    return (len(stamps) - 1) / (stamps[-1] - stamps[0])


def test_topic_rates_stamps_and_frames(ros_context, plant_params):
    plant, col = run_plant(ros_context, SENSOR_TOPICS, 3.0,
                           initial_state=[0.0, 0.05, 0.0, 0.0])
    expected = {c.JOINT_STATES: plant_params.encoder.rate_hz, c.IMU: plant_params.imu.rate_hz,
                c.RTK: plant_params.rtk.rate_hz, c.TRUE_STATE: plant_params.control_rate_hz}
    for topic, hz in expected.items():
        stamps = col.stamps_s(topic)
        assert abs(rate_hz(stamps) - hz) <= 0.05 * hz, topic.name
        assert np.all(np.diff(stamps) > 0), f"{topic.name} stamps not increasing"
        assert stamps[0] == 0.0 and stamps[-1] == pytest.approx(3.0)
    clock = [ns_from_stamp(m.clock) for m in col.messages[c.CLOCK.name]]
    assert clock == sorted(clock) and clock[-1] == 3_000_000_000
    joint = col.messages[c.JOINT_STATES.name][-1]
    assert list(joint.name) == list(c.JOINT_NAMES) and joint.header.frame_id == c.BASE_FRAME
    assert col.messages[c.IMU.name][0].header.frame_id == c.IMU_FRAME
    assert col.messages[c.RTK.name][0].header.frame_id == c.WORLD_FRAME
    imu = col.messages[c.IMU.name][0]
    assert imu.angular_velocity_covariance[0] > 0 and imu.orientation_covariance[0] > 0
    print(f"\nlockstep real-time factor of the plant alone: {plant.real_time_factor:.1f}")
    plant.destroy_node()


def test_same_seed_gives_identical_messages(ros_context):
    runs = []
    for _ in range(2):
        plant, col = run_plant(ros_context, SENSOR_TOPICS, 1.0, seed=11,
                               initial_state=[0.0, 0.3, 0.0, 0.0])
        runs.append(col.raw)
        plant.destroy_node()
        col.destroy_node()
    for topic in SENSOR_TOPICS:
        assert len(runs[0][topic.name]) > 5
        assert runs[0][topic.name] == runs[1][topic.name], topic.name
    plant, col = run_plant(ros_context, (c.IMU,), 1.0, seed=12,
                           initial_state=[0.0, 0.3, 0.0, 0.0])
    assert col.raw[c.IMU.name] != runs[0][c.IMU.name]     # another seed, other noise
    plant.destroy_node()


def test_scheduled_push_moves_the_hanging_pendulum(ros_context):
    def swing(**push):
        plant, col = run_plant(ros_context, (c.TRUE_STATE,), 1.5, initial_state=HANGING, **push)
        theta1 = np.array([m.position[1] for m in col.messages[c.TRUE_STATE.name]])
        plant.destroy_node()
        col.destroy_node()
        return np.abs(theta1 - math.pi).max()

    assert swing() < 1e-9
    moved = swing(push_times_s=[0.2], push_forces_n=[0.0, 2.0, 0.0], push_durations_s=[0.1])
    assert moved > 0.1


def test_push_requested_on_the_topic(ros_context):
    pusher = Node("pusher", context=ros_context)
    pub = pusher.create_publisher(c.PUSH.type, c.PUSH.name, c.PUSH.qos)

    def setup(executor):
        executor.add_node(pusher)
        spin_until(executor, lambda: pub.get_subscription_count() > 0, 10.0)
        msg = WrenchStamped()
        msg.header.frame_id = c.WORLD_FRAME
        msg.wrench.force.y = 2.0
        pub.publish(msg)
        spin_until(executor, lambda: False, 0.2)
        return [pusher]

    plant, col = run_plant(ros_context, (c.TRUE_STATE,), 1.0, initial_state=HANGING, setup=setup)
    assert len(plant.sim.pushes) == 1
    theta1 = np.array([m.position[1] for m in col.messages[c.TRUE_STATE.name]])
    assert np.abs(theta1 - math.pi).max() > 0.1
    plant.destroy_node()


class Commander(Node):
    """Answers each period's samples with a command, while ``active`` says so."""

    def __init__(self, context, torque_for) -> None:
        super().__init__("commander", context=context)
        self.torque_for = torque_for
        self.pub = self.create_publisher(c.COMMAND.type, c.COMMAND.name, c.COMMAND.qos)
        self.create_subscription(c.JOINT_STATES.type, c.JOINT_STATES.name, self._on_joints,
                                 c.JOINT_STATES.qos)

    def _on_joints(self, msg: JointState) -> None:
        torque = self.torque_for(ns_from_stamp(msg.header.stamp) / 1e9)
        if torque is None:
            return
        cmd = JointState(name=[c.ARM_JOINT_NAME], effort=[torque])
        cmd.header.stamp = msg.header.stamp
        self.pub.publish(cmd)


def test_a_lockstep_hold_stops_the_clock_until_plant_start(ros_context):
    """hold_times_s (the launcher restarting a node): the plant stops at 0.2 s with that
    period's samples out, keeps the command that answers them, steps neither on it nor on a
    timeout while held, and on plant/start goes on as if it had never stopped."""
    commander = Commander(ros_context, lambda t: 1.0)
    plant = make_plant(ros_context, duration_s=0.4, initial_state=HANGING, hold_times_s=[0.2],
                       lockstep_timeout_s=0.05, live_commander_timeout_s=0.05)
    col = Collector(ros_context, (c.CLOCK, c.TRUE_STATE))
    executor = SingleThreadedExecutor(context=ros_context)
    for node in (plant, col, commander):
        executor.add_node(node)
    assert spin_until(executor, col.all_matched, 10.0)
    assert spin_until(executor, lambda: peers_matched([commander]), 10.0)
    start_plant(executor, col)
    assert spin_until(executor, lambda: plant.held, 10.0)
    spin_until(executor, lambda: False, 0.5)             # ten times either timeout
    assert plant.held and plant.sim.now_ns == 200_000_000
    assert plant.sim.last_command_stamp_ns == 200_000_000 and plant.lockstep_timeouts == 0
    start_plant(executor, col)                           # resumes
    assert spin_until(executor, lambda: plant.finished, 10.0)
    drain(executor, col)
    executor.shutdown()
    clock = [ns_from_stamp(m.clock) for m in col.messages[c.CLOCK.name]]
    assert clock == [k * 10_000_000 for k in range(41)]
    assert all(tau == 1.0 for t, tau in applied_torques(col) if t > 0.0)
    assert plant.missed_periods == 0 and plant.lockstep_timeouts == 0
    for node in (plant, commander):
        node.destroy_node()


def test_a_hold_in_real_time_is_refused(ros_context):
    with pytest.raises(ConfigError, match="'hold_times_s' is for lockstep runs only"):
        make_plant(ros_context, lockstep=False, hold_times_s=[1.0])


def applied_torques(col):
    """(stamp_s, torque applied over the period ending at that stamp) from the true state."""
    return [(ns_from_stamp(m.header.stamp) / 1e9, m.effort[0])
            for m in col.messages[c.TRUE_STATE.name]]


def test_command_watchdog_zeroes_torque(ros_context, plant_params):
    commander = Commander(ros_context, lambda t: 2.0 if t < 0.3 else None)

    def setup(executor):
        executor.add_node(commander)
        return [commander]

    # a commander the plant has not yet seen alive (none before its first command) is waited
    # for lockstep_timeout_s: long enough for its first answer on a loaded machine, short
    # enough for the 30 periods it leaves unanswered
    plant, col = run_plant(ros_context, (c.TRUE_STATE,), 0.6, setup=setup,
                           initial_state=HANGING, lockstep_timeout_s=0.1)
    torques = applied_torques(col)
    timeout = plant_params.command_timeout_s
    assert all(tau == 2.0 for t, tau in torques if 0.0 < t <= 0.3 + 1e-9)
    assert all(tau == 0.0 for t, tau in torques if t > 0.3 + timeout + 0.011)
    assert plant.sim.actuator.counters.watchdog_zeroed_periods > 10
    assert plant.lockstep_timeouts > 10
    plant.destroy_node()


def test_nan_and_oversized_commands(ros_context):
    sequence = {0.1: math.nan, 0.2: 50.0, 0.3: -math.inf}
    commander = Commander(ros_context, lambda t: sequence.get(round(t, 3), 1.0))

    def setup(executor):
        executor.add_node(commander)
        return [commander]

    plant, col = run_plant(ros_context, (c.TRUE_STATE,), 0.5, setup=setup, initial_state=HANGING)
    torques = dict((round(t, 3), tau) for t, tau in applied_torques(col))
    assert torques[0.11] == 0.0 and torques[0.21] == 10.0 and torques[0.31] == 0.0
    assert torques[0.41] == 1.0
    counters = plant.sim.actuator.counters
    assert counters.rejected_nonfinite == 2 and counters.clamped == 1
    plant.destroy_node()


def test_plant_in_its_own_process(ros_domain, ros_context, tmp_path):
    """`furuta plant` as a user starts it; this process listens over Fast DDS."""
    env = dict(os.environ, ROS_DOMAIN_ID=str(ros_domain))
    furuta = os.path.join(os.path.dirname(sys.executable), "furuta")
    proc = subprocess.Popen([furuta, "plant", "--duration", "2", "--wait-for-subscribers", "1",
                             "--initial-state", "0", "0.05", "0", "0"],
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    col = Collector(ros_context, (c.JOINT_STATES,))
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(col)
    try:
        spin_until(executor, lambda: proc.poll() is not None, 60.0)
        drain(executor, col)            # its writers waited for our acknowledgements at exit
        out = proc.communicate(timeout=30)[0]
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, out
    assert "sensors/joint_states" in out and "final true state" in out
    assert len(col.messages[c.JOINT_STATES.name]) == 201
    executor.shutdown()
    col.destroy_node()


# ---- when a command acts -------------------------------------------------------------------

def test_lockstep_command_acts_after_the_modelled_delay(plant_params):
    """Lockstep with a computational delay d: the command for the samples at t_k acts from
    t_k + d on the physics grid, exactly as a plant stepped by hand that is given the command
    at t_k + d (bit for bit), and the applied delay recorded is d."""
    from sim_node.simulation import PlantSimulation

    z0 = [0.0, 0.2, 0.0, 0.0]
    delayed = PlantSimulation(plant_params, z0, seed=3, command_delay_s=0.003)
    by_hand = PlantSimulation(plant_params, z0, seed=3)
    step_ns = delayed.step_ns
    for period in range(3):
        stamp = delayed.now_ns
        delayed.command(1.0 + period, stamp)
        delayed.advance_period()
        for i in range(delayed.steps_per_period):
            if i == 3:
                by_hand.command(1.0 + period, by_hand.now_ns)
            by_hand.update_torque()
            by_hand.step()
        assert np.array_equal(delayed.state, by_hand.state)
    assert [applied - stamp for stamp, _, applied in delayed.effects] == [3 * step_ns] * 3
    assert delayed.applied_delay_ms.percentile(100) == pytest.approx(3.0, abs=0.011)


class SlowCommander(Commander):
    """Answers each sample ``delay_s`` after it arrived (a controller that takes that long)."""

    def __init__(self, context, delay_s: float) -> None:
        super().__init__(context, lambda t: 0.5)
        self.delay_s = delay_s

    def _on_joints(self, msg: JointState) -> None:
        import time

        time.sleep(self.delay_s)
        super()._on_joints(msg)


def test_real_time_command_acts_at_the_first_physics_step_after_it_arrives(ros_context):
    """Real time, physics on the wall clock: a command that comes 3 ms after its samples acts
    from the first physics step boundary after its arrival (not from its samples' time, and
    not a period later), never before 3 ms, also when the physics thread was late and caught
    up; every period still gets its command."""
    commander = SlowCommander(ros_context, 0.003)

    def setup(executor):
        executor.add_node(commander)
        return [commander]

    plant, _ = run_plant(ros_context, (c.TRUE_STATE,), 2.0, setup=setup, initial_state=HANGING,
                         lockstep=False)
    effects = list(plant.sim.effects)
    step_ns, period_ns = plant.sim.step_ns, plant.sim.period_ns
    # every period's command acts, none is lost: the stamps acted on are every period's from
    # the first answered to the last (how late they come is the machine's, not checked here)
    stamps = sorted(stamp for stamp, _, _ in effects)
    assert len(stamps) >= 100
    assert stamps == list(range(stamps[0], stamps[-1] + period_ns, period_ns))
    # (stamp, arrival on the simulated time base, the step boundary it acted from)
    assert all(0 <= applied - arrived < step_ns for _, arrived, applied in effects)
    delays_ms = [(applied - stamp) / 1e6 for stamp, _, applied in effects]
    print(f"\napplied delay with a 3 ms controller: min {min(delays_ms):.0f}, median "
          f"{np.median(delays_ms):.0f}, max {max(delays_ms):.0f} ms, "
          f"{plant.missed_periods} periods missed")
    assert min(delays_ms) >= 3.0
    # a period counted missed is one whose command acted after it ended, or never did; one
    # whose command acted within it is never counted
    in_time = {stamp for stamp, _, applied in effects if applied - stamp <= period_ns}
    periods = plant.sim.step_index // plant.sim.steps_per_period
    late = sum(1 for k in range(periods) if k * period_ns not in in_time)
    first_applied = min(applied for _, _, applied in effects)
    never = sum(1 for k in range(periods - 2)
                if (k + 1) * period_ns >= first_applied and k * period_ns not in stamps)
    assert never <= plant.missed_periods <= late
    plant.destroy_node()


class ArrivalListener(Node):
    """Notes when each period's command and /clock arrive (wall), in a thread of its own."""

    def __init__(self, context) -> None:
        from rosgraph_msgs.msg import Clock

        super().__init__("arrivals", context=context)
        self.command_s: dict[int, float] = {}
        self.clock_s: dict[int, float] = {}
        self.create_subscription(c.COMMAND.type, c.COMMAND.name, lambda m: self.command_s.
                                 setdefault(ns_from_stamp(m.header.stamp), _now()), c.COMMAND.qos)
        self.create_subscription(Clock, c.CLOCK.name, lambda m: self.clock_s.setdefault(
            ns_from_stamp(m.clock), _now()), c.CLOCK.qos)


def _now() -> float:
    import time

    return time.monotonic()


def test_real_time_clock_and_truth_wait_for_the_command(ros_context, monkeypatch):
    """Real time: a period's /clock and true state are published once its command is in, not
    with its samples, so the loop's nodes are not woken for them while they answer. On the
    plant's own time base (its physics steps, which a loaded machine delays but does not skip)
    each went out once its command was in, or half a period after its samples if it was not
    (without the wait it would go out with them, before). When a listener sees /clock against
    the command is printed: on a loaded machine it is the benchmarks' to judge."""
    import threading

    from sim_node.ros.plant_node import PlantNode

    published = []         # (samples' stamp, plant time when published)
    flushes = []           # (the oldest held back, plant time, its command was in, the run's end)
    original = PlantNode.publish_deferred

    def publish_deferred(self) -> None:
        published.extend((stamp, self.sim.now_ns) for stamp, _ in self.deferred)
        if self.deferred:
            oldest = self.deferred[0][0]
            flushes.append((oldest, self.sim.now_ns, self.sim.last_command_stamp_ns >= oldest,
                            self.sim.now_s >= self.duration_s - 1e-9))
        original(self)

    monkeypatch.setattr(PlantNode, "publish_deferred", publish_deferred)
    commander, listener = SlowCommander(ros_context, 0.003), ArrivalListener(ros_context)
    side = SingleThreadedExecutor(context=ros_context)
    side.add_node(listener)
    spinning = {"on": True}

    def spin_side() -> None:
        while spinning["on"]:
            side.spin_once(timeout_sec=0.01)

    thread = threading.Thread(target=spin_side, daemon=True)
    thread.start()

    def setup(executor):
        executor.add_node(commander)
        # the listener's readers too are matched before the plant starts (it is not among
        # the nodes run_plant waits for: its executor is the side one)
        assert spin_until(executor, lambda: peers_matched([listener]), 10.0)
        return [commander]

    try:
        plant, col = run_plant(ros_context, (c.TRUE_STATE,), 1.5, setup=setup,
                               initial_state=HANGING, lockstep=False)
    finally:
        spinning["on"] = False
        thread.join()
    # what reached the listener's queues while its thread was starved is taken now
    drain(side, lambda: len(listener.command_s) + len(listener.clock_s))
    half_ns = plant.sim.period_ns // 2
    assert len(published) >= 100
    assert all(0 <= at - stamp <= half_ns for stamp, at in published)
    assert all(command_in or at - oldest == half_ns or end
               for oldest, at, command_in, end in flushes)
    both = sorted(set(listener.command_s) & set(listener.clock_s))
    assert len(both) >= 100
    lags_ms = [(listener.clock_s[ns] - listener.command_s[ns]) * 1e3 for ns in both]
    print(f"\n/clock after its command: median {np.median(lags_ms):.2f} ms, min "
          f"{min(lags_ms):.2f}, max {max(lags_ms):.2f}; "
          f"{sum(not command_in for _, _, command_in, _ in flushes)} of {len(flushes)} went "
          "out without it")
    assert len(col.messages[c.TRUE_STATE.name]) >= 140      # every period's truth still comes
    side.shutdown()
    listener.destroy_node()
    plant.destroy_node()


def test_a_command_stamped_ahead_is_rejected_when_it_comes_not_after_the_delay(plant_params):
    """With the lockstep delay, a command stamped ahead of the plant clock is refused on
    arrival (after the delay its stamp would no longer be ahead), and so is one older than the
    last; a proper one still acts after the delay."""
    from sim_node.simulation import PlantSimulation

    sim = PlantSimulation(plant_params, [0.0, 0.2, 0.0, 0.0], seed=1, command_delay_s=0.002)
    assert "ahead of the plant clock" in sim.command(5.0, sim.now_ns + sim.step_ns)
    sim.advance_period()
    assert sim.command(1.0, sim.now_ns) == ""
    assert "older" in sim.command(2.0, sim.now_ns - sim.period_ns)
    sim.advance_period()
    counters = sim.actuator.counters
    assert counters.rejected_stamp_future == 1 and counters.rejected_stamp_backwards == 1
    assert sim.applied_torque_nm == 1.0 and counters.accepted == 1
