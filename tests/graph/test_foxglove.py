"""The live Foxglove view: a WebSocket client, as Foxglove is one, connects to the bridge of a
running graph, gets the server's info and the channels, subscribes to one and decodes its
messages with the schema the server advertised."""
from __future__ import annotations

import asyncio
import json
import os
import re
import socket
import struct
import subprocess
import sys
from pathlib import Path

import pytest
from rosbags.typesys import Stores, get_typestore

from interfaces.ros import contract as c
from support import ROOT
from support.runs import scenario_file

FURUTA = str(Path(sys.executable).parent / "furuta")
MESSAGE_DATA = 0x01           # the SDK's WebSocket protocol (foxglove.sdk.v1): server binary opcode


def types_from_schema(text: str, name: str) -> dict:
    """The types of a ros2msg schema: the message, then each dependency after a line of '='
    and 'MSG: pkg/Name' (the layout rosbag2 and Foxglove use)."""
    from rosbags.typesys import get_types_from_msg

    types = {}
    for i, section in enumerate(re.split(r"\n=+\n", text)):
        if i == 0:
            types.update(get_types_from_msg(section, name))
            continue
        header, _, body = section.partition("\n")
        package, kind = header.removeprefix("MSG: ").strip().split("/")
        types.update(get_types_from_msg(body, f"{package}/msg/{kind}"))
    return types


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


async def _watch(port: int, topic: str, wanted: int, timeout_s: float = 120.0):
    import websockets

    uri = f"ws://127.0.0.1:{port}"
    for _ in range(100):                     # until the bridge listens
        try:
            ws = await websockets.connect(uri, subprotocols=["foxglove.sdk.v1"],
                                          max_size=None)
            break
        except OSError:
            await asyncio.sleep(0.2)
    else:
        raise AssertionError(f"nothing listens on {uri}")
    info, channels, payloads = None, {}, []
    async with ws:
        async with asyncio.timeout(timeout_s):
            while len(payloads) < wanted:
                frame = await ws.recv()
                if isinstance(frame, str):
                    message = json.loads(frame)
                    if message["op"] == "serverInfo":
                        info = message
                    elif message["op"] == "advertise":
                        for ch in message["channels"]:
                            channels[ch["topic"]] = ch
                            if ch["topic"] == topic:
                                await ws.send(json.dumps({"op": "subscribe", "subscriptions": [
                                    {"id": 7, "channelId": ch["id"]}]}))
                elif frame[0] == MESSAGE_DATA:
                    subscription, log_time = struct.unpack_from("<IQ", frame, 1)
                    assert subscription == 7
                    payloads.append((log_time, bytes(frame[13:])))
    return info, channels, payloads


def test_a_websocket_client_sees_the_graph_live(tmp_path, ros_domain):
    port = _free_port()
    env = dict(os.environ, ROS_DOMAIN_ID=str(ros_domain))
    # lockstep runs several times faster than real time: 20 s of simulation leave a client
    # that is slow to connect on a loaded machine room for its 50 estimates
    run = subprocess.Popen([FURUTA, "run", scenario_file(tmp_path, "live", duration_s=20.0),
                            "--out", str(tmp_path / "run"), "--no-report", "--foxglove",
                            str(port)], env=env, stdout=subprocess.PIPE,
                           stderr=subprocess.STDOUT, text=True)
    try:
        info, channels, payloads = asyncio.run(_watch(port, "/estimator/state", 50))
    finally:
        out = run.communicate(timeout=300)[0]
    assert run.returncode == 0, out
    assert f"foxglove: serving ws://127.0.0.1:{port}" in out
    assert info is not None and "time" in info["capabilities"]
    for topic in ("/sensors/joint_states", "/estimator/state", "/controllers/tnmpc/torque",
                  "/diagnostics", "/robot_description", c.TF_NAME, c.TF_STATIC_NAME):
        assert channels[topic]["encoding"] == "cdr", topic
        assert channels[topic]["schemaEncoding"] == "ros2msg", topic
    estimate = channels["/estimator/state"]
    assert estimate["schemaName"] == "sensor_msgs/msg/JointState"
    # decode with the advertised schema alone: rosbags builds the types from its text
    store = get_typestore(Stores.EMPTY)
    store.register(types_from_schema(estimate["schema"], estimate["schemaName"]))
    decoded = [(t, store.deserialize_cdr(p, estimate["schemaName"])) for t, p in payloads]
    assert len(decoded) >= 50
    for log_time, msg in decoded:
        assert list(msg.name) == list(c.JOINT_NAMES) and len(msg.position) == 2
        assert log_time == msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
    stamps = [t for t, _ in decoded]
    assert stamps == sorted(stamps) and stamps[-1] > stamps[0]       # simulated time moves


@pytest.mark.parametrize("declared", [True, False], ids=["declared", "not declared"])
def test_with_the_live_view_beside_a_recorder_that_discovers_late_still_gets_every_sample(
        tmp_path, ros_domain, monkeypatch, declared):
    """The live view reads every topic, as the recorder does. The launcher starts the plant
    once every writer has matched as many readers as the graph should have, and those counts
    are numbers: the bridge's reader stood in for a recorder's not yet matched, and a
    --foxglove run lost two /diagnostics messages on their way to the bag. A run counts the
    readers of the observers it declares ("foxglove"). Here the bridge is up before the graph
    and the recorder is held still while the later nodes come up. Declared: the bag holds
    every period of every loop topic, every writer's from its first. Not declared: the run
    fails and says what the bag is missing."""
    from collections import Counter

    from interfaces.plant_params import load_plant_params
    from interfaces.ros_env import configure_environment
    from ros_ws.bag.reader import BagReader
    from ros_ws.graph import LaunchError
    from ros_ws.graph.scenario import load_scenario
    from support.recorder_hold import run_with_recorder_held

    env = dict(os.environ, ROS_DOMAIN_ID=str(ros_domain))
    scenario = load_scenario(scenario_file(tmp_path, "held", duration_s=3.0))
    bridge = subprocess.Popen([sys.executable, "-m", "ros_ws.cli", "foxglove", "--port",
                               str(_free_port()), "--plant", str(scenario.plant_file)],
                              env=configure_environment(dict(env)), stdout=subprocess.PIPE,
                              text=True)

    def run_held():
        return run_with_recorder_held(
            scenario, tmp_path / "run", ("estimator", "swing_up", "tnmpc", "supervisor"),
            monkeypatch, env=env, observers=("foxglove",) if declared else ())

    try:
        assert bridge.stdout.readline().startswith("foxglove: serving")
        if not declared:
            with pytest.raises(LaunchError, match="no message of .*estimator/state|were lost"):
                run_held()
            return
        result, held = run_held()
    finally:
        bridge.terminate()
        bridge.wait(timeout=10)
    assert held, "the recorder was never held"
    counts = Counter(m.topic for m in BagReader(result.bag_dir).messages())
    periods = round(scenario.duration_s * load_plant_params(scenario.plant_file).control_rate_hz)
    for topic in (c.CLOCK, c.JOINT_STATES, c.TRUE_STATE, c.ESTIMATE, c.COMMAND):
        assert counts[c.absolute_name(topic)] == periods + 1, topic.name


def test_the_shipped_layout_plots_fields_that_exist():
    """Every message path of docs/foxglove-layout.json names a topic the graph (or the bag's
    frame tree) has and a field of its type, with an index inside what the contract puts
    there (e.g. the decomposition's four efforts)."""
    layout = json.loads((ROOT / "docs"
                         / "foxglove-layout.json").read_text())
    store = get_typestore(Stores.ROS2_JAZZY)
    types = {c.absolute_name(t): c.type_name(t.type) for t in c.ALL_TOPICS}
    sizes = {"/controllers/tnmpc/decomposition": {"effort": len(c.DECOMPOSITION_NAMES)},
             "/controllers/tnmpc/reference": {"position": 2, "velocity": 2, "effort": 2},
             "/sensors/joint_states": {"position": 2}, "/estimator/state": {"position": 2},
             "/sim/true_state": {"position": 2}, "/plant/torque_command": {"effort": 1}}
    paths = [p["value"] for cfg in layout["configById"].values() for p in cfg.get("paths", [])]
    paths += [cfg["topicPath"] for cfg in layout["configById"].values() if "topicPath" in cfg]
    assert len(paths) >= 10
    for path in paths:
        match = re.fullmatch(r"(/[\w/]+)(?:\.(\w+)(?:\[(\d+)\])?)?(?:\.@\w+)?", path)
        assert match, path
        topic, field, index = match.groups()
        assert topic in types, path
        if field is not None:
            fields = dict(store.fielddefs[types[topic]][1])
            assert field in fields, path
        if index is not None:
            assert int(index) < sizes[topic][field], path
    for cfg in layout["configById"].values():
        for layer in cfg.get("layers", {}).values():
            if layer.get("sourceType") == "topic":
                assert layer["topic"] in types
