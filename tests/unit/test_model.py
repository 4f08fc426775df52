"""The CasADi model, the numpy model and PyBullet agree; zero friction conserves energy."""
from __future__ import annotations

import numpy as np
import pytest

from interfaces import plant_model as pm
from sim_node.physics import PybulletPlant

DURATION_S = 2.0
# PyBullet steps semi-implicit Euler at 1 kHz, the reference is RK4 at 1 ms: over 2 s the
# trajectories agree to a few milliradians (largest seen: 6.3 mrad with friction, 17 mrad without).
ANGLE_TOL_RAD = 0.03
RATE_TOL_RAD_S = 0.1
INITIAL_STATES = {"near_upright": [0.0, 0.2, 0.0, 0.0], "near_hanging": [0.0, 3.0, 2.0, 0.0]}


def casadi_trajectory(p, z0, dt=1e-3):
    step = pm.casadi_rk4(p, dt)
    out = [np.asarray(z0, dtype=float)]
    for _ in range(int(round(DURATION_S / dt))):
        out.append(np.array(step(out[-1], 0.0)).ravel())
    return np.array(out)


def pybullet_trajectory(p, z0):
    sim = PybulletPlant(p, z0)
    out = [sim.state.z]
    for _ in range(int(round(DURATION_S * p.physics_rate_hz))):
        out.append(sim.step(0.0).z)
    sim.close()
    return np.array(out)


def test_upright_linearisation_matches_the_paper_notes(plant_params):
    a, b = pm.linearize(plant_params)
    assert a[3, 1] == pytest.approx(30.72, abs=0.01)      # paper: 30.1 (inconsistent (25))
    assert a[3, 3] == pytest.approx(-0.277, abs=0.001)    # paper: -0.27
    unstable = max(np.linalg.eigvals(a).real)
    assert unstable == pytest.approx(5.39, abs=0.01)      # paper's (26): sqrt(32.66) = 5.7
    assert b[2, 0] > 0 and b[3, 0] < 0                     # torque speeds the arm up, tips bar back


def test_numpy_and_casadi_right_hand_sides_are_the_same_equations(plant_params):
    f = pm.casadi_rhs(plant_params)
    rng = np.random.default_rng(1)
    for _ in range(50):
        z = rng.uniform([-3, -3, -10, -10], [3, 3, 10, 10])
        tau = rng.uniform(-10, 10)
        np.testing.assert_allclose(pm.rhs(z, tau, plant_params),
                                   np.array(f(z, tau)).ravel(), rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("name", INITIAL_STATES)
def test_pybullet_follows_the_casadi_model(plant_params, name):
    z0 = INITIAL_STATES[name]
    ref = casadi_trajectory(plant_params, z0)
    sim = pybullet_trajectory(plant_params, z0)
    dev = np.abs(sim - ref).max(axis=0)
    print(f"\n{name}: largest |PyBullet - CasADi| over {DURATION_S} s: "
          f"theta0 {dev[0]:.2e} rad, theta1 {dev[1]:.2e} rad, "
          f"dtheta0 {dev[2]:.2e} rad/s, dtheta1 {dev[3]:.2e} rad/s")
    assert dev[:2].max() < ANGLE_TOL_RAD
    assert dev[2:].max() < RATE_TOL_RAD_S
    # Not trivially equal: the pendulum actually moved a lot.
    assert np.ptp(ref[:, 1]) > 0.15 and np.ptp(ref[:, 0]) > 0.1


@pytest.mark.parametrize("name", INITIAL_STATES)
def test_zero_friction_conserves_energy_in_both(plant_params, name):
    p = plant_params.with_friction(0.0, 0.0)
    z0 = INITIAL_STATES[name]
    scale = 2 * p.pendulum.mass_kg * p.gravity_m_s2 * p.pendulum.com_m  # potential energy swing
    e_casadi = [pm.energy(z, p) for z in casadi_trajectory(p, z0)]
    e_bullet = [pm.energy(z, p) for z in pybullet_trajectory(p, z0)]
    drift_casadi, drift_bullet = np.ptp(e_casadi) / scale, np.ptp(e_bullet) / scale
    print(f"\n{name}: energy drift over {DURATION_S} s, relative to 2 m1 g r1 = {scale:.3f} J: "
          f"CasADi {drift_casadi:.1e}, PyBullet {drift_bullet:.1e}")
    assert drift_casadi < 1e-6
    assert drift_bullet < 1e-2
    # With friction the energy must fall: the check can tell the difference.
    e_damped = [pm.energy(z, plant_params) for z in casadi_trajectory(plant_params, z0)]
    assert e_damped[-1] < e_damped[0] - 1e-3


def test_generalized_force_matches_virtual_work(plant_params):
    """Q·δq = F·δp for a small displacement of the joints."""
    rng = np.random.default_rng(2)
    d = plant_params.pendulum.length_m
    for _ in range(20):
        z = np.concatenate([rng.uniform(-3, 3, 2), [0.0, 0.0]])
        f = rng.normal(size=3)
        dq = 1e-6 * rng.normal(size=2)
        dp = (pm.bar_point_world(np.concatenate([z[:2] + dq, [0, 0]]), plant_params, d)
              - pm.bar_point_world(z, plant_params, d))
        q0, q1 = pm.generalized_force(z, f, plant_params, d)
        assert q0 * dq[0] + q1 * dq[1] == pytest.approx(float(f @ dp), rel=1e-4, abs=1e-12)


def driven_trajectories(p, z0, command):
    """CasADi RK4 (the model: the command, the back-EMF as arm damping) and PyBullet driven by
    the simulated actuator's shaft torque, both at the physics step, for command(t) in N·m."""
    dt = 1.0 / p.physics_rate_hz
    step = pm.casadi_rk4(p, dt)
    sim = PybulletPlant(p, z0)
    ref, out = [np.asarray(z0, dtype=float)], [sim.state.z]
    for k in range(int(round(DURATION_S / dt))):
        u = command(k * dt)
        ref.append(np.array(step(ref[-1], u)).ravel())
        out.append(sim.step(p.shaft_torque_nm(u, float(sim.state.dq[0]))).z)
    sim.close()
    return np.array(ref), np.array(out)


@pytest.mark.parametrize("name", INITIAL_STATES)
def test_pybullet_follows_the_casadi_model_on_the_qube(name):
    """The second rig's DC motor, driven at half its stall torque: the model (command in,
    back-EMF as damping) and PyBullet (shaft torque k_t (V − k_m θ̇0) / R_m) agree as the paper
    rig's do."""
    from interfaces.paths import RIG_DIR
    from interfaces.plant_params import load_plant_params

    p = load_plant_params(RIG_DIR / "qube_servo2.yaml")
    amplitude = 0.5 * p.torque_limit_nm
    ref, sim = driven_trajectories(p, INITIAL_STATES[name],
                                   lambda t: amplitude * np.sin(2.0 * np.pi * t))
    dev = np.abs(sim - ref).max(axis=0)
    print(f"\n{name}: largest |PyBullet - CasADi| on the QUBE over {DURATION_S} s: "
          f"angles {dev[:2]} rad, rates {dev[2:]} rad/s")
    assert np.abs(ref[:, 2]).max() > 1.0          # the motor did drive the arm
    assert dev[0] < ANGLE_TOL_RAD and dev[1] < ANGLE_TOL_RAD
    assert dev[2] < RATE_TOL_RAD_S and dev[3] < RATE_TOL_RAD_S


def test_a_stabiliser_in_charge_sees_the_arm_pass_pi_without_a_jump():
    """The arm's turn is chosen when the stabiliser takes over and kept: θ0 − θ0_ref passes π
    smoothly (the cascade's arm loop would otherwise see a 2π step and kick); out of charge
    the nearest turn is taken afresh."""
    from control_nodes.reference import ArmBranch, Upright

    branch = ArmBranch()
    seen = [branch(Upright(), 0.0, np.array([a, 0.0, 0.0, 0.0]), in_charge=k > 0)[0]
            for k, a in enumerate(np.linspace(2 * np.pi + 2.5, 2 * np.pi + 3.8, 14))]
    assert np.allclose(np.diff(seen), (3.8 - 2.5) / 13)          # no 2π step past π
    assert seen[0] == pytest.approx(2.5) and seen[-1] == pytest.approx(3.8)
    assert branch(Upright(), 0.0, np.array([2 * np.pi + 3.8, 0, 0, 0]), False)[0] == \
        pytest.approx(3.8 - 2 * np.pi)                            # released: the nearest turn
