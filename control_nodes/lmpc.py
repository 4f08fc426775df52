"""The paper's linear MPC baseline (section 4.4), recomputed from our linearisation.

Augmented incremental model (28): v(k) = [z_δ(k); u(k−1)],
    v(k+1) = A_e v(k) + B_e Δu(k),  y(k) = C_e v(k),
    A_e = [[A_d, B_d], [0, 1]],  B_e = [B_d; 1],  C_e = [C W_y, 0],
with y = [θ0, θ1] as in (25) (in the units and weights of the parameter file). Over N steps
Y = F v(k) + H Δu₊ (F = [C_e A_e^i], H lower block-Toeplitz of C_e A_e^(i−j) B_e), and the
unconstrained minimiser of (27) J = ‖R_s − Y‖² + Δu₊ᵀ Γ Δu₊ is (29)
    Δu₊ = (HᵀH + Γ)⁻¹ Hᵀ (R_s − F v(k)).
Receding horizon, first move only, (31)–(33):  Δu(k) = K1 r(k) − K2 v(k) with
    K1 = e₁ᵀ (HᵀH + Γ)⁻¹ Hᵀ 𝟙_N  (proportional gain on the reference: the arm's set point),
    K2 = e₁ᵀ (HᵀH + Γ)⁻¹ Hᵀ F     (predictive state gain).
The LMPC runs at its own sample time (a parameter) and holds its torque in between.

Two structures (lmpc.yaml, ``structure``):

* ``cascade``, the paper's Fig. 8: the incremental MPC on the pendulum alone (y = θ1) and an
  outer loop on the arm, u = u_mpc + K_p (θ0_ref − θ0) + K_d (θ̇0_ref − θ̇0). With y = θ1 only the
  inner loop leaves two eigenvalues at 1 (the arm angle, and the torque integrator: Θ1(s) has a
  zero at s = 0, so a constant torque is invisible to it), which a proportional arm loop alone
  cannot move (``cascade_spectral_radius``: ρ = 1 for every K_p); the derivative term K_d is
  the smallest addition that stabilises it. K_p and K_d are chosen by a stated rule (lmpc.yaml).
* ``two_output``: y = [θ0, θ1] in one incremental MPC (unstable at 10 ms with N = 10: it runs
  at 40 ms), kept as a labelled extra.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from control_nodes.linear import discretize
from control_nodes.reference import Reference
from interfaces.config import Section, load_yaml
from interfaces.paths import LMPC_FILE
from interfaces.plant_model import linearize
from interfaces.plant_params import PlantParams
from interfaces.units import of_limit, wrap_angle

DEFAULT_LMPC_FILE = LMPC_FILE


STRUCTURES = ("cascade", "two_output")


@dataclass(frozen=True)
class LmpcDesign:
    sample_time_s: float
    horizon: int
    gamma: float
    output_scale: float           # 180/π for degrees
    output_weights: tuple[float, float]
    torque_limit_nm: float
    structure: str = "cascade"
    arm_gain_nm_per_rad: float = 0.0      # K_p of the cascade's arm loop
    arm_damping_nms: float = 0.0          # K_d


@dataclass(frozen=True)
class LmpcGains:
    a_e: np.ndarray
    b_e: np.ndarray
    k1: np.ndarray                # (2,) reference gain
    k2: np.ndarray                # (5,) state gain
    k_preview: np.ndarray         # (N·ny,) gain on R_s, the reference over the horizon (29)

    def closed_loop_eigenvalues(self) -> np.ndarray:
        """Eigenvalues of v(k+1) = (A_e − B_e K2) v(k) (regulation, r = 0)."""
        return np.linalg.eigvals(self.a_e - self.b_e @ self.k2[None, :])


def lmpc_gains(plant: PlantParams, design: LmpcDesign) -> LmpcGains:
    a, b = linearize(plant)
    ad, bd = discretize(a, b, design.sample_time_s)
    c = np.zeros((2, 4))
    c[0, 0], c[1, 1] = design.output_weights
    if design.structure == "cascade":        # the pendulum alone
        c = np.array([[0.0, design.output_weights[1], 0.0, 0.0]])
    c *= design.output_scale
    a_e = np.block([[ad, bd], [np.zeros((1, 4)), np.ones((1, 1))]])
    b_e = np.vstack([bd, [[1.0]]])
    c_e = np.hstack([c, np.zeros((c.shape[0], 1))])
    n = design.horizon
    powers = [np.eye(5)]
    for _ in range(n):
        powers.append(a_e @ powers[-1])
    ny = c.shape[0]
    f = np.vstack([c_e @ powers[i + 1] for i in range(n)])
    h = np.zeros((ny * n, n))
    for i in range(n):
        for j in range(i + 1):
            h[ny * i:ny * i + ny, j] = (c_e @ powers[i - j] @ b_e).ravel()
    first_row = np.linalg.solve(h.T @ h + design.gamma * np.eye(n), h.T)[0]
    # R_s = 𝟙_N ⊗ (W_y r): the reference enters in the same scaled units as y.
    k1 = first_row @ np.tile(c[:, :2], (n, 1))
    return LmpcGains(a_e, b_e, k1, first_row @ f, first_row)


def cascade_closed_loop(gains: LmpcGains, arm_gain: float, arm_damping: float) -> np.ndarray:
    """The cascade's closed loop on x = [z; u_mpc(k−1)]: u_mpc(k) = u_mpc(k−1) − K2 x,
    u(k) = u_mpc(k) − K_p θ0 − K_d θ̇0 (regulation), z⁺ = A_d z + B_d u."""
    ad, bd = gains.a_e[:4, :4], gains.a_e[:4, 4:5]
    mpc_row = np.eye(5)[4] - gains.k2
    torque_row = mpc_row - arm_gain * np.eye(5)[0] - arm_damping * np.eye(5)[2]
    m = np.zeros((5, 5))
    m[:4] = np.hstack([ad, np.zeros((4, 1))]) + bd @ torque_row[None, :]
    m[4] = mpc_row
    return m


def cascade_spectral_radius(gains: LmpcGains, arm_gain: float, arm_damping: float) -> float:
    return float(np.abs(np.linalg.eigvals(cascade_closed_loop(gains, arm_gain,
                                                               arm_damping))).max())


class LinearMpc:
    """Δu(k) = K1 r(k) − K2 v(k), u(k) = u(k−1) + Δu(k), clipped to the torque limit."""

    def __init__(self, plant: PlantParams, design: LmpcDesign) -> None:
        self.design = design
        self.gains = lmpc_gains(plant, design)
        self.u_prev = 0.0
        self.u_mpc = 0.0                  # the cascade's inner (incremental) torque
        self._next_update_s = -math.inf
        self.saturated = False

    def reset(self, u_prev: float = 0.0) -> None:
        """Start from the torque currently applied (bumpless hand-over)."""
        self.u_prev = u_prev
        self.u_mpc = u_prev
        self._next_update_s = -math.inf

    def torque(self, t: float, z: np.ndarray, reference: Reference | None = None) -> float:
        """The torque for state z at t. With a reference, the cascade sees all of it over its
        horizon (preview: R_s is the pendulum's reference θ1_ref(t + i Ts), i = 1..N, and the
        arm loop follows θ0_ref(t), θ̇0_ref(t)); the two-output variant takes θ0_ref(t) as its
        set point, as the paper's (31) does."""
        if t + 1e-9 >= self._next_update_s:
            zd = np.array([z[0], wrap_angle(z[1]), z[2], z[3]])
            limit = self.design.torque_limit_nm
            n, ts = self.design.horizon, self.design.sample_time_s
            zr = (reference.at(t + ts * np.arange(n + 1))[0] if reference is not None
                  else np.zeros((n + 1, 4)))
            if self.design.structure == "cascade":
                v = np.concatenate([zd, [self.u_mpc]])
                r_s = zr[1:, 1] * self.design.output_scale * self.design.output_weights[1]
                du = float(self.gains.k_preview @ r_s - self.gains.k2 @ v)
                self.u_mpc = min(max(self.u_mpc + du, -limit), limit)
                u = (self.u_mpc + self.design.arm_gain_nm_per_rad * (zr[0, 0] - zd[0])
                     + self.design.arm_damping_nms * (zr[0, 2] - zd[2]))
            else:
                v = np.concatenate([zd, [self.u_prev]])
                du = float(self.gains.k1 @ np.array([zr[0, 0], 0.0]) - self.gains.k2 @ v)
                u = self.u_prev + du
            self.saturated = abs(u) > limit
            self.u_prev = min(max(u, -limit), limit)
            self._next_update_s = t + self.design.sample_time_s
        return self.u_prev


def load_lmpc_design(plant: PlantParams, path: str | Path = DEFAULT_LMPC_FILE) -> LmpcDesign:
    """lmpc.yaml on this rig: the torque magnitudes (limit, arm gains) are fractions of the rig
    file's u_max, Γ is on (Δu / u_max)²."""
    root = Section(load_yaml(path), str(path))
    sec = root.section("lmpc")
    u_max = plant.torque_limit_nm
    units = sec.choice("output_units", ("rad", "deg"))
    structure = sec.choice("structure", STRUCTURES)
    arm = {}
    if structure == "cascade":
        arm = dict(arm_gain_nm_per_rad=of_limit(sec.number("arm_gain_per_rad", -1e3, 1e3), u_max),
                   arm_damping_nms=of_limit(sec.number("arm_damping_s_per_rad", -1e3, 1e3),
                                            u_max))
    design = LmpcDesign(
        structure=structure, **arm,
        sample_time_s=sec.number("sample_time_s", 0.001, 1.0),
        horizon=sec.integer("horizon", 1, 200),
        gamma=sec.positive("gamma_normalised", 1e8) / u_max**2,
        output_scale=180.0 / math.pi if units == "deg" else 1.0,
        output_weights=tuple(sec.numbers("output_weights", 2, 0.0, 1e6)),
        torque_limit_nm=of_limit(sec.number("torque_limit_fraction", 0.0, 1.0, lo_open=True),
                                 u_max),
    )
    root.finish()
    return design
