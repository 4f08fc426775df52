"""Soak: the whole graph in lockstep for a long simulated time (default 30 minutes).

Balancing with the T-NMPC, a push of ±0.4 N on the tip every 30 s. Checks, and exits 1 when
one is missed:
* resident memory of every node: growth from a quarter of the run to its end at most
  GROWTH_BOUND_MB (start-up allocations are over by then);
* no missed step: every period commanded (missed_periods = 0), no lockstep timeout, no loss
  in the recorder (the launcher fails the run otherwise), the pendulum still up;
and reports the bag's size per simulated minute.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import tempfile
from pathlib import Path

from benchmarks.verdict import verdict
from interfaces import contract as c
from ros_ws.launcher import run
from ros_ws.scenario import TipPushSpec, load_scenario

GROWTH_BOUND_MB = 20.0


def _last_diagnostics(bag_dir: Path, topic: c.Topic) -> dict:
    from rclpy.serialization import deserialize_message

    from ros_ws.bag.reader import BagReader

    last = None
    for m in BagReader(bag_dir).messages([c.absolute_name(topic)]):
        last = m
    if last is None:
        return {}
    msg = deserialize_message(last.data, topic.type)
    return {kv.key: kv.value for kv in msg.status[0].values}


def _bag_bytes(bag_dir: Path) -> int:
    return sum(p.stat().st_size for p in bag_dir.iterdir() if p.is_file())


def soak(minutes: float, out: Path) -> tuple[list[str], list[str]]:
    """(report lines, failures)."""
    duration = minutes * 60.0
    pushes = [TipPushSpec(t, 0.4 if i % 2 == 0 else -0.4, 0.1)
              for i, t in enumerate(range(30, int(duration), 30))]
    scenario = dataclasses.replace(load_scenario("stabilize_tnmpc"), name="soak",
                                   description=f"soak: {minutes:g} simulated minutes",
                                   duration_s=duration, pushes=pushes)
    result = run(scenario, out, progress=sys.stderr.isatty())
    memory = json.loads((result.out_dir / "memory.json").read_text())
    plant = _last_diagnostics(result.bag_dir, c.PLANT_DIAGNOSTICS)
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
    lines.append(f"periods {periods}, missed {missed}, lockstep timeouts {timeouts}, "
                 f"latency p99 {plant.get('latency_ms_p99')} ms")
    if missed != 0 or timeouts != 0 or periods < round(duration * 100):
        failures.append(f"missed steps: {missed} missed, {timeouts} timeouts, {periods} periods")
    theta1 = _final_theta1(result.bag_dir)
    lines.append(f"final |theta1| {abs(theta1):.3f} rad")
    if abs(theta1) > 0.1:
        failures.append(f"the pendulum is not up at the end (theta1 = {theta1:.2f} rad)")
    return lines, failures


def _final_theta1(bag_dir: Path) -> float:
    import math

    from rclpy.serialization import deserialize_message

    from ros_ws.bag.reader import BagReader

    last = None
    for m in BagReader(bag_dir).messages([c.absolute_name(c.TRUE_STATE)]):
        last = m
    theta1 = deserialize_message(last.data, c.TRUE_STATE.type).position[1]
    return (theta1 + math.pi) % (2 * math.pi) - math.pi


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, default=30.0, help="simulated minutes (30)")
    parser.add_argument("--out", default=None, help="run folder (default: a temporary one)")
    args = parser.parse_args(argv)
    if args.minutes < 1.0:
        parser.error("--minutes must be at least 1")
    with tempfile.TemporaryDirectory() as tmp:
        lines, failures = soak(args.minutes, Path(args.out) if args.out else Path(tmp) / "soak")
    print("\n".join(lines))
    return verdict(failures)


if __name__ == "__main__":
    sys.exit(main())
