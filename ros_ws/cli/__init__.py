"""The ``furuta`` command, in verb groups as ``ros2`` has them: ``furuta VERB [ACTION] ...``.

Each verb's options are built only when that verb is asked for (``furuta --help`` lists the
verbs without importing the libraries behind them)."""
from __future__ import annotations

import argparse
import importlib
import sys

# verb -> (module of ros_ws.cli, its register function, one-line help)
VERBS: dict[str, tuple[str, str, str]] = {
    "run": ("run", "register_run", "run a scenario: every node its own process, recorded"),
    "campaign": ("run", "register_campaign", "every paper scenario, and report.md beside the "
                 "paper (the main job)"),
    "bag": ("bag", "register", "record, replay, info, repair, rerun, report, timeline"),
    "study": ("study", "register", "margins, pareto, push-limit, montecarlo, tube-montecarlo, "
              "delays, swing-up-starts, estimate-error"),
    "model": ("model", "register", "build, certify, obstruction, push-box, tube-certificate, "
              "lmpc-design, swing-up-limit"),
    "identify": ("identify", "register", "fit a rig's parameters to a recorded run and write "
                 "them as a rig file"),
    "bench": ("bench", "register", "controllers, graph, floor, bag, soak, codec, all: exit 1 on "
              "a missed target"),
    "foxglove": ("foxglove", "register", "serve the graph's topics live to Foxglove"),
    "node": ("run", "register_node", "start one node of the graph (the launcher uses this)"),
    "params": ("run", "register_params", "every node parameter: default, allowed values, "
               "meaning"),
    "check": ("run", "register_check", "print versions and check that a graph can start"),
}

# the verbs of the previous release: old first words -> the new ones (kept for one release)
ALIASES: dict[str, list[str]] = {
    "record": ["bag", "record"], "replay": ["bag", "replay"], "rerun": ["bag", "rerun"],
    "report": ["bag", "report"], "timeline": ["bag", "timeline"],
    "delays": ["study", "delays"], "montecarlo": ["study", "montecarlo"],
    "swing-up-starts": ["study", "swing-up-starts"], "margins": ["study", "margins"],
    "certify": ["model", "certify"], "lmpc-design": ["model", "lmpc-design"],
    "swing-up-limit": ["model", "swing-up-limit"], "measurements": ["bench", "all"],
    "plant": ["node", "plant"],
}
RENAMED_OPTIONS = {"--output": "--out", "--plant-file": "--plant"}
PLANT_OPTIONS = {"--duration": ("duration_s", float), "--seed": ("seed", int),
                 "--wait-for-subscribers": ("wait_for_subscribers", int),
                 "--plant-file": ("plant_file", str)}


def _plant_alias(rest: list[str]) -> list[str]:
    """The old ``furuta plant [options]`` as ``node plant --ros-args -p ...``."""
    params, i = [], 0
    while i < len(rest):
        option = rest[i]
        if option == "--realtime":
            params.append("lockstep:=false")
        elif option == "--initial-state":
            params.append("initial_state:=[" + ",".join(repr(float(v)) for v in rest[i + 1:i + 5])
                          + "]")
            i += 4
        elif option in PLANT_OPTIONS and i + 1 < len(rest):
            name, kind = PLANT_OPTIONS[option]
            params.append(f"{name}:={kind(rest[i + 1])!r}" if kind is not str
                          else f"{name}:={rest[i + 1]}")
            i += 1
        elif option == "--ros-args":
            return ["--ros-args", *[a for p in params for a in ("-p", p)], *rest[i + 1:]]
        else:
            raise SystemExit(f"furuta plant: {option!r}: use furuta node plant --ros-args -p "
                             "NAME:=VALUE (furuta params plant lists them)")
        i += 1
    return ["--ros-args", *[a for p in params for a in ("-p", p)]] if params else []


def translate(argv: list[str]) -> list[str]:
    """An old spelling in the new one, said on stderr; a new one as it is."""
    if not argv or argv[0] not in ALIASES:
        return argv
    old, rest = argv[0], argv[1:]
    if old == "montecarlo" and "--model" in rest:
        new = ["study", "tube-montecarlo", *[a for a in rest if a != "--model"]]
    elif old == "plant":
        new = ["node", "plant", *_plant_alias(rest)]
    elif old == "bag":
        new = argv
    else:
        new = [*ALIASES[old], *[RENAMED_OPTIONS.get(a, a) for a in rest]]
    print(f"furuta {old}: now spelled `furuta {' '.join(new)}` (the old verb goes in the next "
          "release)", file=sys.stderr, flush=True)
    return new


def build_parser(verb: str | None = None) -> argparse.ArgumentParser:
    """The command's parser; with ``verb``, that verb's options are built too."""
    parser = argparse.ArgumentParser(
        prog="furuta", description="Furuta pendulum: tube-based NMPC reference implementation "
        "on ROS 2 Jazzy.", epilog="`furuta VERB --help` for a verb's actions and options.")
    sub = parser.add_subparsers(dest="command", required=True, metavar="VERB")
    for name, (module, function, text) in VERBS.items():
        p = sub.add_parser(name, help=text, description=text)
        if name == verb:
            getattr(importlib.import_module(f"ros_ws.cli.{module}"), function)(p)
    return parser


def run() -> None:
    """The ``furuta`` executable: ``main``, then exit with its code. Once the command is done, a
    Ctrl-C is ignored: one that lands in the interpreter's shutdown (its logging's atexit hook)
    would print a traceback for a command that has already ended."""
    import signal

    try:
        code = main()
    except KeyboardInterrupt:        # between main's own handling and here
        code = 130
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    sys.exit(code)


def main(argv: list[str] | None = None) -> int:
    from interfaces.ros_env import clear_dead_shm_ports, configure_environment

    configure_environment()
    clear_dead_shm_ports()
    argv = translate(list(sys.argv[1:] if argv is None else argv))
    verb = argv[0] if argv and argv[0] in VERBS else None
    args = build_parser(verb).parse_args(argv)
    from control_nodes.interrupt import is_interrupt
    from interfaces.config import ConfigError
    from ros_ws.bag.writer import BagError
    from ros_ws.graph.probe import LaunchError

    action = getattr(args, "action", None)
    name = f"furuta {args.command}{f' {action}' if action else ''}"
    try:
        return int(args.func(args) or 0)
    except (BagError, ConfigError) as exc:
        print(f"{name}: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"{name}: interrupted", file=sys.stderr)
        return 130
    except RuntimeError as exc:       # CasADi's form of a Ctrl-C during one of its calls
        if not is_interrupt(exc):
            raise
        print(f"{name}: interrupted", file=sys.stderr)
        return 130
    except LaunchError as exc:        # a run inside a study: interrupted, or a node failed
        print(f"{name}: {exc}", file=sys.stderr)
        return 130 if str(exc) == "interrupted" else 1


__all__ = ["ALIASES", "VERBS", "build_parser", "main", "translate"]
