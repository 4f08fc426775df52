"""Estimator node: a thin adapter over PeriodSync (which period is ready) and the EKF.

It subscribes to the rig's sensors only (its plant file's sensors section: the encoders, and
the IMU and the RTK antenna where the rig has them). Sensor samples are kept by stamp; a period
is processed once all of its samples are in, or once the plant's clock has passed it and the
grace is over (a lost sample), so the estimate does not depend on the order in which topics are
delivered. A period without its encoder sample coasts on the model (with whatever IMU / RTK it
has); the estimate carries the last measured arm torque. A sample with a non-finite field is
rejected whole and counted; a sample for a period already processed is late: rejected and
counted, never fed back in time.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from diagnostic_msgs.msg import DiagnosticStatus
from rclpy.node import Node

from control_nodes.estimator import EstimatorSettings, StateEstimator
from control_nodes.period_sync import PeriodSync
from interfaces.config import ConfigError
from interfaces.plant_params import PlantFileSetting, load_plant_params
from interfaces.ros import contract as c
from interfaces.ros.node import (
    SpinParameters,
    declare_settings,
    diagnostics,
    joint_state_cdr,
    run_node,
    subscribe_decoded,
)
from interfaces.settings import setting
from interfaces.units import ns_from_stamp
from interfaces.wire import ImuData, JointStateData, decode_clock, decode_imu, decode_joint_state

DIAGNOSTICS_EVERY = 10
SLOW_CHECK_S = 0.02           # wall: how often periods without a closing /clock are looked at


def _finite(values) -> bool:
    return all(math.isfinite(v) for v in values)


def imu_values(msg: ImuData) -> tuple:
    return (*msg.orientation, *msg.angular_velocity, *msg.linear_acceleration,
            msg.orientation_covariance[0], msg.angular_velocity_covariance[0])


def rtk_values(msg) -> tuple:
    p = msg.pose.pose.position
    return (p.x, p.y, p.z, *msg.pose.covariance)


def encoder_values(msg: JointStateData) -> tuple:
    return (*msg.position, *msg.velocity, *msg.effort)


@dataclass(frozen=True)
class EstimatorNodeParameters(PlantFileSetting):
    wait_for_sensors_s: float = setting(0.5, "wall clock: the longest wait for a period's "
                                        "samples", lo=0.0, hi=10.0)
    clock_grace_s: float = setting(0.005, "wall clock: after /clock passed a period, its "
                                   "missing samples are lost", lo=0.0, hi=10.0)


class EstimatorNode(Node):
    PARAMETERS = (EstimatorNodeParameters, EstimatorSettings, SpinParameters)

    def __init__(self, **kwargs) -> None:
        super().__init__("estimator", **kwargs)
        node = declare_settings(self, EstimatorNodeParameters)
        plant = load_plant_params(node.plant_file)
        self.estimator = StateEstimator(plant, declare_settings(self, EstimatorSettings))
        wait_s, grace_s = node.wait_for_sensors_s, node.clock_grace_s
        period_ns = round(plant.control_period_s * 1e9)
        sensors = {"encoder": plant.encoder, "imu": plant.imu, "rtk": plant.rtk}
        rates_ns = {name: round(1e9 / sensors[name].rate_hz) for name in plant.sensors}
        if any(r % period_ns for r in rates_ns.values()):
            raise ConfigError(f"node 'estimator': every sensor's sample period must be a multiple "
                              f"of the control period ({period_ns} ns), got {rates_ns}")
        self.sync = PeriodSync(period_ns, rates_ns, wait_s, grace_s)
        self.initialized = False
        self.torque_nm = 0.0          # the last measured arm torque
        self.periods = 0
        self.rejected_nonfinite = 0
        self._was_degraded = False
        self.pub = self.create_publisher(c.ESTIMATE.type, c.ESTIMATE.name, c.ESTIMATE.qos)
        self.diag = self.create_publisher(c.DIAGNOSTICS.type, c.DIAGNOSTICS.name,
                                          c.DIAGNOSTICS.qos)
        # the 100 Hz inputs straight from their bytes (interfaces.wire), the 10 Hz RTK as usual
        if plant.imu is not None:
            subscribe_decoded(self, c.IMU, decode_imu,
                              lambda m: self._on_sample("imu", m, imu_values, m.stamp_ns))
        subscribe_decoded(self, c.JOINT_STATES, decode_joint_state,
                          lambda m: self._on_sample("encoder", m, encoder_values, m.stamp_ns))
        if plant.rtk is not None:
            self.create_subscription(c.RTK.type, c.RTK.name,
                                     lambda m: self._on_sample("rtk", m, rtk_values,
                                                               ns_from_stamp(m.header.stamp)),
                                     c.RTK.qos)
        subscribe_decoded(self, c.CLOCK, decode_clock, self._on_clock)
        from rclpy.clock import Clock, ClockType

        steady = Clock(clock_type=ClockType.STEADY_TIME)
        # a one-shot check when a period waits for a lost sample (armed only then), and a slow
        # one for periods no /clock will close (a replay without it: wait_for_sensors_s, checked
        # every SLOW_CHECK_S; a faster periodic timer would cost wake-ups every period)
        self._grace = self.create_timer(max(grace_s, 1e-4), self._on_grace, clock=steady)
        self._grace.cancel()
        self.create_timer(SLOW_CHECK_S, self._process_ready, clock=steady)

    def _on_grace(self) -> None:
        self._grace.cancel()
        self._process_ready()

    # ---- inputs ----------------------------------------------------------------------------
    def _on_sample(self, kind: str, msg, values, ns: int) -> None:
        if not _finite(values(msg)):
            self.rejected_nonfinite += 1
            return
        if kind == "encoder" and (len(msg.position) < 2 or len(msg.velocity) < 2
                                  or not msg.effort):
            self.rejected_nonfinite += 1
            return
        self.sync.add(kind, ns, msg, time.monotonic())
        self._process_ready()

    def _on_clock(self, clock_ns: int) -> None:
        self.sync.clock(clock_ns, time.monotonic())
        self._process_ready()
        if self.sync.periods and self._grace.is_canceled():
            self._grace.reset()         # a sample of a passed period is missing

    def _process_ready(self) -> None:
        for period in self.sync.ready(time.monotonic()):
            self._process(period)

    # ---- one period ------------------------------------------------------------------------
    def _process(self, period) -> None:
        est, ns, enc = self.estimator, period.stamp_ns, period.encoder
        if not self.initialized:
            if enc is None:             # no estimate before the first encoder reading: said,
                self._publish_no_estimate(ns)       # so the supervisor does not wait for one
                return
            est.initialize(np.array([*enc.position[:2], *enc.velocity[:2]]), ns, enc.effort[0])
            self.initialized = True
        if enc is not None:
            self.torque_nm = enc.effort[0]
        est.predict_to(ns, self.torque_nm)
        imu, rtk = period.samples.get("imu"), period.samples.get("rtk")
        if imu is not None:
            est.update_orientation(imu.orientation, imu.orientation_covariance[0])
            est.update_gyro(imu.angular_velocity, imu.angular_velocity_covariance[0])
        if rtk is not None:
            p = rtk.pose.pose.position
            est.update_rtk((p.x, p.y, p.z), np.array(rtk.pose.covariance).reshape(6, 6)[:3, :3])
        if enc is not None:
            est.update_encoders(enc.position[:2], enc.velocity[:2])
        else:
            est.counters.coasted_periods += 1
        self.periods += 1
        degraded = est.degraded
        changed = degraded != self._was_degraded
        if changed:
            # before the estimate: the supervisor then judges this estimate by it, whatever the
            # timing (both leave this process in this order), so lockstep runs repeat exactly
            self._was_degraded = degraded
            self._publish_health(ns, degraded)
        self.pub.publish(joint_state_cdr(ns, est.z[:2], est.z[2:], [self.torque_nm, 0.0]))
        if not changed and self.periods % DIAGNOSTICS_EVERY == 0:
            self._publish_health(ns, degraded)

    def _publish_no_estimate(self, ns: int) -> None:
        self.diag.publish(diagnostics(
            ns, "estimator", {c.NO_ESTIMATE_KEY: False, "rejected_nonfinite":
                              self.rejected_nonfinite, "incomplete_periods": self.sync.incomplete},
            level=DiagnosticStatus.ERROR, message="no estimate: no encoder reading yet"))

    def _publish_health(self, ns: int, degraded: bool) -> None:
        est = self.estimator
        self.diag.publish(diagnostics(
            ns, "estimator",
            {"degraded": degraded,
             **dict(zip(("std_theta0_rad", "std_theta1_rad", "std_dtheta0_rad_s",
                         "std_dtheta1_rad_s"), map(float, est.std))),
             "rejected_nonfinite": self.rejected_nonfinite,
             "rejected_late": self.sync.late, "incomplete_periods": self.sync.incomplete,
             "coasted_periods": est.counters.coasted_periods, "updates": est.counters.updates},
            level=DiagnosticStatus.WARN if degraded else DiagnosticStatus.OK,
            message="degraded: coasting on the model" if degraded else "ok"))


def main(args: list[str] | None = None) -> int:
    return run_node(EstimatorNode, args)
