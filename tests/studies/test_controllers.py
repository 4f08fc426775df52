"""The controllers on the model, without a graph (paper sections 3–4, 6 on the model)."""
from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
import yaml

from control_nodes.ancillary_gain import scaled_plant
from control_nodes.lmpc import LinearMpc, load_lmpc_design
from control_nodes.reference import ArmOscillation
from control_nodes.swing_up import DEFAULT_SWING_UP_FILE, load_swing_up
from control_nodes.tnmpc import TubeNmpc, load_tnmpc_config
from interfaces.config import ConfigError
from interfaces.plant_model import rhs
from interfaces.plant_model import rk4_step as rk4
from interfaces.units import wrap_angle as wrap
from ros_ws.studies.closed_loop import (
    TipPush,
    count_swings,
    in_zone,
    push_test,
    simulate_closed_loop,
)
from ros_ws.studies.tube_montecarlo import MISMATCH, tube_monte_carlo

HANGING = [0.0, math.pi, 0.0, 0.0]
CATCHABLE_RATE_RAD_S = 3.0     # pendulum speed at entry to the zone the stabiliser can catch


@pytest.fixture(scope="module")
def true_plant(plant_params):
    """Model mismatch: the pendulum mass at the upper edge of the T-NMPC's assumed box, +20 %
    friction (outside what W_e accounts for)."""
    p = plant_params
    heaviest = load_tnmpc_config(p).grid.pendulum_mass_scale[1]
    return scaled_plant(p.with_friction(1.2 * p.arm.viscous_friction_nms,
                                        1.2 * p.pendulum.viscous_friction_nms), heaviest)


@pytest.fixture(scope="module")
def tnmpc(plant_params):
    return TubeNmpc(plant_params, load_tnmpc_config(plant_params))


@pytest.fixture(scope="module")
def lmpc(plant_params):
    return LinearMpc(plant_params, load_lmpc_design(plant_params))


# ---- swing-up ------------------------------------------------------------------------------

def swing_up(controller, plant):
    """Until the bar is in the zone |θ1| ≤ π/6 slowly enough to be caught."""
    return simulate_closed_loop(
        lambda t, z: controller.torque(z), plant, HANGING, 15.0, 0.01,
        stop=lambda t, z: in_zone(z) and abs(z[3]) < CATCHABLE_RATE_RAD_S)


def test_fuzzy_table_keeps_table_2_and_rejects_edits(tmp_path, plant_params):
    fuzzy, _ = load_swing_up(plant_params)
    assert fuzzy.table.rules["P"][:3] == ["NS", "Z", "NB"]
    assert fuzzy.table.rules["Z"][3] == "N"
    assert fuzzy.table.rules["N"][4:] == ["PB", "Z", "PS"]
    data = yaml.safe_load(DEFAULT_SWING_UP_FILE.read_text())
    data["fuzzy"]["rules"]["P"][0] = "PB"          # change a Table 2 cell
    path = tmp_path / "swing_up.yaml"
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError, match=r"must keep Table 2's rule \(P, NA\) -> NS"):
        load_swing_up(plant_params, path)


def test_fuzzy_output_stays_within_its_limit(plant_params):
    fuzzy, _ = load_swing_up(plant_params)
    rng = np.random.default_rng(0)
    for z in rng.uniform([-5, -10, -20, -30], [5, 10, 20, 30], (2000, 4)):
        assert abs(fuzzy.torque(z)) <= 3.0 + 1e-12


@pytest.mark.parametrize("which", ["fuzzy", "energy"])
def test_swing_up_reaches_the_zone_fast_and_catchable(plant_params, true_plant, which):
    fuzzy, energy = load_swing_up(plant_params)
    controller = fuzzy if which == "fuzzy" else energy
    for plant, label, limit_s, max_swings in ((plant_params, "model", 2.5, 2),
                                              (true_plant, "mismatched plant", 3.0, 3)):
        traj = swing_up(controller, plant)
        z = traj.z[-1]
        assert in_zone(z) and abs(z[3]) < CATCHABLE_RATE_RAD_S, f"{which} failed on {label}"
        assert np.abs(traj.applied).max() <= 3.0 + 1e-12
        swings = count_swings(traj.z[:, 1])
        print(f"\n{which} on the {label}: catchable in the zone after {traj.t[-1]:.2f} s, "
              f"{swings} swing reversals, rate {z[3]:+.2f} rad/s, arm {z[2]:+.1f} rad/s "
              f"(paper: 7.5 s, ~4 oscillations)")
        assert traj.t[-1] < limit_s and swings <= max_swings
        if which == "fuzzy":
            assert abs(z[2]) < 5.0          # the arm slow enough for the stabiliser


# ---- LMPC ----------------------------------------------------------------------------------

def test_the_two_output_lmpc_is_stable_at_40_ms_only(plant_params):
    """The labelled extra (one incremental MPC on both outputs): stable at its 40 ms, not at
    the T-NMPC's 10 ms with N = 10."""
    from dataclasses import replace

    from interfaces.paths import LMPC_TWO_OUTPUT_FILE

    design = load_lmpc_design(plant_params, LMPC_TWO_OUTPUT_FILE)
    eig = np.abs(LinearMpc(plant_params, design).gains.closed_loop_eigenvalues())
    print(f"\ntwo-output LMPC at {design.sample_time_s} s: |eig| = {np.round(np.sort(eig), 4)}")
    assert design.structure == "two_output" and eig.max() < 1.0
    fast = replace(design, sample_time_s=0.01)
    assert np.abs(LinearMpc(plant_params, fast).gains.closed_loop_eigenvalues()).max() > 1.0


# ---- T-NMPC pieces -------------------------------------------------------------------------

def test_tracking_reference_is_dynamically_feasible(plant_params):
    ref = ArmOscillation(plant_params)
    t = np.linspace(0.0, 4.0, 801)
    z, u = ref.at(t)
    dz = np.gradient(z, t, axis=0)
    f = np.array([rhs(zi, ui, plant_params) for zi, ui in zip(z, u)])
    assert np.abs(f - dz)[2:-2].max() < 1e-3
    assert np.degrees(np.abs(z[:, 0]).max()) == pytest.approx(30.0)
    assert 0.5 < np.degrees(np.abs(z[:, 1]).max()) < 2.5    # the bar must lean to follow
    assert np.abs(u).max() > 0.01                           # and u_ff is not the trivial 0


def test_every_applied_gain_is_stable_at_its_cells_vertices(tnmpc):
    """Beyond (15) (tests/test_certificate.py): each applied closed loop is Schur stable."""
    for theta1 in np.linspace(0.0, tnmpc.ancillary.grid.pendulum_angle_rad[-1], 31):
        gain = tnmpc.ancillary.gain(theta1)
        for acl in tnmpc.ancillary.closed_loops(gain, theta1):
            assert np.abs(np.linalg.eigvals(acl)).max() < 1.0


def test_compiled_tube_matches_the_numpy_zonotopes(tnmpc):
    from control_nodes.tube import casadi_tube

    d = tnmpc.config.nmpc
    fn = casadi_tube(tnmpc.ancillary, tnmpc.tube, d.constrained_states, d.horizon)
    for theta1 in (0.0, 0.12, -0.25, 0.3, 0.52, -0.7, 0.9):
        gain = tnmpc.ancillary.gain(theta1)
        ref = tnmpc.tube.propagate(tnmpc.ancillary.closed_loops(gain, theta1), gain,
                                   d.horizon)
        k, half, k_margin, u_upper, _ = fn(theta1)
        np.testing.assert_allclose(np.array(k).ravel(), gain, rtol=1e-12)
        np.testing.assert_allclose(np.array(half).T, ref.half_widths, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(np.array(u_upper).ravel(), ref.input_upper_nm[:-1], rtol=1e-9)


def test_tube_grows_from_zero_and_stays_bounded(tnmpc):
    gain = tnmpc.ancillary.gain(0.0)
    bounds = tnmpc.tube.propagate(tnmpc.ancillary.closed_loops(gain, 0.0), gain, 400)
    half = bounds.half_widths
    assert np.all(half[0] == 0.0) and np.all(np.diff(half, axis=0) >= -1e-15)
    assert np.all(np.isfinite(half[-1])) and half[-1][2] < 10.0


def test_terminal_ingredients_stabilise_at_n20(plant_params):
    """From 0.3 rad at N = 20 with arm-heavy weights (Q̄ = diag(5, 200, 0.5, 5), R̄ = 1 on
    (u/u_max)²), without a terminal set: P = Q does not stabilise, the LQR cost-to-go does.
    With the terminal set Z̄_N either weight does (the set is what makes the horizon long
    enough). The shipped weights, lighter on the arm, are stabilised by either terminal
    weight; the ingredients are what keeps any weights safe."""
    from dataclasses import replace

    cfg = load_tnmpc_config(plant_params)
    heavy = replace(cfg.nmpc, state_weights=(5.0, 200.0, 0.5, 5.0),
                    input_weight=1.0 / plant_params.torque_limit_nm ** 2)
    results = {}
    for terminal, terminal_set in itertools.product(("stage", "lqr"), (False, True)):
        c = TubeNmpc(plant_params, replace(cfg, nmpc=replace(heavy, terminal=terminal),
                                           terminal_set=terminal_set), compiled=False)
        c.reset(0.0, np.array([0.0, 0.3, 0.0, 0.0]))
        traj = simulate_closed_loop(lambda t, z, c=c: c.step(t, z).u, plant_params,
                                    [0.0, 0.3, 0.0, 0.0], 4.0, 0.01)
        results[terminal, terminal_set] = np.abs(traj.z[-1, 1])
    assert results["stage", False] > 0.3
    assert results["lqr", False] < 0.01
    assert results["stage", True] < 0.01 and results["lqr", True] < 0.01


# ---- closed loop with model mismatch -------------------------------------------------------

def test_tnmpc_and_lmpc_stabilise_from_0_3_rad(tnmpc, lmpc, true_plant):
    """Both bring the pendulum up from 0.3 rad; the T-NMPC the whole state within 10 s (its
    light arm weights bring the arm back over seconds), the cascade LMPC the pendulum (its arm
    loop is slow: the arm settles over tens of seconds)."""
    z0 = [0.0, 0.3, 0.0, 0.0]
    tnmpc.reset(0.0, np.array(z0))
    a = simulate_closed_loop(lambda t, z: tnmpc.step(t, z).u, true_plant, z0, 10.0, 0.01)
    lmpc.reset()
    b = simulate_closed_loop(lambda t, z: lmpc.torque(t, z), true_plant, z0, 8.0, 0.01)
    assert np.abs(a.z[-1]).max() < 0.01
    assert abs(b.z[-1, 1]) < 0.05 and abs(b.z[-1, 3]) < 0.1


def test_tnmpc_tracks_the_oscillating_arm_reference(plant_params, true_plant):
    ref = ArmOscillation(plant_params)
    c = TubeNmpc(plant_params, load_tnmpc_config(plant_params), ref)
    z0 = ref.at(0.0)[0][0]
    c.reset(0.0, z0)
    traj = simulate_closed_loop(lambda t, z: c.step(t, z).u, true_plant, z0, 12.0, 0.01)
    e_theta1_deg = np.degrees(np.abs(traj.z[:, 1]).max())
    rate_deg_s = np.degrees(np.abs(traj.z[:, 3]).max())
    arm_err_deg = np.degrees(np.abs(traj.z[:, 0] - ref.at(traj.t)[0][:, 0]).max())
    print(f"\ntracking: max |theta1| {e_theta1_deg:.2f} deg, max |dtheta1| {rate_deg_s:.2f} deg/s, "
          f"max arm error {arm_err_deg:.2f} deg (paper: <= 2.5 deg, ~5 deg/s)")
    assert e_theta1_deg <= 2.5 and rate_deg_s <= 5.0 and arm_err_deg < 2.0


def test_the_tnmpc_keeps_the_constraints_where_the_paper_baseline_does_not(tnmpc, lmpc,
                                                                            plant_params):
    """Paper 6.2 on the model, with the paper's cascade LMPC at the T-NMPC's sample time: at the
    campaign's push both keep the bar; at 1.1 N the cascade drives the arm past its rate limit
    while the T-NMPC recovers within every constraint (`furuta study margins` has the whole
    curves). Recovered: the whole state back within 0.1 10 s after the push."""
    limit = tnmpc.config.state_limits[2]
    for force in (plant_params.push_force_n, 1.1):
        tnmpc.reset(0.0, np.zeros(4))
        traj, ours = push_test(lambda t, z: tnmpc.step(t, z).u, plant_params, force,
                               duration_s=15.0)
        lmpc.reset()
        base_traj, base = push_test(lambda t, z: lmpc.torque(t, z), plant_params, force,
                                    duration_s=15.0)
        over = int(np.count_nonzero(np.abs(base_traj.z[:, 2]) > limit))
        print(f"\npush {force} N: max|e_theta1| T-NMPC {ours.max_abs_e_theta1_rad:.3f} vs LMPC "
              f"{base.max_abs_e_theta1_rad:.3f} rad; LMPC arm-rate samples over the limit {over}")
        assert ours.recovered and np.abs(traj.z[:, 2]).max() <= limit
        if force == plant_params.push_force_n:
            assert base.recovered or np.abs(base_traj.z[-1, 1]) < 0.05   # the bar kept
    assert over > 0


def test_the_cascade_lmpc_is_stable_at_10_ms_and_needs_its_arm_damping(plant_params):
    from control_nodes.lmpc import cascade_spectral_radius, lmpc_gains

    design = load_lmpc_design(plant_params)
    assert design.structure == "cascade" and design.sample_time_s == 0.01
    assert (design.horizon, design.gamma) == (10, 0.8)            # the paper's
    gains = lmpc_gains(plant_params, design)
    assert cascade_spectral_radius(gains, design.arm_gain_nm_per_rad,
                                   design.arm_damping_nms) < 1.0
    # a proportional arm loop alone (the paper's Fig. 8) does not stabilise it
    for kp in np.concatenate([-np.logspace(-3, 1, 25), np.logspace(-3, 1, 25)]):
        assert cascade_spectral_radius(gains, kp, 0.0) >= 1.0 - 1e-9


def test_tube_monte_carlo_keeps_the_constraints(tnmpc, plant_params):
    runs = 200
    result = tube_monte_carlo(tnmpc, plant_params, runs, seed=2026)
    print(f"\ntube Monte Carlo: {result.runs} runs, {result.violations} with a constraint "
          f"violated, {result.active} with the tightened torque bound reached, "
          f"{result.recentres} re-centres, worst {result.worst}")
    assert result.runs == runs and result.violations == 0
    assert result.active >= runs // 4          # the bounds were really in play
    # recursive feasibility with the terminal set, measured: most runs start feasible (the
    # others start where Z̄_N is out of reach in N steps) and none of those needs the slack later
    assert result.feasible_at_start >= 0.8 * runs and result.feasibility_lost == 0


def test_under_the_true_mismatch_the_tube_keeps_the_constraints_and_its_absence_does_not(
        tnmpc, plant_params):
    """No draw from W: mass, inertia and friction changed, the estimator's own estimate from
    the sensors on that plant, the command delay and the campaign's push (the Monte Carlo's
    mismatch level). The T-NMPC keeps every constraint; the same nominal controller without
    its tube, on the same runs, does not (it asks the actuator for more than it has)."""
    runs = 20
    tubed = tube_monte_carlo(tnmpc, plant_params, runs, seed=2026, w_scale=MISMATCH)
    bare = TubeNmpc(plant_params, load_tnmpc_config(plant_params), tube=False)
    untubed = tube_monte_carlo(bare, plant_params, runs, seed=2026, w_scale=MISMATCH)
    print(f"\nthe true mismatch, {runs} runs: {tubed.violations} with a violation with the tube, "
          f"{untubed.violations} without; worst {tubed.worst} / {untubed.worst}")
    assert tubed.runs == untubed.runs == runs
    assert tubed.violations == 0 and tubed.active >= runs // 4
    assert untubed.violations > 0


def test_the_applied_gains_rate_bound_matches_the_linearisation_and_exceeds_1_in_the_region(
        tnmpc, plant_params):
    """At rest on the nominal pendulum, the rate bound of the T-NMPC's own ancillary law is the
    spectral radius of its closed loop on the discretised linearisation (a second path: the
    continuous linearisation and its matrix exponential, not the RK4 flow's Jacobians); over
    the region the T-NMPC is in charge of it exceeds 1 (docs/design.md states it): no norm
    makes that law contract there."""
    from control_nodes.certificate_limit import (
        JacobianGrid,
        applied_gain_rates,
        in_charge_grid,
        jacobians,
    )
    from control_nodes.linear import discretize
    from control_nodes.tnmpc import CertifiedRegion
    from interfaces.plant_model import linearize

    ts, gain = tnmpc.ts, tnmpc.ancillary.gain
    rest = JacobianGrid(0.0, 0.0, 0.0, 0.0, 0.0, (1, 1, 1, 1))
    at_rest = applied_gain_rates(jacobians(plant_params, rest, ts, True), rest.points(), gain)
    ad, bd = discretize(*linearize(plant_params), ts)
    expected = np.abs(np.linalg.eigvals(ad + bd @ gain(0.0)[None, :])).max()
    assert at_rest[0] == pytest.approx(expected, abs=1e-6)
    region = in_charge_grid(CertifiedRegion.of(tnmpc.config), plant_params.torque_limit_nm)
    rates = applied_gain_rates(jacobians(plant_params, region, ts, True), region.points(), gain)
    print(f"\napplied gains: rate bound {at_rest[0]:.4f} at rest, {rates.max():.4f} over the "
          "region")
    assert rates.max() > 1.0


def test_the_model_estimate_errs_as_the_graphs_estimator_does(tnmpc, plant_params):
    """The Monte Carlo's estimate on the model (the rig's sensor models and the estimator,
    no graph) is not the truth, and errs as much as the estimator in the graph: its 99th
    percentile inside the box `furuta study estimate-error` measured in graph runs and wrote
    in the rig file, through the 6.2 push."""
    from ros_ws.studies.closed_loop import TipPush
    from ros_ws.studies.model_estimate import ModelEstimate

    p, errors, acting = plant_params, [], [0.0]
    estimate = ModelEstimate(p, p, seed=5)
    z0 = np.array([0.0, 0.1, 0.0, 0.0])
    tnmpc.reset(0.0, z0)

    def law(t, z):
        x_hat = estimate(int(round(t / tnmpc.ts)), z, acting[0])
        errors.append(np.abs(x_hat - z))
        out = tnmpc.step(t, x_hat)
        acting[0] = min(max(out.u, -p.torque_limit_nm), p.torque_limit_nm)
        return out.u

    simulate_closed_loop(law, p, z0, 6.0, tnmpc.ts,
                         pushes=[TipPush(3.0, p.push_duration_s, p.push_force_n)],
                         command_delay_s=p.lockstep_command_delay_s)
    settled = np.array(errors[20:])               # the graph's study skips its first 0.2 s
    box = np.array(p.estimate_error_half_widths)
    p99 = np.percentile(settled, 99, axis=0)
    print(f"\nmodel estimate error: p99 {p99}, max {settled.max(axis=0)}, box {box}")
    assert np.all(p99 <= box)
    assert np.all(settled.max(axis=0) >= box / 20)


def test_the_terminal_set_is_invariant_and_admissible_under_the_terminal_law(tnmpc,
                                                                            plant_params):
    """Z̄_N's defining property, checked far beyond the step at which the algorithm stopped
    looking: from points on its boundary (every direction's farthest point, found by LP), the
    terminal LQR law on the linearisation stays in Z̄_N and inside the T_∞-tightened bounds
    for 2000 steps."""
    from scipy.optimize import linprog

    from control_nodes.linear import discretize
    from control_nodes.rti import terminal_lqr
    from interfaces.plant_model import linearize

    terminal = tnmpc.terminal_set
    assert terminal is not None and 0 < terminal.determined_at_step < 1000
    _, k = terminal_lqr(plant_params, tnmpc.design)
    ad, bd = discretize(*linearize(plant_params), tnmpc.ts)
    a_cl = ad - bd @ k
    cfg, sets = tnmpc.config, tnmpc.sets
    states = list(tnmpc.design.constrained_states)
    z_bound = (cfg.state_limits - sets.d_half - cfg.estimate_half - sets.limit_half)[states]
    u_bound = cfg.torque_limit_nm - sets.v_nm - sets.limit_input_margin_nm
    h, b = terminal.rows, terminal.bounds
    rng = np.random.default_rng(3)
    for direction in rng.normal(size=(40, 4)):
        res = linprog(-direction, A_ub=np.vstack([h, -h]), b_ub=np.concatenate([b, b]),
                      bounds=[(None, None)] * 4, method="highs")
        x = res.x
        for _ in range(2000):
            assert terminal.contains(x, tol=1e-7)
            assert np.all(np.abs(x[states]) <= z_bound + 1e-7)
            assert abs(float((k @ x)[0])) <= u_bound + 1e-7
            x = a_cl @ x


def test_a_run_of_the_monte_carlo_is_a_function_of_its_seed_and_index(tnmpc, plant_params):
    """Whichever worker runs it, in whatever order (the distributed study relies on this)."""
    from ros_ws.studies.tube_montecarlo import tube_run

    a = tube_run(tnmpc, plant_params, 7, 5)
    tube_run(tnmpc, plant_params, 7, 2)
    assert tube_run(tnmpc, plant_params, 7, 5) == a


def test_without_tightening_the_same_runs_violate(plant_params):
    c = TubeNmpc(plant_params, load_tnmpc_config(plant_params), tightening=False)
    result = tube_monte_carlo(c, plant_params, 40, seed=1)
    assert result.violations > 0


def test_a_failed_qp_keeps_the_bar_up_with_the_shifted_plan(plant_params, monkeypatch):
    """Five QPs in a row fail (injected) right after a push: the shifted plan of the last
    solved QP carries the controller through, it never reports itself failed, and the bar stays
    up."""
    c = TubeNmpc(plant_params, load_tnmpc_config(plant_params))
    solved = c.rti._qp_ok
    failing = {"from": 3.05, "count": 5}
    calls = {"t": 0.0}

    def qp_ok(y, tol=1e-6):
        if failing["from"] <= calls["t"] < failing["from"] + failing["count"] * c.ts - 1e-9:
            return None
        return solved(y, tol)

    monkeypatch.setattr(c.rti, "_qp_ok", qp_ok)
    steps = []

    def law(t, z):
        calls["t"] = t
        out = c.step(t, z)
        steps.append(out)
        return out.u

    c.reset(0.0, np.zeros(4))
    traj = simulate_closed_loop(law, plant_params, [0.0] * 4, 13.0, c.ts,      # the arm back
                                pushes=[TipPush(3.0, 0.1, plant_params.push_force_n)])
    assert sum(not s.success for s in steps) == failing["count"]
    assert all(s.plan_ok for s in steps)
    assert np.abs(traj.z[:, 1]).max() < 0.3 and np.abs(traj.z[-1]).max() < 0.01
    assert np.abs(traj.u).max() <= plant_params.torque_limit_nm


def test_the_qp_with_a_few_terminal_rows_gives_the_full_qps_torque(plant_params):
    """The T-NMPC's QP carries 16 of the terminal set's ~150 rows and falls back to the full
    QP when its solution misses one (control_nodes.rti.TerminalWorkingSet). At every sample of
    runs where the terminal set binds (from 0.3 and 0.45 rad, and a push), the full QP is
    solved afresh on the same data: its solution, and so the torque, is the same."""
    c = TubeNmpc(plant_params, load_tnmpc_config(plant_params))
    work = c.rti.working_set
    assert work is not None and len(c.terminal_set.rows) > work.size
    y = c.rti.qp.outputs["x"]
    worst, samples = 0.0, 0

    def law(t, z):
        nonlocal worst, samples
        out = c.feedback(t, z)
        if out.success:
            used = y.copy()
            c.rti.full_qp()                  # the full QP, on the same data, into y
            assert c.rti._qp_ok(y) is not None
            worst = max(worst, float(np.abs(y - used).max()))
            samples += 1
        c.prepare(t + c.ts)
        return out.u

    for theta1 in (0.3, 0.45):
        c.reset(0.0, np.array([0.0, theta1, 0.0, 0.0]))
        simulate_closed_loop(law, plant_params, [0.0, theta1, 0.0, 0.0], 3.0, c.ts,
                             pushes=[TipPush(1.5, 0.1, plant_params.push_force_n)])
    assert samples >= 590
    assert work.full_solves >= 1                # the terminal set bound, and was caught
    assert work.full_solves < samples / 10      # most samples needed the few rows only
    assert worst <= 1e-6, f"the few-row QP's solution differs from the full QP's by {worst}"


def test_a_diverged_guess_is_rolled_out_afresh_and_the_node_keeps_answering(plant_params):
    """A guess blown up to 1e112 (as a shadow-mode pass at speed once did in the graph): the
    QP it leads to has crossed bounds, which the solver refuses; that is a failed QP, not an
    error, and the next preparation rolls the guess out afresh, so the torques stay finite
    and the bar is balanced again."""
    c = TubeNmpc(plant_params, load_tnmpc_config(plant_params))
    z = np.array([0.0, 0.1, 0.0, 0.0])
    c.reset(0.0, z)
    c.rti.x[:] = 1e112
    c.rti.prepare(*c.reference.horizon(0.0, c.ts, c.horizon))     # a QP from the bad guess
    out = c.feedback(0.0, z)
    assert not out.success and math.isfinite(out.u)
    before = c.guess_restarts
    c.prepare(c.ts)
    assert c.guess_restarts == before + 1
    t, torques = c.ts, []
    for _ in range(100):
        out = c.step(t, z)
        torques.append(out.u)
        z = np.asarray(rk4(z, out.u, c.ts, plant_params))
        t += c.ts
    assert np.all(np.isfinite(torques)) and abs(z[1]) < 0.05


def _converged_plan(plant_params, t: float, z: np.ndarray, iterations: int = 80) -> float:
    """The NMPC's own answer at z: RTI iterated to its fixed point at a state held still
    (the upright reference does not change with time, so every shifted problem is the same)."""
    c = TubeNmpc(plant_params, load_tnmpc_config(plant_params))
    c.reset(t, z)
    for _ in range(iterations):
        c.shadow(t, z)
        plan = c.planned_inputs()
        c.prepare(t)
    return plan


def test_the_first_torque_after_a_hand_over_comes_from_a_warm_plan(plant_params):
    """Shadow mode: while the fuzzy swing-up is in charge the T-NMPC iterates on the live state,
    so the plan of its first step after the hand-over is within 0.5 N*m of the NMPC's converged
    plan there after its first torque, and closer than a restart from a rollout (as before
    shadow mode) in its first torque and over the whole horizon. (The first torque, one
    Gauss-Newton step from the hand-over state with the light input weight, is the one the
    single step leaves furthest off.)"""
    from control_nodes.supervisor import SupervisorSettings
    from control_nodes.swing_up import load_swing_up_laws
    from control_nodes.tnmpc import CertifiedRegion

    zone = CertifiedRegion.of(load_tnmpc_config(plant_params)).resolve(SupervisorSettings())
    _, _, fuzzy = load_swing_up_laws(plant_params)
    c = TubeNmpc(plant_params, load_tnmpc_config(plant_params))
    c.reset(0.0, np.array(HANGING))

    def law(t, z):
        c.shadow(t, z)
        c.prepare(t + c.ts)
        return fuzzy.torque(z)

    def caught(t, z):
        return abs(wrap(z[1])) <= zone.catch_angle_rad and abs(z[3]) <= zone.catch_rate_rad_s

    traj = simulate_closed_loop(law, plant_params, HANGING, 15.0, c.ts, stop=caught)
    t_h, z_h = traj.t[-1], traj.z[-1].copy()
    z_h[1] = wrap(z_h[1])
    assert caught(t_h, z_h)
    c.feedback(t_h, z_h)
    warm = c.planned_inputs()
    cold_ctrl = TubeNmpc(plant_params, load_tnmpc_config(plant_params))
    cold_ctrl.reset(t_h, z_h)
    cold_ctrl.feedback(t_h, z_h)
    cold = cold_ctrl.planned_inputs()
    converged = _converged_plan(plant_params, t_h, z_h)
    off_warm, off_cold = np.abs(warm - converged).max(), np.abs(cold - converged).max()
    print(f"\nhand-over at t = {t_h:.2f} s, z = {np.round(z_h, 3)}: first plan off the "
          f"converged one by {off_warm:.3f} N*m warm, {off_cold:.3f} N*m cold; first torque "
          f"{warm[0]:.3f} warm, {cold[0]:.3f} cold, {converged[0]:.3f} converged")
    assert np.abs(warm[1:] - converged[1:]).max() <= 0.5
    assert abs(warm[0] - converged[0]) < abs(cold[0] - converged[0])
    assert off_warm < off_cold
