"""State estimation from the rig's sensors: an extended Kalman filter on the model.

State z = [θ0, θ1, θ̇0, θ̇1] (θ1 continuous, not wrapped). Every control period:

* predict with the model, z⁻ = F(z, τ) (RK4 over Ts with the measured arm torque),
  P⁻ = A P Aᵀ + Q with A = ∂F/∂z by central differences;
* update with whatever arrived for that stamp, each an EKF update
  (K = P Hᵀ (H P Hᵀ + R)⁻¹, z += K ν, P = (I − K H) P (I − K H)ᵀ + K R Kᵀ):
  encoders: θ0, θ1 (R = Δ²/12 + their differenced rates), IMU orientation: θ0, θ1 (angles
  wrapped in the innovation), gyro: ω_b = (−θ̇1, −θ̇0 sinθ1, θ̇0 cosθ1), RTK: tip position.

Measurements with non-finite values are rejected and counted; so are samples older than the
last update (late or reordered), which are never fed back in time. With no data the filter
coasts on the model and its covariance grows; ``degraded`` says when σ(θ1) or σ(θ̇1) exceed
their limits.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from interfaces.plant_model import bar_point_world, rk4_step
from interfaces.plant_params import PlantParams


@dataclass(frozen=True)
class EstimatorSettings:
    process_std: tuple[float, float, float, float] = (1e-4, 1e-4, 0.05, 0.1)  # per period
    initial_std: tuple[float, float, float, float] = (0.05, 0.05, 0.5, 0.5)
    encoder_rate_std_scale: float = 1.0      # × (Δ / Ts) / √6 for the differenced rates
    degraded_theta1_std_rad: float = 0.05
    degraded_rate_std_rad_s: float = 0.5


@dataclass
class EstimatorCounters:
    updates: int = 0
    rejected_nonfinite: int = 0
    rejected_late: int = 0
    coasted_periods: int = 0


def _wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def angles_from_quaternion(q_xyzw) -> tuple[float, float]:
    """(θ0, θ1) from the bar's orientation R = Rz(θ0) R_{−x}(θ1)."""
    x, y, z, w = q_xyzw
    r00 = 1 - 2 * (y * y + z * z)
    r10 = 2 * (x * y + z * w)
    r21 = 2 * (y * z + x * w)
    r22 = 1 - 2 * (x * x + y * y)
    return math.atan2(r10, r00), math.atan2(-r21, r22)


@dataclass
class StateEstimator:
    plant: PlantParams
    settings: EstimatorSettings = field(default_factory=EstimatorSettings)

    def __post_init__(self) -> None:
        self.ts = self.plant.control_period_s
        self.z = np.zeros(4)
        self.p = np.diag(np.square(self.settings.initial_std))
        self.q = np.diag(np.square(self.settings.process_std))
        self.stamp_ns: int | None = None
        self.counters = EstimatorCounters()
        res = 2 * math.pi / self.plant.encoder.counts_per_rev
        self.encoder_var = res * res / 12.0 + 1e-10
        rate_std = res / self.ts / math.sqrt(6.0) * self.settings.encoder_rate_std_scale
        self.encoder_rate_var = rate_std * rate_std + 1e-6

    # ---- bookkeeping -----------------------------------------------------------------------
    def initialize(self, z0: np.ndarray, stamp_ns: int) -> None:
        self.z = np.asarray(z0, dtype=float).copy()
        self.p = np.diag(np.square(self.settings.initial_std))
        self.stamp_ns = stamp_ns

    def accept(self, stamp_ns: int, values) -> bool:
        """False (and counted) for non-finite values or a stamp older than the estimate's."""
        if not all(math.isfinite(v) for v in values):
            self.counters.rejected_nonfinite += 1
            return False
        if self.stamp_ns is not None and stamp_ns < self.stamp_ns:
            self.counters.rejected_late += 1
            return False
        return True

    @property
    def std(self) -> np.ndarray:
        return np.sqrt(np.maximum(np.diag(self.p), 0.0))

    @property
    def degraded(self) -> bool:
        s = self.std
        return bool(s[1] > self.settings.degraded_theta1_std_rad
                    or s[3] > self.settings.degraded_rate_std_rad_s)

    # ---- the filter ------------------------------------------------------------------------
    def predict_to(self, stamp_ns: int, torque_nm: float) -> None:
        """Propagate the estimate period by period up to stamp_ns."""
        if self.stamp_ns is None:
            self.stamp_ns = stamp_ns
            return
        period_ns = round(self.ts * 1e9)
        while self.stamp_ns + period_ns // 2 < stamp_ns:
            a = self._jacobian(self.z, torque_nm)
            self.z = rk4_step(self.z, torque_nm, self.ts, self.plant)
            self.p = a @ self.p @ a.T + self.q
            self.stamp_ns += period_ns
        self.stamp_ns = max(self.stamp_ns, stamp_ns)

    def _jacobian(self, z: np.ndarray, tau: float) -> np.ndarray:
        a = np.empty((4, 4))
        for i, h in enumerate((1e-6, 1e-6, 1e-5, 1e-5)):
            dz = np.zeros(4)
            dz[i] = h
            a[:, i] = (rk4_step(z + dz, tau, self.ts, self.plant)
                       - rk4_step(z - dz, tau, self.ts, self.plant)) / (2 * h)
        return a

    def _update(self, residual: np.ndarray, h: np.ndarray, r: np.ndarray) -> None:
        s = h @ self.p @ h.T + r
        k = np.linalg.solve(s, h @ self.p).T
        self.z = self.z + k @ residual
        i_kh = np.eye(4) - k @ h
        self.p = i_kh @ self.p @ i_kh.T + k @ r @ k.T
        self.counters.updates += 1

    def update_encoders(self, position, velocity) -> None:
        h = np.eye(4)
        residual = np.array([position[0], position[1], velocity[0], velocity[1]]) - self.z
        r = np.diag([self.encoder_var, self.encoder_var, self.encoder_rate_var,
                     self.encoder_rate_var])
        self._update(residual, h, r)

    def update_orientation(self, q_xyzw, var: float) -> None:
        theta0, theta1 = angles_from_quaternion(q_xyzw)
        residual = np.array([_wrap(theta0 - self.z[0]), _wrap(theta1 - self.z[1])])
        h = np.zeros((2, 4))
        h[0, 0] = h[1, 1] = 1.0
        self._update(residual, h, np.eye(2) * max(var, 1e-10))

    def update_gyro(self, omega, var: float) -> None:
        _, th1, w0, w1 = self.z
        s1, c1 = math.sin(th1), math.cos(th1)
        predicted = np.array([-w1, -w0 * s1, w0 * c1])
        h = np.array([[0.0, 0.0, 0.0, -1.0],
                      [0.0, -w0 * c1, -s1, 0.0],
                      [0.0, -w0 * s1, c1, 0.0]])
        self._update(np.asarray(omega, dtype=float) - predicted, h, np.eye(3) * max(var, 1e-10))

    def update_rtk(self, position, covariance) -> None:
        length = self.plant.pendulum.length_m
        predicted = bar_point_world(self.z, self.plant, length)
        h = np.zeros((3, 4))
        for i, d in ((0, 1e-6), (1, 1e-6)):
            dz = np.zeros(4)
            dz[i] = d
            h[:, i] = (bar_point_world(self.z + dz, self.plant, length)
                       - bar_point_world(self.z - dz, self.plant, length)) / (2 * d)
        self._update(np.asarray(position, dtype=float) - predicted, h,
                     np.asarray(covariance, dtype=float) + np.eye(3) * 1e-10)
