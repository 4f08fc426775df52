"""The whole graph's speed: lockstep real-time factor, and real-time latency and missed periods.

Runs stabilize_tnmpc (10 s, a push at 5 s) through the launcher, every node its own process,
in lockstep and in real time as `furuta run` runs them (real time: the loop's nodes at
SCHED_FIFO where permitted), then in real time at normal priority: the baseline, measured in
the same run.
Latency is measured by the plant itself: from publishing a period's sensor samples to the
arrival of the command stamped for them (wall clock).
Targets: lockstep real-time factor ≥ 3; real time: latency p99 ≤ 5 ms, < 1 % periods missed.
It also prints the applied delay, the T-NMPC's step inside the graph and, per hop of the loop,
where a period's wall time goes (ros_ws.report.timeline), and with --json FILE writes the
numbers for machines.
Exits 1 when a target is missed (the normal-priority row is a comparison, not a target).
"""
from __future__ import annotations

import json
import sys
import tempfile
from pathlib import Path

from interfaces.plant_params import rig_file_or_exit
from ros_ws.bench.verdict import verdict
from ros_ws.launcher import REALTIME_PRIORITY, run
from ros_ws.report import write_report
from ros_ws.report.timeline import timeline_table
from ros_ws.scenario import load_scenario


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
            "applied_delay_ms_p50": get(real, "applied_delay_ms_p50"),
            "applied_delay_ms_p99": get(real, "applied_delay_ms_p99"),
            "realtime_scheduling": real["scheduling"]}


def main(argv: list[str] | None = None) -> int:
    import argparse

    parser = argparse.ArgumentParser(prog="furuta bench graph", description=__doc__.splitlines()[0])
    parser.add_argument("--json", metavar="FILE", default=None,
                        help="also write the numbers as JSON to FILE")
    parser.add_argument("--plant", default="paper", metavar="NAME_OR_PATH",
                        help="the rig (default paper)")
    args = parser.parse_args(argv)
    scenario = load_scenario("stabilize_tnmpc", plant_file=rig_file_or_exit(args.plant))
    rows, failures, timelines = [], [], []
    runs = (("lockstep", False, 0), ("real time", True, REALTIME_PRIORITY),
            ("real time, normal priority (baseline)", True, 0))
    with tempfile.TemporaryDirectory() as tmp:
        for i, (mode, realtime, priority) in enumerate(runs):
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
    if real.get("applied_delay_ms_p50") is not None:
        print(f"Real time: applied delay (samples' stamp to the physics step the command acted "
              f"from) p50 {real['applied_delay_ms_p50']:.2f} ms, p99 "
              f"{real['applied_delay_ms_p99']:.2f} ms, max {real['applied_delay_ms_max']:.2f} "
              f"ms; T-NMPC step in the graph p50 {real['solve_time_us_p50']:.0f} µs, p99 "
              f"{real['solve_time_us_p99']:.0f} µs")
    for mode, table in timelines:
        print(f"\nWhere the period goes, {mode}:\n\n{table}")
    if lock["real_time_factor"] < 3.0:
        failures.append(f"lockstep real-time factor {lock['real_time_factor']:.2f} < 3")
    if real["sensor_to_command_latency_ms_p99"] > 5.0:
        failures.append(f"real-time latency p99 {real['sensor_to_command_latency_ms_p99']:.2f}"
                        f" > 5 ms{_unscheduled(real)}")
    if real["missed_periods"] > 0.01 * real["periods"]:
        failures.append(f"{real['missed_periods']} missed periods >= 1 %")
    if args.json:
        record = {**summary(rows), "failures": failures}
        Path(args.json).write_text(json.dumps(record, indent=2) + "\n")
    return verdict(failures)


if __name__ == "__main__":
    sys.exit(main())
