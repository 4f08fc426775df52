"""The whole graph's speed against its targets: lockstep real-time factor, real-time latency,
missed periods, and the T-NMPC's step inside the graph against the same step on the bench.

Runs stabilize_tnmpc (a push at 5 s) through the launcher, every node its own process: in
lockstep (10 s), in real time as `furuta run` runs it (the loop's nodes at SCHED_FIFO where
permitted; --periods control periods, 10,000 by default), and in real time at normal priority
(10 s). Latency is measured by the plant itself: from publishing a period's sensor samples to
the arrival of the command stamped for them (wall clock). The T-NMPC's whole step (feedback and
preparation) is timed in the graph by its node and, in this process, on the bench
(bench_controllers, hot).
Targets: lockstep real-time factor ≥ 8; at SCHED_FIFO latency p50 ≤ 1.2 ms, p99 ≤ 2 ms and no
missed period; at normal priority p99 ≤ 4 ms; the in-graph T-NMPC step within 1.5× of the
bench's, at p50 and at p99.
It also prints the applied delay, the per-hop timeline of a period (ros_ws.report.timeline) and
the loop's floor on this machine (ros_ws.bench.loop_floor): a missed target the floor already
excludes says so. --json FILE writes the numbers for machines.
Exits 1 when a target is missed.
"""
from __future__ import annotations

import json
import sys
import tempfile
from dataclasses import replace
from pathlib import Path

from interfaces.config import ConfigError
from interfaces.plant_params import rig_file_or_exit
from ros_ws.bench.loop_floor import floor_table, loop_floor
from ros_ws.bench.verdict import verdict
from ros_ws.graph import REALTIME_PRIORITY, run
from ros_ws.graph.scenario import load_scenario
from ros_ws.report import write_report
from ros_ws.report.timeline import timeline_table


def _loop_scheduling(run_dir: Path) -> str:
    """The loop nodes' scheduling at the start as one phrase: 'SCHED_FIFO 19-20' (a
    controller not in charge runs one below), 'SCHED_OTHER nice 0', or each node's."""
    nodes = json.loads((run_dir / "scheduling.json").read_text())["start"]
    kinds = {how.split(" (")[0] for name, how in nodes.items() if name != "recorder"}
    if all(k.startswith("SCHED_FIFO ") for k in kinds):
        levels = sorted(int(k.split()[1]) for k in kinds)
        return f"SCHED_FIFO {levels[0]}" + (f"-{levels[-1]}" if len(levels) > 1 else "")
    return kinds.pop() if len(kinds) == 1 else "; ".join(
        f"{name}: {how}" for name, how in nodes.items() if name != "recorder")


def _unscheduled(m: dict) -> str:
    return "" if m["scheduling"].startswith("SCHED_FIFO") else \
        f" (the loop's nodes did not get SCHED_FIFO: {m['scheduling']})"


def summary(rows: list[tuple[str, dict]]) -> dict:
    """The machine-readable record of one benchmark run (``--json``)."""
    lock, real, normal = (m for _, m in rows)

    def get(m: dict, key: str):
        value = m.get(key)
        return float(value) if value is not None else None

    return {"lockstep_rtf": get(lock, "real_time_factor"),
            "realtime_latency_ms_p50": get(real, "sensor_to_command_latency_ms_p50"),
            "realtime_latency_ms_p99": get(real, "sensor_to_command_latency_ms_p99"),
            "realtime_missed_periods": int(real["missed_periods"]),
            "periods": int(real["periods"]),
            "normal_priority_latency_ms_p99": get(normal, "sensor_to_command_latency_ms_p99"),
            "tnmpc_step_us_p50": get(real, "solve_time_us_p50"),
            "tnmpc_step_us_p99": get(real, "solve_time_us_p99"),
            "tnmpc_step_cpu_us_p50": get(real, "solve_cpu_us_p50"),
            "tnmpc_step_cpu_us_p99": get(real, "solve_cpu_us_p99"),
            "tnmpc_step_us_p50_lockstep": get(lock, "solve_time_us_p50"),
            "tnmpc_step_us_p99_lockstep": get(lock, "solve_time_us_p99"),
            "tnmpc_step_cpu_us_p50_lockstep": get(lock, "solve_cpu_us_p50"),
            "tnmpc_step_cpu_us_p99_lockstep": get(lock, "solve_cpu_us_p99"),
            "applied_delay_ms_p50": get(real, "applied_delay_ms_p50"),
            "applied_delay_ms_p99": get(real, "applied_delay_ms_p99"),
            "realtime_scheduling": real["scheduling"]}


LOCKSTEP_RTF_MIN = 8.0
FIFO_LATENCY_MS_P50_MAX = 1.2
FIFO_LATENCY_MS_P99_MAX = 2.0
NORMAL_LATENCY_MS_P99_MAX = 4.0
TNMPC_IN_GRAPH_RATIO_MAX = 1.5
REALTIME_PERIODS = 10_000
SHORT_RUN_S = 10.0


def bench_tnmpc_step_us(plant_file: Path) -> dict:
    """The T-NMPC's whole step on the bench, hot (bench_controllers' closed loop), µs."""
    from control_nodes.tnmpc import load_tnmpc_config
    from interfaces.plant_params import load_plant_params
    from ros_ws.bench.bench_controllers import bench_tnmpc

    plant = load_plant_params(plant_file)
    return bench_tnmpc(plant, load_tnmpc_config(plant).nmpc.horizon, False)["whole"]


def missed_targets(record: dict) -> list[str]:
    """Each missed target as a line; where the loop's floor already excludes it, it says so."""
    failures, floor = [], record.get("floor") or {}

    def below_floor(text: str, excluded: bool, bound: str) -> str:
        return text + (f" (excluded by the loop's floor here: {bound})" if excluded else "")

    rtf = record["lockstep_rtf"]
    if rtf < LOCKSTEP_RTF_MIN:
        cap = floor.get("real_time_factor", float("inf"))
        failures.append(below_floor(f"lockstep real-time factor {rtf:.2f} < {LOCKSTEP_RTF_MIN:g}",
                                    cap < LOCKSTEP_RTF_MIN, f"at most {cap:.1f}"))
    for key, limit, floor_key in (("realtime_latency_ms_p50", FIFO_LATENCY_MS_P50_MAX,
                                   "latency_ms_p50"),
                                  ("realtime_latency_ms_p99", FIFO_LATENCY_MS_P99_MAX,
                                   "latency_ms_p99")):
        if record[key] > limit:
            low = floor.get(floor_key, 0.0)
            failures.append(below_floor(f"real-time (SCHED_FIFO) {key.split('_')[-1]} latency "
                                        f"{record[key]:.2f} ms > {limit:g} ms", low > limit,
                                        f"at least {low:.2f} ms"))
    if record["realtime_missed_periods"] > 0:
        failures.append(f"{record['realtime_missed_periods']} of {record['periods']} periods "
                        "missed in real time (target: none)")
    normal = record["normal_priority_latency_ms_p99"]
    if normal > NORMAL_LATENCY_MS_P99_MAX:
        failures.append(f"normal-priority latency p99 {normal:.2f} ms > "
                        f"{NORMAL_LATENCY_MS_P99_MAX:g} ms")
    for q in ("p50", "p99"):
        graph, bench = record[f"tnmpc_step_us_{q}"], record[f"tnmpc_bench_step_us_{q}"]
        if graph > TNMPC_IN_GRAPH_RATIO_MAX * bench:
            failures.append(f"T-NMPC step in the graph {q} {graph:.0f} µs > "
                            f"{TNMPC_IN_GRAPH_RATIO_MAX:g} × the bench's {bench:.0f} µs "
                            f"({graph / bench:.1f}×)")
    return failures


def add_arguments(parser) -> None:
    parser.add_argument("--json", metavar="FILE", default=None,
                        help="also write the numbers as JSON to FILE")
    parser.add_argument("--periods", type=int, default=REALTIME_PERIODS,
                        help=f"control periods of the SCHED_FIFO run (default {REALTIME_PERIODS})")


def bench(args) -> int:
    """args: json, periods, plant."""
    if args.periods < 600:
        raise ConfigError("--periods must be at least 600 (the push comes at 5 s)")
    plant_file = rig_file_or_exit(args.plant)
    short = load_scenario("stabilize_tnmpc", plant_file=plant_file)
    short = replace(short, duration_s=SHORT_RUN_S)
    long = replace(short, duration_s=round(args.periods * 0.01, 6))
    rows, timelines = [], []
    runs = (("lockstep", short, False, 0), ("real time", long, True, REALTIME_PRIORITY),
            ("real time, normal priority", short, True, 0))
    with tempfile.TemporaryDirectory() as tmp:
        for i, (mode, scenario, realtime, priority) in enumerate(runs):
            result = run(scenario, Path(tmp) / str(i), realtime=realtime, progress=False,
                         realtime_priority=priority)
            m = write_report(result.out_dir)
            cpu = json.loads((result.out_dir / "cpu.json").read_text())
            m["cpu_share"] = {n: v / cpu["wall_s"] for n, v in cpu["cpu_s"].items()}
            m["scheduling"] = _loop_scheduling(result.out_dir)
            rows.append((mode, m))
            if i < 2:       # where the period's time goes, lockstep and real time
                timelines.append((mode, timeline_table(result.out_dir / "bag",
                                                       scenario.stabilizer)))
    lock, real = rows[0][1], rows[1][1]
    print("| mode | loop nodes' scheduling | real-time factor | latency p50 ms | latency p99 ms "
          "| missed periods |")
    print("|---|---|---|---|---|---|")
    for mode, m in rows:
        print(f"| {mode} | {m['scheduling']} | {m['real_time_factor']:.2f} | "
              f"{m['sensor_to_command_latency_ms_p50']:.2f} | "
              f"{m['sensor_to_command_latency_ms_p99']:.2f} | {m['missed_periods']} of "
              f"{m['periods']} |")
    shares = ", ".join(f"{n} {100 * v:.0f} %" for n, v in sorted(lock["cpu_share"].items()))
    print(f"CPU per node, lockstep (of one core, includes start-up): {shares}")
    record = summary(rows)
    bench = bench_tnmpc_step_us(plant_file)
    record["tnmpc_bench_step_us_p50"], record["tnmpc_bench_step_us_p99"] = \
        bench["median"], bench["p99"]
    if real.get("applied_delay_ms_p50") is not None:
        print(f"Real time: applied delay (samples' stamp to the physics step the command acted "
              f"from) p50 {real['applied_delay_ms_p50']:.2f} ms, p99 "
              f"{real['applied_delay_ms_p99']:.2f} ms, max {real['applied_delay_ms_max']:.2f} "
              f"ms.")
    print("T-NMPC whole step (feedback and preparation), µs p50 / p99, wall (its thread's CPU "
          f"time): real time {real['solve_time_us_p50']:.0f} / {real['solve_time_us_p99']:.0f} "
          f"({real['solve_cpu_us_p50']:.0f} / {real['solve_cpu_us_p99']:.0f}), lockstep "
          f"{lock['solve_time_us_p50']:.0f} / {lock['solve_time_us_p99']:.0f} "
          f"({lock['solve_cpu_us_p50']:.0f} / {lock['solve_cpu_us_p99']:.0f}); on the bench "
          f"{bench['median']:.0f} / {bench['p99']:.0f}")
    for mode, table in timelines:
        print(f"\nWhere the period goes, {mode}:\n\n{table}")
    record["floor"] = loop_floor(str(plant_file))
    print(f"\nThe loop's floor on this machine (ros_ws.bench.loop_floor):\n\n"
          f"{floor_table(record['floor'])}")
    failures = [f + _unscheduled(real) if "SCHED_FIFO" in f else f
                for f in missed_targets(record)]
    if args.json:
        Path(args.json).write_text(json.dumps({**record, "failures": failures}, indent=2)
                                   + "\n")
    return verdict(failures)


def main(argv: list[str] | None = None) -> int:
    import argparse

    parser = argparse.ArgumentParser(prog="furuta bench graph", description=__doc__.splitlines()[0])
    add_arguments(parser)
    parser.add_argument("--plant", default="paper", metavar="NAME_OR_PATH")
    return bench(parser.parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
