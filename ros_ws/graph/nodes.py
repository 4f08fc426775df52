"""Where each node of the contract's node table is implemented: ``furuta node NAME --ros-args
...`` starts one, ``furuta params`` lists their parameters. Modules are imported only when
needed (a node process loads its own code only)."""
from __future__ import annotations

import dataclasses
import importlib

from interfaces import settings
from interfaces.config import load_yaml
from interfaces.paths import GRAPH_FILE
from interfaces.ros import contract as c

# name -> (module, node class, entry function taking the ROS arguments)
NODES: dict[str, tuple[str, str, str]] = {
    "plant": ("sim_node.ros.plant_node", "PlantNode", "main"),
    "estimator": ("control_nodes.ros.estimator_node", "EstimatorNode", "main"),
    "swing_up": ("control_nodes.ros.controller_node", "SwingUpNode", "main_swing_up"),
    "tnmpc": ("control_nodes.ros.controller_node", "TnmpcNode", "main_tnmpc"),
    "lmpc": ("control_nodes.ros.controller_node", "LmpcNode", "main_lmpc"),
    "supervisor": ("control_nodes.ros.supervisor_node", "SupervisorNode", "main"),
    "recorder": ("ros_ws.bag.recorder", "RecorderNode", "main"),
}
assert set(NODES) == set(c.NODE_NAMES), "every node of the contract has an implementation"


def start_node(name: str, args: list[str]) -> int:
    module, _, function = NODES[name]
    return getattr(importlib.import_module(module), function)(args)


def node_class(name: str) -> type:
    module, cls, _ = NODES[name]
    return getattr(importlib.import_module(module), cls)


def parameter_table(names: list[str] | None = None) -> str:
    """Every parameter of the named nodes (default: all): default, allowed values and what it
    does, from the settings classes the nodes declare them from."""
    lines = []
    for name in names or list(NODES):
        lines.append(f"{name}:")
        for cls in node_class(name).PARAMETERS:
            for f in dataclasses.fields(cls):
                s = settings.spec(f)
                allowed = (f"one of {', '.join(repr(x) for x in s['choices'])}" if s["choices"]
                           else f"[{s['lo']}, {s['hi']}]" if s["lo"] is not None
                           or s["hi"] is not None else "")
                from_file = isinstance(f.default, float) and f.default != f.default   # NaN
                default = "(the plant file's)" if from_file else repr(f.default)
                lines.append(f"  {f.name} = {default}  {allowed}\n      {s['description']}")
    return "\n".join(lines)


def configured_settings(cls, node: str, graph_file=GRAPH_FILE):
    """A node's settings class as a run starts the node: its defaults with graph.yaml's
    overrides of the fields it has."""
    values = (load_yaml(graph_file).get(node) or {}).get("ros__parameters") or {}
    fields = {f.name for f in dataclasses.fields(cls)}
    return settings.build(cls, {k: v for k, v in values.items() if k in fields},
                          f"{graph_file}: {node}")
