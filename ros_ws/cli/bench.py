"""``furuta bench {controllers, graph, floor, bag, soak, codec, all}``: benchmarks, each exiting 1
on a missed target."""
from __future__ import annotations

import argparse
import importlib
from pathlib import Path

from ros_ws.cli.common import action, add_plant, rig

# name -> (module of ros_ws.bench, what it measures, whether it takes --plant)
BENCHES = {
    "controllers": ("bench_controllers", "step times of every controller on the model", True),
    "graph": ("bench_graph", "the graph in lockstep and in real time: real-time factor, "
              "latency, missed periods, per-hop timeline, the loop's floor", True),
    "floor": ("loop_floor", "the least a control period can cost on this machine, in parts",
              True),
    "bag": ("bench_bag", "recorder throughput and replay timing", False),
    "soak": ("soak", "a long run: memory growth, missed periods, recorder loss", False),
    "codec": ("bench_codec", "the CDR codec against rosbags': same bytes, times", False),
}


def _bench(args: argparse.Namespace) -> int:
    module = importlib.import_module(f"ros_ws.bench.{BENCHES[args.action][0]}")
    if BENCHES[args.action][2]:
        rig(args)
    return module.bench(args)


def _all(args: argparse.Namespace) -> int:
    from interfaces.config import ConfigError
    from ros_ws.bench import measurements

    if args.runs < 1:
        raise ConfigError("--runs must be at least 1")
    return measurements.write(Path(args.results), args.only or list(measurements.BENCHMARKS),
                              args.runs, rig(args))


def register(parser: argparse.ArgumentParser) -> None:
    from ros_ws.bench import measurements

    verbs = parser.add_subparsers(dest="action", required=True, metavar="BENCH")
    for name, (module, what, takes_plant) in BENCHES.items():
        p = action(verbs, name, what)
        importlib.import_module(f"ros_ws.bench.{module}").add_arguments(p)
        if takes_plant:
            add_plant(p)
        p.set_defaults(func=_bench)
    p = action(verbs, "all", "run the benchmarks several times each and write their "
                         "output, with the date and machine, into the results file")
    p.add_argument("--only", nargs="+", choices=measurements.BENCHMARKS, default=None,
                   help=f"these only (default: {', '.join(measurements.BENCHMARKS)})")
    p.add_argument("--runs", type=int, default=measurements.RUNS,
                   help=f"runs of each (default {measurements.RUNS}: the spread is reported)")
    p.add_argument("--results", default=str(measurements.RESULTS_FILE), metavar="FILE",
                   help=f"the results file (default {measurements.RESULTS_FILE})")
    add_plant(p)
    p.set_defaults(func=_all)
