"""The push limit (ros_ws.studies.push_limit): a plan it finds keeps the margins' constraints on
the margins' own simulator (not the CasADi model the plan was made on), and a push far beyond
what the arm can answer gets none."""
from __future__ import annotations

import numpy as np

from control_nodes.reference import ArmOscillation
from interfaces.paths import PLANT_FILE
from interfaces.plant_params import load_plant_params
from interfaces.units import wrap_angle
from ros_ws.studies.closed_loop import TipPush, simulate_closed_loop
from ros_ws.studies.push_limit import SUBSTEPS, Limits, PushCase, plan
from ros_ws.studies.push_margins import PUSH_AT_S, SETTLED_THETA1_RAD


def test_a_plan_keeps_every_constraint_on_the_margins_simulator():
    """Every sample of the plan, stepped by the margins' simulator from the plan's state with
    the plan's input (and the push while it lasts), lands on the plan's next state; the plan's
    states keep every limit and settle; so the plan is one for the simulated plant."""
    plant = load_plant_params(PLANT_FILE)
    limits = Limits.of(plant)
    reference = ArmOscillation(plant)
    case = PushCase(-1.5, 0.25)
    found = plan(plant, case, limits, reference=reference)
    assert found is not None
    ts = limits.sample_time_s
    start = PUSH_AT_S + case.phase * reference.period_s
    pushed = int(round(plant.push_duration_s / ts))
    worst = 0.0
    for k, u in enumerate(found.inputs):
        pushes = [TipPush(0.0, ts, case.force_n)] if k < pushed else []
        step = simulate_closed_loop(lambda t, z, u=u: u, plant, found.states[k], ts, ts,
                                    substeps=SUBSTEPS, pushes=pushes)
        worst = max(worst, float(np.abs(step.z[-1] - found.states[k + 1]).max()))
    assert worst < 1e-6, worst
    z_ref = reference.at(start + ts * np.arange(len(found.states)))[0]
    e_theta1 = wrap_angle(found.states[:, 1] - z_ref[:, 1])
    assert np.abs(found.states[:, 2]).max() <= limits.arm_rate_rad_s + 1e-6
    assert np.abs(found.inputs).max() <= limits.torque_nm + 1e-6
    assert np.abs(e_theta1).max() <= limits.release_rad + 1e-6
    assert np.abs(found.states[:, 3]).max() <= limits.release_rate_rad_s + 1e-6
    assert abs(e_theta1[-1]) <= SETTLED_THETA1_RAD + 1e-6
    # the push is hard enough for the arm-rate limit to bind: the plan uses it
    assert np.abs(found.states[:, 2]).max() > 0.9 * limits.arm_rate_rad_s


def test_a_push_far_beyond_the_arm_gets_no_plan():
    """10 N, five times the study's limit, gets "none": over a 1 s run, which IPOPT settles in
    about a second (the study's 7 s run takes it ten)."""
    plant = load_plant_params(PLANT_FILE)
    assert plan(plant, PushCase(10.0, 0.0), Limits.of(plant), run_s=1.0) is None
