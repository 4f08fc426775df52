"""What the controllers need before they can start, built once into the cache: the T-NMPC's
design (the LMI, the tube, the terminal set) and its compiled C code, the NMPC swing-up's plan
and its C code.

A run builds what its nodes need before it starts them (``ensure_built``), with progress on
stderr, so no node compiles or plans inside the launcher's start-up wait; ``furuta model
build`` does the same ahead of time (``make setup`` runs it). A build is recorded by a stamp
whose key is everything the artefacts are made from (the rig and controller files, the
controller code, CasADi's version): a stamp that exists means every artefact is in the cache,
and a changed input is a new key."""
from __future__ import annotations

import hashlib
import sys
import threading
import time
from pathlib import Path

from interfaces.paths import SWING_UP_FILE, TNMPC_FILE, cache_dir, rig_file

CONTROLLERS = ("tnmpc", "nmpc_swing_up")
STAMPS = cache_dir("built")
QUIET_S = 3.0          # a build that takes less (its parts were cached) is not announced
_SOURCES = ("control_nodes", "interfaces")


def _say(text: str) -> None:
    print(f"furuta: {text}", file=sys.stderr, flush=True)


def _key(what: str, *files: Path) -> str:
    import casadi

    import control_nodes
    import interfaces

    h = hashlib.sha256(f"{what} casadi {casadi.__version__}".encode())
    for path in files:
        h.update(Path(path).read_bytes())
    for package in (control_nodes, interfaces):
        for source in sorted(Path(package.__path__[0]).rglob("*.py")):
            h.update(source.read_bytes())
    return h.hexdigest()[:20]


def _build_tnmpc(plant_file: Path, tnmpc_file: Path) -> str:
    from control_nodes.tnmpc import TubeNmpc, load_tnmpc_config
    from interfaces.plant_params import load_plant_params

    plant = load_plant_params(plant_file)
    controller = TubeNmpc(plant, load_tnmpc_config(plant, tnmpc_file))
    return f"code {controller.codegen}"


def _build_nmpc_swing_up(plant_file: Path, swing_up_file: Path) -> str:
    from control_nodes.nmpc_swing_up import NmpcSwingUp, load_nmpc_swing_up_config
    from interfaces.plant_params import load_plant_params

    plant = load_plant_params(plant_file)
    law = NmpcSwingUp(plant, load_nmpc_swing_up_config(plant, swing_up_file))
    return f"plan {law.plan.duration_s:.2f} s, code {law.codegen}"


BUILDERS = {"tnmpc": ("the T-NMPC (LMI, tube, terminal set, C code)", _build_tnmpc,
                      TNMPC_FILE),
            "nmpc_swing_up": ("the NMPC swing-up (minimum-time plan, C code)",
                              _build_nmpc_swing_up, SWING_UP_FILE)}


def build(controller: str, plant: str | Path, config_file: Path | None = None,
          quiet_if_built: bool = True) -> bool:
    """Build one controller's artefacts for a rig (name or file) unless its stamp says they
    are built; True if it built. A rig on which a controller cannot be built (no swing-up
    plan exists, say) raises what its constructor raises, before any node starts."""
    what, builder, default_file = BUILDERS[controller]
    plant_file = rig_file(str(plant))
    config = Path(config_file or default_file)
    stamp = STAMPS / f"{controller}_{_key(controller, plant_file, config)}"
    if stamp.is_file():
        if not quiet_if_built:
            _say(f"{what} for {plant}: built")
        return False
    start = time.monotonic()
    shown = threading.Timer(QUIET_S, _say, [f"building {what} for {plant} (once: the cache "
                                             "keeps it) ..."])
    shown.start()                   # said only if it takes long (a cached design does not)
    try:
        how = builder(plant_file, config)
    finally:
        shown.cancel()
    stamp.parent.mkdir(parents=True, exist_ok=True)
    stamp.write_text(how + "\n")
    if time.monotonic() - start >= QUIET_S or not quiet_if_built:
        _say(f"built {what} for {plant} in {time.monotonic() - start:.0f} s ({how})")
    return True


def build_artifacts(plant: str | Path, controllers: list[str] | None = None) -> None:
    """``furuta model build``: every controller's artefacts (or those named) for a rig."""
    for name in controllers or CONTROLLERS:
        try:
            build(name, plant, quiet_if_built=False)
        except RuntimeError as exc:           # e.g. a rig with no swing-up plan
            _say(f"{BUILDERS[name][0]} for {plant}: cannot be built: {exc}")


def needed(params: dict, nodes: list[str]) -> list[tuple[str, str, str]]:
    """(controller, rig, its parameter file) that a run of these nodes with these parameters
    needs built."""
    def values(node: str) -> dict:
        return (params.get(node) or {}).get("ros__parameters") or {}

    out = []
    if "tnmpc" in nodes:
        v = values("tnmpc")
        out.append(("tnmpc", v.get("plant_file", "paper"), v.get("tnmpc_file", str(TNMPC_FILE))))
    if "swing_up" in nodes and values("swing_up").get("controller") == "nmpc":
        v = values("swing_up")
        out.append(("nmpc_swing_up", v.get("plant_file", "paper"),
                    v.get("swing_up_file", str(SWING_UP_FILE))))
    return out


def ensure_built(params: dict, nodes: list[str]) -> None:
    """Before a run's nodes start: build what they need (nothing when it is built)."""
    for controller, plant, config in needed(params, nodes):
        build(controller, plant, config)
