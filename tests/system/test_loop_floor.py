"""The loop's floor (ros_ws.bench.loop_floor) and how bench graph judges its targets by it."""
from __future__ import annotations

import pytest

from interfaces.ros_env import private_domain_id
from ros_ws.bench.bench_graph import missed_targets
from ros_ws.bench.loop_floor import compute_us, ring_laps_ms

MET = {"lockstep_rtf": 9.0, "realtime_latency_ms_p50": 1.0, "realtime_latency_ms_p99": 1.8,
       "realtime_missed_periods": 0, "periods": 10_000, "normal_priority_latency_ms_p99": 3.0,
       "tnmpc_step_us_p50": 200.0, "tnmpc_step_us_p99": 300.0,
       "tnmpc_bench_step_us_p50": 150.0, "tnmpc_bench_step_us_p99": 250.0,
       "floor": {"real_time_factor": 10.0, "latency_ms_p50": 0.8, "latency_ms_p99": 1.2}}


def test_targets_met_and_missed():
    assert missed_targets(MET) == []
    slow = {**MET, "lockstep_rtf": 4.2, "realtime_latency_ms_p50": 1.4,
            "realtime_missed_periods": 1, "tnmpc_step_us_p99": 900.0,
            "floor": {"real_time_factor": 7.1, "latency_ms_p50": 1.1, "latency_ms_p99": 1.7}}
    failures = missed_targets(slow)
    assert len(failures) == 4, failures
    rtf, p50, missed, step = failures
    # a target the floor excludes says so; one the floor allows does not
    assert "real-time factor 4.20 < 8" in rtf and "floor here: at most 7.1" in rtf
    assert "p50 latency 1.40 ms > 1.2 ms" in p50 and "floor" not in p50
    assert "1 of 10000 periods missed" in missed
    assert "p99 900 µs > 1.5 × the bench's 250 µs" in step


@pytest.mark.parametrize("paced", [False, True])
def test_ring_laps(paced):
    """Four processes forward a message round the ring: every lap comes back, in well under a
    control period when nothing else runs."""
    laps = ring_laps_ms(40, paced=paced, priority=20 if paced else 0,
                        domain_id=private_domain_id())
    assert len(laps) == 40
    assert all(0.0 < lap < 10.0 for lap in laps), laps


def test_compute_closed_loop_balances():
    """The floor's computation is the balancing loop's: the closed loop of plant, estimator,
    T-NMPC and supervisor keeps the bar up (it raises otherwise) and times every stage."""
    work = compute_us(periods=60)
    assert set(work) == {"plant", "estimator", "tnmpc", "supervisor"}
    for stage in work.values():
        assert 0.0 < stage["p50"] <= stage["p99"] <= stage["max"]
