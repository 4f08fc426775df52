"""`furuta identify` on the identification run of the QUBE: from a rig whose damping and
pendulum were changed it recovers the changes, from the unchanged rig the file's values; the
oracle is the rig file the plant ran (its controllers designed from the unchanged QUBE file,
`--design-plant`, as a user's would be before the fit)."""
from __future__ import annotations

import json

import pytest
import yaml

from interfaces.paths import RIG_DIR
from interfaces.plant_params import load_plant_params
from ros_ws.graph import run
from ros_ws.graph.scenario import load_scenario

QUBE_FILE = RIG_DIR / "qube_servo2.yaml"
DAMPING_TOL, BODY_TOL = 0.15, 0.05          # the issue's: damping within 15 %, m1, J1 within 5 %


def changed_qube(path):
    """The QUBE with its damping and its pendulum changed (D_r x1.5, D_p x2, m1 +10 %,
    J1 -10 %)."""
    data = yaml.safe_load(QUBE_FILE.read_text())
    data["name"] = "qube_changed"
    data["arm"]["viscous_friction_nms"] *= 1.5
    data["pendulum"]["viscous_friction_nms"] *= 2.0
    data["pendulum"]["mass_kg"] *= 1.1
    data["pendulum"]["inertia_kg_m2"] *= 0.9
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def fitted(tmp_path, capsys, plant_file):
    """The identification run on ``plant_file`` (controllers from the QUBE file), then
    `furuta identify` with the QUBE file as START: (the fitted rig, the fit's JSON)."""
    from ros_ws.cli import main

    scenario = load_scenario("identify", plant_file=str(plant_file),
                             design_plant_file=str(QUBE_FILE))
    result = run(scenario, tmp_path / "run", progress=False)
    code = main(["identify", str(result.bag_dir), "--out", str(tmp_path / "fit.yaml"),
                 "--json", str(tmp_path / "fit.json")])
    out = capsys.readouterr().out
    print(out)
    assert code == 0, out
    return load_plant_params(tmp_path / "fit.yaml"), json.loads((tmp_path / "fit.json")
                                                                .read_text())


def assert_recovered(got, truth):
    for what, value, true, tol in (
            ("D_r", got.arm.viscous_friction_nms, truth.arm.viscous_friction_nms, DAMPING_TOL),
            ("D_p", got.pendulum.viscous_friction_nms, truth.pendulum.viscous_friction_nms,
             DAMPING_TOL),
            ("m1", got.pendulum.mass_kg, truth.pendulum.mass_kg, BODY_TOL),
            ("J1", got.pendulum.inertia_kg_m2, truth.pendulum.inertia_kg_m2, BODY_TOL),
            ("R_m", got.motor.resistance_ohm, truth.motor.resistance_ohm, BODY_TOL)):
        assert value == pytest.approx(true, rel=tol), (what, value, true)


def test_identify_recovers_a_changed_qube(tmp_path, capsys):
    truth = load_plant_params(changed_qube(tmp_path / "changed.yaml"))
    got, fit = fitted(tmp_path, capsys, tmp_path / "changed.yaml")
    assert_recovered(got, truth)
    start = load_plant_params(QUBE_FILE)
    assert not start.pendulum.mass_kg == pytest.approx(truth.pendulum.mass_kg, rel=BODY_TOL)
    # the held-out part: the fitted model follows it, the START file's does not
    held, start_held = fit["rms_held_out_rad"], fit["rms_held_out_start_file_rad"]
    assert max(held) < 3 * fit["quantisation_floor_rad"] < min(start_held)


def test_identify_recovers_the_unchanged_qubes_own_values(tmp_path, capsys):
    got, fit = fitted(tmp_path, capsys, QUBE_FILE)
    assert_recovered(got, load_plant_params(QUBE_FILE))
    assert fit["residual_std_of_floor"] < 2.0       # nothing left beyond the quantisation
