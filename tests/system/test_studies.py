"""Studies over many graphs: the command delay, ten graphs at once (Monte Carlo), the soak."""
from __future__ import annotations

import json

from ros_ws.bench import soak
from ros_ws.studies.delays import delay_study
from ros_ws.studies.montecarlo import monte_carlo
from ros_ws.studies.runs import _run_one


def test_both_stabilisers_hold_the_bar_with_2_and_10_ms_of_delay(tmp_path):
    """The 6.2 push with a command delay of 0, 2 ± 1 and 10 ms: both keep the bar (the
    paper's cascade LMPC at 10 ms included), the T-NMPC within its constraints."""
    text, rows = delay_study(tmp_path / "delays", parallel=2)
    print("\n" + text)
    by = {(r["stabilizer"], r["delay_ms"]): r for r in rows}
    for delay in (0.0, 2.0, 10.0):
        tnmpc, lmpc = by[("tnmpc", delay)], by[("lmpc", delay)]
        assert tnmpc["held"] and tnmpc["constraint_violations"] == 0
        assert lmpc["held"]
    assert (tmp_path / "delays" / "delays.md").is_file()


def test_ten_graphs_at_once_on_separate_domains_do_not_interfere(tmp_path):
    text, summary = monte_carlo(tmp_path / "mc", samples=5, parallel=10, seed=0, duration_s=5.0)
    print("\n" + text)
    assert len(summary["tnmpc"]["max_abs_e_theta1_rad"]) == 5
    for run in sorted((tmp_path / "mc").glob("*/metrics.json")):
        assert json.loads(run.read_text())["bag_complete"], run
    assert summary["tnmpc"]["held"] == 5 and summary["tnmpc"]["constraint_violations"] == 0
    # lockstep runs repeat exactly: the same run alone gives the same numbers, so nothing
    # leaked between the ten graphs
    for i, name in ((1, "tnmpc"), (3, "lmpc")):
        alone = _run_one(str(tmp_path / "mc" / f"{i:03d}_{name}.yaml"),
                         str(tmp_path / f"alone_{i}"), None)
        assert alone["max_abs_e_theta1_rad"] == summary[name]["max_abs_e_theta1_rad"][i]
        assert alone["mode_switches"] == 1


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
