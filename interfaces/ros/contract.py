"""The graph's contract: every topic's name, message type and QoS, and every frame id.

Nodes and tests import from here; no topic string is written anywhere else. Names are relative
(a launch may put the graph under a namespace) except /clock. Every data topic is reliable with
a deep keep-last history (1000 samples, seconds at the graph's rates): a reader that falls
behind for a while (the recorder in a burst) loses nothing, while a reader that died never
blocks a writer, as keep-all would until its lease expires. The recorder counts any gap.
"""
from __future__ import annotations

from dataclasses import dataclass

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseWithCovarianceStamped, WrenchStamped
from rclpy.duration import Duration
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    LivelinessPolicy,
    QoSProfile,
    ReliabilityPolicy,
)
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import String

from interfaces import frames

RELIABLE = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)
# transient-local: a late joiner gets the current value (the mode), with the history before it,
# so a reader that lags (the recorder) loses none of a quick succession of switches
LATCHED = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                     reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
# The loop's answers (estimate, proposals, command) also carry their writer's liveliness: a
# reader learns within LIVELINESS_LEASE_S that a writer's process is gone. In lockstep a reader
# waits for a live writer however long a busy machine takes, and times out only a dead one, so
# runs repeat exactly under any load (control_nodes.ros.supervisor_node, sim_node's plant node).
LIVELINESS_LEASE_S = 5.0
LIVE = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                  reliability=ReliabilityPolicy.RELIABLE,
                  durability=DurabilityPolicy.VOLATILE,
                  liveliness=LivelinessPolicy.AUTOMATIC,
                  liveliness_lease_duration=Duration(seconds=LIVELINESS_LEASE_S))
# /clock like every other topic: a reader that lags (the recorder under load) loses nothing, and
# best-effort readers (rclpy's use_sim_time clock) still match a reliable writer
CLOCK_QOS = RELIABLE


@dataclass(frozen=True, eq=False)
class Topic:
    name: str
    type: type
    qos: QoSProfile
    description: str


# Frames (REP 103 / REP 145). The world frame is local ENU, z up, at the rig's base.
# frames (interfaces.frames: the tree, from the plant file); the IMU's axes are parallel to
# pendulum_link (z along the bar), the RTK antenna on the bar's tip
WORLD_FRAME, BASE_FRAME, ARM_FRAME = frames.WORLD, frames.BASE, frames.ARM
PENDULUM_FRAME, IMU_FRAME, RTK_FRAME = frames.PENDULUM, frames.IMU, frames.RTK

ARM_JOINT_NAME = "arm_joint"
PENDULUM_JOINT_NAME = "pendulum_joint"
JOINT_NAMES = (ARM_JOINT_NAME, PENDULUM_JOINT_NAME)

CLOCK = Topic("/clock", Clock, CLOCK_QOS, "simulation time, published by the plant (lockstep)")
JOINT_STATES = Topic("sensors/joint_states", JointState, RELIABLE,
                     "encoders: position (rad, quantised), velocity (rad/s, differenced), "
                     "effort (N*m, measured arm torque)")
IMU = Topic("sensors/imu", Imu, RELIABLE,
            "IMU on the bar: orientation in world, angular velocity (rad/s) and specific force "
            "(m/s^2) in imu_link")
RTK = Topic("sensors/rtk", PoseWithCovarianceStamped, RELIABLE,
            "RTK fix of the tip in world (m, ENU); orientation unobserved (variance 1e6)")
TRUE_STATE = Topic("sim/true_state", JointState, RELIABLE,
                   "the simulator's exact joint state, for evaluation only")
PUSH = Topic("sim/push", WrenchStamped, RELIABLE,
             "request: force (N) on the pendulum tip, in header.frame_id (world), applied for "
             "the plant's push_duration_s from the plant's next step")
COMMAND = Topic("plant/torque_command", JointState, LIVE,
                "the only command the plant obeys: effort[0] = arm torque (N*m); header.stamp is "
                "the stamp of the sensor data it was computed from")
# Every node's health, as ROS tools read it: one DiagnosticStatus per node, named by the node
# (NODE_NAMES), hardware_id HARDWARE_ID, one scalar per key, level OK / WARN / ERROR.
DIAGNOSTICS = Topic("/diagnostics", DiagnosticArray, RELIABLE,
                    "every node's health: plant (command counters, watchdog, pushes, real-time "
                    "factor), estimator (standard deviations, degraded = WARN), controllers "
                    "(solve times, QP status, tube), supervisor (mode, switches)")
HARDWARE_ID = "furuta_pendulum"
# The estimator's status stamped t_k with this key "false": it closed period t_k without an
# estimate (no encoder reading yet to start from), so the supervisor need not wait for one.
NO_ESTIMATE_KEY = "estimate"

START_SERVICE = "plant/start"   # std_srvs/Trigger: start stepping (when autostart is false)
# std_srvs/Trigger of every node of the graph, under its name ("plant/matched"): the message is
# {"pub": {topic: readers matched}, "sub": {topic: writers matched}} for the node's writers and
# readers, as DDS counts them (not the graph)
MATCHED_SERVICE = "matched"

ESTIMATE = Topic("estimator/state", JointState, LIVE,
                 "the estimate z = [theta0, theta1] (position, rad), [dtheta0, dtheta1] (velocity, "
                 "rad/s); effort[0] = the arm torque it propagated with; stamp = the encoders'")
_PROPOSAL = ("proposal: name [arm_joint], effort [torque (N*m)], stamp = the estimate's; an "
             "empty effort: no valid torque (the controller failed)")
SWING_UP_TORQUE = Topic("controllers/swing_up/torque", JointState, LIVE,
                        "swing-up " + _PROPOSAL)
TNMPC_TORQUE = Topic("controllers/tnmpc/torque", JointState, LIVE, "T-NMPC " + _PROPOSAL)
LMPC_TORQUE = Topic("controllers/lmpc/torque", JointState, LIVE, "LMPC " + _PROPOSAL)
TNMPC_REFERENCE = Topic("controllers/tnmpc/reference", JointState, RELIABLE,
                        "the reference the T-NMPC tracks at the estimate's stamp: position "
                        "[theta0_ref, theta1_ref] (rad), velocity (rad/s), effort [u_ref, 0]")
TNMPC_DECOMPOSITION = Topic("controllers/tnmpc/decomposition", JointState, RELIABLE,
                            "the T-NMPC's torque u = u_ff + u_nm + u_co: names "
                            "[u_ff, u_nm, u_co, u_upper], one effort each (N*m; u_upper: the "
                            "tube-tightened bound on |u_ff + u_nm|), stamp = the estimate's")
MODE = Topic("supervisor/mode", String, LATCHED, "swing_up | stabilize | fallback | safe (latched)")
ROBOT_DESCRIPTION = Topic("/robot_description", String, LATCHED,
                          "the URDF generated from the plant file (latched)")
# /tf and /tf_static (tf2_msgs/msg/TFMessage) are in every bag, written by the recorder from the
# encoders' joint states (interfaces.frames): the wheels do not ship tf2_msgs, so no node can
# publish them live
TF_NAME, TF_STATIC_NAME, TF_TYPE = "/tf", "/tf_static", "tf2_msgs/msg/TFMessage"
SUPERVISOR_EVENTS = Topic("supervisor/events", DiagnosticArray, RELIABLE,
                          "every switch and safe action, with its reason and stamp")

PROPOSALS = {"swing_up": SWING_UP_TORQUE, "tnmpc": TNMPC_TORQUE, "lmpc": LMPC_TORQUE}
DECOMPOSITION_NAMES = ("u_ff", "u_nm", "u_co", "u_upper")

PLANT_TOPICS = (CLOCK, JOINT_STATES, IMU, RTK, TRUE_STATE, PUSH, COMMAND, DIAGNOSTICS,
                ROBOT_DESCRIPTION)
ALL_TOPICS = PLANT_TOPICS + (ESTIMATE, SWING_UP_TORQUE, TNMPC_TORQUE, LMPC_TORQUE,
                             TNMPC_DECOMPOSITION, TNMPC_REFERENCE, MODE, SUPERVISOR_EVENTS)

# A rig senses with its encoders and, if its plant file's sensors section has them, an IMU and
# an RTK antenna (interfaces.plant_params.SENSORS): a sensor it has not has no topic on its
# graph, nor in its bag.
SENSOR_TOPICS = {"encoder": JOINT_STATES, "imu": IMU, "rtk": RTK}
EVERY_SENSOR = tuple(SENSOR_TOPICS)


def _absent(sensors: tuple[str, ...]) -> set[str]:
    unknown = set(sensors) - set(SENSOR_TOPICS)
    if unknown or "encoder" not in sensors:
        raise ValueError(f"sensors {sensors!r}: the encoders and any of {EVERY_SENSOR}")
    return {t.name for k, t in SENSOR_TOPICS.items() if k not in sensors}


def rig_topics(sensors: tuple[str, ...] = EVERY_SENSOR) -> tuple[Topic, ...]:
    """ALL_TOPICS that a graph of a rig with these sensors has."""
    absent = _absent(sensors)
    return tuple(t for t in ALL_TOPICS if t.name not in absent)

ORIENTATION_UNOBSERVED_VAR = 1e6


# The graph's nodes and what each one publishes and subscribes to: the one table the launcher
# checks the running graph against before the plant starts, and the tests check the nodes by.
CONTROLLERS = ("swing_up", "tnmpc", "lmpc")
STABILIZERS = ("tnmpc", "lmpc")


@dataclass(frozen=True)
class NodeTopics:
    publishes: tuple[Topic, ...]
    subscribes: tuple[Topic, ...]
    proposals_of_the_run: bool = False   # also each proposal topic of the run's controllers


def node_topics(sensors: tuple[str, ...] = EVERY_SENSOR) -> dict[str, NodeTopics]:
    """The node table of a rig with these sensors: the plant publishes, and the estimator and
    the recorder read, the rig's sensor topics only."""
    absent = _absent(sensors)

    def rig(*topics: Topic) -> tuple[Topic, ...]:
        return tuple(t for t in topics if t.name not in absent)

    return {
        "plant": NodeTopics(rig(CLOCK, JOINT_STATES, IMU, RTK, TRUE_STATE, DIAGNOSTICS,
                                ROBOT_DESCRIPTION), (COMMAND, PUSH)),
        "estimator": NodeTopics((ESTIMATE, DIAGNOSTICS), rig(JOINT_STATES, IMU, RTK, CLOCK)),
        **{name: NodeTopics((PROPOSALS[name], DIAGNOSTICS)
                            + ((TNMPC_DECOMPOSITION, TNMPC_REFERENCE) if name == "tnmpc"
                               else ()), (ESTIMATE, MODE))
           for name in CONTROLLERS},
        "supervisor": NodeTopics((COMMAND, MODE, SUPERVISOR_EVENTS, DIAGNOSTICS),
                                 (DIAGNOSTICS, ESTIMATE, CLOCK), proposals_of_the_run=True),
        "recorder": NodeTopics((), rig(*ALL_TOPICS)),
    }


def observer_topics(sensors: tuple[str, ...] = EVERY_SENSOR) -> dict[str, NodeTopics]:
    """Tools that join a run without being one of its nodes and read its topics as the
    recorder does: the live view (``furuta run --foxglove``). A run that declares one counts
    its readers among those every writer must have matched before the plant starts."""
    return {"foxglove": NodeTopics((), rig_topics(sensors))}


OBSERVER_NAMES = tuple(observer_topics())
NODE_TOPICS: dict[str, NodeTopics] = node_topics()      # a rig with every sensor
NODE_NAMES = tuple(NODE_TOPICS)
LOOP_NODES = tuple(n for n in NODE_NAMES if n != "recorder")   # on the sensor-to-command path


def node_endpoints(name: str, nodes: tuple[str, ...] | list[str],
                   sensors: tuple[str, ...] = EVERY_SENSOR) -> dict[str, tuple]:
    """{"pub": topics, "sub": topics} of the node ``name`` in a graph of ``nodes`` on a rig
    with these sensors (a node of the table, or an observer)."""
    entry = {**node_topics(sensors), **observer_topics(sensors)}[name]
    controllers = [n for n in nodes if n in CONTROLLERS]
    return {"pub": entry.publishes,
            "sub": entry.subscribes + (tuple(PROPOSALS[k] for k in controllers)
                                       if entry.proposals_of_the_run else ())}


def expected_connections(nodes: tuple[str, ...] | list[str],
                         sensors: tuple[str, ...] = EVERY_SENSOR
                         ) -> dict[tuple[str, str], int]:
    """{("pub" | "sub", topic name): count} that a graph of these nodes, on a rig with these
    sensors, shows once every node is up (from its node table)."""
    counts: dict[tuple[str, str], int] = {}
    for name in nodes:
        for kind, topics in node_endpoints(name, nodes, sensors).items():
            for topic in topics:
                counts[(kind, topic.name)] = counts.get((kind, topic.name), 0) + 1
    return counts


def type_name(msg_type: type) -> str:
    """'pkg/msg/Name' of a message class (as rosbag2 and the MCAP schemas write it)."""
    return f"{msg_type.__module__.split('.')[0]}/msg/{msg_type.__name__}"


def message_class(name: str) -> type:
    """The message class of 'pkg/msg/Name' (raises ValueError for anything else)."""
    import importlib

    parts = name.split("/")
    if len(parts) != 3 or parts[1] != "msg":
        raise ValueError(f"not a message type name: {name!r}")
    try:
        return getattr(importlib.import_module(f"{parts[0]}.msg"), parts[2])
    except (ImportError, AttributeError):
        raise ValueError(f"message type {name!r} is not installed") from None


def absolute_name(topic: Topic) -> str:
    """The topic's name as recorded in a bag (absolute)."""
    return topic.name if topic.name.startswith("/") else "/" + topic.name
