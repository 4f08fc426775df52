"""The minimum-time bounds and the NMPC swing-up on the model (no graph)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from control_nodes.min_time import HANGING, CatchSet, solve_min_time, swing_up_bounds
from control_nodes.nmpc_swing_up import NmpcSwingUp, load_nmpc_swing_up_config
from control_nodes.swing_up import load_swing_up
from interfaces.paths import SWING_UP_FILE
from interfaces.units import wrap_angle
from ros_ws.cli.common import default
from ros_ws.studies.closed_loop import simulate_closed_loop
from ros_ws.studies.swing_up_starts import nmpc_swing_up_run, random_starts, swing_up_starts

CATCH = CatchSet(math.pi / 6, 6.0)    # the supervisor's catch set (rate: the certified region)
STARTS_SEED = default(swing_up_starts, "seed")   # the study's


@pytest.fixture(scope="module")
def bounds(plant_params):
    return swing_up_bounds(plant_params, CATCH, use_cache=False)


@pytest.fixture(scope="module")
def nmpc_law(plant_params):
    return NmpcSwingUp(plant_params, load_nmpc_swing_up_config(plant_params, SWING_UP_FILE))


def test_bounds_agree_across_guesses_and_formulations(plant_params, bounds):
    upright, catch = bounds["upright"], bounds["catch"]
    print(f"\nbound 1 (upright at rest) {upright['time_s']:.4f} s, {upright['agreeing']}/"
          f"{upright['guesses']} guesses agree; bound 2 (catch set) {catch['time_s']:.4f} s, "
          f"{catch['agreeing']}/{catch['guesses']}")
    assert catch["time_s"] < upright["time_s"]
    for b in (upright, catch):
        # the two guess sets (first swing one way, or the other) reach the same time
        forward, backward = b["times_s"][:3], b["times_s"][3:]
        best_f = min(t for t in forward if t is not None)
        best_b = min(t for t in backward if t is not None)
        assert abs(best_f - best_b) <= 0.01 * b["time_s"]
    # a finer shooting grid (another discretisation of the same problem) agrees within 1 %
    for name, target in (("upright", None), ("catch", CATCH)):
        fine = solve_min_time(plant_params, target=target, intervals=160, durations_s=(1.0,))
        assert fine.time_s == pytest.approx(bounds[name]["time_s"], rel=0.01)


def test_no_swing_up_beats_the_bound(plant_params, bounds, nmpc_law):
    """Bound 2 is a lower bound: the fuzzy law and the NMPC reach the catch set later."""
    fuzzy, energy = load_swing_up(plant_params)

    def caught(t, z):
        return abs(wrap_angle(z[1])) <= CATCH.angle_rad and abs(z[3]) <= CATCH.rate_rad_s

    nmpc = nmpc_law
    nmpc.restart()
    for name, law in (("fuzzy", fuzzy), ("energy", energy), ("nmpc", nmpc)):
        traj = simulate_closed_loop(lambda t, z, law=law: law.torque(z), plant_params,
                                    HANGING, 10.0, plant_params.control_period_s, stop=caught)
        assert caught(traj.t[-1], traj.z[-1]), name
        assert np.abs(traj.applied).max() <= 3.0 + 1e-9
        print(f"{name}: catch set at {traj.t[-1]:.2f} s = "
              f"{traj.t[-1] / bounds['catch']['time_s']:.2f} x bound 2")
        assert traj.t[-1] >= bounds["catch"]["time_s"]


def test_nmpc_swing_up_on_the_model_with_noise_and_mismatch(plant_params, nmpc_law):
    """From rest and from 20 seeded starts near hanging, with the estimate's noise and the
    pendulum mass 10 % off either way: every run reaches the catch set, within the arm-rate
    limit."""
    runs = [nmpc_swing_up_run(nmpc_law, plant_params, HANGING, s, CATCH, seed=i)
            for i, s in enumerate((0.9, 1.0, 1.1))]
    rng = np.random.default_rng(STARTS_SEED)
    for i, start in enumerate(random_starts(20, STARTS_SEED)):
        runs.append(nmpc_swing_up_run(nmpc_law, plant_params, start,
                                      float(rng.choice([0.9, 1.1])), CATCH, seed=100 + i))
    times = [r.caught_s for r in runs]
    print(f"\nfrom rest (mass x0.9, 1, 1.1): {times[:3]} s; from 20 random starts: median "
          f"{np.median([t for t in times[3:] if t]):.2f} s, max "
          f"{max(t for t in times[3:] if t):.2f} s; peak arm rate "
          f"{max(r.peak_arm_rate_rad_s for r in runs):.2f} rad/s")
    assert all(t is not None for t in times)
    assert max(times[:3]) <= 0.8
    assert np.median(times[3:]) <= 1.0
    assert max(r.peak_arm_rate_rad_s for r in runs) <= 15.0
