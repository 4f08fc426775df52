"""``furuta foxglove``: the graph live in Foxglove, over the Foxglove WebSocket protocol
(foxglove-sdk).

A node on the graph's domain takes every contract topic of the rig's graph raw (as the recorder
does: nothing is deserialised) and logs each message, as ROS 2 CDR with its ``ros2msg`` schema,
on a channel of the same name; the log time is the message's stamp (simulated time in
lockstep). It adds what ROS tools expect and the wheels cannot publish: ``/tf`` from the
encoders and ``/tf_static`` (tf2_msgs, as in the bag: interfaces.frames), and re-sends
``/tf_static`` and ``/robot_description`` every second for viewers that join late. /clock
drives the viewer's time (the server's Time capability). The server binds to 127.0.0.1 unless
another host is asked.
"""
from __future__ import annotations

import signal
import sys
import time

import rclpy
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from interfaces.plant_params import DEFAULT_PLANT_FILE, load_plant_params
from interfaces.ros import contract as c
from ros_ws.bag.recorder import TYPE_NAMES, leads_with_stamp, serialized_stamp_ns
from ros_ws.bag.tf import TF_TYPE, FrameTree, waiting
from ros_ws.bag.writer import message_definition

DEFAULT_PORT = 8765
DEFAULT_HOST = "127.0.0.1"     # this machine only, unless asked
RESEND_LATCHED_S = 1.0


def _never_called(_msg) -> None:
    """Subscriptions are read by FoxgloveBridge.poll."""


class FoxgloveBridge(Node):
    def __init__(self, host: str = DEFAULT_HOST, port: int = DEFAULT_PORT,
                 plant_file: str | None = None, **kwargs) -> None:
        import foxglove

        super().__init__("foxglove", **kwargs)

        def channel(name: str, type_name: str):
            return foxglove.Channel(name, message_encoding="cdr", schema=foxglove.Schema(
                name=type_name, encoding="ros2msg",
                data=message_definition(type_name).encode()))

        plant = load_plant_params(plant_file or DEFAULT_PLANT_FILE)
        self.channels, self._subs, self._stamped = {}, [], set()
        for topic in c.rig_topics(plant.sensors):     # no channel for a sensor it has not
            name = c.absolute_name(topic)
            self.channels[name] = channel(name, TYPE_NAMES[topic.name])
            self._subs.append((self.create_subscription(topic.type, topic.name, _never_called,
                                                        topic.qos, raw=True), name))
            if leads_with_stamp(topic.type):
                self._stamped.add(name)
        self.tf = channel(c.TF_NAME, TF_TYPE)
        self.tf_static = channel(c.TF_STATIC_NAME, TF_TYPE)
        # the server once every channel exists: a client that connects while channels are still
        # being made can be advertised one and have its subscription refused ("Unknown channel
        # ID"), and then it sees nothing
        self.server = foxglove.start_server(name="furuta_tnmpc", host=host, port=port,
                                            capabilities=[foxglove.Capability.Time])
        self.port = self.server.port
        self.frame_tree = FrameTree(plant)
        self.static_bytes = self.frame_tree.static_message()
        self.description: bytes | None = None
        self.now_ns = 0
        self.forwarded = 0
        self._next_resend = 0.0

    def poll(self) -> int:
        taken = 0
        clock, encoders = c.absolute_name(c.CLOCK), c.absolute_name(c.JOINT_STATES)
        for sub, name in self._subs:
            for data, _ in waiting(sub):
                stamp = serialized_stamp_ns(data) if name in self._stamped or name == clock \
                    else None
                if name == clock and stamp is not None:
                    self.now_ns = max(self.now_ns, stamp)
                    self.server.broadcast_time(self.now_ns)
                log_ns = self.now_ns if stamp is None else stamp
                self.channels[name].log(data, log_time=log_ns)
                if name == encoders:
                    self._frames(data)
                elif name == c.absolute_name(c.ROBOT_DESCRIPTION):
                    self.description = data
                taken += 1
        self.forwarded += taken
        if time.monotonic() >= self._next_resend:
            self._next_resend = time.monotonic() + RESEND_LATCHED_S
            self.tf_static.log(self.static_bytes, log_time=self.now_ns)
            if self.description is not None:
                self.channels[c.absolute_name(c.ROBOT_DESCRIPTION)].log(self.description,
                                                                        log_time=self.now_ns)
        return taken

    def _frames(self, data: bytes) -> None:
        made = self.frame_tree.from_encoders(data)
        if made is not None:
            self.tf.log(made[1], log_time=made[0])

    def close(self) -> None:
        self.server.stop()


def main(host: str = DEFAULT_HOST, port: int = DEFAULT_PORT,
         plant_file: str | None = None) -> int:
    """Serve until SIGINT or SIGTERM."""
    stop = {"flag": False}
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    signal.signal(signal.SIGINT, lambda *_: stop.update(flag=True))
    signal.signal(signal.SIGTERM, lambda *_: stop.update(flag=True))
    bridge = FoxgloveBridge(host, port, plant_file)
    print(f"foxglove: serving ws://{host}:{bridge.port} (open it in Foxglove: Open connection, "
          f"Foxglove WebSocket; layout docs/foxglove-layout.json)", flush=True)
    try:
        while not stop["flag"]:
            if not bridge.poll():
                time.sleep(0.005)
    finally:
        print(f"foxglove: forwarded {bridge.forwarded} messages", file=sys.stderr, flush=True)
        bridge.close()
        bridge.destroy_node()
        rclpy.shutdown()
    return 0
