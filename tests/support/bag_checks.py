"""What a run's bag must hold for ROS tools to read it as they read Jazzy's own: paired
JointState arrays, /diagnostics with one scalar per key, the robot and its frame tree
consistent with the sensors, and the rosbag2 MCAP layout."""
from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import yaml
from mcap.reader import make_reader
from mcap.records import Channel, Metadata, Schema
from mcap.stream_reader import StreamReader

from interfaces.plant_params import load_plant_params
from interfaces.ros import contract as c
from ros_ws.bag.writer import METADATA_FILE

LOOP_STATUSES = {"plant", "estimator", "swing_up", "supervisor"}


def _typestore():
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS2_JAZZY)


def _messages(bag: Path):
    """(topic, type, log time, message) for every message, decoded by rosbags."""
    store = _typestore()
    mcap = next(bag.glob("*.mcap"))
    with open(mcap, "rb") as f:
        for schema, channel, message in make_reader(f).iter_messages():
            yield (channel.topic, schema.name, message.log_time,
                   store.deserialize_cdr(message.data, schema.name))


def _is_scalar(text: str) -> bool:
    return len(text.split()) <= 1 or not all(_number(w) for w in text.split())


def _number(word: str) -> bool:
    try:
        float(word)
    except ValueError:
        return False
    return True


def _compose(chain):
    """world pose (R, p) of the last child of a chain of (translation, quaternion xyzw)."""
    rot, pos = np.eye(3), np.zeros(3)
    for t, q in chain:
        x, y, z, w = q
        r = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                      [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                      [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
        pos = pos + rot @ np.asarray(t)
        rot = rot @ r
    return rot, pos


def check_bag(bag: Path) -> dict:
    """Every check above on one bag directory; returns a few numbers for the test to print."""
    bag = Path(bag)
    statuses, tf, tf_static, rtk, description = set(), {}, [], [], None
    for topic, type_name, _, msg in _messages(bag):
        if type_name == "sensor_msgs/msg/JointState":
            for field in ("position", "velocity", "effort"):
                values = getattr(msg, field)
                assert len(values) in (0, len(msg.name)), (topic, field, msg.name, values)
        elif topic == "/diagnostics":
            for s in msg.status:
                assert s.hardware_id == c.HARDWARE_ID, (s.name, s.hardware_id)
                assert s.level in (0, 1, 2, 3), s.level
                for kv in s.values:
                    assert _is_scalar(kv.value), (s.name, kv.key, kv.value)
                statuses.add(s.name)
        elif topic == c.TF_NAME:
            stamp = msg.transforms[0].header.stamp
            tf[stamp.sec * 10**9 + stamp.nanosec] = {
                (t.header.frame_id, t.child_frame_id): t.transform for t in msg.transforms}
        elif topic == c.TF_STATIC_NAME:
            tf_static.append({(t.header.frame_id, t.child_frame_id): t.transform
                              for t in msg.transforms})
        elif topic == "/sensors/rtk":
            p = msg.pose.pose.position
            rtk.append((msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec,
                        np.array([p.x, p.y, p.z])))
        elif topic == c.absolute_name(c.ROBOT_DESCRIPTION):
            description = msg.data
    assert LOOP_STATUSES <= statuses, statuses
    # the robot: a URDF whose moving joints are the joint states' names
    assert description is not None, "no /robot_description"
    joints = {j.get("name") for j in ET.fromstring(description).iter("joint")}
    assert set(c.JOINT_NAMES) <= joints
    # the frame tree: the tip by forward kinematics through /tf_static and /tf, against the
    # RTK fix of the same sample (its noise: 1 cm horizontal, 1.5 cm vertical)
    assert len(tf_static) == 1 and tf
    static = tf_static[0]

    def pair(t):
        return ((t.translation.x, t.translation.y, t.translation.z),
                (t.rotation.x, t.rotation.y, t.rotation.z, t.rotation.w))

    errors = []
    for stamp, fix in rtk:
        moving = tf.get(stamp)
        if moving is None:
            continue
        chain = [static[(c.WORLD_FRAME, c.BASE_FRAME)], moving[(c.BASE_FRAME, c.ARM_FRAME)],
                 moving[(c.ARM_FRAME, c.PENDULUM_FRAME)],
                 static[(c.PENDULUM_FRAME, c.RTK_FRAME)]]
        errors.append(_compose([pair(t) for t in chain])[1] - fix)
    errors = np.array(errors)
    rtk_std = load_plant_params().rtk
    sigma = np.array([rtk_std.horizontal_std_m, rtk_std.horizontal_std_m,
                      rtk_std.vertical_std_m])
    assert len(errors) >= 10
    assert np.all(np.abs(errors) <= 5 * sigma), np.abs(errors).max(axis=0)
    rms = np.sqrt((errors ** 2).mean(axis=0))
    assert np.all(rms < 1.5 * sigma) and np.all(rms > 0.5 * sigma), rms
    check_rosbag2_layout(bag)
    return {"statuses": sorted(statuses), "tip_vs_rtk_rms_m": rms.tolist(),
            "rtk_samples": len(errors)}


def check_rosbag2_layout(bag: Path) -> None:
    """What Jazzy's rosbag2 MCAP storage writes (rosbag2 jazzy, mcap_storage.cpp)."""
    metadata = yaml.safe_load((bag / METADATA_FILE).read_text())["rosbag2_bagfile_information"]
    assert metadata["version"] == 9 and metadata["ros_distro"] == "jazzy"
    for entry in metadata["topics_with_message_count"]:
        topic = entry["topic_metadata"]
        assert isinstance(topic["offered_qos_profiles"], list), topic["name"]
        assert topic["type_description_hash"].startswith("RIHS01_"), topic["name"]
    schemas, channels, records = {}, [], []
    with open(next(bag.glob("*.mcap")), "rb") as f:
        for record in StreamReader(f).records:
            if isinstance(record, Schema):
                schemas[record.id] = record.name
            elif isinstance(record, Channel):
                channels.append(record)
            elif isinstance(record, Metadata):
                records.append(record)
    assert len(set(schemas.values())) == len(schemas), "one schema per type"
    assert {schemas[ch.schema_id] for ch in channels} == set(schemas.values())
    for ch in channels:
        assert set(ch.metadata) == {"offered_qos_profiles", "topic_type_hash"}, ch.metadata
        assert "&" not in ch.metadata["offered_qos_profiles"]       # no YAML anchors
        assert ch.metadata["topic_type_hash"].startswith("RIHS01_")
    rosbag2 = [r for r in records if r.name == "rosbag2"]
    assert len(rosbag2) == 1
    serialized = yaml.safe_load(rosbag2[0].metadata["serialized_metadata"])
    assert serialized["version"] == 9
    assert serialized["message_count"] == metadata["message_count"]
    # and rosbags reads it as a rosbag2 bag
    from rosbags.highlevel import AnyReader

    with AnyReader([bag], default_typestore=_typestore()) as reader:
        assert reader.message_count == metadata["message_count"]
