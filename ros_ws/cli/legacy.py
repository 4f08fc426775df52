"""The ``furuta`` command: one entry point with a subcommand per job."""
from __future__ import annotations

import argparse
import contextlib
import json
import os
import sys
from pathlib import Path

from interfaces.ros_env import configure_environment


def _plant(args: argparse.Namespace) -> int:
    from sim_node.ros import plant_node

    ros_args = ["--ros-args",
                "-p", f"duration_s:={args.duration}",
                "-p", f"seed:={args.seed}",
                "-p", f"lockstep:={'false' if args.realtime else 'true'}"]
    if args.initial_state is not None:
        state = ",".join(f"{v!r}" for v in args.initial_state)
        ros_args += ["-p", f"initial_state:=[{state}]"]
    if args.plant_file:
        ros_args += ["-p", f"plant_file:={args.plant_file}"]
    if args.wait_for_subscribers:
        ros_args += ["-p", f"wait_for_subscribers:={args.wait_for_subscribers}"]
    extra = args.extra[1:] if args.extra[:1] == ["--ros-args"] else args.extra
    return plant_node.main(["furuta_plant", *ros_args, *extra])


def _rig(args: argparse.Namespace) -> str:
    """``--plant NAME_OR_PATH``, checked: a shipped rig's name as it is (a run's params.yaml
    then names the rig, not a path on this machine), a rig file as its path."""
    from interfaces.plant_params import rig_file_or_exit

    rig_file_or_exit(args.plant)
    return args.plant


def _rig_name(plant_file: str | Path) -> str:
    from interfaces.plant_params import load_plant_params

    return load_plant_params(plant_file).name


def _plant_option(parser: argparse.ArgumentParser) -> None:
    from interfaces.paths import rig_names

    parser.add_argument("--plant", default="paper", metavar="NAME_OR_PATH",
                        help=f"the rig: a shipped one ({', '.join(rig_names())}) or a rig file "
                        "(default paper)")


def _check(args: argparse.Namespace) -> int:
    from ros_ws.graph.check import run_check

    return run_check(timeout_s=args.timeout)


def _bench(args: argparse.Namespace) -> int:
    from ros_ws.bench import (
        bench_bag,
        bench_codec,
        bench_controllers,
        bench_graph,
        loop_floor,
        soak,
    )

    which = {"controllers": bench_controllers, "graph": bench_graph, "bag": bench_bag,
             "soak": soak, "codec": bench_codec, "floor": loop_floor}
    extra = args.extra
    if args.plant != "paper":
        if args.which not in ("controllers", "graph", "floor"):
            print(f"furuta bench {args.which}: --plant applies to bench controllers, "
                  "bench graph and bench floor", file=sys.stderr)
            return 2
        extra = [*extra, "--plant", args.plant]
    return which[args.which].main(extra)


def _measurements(args: argparse.Namespace) -> int:
    from ros_ws.bench import measurements

    if args.runs < 1:
        print("furuta measurements: --runs must be at least 1", file=sys.stderr)
        return 2
    return measurements.write(Path(args.out), args.only or list(measurements.BENCHMARKS),
                              args.runs)


def _certify(args: argparse.Namespace) -> int:
    from interfaces.paths import TNMPC_FILE
    from interfaces.plant_params import rig_file_or_exit
    from ros_ws.studies.certify import certify

    return certify(Path(args.json) if args.json else None,
                   Path(args.plant_file) if args.plant_file else rig_file_or_exit(args.plant),
                   Path(args.tnmpc_file or TNMPC_FILE))


def _margins(args: argparse.Namespace) -> int:
    from interfaces.config import ConfigError
    from ros_ws.studies.margins import run_margins

    step, top = args.step, args.max_force
    if step is not None and not 0.0 < step <= 100.0 or top is not None and not (
            0.0 < top <= 100.0 and (step is None or step <= top)):
        raise ConfigError("margins: need 0 < --step <= --max-force <= 100 N")
    out = _study_dir(args, "margins")
    record = run_margins(out, args.max_force, args.step, plant_file=_rig(args))
    for name, m in record["stabilizers"].items():
        print(f"{name}: largest push survived {m['largest_push_survived_n']} N, within "
              f"constraints {m['largest_push_within_constraints_n']} N")
    print(f"{record['rule']}: {record['push_for_6_2_n']} N\nreport: {out / 'margins.json'}")
    return 0


def _lmpc_design(args: argparse.Namespace) -> int:
    import numpy as np

    from control_nodes.lmpc import (
        cascade_closed_loop,
        cascade_spectral_radius,
        lmpc_gains,
        load_lmpc_design,
    )
    from interfaces.plant_params import load_plant_params

    plant = load_plant_params(_rig(args))
    d = load_lmpc_design(plant)
    gains = lmpc_gains(plant, d)
    print(f"{d.structure} LMPC: Ts = {d.sample_time_s} s, N = {d.horizon}, Gamma = {d.gamma}, "
          f"K_p = {d.arm_gain_nm_per_rad}, K_d = {d.arm_damping_nms}")
    print(f"K2 = {np.round(gains.k2, 4).tolist()}")
    if d.structure != "cascade":
        print(f"|eig| = {np.round(np.sort(np.abs(gains.closed_loop_eigenvalues())), 4)}")
        return 0
    eig = np.linalg.eigvals(cascade_closed_loop(gains, d.arm_gain_nm_per_rad, d.arm_damping_nms))
    print(f"closed loop |eig| = {np.round(np.sort(np.abs(eig)), 4).tolist()}")
    inner = np.linalg.eigvals(cascade_closed_loop(gains, 0.0, 0.0))
    print(f"inner loop alone |eig| = {np.round(np.sort(np.abs(inner)), 4).tolist()}")
    sweep = [(kp, cascade_spectral_radius(gains, kp, 0.0)) for kp in
             np.concatenate([-np.logspace(-3, 1, 9), np.logspace(-3, 1, 9)])]
    best = min(sweep, key=lambda x: x[1])
    print(f"proportional arm loop only: smallest spectral radius {best[1]:.5f} (K_p = "
          f"{best[0]:.3g}): not stable")
    return 0


def _params(args: argparse.Namespace) -> int:
    from ros_ws.graph.nodes import NODES, parameter_table

    unknown = [n for n in args.names if n not in NODES]
    if unknown:
        print(f"furuta params: unknown node '{unknown[0]}' (nodes: {', '.join(NODES)})",
              file=sys.stderr)
        return 2
    print(parameter_table(args.names or None))
    return 0


def _record(args: argparse.Namespace) -> int:
    from ros_ws.bag import recorder

    ros_args = ["--ros-args", "-p", f"output:={args.output}",
                "-p", f"chunk_size_bytes:={args.chunk_size}",
                "-p", f"sim_time:={'true' if args.sim_time else 'false'}"]
    if args.topics:
        ros_args += ["-p", "topics:=[" + ",".join(f"'{t}'" for t in args.topics) + "]"]
    return recorder.main(["furuta_recorder", *ros_args])


def _replay(args: argparse.Namespace) -> int:
    from ros_ws.bag.player import replay

    with _foxglove(args, dict(os.environ)):
        return replay(args.bag, rate=args.rate, topics=args.topics, loop=args.loop,
                      clock=args.clock, wait_for_subscribers=args.wait_for_subscribers)


@contextlib.contextmanager
def _foxglove(args: argparse.Namespace, env: dict):
    """With --foxglove: `furuta foxglove` on the same domain for the duration of the block."""
    if args.foxglove is None:
        yield
        return
    import subprocess

    from interfaces.ros_env import configure_environment

    bridge = subprocess.Popen(
        [sys.executable, "-m", "ros_ws.cli", "foxglove", "--port", str(args.foxglove),
         "--host", args.foxglove_host, "--plant", str(_rig(args))],
        env=configure_environment(env),
        stdout=subprocess.PIPE, text=True)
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


def _foxglove_serve(args: argparse.Namespace) -> int:
    from ros_ws.bag.foxglove import main

    return main(args.host, args.port, str(_rig(args)))


def _rerun(args: argparse.Namespace) -> int:
    from ros_ws.bag.rerun import rerun, table

    through = [n.strip() for n in args.through.split(",")] if args.through else None
    result = rerun(args.bag, Path(args.out), through, Path(args.params) if args.params else None)
    print(table(result))
    print(f"wrote {args.out}/bag, rerun.md, rerun.json, rerun.png")
    return 0 if result["unanswered_periods"] == 0 else 1


def _foxglove_options(parser) -> None:
    parser.add_argument("--foxglove", nargs="?", type=int, const=8765, default=None,
                        metavar="PORT", help="serve every topic live to Foxglove on PORT "
                        "(default 8765) while it runs")
    parser.add_argument("--foxglove-host", default="127.0.0.1",
                        help="address the Foxglove server binds (default 127.0.0.1)")


def _bag(args: argparse.Namespace) -> int:
    from ros_ws.bag.info import bag_info
    from ros_ws.bag.reader import repair

    if args.action == "info":
        print(bag_info(args.bag))
        return 0
    target, contents = repair(args.bag, args.output)
    total = sum(t.count for t in contents.topics.values())
    note = f" ({contents.problem})" if contents.problem else ""
    print(f"repaired {args.bag} -> {target}: {total} messages{note}")
    return 0


def _node(args: argparse.Namespace) -> int:
    from ros_ws.graph.nodes import start_node

    return start_node(args.name, [f"furuta_{args.name}", *args.extra])


def _rt_priority(text: str) -> int:
    from interfaces.scheduling import MAX_PRIORITY

    try:
        value = int(text)
    except ValueError:
        value = -1
    if not 0 <= value <= MAX_PRIORITY:
        raise argparse.ArgumentTypeError(f"{text!r} is not a priority in [0, {MAX_PRIORITY}]")
    return value


def _run(args: argparse.Namespace) -> int:
    from ros_ws.graph import REALTIME_PRIORITY, LaunchError, run
    from ros_ws.graph.scenario import load_scenario

    if args.rt_priority is not None and not args.realtime:
        print("furuta run: --rt-priority applies to --realtime runs (a lockstep run is a "
              "simulation and runs at normal priority)", file=sys.stderr)
        return 2
    from interfaces.config import ConfigError
    from interfaces.ros_env import check_domain_id, private_domain_id

    scenario = load_scenario(args.scenario, seed=args.seed, plant_file=_rig(args))
    network = _network(args)
    env = dict(os.environ)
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
    env["ROS_DOMAIN_ID"] = str(domain)
    print(f"{scenario.name}: {scenario.description} (rig: {_rig_name(scenario.plant_file)})",
          flush=True)
    print(f"graph on ROS domain {domain}; to attach: ROS_DOMAIN_ID={domain} "
          f"ROS_AUTOMATIC_DISCOVERY_RANGE={network.discovery_range} <command>", flush=True)
    try:
        priority = REALTIME_PRIORITY if args.rt_priority is None else args.rt_priority
        with _foxglove(args, env):
            result = run(scenario, args.out, realtime=args.realtime, network=network,
                         realtime_priority=priority, env=env)
    except LaunchError as exc:
        print(f"furuta run: {exc}", file=sys.stderr)
        return 1
    print(f"run finished in {result.wall_s:.1f} s wall; bag: {result.bag_dir}")
    if not args.no_report:
        from ros_ws.report import write_report

        metrics = write_report(result.out_dir)
        for key, value in metrics.items():
            print(f"  {key:<36} {value}")
    return 0


def _study_dir(args: argparse.Namespace, name: str) -> Path:
    from interfaces.paths import new_run_dir

    return Path(args.out) if args.out else new_run_dir(name)


def _delays(args: argparse.Namespace) -> int:
    from ros_ws.studies.runs import delay_study

    out = _study_dir(args, "delays")
    text, _ = delay_study(out, parallel=max(1, args.parallel))
    print(text)
    print(f"\nreport: {out / 'delays.md'}")
    return 0


def _timeline(args: argparse.Namespace) -> int:
    import yaml

    from interfaces.config import ConfigError
    from ros_ws.report.timeline import timeline_table

    run_dir = Path(args.run_dir)
    scenario = run_dir / "scenario.yaml"
    if not scenario.is_file():
        raise ConfigError(f"{run_dir}: no scenario.yaml: not a run folder")
    print(timeline_table(run_dir / "bag", yaml.safe_load(scenario.read_text())["stabilizer"]))
    return 0


def _swing_up_limit(args: argparse.Namespace) -> int:
    from dataclasses import replace

    from control_nodes.min_time import CatchSet, swing_up_limits
    from control_nodes.supervisor import SupervisorSettings
    from control_nodes.tnmpc import CertifiedRegion, load_tnmpc_config
    from interfaces.config import ConfigError
    from interfaces.plant_params import load_plant_params
    from ros_ws.studies.swing_up import pump_closest_to_upright_rad, swing_up_bounds

    p = load_plant_params(_rig(args))
    if args.pendulum_damping is not None:
        if args.pendulum_damping < 0:
            raise ConfigError("--pendulum-damping must be >= 0")
        p = replace(p, pendulum=replace(p.pendulum, viscous_friction_nms=args.pendulum_damping))
    if args.voltage is not None:
        if p.motor is None or args.voltage <= 0:
            raise ConfigError("--voltage > 0 needs a dc_motor rig")
        p = p.with_motor(replace(p.motor, voltage_limit_v=args.voltage))
    region = CertifiedRegion.of(load_tnmpc_config(p))
    settings = region.resolve(SupervisorSettings())
    catch = CatchSet(settings.catch_angle_rad, settings.catch_rate_rad_s)
    swing_nm, rate = swing_up_limits(p)
    print(f"rig {p.name}: command limit {p.torque_limit_nm:.4g} N*m, pendulum damping "
          f"{p.pendulum.viscous_friction_nms:g} N*m*s/rad; catch set |theta1| <= "
          f"{catch.angle_rad:.3f} rad, |dtheta1| <= {catch.rate_rad_s:g} rad/s")
    found = True
    for label, torque in (("the swing-up laws' limit", swing_nm),
                          ("the full command limit", p.torque_limit_nm)):
        b = swing_up_bounds(p, catch, torque_limit_nm=torque, arm_rate_limit_rad_s=rate)
        times = ", ".join("none found" if b[k]["time_s"] is None else f"{b[k]['time_s']:.3f} s"
                          for k in ("upright", "catch"))
        pump = pump_closest_to_upright_rad(p, torque_limit_nm=torque)
        print(f"|tau0| <= {torque:.4g} N*m ({label}): minimum time to upright, to the catch "
              f"set: {times}; the bang-bang energy pump comes within {pump:.2f} rad of "
              f"upright{'' if pump <= catch.angle_rad else ' (short of the catch set)'}")
        found = found and b["catch"]["time_s"] is not None
    return 0 if found else 1


def _swing_up_starts(args: argparse.Namespace) -> int:
    from interfaces.config import ConfigError
    from ros_ws.studies.runs import swing_up_starts

    if args.runs < 1 or not 1 <= args.parallel <= 50:
        raise ConfigError("swing-up-starts: --runs >= 1, --parallel in [1, 50]")
    out = _study_dir(args, "swing-up-starts")
    text, summary = swing_up_starts(out, args.runs, args.parallel, args.seed)
    print(text)
    print(f"\nreport: {out / 'swing_up_starts.md'}")
    ok = summary["caught"] == args.runs and summary["median_s"] is not None \
        and summary["median_s"] <= 1.0
    return 0 if ok else 1


def _montecarlo(args: argparse.Namespace) -> int:
    from interfaces.config import ConfigError
    from ros_ws.studies.runs import monte_carlo

    if args.model:
        from ros_ws.studies import tube_montecarlo

        if args.runs < 1:
            raise ConfigError("montecarlo --model: --runs >= 1")
        out = _study_dir(args, "tube-montecarlo")
        workers = max(1, min(args.parallel, os.cpu_count() or 1))
        results = tube_montecarlo.model_monte_carlo(args.runs, args.seed, args.scheduler,
                                                     workers=workers)
        print(tube_montecarlo.write(out, results, args.runs, args.seed))
        print(f"\nreport: {out / 'tube_montecarlo.md'}")
        inside = results["1.0"]
        return 1 if inside["violations"] else 0
    if args.samples < 1 or not 1 <= args.parallel <= 50 or args.duration < 6.0:
        raise ConfigError("montecarlo: --samples >= 1, --parallel in [1, 50], --duration >= 6 s")
    out = _study_dir(args, "montecarlo")
    text, _ = monte_carlo(out, args.samples, args.parallel, args.seed,
                          duration_s=args.duration)
    print(text)
    print(f"\nreport: {out / 'montecarlo.md'}")
    return 0


def _network(args: argparse.Namespace):
    import shlex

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


def _report(args: argparse.Namespace) -> int:
    from ros_ws.report import write_report

    metrics = write_report(args.run_dir)
    print(json.dumps(metrics, indent=2))
    return 0


def _campaign(args: argparse.Namespace) -> int:
    from ros_ws.graph import LaunchError
    from ros_ws.studies.campaign import run_campaign

    try:
        report = run_campaign(args.out, plant_file=_rig(args))
    except LaunchError as exc:
        print(f"furuta campaign: {exc}", file=sys.stderr)
        return 1
    print(report.read_text())
    print(f"report: {report}")
    return 0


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

    record = sub.add_parser("record", help="record the graph's topics to a rosbag2/MCAP bag")
    record.add_argument("--output", required=True, help="bag directory to create")
    record.add_argument("--topics", nargs="+", default=None, help="topics (default: all)")
    record.add_argument("--chunk-size", type=int, default=128 * 1024,
                        help="MCAP chunk size in bytes: at most this much is lost on a crash")
    record.add_argument("--sim-time", action="store_true", help="stamp with /clock time")
    record.set_defaults(func=_record)

    replay = sub.add_parser("replay", help="publish a bag's messages with their timing")
    replay.add_argument("bag")
    replay.add_argument("--rate", type=float, default=1.0, help="time scale (default 1)")
    replay.add_argument("--topics", nargs="+", default=None, help="only these topics")
    replay.add_argument("--loop", action="store_true", help="start over at the end")
    replay.add_argument("--clock", action="store_true",
                        help="publish /clock from the bag (for use_sim_time nodes)")
    replay.add_argument("--wait-for-subscribers", type=int, default=0,
                        help="wait (10 s at most) until every topic has this many subscribers")
    _foxglove_options(replay)
    replay.set_defaults(func=_replay)

    fox = sub.add_parser("foxglove", help="serve the graph's topics to Foxglove (WebSocket)")
    fox.add_argument("--port", type=int, default=8765, help="TCP port (default 8765; 0: any)")
    fox.add_argument("--host", default="127.0.0.1",
                     help="address to bind (default 127.0.0.1: this machine only)")
    _plant_option(fox)
    fox.set_defaults(func=_foxglove_serve)

    again = sub.add_parser("rerun", help="a bag's sensors through fresh estimator, controller "
                           "and supervisor nodes (lockstep by its clock), compared with it")
    again.add_argument("bag")
    again.add_argument("--through", default=None,
                       help="nodes, comma-separated (default: estimator, the recorded "
                            "controllers, supervisor)")
    again.add_argument("--params", default=None,
                       help="a parameter file over the run's params.yaml")
    again.add_argument("--out", required=True, help="directory for the new bag and comparison")
    again.set_defaults(func=_rerun)

    bag = sub.add_parser("bag", help="inspect or repair a bag")
    bag.add_argument("action", choices=("info", "repair"))
    bag.add_argument("bag")
    bag.add_argument("--output", default=None, help="repair: where to write (default BAG-repaired)")
    bag.set_defaults(func=_bag)

    from ros_ws.graph.nodes import NODES

    run = sub.add_parser("run", help="run a scenario: every node its own process, recorded")
    run.add_argument("scenario", help="a name from ros_ws/scenarios/ or a path to a YAML file")
    run.add_argument("--out", default=None, help="run folder (default bags/<scenario>-<UTC>)")
    run.add_argument("--realtime", action="store_true", help="wall-clock instead of lockstep")
    run.add_argument("--rt-priority", type=_rt_priority, default=None, metavar="N",
                     help="with --realtime: SCHED_FIFO priority of the loop's nodes (all but "
                     "the recorder), 1-98, or 0 for normal priority (default 20; needs "
                     "CAP_SYS_NICE or 'ulimit -r', else the nodes say so and run at normal "
                     "priority)")
    run.add_argument("--seed", type=int, default=None, help="noise seed (default: scenario's)")
    run.add_argument("--domain", type=int, default=None, metavar="N",
                     help="ROS_DOMAIN_ID of the graph (default: the shell's, else a random "
                     "private one); printed with the line to attach another tool")
    run.add_argument("--no-report", action="store_true", help="skip metrics and figures")
    run.add_argument("--discovery-range", default="LOCALHOST",
                     choices=("LOCALHOST", "SUBNET", "SYSTEM_DEFAULT", "OFF"),
                     help="ROS_AUTOMATIC_DISCOVERY_RANGE of every node (default LOCALHOST)")
    run.add_argument("--peers", default="", help="ROS_STATIC_PEERS of every node: hosts, "
                     "comma-separated (default none: the graph stays on this host)")
    run.add_argument("--node-prefix", action="append", default=[], metavar="NODE=COMMAND",
                     help="start NODE under COMMAND, e.g. plant='ip netns exec rig'")
    _foxglove_options(run)
    _plant_option(run)
    run.set_defaults(func=_run)

    campaign = sub.add_parser("campaign", help="run every paper scenario and write report.md")
    campaign.add_argument("--out", default=None, help="folder (default bags/campaign-<UTC>)")
    _plant_option(campaign)
    campaign.set_defaults(func=_campaign)

    delays = sub.add_parser("delays", help="the 6.2 test with a command delay of 2 ± 1 ms and "
                            "10 ms, T-NMPC and LMPC")
    delays.add_argument("--out", default=None, help="folder (default bags/delays-<UTC>)")
    delays.add_argument("--parallel", type=int, default=2, help="graphs at once (default 2)")
    delays.set_defaults(func=_delays)

    mc = sub.add_parser("montecarlo", help="seeded random pushes, T-NMPC vs LMPC, many graphs "
                        "at once on separate domain ids")
    mc.add_argument("--out", default=None, help="folder (default bags/montecarlo-<UTC>)")
    mc.add_argument("--samples", type=int, default=10, help="pushes (each run by both; 10)")
    mc.add_argument("--parallel", type=int, default=10, help="graphs at once (default 10)")
    mc.add_argument("--seed", type=int, default=0, help="seed of the pushes (default 0)")
    mc.add_argument("--duration", type=float, default=10.0, help="simulated s per run (10)")
    mc.add_argument("--model", action="store_true",
                    help="the tube's Monte Carlo on the model instead (no graph): --runs runs "
                    "inside W, at 1.5, 2 and 4 W, on Dask; exit 1 on a violation inside W")
    mc.add_argument("--runs", type=int, default=1000, help="with --model: runs per level")
    mc.add_argument("--scheduler", default=None, metavar="ADDRESS",
                    help="with --model: a Dask scheduler (default: a local cluster of "
                    "--parallel workers)")
    mc.set_defaults(func=_montecarlo)

    limit = sub.add_parser("swing-up-limit", help="can this rig swing up from rest: the "
                           "minimum times to upright and to the catch set, and how close the "
                           "bang-bang energy pump gets, at the swing-up's and the full torque; "
                           "exit 1 if no swing-up into the catch set was found")
    _plant_option(limit)
    limit.add_argument("--pendulum-damping", type=float, default=None, metavar="NMS",
                       help="instead of the rig file's D_p (N*m*s/rad)")
    limit.add_argument("--voltage", type=float, default=None, metavar="V",
                       help="a dc_motor rig's voltage limit instead of the rig file's")
    limit.set_defaults(func=_swing_up_limit)

    starts = sub.add_parser("swing-up-starts", help="the NMPC swing-up from seeded random "
                            "starts near hanging, graph runs; exit 1 unless every run is "
                            "caught and the median is at most 1 s")
    starts.add_argument("--out", default=None, help="folder (default bags/swing-up-starts-<UTC>)")
    starts.add_argument("--runs", type=int, default=20, help="starts (default 20)")
    starts.add_argument("--parallel", type=int, default=2, help="graphs at once (default 2)")
    starts.add_argument("--seed", type=int, default=20261215, help="seed of the starts")
    starts.set_defaults(func=_swing_up_starts)

    timeline = sub.add_parser("timeline", help="where a period's wall time goes: each hop of "
                              "the loop, from a run's bag")
    timeline.add_argument("run_dir")
    timeline.set_defaults(func=_timeline)

    report = sub.add_parser("report", help="metrics.json and figure.png of a run, from its bag")
    report.add_argument("run_dir")
    report.set_defaults(func=_report)

    certify = sub.add_parser("certify", help="the T-NMPC's certificate (condition (15) for "
                             "every applied gain, the region, the catch zone), re-checked; "
                             "exit 1 if it does not hold")
    certify.add_argument("--json", default=None, metavar="FILE",
                         help="write what the certificate rests on (P, vertex models, gains)")
    certify.add_argument("--plant-file", default=None, help="a rig file (as --plant PATH)")
    _plant_option(certify)
    certify.add_argument("--tnmpc-file", default=None, help="default: the shipped tnmpc.yaml")
    certify.set_defaults(func=_certify)

    margins = sub.add_parser("margins", help="push margins of every stabiliser on the model: "
                             "margins.json and margins.png")
    margins.add_argument("--out", default=None, help="folder (default bags/margins-<UTC>)")
    margins.add_argument("--max-force", type=float, default=None,
                         help="N (default 30 steps)")
    margins.add_argument("--step", type=float, default=None,
                         help="N (default: the rig's m1 g / 10 to one digit: 0.1 N on the "
                         "paper's rig)")
    _plant_option(margins)
    margins.set_defaults(func=_margins)

    lmpc_design = sub.add_parser("lmpc-design", help="the cascade LMPC's closed-loop "
                                 "eigenvalues at its sample time, and why its arm loop has a "
                                 "derivative term")
    _plant_option(lmpc_design)
    lmpc_design.set_defaults(func=_lmpc_design)

    params = sub.add_parser("params", help="every node parameter: default, allowed values, "
                            "meaning (override them in ros_ws/config/graph.yaml or a scenario)")
    params.add_argument("names", nargs="*", metavar="NODE",
                        help=f"these nodes only (default: all of {', '.join(NODES)})")
    params.set_defaults(func=_params)

    node = sub.add_parser("node", help="start one node of the graph (the launcher uses this)")
    node.add_argument("name", choices=sorted(NODES))
    node.set_defaults(func=_node, takes_extra=True)

    bench = sub.add_parser("bench", help="benchmarks: controllers (default), graph, floor (the "
                                         "loop's lower bound), bag, soak; exit 1 on a missed "
                                         "target (e.g. bench soak --minutes 30)")
    bench.add_argument("which", nargs="?", default="controllers",
                       choices=("controllers", "graph", "floor", "bag", "soak", "codec"))
    _plant_option(bench)
    bench.set_defaults(func=_bench, takes_extra=True)

    measurements = sub.add_parser("measurements", help="run the benchmarks and write their "
                                  "output with the date and machine to docs/measurements.md")
    measurements.add_argument("--out", default="docs/measurements.md")
    measurements.add_argument("--only", nargs="+", choices=("controllers", "codec", "bag",
                                                            "graph"), default=None,
                              help="these benchmarks only, the file's other sections kept "
                                   "(default: all four)")
    measurements.add_argument("--runs", type=int, default=3,
                              help="runs of each benchmark (default 3: the spread is reported)")
    measurements.set_defaults(func=_measurements)
    plant.set_defaults(takes_extra=True)
    return parser


def main(argv: list[str] | None = None) -> int:
    configure_environment()
    parser = build_parser()
    args, extra = parser.parse_known_args(argv)
    if extra and not getattr(args, "takes_extra", False):
        parser.error(f"unrecognized arguments: {' '.join(extra)}")
    args.extra = extra
    from interfaces.config import ConfigError
    from ros_ws.bag.writer import BagError

    try:
        return int(args.func(args) or 0)
    except (BagError, ConfigError) as exc:
        print(f"furuta {args.command}: {exc}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
