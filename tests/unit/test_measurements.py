"""furuta measurements: --only rewrites its benchmarks' sections and keeps the others."""
from __future__ import annotations

from ros_ws.bench import measurements

OLD = """# Measurements

Generated 2026-01-02 03:04 UTC by `furuta measurements` (do not edit: run it again).

## Machine

* CPU: Old CPU, 2 cores, 24 GiB

## `furuta bench controllers`

### run 1 of 1: 24 s wall; all targets met

controllers table

## `furuta bench graph`

### run 1 of 1: 90 s wall; all targets met

old graph table
"""


def test_only_keeps_the_other_sections(tmp_path, monkeypatch):
    path = tmp_path / "measurements.md"
    path.write_text(OLD)
    monkeypatch.setattr(measurements, "run_benchmark",
                        lambda name, extra: (1, f"new {name} table", 5.0))
    assert measurements.write(path, ["graph"], runs=2) == 1        # a missed target: 1
    text = path.read_text()
    kept = measurements.sections(text)
    assert set(kept) == {"controllers", "graph"}
    # the kept section keeps its output and gets the date and machine it was measured on
    assert "controllers table" in kept["controllers"]
    assert "Run 2026-01-02 03:04 UTC on:" in kept["controllers"]
    assert "Old CPU" in kept["controllers"]
    # the rerun one holds only the new runs, with this machine
    assert "old graph table" not in text
    assert kept["graph"].count("new graph table") == 2
    assert "exit 1: a target was missed" in kept["graph"]
    assert "Old CPU" not in kept["graph"]
    assert text.index("bench controllers") < text.index("bench graph")
