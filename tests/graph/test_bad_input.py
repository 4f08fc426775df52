"""Bad input: configuration files, node parameters and scenarios give one clear line, a non-zero
exit, and leave no node running."""
from __future__ import annotations

import os
import subprocess

import pytest
import yaml

from interfaces.paths import CONFIG_DIR
from support.runs import FURUTA, scenario_file

UPRIGHT = [0.0, 0.05, 0.0, 0.0]


def furuta_run(tmp_path, scenario: str, ros_domain) -> subprocess.CompletedProcess:
    env = dict(os.environ, ROS_DOMAIN_ID=str(ros_domain))
    return subprocess.run([FURUTA, "run", scenario, "--out", str(tmp_path / "out")],
                          capture_output=True, text=True, timeout=180, env=env)


def one_error_line(result) -> str:
    lines = [l for l in result.stderr.splitlines() if l.strip()]
    assert result.returncode == 1, result.stderr
    assert len(lines) == 1 and "Traceback" not in result.stderr, result.stderr
    return lines[0]


def edited(tmp_path, name: str, old: str, new: str):
    text = (CONFIG_DIR / name).read_text()
    assert old in text
    path = tmp_path / name
    path.write_text(text.replace(old, new, 1))
    return path


PLANT_EDITS = {
    "missing key": ("  torque_limit_nm: 10.0", "", "missing key 'actuator.torque_limit_nm'"),
    "wrong type": ("  mass_kg: 0.098", "  mass_kg: heavy", "'pendulum.mass_kg' must be a number"),
    "out of range": ("  rate_hz: 10\n", "  rate_hz: -10\n", "'sensors.rtk.rate_hz' = -10.0 is "
                     "outside the allowed range"),
    "unknown key": ("gravity_m_s2: 9.8", "gravity_m_s2: 9.8\ngravity_z: 1", "unknown key "
                    "'gravity_z'"),
}


@pytest.mark.parametrize("case", sorted(PLANT_EDITS))
def test_bad_plant_file_stops_the_run_before_any_node(tmp_path, ros_domain, case):
    old, new, expected = PLANT_EDITS[case]
    bad = edited(tmp_path, "plant.yaml", old, new)
    scenario = scenario_file(tmp_path, "s", initial_state=UPRIGHT, duration_s=1.0,
                             parameters={"estimator": {"plant_file": str(bad)}})
    line = one_error_line(furuta_run(tmp_path, scenario, ros_domain))
    assert str(bad) in line and expected in line, line
    assert not (tmp_path / "out").exists()                  # nothing written, nothing started


def test_controller_torque_limit_above_the_actuator_is_refused(tmp_path, ros_domain):
    bad = edited(tmp_path, "tnmpc.yaml", "torque_limit_fraction: 1.0", "torque_limit_fraction: 1.2")
    scenario = scenario_file(tmp_path, "s", initial_state=UPRIGHT, duration_s=1.0,
                             parameters={"tnmpc": {"tnmpc_file": str(bad)}})
    line = one_error_line(furuta_run(tmp_path, scenario, ros_domain))
    assert str(bad) in line and "'constraints.torque_limit_fraction' = 1.2 is outside the " \
        "allowed range (0, 1]" in line, line


@pytest.mark.parametrize("values, expected", [
    ({"catch_rate_rad_s": -1.0}, "parameter 'catch_rate_rad_s' = -1.0 is outside the allowed "
                                 "range [0.0, 50.0]"),
    ({"catch_rate_radd": 1.0}, "unknown parameter 'catch_rate_radd' (known: catch_angle_rad,"),
    ({"stabilizer": "pid"}, "parameter 'stabilizer' = 'pid' is not one of tnmpc, lmpc"),
])
def test_bad_node_parameter_names_node_parameter_range_and_file(tmp_path, ros_domain, values,
                                                                expected):
    scenario = scenario_file(tmp_path, "s", initial_state=UPRIGHT, duration_s=1.0,
                             parameters={"supervisor": values})
    line = one_error_line(furuta_run(tmp_path, scenario, ros_domain))
    assert "node 'supervisor' exited at start-up" in line and expected in line, line
    assert f"(set in {scenario}, parameters.supervisor)" in line
    left = subprocess.run(["pgrep", "-f", str(tmp_path / "out")], capture_output=True, text=True)
    assert left.stdout.strip() == "", "a node of the failed run is still running"


@pytest.mark.parametrize("fields, expected", [
    ({"duration_s": None}, "'duration_s' must be a number"),
    ({"initial_state": [0.0, 7.0, 0.0, 0.0]}, "'initial_state' = [0.0, 7.0, 0.0, 0.0] is "
                                              "outside |theta1| <= 2 pi"),
    ({"initial_state": [0.0, 0.0]}, "'initial_state' must be 4 numbers"),
    ({"seed": -3}, "'seed' = -3 is outside the allowed range"),
    ({"colour": "red"}, "unknown key 'colour'"),
    ({"faults": {"sensor_drop_fraction": 2.0}}, "'faults.sensor_drop_fraction' = 2.0 is outside"),
    ({"faults": {"kills": [{"node": "plant", "time_s": 1.0}]}}, "'faults.kills[0].node' = "
                                                               "'plant' is not one of"),
    ({"fallback": "tnmpc"}, "'fallback' = 'tnmpc' must differ from the stabilizer"),
    ({"parameters": {"pilot": {}}}, "'parameters' must map node names"),
])
def test_bad_scenario_file_is_one_line_naming_the_key(tmp_path, ros_domain, fields, expected):
    scenario = scenario_file(tmp_path, "s", **fields)
    line = one_error_line(furuta_run(tmp_path, scenario, ros_domain))
    assert scenario in line and expected in line, line


def test_missing_key_and_unknown_scenario_name(tmp_path, ros_domain):
    path = tmp_path / "short.yaml"
    data = yaml.safe_load(open(scenario_file(tmp_path, "s")))
    del data["stabilizer"]
    path.write_text(yaml.safe_dump(data))
    assert "missing key 'stabilizer'" in one_error_line(furuta_run(tmp_path, str(path), ros_domain))
    line = one_error_line(furuta_run(tmp_path, "no_such_scenario", ros_domain))
    assert "unknown scenario 'no_such_scenario' (known: " in line


def test_run_prints_its_domain_and_refuses_a_bad_one(tmp_path, ros_domain):
    """A run says which domain its graph is on and how to attach; a domain ROS 2 cannot use
    is one clear line before anything starts."""
    scenario = scenario_file(tmp_path, "s", initial_state=UPRIGHT, duration_s=0.5)
    done = subprocess.run([FURUTA, "run", scenario, "--out", str(tmp_path / "ok"), "--domain",
                           str(ros_domain), "--no-report"], capture_output=True, text=True,
                          timeout=180)
    assert done.returncode == 0, done.stderr
    assert (f"graph on ROS domain {ros_domain}; to attach: ROS_DOMAIN_ID={ros_domain} "
            "ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST") in done.stdout
    assert "\r" not in done.stderr                     # no progress bar off a terminal
    for bad in ("150", "-1"):
        line = one_error_line(subprocess.run(
            [FURUTA, "run", scenario, "--out", str(tmp_path / "bad"), "--domain", bad],
            capture_output=True, text=True, timeout=60))
        assert "outside 0-101 and 215-232" in line, line
    assert not (tmp_path / "bad").exists()


def test_an_unknown_observer_is_refused_before_anything_starts(tmp_path):
    from interfaces.config import ConfigError
    from ros_ws.graph import run
    from ros_ws.graph.scenario import load_scenario

    scenario = load_scenario(scenario_file(tmp_path, "s", initial_state=UPRIGHT, duration_s=1.0))
    with pytest.raises(ConfigError, match="unknown observer 'viewer' .*foxglove"):
        run(scenario, tmp_path / "out", progress=False, observers=("viewer",))
    assert not (tmp_path / "out").exists()
