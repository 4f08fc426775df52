"""The T-NMPC's certificate, re-checked from its data as ``furuta certify --json`` writes it:
condition (15) for every gain the controller applies, at every vertex of the cell it is applied
in, and the supervisor's zone inside the certified region."""
from __future__ import annotations

import copy
import json
import math
import subprocess
import sys

import numpy as np
import pytest
from rclpy.parameter import Parameter

from control_nodes.ancillary_gain import condition_15_margin, linear_model
from control_nodes.certificate import applied_gain_margins, check
from control_nodes.supervisor import SupervisorSettings
from control_nodes.tnmpc import TubeNmpc, load_tnmpc_config
from interfaces.config import ConfigError
from interfaces.paths import rig_file


@pytest.fixture(scope="module", params=["paper", "qube_servo2"])
def record(tmp_path_factory, request):
    """The certificate of each shipped rig: the same checks hold for the second rig's LMI and
    tube, built from its file alone."""
    path = tmp_path_factory.mktemp("cert") / "certificate.json"
    done = subprocess.run([sys.executable, "-m", "ros_ws.cli", "model", "certify", "--json",
                           str(path),
                           "--plant", request.param],
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stdout + done.stderr
    data = json.loads(path.read_text())
    data["_plant_file"] = str(rig_file(request.param))     # (not in the file: the test's note)
    return data


def test_condition_15_holds_for_every_applied_gain(record):
    margins = applied_gain_margins(record)
    grid = record["scheduling_grid_theta1_abs_rad"]
    # sampled finely over the whole range the controller interpolates over
    thetas = sorted({m[0] for m in margins})
    assert thetas[0] == grid[0] and thetas[-1] == grid[-1]
    assert max(np.diff(thetas)) <= (grid[1] - grid[0]) / 10
    assert min(m[2] for m in margins) >= 0.0
    assert check(record) == []


def test_the_certificate_has_what_a_reader_needs(record):
    count = len(record["vertices"])
    assert np.array(record["A"]).shape == (count, 4, 4)
    assert np.array(record["B"]).shape == (count, 4, 1)
    assert np.array(record["P"]).shape == (4, 4)
    assert set(record["region"]) >= {"theta1_abs_rad", "dtheta0_abs_rad_s", "mass_scale"}
    assert record["release_theta1_abs_rad"] <= record["region"]["theta1_abs_rad"][1]


def test_the_check_is_not_vacuous(record):
    """A gain that is not certified, or P of another design, is caught."""
    bad = copy.deepcopy(record)
    bad["applied_gains"][len(bad["applied_gains"]) // 2]["gain"] = \
        (1.6 * np.array(bad["applied_gains"][0]["gain"])).tolist()
    assert any("(15) fails" in p for p in check(bad))
    other = copy.deepcopy(record)
    other["P"] = (np.array(record["P"]) * np.diag([1.0, 1.0, 1.0, 0.5])).tolist()
    assert any("(15) fails" in p for p in check(other))


def test_a_p_that_is_not_positive_definite_is_refused(record):
    """(15) with an indefinite or negative definite P bounds nothing (a negative definite P
    with expanding closed loops can satisfy it): the check refuses P itself."""
    p = np.array(record["P"])
    values, vectors = np.linalg.eigh(p)
    for flipped in (-p, p - 2.0 * values[0] * np.outer(vectors[:, 0], vectors[:, 0])):
        bad = copy.deepcopy(record)
        bad["P"] = flipped.tolist()
        assert any("not positive definite" in x for x in check(bad))
    assert not any("positive definite" in x for x in check(record))


def test_a_wider_catch_zone_than_the_certificate_covers_is_refused(record, ros_context,
                                                                   tmp_path):
    region = record["region"]
    wider = copy.deepcopy(record)
    wider["catch_zone"]["theta1_abs_rad"] = region["theta1_abs_rad"][1] + 0.05
    assert any("must not exceed the certified" in p for p in check(wider))
    wider = copy.deepcopy(record)
    wider["release_theta1_abs_rad"] = region["theta1_abs_rad"][1] + 0.05
    assert check(wider)
    faster = copy.deepcopy(record)
    faster["catch_zone"]["dtheta1_abs_rad_s"] = region["dtheta1_abs_rad_s"][1] + 1.0
    assert any("exceeds the certified" in p for p in check(faster))
    faster = copy.deepcopy(record)
    faster["release_dtheta1_abs_rad_s"] = region["dtheta1_abs_rad_s"][1] + 1.0
    assert any("release rate" in p for p in check(faster))
    # and the supervisor node will not start with such a zone
    from control_nodes.ros.supervisor_node import SupervisorNode

    beyond = region["theta1_abs_rad"][1] + 0.05
    with pytest.raises(ConfigError, match="must not exceed the certified"):
        SupervisorNode(context=ros_context, parameter_overrides=[
            Parameter("plant_file", value=record["_plant_file"]),
            Parameter("release_angle_rad", value=beyond)])
    with pytest.raises(ConfigError, match="release rate"):
        SupervisorNode(context=ros_context, parameter_overrides=[
            Parameter("plant_file", value=record["_plant_file"]),
            Parameter("release_rate_rad_s", value=region["dtheta1_abs_rad_s"][1] + 1.0)])


def test_the_supervisor_defaults_lie_inside_the_region(record):
    s = SupervisorSettings()
    # the catch rate too is the region's own bound unless set
    assert math.isnan(s.catch_rate_rad_s)
    assert record["catch_zone"] == {"theta1_abs_rad": s.catch_angle_rad,
                                    "dtheta1_abs_rad_s": record["region"]["dtheta1_abs_rad_s"][1]}
    assert record["release_theta1_abs_rad"] == s.release_angle_rad
    # the release rate is the certified region's own bound unless set
    assert math.isnan(s.release_rate_rad_s)
    assert record["release_dtheta1_abs_rad_s"] == record["region"]["dtheta1_abs_rad_s"][1]


def test_the_true_linearisation_between_vertices_keeps_condition_15(plant_params):
    """Measured, not proven (the proof covers the polytope of vertex models): the applied gain
    against the linearisation at the sampled angle and mass itself."""
    cfg = load_tnmpc_config(plant_params)
    c = TubeNmpc(plant_params, cfg, compiled=False)
    lo, hi = cfg.grid.pendulum_mass_scale
    worst = math.inf
    for theta1 in np.linspace(0.0, cfg.grid.pendulum_angle_rad[-1], 41):
        gain = c.ancillary.gain(theta1)
        for mass in np.linspace(lo, hi, 5):
            a, b = linear_model(plant_params, theta1, mass, cfg.nmpc.sample_time_s)
            worst = min(worst, condition_15_margin(c.ancillary.p, a, b, gain, cfg.q_lqr,
                                                   float(cfg.r_lqr[0, 0])))
    assert worst >= 0.0


def test_the_output_stays_inside_the_actuator_limit_for_any_error(plant_params):
    """u = ū + sat_V(K e): whatever the error, the torque is within the limit before any final
    clip (which is counted, and never acts)."""
    cfg = load_tnmpc_config(plant_params)
    c = TubeNmpc(plant_params, cfg, compiled=False)
    rng = np.random.default_rng(3)
    c.reset(0.0, np.zeros(4))
    for k in range(60):
        z = rng.uniform([-1, -0.7, -15, -6], [1, 0.7, 15, 6])
        out = c.step(k * c.ts, z)
        assert abs(out.u) <= cfg.torque_limit_nm + 1e-9
    assert c.actuator_clips == 0
