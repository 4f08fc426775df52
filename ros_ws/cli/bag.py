"""``furuta bag {record, replay, info, repair, rerun, report, timeline}``: bags and the runs
around them."""
from __future__ import annotations

import argparse
import json
import os
from pathlib import Path

from ros_ws.cli.common import action, add_foxglove, add_out, add_plant, foxglove_beside


def _field_default(cls, name: str):
    import dataclasses

    return next(f.default for f in dataclasses.fields(cls) if f.name == name)


def record(args: argparse.Namespace) -> int:
    from ros_ws.bag import recorder

    ros_args = ["--ros-args", "-p", f"output:={args.out}",
                "-p", f"sim_time:={'true' if args.sim_time else 'false'}"]
    if args.chunk_size is not None:
        ros_args += ["-p", f"chunk_size_bytes:={args.chunk_size}"]
    if args.topics:
        ros_args += ["-p", "topics:=[" + ",".join(f"'{t}'" for t in args.topics) + "]"]
    return recorder.main(["furuta_recorder", *ros_args])


def replay(args: argparse.Namespace) -> int:
    from interfaces.plant_params import rig_file_or_exit
    from ros_ws.bag.player import replay as play
    from ros_ws.graph.artifacts import recorded_rig

    plant = args.plant or recorded_rig(Path(args.bag)) or "paper"
    if args.foxglove is not None:
        rig_file_or_exit(plant)
    with foxglove_beside(args, dict(os.environ), plant):
        return play(args.bag, rate=args.rate, topics=args.topics, loop=args.loop,
                    clock=args.clock, wait_for_subscribers=args.wait_for_subscribers)


def info(args: argparse.Namespace) -> int:
    from ros_ws.bag.info import bag_info

    print(bag_info(args.bag))
    return 0


def repair(args: argparse.Namespace) -> int:
    from ros_ws.bag.reader import repair as mend

    target, contents = mend(args.bag, args.out)
    total = sum(t.count for t in contents.topics.values())
    note = f" ({contents.problem})" if contents.problem else ""
    print(f"repaired {args.bag} -> {target}: {total} messages{note}")
    return 0


def rerun(args: argparse.Namespace) -> int:
    from ros_ws.bag.rerun import rerun as again
    from ros_ws.bag.rerun import table

    through = [n.strip() for n in args.through.split(",")] if args.through else None
    result = again(args.bag, Path(args.out), through, Path(args.params) if args.params else None)
    print(table(result))
    print(f"wrote {args.out}/bag, rerun.md, rerun.json, rerun.png")
    return 0 if result["unanswered_periods"] == 0 else 1


def report(args: argparse.Namespace) -> int:
    from ros_ws.report import write_report

    print(json.dumps(write_report(args.run_dir), indent=2))
    return 0


def timeline(args: argparse.Namespace) -> int:
    import yaml

    from interfaces.config import ConfigError
    from ros_ws.report.timeline import timeline_table

    run_dir = Path(args.run_dir)
    scenario = run_dir / "scenario.yaml"
    if not scenario.is_file():
        raise ConfigError(f"{run_dir}: no scenario.yaml: not a run folder")
    print(timeline_table(run_dir / "bag", yaml.safe_load(scenario.read_text())["stabilizer"]))
    return 0


def register(parser: argparse.ArgumentParser) -> None:
    from ros_ws.bag.recorder import RecorderParameters

    verbs = parser.add_subparsers(dest="action", required=True, metavar="ACTION")

    p = action(verbs, "record", "record the graph's topics to a rosbag2/MCAP bag")
    add_out(p, "", required=True)
    p.add_argument("--topics", nargs="+", default=None, help="topics (default: all)")
    chunk = _field_default(RecorderParameters, "chunk_size_bytes")
    p.add_argument("--chunk-size", type=int, default=None, metavar="BYTES",
                   help=f"MCAP chunk size: at most this much is lost on a crash (default "
                   f"{chunk})")
    p.add_argument("--sim-time", action="store_true", help="stamp with /clock time")
    p.set_defaults(func=record)

    p = action(verbs, "replay", "publish a bag's messages with their timing")
    p.add_argument("bag")
    p.add_argument("--rate", type=float, default=1.0, help="time scale (default 1)")
    p.add_argument("--topics", nargs="+", default=None, help="only these topics")
    p.add_argument("--loop", action="store_true", help="start over at the end")
    p.add_argument("--clock", action="store_true",
                   help="publish /clock from the bag (for use_sim_time nodes)")
    p.add_argument("--wait-for-subscribers", type=int, default=0, metavar="N",
                   help="wait (10 s at most) until every topic has N subscribers (default 0)")
    add_foxglove(p)
    add_plant(p, default=None, what="with --foxglove, the rig the viewer draws")
    p.set_defaults(func=replay)

    p = action(verbs, "info", "topics, types, counts, duration and rates")
    p.add_argument("bag")
    p.set_defaults(func=info)

    p = action(verbs, "repair", "rewrite a bag whose recorder was killed")
    p.add_argument("bag")
    add_out(p, "BAG-repaired")
    p.set_defaults(func=repair)

    p = action(verbs, "rerun", "a bag's sensors through fresh estimator, controller "
                         "and supervisor nodes (lockstep by its clock), compared with it")
    p.add_argument("bag")
    p.add_argument("--through", default=None, metavar="NODES",
                   help="nodes, comma-separated (default: estimator, the recorded "
                   "controllers, supervisor)")
    p.add_argument("--params", default=None, metavar="FILE",
                   help="a parameter file over the run's params.yaml")
    add_out(p, "", required=True)
    p.set_defaults(func=rerun)

    p = action(verbs, "report", "metrics.json and figure.png of a run, from its bag")
    p.add_argument("run_dir", metavar="RUN")
    p.set_defaults(func=report)

    p = action(verbs, "timeline", "where a period's wall time goes: each hop of the "
                         "loop, from a run's bag")
    p.add_argument("run_dir", metavar="RUN")
    p.set_defaults(func=timeline)
