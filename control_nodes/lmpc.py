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
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from control_nodes.linear import discretize
from interfaces.config import Section, load_yaml
from interfaces.paths import LMPC_FILE
from interfaces.plant_model import linearize
from interfaces.plant_params import PlantParams
from interfaces.units import wrap_angle

DEFAULT_LMPC_FILE = LMPC_FILE


@dataclass(frozen=True)
class LmpcDesign:
    sample_time_s: float
    horizon: int
    gamma: float
    output_scale: float           # 180/π for degrees
    output_weights: tuple[float, float]
    torque_limit_nm: float


@dataclass(frozen=True)
class LmpcGains:
    a_e: np.ndarray
    b_e: np.ndarray
    k1: np.ndarray                # (2,) reference gain
    k2: np.ndarray                # (5,) state gain

    def closed_loop_eigenvalues(self) -> np.ndarray:
        """Eigenvalues of v(k+1) = (A_e − B_e K2) v(k) (regulation, r = 0)."""
        return np.linalg.eigvals(self.a_e - self.b_e @ self.k2[None, :])


def lmpc_gains(plant: PlantParams, design: LmpcDesign) -> LmpcGains:
    a, b = linearize(plant)
    ad, bd = discretize(a, b, design.sample_time_s)
    c = np.zeros((2, 4))
    c[0, 0], c[1, 1] = design.output_weights
    c *= design.output_scale
    a_e = np.block([[ad, bd], [np.zeros((1, 4)), np.ones((1, 1))]])
    b_e = np.vstack([bd, [[1.0]]])
    c_e = np.hstack([c, np.zeros((2, 1))])
    n = design.horizon
    powers = [np.eye(5)]
    for _ in range(n):
        powers.append(a_e @ powers[-1])
    f = np.vstack([c_e @ powers[i + 1] for i in range(n)])
    h = np.zeros((2 * n, n))
    for i in range(n):
        for j in range(i + 1):
            h[2 * i:2 * i + 2, j] = (c_e @ powers[i - j] @ b_e).ravel()
    first_row = np.linalg.solve(h.T @ h + design.gamma * np.eye(n), h.T)[0]
    # R_s = 𝟙_N ⊗ (W_y r): the reference enters in the same scaled units as y.
    k1 = first_row @ np.tile(c[:, :2], (n, 1))
    return LmpcGains(a_e, b_e, k1, first_row @ f)


class LinearMpc:
    """Δu(k) = K1 r(k) − K2 v(k), u(k) = u(k−1) + Δu(k), clipped to the torque limit."""

    def __init__(self, plant: PlantParams, design: LmpcDesign) -> None:
        self.design = design
        self.gains = lmpc_gains(plant, design)
        self.u_prev = 0.0
        self._next_update_s = -math.inf
        self.saturated = False

    def reset(self, u_prev: float = 0.0) -> None:
        """Start from the torque currently applied (bumpless hand-over)."""
        self.u_prev = u_prev
        self._next_update_s = -math.inf

    def torque(self, t: float, z: np.ndarray, theta0_ref: float = 0.0) -> float:
        if t + 1e-9 >= self._next_update_s:
            zd = np.array([z[0], wrap_angle(z[1]), z[2], z[3]])
            v = np.concatenate([zd, [self.u_prev]])
            du = float(self.gains.k1 @ np.array([theta0_ref, 0.0]) - self.gains.k2 @ v)
            u = self.u_prev + du
            limit = self.design.torque_limit_nm
            self.saturated = abs(u) > limit
            self.u_prev = min(max(u, -limit), limit)
            self._next_update_s = t + self.design.sample_time_s
        return self.u_prev


def load_lmpc_design(plant: PlantParams, path: str | Path = DEFAULT_LMPC_FILE) -> LmpcDesign:
    root = Section(load_yaml(path), str(path))
    sec = root.section("lmpc")
    units = sec.choice("output_units", ("rad", "deg"))
    design = LmpcDesign(
        sample_time_s=sec.number("sample_time_s", 0.001, 1.0),
        horizon=sec.integer("horizon", 1, 200),
        gamma=sec.positive("gamma", 1e6),
        output_scale=180.0 / math.pi if units == "deg" else 1.0,
        output_weights=tuple(sec.numbers("output_weights", 2, 0.0, 1e6)),
        torque_limit_nm=sec.number("torque_limit_nm", 0.0, plant.torque_limit_nm, lo_open=True),
    )
    root.finish()
    return design
