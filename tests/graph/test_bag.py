"""Recording and replay: rosbag2-compatible MCAP that loses nothing and survives a crash."""
from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.serialization import deserialize_message

from interfaces.ros import contract as c
from interfaces.ros.node import joint_state_cdr
from ros_ws.bag.qos import profile_yaml
from ros_ws.bag.reader import BagReader
from ros_ws.bag.recorder import RecorderNode
from ros_ws.bag.writer import BagWriter
from support import ROOT
from support.graph_tools import make_plant, spin_until, start_plant

BIN = Path(sys.executable).parent
FURUTA = str(BIN / "furuta")
PLANT_TOPICS = ["/clock", "sensors/joint_states", "sensors/imu", "sensors/rtk", "sim/true_state",
                "/diagnostics", "/robot_description"]
# The campaign graph in lockstep publishes ~1,050 messages per simulated second (plant 410,
# estimator 100, three proposals 300, command 100, diagnostics and mode ~20, /clock 100) and
# runs at a real-time factor of ~3: about 3,200 messages/s. The stress test doubles that.
STRESS_RATE_HZ = 6400
QOS = profile_yaml(c.RELIABLE)
STRESS_DURATION_S = 30          # `furuta bench bag` climbs the rates, 10 s each, to the first loss


def synthetic_bag(path: Path, n: int = 200, chunk: int = 2048) -> Path:
    writer = BagWriter(path, chunk_size_bytes=chunk)
    writer.add_topic("/sensors/joint_states", "sensor_msgs/msg/JointState", QOS)
    for i in range(n):
        msg = joint_state_cdr(i * 10_000_000, [0.01 * i, 1.0], [0.0, 0.0], [0.0, 0.0])
        writer.write("/sensors/joint_states", msg, i * 10_000_000, i)
    writer.close()
    return path


def run_cli(*args: str, env=None) -> subprocess.CompletedProcess:
    return subprocess.run([FURUTA, *args], capture_output=True, text=True, timeout=120,
                          env=env)


# ---- format ------------------------------------------------------------------------------

def test_bag_opens_in_rosbags_and_the_mcap_reader(tmp_path):
    from mcap.reader import make_reader
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    bag = synthetic_bag(tmp_path / "run")
    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        msgs = [reader.deserialize(raw, con.msgtype) for con, _, raw in reader.messages()]
    assert len(msgs) == 200 and msgs[10].position[0] == pytest.approx(0.1)
    with open(bag / "run_0.mcap", "rb") as f:
        mcap = make_reader(f)
        summary = mcap.get_summary()
        assert summary.statistics.message_count == 200
        schema = next(iter(summary.schemas.values()))
        assert schema.encoding == "ros2msg" and b"MSG: std_msgs/Header" in schema.data
        decoded = [deserialize_message(m.data, c.message_class(s.name))
                   for s, _, m in mcap.iter_messages()]
    assert decoded[199].position[0] == pytest.approx(1.99)


# ---- the recorder in a graph -------------------------------------------------------------

def test_recorder_writes_every_message_the_plant_published(ros_context, tmp_path):
    recorder = RecorderNode(context=ros_context, parameter_overrides=[
        Parameter("output", value=str(tmp_path / "bag")),
        Parameter("topics", value=PLANT_TOPICS), Parameter("sim_time", value=True)])
    plant = make_plant(ros_context, duration_s=3.0, initial_state=[0.0, 0.1, 0.0, 0.0])
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(plant)
    matched = lambda: all(s.get_publisher_count() > 0 for s, _ in recorder._subs)  # noqa: E731
    assert spin_until(executor, matched, 10.0)
    start_plant(executor, plant)
    while not plant.finished:
        executor.spin_once(timeout_sec=0.001)
        recorder.poll()
    end = time.monotonic() + 1.0
    while time.monotonic() < end:
        recorder.poll()
        time.sleep(0.01)
    recorder.close()
    counts = {t.lstrip("/"): recorder.writer.topics["/" + t.lstrip("/")].count
              for t in PLANT_TOPICS}
    published = {k.lstrip("/"): v for k, v in plant.published.items() if v}
    assert counts == published and recorder.lost == 0
    reader = BagReader(tmp_path / "bag")
    messages = reader.read_all()
    derived = [m for m in messages if m.topic in (c.TF_NAME, c.TF_STATIC_NAME)]
    assert len(messages) - len(derived) == sum(published.values())
    assert not reader.contents.problem
    # the frame tree, derived by the recorder: /tf_static once, /tf for every encoder sample
    assert len(derived) == 1 + published["sensors/joint_states"]
    plant.destroy_node()
    recorder.destroy_node()


def test_abandoned_recorder_loses_at_most_one_chunk(ros_context, tmp_path):
    """The file after a crash: what an unfinished writer left (it writes through to the OS)."""
    chunk = 4096
    writer = BagWriter(tmp_path / "bag", chunk_size_bytes=chunk)
    writer.add_topic("/sensors/joint_states", "sensor_msgs/msg/JointState", QOS)
    data = joint_state_cdr(0, [0.1, 0.2], [0.3, 0.4], [0.5, 0.0])
    for i in range(1000):
        writer.write("/sensors/joint_states", data, i, i)
    # no close(): as after SIGKILL
    reader = BagReader(tmp_path / "bag")
    readable = len(reader.read_all())
    assert reader.contents.problem
    assert 1000 - readable <= math.ceil(chunk / len(data))
    assert readable > 0


def test_sigkilled_recorder_bag_is_recovered(ros_domain, tmp_path):
    env = dict(os.environ, ROS_DOMAIN_ID=str(ros_domain))
    bag = tmp_path / "bag"
    rec = subprocess.Popen([FURUTA, "bag", "record", "--out", str(bag), "--chunk-size", "8192",
                            "--sim-time"], env=env, stdout=subprocess.PIPE,
                           stderr=subprocess.STDOUT, text=True)
    plant = subprocess.Popen([FURUTA, "node", "plant", "--ros-args", "-p", "duration_s:=20.0",
                              "-p", "wait_for_subscribers:=1", "-p",
                              "initial_state:=[0.0,0.1,0.0,0.0]"], env=env,
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:
            mcaps = list(bag.glob("*.mcap"))
            if mcaps and mcaps[0].stat().st_size > 60_000:
                break
            time.sleep(0.1)
        rec.send_signal(signal.SIGKILL)
        rec.wait(timeout=10)
    finally:
        plant.kill()
        plant.wait()
    assert not (bag / "metadata.yaml").exists()
    info = run_cli("bag", "info", str(bag))
    assert info.returncode == 0 and "WARNING" in info.stdout and "MISSING" in info.stdout
    fixed = run_cli("bag", "repair", str(bag))
    assert fixed.returncode == 0, fixed.stderr
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    with AnyReader([tmp_path / "bag-repaired"],
                   default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        n = sum(1 for _ in reader.messages())
    assert n > 500


def test_recorder_clean_stop_on_sigterm(ros_domain, tmp_path):
    env = dict(os.environ, ROS_DOMAIN_ID=str(ros_domain))
    rec = subprocess.Popen([FURUTA, "bag", "record", "--out", str(tmp_path / "bag")], env=env,
                           stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    time.sleep(2.0)
    rec.send_signal(signal.SIGTERM)
    out = rec.communicate(timeout=20)[0]
    assert rec.returncode == 0, out
    assert (tmp_path / "bag" / "metadata.yaml").is_file()


# ---- bad bags ----------------------------------------------------------------------------

def one_line_error(result: subprocess.CompletedProcess, needle: str) -> None:
    assert result.returncode != 0
    assert "Traceback" not in result.stderr + result.stdout
    lines = [l for l in result.stderr.splitlines() if l.strip()]
    assert len(lines) == 1 and needle in lines[0], result.stderr


def test_bad_bags_give_one_line_errors(tmp_path):
    one_line_error(run_cli("bag", "info", str(tmp_path / "missing")), "no such bag")
    (tmp_path / "empty_dir").mkdir()
    one_line_error(run_cli("bag", "info", str(tmp_path / "empty_dir")), "no .mcap file")
    (tmp_path / "empty.mcap").write_bytes(b"")
    one_line_error(run_cli("bag", "info", str(tmp_path / "empty.mcap")), "empty file")
    (tmp_path / "junk.mcap").write_bytes(os.urandom(5000))
    one_line_error(run_cli("bag", "info", str(tmp_path / "junk.mcap")), "not readable")
    one_line_error(run_cli("bag", "replay", str(tmp_path / "missing")), "no such bag")


def test_unknown_message_type(tmp_path):
    writer = BagWriter(tmp_path / "odd")
    writer._writer.register_schema(name="acme_msgs/msg/Gizmo", encoding="ros2msg", data=b"int8 x")
    writer._writer.register_channel(topic="/gizmo", message_encoding="cdr", schema_id=1)
    writer.close()
    one_line_error(run_cli("bag", "info", str(tmp_path / "odd")), "unknown message type")


def test_truncated_and_corrupted_bags_read_up_to_the_damage(tmp_path):
    bag = synthetic_bag(tmp_path / "run", n=2000, chunk=2048)
    data = (bag / "run_0.mcap").read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) // 2])
    result = run_cli("bag", "info", str(cut))
    assert result.returncode == 0 and "WARNING" in result.stdout
    count = len(BagReader(cut).read_all())
    assert 0 < count < 2000
    flipped = bytearray(data)
    middle = len(data) // 2
    flipped[middle:middle + 64] = bytes(64)
    bad = tmp_path / "flipped.mcap"
    bad.write_bytes(bytes(flipped))
    reader = BagReader(bad)
    assert 0 < len(reader.read_all()) < 2000 and reader.contents.problem


# ---- replay --------------------------------------------------------------------------------

def test_replay_is_byte_identical_and_ordered(ros_domain, ros_context, tmp_path):
    source = tmp_path / "source"
    writer = BagWriter(source)
    writer.add_topic("/sensors/joint_states", "sensor_msgs/msg/JointState", QOS)
    writer.add_topic("/sensors/imu", "sensor_msgs/msg/Imu", QOS)
    from ros_ws.bench.bag_stress import sample

    for i in range(300):
        js = joint_state_cdr(i * 10_000_000, [0.001 * i, 2.0], [0.0, 1.0], [0.2, 0.0])
        writer.write("/sensors/joint_states", js, i * 10_000_000, i)
        writer.write("/sensors/imu", sample(c.IMU, i), i * 10_000_000, i)
    writer.close()
    recorder = RecorderNode(context=ros_context, parameter_overrides=[
        Parameter("output", value=str(tmp_path / "copy")),
        Parameter("topics", value=["sensors/joint_states", "sensors/imu"])])
    env = dict(os.environ, ROS_DOMAIN_ID=str(ros_domain))
    player = subprocess.Popen([FURUTA, "bag", "replay", str(source), "--rate", "4",
                               "--wait-for-subscribers", "1"], env=env, stdout=subprocess.PIPE,
                              stderr=subprocess.STDOUT, text=True)
    while player.poll() is None:
        if not recorder.poll():
            time.sleep(0.001)
    end = time.monotonic() + 1.0
    while time.monotonic() < end:
        recorder.poll()
    recorder.close()
    assert player.returncode == 0, player.stdout.read()
    original = BagReader(source).read_all()
    copy = BagReader(tmp_path / "copy").read_all()
    for topic in ("/sensors/joint_states", "/sensors/imu"):
        a = [m.data for m in original if m.topic == topic]
        b = [m.data for m in copy if m.topic == topic]
        assert a == b and len(a) == 300
    recorder.destroy_node()


def test_recorder_stress_loses_nothing(ros_domain, tmp_path):
    """2x the campaign graph's aggregate lockstep rate for 30 s: written == published."""
    env = dict(os.environ, ROS_DOMAIN_ID=str(ros_domain))
    bag = tmp_path / "stress"
    rec = subprocess.Popen([FURUTA, "bag", "record", "--out", str(bag), "--topics",
                            "sensors/joint_states", "sensors/imu", "sensors/rtk",
                            "sim/true_state"], env=env, stdout=subprocess.PIPE,
                           stderr=subprocess.STDOUT, text=True)
    pub = subprocess.run([sys.executable, "-m", "ros_ws.bench.bag_stress", str(STRESS_RATE_HZ),
                          str(STRESS_DURATION_S)], env=env, capture_output=True, text=True,
                         timeout=STRESS_DURATION_S + 60, cwd=ROOT)
    time.sleep(2.0)
    rec.send_signal(signal.SIGINT)
    out = rec.communicate(timeout=60)[0]
    assert pub.returncode == 0, pub.stderr
    sent = {l.split()[1]: int(l.split()[2]) for l in pub.stdout.splitlines()
            if l.startswith("sent ")}
    written = {}
    for msg in BagReader(bag).messages():
        written[msg.topic.lstrip("/")] = written.get(msg.topic.lstrip("/"), 0) + 1
    print(f"\nstress: {sum(sent.values())} messages at {STRESS_RATE_HZ}/s for "
          f"{STRESS_DURATION_S} s; {pub.stdout.splitlines()[0]}; written {sum(written.values())}")
    assert rec.returncode == 0, out
    # the recorded topics exactly, and the frame tree it derived from every encoder sample
    tf = {t.lstrip("/"): written.pop(t.lstrip("/"), 0) for t in (c.TF_NAME, c.TF_STATIC_NAME)}
    assert written == sent
    assert tf == {"tf": sent["sensors/joint_states"], "tf_static": 1}


class _FakeHandle:
    def __init__(self, items):
        self.items = list(items)

    def __enter__(self):
        return self

    def __exit__(self, *_):
        return False

    def take_message(self, *_):
        return self.items.pop(0) if self.items else None


class _FakeSub:
    def __init__(self, topic, items):
        self.topic_name, self.msg_type, self.handle = topic, None, _FakeHandle(items)


def test_recorder_counts_messages_lost_upstream_and_exits_nonzero(ros_context, tmp_path):
    """Gaps in the publisher's sequence numbers are loss the recorder reports."""
    recorder = RecorderNode(context=ros_context, parameter_overrides=[
        Parameter("output", value=str(tmp_path / "bag")),
        Parameter("topics", value=["sensors/joint_states"])])
    data = joint_state_cdr(0, [0.0, 0.0], [0, 0], [0, 0])
    seqs = [1, 2, 3, 7, 8, 10]
    recorder._subs = [(_FakeSub("sensors/joint_states",
                                [(data, {"publication_sequence_number": s}) for s in seqs]),
                       "/sensors/joint_states")]
    assert recorder.poll() == len(seqs)
    assert recorder.lost == 4 and "LOST 4" in recorder.summary()
    recorder.close()
    recorder.destroy_node()


def test_loss_is_counted_per_writer_when_a_topic_has_two():
    from ros_ws.bag.recorder import TopicCounts

    counts = TopicCounts()
    for seq in (1, 2, 3, 1, 4, 2, 6, 3, 4, 7, 9):      # writer A: 1 2 3 4 6 7 9, B: 1 2 3 4
        counts.sequence(seq)
    assert counts.lost == 2                           # A lost 5 and 8


def test_a_stream_whose_start_never_came_is_loss():
    """A writer numbers its samples from 1: the first 3 of a stream that starts at 4 were
    published before the recorder had matched the writer, and are lost to the bag."""
    from ros_ws.bag.recorder import TopicCounts

    late = TopicCounts()
    for seq in (4, 5, 6):
        late.sequence(seq)
    assert late.lost == 3
    whole = TopicCounts()
    for seq in (1, 2, 3):
        whole.sequence(seq)
    assert whole.lost == 0


def test_type_hashes_are_the_installed_type_descriptions():
    """RIHS01 as each message package's own type description states it; for tf2_msgs (not in
    the wheels) rosbags' computation, which agrees with every installed description."""
    import json

    from rosbags.typesys import Stores, get_typestore

    from ros_ws.bag.writer import type_description_hash

    store = get_typestore(Stores.ROS2_JAZZY)
    for topic in c.ALL_TOPICS:
        name = c.type_name(topic.type)
        package, _, kind = name.split("/")
        path = Path(sys.prefix) / "share" / package / "msg" / f"{kind}.json"
        installed = json.loads(path.read_text())["type_hashes"][0]["hash_string"]
        assert type_description_hash(name) == installed == store.hash_rihs01(name), name
    assert type_description_hash("tf2_msgs/msg/TFMessage").startswith("RIHS01_")


def test_the_frame_template_writes_what_rosbags_serialises():
    from interfaces import frames
    from interfaces.plant_params import load_plant_params
    from ros_ws.bag.tf import TfTemplate, serialize_tf

    plant = load_plant_params()
    template = TfTemplate(frames.joint_transforms(plant, 0.0, 0.0))
    for stamp, theta0, theta1 in ((0, 0.0, 0.0), (1_234_567_890_123, -7.5, 3.1), (10**7, 1e-9, -2)):
        moving = frames.joint_transforms(plant, theta0, theta1)
        assert template.encode(moving, stamp) == serialize_tf(moving, stamp)


def test_the_reference_bag_is_what_ros_tools_expect():
    from support.bag_checks import check_bag

    print(check_bag(ROOT / "bags" / "reference" / "bag"))


def _rerun(bag: Path, out: Path, *extra: str) -> dict:
    done = subprocess.run([FURUTA, "bag", "rerun", str(bag), "--out", str(out), *extra],
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stdout + done.stderr
    rows = json.loads((out / "rerun.json").read_text())["topics"]
    assert set(rows) == {"estimate", "proposal swing_up", "proposal tnmpc", "command"}
    for label, row in rows.items():
        assert row["compared"] == row["recorded"] == row["rerun"] > 500, (label, row)
    return rows


def test_rerun_reproduces_a_run_exactly(tmp_path):
    """`furuta rerun`: a run's sensors through fresh nodes with its own parameters give its
    estimates, proposals and commands bit for bit (the reference scenario, recorded here: the
    same machine, so the same T-NMPC design)."""
    from ros_ws.graph import run
    from ros_ws.graph.scenario import load_scenario

    result = run(load_scenario("reference_run"), tmp_path / "run", progress=False)
    rows = _rerun(result.bag_dir, tmp_path / "same")
    for label, row in rows.items():
        assert row["max_abs_difference"] == 0.0, (label, row)
    assert (tmp_path / "same" / "rerun.png").is_file()


# The committed reference bag was recorded on another machine. Its estimates and swing-up
# proposals are functions of its sensors alone and come back bit for bit; the T-NMPC's design
# (the LMI by Clarabel, the tube by numpy) is solved afresh on each machine and can differ
# there in its last digits (seen: a re-run on an AMD EPYC of the run recorded on an Intel
# Xeon), so its commands come back only this close (N*m, 0.1 % of the torque limit); a real
# change of a parameter moves them by far more (below).
OTHER_MACHINE_COMMAND_NM = 0.01


def test_rerun_of_the_reference_bag_reproduces_it_and_changed_parameters_show(tmp_path):
    """`furuta rerun` of the committed reference run: its estimates and swing-up proposals
    exactly, its commands within OTHER_MACHINE_COMMAND_NM; a later hand-over (a smaller catch
    angle) gives other commands."""
    reference = ROOT / "bags" / "reference" / "bag"
    rows = _rerun(reference, tmp_path / "same")
    for label in ("estimate", "proposal swing_up"):
        assert rows[label]["max_abs_difference"] == 0.0, (label, rows[label])
    assert rows["command"]["max_abs_difference"] <= OTHER_MACHINE_COMMAND_NM, rows["command"]
    changed = tmp_path / "later.yaml"
    changed.write_text("supervisor:\n  ros__parameters:\n    catch_angle_rad: 0.3\n")
    rows = _rerun(reference, tmp_path / "other", "--params", str(changed))
    assert rows["estimate"]["max_abs_difference"] == 0.0        # open loop: the same sensors
    assert rows["command"]["max_abs_difference"] > 0.1
