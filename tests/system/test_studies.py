"""Studies over many graphs: the command delay, ten graphs at once (Monte Carlo), the soak."""
from __future__ import annotations

import json
from collections import Counter
from pathlib import Path

import pytest

from interfaces.ros import contract as c
from ros_ws.bag.reader import BagReader
from ros_ws.bench import soak
from ros_ws.studies.delays import delay_study
from ros_ws.studies.montecarlo import monte_carlo
from ros_ws.studies.runs import _run_one
from support.recorder_hold import run_with_recorder_held


def test_both_stabilisers_hold_the_bar_with_2_and_10_ms_of_delay(tmp_path):
    """The 6.2 push with a command delay of 0, 2 ± 1 and 10 ms: both keep the bar (the
    paper's cascade LMPC at 10 ms included), the T-NMPC within its constraints. Runs of 5 s
    pushed at 2.5 s, the short variant of ``furuta study delays`` (10 s, pushed at 5 s)."""
    text, rows = delay_study(tmp_path / "delays", parallel=2, duration_s=5.0)
    print("\n" + text)
    by = {(r["stabilizer"], r["delay_ms"]): r for r in rows}
    for delay in (0.0, 2.0, 10.0):
        tnmpc, lmpc = by[("tnmpc", delay)], by[("lmpc", delay)]
        assert tnmpc["held"] and tnmpc["constraint_violations"] == 0
        assert lmpc["held"]
    assert (tmp_path / "delays" / "delays.md").is_file()


@pytest.fixture(scope="module")
def burst(tmp_path_factory):
    """Ten graphs at once (Monte Carlo, 5 samples of each stabiliser): its folder, its text and
    summary. Both tests below need such a burst; one serves them."""
    folder = tmp_path_factory.mktemp("burst") / "mc"
    text, summary = monte_carlo(folder, samples=5, parallel=10, seed=0, duration_s=4.0)
    return folder, text, summary


def test_ten_graphs_at_once_on_separate_domains_do_not_interfere(burst, tmp_path):
    folder, text, summary = burst
    print("\n" + text)
    assert len(summary["tnmpc"]["max_abs_e_theta1_rad"]) == 5
    for run in sorted(folder.glob("*/metrics.json")):
        assert json.loads(run.read_text())["bag_complete"], run
    assert summary["tnmpc"]["held"] == 5 and summary["tnmpc"]["constraint_violations"] == 0
    # lockstep runs repeat exactly: the same run alone gives the same numbers, so nothing
    # leaked between the ten graphs
    for i, name in ((1, "tnmpc"), (3, "lmpc")):
        alone = _run_one(str(folder / f"{i:03d}_{name}.yaml"),
                         str(tmp_path / f"alone_{i}"), None)
        assert alone["max_abs_e_theta1_rad"] == summary[name]["max_abs_e_theta1_rad"][i]
        assert alone["mode_switches"] == 1


def _topic_counts(bag: Path) -> Counter:
    return Counter(m.topic for m in BagReader(bag).messages())


def test_after_a_burst_a_recorder_that_discovers_late_still_gets_every_sample(burst, tmp_path,
                                                                            monkeypatch):
    """The ten-graph study's failure: its LMPC run alone after the burst exited with "messages
    were lost before reaching the recorder". The later nodes and the recorder had not
    discovered each other when the plant started, and what a writer publishes before it knows
    a reader never reaches that reader. Here that run's later nodes (swing-up, LMPC,
    supervisor) come up while the recorder is held still (SIGSTOP); the launcher starts the
    plant only once every writer counts the recorder's readers, so the bag holds the same
    messages as the burst's run of the scenario, every writer's from its first."""
    from ros_ws.graph.scenario import load_scenario

    folder = burst[0]
    scenario, reference = folder / "003_lmpc.yaml", folder / "003_lmpc"
    result, held = run_with_recorder_held(load_scenario(str(scenario)), tmp_path / "alone_3",
                                          ("swing_up", "lmpc", "supervisor"), monkeypatch)
    assert held, "the recorder was never held"
    expected, counts = _topic_counts(reference / "bag"), _topic_counts(result.bag_dir)
    assert counts == expected
    periods = json.loads((reference / "metrics.json").read_text())["periods"]
    for topic in (c.CLOCK, c.JOINT_STATES, c.TRUE_STATE, c.ESTIMATE, c.SWING_UP_TORQUE,
                  c.LMPC_TORQUE, c.COMMAND):
        assert counts[c.absolute_name(topic)] == periods + 1, topic.name


def test_short_soak_holds_memory_and_misses_no_step(capsys):
    assert soak.main(["--minutes", "1"]) == 0
    out = capsys.readouterr().out
    assert "MB per simulated minute" in out and "missed 0" in out


def test_a_real_time_soak_reports_latency_and_missed_periods(tmp_path):
    """Ten seconds of the soak in real time: memory, recorder and pendulum checks as in
    lockstep, and the latency and missed periods reported (their bounds are the benchmark's
    to judge, not a test's: this machine's speed varies)."""
    lines, failures = soak.soak(10 / 60, tmp_path / "soak_rt", realtime=True)
    timing = ("latency p99 ", "periods missed")
    assert [f for f in failures if not any(t in f for t in timing)] == [], lines
    summary = next(line for line in lines if line.startswith("periods "))
    assert summary.startswith("periods 1000, missed ") and "lockstep timeouts 0" in summary
    p99 = float(summary.rsplit("p99 ", 1)[1].split()[0])
    assert p99 > 0.0 and (p99 <= soak.LATENCY_P99_BOUND_MS) == (not any(
        f.startswith("latency p99") for f in failures))


def test_ctrl_c_stops_a_graph_study_and_starts_none_of_its_waiting_runs(tmp_path):
    """Ctrl-C reaches the graphs that run (one process group); the study's runs that had not
    started never start: the study is gone within a graph's teardown, with only the runs that
    were going in its folder."""
    from support.interrupt import FURUTA, interrupt_after

    out = tmp_path / "delays"
    got = interrupt_after([*FURUTA, "study", "delays", "--out", str(out), "--parallel", "2"],
                          "graph runs", then_s=5.0, wait_s=60.0)
    assert got.returncode == 130, (got.returncode, got.stop_s, got.stderr[-2000:])
    assert "Traceback" not in got.stderr, got.stderr
    started = [p.name for p in out.iterdir() if p.is_dir()]
    print(f"\nstopped {got.stop_s:.1f} s after Ctrl-C; runs started: {started}")
    assert len(started) == 2, started
    assert got.stop_s < 30.0
