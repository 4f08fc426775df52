"""A rig's sensors come from its plant file: the simulation, the contract's node table, the
period assembly and the EKF follow them; the QUBE senses with its encoders alone."""
from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
import yaml

from control_nodes.estimator import StateEstimator
from control_nodes.period_sync import PeriodSync
from control_nodes.swing_up import load_swing_up_laws
from interfaces.config import ConfigError
from interfaces.paths import PLANT_FILE, RIG_DIR
from interfaces.plant_params import load_plant_params
from interfaces.ros import contract as c
from sim_node.sensors import EncoderReading, ImuReading, RtkReading
from sim_node.simulation import PlantSimulation, TrueState

QUBE_FILE = RIG_DIR / "qube_servo2.yaml"


def test_each_rig_has_the_sensors_its_file_lists():
    paper, qube = load_plant_params(), load_plant_params(QUBE_FILE)
    assert paper.sensors == ("encoder", "imu", "rtk")
    assert qube.sensors == ("encoder",) and qube.imu is None and qube.rtk is None


def test_a_rig_file_without_encoders_is_refused_in_one_line(tmp_path):
    data = yaml.safe_load(PLANT_FILE.read_text())
    del data["sensors"]["encoder"]
    path = tmp_path / "no_encoders.yaml"
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError) as err:
        load_plant_params(path)
    assert "'sensors.encoder'" in str(err.value) and "\n" not in str(err.value)


def test_a_sensor_rate_is_checked_only_where_the_rig_has_the_sensor(tmp_path):
    data = yaml.safe_load(PLANT_FILE.read_text())
    data["sensors"]["rtk"]["rate_hz"] = 7            # does not divide the physics rate
    path = tmp_path / "rtk.yaml"
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError, match="'sensors.rtk.rate_hz' = 7 Hz must divide"):
        load_plant_params(path)
    del data["sensors"]["rtk"]
    path.write_text(yaml.safe_dump(data))
    assert load_plant_params(path).sensors == ("encoder", "imu")


def test_every_rig_file_gives_its_estimate_error_box_and_a_missing_one_is_one_line(tmp_path):
    for rig in (PLANT_FILE, QUBE_FILE):
        box = load_plant_params(rig).estimate_error_half_widths
        assert len(box) == 4 and all(v > 0 for v in box)
    data = yaml.safe_load(PLANT_FILE.read_text())
    del data["estimator"]["estimate_error_half_widths"]
    path = tmp_path / "no_box.yaml"
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError) as err:
        load_plant_params(path)
    assert "'estimator.estimate_error_half_widths'" in str(err.value)
    assert "\n" not in str(err.value)


def samples_of(plant, periods: int = 20) -> list:
    sim = PlantSimulation(plant, [0.0, 3.0, 0.0, 0.0], seed=3)
    out = list(sim.initial_samples())
    for _ in range(periods):
        out += sim.advance_period()
    sim.close()
    return [s.reading for s in out]


def test_the_simulated_qube_gives_encoder_samples_only():
    kinds = {type(r) for r in samples_of(load_plant_params(QUBE_FILE))}
    assert kinds == {EncoderReading, TrueState}
    paper = {type(r) for r in samples_of(load_plant_params())}
    assert paper == {EncoderReading, TrueState, ImuReading, RtkReading}


def test_the_node_table_follows_the_rigs_sensors():
    """A rig without an IMU and an RTK antenna: the plant does not publish them, the estimator
    and the recorder do not read them, the launcher does not wait for them."""
    encoders_only = c.node_topics(("encoder",))
    gone = {c.IMU.name, c.RTK.name}
    for name, entry in encoders_only.items():
        assert not gone & {t.name for t in entry.publishes + entry.subscribes}, name
    assert c.JOINT_STATES in encoders_only["plant"].publishes
    assert c.JOINT_STATES in encoders_only["estimator"].subscribes
    nodes = ["recorder", "estimator", "swing_up", "tnmpc", "supervisor", "plant"]
    every = c.expected_connections(nodes)
    qube = c.expected_connections(nodes, ("encoder",))
    assert every[("pub", c.IMU.name)] == 1 and every[("sub", c.IMU.name)] == 2
    assert not {k for k in qube if k[1] in gone}
    assert {k: v for k, v in every.items() if k[1] not in gone} == qube
    assert {t.name for t in c.rig_topics(("encoder",))} == {t.name for t in c.ALL_TOPICS} - gone
    with pytest.raises(ValueError, match="the encoders"):
        c.node_topics(("imu",))


def test_a_period_of_an_encoders_only_rig_is_complete_with_its_encoder_sample():
    s = PeriodSync(10, {"encoder": 10}, 0.5, 0.005)
    s.add("encoder", 0, "e0", 0.0)
    (p,) = s.ready(0.0)
    assert p.samples == {"encoder": "e0"} and s.incomplete == 0


def estimate_errors(plant, periods: int = 500, seed: int = 1) -> np.ndarray:
    """|estimate − truth| per period over a fuzzy swing-up from rest on the simulated rig
    (PyBullet and the rig's sensors, the estimator fed as the node feeds it)."""
    sim = PlantSimulation(plant, [0.0, -math.pi, 0.0, 0.0], seed,
                          command_delay_s=plant.lockstep_command_delay_s)
    est = StateEstimator(plant)
    law = load_swing_up_laws(plant)[2]
    samples, errors = sim.initial_samples(), []
    for k in range(periods):
        stamp = sim.now_ns
        enc = next(s.reading for s in samples if isinstance(s.reading, EncoderReading))
        truth = next(s.reading for s in samples if isinstance(s.reading, TrueState))
        assert not any(isinstance(s.reading, (ImuReading, RtkReading)) for s in samples)
        if k == 0:
            est.initialize(np.array([*enc.position_rad, *enc.velocity_rad_s]), stamp,
                           enc.effort_nm[0])
        est.predict_to(stamp, enc.effort_nm[0])
        est.update_encoders(enc.position_rad, enc.velocity_rad_s)
        errors.append(est.z - np.concatenate([truth.position_rad, truth.velocity_rad_s]))
        sim.command(law.torque(est.z), stamp)
        samples = sim.advance_period()
    sim.close()
    return np.abs(np.array(errors))[20:]         # after the filter has settled (0.2 s)


def test_the_encoders_only_ekf_gets_the_qubes_rates_from_its_model():
    """On the QUBE's encoders alone (2048 counts: a count is 3.1 mrad, 0.31 rad/s a period)
    the EKF as its file configures it, the angles fused alone and the command's delay
    modelled, keeps the angles within a count and the rates within 0.25 rad/s of the truth
    through a swing-up. Each of the two choices is measured against the other way: fusing the
    differenced rates as if they were a measurement of their own leaves θ̇1 more than three
    times as far off; predicting with the new command over the whole period, θ̇0 (on this
    light arm the misplaced torque step moves it by tenths of a rad/s)."""
    q = load_plant_params(QUBE_FILE)
    assert not q.estimator.encoder_rates and q.estimator.command_delay
    count = 2 * math.pi / q.encoder.counts_per_rev
    errors = estimate_errors(q).max(axis=0)
    fused = estimate_errors(replace(q, estimator=replace(q.estimator, encoder_rates=True)))
    late = estimate_errors(replace(q, estimator=replace(q.estimator, command_delay=False)))
    fused, late = fused.max(axis=0), late.max(axis=0)
    print(f"\nQUBE encoders-only EKF, largest error: angles {errors[:2]} rad, rates {errors[2:]} "
          f"rad/s; differenced rates fused: {fused[2:]}; the delay not modelled: {late[2:]}")
    assert errors[:2].max() < count and errors[2:].max() < 0.25
    assert fused[3] > 3 * errors[3] and late[2] > 3 * errors[2]


# ---- sim-to-real: controllers designed from another rig file ------------------------------

def test_a_design_rig_builds_every_node_but_the_plant_and_the_recorder(tmp_path):
    """`--design-plant`: the plant node (and the recorder, which records the rig) runs the
    rig, every other node is built from the design rig; the rig's push is the one applied."""
    from ros_ws.graph.scenario import load_scenario, run_parameters

    design = tmp_path / "design.yaml"
    data = yaml.safe_load(QUBE_FILE.read_text())
    data["pendulum"]["viscous_friction_nms"] = 5e-4           # the old nominal damping
    design.write_text(yaml.safe_dump(data))
    scenario = load_scenario("stabilize_tnmpc", plant_file="qube_servo2",
                             design_plant_file=str(design))
    params = run_parameters(scenario, tmp_path / "bag")
    rigs = {name: section["ros__parameters"]["plant_file"] for name, section in params.items()}
    assert rigs.pop("plant") == rigs.pop("recorder") == "qube_servo2"
    assert set(rigs.values()) == {str(design)} and set(rigs) == set(c.NODE_NAMES) - {
        "plant", "recorder"}
    push = load_plant_params(QUBE_FILE).push_force_n
    assert [p.force_n for p in scenario.pushes] == [pytest.approx(push)]
    alike = load_scenario("stabilize_tnmpc", plant_file="qube_servo2")
    assert {s["ros__parameters"]["plant_file"]
            for s in run_parameters(alike, tmp_path / "b").values()} == {"qube_servo2"}


def test_a_design_rig_that_senses_otherwise_is_refused_in_one_line():
    from ros_ws.graph.scenario import load_scenario

    with pytest.raises(ConfigError) as err:
        load_scenario("stabilize_tnmpc", plant_file="qube_servo2", design_plant_file="paper")
    text = str(err.value)
    assert "--design-plant" in text and "sense alike" in text and "\n" not in text
