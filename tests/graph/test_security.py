"""The graph's security rules without DDS security (the wheels' Fast DDS has none): localhost
discovery and a private domain by default, other hosts only when asked, one command topic whose
stamps must come from the plant's own clock."""
from __future__ import annotations

from pathlib import Path

import pytest
import rclpy
from rclpy.node import Node

from interfaces.config import ConfigError
from interfaces.ros import contract as c
from interfaces.ros_env import PRIVATE_DOMAIN_RANGE
from ros_ws.graph import Graph, Network
from ros_ws.graph.scenario import load_scenario
from support.graph_tools import make_plant, spin_until


def graph_env(shell: dict, network: Network = Network()) -> dict:
    return Graph(load_scenario("stabilize_tnmpc"), Path("/nonexistent"), False, shell,
                 network).env


def test_launcher_keeps_the_graph_on_this_host_and_a_private_domain_by_default():
    env = graph_env({"ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET", "ROS_STATIC_PEERS": "192.0.2.9"})
    assert env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
    assert "ROS_STATIC_PEERS" not in env
    lo, hi = PRIVATE_DOMAIN_RANGE
    assert lo <= int(env["ROS_DOMAIN_ID"]) <= hi
    assert graph_env({"ROS_DOMAIN_ID": "42"})["ROS_DOMAIN_ID"] == "42"   # a caller's choice stays


def test_other_hosts_only_when_asked():
    env = graph_env({}, Network("LOCALHOST", ("192.0.2.1", "192.0.2.2")))
    assert env["ROS_STATIC_PEERS"] == "192.0.2.1;192.0.2.2"
    assert graph_env({}, Network("SUBNET"))["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "SUBNET"
    with pytest.raises(ConfigError, match="discovery range 'WORLD' is not one of"):
        Network("WORLD")


def test_a_graph_is_invisible_from_another_domain(ros_context, ros_domain):
    plant = make_plant(ros_context)
    other = rclpy.Context()
    rclpy.init(context=other, domain_id=(ros_domain % 100) + 101)   # outside the private range
    try:
        same = Node("same_domain", context=ros_context)
        stranger = Node("other_domain", context=other)
        from rclpy.executors import SingleThreadedExecutor

        executor = SingleThreadedExecutor(context=ros_context)
        executor.add_node(plant)
        executor.add_node(same)
        assert spin_until(executor, lambda: same.count_publishers(c.JOINT_STATES.name) > 0, 10.0)
        other_exec = SingleThreadedExecutor(context=other)
        other_exec.add_node(stranger)
        spin_until(other_exec, lambda: stranger.count_publishers(c.JOINT_STATES.name) > 0, 3.0)
        assert stranger.count_publishers(c.JOINT_STATES.name) == 0
        assert stranger.count_subscribers(c.COMMAND.name) == 0
        stranger.destroy_node()
        same.destroy_node()
    finally:
        plant.destroy_node()
        rclpy.shutdown(context=other)


def test_the_plant_obeys_one_command_topic_only(ros_context):
    plant = make_plant(ros_context)
    inputs = sorted(s.topic_name for s in plant.subscriptions
                    if not s.topic_name.endswith("parameter_events"))
    assert inputs == sorted(["/" + c.COMMAND.name, "/" + c.PUSH.name])
    plant.destroy_node()


def test_commands_must_be_stamped_by_the_plant_clock(plant_params):
    from sim_node.simulation import PlantSimulation

    sim = PlantSimulation(plant_params, [0.0, 3.14, 0.0, 0.0], 0)
    for _ in range(5):
        sim.command(1.0, sim.now_ns)
        sim.advance_period()
    assert "ahead of the plant clock" in sim.command(5.0, sim.now_ns + 1)
    assert "older than the last command" in sim.command(5.0, sim.now_ns - 20_000_000)
    assert sim.command(2.0, sim.now_ns) == ""
    counters = sim.actuator.counters
    assert counters.rejected_stamp_future == 1 and counters.rejected_stamp_backwards == 1
    sim.close()
