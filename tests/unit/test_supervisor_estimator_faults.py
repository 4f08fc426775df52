"""Unit tests of the supervisor's logic, the EKF, the period assembly and the fault injection."""
from __future__ import annotations

import math

import numpy as np
import pytest

from control_nodes.estimator import StateEstimator
from control_nodes.period_sync import PeriodSync
from control_nodes.supervisor import Mode, Proposal, Supervisor, SupervisorSettings
from interfaces.config import ConfigError
from sim_node.faults import DelayLine, FaultSettings, SensorFaults
from sim_node.sensors import EncoderReading, ImuReading
from sim_node.simulation import PlantSimulation

UP = np.array([0.0, 0.1, 0.0, 0.5])
SWING, STAB, BACKUP = Proposal(1.0), Proposal(2.0), Proposal(3.0)


# ---- supervisor ----------------------------------------------------------------------------

def zone(**kwargs) -> SupervisorSettings:
    """The defaults with a catch rate of 3 rad/s (the node resolves the default from the
    certified region)."""
    return SupervisorSettings(**{"catch_rate_rad_s": 3.0, **kwargs})


def test_unset_rates_keep_the_estimates_error_box_inside_the_certified_region():
    """The supervisor judges the estimate: by default it catches and releases at the region's
    |θ̇1| bound less the rig's estimate error on θ̇1 (a true rate within the box of an
    estimate inside stays inside); a rate that is set is kept."""
    from control_nodes.supervisor import resolve_rates
    from interfaces.paths import RIG_DIR
    from interfaces.plant_params import load_plant_params

    box = load_plant_params(RIG_DIR / "qube_servo2.yaml").estimate_error_half_widths[3]
    got = resolve_rates(SupervisorSettings(), 12.0, box)
    assert got.catch_rate_rad_s == got.release_rate_rad_s == pytest.approx(12.0 - box)
    kept = resolve_rates(SupervisorSettings(release_rate_rad_s=9.0), 12.0, box)
    assert kept.release_rate_rad_s == 9.0 and kept.catch_rate_rad_s == pytest.approx(12.0 - box)


def test_an_unresolved_catch_rate_is_refused():
    with pytest.raises(ValueError, match="catch_rate_rad_s is not set"):
        Supervisor(SupervisorSettings(), 0.01)


def stabilising(**kwargs) -> Supervisor:
    sup = Supervisor(zone(**kwargs), 0.01)
    assert sup.decide(UP, True, SWING, STAB).mode == Mode.STABILIZE
    return sup


def test_supervisor_hysteresis_between_catch_and_release():
    sup = Supervisor(zone(), 0.01)
    assert sup.decide(np.array([0, 0.6, 0, 0]), True, SWING, STAB).mode == Mode.SWING_UP
    assert sup.decide(np.array([0, 0.1, 0, 4.0]), True, SWING, STAB).mode == Mode.SWING_UP
    caught = sup.decide(np.array([0, 2 * math.pi + 0.1, 0, 0.5]), True, SWING, STAB)
    assert caught.mode == Mode.STABILIZE and caught.switched and caught.torque_nm == 2.0
    assert sup.decide(np.array([0, 0.65, 0, 0]), True, SWING, STAB).mode == Mode.STABILIZE
    left = sup.decide(np.array([0, 0.75, 0, 0]), True, SWING, STAB)
    assert left.mode == Mode.SWING_UP and "left the zone" in left.reason and left.torque_nm == 1.0


def test_supervisor_hands_back_when_the_pendulum_outruns_the_certified_rate():
    """Inside the release angle but faster than the release rate (the certified region's
    |θ̇1| bound): the stabiliser is outside what its certificate covers, so the swing-up takes
    over; and the fast path of needs() does not skip the swing-up's proposal there."""
    sup = stabilising(release_rate_rad_s=6.0)
    fast = np.array([0.0, 0.2, 0.0, 6.5])
    assert "swing_up" in sup.needs(fast, STAB)
    left = sup.decide(fast, True, SWING, STAB)
    assert left.mode == Mode.SWING_UP and "dtheta1" in left.reason
    held = stabilising(release_rate_rad_s=6.0).decide(np.array([0.0, 0.2, 0.0, 5.5]), True,
                                                      SWING, STAB)
    assert held.mode == Mode.STABILIZE


def test_supervisor_leaves_a_failed_or_saturated_stabiliser():
    sup = stabilising()
    failed = sup.decide(UP, True, SWING, Proposal(2.0, ok=False))
    assert failed.mode == Mode.SWING_UP and "QP" in failed.reason
    sup = stabilising(saturation_time_s=0.055)
    decisions = [sup.decide(UP, True, SWING, Proposal(10.0)) for _ in range(6)]
    assert [d.mode for d in decisions[:5]] == [Mode.STABILIZE] * 5
    assert decisions[5].mode == Mode.SWING_UP and "saturated" in decisions[5].reason


def test_supervisor_safe_on_bad_estimate_or_missing_proposal_and_back():
    sup = stabilising()
    safe = sup.decide(UP, False, SWING, STAB, "no estimate for t = 1.00 s")
    assert safe.mode == Mode.SAFE and safe.torque_nm == 0.0 and "no estimate" in safe.reason
    assert sup.decide(UP, True, None, None).mode == Mode.SAFE
    back = sup.decide(np.array([0, 1.0, 0, 0]), True, SWING, STAB)
    assert back.mode == Mode.SWING_UP and back.reason == "estimate and proposals back"
    sup = stabilising()
    assert sup.decide(UP, True, SWING, None).mode == Mode.SAFE     # no fallback configured


def test_supervisor_falls_back_when_the_stabiliser_is_missing_and_hands_back():
    sup = stabilising()
    fell = sup.decide(UP, True, SWING, None, fallback=BACKUP)
    assert fell.mode == Mode.FALLBACK and fell.switched and fell.torque_nm == 3.0
    assert "missing" in fell.reason
    assert sup.decide(UP, True, SWING, None, fallback=BACKUP).switched is False
    back = sup.decide(UP, True, SWING, STAB, fallback=BACKUP)
    assert back.mode == Mode.STABILIZE and back.reason == "stabiliser back"
    assert back.torque_nm == 2.0
    sup.decide(UP, True, SWING, None, fallback=BACKUP)
    left = sup.decide(np.array([0, 0.9, 0, 0]), True, SWING, None, fallback=BACKUP)
    assert left.mode == Mode.SWING_UP
    assert sup.decide(UP, True, SWING, None, fallback=BACKUP).mode == Mode.FALLBACK


# ---- estimator -----------------------------------------------------------------------------

def test_estimator_coasts_on_the_model_and_flags_degraded(plant_params):
    est = StateEstimator(plant_params)
    est.initialize(np.array([0.0, 0.05, 0.0, 0.0]), 0)
    for k in range(1, 11):
        est.predict_to(k * 10_000_000, 0.0)
        est.update_encoders((0.0, 0.05), (0.0, 0.0))
    assert not est.degraded
    std_before = est.std.copy()
    k = 10
    while not est.degraded and k < 200:
        k += 1
        est.predict_to(k * 10_000_000, 0.0)          # no measurement: coasting
    assert est.degraded and k < 60
    assert np.all(est.std > std_before)
    assert est.z[1] > 0.05                             # it fell over on the model, as it should
    for j in range(k + 1, k + 30):
        est.predict_to(j * 10_000_000, 0.0)
        est.update_encoders(est.z[:2], est.z[2:])
    assert not est.degraded


def test_estimator_rejects_non_finite_values_and_late_stamps(plant_params):
    est = StateEstimator(plant_params)
    est.initialize(np.zeros(4), 50_000_000)
    assert not est.accept(60_000_000, (0.0, math.nan))
    assert not est.accept(60_000_000, (math.inf,))
    assert not est.accept(40_000_000, (0.0,))
    assert est.accept(60_000_000, (0.0, 1.0))
    assert est.counters.rejected_nonfinite == 2 and est.counters.rejected_late == 1


# ---- period assembly -----------------------------------------------------------------------

def sync(wait_s: float = 0.5, grace_s: float = 0.005) -> PeriodSync:
    return PeriodSync(10, {"imu": 10, "rtk": 100, "encoder": 10}, wait_s, grace_s)


def test_period_ready_when_complete_in_any_order():
    s = sync()
    s.add("encoder", 0, "e0", 0.0)
    assert s.ready(0.0) == []                   # IMU and RTK are due at 0
    s.add("rtk", 0, "r0", 0.0)
    s.add("imu", 0, "i0", 0.0)
    (p,) = s.ready(0.0)
    assert p.stamp_ns == 0 and p.samples == {"encoder": "e0", "rtk": "r0", "imu": "i0"}
    s.add("imu", 10, "i1", 0.0)
    s.add("encoder", 10, "e1", 0.0)             # no RTK due at 10
    assert [p.stamp_ns for p in s.ready(0.0)] == [10]


def test_period_with_a_lost_sample_comes_out_after_the_clock_and_grace():
    s = sync()
    s.add("imu", 0, "i0", 1.0)
    s.add("rtk", 0, "r0", 1.0)                  # the encoder sample is lost
    s.clock(0, 1.0)
    assert s.ready(1.001) == []
    (p,) = s.ready(1.006)
    assert p.encoder is None and s.incomplete == 1
    assert not s.add("encoder", 0, "late", 1.1) and s.late == 1


def test_blackout_periods_come_from_the_clock_alone_and_in_order():
    s = sync()
    s.add("imu", 0, "i0", 0.0), s.add("rtk", 0, "r0", 0.0), s.add("encoder", 0, "e0", 0.0)
    assert len(s.ready(0.0)) == 1
    s.clock(30, 1.0)                            # periods 10, 20, 30 had no sample at all
    assert [p.stamp_ns for p in s.ready(1.01)] == [10, 20, 30]


def test_period_without_clock_waits_for_its_samples_up_to_the_timeout():
    s = sync(wait_s=0.5)
    s.add("encoder", 10, "e1", 0.0)
    assert s.ready(0.4) == []
    assert [p.stamp_ns for p in s.ready(0.51)] == [10]


# ---- fault injection -----------------------------------------------------------------------

def imu_reading() -> ImuReading:
    return ImuReading(np.array([0.0, 0.0, 0.0, 1.0]), np.zeros(3), np.zeros(3), 1e-4, 1e-4, 1e-4)


def encoder_reading() -> EncoderReading:
    return EncoderReading(np.zeros(2), np.zeros(2), np.zeros(2))


def test_fault_settings_are_checked():
    with pytest.raises(ConfigError, match="drop_fraction"):
        FaultSettings(drop_fraction=1.5)
    with pytest.raises(ConfigError, match="jitter_s"):
        FaultSettings(delay_s=0.001, jitter_s=0.002)
    with pytest.raises(ConfigError, match="blackout"):
        FaultSettings(blackouts_s=((1.0, 0.0),))


@pytest.mark.parametrize("fraction", [0.1, 0.5])
def test_sensor_drops_are_seeded_and_at_the_asked_fraction(fraction):
    def run(seed):
        faults = SensorFaults(FaultSettings(drop_fraction=fraction), seed)
        return [faults.apply(encoder_reading(), 0.0) is None for _ in range(4000)]

    lost = run(3)
    assert lost == run(3) and lost != run(4)
    assert abs(np.mean(lost) - fraction) < 0.03


def test_blackout_loses_every_sample_and_corruption_puts_a_non_finite_value():
    faults = SensorFaults(FaultSettings(blackouts_s=((1.0, 0.2),), nan_fraction=1.0), 0)
    assert faults.apply(imu_reading(), 1.1) is None and faults.counters.blacked_out == 1
    bad = faults.apply(imu_reading(), 1.3)
    values = np.concatenate([bad.orientation_xyzw, bad.angular_velocity_rad_s,
                             bad.linear_acceleration_m_s2])
    assert np.sum(~np.isfinite(values)) == 1 and faults.counters.corrupted == 1


def test_delay_line_applies_commands_late_in_order():
    line = DelayLine(0.002, 0.001, 1_000_000, seed=1)
    for k in range(100):
        line.send(float(k), k * 10_000_000)
    applied = []
    for now in range(0, 1_000_000_001, 1_000_000):
        applied += [(now - stamp, torque) for torque, stamp, _ in line.due(now)]
    delays = [d for d, _ in applied]
    assert [t for _, t in applied] == [float(k) for k in range(100)]
    assert min(delays) == 1_000_000 and max(delays) == 3_000_000
    assert len(set(delays)) == 3


def test_plant_with_a_10_ms_delay_applies_each_command_one_period_later(plant_params):
    sim = PlantSimulation(plant_params, [0.0, math.pi, 0.0, 0.0], 0,
                          faults=FaultSettings(delay_s=0.010))
    applied = []
    for k in range(5):
        sim.command(float(k + 1), sim.now_ns)
        sim.advance_period()
        applied.append(sim.applied_torque_nm)
    assert applied == [0.0, 1.0, 2.0, 3.0, 4.0]
    sim.close()


def test_supervisor_needs_only_the_proposals_its_decision_depends_on():
    sup = Supervisor(zone(saturation_time_s=0.015), 0.01)
    assert sup.needs(np.array([0, 2.0, 0, 0]), None) == ("swing_up",)      # far from the zone
    assert set(sup.needs(np.array([0, 0.1, 0, 0.5]), STAB)) >= {"swing_up", "stabilizer"}
    sup.decide(UP, True, SWING, STAB)
    assert sup.needs(UP, STAB) == ("stabilizer",)                            # balancing
    assert "swing_up" in sup.needs(np.array([0, 0.8, 0, 0]), STAB)          # about to leave
    assert "swing_up" in sup.needs(UP, Proposal(2.0, ok=False))             # failed QP
    assert "fallback" in sup.needs(UP, None)                                 # stabiliser gone
    assert sup.needs(UP, Proposal(10.0)) == ("stabilizer",)                  # saturated 10 ms
    sup.decide(UP, True, None, Proposal(10.0))
    assert "swing_up" in sup.needs(UP, Proposal(10.0))                       # 20 ms > 15 ms
