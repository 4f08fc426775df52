"""Where the project's files are: the one module that knows file locations.

* Configuration (``config/*.yaml``) and scenarios (``scenarios/*.yaml``) ship as package data of
  ``ros_ws`` and are found through the installed package (``importlib.resources``), so an
  installed copy works without a checkout. Only the data is located here; no code of ``ros_ws``
  is imported.
* The cache of compiled solvers and solved LMIs is per user: ``$FURUTA_CACHE_DIR``, else
  ``$XDG_CACHE_HOME/furuta_tnmpc``, else ``~/.cache/furuta_tnmpc``. Entries are keyed by a hash of
  what they were built from, so a stale entry is never read.
* Runs go below ``$FURUTA_BAGS_DIR``, else ``bags/`` in the current directory (as ``ros2 bag
  record`` writes where it is started).
"""
from __future__ import annotations

import os
from datetime import UTC, datetime
from importlib import resources
from pathlib import Path

DATA_PACKAGE = "ros_ws"


def _data_dir(name: str) -> Path:
    return Path(str(resources.files(DATA_PACKAGE).joinpath(name)))


CONFIG_DIR = _data_dir("config")
SCENARIO_DIR = _data_dir("scenarios")
PLANT_FILE = CONFIG_DIR / "plant.yaml"          # the paper's rig, the default
RIG_DIR = CONFIG_DIR / "rigs"                   # the other shipped rigs, one file each
TNMPC_FILE = CONFIG_DIR / "tnmpc.yaml"
LMPC_FILE = CONFIG_DIR / "lmpc.yaml"
LMPC_TWO_OUTPUT_FILE = CONFIG_DIR / "lmpc_two_output.yaml"   # a labelled extra
SWING_UP_FILE = CONFIG_DIR / "swing_up.yaml"
GRAPH_FILE = CONFIG_DIR / "graph.yaml"


def rig_names() -> list[str]:
    """The shipped rigs, found by name: ``paper`` (plant.yaml) and rigs/<name>.yaml."""
    return ["paper", *sorted(p.stem for p in RIG_DIR.glob("*.yaml"))]


def named_yaml(name_or_path: str, folder: Path, kind: str, known: list[str],
               hint: str = "") -> Path:
    """A YAML file given by path (it must exist) or by its name in ``folder``; ValueError (one
    line: the kind, and the known names) for anything else."""
    path = Path(name_or_path)
    if path.suffix in (".yaml", ".yml"):
        if not path.is_file():
            raise ValueError(f"{path}: {kind} file not found")
        return path
    path = folder / f"{name_or_path}.yaml"
    if not path.is_file():
        raise ValueError(f"unknown {kind} '{name_or_path}' (known: {', '.join(known)}{hint})")
    return path


def rig_file(name_or_path: str) -> Path:
    """A rig's parameter file from its name (``paper``, ``qube_servo2``) or a path to a YAML
    file; ValueError (one line, with the known names) for anything else."""
    if name_or_path == "paper":
        return PLANT_FILE
    return named_yaml(name_or_path, RIG_DIR, "rig", rig_names(), "; or a path to a rig file")


def cache_dir(kind: str) -> Path:
    """The cache folder for one kind of artefact ("codegen", "ancillary", ...)."""
    root = os.environ.get("FURUTA_CACHE_DIR")
    if not root:
        xdg = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
        root = str(Path(xdg) / "furuta_tnmpc")
    return Path(root) / kind


def bags_dir() -> Path:
    return Path(os.environ.get("FURUTA_BAGS_DIR") or Path.cwd() / "bags")


def run_stamp(now: datetime | None = None) -> str:
    """The UTC time stamp in every run folder's name (``20261215T124349Z``)."""
    return (now or datetime.now(UTC)).strftime("%Y%m%dT%H%M%SZ")


def new_run_dir(name: str) -> Path:
    """A fresh folder name for a run, a campaign or a study: ``<bags>/<name>-<UTC stamp>``."""
    return bags_dir() / f"{name}-{run_stamp()}"
