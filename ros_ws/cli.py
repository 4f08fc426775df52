"""The ``furuta`` command: one entry point with a subcommand per job."""
from __future__ import annotations

import argparse
import sys

from interfaces.ros_env import configure_environment


def _plant(args: argparse.Namespace) -> int:
    from sim_node import plant_node

    ros_args = ["--ros-args",
                "-p", f"duration_s:={args.duration}",
                "-p", f"seed:={args.seed}",
                "-p", f"lockstep:={'false' if args.realtime else 'true'}"]
    if args.initial_state is not None:
        ros_args += ["-p", "initial_state:=[" + ",".join(f"{v!r}" for v in args.initial_state) + "]"]
    if args.plant_file:
        ros_args += ["-p", f"plant_file:={args.plant_file}"]
    if args.wait_for_subscribers:
        ros_args += ["-p", f"wait_for_subscribers:={args.wait_for_subscribers}"]
    extra = args.extra[1:] if args.extra[:1] == ["--ros-args"] else args.extra
    return plant_node.main(["furuta_plant", *ros_args, *extra])


def _check(args: argparse.Namespace) -> int:
    from ros_ws.check import run_check

    return run_check(timeout_s=args.timeout)


def _bench(args: argparse.Namespace) -> int:
    from benchmarks import bench_controllers

    return bench_controllers.main(args.extra)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="furuta",
        description="Furuta pendulum: tube-based NMPC reference implementation on ROS 2 Jazzy.")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    plant = sub.add_parser("plant", help="run the PyBullet plant node alone")
    plant.add_argument("--duration", type=float, default=0.0,
                       help="simulated seconds to run, 0 = until interrupted (default 0)")
    plant.add_argument("--initial-state", type=float, nargs=4, default=None,
                       metavar=("THETA0", "THETA1", "DTHETA0", "DTHETA1"),
                       help="initial state in rad and rad/s (default: hanging at rest)")
    plant.add_argument("--seed", type=int, default=0, help="noise seed (default 0)")
    plant.add_argument("--realtime", action="store_true",
                       help="step on the wall clock instead of lockstep")
    plant.add_argument("--plant-file", default="", help="plant parameter file (plant.yaml)")
    plant.add_argument("--wait-for-subscribers", type=int, default=0,
                       help="start once this many joint-state subscribers are matched")
    plant.set_defaults(func=_plant)

    check = sub.add_parser("check", help="print versions and check that a graph can start")
    check.add_argument("--timeout", type=float, default=10.0,
                       help="seconds to wait for a message across the graph (default 10)")
    check.set_defaults(func=_check)

    bench = sub.add_parser("bench", help="controller step-time benchmark (exits 1 on a miss); "
                                         "further options go to the script, e.g. --horizons 20")
    bench.set_defaults(func=_bench, takes_extra=True)
    plant.set_defaults(takes_extra=True)
    return parser


def main(argv: list[str] | None = None) -> int:
    configure_environment()
    parser = build_parser()
    args, extra = parser.parse_known_args(argv)
    if extra and not getattr(args, "takes_extra", False):
        parser.error(f"unrecognized arguments: {' '.join(extra)}")
    args.extra = extra
    return int(args.func(args) or 0)


if __name__ == "__main__":
    sys.exit(main())
