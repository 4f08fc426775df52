"""Estimator node: sensor samples are kept by stamp; a period is processed once all its are in.

A period t_k is processed when the encoders' sample and every IMU/RTK sample due at t_k (from
their rates) have arrived, or after wait_for_sensors_s of wall time (a lost sample): so the estimate does not depend on the order in which the
topics happen to be delivered (a replay reproduces it exactly), and a lost sample only delays
its period by the timeout. IMU before RTK before encoders, in every period.
"""
from __future__ import annotations

import numpy as np
from diagnostic_msgs.msg import DiagnosticStatus
from rclpy.node import Node

from control_nodes.estimator import EstimatorSettings, StateEstimator
from control_nodes.ros.common import declare, diagnostics, joint_state, run_node, stamp_ns
from interfaces import contract as c
from interfaces.plant_params import DEFAULT_PLANT_FILE, load_plant_params

DIAGNOSTICS_EVERY = 10


class EstimatorNode(Node):
    def __init__(self, **kwargs) -> None:
        super().__init__("estimator", **kwargs)
        plant = load_plant_params(declare(self, "plant_file", str(DEFAULT_PLANT_FILE)))
        theta1_std = declare(self, "degraded_theta1_std_rad", 0.05, lo=1e-6, hi=10.0)
        rate_std = declare(self, "degraded_rate_std_rad_s", 0.5, lo=1e-6, hi=100.0)
        self.estimator = StateEstimator(plant, EstimatorSettings(
            degraded_theta1_std_rad=theta1_std, degraded_rate_std_rad_s=rate_std))
        self.initialized = False
        self.wait_for_sensors_s = declare(self, "wait_for_sensors_s", 0.5, lo=0.0, hi=10.0)
        self.imu_period_ns = round(1e9 / plant.imu.rate_hz)
        self.rtk_period_ns = round(1e9 / plant.rtk.rate_hz)
        self.pending: list = []      # IMU / RTK samples not yet used
        self.encoders: dict[int, tuple] = {}   # stamp -> (msg, wall time of arrival)
        self.periods = 0
        self._was_degraded = False
        self.pub = self.create_publisher(c.ESTIMATE.type, c.ESTIMATE.name, c.ESTIMATE.qos)
        self.diag = self.create_publisher(c.ESTIMATOR_DIAGNOSTICS.type,
                                          c.ESTIMATOR_DIAGNOSTICS.name, c.ESTIMATOR_DIAGNOSTICS.qos)
        self.create_subscription(c.IMU.type, c.IMU.name, self._on_sample, c.IMU.qos)
        self.create_subscription(c.RTK.type, c.RTK.name, self._on_sample, c.RTK.qos)
        self.create_subscription(c.JOINT_STATES.type, c.JOINT_STATES.name, self._on_encoders,
                                 c.JOINT_STATES.qos)
        from rclpy.clock import Clock, ClockType

        self.create_timer(min(0.02, max(self.wait_for_sensors_s / 2, 0.001)), self._process_ready,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _on_sample(self, msg) -> None:
        self.pending.append(msg)
        self._process_ready()

    def _complete(self, ns: int) -> bool:
        stamps_imu = {stamp_ns(m.header.stamp) for m in self.pending if isinstance(m, c.IMU.type)}
        stamps_rtk = {stamp_ns(m.header.stamp) for m in self.pending if isinstance(m, c.RTK.type)}
        imu_ok = ns % self.imu_period_ns != 0 or ns in stamps_imu
        rtk_ok = ns % self.rtk_period_ns != 0 or ns in stamps_rtk
        return imu_ok and rtk_ok

    def _process_ready(self) -> None:
        import time

        while self.encoders:
            ns = min(self.encoders)
            msg, arrived = self.encoders[ns]
            waited = time.monotonic() - arrived > self.wait_for_sensors_s
            if not (waited or self._complete(ns)):
                return
            del self.encoders[ns]
            self._process(msg, ns)

    def _use(self, msg, ns: int) -> None:
        est = self.estimator
        if isinstance(msg, c.IMU.type):
            q, w = msg.orientation, msg.angular_velocity
            values = (q.x, q.y, q.z, q.w, w.x, w.y, w.z)
            if est.accept(ns, values):
                est.update_orientation((q.x, q.y, q.z, q.w), msg.orientation_covariance[0])
                est.update_gyro((w.x, w.y, w.z), msg.angular_velocity_covariance[0])
        else:
            p = msg.pose.pose.position
            cov = np.array(msg.pose.covariance).reshape(6, 6)[:3, :3]
            if est.accept(ns, (p.x, p.y, p.z, *cov.ravel())):
                est.update_rtk((p.x, p.y, p.z), cov)

    def _on_encoders(self, msg) -> None:
        import time

        self.encoders[stamp_ns(msg.header.stamp)] = (msg, time.monotonic())
        self._process_ready()

    def _process(self, msg, ns: int) -> None:
        est = self.estimator
        values = (*msg.position[:2], *msg.velocity[:2], *msg.effort[:1])
        if len(values) < 5 or not est.accept(ns, values):
            return
        if not self.initialized:     # start from the first encoder reading
            est.initialize(np.array(values[:4], dtype=float), ns)
            self.initialized = True
        est.predict_to(ns, msg.effort[0])
        later = []
        self.pending.sort(key=lambda m: (stamp_ns(m.header.stamp), not isinstance(m, c.IMU.type)))
        for sample in self.pending:
            sample_ns = stamp_ns(sample.header.stamp)
            if sample_ns > ns:
                later.append(sample)
            else:
                self._use(sample, sample_ns)
        self.pending[:] = later
        est.update_encoders(msg.position[:2], msg.velocity[:2])
        self.pub.publish(joint_state(ns, est.z[:2], est.z[2:], [msg.effort[0], 0.0]))
        self.periods += 1
        degraded = est.degraded
        if degraded != self._was_degraded or self.periods % DIAGNOSTICS_EVERY == 0:
            self._was_degraded = degraded
            counters = est.counters
            self.diag.publish(diagnostics(
                ns, "estimator",
                {"degraded": degraded, "std": " ".join(f"{s:.3g}" for s in est.std),
                 "rejected_nonfinite": counters.rejected_nonfinite,
                 "rejected_late": counters.rejected_late, "updates": counters.updates},
                level=DiagnosticStatus.WARN if degraded else DiagnosticStatus.OK,
                message="degraded: coasting on the model" if degraded else "ok"))


def main(args: list[str] | None = None) -> int:
    return run_node(EstimatorNode, args)
