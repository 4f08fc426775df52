"""Sensor noise statistics match plant.yaml; the actuator rejects, clamps and times out."""
from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from interfaces.plant_model import bar_point_world
from sim_node.actuator import Actuator
from sim_node.physics import PybulletPlant
from sim_node.sensors import (
    EncoderModel,
    ImuModel,
    RtkModel,
    bar_orientation,
    imu_kinematics,
    quat_multiply,
)

SAMPLES = 20000
REL_TOL = 0.10


def within(measured: float, configured: float) -> bool:
    return abs(measured - configured) <= REL_TOL * configured


def test_encoder_quantisation_and_differenced_velocity(plant_params):
    enc = EncoderModel(plant_params.encoder, seed=3)
    res = 2 * math.pi / plant_params.encoder.counts_per_rev
    rng = np.random.default_rng(0)
    q = rng.uniform(-4, 4, (SAMPLES, 2))
    errors = np.array([enc.measure(qi, 0.0).position_rad - qi for qi in q])
    assert np.abs(errors).max() <= res / 2 + 1e-12
    assert within(errors.std(), res / math.sqrt(12))          # uniform quantisation error
    a = enc.measure(np.array([0.0, 0.0]), 0.0).position_rad
    b = enc.measure(np.array([0.1, -0.2]), 0.0)
    np.testing.assert_allclose(b.velocity_rad_s,
                               (b.position_rad - a) * plant_params.encoder.rate_hz)


def test_encoder_effort_noise(plant_params):
    enc = EncoderModel(plant_params.encoder, seed=4)
    effort = np.array([enc.measure(np.zeros(2), 1.5).effort_nm[0] for _ in range(SAMPLES)])
    assert effort.mean() == pytest.approx(1.5, abs=1e-3)
    assert within(effort.std(), plant_params.encoder.effort_noise_std_nm)


def white_only(imu_params):
    return replace(imu_params, gyro_bias_initial_std_rad_s=0.0, gyro_bias_walk_rad_s_sqrt_s=0.0,
                   accel_bias_initial_std_m_s2=0.0, accel_bias_walk_m_s2_sqrt_s=0.0)


def test_imu_white_noise_statistics(plant_params):
    imu = ImuModel(white_only(plant_params.imu), plant_params, seed=5)
    z, ddq = np.array([0.3, 0.2, 1.0, -0.5]), np.array([0.5, -2.0])
    omega, force = imu_kinematics(z, ddq, plant_params.imu.distance_from_joint_m,
                                  plant_params.arm.length_m, plant_params.gravity_m_s2)
    true_q = bar_orientation(z[0], z[1])
    readings = [imu.measure(z, ddq) for _ in range(SAMPLES)]
    gyro = np.array([r.angular_velocity_rad_s for r in readings]) - omega
    accel = np.array([r.linear_acceleration_m_s2 for r in readings]) - force
    inv = true_q * np.array([-1, -1, -1, 1])
    rotvec = np.array([2 * quat_multiply(inv, r.orientation_xyzw)[:3] for r in readings])
    for axis in range(3):
        assert within(gyro[:, axis].std(), plant_params.imu.gyro_noise_std_rad_s)
        assert within(accel[:, axis].std(), plant_params.imu.accel_noise_std_m_s2)
        assert within(rotvec[:, axis].std(), plant_params.imu.orientation_noise_std_rad)
    assert abs(gyro.mean()) < 1e-3
    assert readings[0].angular_velocity_var == pytest.approx(
        plant_params.imu.gyro_noise_std_rad_s**2)


def test_imu_bias_random_walk_and_honest_variance(plant_params):
    imu = ImuModel(plant_params.imu, plant_params, seed=6)
    biases = []
    for _ in range(SAMPLES):
        reading = imu.measure(np.zeros(4), np.zeros(2))
        biases.append(imu.gyro_bias.copy())
    steps = np.diff(np.array(biases), axis=0)
    expected = (plant_params.imu.gyro_bias_walk_rad_s_sqrt_s
                * math.sqrt(1 / plant_params.imu.rate_hz))
    assert within(steps.std(), expected)
    p = plant_params.imu
    elapsed = (SAMPLES - 1) / p.rate_hz
    assert reading.angular_velocity_var == pytest.approx(
        p.gyro_noise_std_rad_s**2 + p.gyro_bias_initial_std_rad_s**2
        + p.gyro_bias_walk_rad_s_sqrt_s**2 * elapsed)


def test_imu_kinematics_agree_with_pybullet(plant_params):
    """Specific force from the analytic kinematics vs differencing PyBullet's link velocity."""
    import pybullet

    sim = PybulletPlant(plant_params, [0.2, 0.4, 1.5, -1.0])
    d = plant_params.imu.distance_from_joint_m
    dt = sim.dt

    def imu_velocity():
        state = pybullet.getLinkState(sim.body, sim.joints[1], computeLinkVelocity=1,
                                      computeForwardKinematics=1, physicsClientId=sim.client)
        rot = np.array(pybullet.getMatrixFromQuaternion(state[5])).reshape(3, 3)
        omega = np.array(state[7])
        # link frame origin is the joint; the IMU sits d along the link's z axis
        return rot, np.array(state[6]) + np.cross(omega, rot @ [0, 0, d]) - \
            np.cross(omega, rot @ [0, 0, plant_params.pendulum.com_m]), omega

    for _ in range(50):
        sim.step(0.5)
    _, v_before, _ = imu_velocity()
    state = sim.step(0.5)
    rot, v_after, omega_world = imu_velocity()
    accel_world = (v_after - v_before) / dt
    specific_world = accel_world + np.array([0, 0, plant_params.gravity_m_s2])
    omega_b, force_b = imu_kinematics(state.z, state.ddq, d, plant_params.arm.length_m,
                                      plant_params.gravity_m_s2)
    np.testing.assert_allclose(rot.T @ omega_world, omega_b, atol=1e-6)
    np.testing.assert_allclose(rot.T @ specific_world, force_b, atol=0.02)
    q = bar_orientation(*state.z[:2])
    rot_model = np.array(pybullet.getMatrixFromQuaternion(q.tolist())).reshape(3, 3)
    np.testing.assert_allclose(rot_model, rot, atol=1e-9)
    sim.close()


def test_rtk_noise_and_tip_position(plant_params):
    rtk = RtkModel(plant_params.rtk, plant_params, seed=7)
    z = np.array([0.5, 0.1, 0.0, 0.0])
    tip = bar_point_world(z, plant_params, plant_params.pendulum.length_m)
    errors = np.array([rtk.measure(z).position_m - tip for _ in range(SAMPLES)])
    assert within(errors[:, 0].std(), plant_params.rtk.horizontal_std_m)
    assert within(errors[:, 1].std(), plant_params.rtk.horizontal_std_m)
    assert within(errors[:, 2].std(), plant_params.rtk.vertical_std_m)
    assert np.abs(errors.mean(axis=0)).max() < 1e-3


def test_same_seed_same_noise_other_seed_other_noise(plant_params):
    a = RtkModel(plant_params.rtk, plant_params, seed=1).measure(np.zeros(4)).position_m
    b = RtkModel(plant_params.rtk, plant_params, seed=1).measure(np.zeros(4)).position_m
    c = RtkModel(plant_params.rtk, plant_params, seed=2).measure(np.zeros(4)).position_m
    assert np.array_equal(a, b) and not np.array_equal(a, c)


# ---- actuator ------------------------------------------------------------------------------

def test_actuator_rejects_nonfinite_and_applies_zero():
    act = Actuator(torque_limit_nm=10.0, timeout_s=0.05)
    assert act.command(2.0, 0.0, 0.0) == ""
    for bad in (math.nan, math.inf, -math.inf):
        assert "non-finite" in act.command(bad, 0.01, 0.01)
        assert act.torque(0.01) == 0.0
    assert act.counters.rejected_nonfinite == 3


def test_actuator_clamps_to_the_limit():
    act = Actuator(torque_limit_nm=10.0, timeout_s=0.05)
    act.command(25.0, 0.0, 0.0)
    assert act.torque(0.0) == 10.0
    act.command(-1e9, 0.01, 0.01)
    assert act.torque(0.01) == -10.0
    assert act.counters.clamped == 2


def test_actuator_watchdog_zeroes_a_stale_command():
    act = Actuator(torque_limit_nm=10.0, timeout_s=0.05)
    assert act.torque(0.0) == 0.0                       # nothing commanded yet
    act.command(3.0, 1.0, 1.0)
    assert act.torque(1.05) == 3.0                      # within the timeout
    assert act.torque(1.06) == 0.0                      # stale
    assert act.counters.watchdog_zeroed_periods == 1


def test_actuator_rejects_stamps_going_backwards_or_from_the_future():
    act = Actuator(torque_limit_nm=10.0, timeout_s=0.05)
    act.command(1.0, 2.0, 2.0)
    assert "older" in act.command(5.0, 1.9, 2.0)
    assert "ahead" in act.command(5.0, 9.0, 2.0)
    assert act.torque(2.0) == 1.0


def test_latency_histogram_percentiles_within_one_bin():
    from interfaces.histogram import LatencyHistogram

    rng = np.random.default_rng(0)
    values = rng.gamma(4.0, 0.6, 20000)
    hist = LatencyHistogram()
    for v in values:
        hist.add(float(v))
    for q in (50, 99):
        exact = np.percentile(values, q)
        assert exact <= hist.percentile(q) <= exact + 0.0101
    assert np.isnan(LatencyHistogram().percentile(50))
    hist.add(5000.0)                                   # beyond the range: the last bin
    assert hist.count == 20001
