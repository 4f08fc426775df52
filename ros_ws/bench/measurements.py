"""``furuta bench all``: run the benchmarks, each a number of times (the spread, not the best
run), and write what they printed into the results file, one section per benchmark with the
date, the machine and the command (ros_ws.report.results).

Each benchmark runs in its own process (``furuta bench NAME``), as a user would run it; its
exit status (0: every target met) is written beside its output."""
from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

from ros_ws.report.results import write_section

BENCHMARKS = ("controllers", "codec", "bag", "graph")
RUNS = 3
RESULTS_FILE = Path("docs/results.md")


def run_benchmark(name: str, extra: list[str]) -> tuple[int, str, float]:
    furuta = str(Path(sys.executable).parent / "furuta")
    start = time.monotonic()
    done = subprocess.run([furuta, "bench", name, *extra], capture_output=True, text=True)
    return done.returncode, done.stdout.strip(), time.monotonic() - start


def section_key(name: str) -> str:
    return f"bench-{name}"


def write(path: Path, benchmarks: list[str], runs: int = RUNS, plant: str = "paper") -> int:
    """Run each of ``benchmarks`` ``runs`` times and write its section of ``path``; 1 if any
    run missed a target."""
    status = 0
    extra = [] if plant == "paper" else ["--plant", plant]
    for name in benchmarks:
        parts = []
        for run in range(1, runs + 1):
            print(f"furuta bench {name} ({run}/{runs}) ...", file=sys.stderr, flush=True)
            code, out, wall = run_benchmark(name, extra if name in ("controllers", "graph",
                                                                    "floor") else [])
            status = status or int(code != 0)
            verdict = "all targets met" if code == 0 else f"exit {code}: a target was missed"
            parts += [f"### run {run} of {runs}: {wall:.0f} s wall; {verdict}", "", out, ""]
        write_section(path, section_key(name), f"`furuta bench {name}`", "\n".join(parts),
                      command=f"furuta bench {name}" + "".join(f" {a}" for a in extra)
                      + f" (× {runs}, by furuta bench all)",
                      order=tuple(section_key(n) for n in BENCHMARKS))
    print(f"wrote {path}")
    return status
