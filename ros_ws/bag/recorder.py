"""The recorder node: raw (serialised) subscriptions to the graph's topics, written to a bag.
By default it records every topic of the rig's graph (a sensor the rig has not has no topic in
its bag, not even an empty one).

Nothing is deserialised on the hot path. In sim-time mode a message's log time is its own stamp
(its header's, or a /clock message's time: read from the serialised bytes), and the latest
/clock for messages without one, so the bag is in simulated-time order however far the
recorder lags behind. The
node is not spun by an executor: ``poll`` takes every waiting message from each subscription
directly, which keeps up with ~6,000 messages/s here (an rclpy executor: ~1,500/s; the
EventsExecutor cannot deliver the message info needed below). Each message's publication
sequence number (per writer) is checked, so messages lost before they reached the recorder are
counted; at close it prints per-topic counts and exits non-zero on loss.

With the encoders among its topics it also writes the rig's frame tree, as a
robot_state_publisher would broadcast it for the URDF on /robot_description: /tf_static once
and /tf for every encoder sample, stamped as the sample (interfaces.frames, ros_ws.bag.tf).
The wheels do not ship tf2_msgs, so these exist in the bag only, not live on the graph.
"""
from __future__ import annotations

import os
import signal
import struct
import sys
import time
from dataclasses import dataclass, field

import rclpy
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from interfaces.config import ConfigError
from interfaces.plant_params import PlantFileSetting, load_plant_params
from interfaces.ros import contract as c
from interfaces.ros.node import declare_settings
from interfaces.ros_env import KILL_AT_ENV
from interfaces.settings import setting
from interfaces.units import NS_PER_S
from ros_ws.bag.qos import profile_yaml, qos_yaml
from ros_ws.bag.tf import TF_TYPE, FrameTree, waiting
from ros_ws.bag.writer import BagError, BagWriter

TYPE_NAMES = {t.name: c.type_name(t.type) for t in c.ALL_TOPICS}


def leads_with_stamp(msg_type) -> bool:
    """Does the message start with a builtin_interfaces/Time (a header's stamp, or a Clock)?"""
    first = next(iter(msg_type.get_fields_and_field_types().values()), "")
    return first in ("std_msgs/Header", "builtin_interfaces/Time")


def serialized_stamp_ns(data: bytes) -> int | None:
    """The leading Time of a CDR-serialised message (after its 4-byte encapsulation)."""
    if len(data) < 12:
        return None
    sec, nanosec = struct.unpack_from("<iI" if data[1] & 1 else ">iI", data, 4)
    return sec * NS_PER_S + nanosec


@dataclass
class TopicCounts:
    """Messages of one topic, and gaps in its writers' sequence numbers.

    The message info names no writer, so each writer's run of sequence numbers is followed as
    a stream: a number continues the stream whose last number is the largest below it (a new
    writer starts a stream of its own). A writer numbers its samples from 1, so a stream that
    starts at k lost its first k − 1: what the writer published before it had matched the
    recorder. With one writer this is exact. A writer none of whose samples came is not seen.
    """
    received: int = 0
    lost: int = 0
    streams: list[int] = field(default_factory=list)     # last sequence number of each writer

    def sequence(self, seq: int) -> None:
        below = [i for i, last in enumerate(self.streams) if last < seq]
        if not below:
            self.streams.append(seq)
            self.lost += max(seq - 1, 0)
            return
        i = max(below, key=lambda j: self.streams[j])
        self.lost += seq - self.streams[i] - 1
        self.streams[i] = seq


def _never_called(_msg) -> None:
    """Subscriptions are read by RecorderNode.poll, not by an executor."""


@dataclass(frozen=True)
class RecorderParameters:
    output: str = setting("", "the bag directory to create (required)")
    topics: tuple = setting((), "the contract topics to record (default: every topic of the "
                            "rig's graph: a sensor its plant file has not is not in the bag)",
                            element=str)
    chunk_size_bytes: int = setting(128 * 1024, "MCAP chunk size: at most this much is lost "
                                    "to a SIGKILL", lo=1024, hi=2**30)
    compression: str = setting("lz4", "chunk compression", choices=("lz4", "none"))
    sim_time: bool = setting(False, "log time from /clock (lockstep runs) instead of the wall "
                             "clock")
    frame_tree: bool = setting(True, "with the encoders recorded: write /tf_static and /tf "
                               "from their joint states")


class RecorderNode(Node):
    """Records the given contract topics (default: all) into ``output``."""

    PARAMETERS = (RecorderParameters, PlantFileSetting)

    def __init__(self, **kwargs) -> None:
        super().__init__("recorder", **kwargs)
        p = declare_settings(self, RecorderParameters)
        plant = load_plant_params(declare_settings(self, PlantFileSetting).plant_file)
        output = p.output
        names = list(p.topics) or [t.name for t in c.rig_topics(plant.sensors)]
        chunk, compression = p.chunk_size_bytes, p.compression
        if not output:
            raise BagError("recorder: parameter 'output' (the bag directory) is required")
        known = {t.name: t for t in c.ALL_TOPICS}
        unknown = [n for n in names if n not in known]
        if unknown:
            raise BagError(f"recorder: unknown topics {unknown}; the graph's topics are "
                           f"{sorted(known)}")
        # log time from /clock (sim time) rather than the wall clock; a parameter of its own,
        # since use_sim_time would add a second /clock reader that nobody spins
        self.sim_time = p.sim_time
        self.writer = BagWriter(output, chunk_size_bytes=chunk, compression=compression)
        self.counts: dict[str, TopicCounts] = {}
        self._subs = []
        self._stamped: set[str] = set()
        for name in names:
            topic = known[name]
            bag_name = c.absolute_name(topic)
            self.writer.add_topic(bag_name, TYPE_NAMES[name], profile_yaml(topic.qos))
            self.counts[bag_name] = TopicCounts()
            sub = self.create_subscription(topic.type, topic.name, _never_called, topic.qos,
                                           raw=True)
            self._subs.append((sub, bag_name))
            if leads_with_stamp(topic.type):
                self._stamped.add(bag_name)
        if self.sim_time and c.CLOCK.name not in names:
            self._subs.append((self.create_subscription(c.CLOCK.type, c.CLOCK.name,
                                                        _never_called, c.CLOCK.qos, raw=True),
                               None))
        self.now_ns = 0
        kill_at = os.environ.get(KILL_AT_ENV)       # a fault: SIGKILL at this clock (lockstep)
        self.kill_at_ns = round(float(kill_at) * NS_PER_S) if kill_at else None
        self._tf = None
        self._encoders = c.absolute_name(c.JOINT_STATES)
        if p.frame_tree and c.JOINT_STATES.name in names:
            self._tf = FrameTree(plant)
            self.writer.add_topic(c.TF_STATIC_NAME, TF_TYPE,
                                  qos_yaml("keep_last", 1, "reliable", "transient_local"))
            self.writer.add_topic(c.TF_NAME, TF_TYPE,
                                  qos_yaml("keep_last", 100, "reliable", "volatile"))
            self._tf_static_written = False
            self._tf_count = 0
        self.get_logger().info(f"recording {len(names)} topics to {self.writer.directory}")

    def _write_frames(self, data: bytes, log_ns: int) -> None:
        """/tf (and, the first time, /tf_static) for one encoder sample."""
        made = self._tf.from_encoders(data)
        if made is None:
            return
        stamp, message = made
        if not self._tf_static_written:
            self.writer.write(c.TF_STATIC_NAME, self._tf.static_message(stamp), log_ns, 1)
            self._tf_static_written = True
        self._tf_count += 1
        self.writer.write(c.TF_NAME, message, log_ns, self._tf_count)

    def poll(self) -> int:
        """Take and write every message waiting on any subscription; returns how many."""
        taken = 0
        for sub, bag_name in self._subs:
            for data, info in waiting(sub):
                if sub.topic_name == c.CLOCK.name and self.sim_time:
                    self.now_ns = max(self.now_ns, serialized_stamp_ns(data) or 0)
                    if self.kill_at_ns is not None and self.now_ns >= self.kill_at_ns:
                        os.kill(os.getpid(), signal.SIGKILL)     # a fault (KILL_AT_ENV)
                if bag_name is None:
                    continue
                # publish time: the writer's DDS source timestamp (system clock)
                wall_ns = info.get("source_timestamp") or time.time_ns()
                log_ns = time.time_ns()
                if self.sim_time:
                    stamp = serialized_stamp_ns(data) if bag_name in self._stamped else None
                    log_ns = self.now_ns if stamp is None else stamp
                counts = self.counts[bag_name]
                seq = info.get("publication_sequence_number")
                if seq is not None:
                    counts.sequence(seq)
                counts.received += 1
                self.writer.write(bag_name, data, log_ns, counts.received, wall_ns)
                if self._tf is not None and bag_name == self._encoders:
                    self._write_frames(data, log_ns)
                taken += 1
        return taken

    def spin(self, should_stop, idle_sleep_s: float = 0.005, quiet_s: float = 0.5,
             drain_limit_s: float = 10.0) -> None:
        """Poll until should_stop(); then drain what is queued until nothing has come for
        quiet_s (a recorder that lags on a busy machine catches up before it closes the bag),
        drain_limit_s at most (the launcher waits 15 s before a SIGKILL)."""
        while not should_stop() and rclpy.ok(context=self.context):
            if not self.poll():
                time.sleep(idle_sleep_s)
        limit = time.monotonic() + drain_limit_s
        quiet_until = time.monotonic() + quiet_s
        while time.monotonic() < min(quiet_until, limit):
            if self.poll():
                quiet_until = time.monotonic() + quiet_s
            else:
                time.sleep(0.01)

    @property
    def lost(self) -> int:
        return sum(t.lost for t in self.counts.values())

    def summary(self) -> str:
        lines = [f"bag {self.writer.directory}: {self.writer.message_count} messages"]
        for name, counts in self.counts.items():
            written = self.writer.topics[name].count
            flag = f"  LOST {counts.lost}" if counts.lost else ""
            lines.append(f"  {name:<28} received {counts.received:7d} written {written:7d}{flag}")
        return "\n".join(lines)

    def close(self) -> None:
        self.writer.close()


def main(args: list[str] | None = None) -> int:
    """Record until SIGINT/SIGTERM, then finish the bag; exit 1 if anything was lost."""
    stop = {"flag": False}

    def request_stop(_signum, _frame) -> None:
        stop["flag"] = True

    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    signal.signal(signal.SIGINT, request_stop)
    signal.signal(signal.SIGTERM, request_stop)
    node = None
    try:
        node = RecorderNode()
        node.spin(lambda: stop["flag"])
        node.close()
        print(node.summary(), flush=True)
        if node.lost:
            print(f"recorder: {node.lost} messages were lost before reaching the recorder",
                  flush=True)
            return 1
        return 0
    except (BagError, ConfigError) as exc:
        print(str(exc), file=sys.stderr, flush=True)
        return 2
    finally:
        if node is not None:
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
