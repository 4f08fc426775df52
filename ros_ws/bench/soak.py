"""Soak: the whole graph for a long simulated time (default 30 minutes), lockstep or real time.

Balancing with the T-NMPC, a push of ±0.4 N on the tip every 30 s. Checks, and exits 1 when
one is missed:
* resident memory of every node: growth from a quarter of the run to its end at most
  GROWTH_BOUND_MB (start-up allocations are over by then);
* lockstep: no missed step: every period commanded (missed_periods = 0), no lockstep timeout;
* real time (--realtime, as `furuta run --realtime` runs it): fewer than 1 % of the periods
  missed and the sensor-to-command latency's p99 over the whole run at most 5 ms;
* no loss in the recorder (the launcher fails the run otherwise), the pendulum still up;
and reports the bag's size per simulated minute.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import tempfile
from pathlib import Path

from interfaces.config import ConfigError
from interfaces.ros import contract as c
from interfaces.units import wrap_angle
from ros_ws.bench.verdict import verdict
from ros_ws.graph import run
from ros_ws.graph.scenario import TipPushSpec, load_scenario

GROWTH_BOUND_MB = 20.0


def _last_diagnostics(bag_dir: Path, node: str) -> dict:
    """The values of the last status ``node`` put on /diagnostics in the bag."""
    from rclpy.serialization import deserialize_message

    from ros_ws.bag.reader import BagReader

    last = {}
    for m in BagReader(bag_dir).messages([c.absolute_name(c.DIAGNOSTICS)]):
        status = deserialize_message(m.data, c.DIAGNOSTICS.type).status[0]
        if status.name == node:
            last = {kv.key: kv.value for kv in status.values}
    return last


def _bag_bytes(bag_dir: Path) -> int:
    return sum(p.stat().st_size for p in bag_dir.iterdir() if p.is_file())


LATENCY_P99_BOUND_MS = 5.0
MISSED_FRACTION_BOUND = 0.01


def soak(minutes: float, out: Path, realtime: bool = False) -> tuple[list[str], list[str]]:
    """(report lines, failures)."""
    duration = minutes * 60.0
    pushes = [TipPushSpec(t, 0.4 if i % 2 == 0 else -0.4, 0.1)
              for i, t in enumerate(range(30, int(duration), 30))]
    scenario = dataclasses.replace(load_scenario("stabilize_tnmpc"), name="soak",
                                   description=f"soak: {minutes:g} simulated minutes",
                                   duration_s=duration, pushes=pushes)
    result = run(scenario, out, progress=sys.stderr.isatty(), realtime=realtime)
    memory = json.loads((result.out_dir / "memory.json").read_text())
    plant = _last_diagnostics(result.bag_dir, "plant")
    lines, failures = [], []
    lines.append(f"simulated {float(plant.get('sim_time_s', 0)):.0f} s in {result.wall_s:.0f} s "
                 f"wall (real-time factor {float(plant.get('sim_time_s', 0)) / result.wall_s:.2f})")
    start = next(s for s in memory if s["sim_s"] >= duration / 4)
    end = memory[-1]
    lines.append("| node | RSS at 1/4 MB | RSS at end MB | growth MB |")
    lines.append("|---|---|---|---|")
    for name in sorted(end["mb"]):
        if name not in start["mb"]:
            continue
        growth = end["mb"][name] - start["mb"][name]
        lines.append(f"| {name} | {start['mb'][name]:.1f} | {end['mb'][name]:.1f} | "
                     f"{growth:+.1f} |")
        if growth > GROWTH_BOUND_MB:
            failures.append(f"{name} grew {growth:.1f} MB (bound {GROWTH_BOUND_MB} MB)")
    per_minute = _bag_bytes(result.bag_dir) / minutes / 1e6
    lines.append(f"bag: {per_minute:.2f} MB per simulated minute")
    missed, timeouts = int(plant.get("missed_periods", -1)), int(plant.get("lockstep_timeouts", -1))
    periods = int(plant.get("periods", 0))
    p50, p99 = float(plant.get("latency_ms_p50", "nan")), float(plant.get("latency_ms_p99", "nan"))
    lines.append(f"periods {periods}, missed {missed}, lockstep timeouts {timeouts}, "
                 f"latency p50 {p50:.2f} ms, p99 {p99:.2f} ms")
    if periods < round(duration * 100) - 1:
        failures.append(f"only {periods} periods of {round(duration * 100)}")
    if not realtime and (missed != 0 or timeouts != 0):
        failures.append(f"missed steps: {missed} missed, {timeouts} timeouts, {periods} periods")
    if realtime and not missed < MISSED_FRACTION_BOUND * periods:
        failures.append(f"{missed} of {periods} periods missed (bound 1 %)")
    if realtime and not p99 <= LATENCY_P99_BOUND_MS:
        failures.append(f"latency p99 {p99:.2f} ms > {LATENCY_P99_BOUND_MS} ms")
    safe = _safe_actions(result.bag_dir)
    lines.append(f"safe actions (a period of zero torque: an estimate or proposal too late) "
                 f"{safe}")
    theta1 = _final_theta1(result.bag_dir)
    lines.append(f"final |theta1| {abs(theta1):.3f} rad")
    if abs(theta1) > 0.1:
        failures.append(f"the pendulum is not up at the end (theta1 = {theta1:.2f} rad)")
    return lines, failures


def _safe_actions(bag_dir: Path) -> int:
    """How often the supervisor switched to its safe action (supervisor/events)."""
    from rclpy.serialization import deserialize_message

    from ros_ws.bag.reader import BagReader

    count = 0
    for m in BagReader(bag_dir).messages([c.absolute_name(c.SUPERVISOR_EVENTS)]):
        values = deserialize_message(m.data, c.SUPERVISOR_EVENTS.type).status[0].values
        count += any(kv.key == "mode" and kv.value == "safe" for kv in values)
    return count


def _final_theta1(bag_dir: Path) -> float:
    from rclpy.serialization import deserialize_message

    from ros_ws.bag.reader import BagReader

    last = None
    for m in BagReader(bag_dir).messages([c.absolute_name(c.TRUE_STATE)]):
        last = m
    theta1 = deserialize_message(last.data, c.TRUE_STATE.type).position[1]
    return wrap_angle(theta1)


SOAK_MINUTES = 30.0


def add_arguments(parser) -> None:
    parser.add_argument("--minutes", type=float, default=SOAK_MINUTES,
                        help=f"simulated minutes (default {SOAK_MINUTES:g})")
    parser.add_argument("--out", default=None, help="run folder (default: a temporary one)")
    parser.add_argument("--realtime", action="store_true",
                        help="wall-clock, as furuta run --realtime (the minutes are wall minutes)")


def bench(args) -> int:
    """args: minutes, out, realtime."""
    if args.minutes < 1.0:
        raise ConfigError("--minutes must be at least 1")
    with tempfile.TemporaryDirectory() as tmp:
        lines, failures = soak(args.minutes, Path(args.out) if args.out else Path(tmp) / "soak",
                               realtime=args.realtime)
    print("\n".join(lines))
    return verdict(failures)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_arguments(parser)
    return bench(parser.parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
