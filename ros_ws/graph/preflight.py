"""Before any node starts: every configuration file loaded, and start-up errors traced to the
file that set the parameter they name."""
from __future__ import annotations

import re

from interfaces.config import ConfigError, load_yaml
from interfaces.paths import GRAPH_FILE
from ros_ws.graph.scenario import Scenario


def preflight(params: dict) -> None:
    """Load every configuration file the nodes will read (ConfigError names the file, the key
    and the allowed range), so a bad file stops the run before any node starts."""
    from control_nodes.lmpc import DEFAULT_LMPC_FILE, load_lmpc_design
    from control_nodes.swing_up import DEFAULT_SWING_UP_FILE, load_identification_excitation
    from control_nodes.tnmpc import DEFAULT_TNMPC_FILE, load_tnmpc_config
    from interfaces.plant_params import DEFAULT_PLANT_FILE, load_plant_params

    files = {"tnmpc": ("tnmpc_file", DEFAULT_TNMPC_FILE, load_tnmpc_config),
             "lmpc": ("lmpc_file", DEFAULT_LMPC_FILE, load_lmpc_design),
             # the laws and the identification run's excitation (which loads them too)
             "swing_up": ("swing_up_file", DEFAULT_SWING_UP_FILE,
                          load_identification_excitation)}
    for name, section in params.items():
        values = section.get("ros__parameters", {})
        plant = load_plant_params(values.get("plant_file", DEFAULT_PLANT_FILE))
        if name in files:
            key, default, loader = files[name]
            loader(plant, values.get(key, default))


def parameter_origin(message: str, scenario: Scenario, node: str) -> str:
    """Where a parameter named in a node's start-up error was set: the scenario or graph.yaml
    (empty if the message names no parameter, or it was a node default)."""
    found = re.search(r"parameter '([^']+)'", message)
    if not found:
        return ""
    key = found.group(1)
    if key in scenario.parameters.get(node, {}):
        return f" (set in {scenario.source}, parameters.{node})"
    try:
        graph = load_yaml(GRAPH_FILE)
    except ConfigError:
        return ""
    section = graph.get(node) or {}
    if key in (section.get("ros__parameters") or {}):
        return f" (set in {GRAPH_FILE}, {node}.ros__parameters)"
    return ""
