"""The plant node: a thin ROS 2 adapter over PlantSimulation, with one stepping strategy per
mode behind one interface (``Stepping``):

* ``LockstepStepping`` (default): the plant owns /clock. After publishing the samples stamped
  t_k it waits for a command stamped t_k on plant/torque_command, then advances one control
  period; the command acts from t_k + lockstep_command_delay_s (the plant file's: the
  computational delay a real loop has). With no command publisher matched it runs freely; a
  command that does not come within lockstep_timeout_s (wall clock) lets the plant step anyway
  (the actuator's watchdog then decides the torque).
* ``RealTimeStepping``: a thread steps the physics on the wall clock and applies a command at
  the first physics step after it arrives; a late command acts late, a missing one leaves the
  last in force until the actuator's watchdog zeroes it.
"""
from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

import rclpy
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import WrenchStamped
from rclpy.node import Node
from std_msgs.msg import String
from std_srvs.srv import Trigger

from interfaces.config import ConfigError
from interfaces.histogram import LatencyHistogram
from interfaces.plant_params import PlantFileSetting, load_plant_params
from interfaces.ros import contract as c
from interfaces.ros.node import (
    SpinParameters,
    declare_settings,
    diagnostics,
    joint_state_cdr,
    subscribe_decoded,
)
from interfaces.settings import setting
from interfaces.units import NS_PER_S
from interfaces.urdf import furuta_urdf
from interfaces.wire import JointStateData, decode_joint_state, encode_clock
from sim_node.faults import FaultSettings
from sim_node.physics import Push
from sim_node.ros.messages import imu_cdr, rtk_msg
from sim_node.sensors import EncoderReading, ImuReading, RtkReading
from sim_node.simulation import PlantSimulation, Sample, TrueState

HANGING_AT_REST = (0.0, math.pi, 0.0, 0.0)
PUSH_FRAMES = ("world", c.ARM_FRAME)


@dataclass(frozen=True)
class PlantNodeParameters:
    """The plant node's parameters besides its plant file (PlantFileSetting); the launcher
    sets them from the scenario."""
    lockstep: bool = setting(True, "true: wait for each period's command (deterministic); "
                             "false: step on the wall clock")
    seed: int = setting(0, "seed of the sensor noise and the injected faults", lo=0,
                        hi=2**31 - 1)
    initial_state: tuple = setting(HANGING_AT_REST, "[theta0, theta1, dtheta0, dtheta1] at t "
                                   "= 0 (rad, rad/s)", lo=-1e3, hi=1e3, length=4)
    duration_s: float = setting(0.0, "simulated time to run (0: unbounded)", lo=0.0, hi=1e7)
    autostart: bool = setting(True, "start stepping by itself (false: on the plant/start "
                              "service)")
    wait_for_subscribers: int = setting(0, "with autostart: wait until the encoders have this "
                                        "many readers", lo=0, hi=1000)
    push_times_s: tuple = setting((), "simulated times of pushes on the tip", lo=0.0)
    push_forces_n: tuple = setting((), "x, y, z force (N) of each push, in push_frame")
    push_durations_s: tuple = setting((), "each push's duration (empty: the plant file's)",
                                      lo=0.0)
    push_frame: str = setting("world", "the frame the push forces are given in",
                              choices=PUSH_FRAMES)
    lockstep_timeout_s: float = setting(
        math.nan, "wall clock: step anyway when no command came within this (default: the "
        "plant file's simulation.lockstep_timeout_s)", lo=1e-3, hi=600.0)
    live_commander_timeout_s: float = setting(
        60.0, "lockstep, wall clock: how long the command of a commander that is alive (its "
        "writer's liveliness) is waited for before the plant steps anyway; a commander that is "
        "gone is waited for lockstep_timeout_s", lo=1e-3, hi=3600.0)
    lockstep_command_delay_s: float = setting(
        math.nan, "lockstep: a command acts this long after its samples' stamp, on the physics "
        "grid (default: the plant file's simulation.lockstep_command_delay_s)", lo=0.0, hi=0.1)
    sensor_drop_fraction: float = setting(0.0, "fault: share of sensor samples lost",
                                          lo=0.0, hi=1.0)
    sensor_nan_fraction: float = setting(0.0, "fault: share of sensor samples with NaN fields",
                                         lo=0.0, hi=1.0)
    blackout_times_s: tuple = setting((), "fault: start of each sensor blackout", lo=0.0)
    blackout_durations_s: tuple = setting((), "fault: duration of each sensor blackout",
                                          lo=0.0)
    hold_times_s: tuple = setting((), "lockstep: simulated times at which the plant holds, "
                                  "its samples of that period published, until plant/start is "
                                  "called again (the launcher restarting a node)", lo=0.0)
    command_delay_s: float = setting(0.0, "fault: delay of every command", lo=0.0, hi=1.0)
    command_jitter_s: float = setting(0.0, "fault: uniform jitter of that delay (at most the "
                                      "delay)", lo=0.0, hi=1.0)

    def faults(self) -> FaultSettings:
        """Injected faults (none by default): see sim_node.faults."""
        if len(self.blackout_times_s) != len(self.blackout_durations_s):
            raise ConfigError("parameters 'blackout_times_s' and 'blackout_durations_s' must be "
                              f"as long as each other: got {len(self.blackout_times_s)} and "
                              f"{len(self.blackout_durations_s)}")
        try:
            return FaultSettings(
                drop_fraction=self.sensor_drop_fraction, nan_fraction=self.sensor_nan_fraction,
                blackouts_s=tuple(zip(self.blackout_times_s, self.blackout_durations_s)),
                delay_s=self.command_delay_s, jitter_s=self.command_jitter_s)
        except ConfigError as exc:
            raise ConfigError(f"node 'plant': {exc}") from None


def _pushes(times: list[float], forces: list[float], durations: list[float],
            default_duration_s: float, frame: str) -> list[Push]:
    if len(forces) != 3 * len(times):
        raise ConfigError(f"parameter 'push_forces_n' needs 3 values (x, y, z in N) per entry of "
                          f"'push_times_s': got {len(forces)} for {len(times)} pushes")
    if durations and len(durations) != len(times):
        raise ConfigError("parameter 'push_durations_s' must be empty or as long as "
                          "'push_times_s'")
    return [Push(t, durations[i] if durations else default_duration_s,
                 (forces[3 * i], forces[3 * i + 1], forces[3 * i + 2]), frame)
            for i, t in enumerate(times)]


class Stepping:
    """How the plant advances: ``start`` once it is asked to run, ``command`` for each accepted
    command, ``arrival_ns`` for where a command arrives on the simulated time base. One class
    per mode; the node owns the simulation, its topics and its lock."""

    def __init__(self, node: PlantNode) -> None:
        self.node, self.sim = node, node.sim
        self.missed_periods = 0                       # periods stepped without their command
        self.lockstep_timeouts = 0

    def start(self) -> None:
        raise NotImplementedError

    def arrival_ns(self) -> int | None:
        """A command's arrival on the simulated time base, or None: it acts by the simulation's
        own clock (lockstep)."""
        return None

    def command(self, stamp_ns: int) -> None:
        """A command stamped stamp_ns was handed to the simulation."""

    @property
    def overruns(self) -> int:
        return 0


class LockstepStepping(Stepping):
    """After publishing the samples stamped t_k, wait for the command stamped t_k, then advance
    one control period; at a hold (hold_times_s) rest, those samples out, until resumed. A 1 ms
    poll free-runs the plant while nobody commands; with a commander it rests, and a 20 ms
    watch handles the command timeout (and wakes the poll if the commander goes away). The
    timeout is lockstep_timeout_s for a commander that is gone (its writer's liveliness lost)
    and live_commander_timeout_s for one that is alive: a busy machine only slows a run down,
    it never makes the plant step without its command."""

    POLL_S = 0.001
    WATCH_S = 0.02
    COMMANDER_QUERY_S = 0.2

    def __init__(self, node: PlantNode, timeout_s: float, live_timeout_s: float) -> None:
        super().__init__(node)
        self.timeout_s, self.live_timeout_s = timeout_s, live_timeout_s
        self._waiting_since = 0.0
        self._commander, self._commander_checked = False, -1.0
        self._poll = node.create_timer(self.POLL_S, self._on_poll)
        self._poll.cancel()
        node.create_timer(self.WATCH_S, self._on_watch)

    def start(self) -> None:
        self._waiting_since = time.monotonic()
        self._poll.reset()

    def _has_commander(self) -> bool:
        """Is anyone publishing commands? A graph query, so asked at most every 0.2 s."""
        now = time.monotonic()
        if now >= self._commander_checked + self.COMMANDER_QUERY_S:
            self._commander = self.node.count_publishers(c.COMMAND.name) > 0
            self._commander_checked = now
        return self._commander

    def _on_poll(self) -> None:
        if self.node.finished or self.node.held:
            self._poll.cancel()
        elif not self._has_commander():
            self.advance()
        else:
            self._poll.cancel()

    def _on_watch(self) -> None:
        node = self.node
        if not node.started or node.finished or node.held:
            return
        if not self._has_commander():
            if self._poll.is_canceled():
                self._poll.reset()
        else:
            live = node.live_commanders > 0
            timeout = self.live_timeout_s if live else self.timeout_s
            if time.monotonic() - self._waiting_since > timeout:
                self.lockstep_timeouts += 1
                node.get_logger().warning(
                    f"no command for t = {self.sim.now_s:.3f} s within {timeout} s (wall) from "
                    f"a commander {'alive' if live else 'gone'}: stepping on the actuator's "
                    "watchdog", throttle_duration_sec=1.0)
                self.advance()

    def command(self, stamp_ns: int) -> None:
        node = self.node
        if node.started and not node.finished and not node.held and stamp_ns == self.sim.now_ns:
            self.advance()

    def advance(self) -> None:
        if self._commander and self.sim.last_command_stamp_ns < self.sim.now_ns:
            self.missed_periods += 1
        self.node.publish_samples(self.sim.advance_period())
        self._waiting_since = time.monotonic()
        self.node.period_done()
        self.node.hold_if_due()

    def resume(self) -> None:
        """After a hold: the period's command may have come meanwhile (it was kept, not acted
        on); the timeout counts from now."""
        self._waiting_since = time.monotonic()
        if self.sim.last_command_stamp_ns >= self.sim.now_ns:
            self.advance()
        elif self._poll.is_canceled() and not self._has_commander():
            self._poll.reset()


class RealTimeStepping(Stepping):
    """A thread steps the physics on the wall clock, one physics step per deadline
    start + k·h (absolute, so the steps do not drift), publishes each sample when it is
    taken, and applies a command from the first step boundary at or after its arrival (mapped
    onto the simulated time base), so a thread that runs late and catches up does not apply a
    command before it came. /clock and the true state of a period follow once its command is
    in (at most half a period later)."""

    def __init__(self, node: PlantNode) -> None:
        super().__init__(node)
        self._overruns = 0                    # physics steps begun a step late
        self._start_ns = 0                    # the wall clock at simulated t = 0
        self._commander = False
        self._thread: threading.Thread | None = None

    @property
    def overruns(self) -> int:
        return self._overruns

    def start(self) -> None:
        self._start_ns = time.monotonic_ns()
        self._thread = threading.Thread(target=self._run, name="physics", daemon=True)
        self._thread.start()

    def arrival_ns(self) -> int:
        self._commander = True       # a commander exists: the physics thread counts misses
        return time.monotonic_ns() - self._start_ns

    def _run(self) -> None:
        node, sim = self.node, self.sim
        step_ns, start_ns = sim.step_ns, self._start_ns
        with node.lock:
            sim.update_torque()
        k = 0
        while not node.finished and node.context.ok():
            k += 1
            wait_ns = start_ns + k * step_ns - time.monotonic_ns()
            if wait_ns > 0:
                time.sleep(wait_ns / 1e9)
            elif wait_ns < -step_ns:
                self._overruns += 1
            with node.lock:
                samples = sim.step()
                # a period ends: the command for its samples should have come within it
                if sim.step_index % sim.steps_per_period == 0 and self._commander \
                        and sim.last_command_stamp_ns < sim.now_ns - sim.period_ns:
                    self.missed_periods += 1
                if samples:
                    node.publish_samples(samples, defer_off_path=True)
                if node.deferred and (sim.last_command_stamp_ns >= node.deferred[0][0]
                                      or sim.now_ns - node.deferred[0][0] >= sim.period_ns // 2):
                    node.publish_deferred()     # the command is in (or late): off the path now
                sim.update_torque()
            if sim.step_index % sim.steps_per_period == 0:
                node.period_done()


class PlantNode(Node):
    """Publishes the rig's sensors (encoders, and an IMU and an RTK fix where its plant file
    has them), the true state and /clock; obeys plant/torque_command only.
    How it advances is its stepping (lockstep or real time)."""

    PARAMETERS = (PlantFileSetting, PlantNodeParameters, SpinParameters)

    def __init__(self, *, on_finished: Callable[[], None] | None = None, **kwargs) -> None:
        super().__init__("plant", **kwargs)
        self.params = load_plant_params(declare_settings(self, PlantFileSetting).plant_file)
        p = declare_settings(self, PlantNodeParameters,
                             {"lockstep_timeout_s": self.params.lockstep_timeout_s,
                              "lockstep_command_delay_s": self.params.lockstep_command_delay_s})
        self.lockstep, self.duration_s = p.lockstep, p.duration_s
        self.autostart, self.wait_for_subscribers = p.autostart, p.wait_for_subscribers
        self.command_delay_s = p.lockstep_command_delay_s if p.lockstep else 0.0
        self.sim = PlantSimulation(self.params, list(p.initial_state), p.seed,
                                   _pushes(list(p.push_times_s), list(p.push_forces_n),
                                           list(p.push_durations_s),
                                           self.params.push_duration_s, p.push_frame),
                                   p.faults(), self.command_delay_s)
        self.lock = threading.Lock()          # the simulation, between the executor and the
        self._on_finished = on_finished       # real-time physics thread
        # the rig's topics only: a sensor its plant file has not is not published at all
        topics = c.node_topics(self.params.sensors)["plant"].publishes
        self.published: dict[str, int] = {t.name: 0 for t in topics}
        self._pub = {t.name: self.create_publisher(t.type, t.name, t.qos) for t in topics}
        self._send(c.ROBOT_DESCRIPTION, String(data=furuta_urdf(self.params)))   # latched
        self.live_commanders = 0                      # command writers alive (liveliness)
        subscribe_decoded(self, c.COMMAND, decode_joint_state, self._on_command,
                          on_liveliness=self._on_live_commanders)
        self.create_subscription(c.PUSH.type, c.PUSH.name, self._on_push, c.PUSH.qos)
        self.create_service(Trigger, c.START_SERVICE, self._on_start_request)
        self.started = False
        self.finished = False
        if p.hold_times_s and not p.lockstep:
            raise ConfigError("parameter 'hold_times_s' is for lockstep runs only: in real time "
                              "the plant cannot wait")
        self._holds_ns = sorted(round(t * NS_PER_S) for t in p.hold_times_s)
        self.held = False
        self._published_wall: dict[int, float] = {}   # period stamp -> wall time of its samples
        self.deferred: list[tuple[int, list[Sample]]] = []   # real time: /clock, true states
        self.latencies = LatencyHistogram()           # samples published -> command for them
        self._wall_start = 0.0
        self._next_diag_ns = 0
        self.stepping: Stepping = (
            LockstepStepping(self, p.lockstep_timeout_s, p.live_commander_timeout_s)
            if p.lockstep else RealTimeStepping(self))
        if self.autostart:      # until it starts by itself: poll for its encoders' readers
            self._autostart = self.create_timer(0.001, self._maybe_autostart)
        self.get_logger().info(
            f"plant ready: {'lockstep' if self.lockstep else 'real time'}, "
            f"{self.params.physics_rate_hz:g} Hz physics, {self.params.control_rate_hz:g} Hz "
            f"control, seed {p.seed}, z0 {list(p.initial_state)}, duration "
            f"{self.duration_s or 'unbounded'} s")

    @property
    def missed_periods(self) -> int:
        return self.stepping.missed_periods

    @property
    def lockstep_timeouts(self) -> int:
        return self.stepping.lockstep_timeouts

    # ---- starting --------------------------------------------------------------------------
    def _maybe_autostart(self) -> None:
        if self.started:
            self._autostart.cancel()
        elif self._pub[c.JOINT_STATES.name].get_subscription_count() >= self.wait_for_subscribers:
            self._autostart.cancel()
            self._start()

    def _on_start_request(self, _request: Trigger.Request,
                          response: Trigger.Response) -> Trigger.Response:
        response.success = not self.started or self.held
        response.message = ("resumed" if self.held else "started") if response.success \
            else "already running"
        if self.held:
            self.held = False
            self.get_logger().info(f"resumed at t = {self.sim.now_s:.3f} s")
            self.stepping.resume()
        elif response.success:
            self._start()
        return response

    def hold_if_due(self) -> None:
        """Lockstep: hold at the next of hold_times_s once its period's samples are out, until
        plant/start (the graph's clock stops with the plant: a node restarted meanwhile has
        matched its readers before it is sent a sample)."""
        if self._holds_ns and self.sim.now_ns >= self._holds_ns[0] and not self.finished:
            while self._holds_ns and self._holds_ns[0] <= self.sim.now_ns:
                self._holds_ns.pop(0)
            self.held = True
            self.get_logger().info(f"holding at t = {self.sim.now_s:.3f} s until plant/start")

    def _start(self) -> None:
        self.started = True
        self._wall_start = time.monotonic()
        self.publish_samples(self.sim.initial_samples())
        self.stepping.start()

    def period_done(self) -> None:
        """At each control period's end: the diagnostics once a simulated second, the end."""
        if self.sim.now_ns >= self._next_diag_ns:
            self._publish_diagnostics()
            self._next_diag_ns += NS_PER_S
        if self.duration_s > 0.0 and self.sim.now_s >= self.duration_s - 1e-9:
            self.publish_deferred()
            self.finished = True
            self._publish_diagnostics()
            self.get_logger().info(f"finished {self.sim.now_s:.3f} s of simulation")
            if self._on_finished is not None:
                self._on_finished()

    @property
    def real_time_factor(self) -> float:
        wall = time.monotonic() - self._wall_start
        return self.sim.now_s / wall if self.started and wall > 0 else 0.0

    # ---- inputs ----------------------------------------------------------------------------
    def _on_live_commanders(self, alive: int) -> None:
        self.live_commanders = alive

    def _on_command(self, msg: JointStateData) -> None:
        if not msg.effort:
            self.get_logger().warning("torque command without effort[0]: ignored")
            return
        stamp = msg.stamp_ns
        with self.lock:
            sent = self._published_wall.pop(stamp, None)
            if sent is not None:
                self.latencies.add((time.monotonic() - sent) * 1e3)
            reason = self.sim.command(float(msg.effort[0]), stamp, self.stepping.arrival_ns())
        if reason:
            self.get_logger().warning(f"torque command rejected: {reason}",
                                      throttle_duration_sec=1.0)
        self.stepping.command(stamp)

    def _on_push(self, msg: WrenchStamped) -> None:
        frame = msg.header.frame_id or c.WORLD_FRAME
        if frame not in (c.WORLD_FRAME, c.ARM_FRAME):
            self.get_logger().warning(f"push in frame '{frame}' ignored: give the force in "
                                      f"'{c.WORLD_FRAME}' or '{c.ARM_FRAME}'")
            return
        f = msg.wrench.force
        push = self.sim.push((f.x, f.y, f.z), frame=frame)
        self.get_logger().info(f"push {push.force_n} N at t = {push.start_s:.3f} s "
                               f"for {push.duration_s} s")

    # ---- outputs ---------------------------------------------------------------------------
    def _send(self, topic: c.Topic, msg) -> None:
        self._pub[topic.name].publish(msg)
        self.published[topic.name] += 1

    def publish_samples(self, samples: list[Sample], defer_off_path: bool = False) -> None:
        """The estimator's inputs first, then /clock and the true state (off the loop's path).
        defer_off_path (real time): /clock and the true state wait for publish_deferred, called
        once the period's command is in, so the loop's nodes are not woken for them while they
        answer the samples."""
        self._published_wall[self.sim.now_ns] = time.monotonic()
        if len(self._published_wall) > 100:
            for old in sorted(self._published_wall)[:-50]:
                del self._published_wall[old]
        truths = [s for s in samples if isinstance(s.reading, TrueState)]
        self._publish_readings([s for s in samples if not isinstance(s.reading, TrueState)])
        if defer_off_path:
            self.deferred.append((self.sim.now_ns, truths))
        else:
            self._publish_off_path(self.sim.now_ns, truths)

    def publish_deferred(self) -> None:
        """The /clock and true states held back by publish_samples, oldest first."""
        while self.deferred:
            self._publish_off_path(*self.deferred.pop(0))

    def _publish_readings(self, samples: list[Sample]) -> None:
        for sample in samples:
            reading = sample.reading
            if isinstance(reading, EncoderReading):
                self._send(c.JOINT_STATES, joint_state_cdr(
                    sample.stamp_ns, reading.position_rad, reading.velocity_rad_s,
                    reading.effort_nm))
            elif isinstance(reading, ImuReading):
                self._send(c.IMU, imu_cdr(sample.stamp_ns, reading))
            elif isinstance(reading, RtkReading):
                self._send(c.RTK, rtk_msg(sample.stamp_ns, reading))

    def _publish_off_path(self, clock_ns: int, truths: list[Sample]) -> None:
        self._send(c.CLOCK, encode_clock(clock_ns))
        for sample in truths:
            truth = sample.reading
            self._send(c.TRUE_STATE, joint_state_cdr(
                sample.stamp_ns, truth.position_rad, truth.velocity_rad_s, truth.effort_nm))

    def _publish_diagnostics(self) -> None:
        counters = self.sim.actuator.counters
        values = {**vars(counters), **vars(self.sim.faults.counters),
                  "sim_time_s": self.sim.now_s,
                  "lockstep_timeouts": self.lockstep_timeouts,
                  "real_time_factor": self.real_time_factor,
                  "applied_torque_nm": self.sim.applied_torque_nm,
                  "pushes": len(self.sim.pushes), "missed_periods": self.missed_periods,
                  "latency_ms_p50": self.latencies.percentile(50),
                  "latency_ms_p99": self.latencies.percentile(99),
                  "applied_delay_ms_p50": self.sim.applied_delay_ms.percentile(50),
                  "applied_delay_ms_p99": self.sim.applied_delay_ms.percentile(99),
                  "applied_delay_ms_max": self.sim.applied_delay_ms.percentile(100),
                  "lockstep_command_delay_ms": self.command_delay_s * 1e3,
                  "physics_overruns": self.stepping.overruns,
                  "periods": self.sim.step_index // self.sim.steps_per_period}
        rejected = (counters.rejected_nonfinite + counters.rejected_stamp_backwards
                    + counters.rejected_stamp_future)
        publishers = self.count_publishers(c.COMMAND.name)
        values["command_publishers"] = publishers
        problems = [f"{rejected} commands rejected"] if rejected else []
        if publishers > 1:      # only the supervisor should write plant/torque_command
            problems.append(f"{publishers} publishers on {c.COMMAND.name}")
        if self.lockstep_timeouts:
            problems.append(f"{self.lockstep_timeouts} lockstep timeouts")
        self._send(c.DIAGNOSTICS, diagnostics(
            self.sim.now_ns, "plant", values,
            level=DiagnosticStatus.WARN if problems else DiagnosticStatus.OK,
            message="; ".join(problems) or "ok"))

    def summary(self) -> str:
        z = self.sim.state
        lines = [f"simulated {self.sim.now_s:.3f} s, real-time factor {self.real_time_factor:.1f}",
                 "published:"]
        lines += [f"  {name:<24} {count:6d}" for name, count in self.published.items() if count]
        lines.append("final true state: theta0 {:+.4f} rad, theta1 {:+.4f} rad, "
                     "dtheta0 {:+.4f} rad/s, dtheta1 {:+.4f} rad/s".format(*z))
        lines.append(f"actuator: {vars(self.sim.actuator.counters)}")
        return "\n".join(lines)

    def flush(self, timeout_s: float = 2.0) -> bool:
        """Wait until every reader acknowledged the last samples: a writer destroyed with
        samples in flight drops them (the final period's estimate would never come)."""
        from rclpy.duration import Duration

        deadline = time.monotonic() + timeout_s
        return all(pub.wait_for_all_acked(Duration(seconds=max(0.0, deadline - time.monotonic())))
                   for pub in self._pub.values())

    def destroy_node(self) -> None:
        self.sim.close()
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    """Run the plant node until its duration is over or it is interrupted."""
    from interfaces.ros.node import PARAMETER_ERRORS, end_node_process, start_spinning, watch_exit

    rclpy.init(args=args)
    node = executor = None
    code = 1
    try:
        node = PlantNode()
        executor = start_spinning(node)
        while rclpy.ok() and not node.finished:
            executor.spin_once(timeout_sec=0.1)
        node.flush()
        print(node.summary(), flush=True)
        code = 0
    except ConfigError as exc:
        print(f"plant: {exc}", flush=True)
        code = 2
    except PARAMETER_ERRORS as exc:    # e.g. a wrong type in a --params-file
        print(f"plant: node parameter: {exc}", flush=True)
        code = 2
    except KeyboardInterrupt:
        if node is not None:
            print(node.summary(), flush=True)
        code = 130
    except BaseException:              # a bug: its traceback, then exit 1
        import traceback

        traceback.print_exc()
        code = 1
    finally:
        watch_exit()
        end_node_process(node, executor, code)
    return code
