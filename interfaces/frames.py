"""The rig's frame tree (REP 103 / REP 105), from the plant file: what a robot_state_publisher
would broadcast for the generated URDF (interfaces.urdf), plus the sensors' frames.

    world ─(fixed)→ base_link ─θ0 about z→ arm_link ─θ1 about −x→ pendulum_link
                                                         pendulum_link ─(fixed)→ imu_link
                                                         pendulum_link ─(fixed)→ rtk_antenna

A transform is (parent, child, translation m, quaternion x, y, z, w): the child's pose in the
parent's frame. The joint origins are the URDF's (pivot height, arm length); the IMU sits
``imu.distance_from_joint_m`` up the bar, the RTK antenna at the tip (each only on a rig
that has it).
"""
from __future__ import annotations

import math
from typing import NamedTuple

from interfaces.plant_params import PlantParams
from interfaces.urdf import ARM_JOINT, PENDULUM_JOINT

WORLD, BASE, ARM, PENDULUM, IMU, RTK = ("world", "base_link", "arm_link", "pendulum_link",
                                        "imu_link", "rtk_antenna")
MOVING_JOINTS = (ARM_JOINT, PENDULUM_JOINT)


class Transform(NamedTuple):
    parent: str
    child: str
    translation: tuple[float, float, float]
    rotation: tuple[float, float, float, float]      # x, y, z, w


IDENTITY = (0.0, 0.0, 0.0, 1.0)


def static_transforms(p: PlantParams) -> list[Transform]:
    """The fixed joints: /tf_static (a sensor's frame where the rig has the sensor)."""
    return [Transform(WORLD, BASE, (0.0, 0.0, 0.0), IDENTITY),
            *([Transform(PENDULUM, IMU, (0.0, 0.0, p.imu.distance_from_joint_m), IDENTITY)]
              if p.imu is not None else []),
            *([Transform(PENDULUM, RTK, (0.0, 0.0, p.pendulum.length_m), IDENTITY)]
              if p.rtk is not None else [])]


def joint_transforms(p: PlantParams, theta0_rad: float, theta1_rad: float) -> list[Transform]:
    """The moving joints at (θ0, θ1): /tf. θ0 turns about z, θ1 about the arm's −x."""
    h0, h1 = 0.5 * theta0_rad, 0.5 * theta1_rad
    return [Transform(BASE, ARM, (0.0, 0.0, p.pivot_height_m),
                      (0.0, 0.0, math.sin(h0), math.cos(h0))),
            Transform(ARM, PENDULUM, (p.arm.length_m, 0.0, 0.0),
                      (-math.sin(h1), 0.0, 0.0, math.cos(h1)))]
