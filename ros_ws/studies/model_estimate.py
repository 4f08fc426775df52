"""The estimate a controller gets in the graph, made on the model without one: the rig's
sensor models (sim_node.sensors) read the true state, and the estimator (control_nodes.
estimator) turns their readings into x̂_k, period by period, in the order the estimator node
applies them (predict to the period's stamp with the measured arm torque, then the IMU, the
RTK fix and the encoders). The sensors read the plant that runs (its masses and friction);
the estimator's model is the design's. So x̂ − x is the estimator's own error on that plant,
not a draw from a box.
"""
from __future__ import annotations

import numpy as np

from control_nodes.estimator import EstimatorSettings, StateEstimator
from interfaces.plant_model import rhs
from interfaces.plant_params import PlantParams
from interfaces.units import NS_PER_S
from sim_node.sensors import EncoderModel, ImuModel, RtkModel


class ModelEstimate:
    """``estimate(k, z, torque_nm)``: x̂ at t_k = k·Ts from the samples taken at the true state
    z, with torque_nm the command acting on the arm at t_k (the encoder's effort reads the
    shaft's torque from it). The filter starts at the first call's true state: in the graph it
    has tracked the bar since the swing-up, long before a stabiliser takes over."""

    def __init__(self, true_plant: PlantParams, design_plant: PlantParams, seed: int) -> None:
        self.plant = true_plant
        self.period_ns = round(design_plant.control_period_s * NS_PER_S)
        self.encoder = EncoderModel(true_plant.encoder, seed)
        self.imu = ImuModel(true_plant.imu, true_plant, seed) if true_plant.imu else None
        self.rtk = RtkModel(true_plant.rtk, true_plant, seed) if true_plant.rtk else None
        self._every = {name: max(1, round(1.0 / (rate * design_plant.control_period_s)))
                       for name, rate in (("encoder", true_plant.encoder.rate_hz),
                                          ("imu", true_plant.imu.rate_hz if self.imu else 1.0),
                                          ("rtk", true_plant.rtk.rate_hz if self.rtk else 1.0))}
        self.estimator = StateEstimator(design_plant, EstimatorSettings())
        self._started = False

    def _due(self, name: str, k: int) -> bool:
        return k % self._every[name] == 0

    def __call__(self, k: int, z: np.ndarray, torque_nm: float) -> np.ndarray:
        z = np.asarray(z, dtype=float)
        stamp_ns = k * self.period_ns
        shaft_nm = self.plant.shaft_torque_nm(torque_nm, float(z[2]))
        est = self.estimator
        encoder = self.encoder.measure(z[:2], shaft_nm) if self._due("encoder", k) else None
        if not self._started:
            est.initialize(z, stamp_ns, shaft_nm)
            self._started = True
            return est.z.copy()
        measured_nm = encoder.effort_nm[0] if encoder is not None else est.acting_nm
        est.predict_to(stamp_ns, measured_nm)
        if self.imu is not None and self._due("imu", k):
            ddq = np.asarray(rhs(z, shaft_nm, self.plant))[2:]
            reading = self.imu.measure(z, ddq)
            est.update_orientation(reading.orientation_xyzw, reading.orientation_var)
            est.update_gyro(reading.angular_velocity_rad_s, reading.angular_velocity_var)
        if self.rtk is not None and self._due("rtk", k):
            fix = self.rtk.measure(z)
            est.update_rtk(fix.position_m, fix.covariance_m2)
        if encoder is not None:
            est.update_encoders(encoder.position_rad, encoder.velocity_rad_s)
        return est.z.copy()
