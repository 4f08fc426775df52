"""The repository is a ROS 2 package: colcon (from PyPI) builds it into a workspace, and a node
starts from the install space, its code and configuration found through the installed package."""
from __future__ import annotations

import ast
import os
import re
import shutil
import subprocess
import sys
import time
import tomllib
import xml.etree.ElementTree as ET
from pathlib import Path

from ros_ws.graph.nodes import NODES
from support import ROOT

REPO = ROOT
PACKAGE = "furuta_tnmpc"
SOURCES = ("interfaces", "sim_node", "control_nodes", "ros_ws")
SKIP = {".venv", ".git", "bags", "__pycache__", "build", "install", "log", ".ruff_cache",
        ".pytest_cache"}
COLCON = Path(sys.executable).parent / "colcon"


def manifest() -> ET.Element:
    return ET.parse(REPO / "package.xml").getroot()


def test_the_manifest_is_format_3_ament_python_with_a_valid_name():
    root = manifest()
    assert root.get("format") == "3"
    name = root.findtext("name")
    assert name == PACKAGE and re.fullmatch(r"[a-z][a-z0-9_]*", name)    # REP 144
    assert root.find("export/build_type").text == "ament_python"
    assert (REPO / "resource" / PACKAGE).is_file()
    assert tomllib.loads((REPO / "pyproject.toml").read_text())["project"]["name"] == PACKAGE


def test_every_ros_package_the_code_imports_is_declared():
    """Each ROS package an import names (message packages, rclpy, ...) is an exec_depend."""
    declared = {e.text for e in manifest().iter("exec_depend")}
    suffixes = ("_msgs", "_srvs", "_interfaces")          # message packages
    imported = set()
    for folder in SOURCES:
        for path in (REPO / folder).rglob("*.py"):
            for node in ast.walk(ast.parse(path.read_text())):
                names = ([a.name for a in node.names] if isinstance(node, ast.Import)
                         else [node.module] if isinstance(node, ast.ImportFrom) and node.module
                         and node.level == 0 else [])
                for top in (n.split(".")[0] for n in names):
                    if top == "rclpy" or top.endswith(suffixes):
                        imported.add(top)
    assert imported and imported <= declared, sorted(imported - declared)


def test_there_is_one_executable_per_node_and_furuta():
    scripts = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]["scripts"]
    assert set(scripts) == set(NODES) | {"furuta"}
    for name, (module, _, function) in NODES.items():
        assert scripts[name] == f"{module}:{function}"


def _copy_sources(dest: Path) -> None:
    def ignore(_folder, names):
        return [n for n in names if n in SKIP or n.endswith(".egg-info")]

    shutil.copytree(REPO, dest, ignore=ignore)


def test_colcon_builds_the_package_and_a_node_starts_from_the_install_space(tmp_path,
                                                                            ros_context,
                                                                            ros_domain):
    from rclpy.node import Node

    workspace = tmp_path / "ws"
    _copy_sources(workspace / "src" / PACKAGE)
    env = {k: v for k, v in os.environ.items() if k not in ("AMENT_PREFIX_PATH", "PYTHONPATH")}
    built = subprocess.run([str(COLCON), "build", "--event-handlers", "console_direct-"],
                           cwd=workspace, env=env, capture_output=True, text=True, timeout=300)
    assert built.returncode == 0, built.stdout + built.stderr
    install = workspace / "install"
    lib = install / PACKAGE / "lib" / PACKAGE
    assert {p.name for p in lib.iterdir()} >= set(NODES) | {"furuta"}
    assert (install / PACKAGE / "share" / PACKAGE / "package.xml").is_file()
    assert (install / PACKAGE / "share" / "ament_index" / "resource_index" / "packages"
            / PACKAGE).is_file()

    sourced = f"source {install / 'setup.bash'} && "
    where = subprocess.run(
        ["bash", "-c", sourced + f"{sys.executable} -c 'import interfaces.paths as p; "
         "print(p.GRAPH_FILE)'"], env=env, cwd=tmp_path, capture_output=True, text=True,
        timeout=60)
    assert where.returncode == 0, where.stderr
    assert Path(where.stdout.strip()).is_relative_to(install), where.stdout   # not the checkout

    node_env = dict(env, ROS_DOMAIN_ID=str(ros_domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    plant = subprocess.Popen(["bash", "-c", sourced + f"exec {lib / 'plant'} --ros-args "
                              "-p autostart:=false"], env=node_env, cwd=tmp_path,
                             stdout=subprocess.PIPE,
                             stderr=subprocess.STDOUT, text=True)
    try:
        probe = Node("probe", context=ros_context)
        deadline = time.monotonic() + 60.0
        while "plant" not in probe.get_node_names() and time.monotonic() < deadline:
            time.sleep(0.2)
            assert plant.poll() is None, plant.stdout.read()
        assert "plant" in probe.get_node_names()
        probe.destroy_node()
    finally:
        plant.terminate()
        plant.wait(timeout=20)
