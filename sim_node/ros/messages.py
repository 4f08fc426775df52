"""The plant's sensor readings as ROS messages: the IMU as CDR bytes (interfaces.wire), the RTK
fix as a PoseWithCovarianceStamped in the world frame."""
from __future__ import annotations

import numpy as np
from geometry_msgs.msg import PoseWithCovarianceStamped

from interfaces.ros import contract as c
from interfaces.ros.node import stamp_msg
from interfaces.wire import encode_imu
from sim_node.sensors import ImuReading, RtkReading


def _diag3(var: float) -> list[float]:
    return [var, 0.0, 0.0, 0.0, var, 0.0, 0.0, 0.0, var]


def imu_cdr(stamp: int, r: ImuReading) -> bytes:
    """A serialised sensor_msgs/Imu (interfaces.wire)."""
    return encode_imu(stamp, c.IMU_FRAME, r.orientation_xyzw, _diag3(r.orientation_var),
                      r.angular_velocity_rad_s, _diag3(r.angular_velocity_var),
                      r.linear_acceleration_m_s2, _diag3(r.linear_acceleration_var))


def rtk_msg(stamp: int, r: RtkReading) -> PoseWithCovarianceStamped:
    msg = PoseWithCovarianceStamped()
    msg.header.stamp = stamp_msg(stamp)
    msg.header.frame_id = c.WORLD_FRAME
    pos = msg.pose.pose.position
    pos.x, pos.y, pos.z = (float(v) for v in r.position_m)
    msg.pose.pose.orientation.w = 1.0
    cov = np.zeros((6, 6))
    cov[:3, :3] = r.covariance_m2
    cov[3:, 3:] = np.eye(3) * c.ORIENTATION_UNOBSERVED_VAR
    msg.pose.covariance = [float(v) for v in cov.ravel()]
    return msg
