"""Every default written once: each node declares exactly the fields of its settings classes,
with their defaults, descriptions and read-only descriptors, and graph.yaml holds overrides
only."""
from __future__ import annotations

import dataclasses
import math

import pytest
import yaml
from rclpy.parameter import Parameter

from control_nodes.tnmpc import load_tnmpc_config
from interfaces.paths import GRAPH_FILE
from interfaces.plant_params import load_plant_params
from interfaces.ros import contract as c
from interfaces.ros.node import close_node, start_spinning
from ros_ws.graph.nodes import node_class

BUILTIN = {"use_sim_time", "start_type_description_service"}


def fields_of(name: str) -> dict[str, dataclasses.Field]:
    return {f.name: f for cls in node_class(name).PARAMETERS for f in dataclasses.fields(cls)}


@pytest.fixture
def built_node(ros_context, tmp_path):
    """A node of the graph as its process builds it (start_spinning included), no overrides
    but the recorder's required output."""
    made = []

    def build(name: str):
        overrides = ([Parameter("output", value=str(tmp_path / "bag"))]
                     if name == "recorder" else [])
        node = node_class(name)(context=ros_context, parameter_overrides=overrides)
        executor = start_spinning(node) if name != "recorder" else None
        made.append((node, executor))
        return node

    yield build
    for node, executor in made:
        if hasattr(node, "close"):
            node.close()
        close_node(node, executor) if executor else node.destroy_node()


@pytest.mark.parametrize("name", c.NODE_NAMES)
def test_declared_parameters_are_the_settings_fields(built_node, name):
    node = built_node(name)
    fields = fields_of(name)
    declared = set(node._parameters) - BUILTIN
    assert declared == set(fields)
    plant = load_plant_params()
    # the supervisor's rates: the certified region's bound less the rig's estimate error box
    edge = (load_tnmpc_config(plant).pendulum_rate_bound_rad_s
            - plant.estimate_error_half_widths[3])
    from_file = {"lockstep_timeout_s": plant.lockstep_timeout_s,
                 "lockstep_command_delay_s": plant.lockstep_command_delay_s,
                 "release_rate_rad_s": edge, "catch_rate_rad_s": edge}
    given = {"output"} if name == "recorder" else set()
    for key, f in fields.items():
        descriptor = node.describe_parameter(key)
        assert descriptor.read_only and descriptor.description, key
        if not node.has_parameter(key) or node._parameters[key].type_ == Parameter.Type.NOT_SET:
            assert f.default == (), key        # an empty array: declared typed, unset
            continue
        if key in given:
            continue
        value = node.get_parameter(key).value
        expected = from_file[key] if isinstance(f.default, float) and math.isnan(f.default) \
            else f.default
        assert (tuple(value) if isinstance(f.default, tuple) else value) == expected, key


def test_a_run_time_change_is_refused(built_node):
    node = built_node("supervisor")
    result = node.set_parameters([Parameter("catch_angle_rad", value=0.3)])[0]
    assert not result.successful and "read-only" in result.reason


def test_graph_yaml_holds_overrides_only():
    graph = yaml.safe_load(GRAPH_FILE.read_text())
    for name, section in graph.items():
        fields = fields_of(name)
        for key, value in (section.get("ros__parameters") or {}).items():
            assert key in fields, f"{name}.{key} is no parameter of node '{name}'"
            assert value != fields[key].default, f"{name}.{key} repeats its default"
