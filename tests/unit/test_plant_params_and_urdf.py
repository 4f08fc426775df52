"""plant.yaml is read strictly, and the URDF PyBullet loads carries exactly its numbers."""
from __future__ import annotations

import xml.etree.ElementTree as ET

import pybullet
import pytest
import yaml

from interfaces.config import ConfigError
from interfaces.paths import RIG_DIR, rig_file, rig_names
from interfaces.plant_params import DEFAULT_PLANT_FILE, load_plant_params
from interfaces.urdf import furuta_urdf
from sim_node.physics import PybulletPlant


def write_variant(tmp_path, edit):
    data = yaml.safe_load(DEFAULT_PLANT_FILE.read_text())
    edit(data)
    path = tmp_path / "plant.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def test_default_file_holds_table_1(plant_params):
    p = plant_params
    assert (p.arm.mass_kg, p.arm.inertia_kg_m2, p.arm.length_m, p.arm.com_m) == \
        (0.08, 3.127e-2, 0.15, 0.1)
    assert (p.pendulum.mass_kg, p.pendulum.inertia_kg_m2, p.pendulum.length_m,
            p.pendulum.com_m) == (0.098, 2.619e-3, 0.215, 0.148)
    assert (p.arm.viscous_friction_nms, p.pendulum.viscous_friction_nms) == (0.0475, 0.00128)
    assert p.torque_limit_nm == 10.0 and p.gravity_m_s2 == 9.8
    assert p.arm_inertia_bar == pytest.approx(0.03127 + 0.08 * 0.01 + 0.098 * 0.0225)
    assert p.pendulum_inertia_bar == pytest.approx(2.619e-3 + 0.098 * 0.148**2)


@pytest.mark.parametrize("edit, message", [
    (lambda d: d["arm"].pop("mass_kg"), "missing key 'arm.mass_kg'"),
    (lambda d: d["arm"].update(mass_kg="heavy"), "'arm.mass_kg' must be a number"),
    (lambda d: d["pendulum"].update(mass_kg=-1.0), "'pendulum.mass_kg' = -1.0 is outside"),
    (lambda d: d["actuator"].update(torque_limit_nm=0.0),
     "'actuator.torque_limit_nm' = 0.0 is outside the allowed range (0, 1000]"),
    (lambda d: d["actuator"].update(kind="hydraulic"),
     "'actuator.kind' = 'hydraulic' is not one of torque, dc_motor"),
    (lambda d: d["sensors"]["imu"].update(gyro_noize=1.0), "unknown key 'sensors.imu.gyro_noize'"),
    (lambda d: d["sensors"]["rtk"].update(rate_hz=3.0), "must divide simulation.physics_rate_hz"),
    (lambda d: d["sensors"]["encoder"].update(counts_per_rev=100.5),
     "'sensors.encoder.counts_per_rev' must be an integer"),
])
def test_bad_plant_files_name_the_file_and_key(tmp_path, edit, message):
    path = write_variant(tmp_path, edit)
    with pytest.raises(ConfigError) as err:
        load_plant_params(path)
    assert message in str(err.value)
    assert str(path) in str(err.value)
    assert "\n" not in str(err.value)


def test_missing_and_malformed_files(tmp_path):
    with pytest.raises(ConfigError, match="file not found"):
        load_plant_params(tmp_path / "nope.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("arm: [1, 2\n")
    with pytest.raises(ConfigError, match="not valid YAML"):
        load_plant_params(bad)


def test_urdf_is_generated_from_the_parameters(plant_params):
    root = ET.fromstring(furuta_urdf(plant_params))
    links = {link.get("name"): link for link in root.iter("link")}
    arm = links["arm_link"].find("inertial")
    assert float(arm.find("mass").get("value")) == plant_params.arm.mass_kg
    assert float(arm.find("inertia").get("izz")) == plant_params.arm.inertia_kg_m2
    assert arm.find("origin").get("xyz").split()[0] == repr(plant_params.arm.com_m)
    bar = links["pendulum_link"].find("inertial")
    assert float(bar.find("mass").get("value")) == plant_params.pendulum.mass_kg
    assert float(bar.find("inertia").get("ixx")) == plant_params.pendulum.inertia_kg_m2
    joints = {j.get("name"): j for j in root.iter("joint")}
    assert joints["pendulum_joint"].find("origin").get("xyz").split()[0] == \
        repr(plant_params.arm.length_m)
    assert joints["pendulum_joint"].find("axis").get("xyz") == "-1 0 0"


def test_urdf_follows_a_changed_parameter_file(tmp_path):
    path = write_variant(tmp_path, lambda d: d["pendulum"].update(mass_kg=0.2))
    assert '<mass value="0.2"/>' in furuta_urdf(load_plant_params(path))


def test_pybullet_loads_the_urdf_inertias(plant_params):
    sim = PybulletPlant(plant_params)
    arm_info = pybullet.getDynamicsInfo(sim.body, sim.joints[0], physicsClientId=sim.client)
    bar_info = pybullet.getDynamicsInfo(sim.body, sim.joints[1], physicsClientId=sim.client)
    assert arm_info[0] == pytest.approx(plant_params.arm.mass_kg)
    assert bar_info[0] == pytest.approx(plant_params.pendulum.mass_kg)
    assert bar_info[2][0] == pytest.approx(plant_params.pendulum.inertia_kg_m2)
    sim.close()


QUBE_FILE = RIG_DIR / "qube_servo2.yaml"


@pytest.mark.parametrize("key, value, message", [
    ("voltage_limit_v", 0.0, "'actuator.voltage_limit_v' = 0.0 is outside the allowed range (0, "),
    ("resistance_ohm", -8.4, "'actuator.resistance_ohm' = -8.4 is outside the allowed range (0, "),
    ("torque_constant_nm_per_a", "strong", "'actuator.torque_constant_nm_per_a' must be a number"),
])
def test_bad_dc_motor_values_name_the_rig_file_and_key(tmp_path, key, value, message):
    data = yaml.safe_load(QUBE_FILE.read_text())
    data["actuator"][key] = value
    path = tmp_path / "qube.yaml"
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError) as err:
        load_plant_params(path)
    text = str(err.value)
    assert message in text and str(path) in text and "\n" not in text, text


def test_qube_rig_derives_the_motor_from_its_file():
    """The QUBE's command limit is its stall torque k_t V / R_m, its back-EMF is arm damping in
    the model, and the simulated shaft torque is k_t (V − k_m θ̇0) / R_m for V = R_m τ / k_t."""
    q = load_plant_params(QUBE_FILE)
    assert q.name == "qube_servo2" and q.actuator_kind == "dc_motor"
    assert q.torque_limit_nm == pytest.approx(0.042 * 10.0 / 8.4)
    assert q.arm_damping_nms == pytest.approx(1e-3 + 0.042 * 0.042 / 8.4)
    assert q.pendulum.viscous_friction_nms == 5e-5         # Quanser's current file's b_p
    volts = 0.03 * 8.4 / 0.042                        # the driver's V = R_m τ / k_t
    assert q.shaft_torque_nm(0.03, 7.0) == pytest.approx(0.042 * (volts - 0.042 * 7.0) / 8.4)


def test_qube_arm_inertia_counts_the_hub_and_the_rotor():
    """About the motor's axis the arm is the rod (m_r L_r² / 3), the hub (J_h) and the rotor
    (J_m), and the pendulum's mass at the arm's end: the published figures, whatever the file's
    split into mass, centre and inertia about the centre."""
    q = load_plant_params(QUBE_FILE)
    rod, hub, rotor = 0.095 * 0.085**2 / 3, 0.6e-6, 4.0e-6
    assert q.arm_inertia_bar == pytest.approx(rod + hub + rotor + 0.024 * 0.085**2, rel=1e-6)
    assert q.arm.mass_kg == pytest.approx(0.095 + 0.0106)          # the rod and the hub
    assert q.arm.mass_kg * q.arm.com_m == pytest.approx(0.095 * 0.085 / 2, rel=1e-6)
    assert q.pendulum_inertia_bar == pytest.approx(0.024 * 0.129**2 / 3)


def test_rigs_are_found_by_name_or_path(tmp_path):
    assert rig_file("paper") == DEFAULT_PLANT_FILE and rig_file("qube_servo2") == QUBE_FILE
    assert "paper" in rig_names() and "qube_servo2" in rig_names()
    assert rig_file(str(QUBE_FILE)) == QUBE_FILE
    with pytest.raises(ValueError, match="unknown rig 'qube3' .known: paper, qube_servo2"):
        rig_file("qube3")
    with pytest.raises(ValueError, match="rig file not found"):
        rig_file(str(tmp_path / "none.yaml"))
