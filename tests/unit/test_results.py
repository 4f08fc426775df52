"""The results file: each command rewrites its own section, with the date, the machine and the
command, and keeps the others; ``furuta bench all`` writes one section per benchmark."""
from __future__ import annotations

from ros_ws.bench import measurements
from ros_ws.report.results import machine, sections, write_section


def test_a_section_is_replaced_and_the_others_kept(tmp_path):
    path = tmp_path / "results.md"
    write_section(path, "campaign-paper", "The campaign", "old table", command="furuta campaign")
    write_section(path, "margins-paper", "Margins", "margin table", command="furuta study margins")
    write_section(path, "campaign-paper", "The campaign", "new table", command="furuta campaign")
    kept = sections(path.read_text())
    assert list(kept) == ["campaign-paper", "margins-paper"]
    assert "new table" in kept["campaign-paper"] and "old table" not in path.read_text()
    assert "margin table" in kept["margins-paper"]
    for text in kept.values():       # each section names its machine and command
        assert machine().split(",")[0] in text and "`furuta " in text


def test_bench_all_writes_each_run_and_its_verdict(tmp_path, monkeypatch):
    path = tmp_path / "results.md"
    write_section(path, "campaign-paper", "The campaign", "table", command="furuta campaign")
    monkeypatch.setattr(measurements, "run_benchmark",
                        lambda name, extra: (1, f"new {name} table", 5.0))
    assert measurements.write(path, ["graph", "codec"], runs=2) == 1    # a missed target: 1
    kept = sections(path.read_text())
    assert set(kept) == {"campaign-paper", "bench-graph", "bench-codec"}
    assert kept["bench-graph"].count("new graph table") == 2
    assert "exit 1: a target was missed" in kept["bench-graph"]
    assert "× 2, by furuta bench all" in kept["bench-graph"]
    text = path.read_text()
    assert text.index("bench-codec") < text.index("bench-graph")     # benchmarks in their order


def test_a_rewritten_section_keeps_its_place_among_other_commands_sections(tmp_path,
                                                                           monkeypatch):
    """The campaign first, then the benchmarks, then a study: rewriting any of them moves
    nothing (each writer knows only its own keys' order)."""
    path = tmp_path / "results.md"
    monkeypatch.setattr(measurements, "run_benchmark", lambda name, extra: (0, "t", 1.0))
    write_section(path, "campaign-paper", "The campaign", "table", command="furuta campaign",
                  order=("campaign-paper", "campaign-qube_servo2"))
    measurements.write(path, ["controllers"], runs=1)
    write_section(path, "margins-paper", "Margins", "table", command="furuta study margins")
    before = list(sections(path.read_text()))
    measurements.write(path, ["controllers"], runs=1)
    write_section(path, "campaign-paper", "The campaign", "new", command="furuta campaign",
                  order=("campaign-paper", "campaign-qube_servo2"))
    assert list(sections(path.read_text())) == before == [
        "campaign-paper", "bench-controllers", "margins-paper"]
    write_section(path, "campaign-qube_servo2", "The campaign", "t", command="furuta campaign",
                  order=("campaign-paper", "campaign-qube_servo2"))
    assert list(sections(path.read_text()))[:2] == ["campaign-paper", "campaign-qube_servo2"]


def _write_many(args):
    path, worker = args
    for j in range(20):
        key = f"study-{worker}-{j}"
        write_section(path, key, key, f"{key} table", command="furuta study")


def test_commands_finishing_together_keep_every_section(tmp_path):
    """Studies run side by side, each with --results on the same file: none loses another's
    section (the read, replace and write is done under a lock)."""
    from multiprocessing import get_context

    path = tmp_path / "results.md"
    with get_context("spawn").Pool(4) as pool:
        pool.map(_write_many, [(path, i) for i in range(4)])
    assert set(sections(path.read_text())) == {f"study-{i}-{j}" for i in range(4)
                                               for j in range(20)}
