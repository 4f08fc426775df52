"""The graph's node processes by name: ``furuta node NAME --ros-args ...`` starts one."""
from __future__ import annotations

from typing import Callable


def _plant(args):
    from sim_node.plant_node import main
    return main(args)


def _estimator(args):
    from control_nodes.ros.estimator_node import main
    return main(args)


def _swing_up(args):
    from control_nodes.ros.controller_node import main_swing_up
    return main_swing_up(args)


def _tnmpc(args):
    from control_nodes.ros.controller_node import main_tnmpc
    return main_tnmpc(args)


def _lmpc(args):
    from control_nodes.ros.controller_node import main_lmpc
    return main_lmpc(args)


def _supervisor(args):
    from control_nodes.ros.supervisor_node import main
    return main(args)


def _recorder(args):
    from ros_ws.bag.recorder import main
    return main(args)


NODES: dict[str, Callable[[list[str]], int]] = {
    "plant": _plant, "estimator": _estimator, "swing_up": _swing_up, "tnmpc": _tnmpc,
    "lmpc": _lmpc, "supervisor": _supervisor, "recorder": _recorder}
