"""``furuta measurements``: run the benchmarks and write what they printed, with the date, the
machine and the command, into one Markdown file (docs/measurements.md by default).

Measured figures change from run to run and from machine to machine, so the README states none
of them: it links this file, which is regenerated, never edited by hand. Each benchmark runs in
its own process (``furuta bench NAME``), as a user would run it; its exit status (0: every
target met) is written beside its output.
"""
from __future__ import annotations

import os
import platform
import subprocess
import sys
import time
from datetime import UTC, datetime
from importlib import metadata
from pathlib import Path

BENCHMARKS = ("controllers", "codec", "bag", "graph")
PACKAGES = ("ros-jazzy-rclpy", "ros-jazzy-rmw-fastrtps-cpp", "pybullet", "casadi", "numpy",
            "cvxpy", "clarabel", "mcap", "rosbags")


def machine() -> list[str]:
    cpu = "unknown"
    try:
        cpu = next(line.split(":", 1)[1].strip() for line in
                   Path("/proc/cpuinfo").read_text().splitlines() if line.startswith("model name"))
    except (OSError, StopIteration):
        pass
    memory_gb = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") / 2**30
    versions = []
    for name in PACKAGES:
        try:
            versions.append(f"{name} {metadata.version(name)}")
        except metadata.PackageNotFoundError:
            continue
    return [f"* CPU: {cpu}, {os.cpu_count()} cores, {memory_gb:.0f} GiB",
            f"* kernel: {platform.release()}; Python {platform.python_version()}",
            f"* packages: {', '.join(versions)}"]


def run_benchmark(name: str, extra: list[str]) -> tuple[int, str, float]:
    furuta = str(Path(sys.executable).parent / "furuta")
    start = time.monotonic()
    done = subprocess.run([furuta, "bench", name, *extra], capture_output=True, text=True)
    return done.returncode, done.stdout.strip(), time.monotonic() - start


def write(path: Path, benchmarks: list[str], runs: int = 3) -> int:
    """Run each of ``benchmarks`` ``runs`` times (the spread, not the best run) and write the
    file; 1 if any run missed a target."""
    now = datetime.now(UTC)
    lines = ["# Measurements", "",
             f"Generated {now:%Y-%m-%d %H:%M} UTC by `furuta measurements` (do not edit: run it "
             "again). Every benchmark exits non-zero when it misses a target.", "",
             "## Machine", "", *machine(), ""]
    status = 0
    for name in benchmarks:
        lines += [f"## `furuta bench {name}`", ""]
        for run in range(1, runs + 1):
            print(f"furuta bench {name} ({run}/{runs}) ...", file=sys.stderr, flush=True)
            code, out, wall = run_benchmark(name, [])
            status = status or int(code != 0)
            verdict = "all targets met" if code == 0 else f"exit {code}: a target was missed"
            lines += [f"### run {run} of {runs}: {wall:.0f} s wall; {verdict}", "", out, ""]
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(lines) + "\n")
    print(f"wrote {path}")
    return status
