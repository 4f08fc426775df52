"""``furuta run``, ``campaign``, ``node``, ``check``, ``params``: running the graph."""
from __future__ import annotations

import argparse
import os
import shlex
import sys

from ros_ws.cli.common import (
    add_design_plant,
    add_foxglove,
    add_out,
    add_plant,
    add_results,
    design_rig,
    foxglove_beside,
    rig,
)


def _rt_priority(text: str) -> int:
    from interfaces.scheduling import MAX_PRIORITY

    try:
        value = int(text)
    except ValueError:
        value = -1
    if not 0 <= value <= MAX_PRIORITY:
        raise argparse.ArgumentTypeError(f"{text!r} is not a priority in [0, {MAX_PRIORITY}]")
    return value


def _network(args: argparse.Namespace):
    from interfaces.config import ConfigError
    from ros_ws.graph import Network
    from ros_ws.graph.nodes import NODES

    prefixes = {}
    for item in args.node_prefix:
        name, sep, command = item.partition("=")
        if not sep or name not in NODES or not command.strip():
            raise ConfigError(f"--node-prefix {item!r}: give NODE=COMMAND with NODE one of "
                              f"{', '.join(NODES)}")
        prefixes[name] = shlex.split(command)
    peers = tuple(p.strip() for p in args.peers.split(",") if p.strip())
    return Network(args.discovery_range, peers, prefixes)


def _domain(args: argparse.Namespace, env: dict) -> int:
    """--domain, else the shell's ROS_DOMAIN_ID, else a random private one; checked."""
    from interfaces.config import ConfigError
    from interfaces.ros_env import check_domain_id, private_domain_id

    shell = env.get("ROS_DOMAIN_ID", "").strip()
    if args.domain is not None:
        domain = args.domain
    elif shell:
        if not shell.isdigit():
            raise ConfigError(f"ROS_DOMAIN_ID={shell!r} in the environment is not a domain id")
        domain = int(shell)
    else:
        domain = private_domain_id()
    try:
        check_domain_id(domain)
    except ValueError as exc:
        raise ConfigError(str(exc)) from None
    return domain


def run(args: argparse.Namespace) -> int:
    from interfaces.plant_params import load_plant_params
    from ros_ws.graph import REALTIME_PRIORITY, LaunchError
    from ros_ws.graph import run as launch
    from ros_ws.graph.scenario import load_scenario

    if args.rt_priority is not None and not args.realtime:
        print("furuta run: --rt-priority applies to --realtime runs (a lockstep run is a "
              "simulation and runs at normal priority)", file=sys.stderr)
        return 2
    scenario = load_scenario(args.scenario, seed=args.seed, plant_file=rig(args),
                             design_plant_file=design_rig(args))
    network = _network(args)
    env = dict(os.environ)
    domain = _domain(args, env)
    env["ROS_DOMAIN_ID"] = str(domain)
    designed = ("" if scenario.design_plant_file is None else
                f"; controllers designed for {load_plant_params(scenario.design_rig).name}")
    print(f"{scenario.name}: {scenario.description} (rig: "
          f"{load_plant_params(scenario.plant_file).name}{designed})", flush=True)
    print(f"graph on ROS domain {domain}; to attach: ROS_DOMAIN_ID={domain} "
          f"ROS_AUTOMATIC_DISCOVERY_RANGE={network.discovery_range} <command>", flush=True)
    try:
        priority = REALTIME_PRIORITY if args.rt_priority is None else args.rt_priority
        with foxglove_beside(args, env, scenario.plant_file):
            result = launch(scenario, args.out, realtime=args.realtime, network=network,
                            realtime_priority=priority, env=env,
                            observers=() if args.foxglove is None else ("foxglove",))
    except LaunchError as exc:
        print(f"furuta run: {exc}", file=sys.stderr)
        return 1
    print(f"run finished in {result.wall_s:.1f} s wall; bag: {result.bag_dir}")
    if not args.no_report:
        from ros_ws.report import write_report

        for key, value in write_report(result.out_dir).items():
            print(f"  {key:<36} {value}")
    return 0


def campaign(args: argparse.Namespace) -> int:
    from ros_ws.graph import LaunchError
    from ros_ws.studies.campaign import run_campaign

    try:
        report = run_campaign(args.out, plant_file=rig(args), results=args.results,
                              design_plant_file=design_rig(args))
    except LaunchError as exc:
        print(f"furuta campaign: {exc}", file=sys.stderr)
        return 1
    print(report.read_text())
    print(f"report: {report}")
    return 0


def node(args: argparse.Namespace) -> int:
    from ros_ws.graph.nodes import start_node

    return start_node(args.name, [f"furuta_{args.name}", *args.ros_args])


def check(args: argparse.Namespace) -> int:
    from ros_ws.graph.check import run_check

    return run_check(timeout_s=args.timeout)


def params(args: argparse.Namespace) -> int:
    from ros_ws.graph.nodes import NODES, parameter_table

    unknown = [n for n in args.names if n not in NODES]
    if unknown:
        print(f"furuta params: unknown node '{unknown[0]}' (nodes: {', '.join(NODES)})",
              file=sys.stderr)
        return 2
    print(parameter_table(args.names or None))
    return 0


def register_run(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("scenario", help="a name from ros_ws/scenarios/ or a path to a YAML file")
    add_out(parser, "bags/<scenario>-<UTC>")
    parser.add_argument("--realtime", action="store_true", help="wall-clock instead of lockstep")
    parser.add_argument("--rt-priority", type=_rt_priority, default=None, metavar="N",
                        help="with --realtime: SCHED_FIFO priority of the loop's nodes (all but "
                        "the recorder), 1-98, or 0 for normal priority (default 20; needs "
                        "CAP_SYS_NICE or 'ulimit -r', else the nodes say so and run at normal "
                        "priority)")
    parser.add_argument("--seed", type=int, default=None, help="noise seed (default: the "
                        "scenario's)")
    parser.add_argument("--domain", type=int, default=None, metavar="N",
                        help="ROS_DOMAIN_ID of the graph (default: the shell's, else a random "
                        "private one); printed with the line to attach another tool")
    parser.add_argument("--no-report", action="store_true", help="skip metrics and figures")
    parser.add_argument("--discovery-range", default="LOCALHOST",
                        choices=("LOCALHOST", "SUBNET", "SYSTEM_DEFAULT", "OFF"),
                        help="ROS_AUTOMATIC_DISCOVERY_RANGE of every node (default LOCALHOST)")
    parser.add_argument("--peers", default="", help="ROS_STATIC_PEERS of every node: hosts, "
                        "comma-separated (default none: the graph stays on this host)")
    parser.add_argument("--node-prefix", action="append", default=[], metavar="NODE=COMMAND",
                        help="start NODE under COMMAND, e.g. plant='ip netns exec rig'")
    add_foxglove(parser)
    add_plant(parser)
    add_design_plant(parser)
    parser.set_defaults(func=run)


def register_campaign(parser: argparse.ArgumentParser) -> None:
    add_out(parser, "bags/campaign-<UTC>")
    add_plant(parser)
    add_design_plant(parser)
    add_results(parser)
    parser.set_defaults(func=campaign)


def register_node(parser: argparse.ArgumentParser) -> None:
    from ros_ws.graph.nodes import NODES

    parser.add_argument("name", choices=sorted(NODES))
    parser.add_argument("ros_args", nargs=argparse.REMAINDER, metavar="--ros-args ...",
                        help="the node's ROS arguments, e.g. --ros-args --params-file FILE or "
                        "-p duration_s:=5.0 (`furuta params NODE` lists its parameters)")
    parser.set_defaults(func=node)


def register_check(parser: argparse.ArgumentParser) -> None:
    from ros_ws.graph.check import CHECK_TIMEOUT_S

    parser.add_argument("--timeout", type=float, default=CHECK_TIMEOUT_S,
                        help="seconds to wait for a message across the graph (default "
                        f"{CHECK_TIMEOUT_S:g})")
    parser.set_defaults(func=check)


def register_params(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("names", nargs="*", metavar="NODE",
                        help="these nodes only (default: all)")
    parser.set_defaults(func=params)
