"""What several verb groups share: the rig, output folders, the results file, the Foxglove
bridge beside a run or a replay."""
from __future__ import annotations

import argparse
import contextlib
import sys
from pathlib import Path

DEFAULT_RIG = "paper"


def add_plant(parser: argparse.ArgumentParser, default: str | None = DEFAULT_RIG,
              what: str = "the rig") -> None:
    from interfaces.paths import rig_names

    shown = f"default {default}" if default else "default: the run's own rig"
    parser.add_argument("--plant", default=default, metavar="NAME_OR_PATH",
                        help=f"{what}: a shipped rig ({', '.join(rig_names())}) or a rig file "
                        f"({shown})")


def rig(args: argparse.Namespace) -> str:
    """``--plant NAME_OR_PATH``, checked: a shipped rig's name as it is (a run's params.yaml
    then names the rig, not a path on this machine), a rig file as its path."""
    from interfaces.plant_params import rig_file_or_exit

    rig_file_or_exit(args.plant)
    return args.plant


def add_design_plant(parser: argparse.ArgumentParser) -> None:
    from interfaces.paths import rig_names

    parser.add_argument("--design-plant", default=None, metavar="NAME_OR_PATH",
                        help="sim-to-real: build the estimator, the controllers and the "
                        "supervisor from this rig (a shipped rig, " + ", ".join(rig_names())
                        + ", or a rig file) while the plant runs --plant: what a mismatch "
                        "in a rig file costs before it meets the hardware (default: --plant)")


def design_rig(args: argparse.Namespace) -> str | None:
    """``--design-plant NAME_OR_PATH``, checked as ``rig`` checks --plant (None: not given)."""
    from interfaces.plant_params import rig_file_or_exit

    if args.design_plant is None:
        return None
    rig_file_or_exit(args.design_plant)
    return args.design_plant


def add_out(parser: argparse.ArgumentParser, default: str, required: bool = False) -> None:
    parser.add_argument("--out", default=None, required=required, metavar="DIR",
                        help=f"output folder{'' if required else f' (default {default})'}")


def out_dir(args: argparse.Namespace, name: str) -> Path:
    """--out, else a new folder bags/<name>-<UTC> (interfaces.paths)."""
    from interfaces.paths import new_run_dir

    return Path(args.out) if args.out else new_run_dir(name)


def add_results(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--results", default=None, metavar="FILE",
                        help="also write this command's section of a results file (e.g. "
                        "docs/results.md: the date, this machine and the command with it; "
                        "the file's other sections are kept)")


def add_foxglove(parser: argparse.ArgumentParser) -> None:
    from ros_ws.bag.foxglove import DEFAULT_HOST, DEFAULT_PORT

    parser.add_argument("--foxglove", nargs="?", type=int, const=DEFAULT_PORT, default=None,
                        metavar="PORT", help="serve every topic live to Foxglove on PORT "
                        f"(default {DEFAULT_PORT}) while it runs")
    parser.add_argument("--foxglove-host", default=DEFAULT_HOST,
                        help=f"address the Foxglove server binds (default {DEFAULT_HOST})")


@contextlib.contextmanager
def foxglove_beside(args: argparse.Namespace, env: dict, plant: str):
    """With --foxglove: ``furuta foxglove`` for ``plant`` on the same domain while the block
    runs."""
    if args.foxglove is None:
        yield
        return
    import subprocess

    from interfaces.ros_env import configure_environment

    bridge = subprocess.Popen(
        [sys.executable, "-m", "ros_ws.cli", "foxglove", "--port", str(args.foxglove),
         "--host", args.foxglove_host, "--plant", str(plant)],
        env=configure_environment(env), stdout=subprocess.PIPE, text=True)
    line = bridge.stdout.readline().strip()
    if not line.startswith("foxglove: serving"):
        bridge.kill()
        raise SystemExit(f"furuta: the Foxglove bridge did not start ({line or 'no output'})")
    print(line, flush=True)
    try:
        yield
    finally:
        bridge.terminate()
        bridge.wait(timeout=10)


def check_range(name: str, value: float, lo: float, hi: float) -> None:
    """A ConfigError naming the option unless lo <= value <= hi."""
    from interfaces.config import ConfigError

    if not lo <= value <= hi:
        raise ConfigError(f"{name} must be in [{lo:g}, {hi:g}], got {value:g}")


def default(function, name: str):
    """The default of ``function``'s parameter ``name``: the library's, written once."""
    import inspect

    return inspect.signature(function).parameters[name].default


def write_results(args: argparse.Namespace, key: str, title: str, body: str) -> None:
    """With --results FILE: this command's section of FILE."""
    if getattr(args, "results", None):
        from ros_ws.report.results import write_section

        print(f"results: {write_section(Path(args.results), key, title, body)} ({key})")


def action(verbs, name: str, text: str) -> argparse.ArgumentParser:
    """A verb's action, its one line shown in the verb's list and atop its own help."""
    return verbs.add_parser(name, help=text, description=text)
