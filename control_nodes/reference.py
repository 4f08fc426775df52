"""Dynamically feasible references z_ref(t) with the feedforward torque u_ff(t) that holds them.

The paper's feedforward (10) vanishes at θ1 = 0, and "θ0 oscillates while θ1 stays exactly 0"
is not a motion the pendulum can make (the θ1 equation would need θ̈0 = 0). Here the arm
follows θ0_ref(t) exactly and the pendulum the periodic solution θ1_ref(t) of its own equation
driven by that arm motion,

    m1 l0 r1 cosθ1 θ̈0 + J̄1 θ̈1 + d1 θ̇1 − J̄1 sinθ1 cosθ1 θ̇0² − m1 g r1 sinθ1 = 0,

found by Fourier collocation (harmonic balance). The feedforward is the arm equation solved for
the torque (inverse dynamics):

    u_ff = (J̄0 + J̄1 s1²) θ̈0 + m1 l0 r1 c1 θ̈1 + d0 θ̇0 + 2 J̄1 s1 c1 θ̇0 θ̇1 − m1 l0 r1 s1 θ̇1².
"""
from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np
import scipy.optimize

from interfaces.plant_params import PlantParams
from interfaces.settings import setting
from interfaces.units import wrap_angle


class Reference(ABC):
    """z_ref(t) (4,) and u_ff(t) (N·m), vectorised over an array of times."""

    @abstractmethod
    def at(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(len(t), 4) states and (len(t),) torques."""

    def horizon(self, t0: float, ts: float, steps: int) -> tuple[np.ndarray, np.ndarray]:
        """z_ref at t0 + i ts for i = 0..steps and u_ff at i = 0..steps−1."""
        z, u = self.at(t0 + ts * np.arange(steps + 1))
        return z, u[:-1]


class Upright(Reference):
    """Regulation: z_ref = 0, u_ff = 0."""

    def at(self, t):
        t = np.atleast_1d(t)
        return np.zeros((len(t), 4)), np.zeros(len(t))

    def horizon(self, t0: float, ts: float, steps: int) -> tuple[np.ndarray, np.ndarray]:
        return np.zeros((steps + 1, 4)), np.zeros(steps)        # no times to build


@dataclass
class _Series:
    """x(t) = a0 + Σ a_k cos kωt + b_k sin kωt with derivatives."""

    omega: float
    coeffs: np.ndarray  # [a0, a1..aK, b1..bK]

    def eval(self, t: np.ndarray):
        k_count = (len(self.coeffs) - 1) // 2
        k = np.arange(1, k_count + 1)
        a, b = self.coeffs[1:k_count + 1], self.coeffs[k_count + 1:]
        phase = np.outer(t, k) * self.omega
        cos, sin = np.cos(phase), np.sin(phase)
        kw = k * self.omega
        x = self.coeffs[0] + cos @ a + sin @ b
        dx = -sin @ (a * kw) + cos @ (b * kw)
        ddx = -(cos @ (a * kw**2) + sin @ (b * kw**2))
        return x, dx, ddx


class ArmOscillation(Reference):
    """θ0_ref(t) = −A cos(2π t / T) with the pendulum's periodic response and its feedforward."""

    def __init__(self, plant: PlantParams, amplitude_rad: float = math.radians(30.0),
                 period_s: float = 4.0, harmonics: int = 6) -> None:
        self.plant = plant
        self.amplitude_rad = amplitude_rad
        self.period_s = period_s
        self.omega = 2.0 * math.pi / period_s
        self.pendulum = self._solve_pendulum(harmonics)

    def _arm(self, t: np.ndarray):
        w, a = self.omega, self.amplitude_rad
        return -a * np.cos(w * t), a * w * np.sin(w * t), a * w * w * np.cos(w * t)

    def pendulum_residual(self, t: np.ndarray, th1, dth1, ddth1) -> np.ndarray:
        """Left side of the θ1 equation (0 on a feasible reference), N·m."""
        p = self.plant
        _, dth0, ddth0 = self._arm(t)
        s1, c1 = np.sin(th1), np.cos(th1)
        j1, mlr = p.pendulum_inertia_bar, p.coupling
        mgr = p.pendulum.mass_kg * p.gravity_m_s2 * p.pendulum.com_m
        return (mlr * c1 * ddth0 + j1 * ddth1 + p.pendulum.viscous_friction_nms * dth1
                - j1 * s1 * c1 * dth0**2 - mgr * s1)

    def _solve_pendulum(self, harmonics: int) -> _Series:
        t = np.linspace(0.0, self.period_s, 8 * harmonics, endpoint=False)

        def residual(coeffs):
            return self.pendulum_residual(t, *_Series(self.omega, coeffs).eval(t))

        sol = scipy.optimize.least_squares(residual, np.zeros(2 * harmonics + 1), xtol=1e-14,
                                           ftol=1e-14, gtol=1e-14)
        return _Series(self.omega, sol.x)

    def at(self, t):
        t = np.atleast_1d(np.asarray(t, dtype=float))
        p = self.plant
        th0, dth0, ddth0 = self._arm(t)
        th1, dth1, ddth1 = self.pendulum.eval(t)
        s1, c1 = np.sin(th1), np.cos(th1)
        j0, j1, mlr = p.arm_inertia_bar, p.pendulum_inertia_bar, p.coupling
        u = ((j0 + j1 * s1**2) * ddth0 + mlr * c1 * ddth1 + p.arm_damping_nms * dth0
             + 2.0 * j1 * s1 * c1 * dth0 * dth1 - mlr * s1 * dth1**2)
        return np.column_stack([th0, th1, dth0, dth1]), u


@dataclass(frozen=True)
class ReferenceSettings:
    """Which reference a stabiliser follows (the scenario chooses)."""
    reference: str = setting("upright", "upright, or arm_oscillation: theta0_ref = "
                             "-A cos(2 pi t / T)", choices=("upright", "arm_oscillation"))
    reference_amplitude_deg: float = setting(30.0, "A, the arm oscillation's amplitude",
                                             lo=0.0, hi=90.0)
    reference_period_s: float = setting(4.0, "T, its period (the paper's '2 pi x 60 t' is a "
                                        "typo)", lo=0.1, hi=600.0)

    def build(self, plant: PlantParams) -> Reference:
        if self.reference == "upright":
            return Upright()
        return ArmOscillation(plant, math.radians(self.reference_amplitude_deg),
                              self.reference_period_s)


class ArmBranch:
    """The state as a stabiliser sees it: θ1 in (−π, π], and θ0 on one turn of the arm.

    The arm is a continuous joint: after a swing-up it may be a turn or two away from its
    reference, and a stabiliser taking over should not unwind them. So while the stabiliser is
    not in charge the turn is the one nearest the reference, chosen afresh every sample; from
    the sample it takes charge it is kept, so an arm that passes ±π from its reference is seen
    to do so (θ0 − θ0_ref grows past π) instead of jumping by 2π, which would kick any loop
    with a term on the arm's angle."""

    def __init__(self) -> None:
        self.turns = 0

    def __call__(self, reference: Reference, t: float, z: np.ndarray, in_charge: bool
                 ) -> np.ndarray:
        ref0 = float(reference.at(np.array([t]))[0][0, 0])
        if not in_charge:
            self.turns = round((z[0] - ref0) / (2 * math.pi))
        return np.array([z[0] - 2 * math.pi * self.turns, wrap_angle(z[1]), z[2], z[3]])
