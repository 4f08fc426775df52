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


SECTION = "## `furuta bench "


def sections(text: str) -> dict[str, str]:
    """The benchmark sections of a measurements file, by benchmark name (each its text)."""
    out, name, lines = {}, None, []
    for line in text.splitlines():
        if line.startswith(SECTION):
            if name:
                out[name] = "\n".join(lines).rstrip()
            name, lines = line[len(SECTION):].split("`")[0], [line]
        elif name:
            lines.append(line)
    if name:
        out[name] = "\n".join(lines).rstrip()
    return out


def _dated(text: str, kept: dict[str, str]) -> dict[str, str]:
    """Sections of a file written before sections carried their own date and machine: the
    file's header gives both."""
    lines = text.splitlines()
    date = next((line.split(" by ")[0].removeprefix("Generated ") for line in lines
                 if line.startswith("Generated ")), None)
    if date is None or "## Machine" not in lines:
        return kept
    start = lines.index("## Machine") + 1
    end = next((i for i in range(start, len(lines)) if lines[i].startswith("## ")), len(lines))
    header = [line for line in lines[start:end] if line.strip()]
    for name, section in kept.items():
        title, rest = section.split("\n", 1)
        if not rest.lstrip().startswith("Run "):
            kept[name] = "\n".join([title, "", f"Run {date} on:", "", *header, rest])
    return kept


def write(path: Path, benchmarks: list[str], runs: int = 3) -> int:
    """Run each of ``benchmarks`` ``runs`` times (the spread, not the best run) and write the
    file; the sections of benchmarks not run are kept as they were (each section names its
    date and machine). 1 if any run missed a target."""
    now = datetime.now(UTC)
    old = path.read_text() if path.is_file() else ""
    kept = _dated(old, sections(old))
    status = 0
    for name in benchmarks:
        lines = [f"{SECTION}{name}`", "", f"Run {now:%Y-%m-%d %H:%M} UTC, {runs} times, on:",
                 "", *machine(), ""]
        for run in range(1, runs + 1):
            print(f"furuta bench {name} ({run}/{runs}) ...", file=sys.stderr, flush=True)
            code, out, wall = run_benchmark(name, [])
            status = status or int(code != 0)
            verdict = "all targets met" if code == 0 else f"exit {code}: a target was missed"
            lines += [f"### run {run} of {runs}: {wall:.0f} s wall; {verdict}", "", out, ""]
        kept[name] = "\n".join(lines).rstrip()
    order = [n for n in BENCHMARKS if n in kept] + [n for n in kept if n not in BENCHMARKS]
    text = ["# Measurements", "",
            "Written by `furuta measurements` (do not edit: run it again; `--only NAME` runs "
            "those benchmarks again and keeps the other sections). Every benchmark exits "
            "non-zero when it misses a target.", ""]
    for name in order:
        text += [kept[name], ""]
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(text))
    print(f"wrote {path}")
    return status
