"""The graph's node processes by name: ``furuta node NAME --ros-args ...`` starts one."""
from __future__ import annotations

import importlib

# name -> (module, entry function taking the ROS arguments); imported only when started
NODES: dict[str, tuple[str, str]] = {
    "plant": ("sim_node.ros.plant_node", "main"),
    "estimator": ("control_nodes.ros.estimator_node", "main"),
    "swing_up": ("control_nodes.ros.controller_node", "main_swing_up"),
    "tnmpc": ("control_nodes.ros.controller_node", "main_tnmpc"),
    "lmpc": ("control_nodes.ros.controller_node", "main_lmpc"),
    "supervisor": ("control_nodes.ros.supervisor_node", "main"),
    "recorder": ("ros_ws.bag.recorder", "main"),
}


def start_node(name: str, args: list[str]) -> int:
    module, function = NODES[name]
    return getattr(importlib.import_module(module), function)(args)
