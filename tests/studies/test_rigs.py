"""Every controller is built from the rig file: its magnitudes follow the rig's limits, and the
second rig's swing-up limit is the rig's own, measured."""
from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from control_nodes.lmpc import load_lmpc_design
from control_nodes.min_time import swing_up_limits
from control_nodes.nmpc_swing_up import load_nmpc_swing_up_config
from control_nodes.swing_up import load_swing_up_laws
from control_nodes.tnmpc import load_tnmpc_config
from interfaces.paths import RIG_DIR, SWING_UP_FILE
from interfaces.plant_params import load_plant_params
from ros_ws.studies.swing_up_limit import pump_closest_to_upright_rad

QUBE_FILE = RIG_DIR / "qube_servo2.yaml"


def magnitudes(p) -> dict[str, float]:
    """Every torque and rate magnitude the controller files give on rig p."""
    t = load_tnmpc_config(p)
    lm = load_lmpc_design(p)
    fuzzy, energy, guarded = load_swing_up_laws(p)
    nmpc = load_nmpc_swing_up_config(p, SWING_UP_FILE)
    return {
        "tnmpc torque": t.torque_limit_nm, "tnmpc budget": t.input_budget_nm,
        "tnmpc reserve": t.input_reserve_nm, "tnmpc arm rate": float(t.state_limits[2]),
        "tnmpc pendulum rate": t.pendulum_rate_bound_rad_s,
        "tnmpc R": t.nmpc.input_weight, "lqr R": float(t.r_lqr[0, 0]),
        "lmpc torque": lm.torque_limit_nm, "lmpc K_p": lm.arm_gain_nm_per_rad,
        "lmpc K_d": lm.arm_damping_nms, "lmpc gamma": lm.gamma,
        "fuzzy torque": fuzzy.table.torque_limit_nm,
        "fuzzy outputs": float(np.abs(fuzzy.table.consequents_nm).max()),
        "fuzzy rate domain": float(fuzzy.table.rate_centres_rad_s[-1]),
        "fuzzy arm gain": fuzzy.table.arm_rate_gain_nms,
        "energy torque": energy.torque_limit_nm, "energy kick": energy.kick_nm,
        "energy gain": energy.gain_nm_per_j, "energy guard": guarded.energy_guard_j,
        "nmpc torque": nmpc.torque_limit_nm, "nmpc arm rate": nmpc.arm_rate_limit_rad_s,
        "bound torque": swing_up_limits(p)[0], "bound arm rate": swing_up_limits(p)[1],
    }


@pytest.mark.parametrize("rig", [None, QUBE_FILE], ids=["paper", "qube_servo2"])
def test_every_controller_magnitude_follows_the_rig_file(rig):
    """Doubling the rig's command limit doubles every torque magnitude (and quarters the input
    weights); doubling its rate limits doubles every rate bound: nothing is written for one
    rig in the controller files."""
    p = load_plant_params() if rig is None else load_plant_params(rig)
    base = magnitudes(p)
    stronger = replace(p, torque_limit_nm=2 * p.torque_limit_nm)
    faster = replace(p, arm_rate_limit_rad_s=2 * p.arm_rate_limit_rad_s,
                     pendulum_rate_limit_rad_s=2 * p.pendulum_rate_limit_rad_s)
    torque = magnitudes(stronger)
    rates = magnitudes(faster)
    for key in ("tnmpc torque", "tnmpc budget", "tnmpc reserve", "lmpc torque", "lmpc K_p",
                "lmpc K_d", "fuzzy torque", "fuzzy outputs", "energy torque", "energy kick",
                "energy gain", "nmpc torque", "bound torque"):
        assert torque[key] == pytest.approx(2 * base[key]), key
    for key in ("tnmpc R", "lqr R", "lmpc gamma"):
        assert torque[key] == pytest.approx(base[key] / 4), key
    for key in ("tnmpc arm rate", "tnmpc pendulum rate", "fuzzy rate domain", "bound arm rate"):
        assert rates[key] == pytest.approx(2 * base[key]), key
    assert rates["nmpc arm rate"] == pytest.approx(base["nmpc arm rate"]
                                                   + p.arm_rate_limit_rad_s)
    assert rates["fuzzy arm gain"] == pytest.approx(base["fuzzy arm gain"] / 2)


def test_the_paper_rig_keeps_its_published_values():
    m = magnitudes(load_plant_params())
    assert (m["tnmpc torque"], m["tnmpc budget"], m["tnmpc arm rate"],
            m["tnmpc pendulum rate"]) == (10.0, 2.0, 15.0, 6.0)
    assert (m["lmpc K_p"], m["lmpc K_d"], m["lmpc gamma"]) == (-1.0, -0.3, 0.8)
    assert (m["fuzzy torque"], m["fuzzy outputs"], m["fuzzy rate domain"]) == (3.0, 3.0, 15.0)
    assert m["fuzzy arm gain"] == pytest.approx(0.1) and m["nmpc arm rate"] == 14.0
    assert m["energy gain"] == pytest.approx(40.0, rel=1e-3)


@pytest.mark.parametrize("rig", [None, QUBE_FILE], ids=["paper", "qube_servo2"])
def test_every_swing_up_torque_is_the_rig_files_share_of_its_limit(rig):
    """The rig file's swing_up.torque_fraction bounds every swing-up torque (u_s): halving it
    halves the laws' limits, the table's output sets, the NMPC swing-up's bound and the
    minimum-time bound; the gains and the energy law's kick, in units of u_max, stay."""
    p = load_plant_params() if rig is None else load_plant_params(rig)
    half = replace(p, swing_up=replace(p.swing_up,
                                       torque_fraction=p.swing_up.torque_fraction / 2))
    base, less = magnitudes(p), magnitudes(half)
    assert base["fuzzy torque"] == pytest.approx(p.swing_up.torque_fraction
                                                 * p.torque_limit_nm)
    for key in ("fuzzy torque", "fuzzy outputs", "energy torque", "nmpc torque",
                "bound torque"):
        assert less[key] == pytest.approx(base[key] / 2), key
    for key in ("fuzzy arm gain", "energy gain", "energy kick", "energy guard", "tnmpc torque"):
        assert less[key] == base[key], key


@pytest.mark.parametrize("law", ["fuzzy", "energy"])
def test_the_qube_swing_up_laws_lift_it_from_rest_in_about_a_second(law):
    """With its rig file's swing-up settings (the whole ±10 V) each law takes the QUBE from
    rest into the supervisor's catch set within 2.5 s (real QUBEs swing up in about 2 s), with
    the pendulum's mass ±10 % and the graph's command delay, the arm within its rate limit."""
    from control_nodes.ancillary_gain import scaled_plant
    from control_nodes.supervisor import SupervisorSettings
    from control_nodes.tnmpc import CertifiedRegion
    from interfaces.units import wrap_angle
    from ros_ws.studies.closed_loop import simulate_closed_loop

    q = load_plant_params(QUBE_FILE)
    catch = CertifiedRegion.of(load_tnmpc_config(q)).resolve(SupervisorSettings())
    fuzzy, energy, guarded = load_swing_up_laws(q)
    controller = guarded if law == "fuzzy" else energy

    def caught(t, z):
        return (abs(wrap_angle(z[1])) <= catch.catch_angle_rad
                and abs(z[3]) <= catch.catch_rate_rad_s)

    for mass in (0.9, 1.0, 1.1):
        traj = simulate_closed_loop(lambda t, z: controller.torque(z), scaled_plant(q, mass),
                                    [0.0, -math.pi, 0.0, 0.0], 6.0, q.control_period_s,
                                    stop=caught, command_delay_s=q.lockstep_command_delay_s)
        print(f"\nQUBE {law} swing-up, pendulum mass x{mass}: caught at {traj.t[-1]:.2f} s, "
              f"arm up to {np.abs(traj.z[:, 2]).max():.1f} rad/s")
        assert caught(0.0, traj.z[-1]) and traj.t[-1] < 2.5, (law, mass)
        assert np.abs(traj.z[:, 2]).max() < q.arm_rate_limit_rad_s


def test_the_qube_is_pumped_up_at_10_volts_with_quanser_current_damping_only():
    """The phase-optimal pump at ±10 V: with the damping of Quanser's current file (D_r = 1e-3,
    D_p = 5e-5 N·m·s/rad) it takes the bar over the top; with the older nominal values (1.5e-3,
    5e-4) it stalls below horizontal, as the QUBE rig file says of them."""
    q = load_plant_params(QUBE_FILE)
    old = q.with_friction(0.0015, 0.0005)
    current, stalled = pump_closest_to_upright_rad(q), pump_closest_to_upright_rad(old)
    print(f"\nQUBE phase-optimal pump at {q.motor.voltage_limit_v:g} V: closest to upright "
          f"{current:.3f} rad (current damping), {stalled:.2f} rad (old nominal)")
    assert stalled > math.pi / 2 - 0.3 > math.pi / 6 > 0.05 > current


def test_both_stabilisers_ride_out_the_qube_push_on_its_model():
    """The LMPC, like the T-NMPC, built for the QUBE from the shared files, rides out the
    QUBE's 6.2 push at rest on its model (with the estimate's noise)."""
    from control_nodes.reference import Upright
    from control_nodes.supervisor import SupervisorSettings
    from control_nodes.tnmpc import CertifiedRegion
    from ros_ws.studies.margins import stabilisers
    from ros_ws.studies.push_margins import push_run

    q = load_plant_params(QUBE_FILE)
    config = load_tnmpc_config(q)
    release_rate = CertifiedRegion.of(config).release_rate(math.nan)
    for name, stab in stabilisers(q, Upright()).items():
        out = push_run(stab, q, Upright(), q.push_force_n, 0.0, 4.0, config.estimate_half,
                       SupervisorSettings().release_angle_rad, float(config.state_limits[2]),
                       seed=0, release_rate_rad_s=release_rate)
        assert out.survived and out.violations == 0, (name, out)


@pytest.mark.parametrize("command", [["run", "stabilize_tnmpc"], ["campaign"],
                                     ["study", "margins"], ["bench", "graph"],
                                     ["model", "certify"], ["model", "build"]])
def test_an_unknown_rig_is_one_line_naming_the_known_ones(tmp_path, command):
    import subprocess
    import sys

    done = subprocess.run([sys.executable, "-m", "ros_ws.cli", *command, "--plant", "qube3"],
                          capture_output=True, text=True, timeout=120, cwd=tmp_path)
    lines = done.stderr.strip().splitlines()
    assert done.returncode != 0 and len(lines) == 1, done.stderr
    assert "unknown rig 'qube3' (known: paper, qube_servo2" in lines[0]
    assert not any(tmp_path.iterdir())                     # nothing written
