"""State estimation from the rig's sensors: an extended Kalman filter on the model.

State z = [θ0, θ1, θ̇0, θ̇1] (θ1 continuous, not wrapped). Every control period:

* predict with the model, z⁻ = F(z, τ) (RK4 over Ts with the measured arm torque),
  P⁻ = A P Aᵀ + Q with A = ∂F/∂z (one CasADi function, exact derivative). With the rig's
  ``estimator.command_delay`` the period is two steps: the torque before the new command for
  the command's delay d (``lockstep_command_delay_s``: the plant applies a command d after its
  samples' stamp), then the new one for Ts − d, Q shared between them in proportion;
* update with whatever arrived for that stamp from the rig's sensors, each an EKF update with
  H = ∂h/∂z (K = P Hᵀ (H P Hᵀ + R)⁻¹, z += K ν, P = (I − K H) P (I − K H)ᵀ + K R Kᵀ), one
  compiled CasADi function per sensor model h:
  encoders: θ0, θ1 (R = Δ²/12) and, with the rig's ``estimator.encoder_rates``, their
  differenced rates (R = (Δ/Ts)²/6); without them the rates come from the model alone, as on a
  rig with only its encoders. IMU orientation: θ0, θ1 (angles wrapped in the innovation),
  gyro: ω_b = (−θ̇1, −θ̇0 sinθ1, θ̇0 cosθ1), RTK: tip position.

Measurements with non-finite values are rejected and counted; so are samples older than the
last update (late or reordered), which are never fed back in time. With no data the filter
coasts on the model and its covariance grows; ``degraded`` says when σ(θ1) or σ(θ̇1) exceed
their limits.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from control_nodes.fast_call import BufferedFunction
from control_nodes.interrupt import deferred_interrupt
from interfaces.plant_model import casadi_bar_point, casadi_rk4
from interfaces.plant_params import PlantParams
from interfaces.settings import setting


@dataclass(frozen=True)
class EstimatorSettings:
    """The filter's settings besides the rig's own (its file's estimator section: the process
    noise, the encoders' rates, the command delay)."""
    initial_std: tuple[float, float, float, float] = setting(
        (0.05, 0.05, 0.5, 0.5), "initial std of the estimate (rad, rad/s)", lo=0.0, hi=10.0,
        length=4)
    encoder_rate_std_scale: float = setting(
        1.0, "scale of the differenced rates' std, (quantum / Ts) / sqrt(6)", lo=0.0, hi=100.0)
    degraded_theta1_std_rad: float = setting(
        0.05, "the estimate is degraded above this std of theta1", lo=1e-6, hi=10.0)
    degraded_rate_std_rad_s: float = setting(
        0.5, "... or above this std of dtheta1", lo=1e-6, hi=100.0)


@dataclass
class EstimatorCounters:
    updates: int = 0
    rejected_nonfinite: int = 0
    rejected_late: int = 0
    coasted_periods: int = 0


def angles_from_quaternion(q_xyzw) -> tuple[float, float]:
    """(θ0, θ1) from the bar's orientation R = Rz(θ0) R_{−x}(θ1)."""
    x, y, z, w = q_xyzw
    r00 = 1 - 2 * (y * y + z * z)
    r10 = 2 * (x * y + z * w)
    r21 = 2 * (y * z + x * w)
    r22 = 1 - 2 * (x * x + y * y)
    return math.atan2(r10, r00), math.atan2(-r21, r22)


@deferred_interrupt()
def ekf_prediction(plant: PlantParams, ts: float):
    """CasADi Function (z, τ, P, Q) -> (F(z, τ), A P Aᵀ + Q) with A = ∂F/∂z, F = RK4 over ts."""
    import casadi as ca

    rk4 = casadi_rk4(plant, ts)
    z, tau = ca.SX.sym("z", 4), ca.SX.sym("tau")
    p, q = ca.SX.sym("p", 4, 4), ca.SX.sym("q", 4, 4)
    z_next = rk4(z, tau)
    a = ca.jacobian(z_next, z)
    return ca.Function("ekf_prediction", [z, tau, p, q],
                       [z_next, ca.densify(a @ p @ a.T + q)],
                       ["z", "tau", "p", "q"], ["z_next", "p_next"])


@dataclass
class StateEstimator:
    plant: PlantParams
    settings: EstimatorSettings = field(default_factory=EstimatorSettings)

    def __post_init__(self) -> None:
        rig = self.plant.estimator
        self.ts = self.plant.control_period_s
        self.z = np.zeros(4)
        self.p = np.diag(np.square(self.settings.initial_std))
        self.q = np.diag(np.square(rig.process_std))
        self.stamp_ns: int | None = None
        self.counters = EstimatorCounters()
        res = 2 * math.pi / self.plant.encoder.counts_per_rev
        self.encoder_var = res * res / 12.0 + 1e-10
        rate_std = res / self.ts / math.sqrt(6.0) * self.settings.encoder_rate_std_scale
        self.encoder_rate_var = rate_std * rate_std + 1e-6
        # one step over Ts, or two: the torque before the command for its delay, then the new
        delay = self.plant.lockstep_command_delay_s if rig.command_delay else 0.0
        spans = [self.ts] if delay <= 0.0 else [delay, self.ts - delay]
        self._predict = []
        for span in spans:
            f = BufferedFunction(ekf_prediction(self.plant, span))
            f.inputs["q"][:] = (self.q * (span / self.ts)).ravel(order="F")
            self._predict.append(f)
        self.acting_nm = 0.0          # the torque in force at the estimate's stamp
        self.encoder_model = "encoders" if rig.encoder_rates else "positions"
        used = {self.encoder_model, *(("orientation", "gyro") if self.plant.imu else ()),
                *(("rtk",) if self.plant.rtk else ())}
        self._updates = {name: BufferedFunction(ekf_update(name, *model))
                         for name, model in measurement_models(self.plant).items()
                         if name in used}
        self._encoder_r = np.diag([self.encoder_var, self.encoder_var, self.encoder_rate_var,
                                   self.encoder_rate_var])

    # ---- bookkeeping -----------------------------------------------------------------------
    def initialize(self, z0: np.ndarray, stamp_ns: int, torque_nm: float = 0.0) -> None:
        """Start at z0 at stamp_ns, with torque_nm (the measured arm torque) in force."""
        self.acting_nm = float(torque_nm)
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
        """Propagate the estimate period by period up to stamp_ns with the measured shaft
        torque (the encoder's effort at stamp_ns: what acted at the end of the period). The
        model's input is the command, which for a DC motor is the shaft torque plus its
        back-EMF damping times θ̇0 (the model holds that damping). With the command's delay
        modelled, each period starts with the torque that was in force (``acting_nm``)."""
        if self.stamp_ns is None:
            self.stamp_ns = stamp_ns
            self.acting_nm = float(torque_nm)
            return
        period_ns = round(self.ts * 1e9)
        torques = (torque_nm,) if len(self._predict) == 1 else (self.acting_nm, torque_nm)
        while self.stamp_ns + period_ns // 2 < stamp_ns:
            for f, tau in zip(self._predict, torques):
                f.inputs["z"][:] = self.z
                f.inputs["tau"][0] = tau + self.plant.back_emf_damping_nms * self.z[2]
                f.inputs["p"][:] = self.p.ravel(order="F")
                f()
                self.z = f.outputs["z_next"].copy()
                self.p = f.view("p_next").copy()
            torques = (torque_nm,) * len(self._predict)
            self.stamp_ns += period_ns
        self.acting_nm = float(torque_nm)
        self.stamp_ns = max(self.stamp_ns, stamp_ns)

    def _update(self, name: str, measured, r: np.ndarray) -> None:
        f = self._updates[name]
        f.inputs["z"][:] = self.z
        f.inputs["p"][:] = self.p.ravel(order="F")
        f.inputs["y"][:] = measured
        f.inputs["r"][:] = r.ravel(order="F")
        f()
        self.z = f.outputs["z_next"].copy()
        self.p = f.view("p_next").copy()
        self.counters.updates += 1

    def update_encoders(self, position, velocity) -> None:
        """The encoders' angles, and their differenced rates if the rig fuses them."""
        if self.encoder_model == "positions":
            self._update("positions", (position[0], position[1]), self._encoder_r[:2, :2])
        else:
            self._update("encoders", (position[0], position[1], velocity[0], velocity[1]),
                         self._encoder_r)

    def update_orientation(self, q_xyzw, var: float) -> None:
        self._update("orientation", angles_from_quaternion(q_xyzw), np.eye(2) * max(var, 1e-10))

    def update_gyro(self, omega, var: float) -> None:
        self._update("gyro", omega, np.eye(3) * max(var, 1e-10))

    def update_rtk(self, position, covariance) -> None:
        self._update("rtk", position, np.asarray(covariance, dtype=float) + np.eye(3) * 1e-10)


@deferred_interrupt()
def measurement_models(plant: PlantParams) -> dict:
    """name -> (h(z), indices of angle outputs whose innovation is wrapped)."""
    import casadi as ca

    z = ca.SX.sym("z", 4)
    th1, w0, w1 = z[1], z[2], z[3]
    return {"encoders": (z, z, ()),
            "positions": (z, z[:2], ()),
            "orientation": (z, z[:2], (0, 1)),
            "gyro": (z, ca.vertcat(-w1, -w0 * ca.sin(th1), w0 * ca.cos(th1)), ()),
            "rtk": (z, casadi_bar_point(z, plant, plant.pendulum.length_m), ())}


@deferred_interrupt()
def ekf_update(name: str, z, h, wrapped: tuple[int, ...]):
    """CasADi Function (z, P, y, R) -> (z⁺, P⁺) for the measurement y = h(z) + v, v ~ N(0, R)."""
    import casadi as ca

    ny = h.shape[0]
    p, y, r = ca.SX.sym("p", 4, 4), ca.SX.sym("y", ny), ca.SX.sym("r", ny, ny)
    nu = y - h
    if wrapped:      # angles: the innovation wrapped to (−π, π]
        nu = ca.vertcat(*[ca.atan2(ca.sin(nu[i]), ca.cos(nu[i])) if i in wrapped else nu[i]
                          for i in range(ny)])
    hj = ca.jacobian(h, z)
    k = ca.solve(hj @ p @ hj.T + r, hj @ p).T
    i_kh = ca.SX.eye(4) - k @ hj
    return ca.Function(f"ekf_update_{name}", [z, p, y, r],
                       [z + k @ nu, ca.densify(i_kh @ p @ i_kh.T + k @ r @ k.T)],
                       ["z", "p", "y", "r"], ["z_next", "p_next"])
