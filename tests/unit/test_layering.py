"""The layering rule of the README's layout section, checked on every import (ast, module level
and inside functions alike):

    interfaces  <-  {sim_node, control_nodes}  <-  ros_ws
    inside ros_ws:  graph  <-  bag  <-  report  <-  studies  <-  bench  <-  cli

* a package imports only itself and the layers below it (sim_node and control_nodes never
  import each other), and so does each sub-package of ros_ws;
* in interfaces, sim_node and control_nodes the core never imports its ``ros`` sub-package;
* rclpy and ROS message packages are imported only in ``*/ros/`` modules and in ros_ws;
* file locations come from interfaces.paths alone (no module builds a path from its own
  ``__file__``).
"""
from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = ("interfaces", "sim_node", "control_nodes", "ros_ws")
ALLOWED = {"interfaces": {"interfaces"},
           "sim_node": {"interfaces", "sim_node"},
           "control_nodes": {"interfaces", "control_nodes"},
           "ros_ws": set(PACKAGES)}
ROS_WS_LAYERS = ("graph", "bag", "report", "studies", "bench", "cli")
ROS_TOP_LEVEL = {"rclpy", "rosidl_runtime_py", "rosidl_parser", "rpyutils", "rmw",
                 "builtin_interfaces", "std_srvs", "rosgraph_msgs", "type_description_interfaces"}


def is_ros(module: str) -> bool:
    top = module.split(".")[0]
    return top in ROS_TOP_LEVEL or top.endswith(("_msgs", "_srvs", "_interfaces"))


def module_name(path: Path, root: Path) -> str:
    parts = path.relative_to(root).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imports(path: Path, root: Path) -> list[tuple[int, str]]:
    """(line, absolute module) of every import in the file; relative imports resolved."""
    tree = ast.parse(path.read_text(), str(path))
    package = module_name(path, root).split(".")
    if path.name != "__init__.py":
        package = package[:-1]
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                base = ".".join(package[:len(package) - node.level + 1] + ([base] if base else []))
            out.append((node.lineno, base))
            out += [(node.lineno, f"{base}.{a.name}") for a in node.names
                    if (root / Path(*f"{base}.{a.name}".split("."))).with_suffix(".py").is_file()]
    return out


def in_ros_adapter(module: str) -> bool:
    parts = module.split(".")
    return parts[0] == "ros_ws" or "ros" in parts[1:]


def violations(path: Path, root: Path = ROOT) -> list[str]:
    me = module_name(path, root)
    layer = me.split(".")[0]
    found = []
    for line, target in imports(path, root):
        where = f"{path.relative_to(root)}:{line} imports {target}"
        top = target.split(".")[0]
        if top in PACKAGES or top in ("tests", "benchmarks"):
            if top not in ALLOWED[layer]:
                found.append(f"{where}: {layer} may import only {sorted(ALLOWED[layer])}")
            elif top == layer and layer != "ros_ws":
                mine, theirs = me.split("."), target.split(".")
                if "ros" in theirs[1:2] and "ros" not in mine[1:2]:
                    found.append(f"{where}: the core of {layer} must not import its ros adapters")
            elif top == layer == "ros_ws":
                mine, theirs = me.split(".")[1:2], target.split(".")[1:2]
                if mine and theirs and theirs[0] in ROS_WS_LAYERS and (
                        mine[0] not in ROS_WS_LAYERS
                        or ROS_WS_LAYERS.index(theirs[0]) > ROS_WS_LAYERS.index(mine[0])):
                    found.append(f"{where}: ros_ws.{mine[0]} may import only "
                                 f"{list(ROS_WS_LAYERS[:ROS_WS_LAYERS.index(mine[0]) + 1])}"
                                 if mine[0] in ROS_WS_LAYERS else
                                 f"{where}: ros_ws.{mine[0]} is not a layer of ros_ws "
                                 f"({', '.join(ROS_WS_LAYERS)})")
        elif is_ros(target) and not in_ros_adapter(me):
            found.append(f"{where}: ROS imports belong in */ros/ modules and ros_ws")
    text = path.read_text()
    if layer != "ros_ws" and me != "interfaces.paths" and "Path(__file__)" in text:
        found.append(f"{path.relative_to(root)}: builds a path from __file__ "
                     "(file locations come from interfaces.paths)")
    return found


def project_files() -> list[Path]:
    return sorted(p for pkg in PACKAGES for p in (ROOT / pkg).rglob("*.py"))


def test_every_import_follows_the_layering_rule():
    problems = [v for path in project_files() for v in violations(path)]
    assert not problems, "\n".join(problems)


def test_ros_ws_is_its_layers_only():
    """ros_ws holds its sub-packages (and its data folders), no loose modules."""
    loose = [p.name for p in (ROOT / "ros_ws").glob("*.py") if p.name != "__init__.py"]
    packages = {p.name for p in (ROOT / "ros_ws").iterdir() if (p / "__init__.py").is_file()}
    assert not loose and packages == set(ROS_WS_LAYERS), (loose, packages)


def test_a_lower_ros_ws_layer_importing_a_higher_one_is_found(tmp_path):
    (tmp_path / "ros_ws" / "graph").mkdir(parents=True)
    bad = tmp_path / "ros_ws" / "graph" / "extra.py"
    bad.write_text("from ros_ws.studies.campaign import run_campaign\n")
    assert any("ros_ws.graph may import only" in v for v in violations(bad, tmp_path))


def test_every_package_directory_is_a_package():
    missing = [str(d.relative_to(ROOT)) for pkg in PACKAGES for d in [ROOT / pkg,
               *(ROOT / pkg).rglob("*")]
               if d.is_dir() and any(d.glob("*.py")) and not (d / "__init__.py").is_file()]
    assert not missing


@pytest.mark.parametrize("source, expected", [
    ("import rclpy\n", "ROS imports belong"),
    ("from control_nodes.tnmpc import TubeNmpc\n", "sim_node may import only"),
    ("from sim_node.ros.plant_node import PlantNode\n", "must not import its ros adapters"),
])
def test_the_checker_finds_a_forbidden_edge(tmp_path, source, expected):
    """The rule is enforced, not only stated: a core module of sim_node with a forbidden import
    is reported."""
    (tmp_path / "sim_node").mkdir()
    bad = tmp_path / "sim_node" / "physics_extra.py"
    bad.write_text(source)
    assert any(expected in v for v in violations(bad, tmp_path))
