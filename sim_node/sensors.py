"""Sensor models of the rig: joint encoders, an IMU on the bar and an RTK-GPS on its tip.

Plain numpy; each model takes the true joint motion and returns what the sensor would report,
with the noise figures of plant.yaml and its own seeded random generator.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from interfaces.plant_model import bar_point_world
from interfaces.plant_params import EncoderParams, ImuParams, PlantParams, RtkParams


def _rng(seed: int, stream: int) -> np.random.Generator:
    """Independent, reproducible streams per sensor from one seed."""
    return np.random.default_rng(np.random.SeedSequence([seed, stream]))


# ---- encoders ------------------------------------------------------------------------------

@dataclass
class EncoderReading:
    position_rad: np.ndarray   # [θ0, θ1], quantised
    velocity_rad_s: np.ndarray  # backward difference of quantised positions
    effort_nm: np.ndarray      # [measured arm torque, 0]


class EncoderModel:
    """Quadrature encoders: q_meas = round(q / Δ) Δ with Δ = 2π / counts_per_rev."""

    def __init__(self, params: EncoderParams, seed: int) -> None:
        self.resolution_rad = 2.0 * math.pi / params.counts_per_rev
        self.effort_noise_std_nm = params.effort_noise_std_nm
        self.period_s = 1.0 / params.rate_hz
        self._rng = _rng(seed, 1)
        self._last: np.ndarray | None = None

    def measure(self, q: np.ndarray, torque_nm: float) -> EncoderReading:
        counts = np.round(np.asarray(q) / self.resolution_rad)
        pos = counts * self.resolution_rad
        vel = np.zeros(2) if self._last is None else (pos - self._last) / self.period_s
        self._last = pos
        effort = torque_nm + self.effort_noise_std_nm * self._rng.standard_normal()
        return EncoderReading(pos, vel, np.array([effort, 0.0]))


# ---- IMU -----------------------------------------------------------------------------------

def _rot_x(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def quat_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product of quaternions in (x, y, z, w) order."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return np.array([aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw,
                     aw * bw - ax * bx - ay * by - az * bz])


def quat_from_rotvec(v: np.ndarray) -> np.ndarray:
    angle = float(np.linalg.norm(v))
    if angle < 1e-12:
        return np.array([0.5 * v[0], 0.5 * v[1], 0.5 * v[2], 1.0])
    axis = v / angle
    return np.concatenate([axis * math.sin(angle / 2), [math.cos(angle / 2)]])


def bar_orientation(theta0: float, theta1: float) -> np.ndarray:
    """Quaternion (x, y, z, w) of pendulum_link in world: R = Rz(θ0) · R_{−x}(θ1)."""
    qz = np.array([0.0, 0.0, math.sin(theta0 / 2), math.cos(theta0 / 2)])
    qx = np.array([-math.sin(theta1 / 2), 0.0, 0.0, math.cos(theta1 / 2)])
    return quat_multiply(qz, qx)


def imu_kinematics(z: np.ndarray, ddq: np.ndarray, distance_m: float, arm_length_m: float,
                   gravity_m_s2: float) -> tuple[np.ndarray, np.ndarray]:
    """True body-frame angular velocity ω_b (rad/s) and specific force f_b (m/s²).

    In the arm frame (r̂, t̂, ẑ) the IMU sits at p = (l0, d s1, d c1); with ω = θ̇0 ẑ,
    a = a_rel + 2 ω×v_rel + α×p + ω×(ω×p), f = a + g ẑ, and body = R_{−x}(θ1)ᵀ · arm frame:
    ω_b = (−θ̇1, −θ̇0 s1, θ̇0 c1).
    """
    _, th1, w0, w1 = z
    a0, a1 = ddq
    s1, c1, d, l0 = math.sin(th1), math.cos(th1), distance_m, arm_length_m
    accel_arm = np.array([
        -2.0 * w0 * w1 * d * c1 - a0 * d * s1 - w0 * w0 * l0,
        d * (c1 * a1 - s1 * w1 * w1) + a0 * l0 - w0 * w0 * d * s1,
        -d * (s1 * a1 + c1 * w1 * w1) + gravity_m_s2,
    ])
    omega_body = np.array([-w1, -w0 * s1, w0 * c1])
    return omega_body, _rot_x(th1) @ accel_arm


@dataclass
class ImuReading:
    orientation_xyzw: np.ndarray
    angular_velocity_rad_s: np.ndarray
    linear_acceleration_m_s2: np.ndarray
    orientation_var: float
    angular_velocity_var: float
    linear_acceleration_var: float


class ImuModel:
    """IMU/INS on the bar: white noise plus a bias random walk on gyro and accelerometer.

    b_{k+1} = b_k + σ_walk √Δt n_k; published variance = σ_white² + Var(b_k), with
    Var(b_k) = σ_b0² + σ_walk² t (honest: the bias is part of the error the user sees).
    """

    def __init__(self, params: ImuParams, plant: PlantParams, seed: int) -> None:
        self.p = params
        self.plant = plant
        self.period_s = 1.0 / params.rate_hz
        self._rng = _rng(seed, 2)
        self.gyro_bias = params.gyro_bias_initial_std_rad_s * self._rng.standard_normal(3)
        self.accel_bias = params.accel_bias_initial_std_m_s2 * self._rng.standard_normal(3)
        self.elapsed_s = 0.0

    def _walk(self) -> None:
        root_dt = math.sqrt(self.period_s)
        self.gyro_bias += (self.p.gyro_bias_walk_rad_s_sqrt_s * root_dt
                           * self._rng.standard_normal(3))
        self.accel_bias += (self.p.accel_bias_walk_m_s2_sqrt_s * root_dt
                            * self._rng.standard_normal(3))
        self.elapsed_s += self.period_s

    def measure(self, z: np.ndarray, ddq: np.ndarray) -> ImuReading:
        p = self.p
        omega, force = imu_kinematics(z, ddq, p.distance_from_joint_m, self.plant.arm.length_m,
                                      self.plant.gravity_m_s2)
        noise = self._rng.standard_normal(9)
        quat = quat_multiply(bar_orientation(z[0], z[1]),
                             quat_from_rotvec(p.orientation_noise_std_rad * noise[:3]))
        reading = ImuReading(
            orientation_xyzw=quat / np.linalg.norm(quat),
            angular_velocity_rad_s=omega + self.gyro_bias + p.gyro_noise_std_rad_s * noise[3:6],
            linear_acceleration_m_s2=force + self.accel_bias + p.accel_noise_std_m_s2 * noise[6:],
            orientation_var=p.orientation_noise_std_rad**2,
            angular_velocity_var=(p.gyro_noise_std_rad_s**2 + p.gyro_bias_initial_std_rad_s**2
                                  + p.gyro_bias_walk_rad_s_sqrt_s**2 * self.elapsed_s),
            linear_acceleration_var=(p.accel_noise_std_m_s2**2 + p.accel_bias_initial_std_m_s2**2
                                     + p.accel_bias_walk_m_s2_sqrt_s**2 * self.elapsed_s),
        )
        self._walk()
        return reading


# ---- RTK-GPS -------------------------------------------------------------------------------

@dataclass
class RtkReading:
    position_m: np.ndarray   # ENU, world frame
    covariance_m2: np.ndarray  # 3x3


class RtkModel:
    """RTK fix of the antenna on the pendulum tip: p_tip + N(0, diag(σh², σh², σv²))."""

    def __init__(self, params: RtkParams, plant: PlantParams, seed: int) -> None:
        self.std_m = np.array([params.horizontal_std_m, params.horizontal_std_m,
                               params.vertical_std_m])
        self.plant = plant
        self.period_s = 1.0 / params.rate_hz
        self._rng = _rng(seed, 3)

    def measure(self, z: np.ndarray) -> RtkReading:
        tip = bar_point_world(z, self.plant, self.plant.pendulum.length_m)
        return RtkReading(tip + self.std_m * self._rng.standard_normal(3), np.diag(self.std_m**2))
