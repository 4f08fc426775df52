"""NMPC swing-up: a time-varying tracking NMPC around the minimum-time plan, by RTI.

The plan (control_nodes.min_time.plan_swing_up) takes the bar from rest to upright at rest in
K samples with |u| ≤ plan limit, a little below the swing-up limit, so that the tracking law
keeps torque to correct with. Each sample the nominal RTI (control_nodes.rti, the T-NMPC's own
machinery) solves

    min Σ_{i<N} ‖z_i − z*_{j+i}‖²_Q + R (u_i − u*_{j+i})² + ‖z_N − z*_{j+N}‖²_Q
    s.t. z_0 = ẑ,  z_{i+1} = F(z_i, u_i),  |u_i| ≤ τ_max (hard),  |θ̇0,i+1| ≤ θ̇0_max (soft)

with z*_j the plan (or its mirror image, θ → −θ, u → −u) at phase j, held at upright beyond
its end, and θ0 of the plan shifted to where the arm was when the phase was chosen.

**Phase.** At the start, and whenever the estimate leaves the plan's funnel (its phase-plane
distance d(ẑ, z*_j)² = Δθ1² + w_a Δθ̇0² + w_p Δθ̇1² above ``funnel``), or the plan has ended
with the bar outside the zone, the phase is chosen afresh: the j and mirror of the nearest
plan point, and the RTI guess is rolled out from ẑ along it. Otherwise j advances one sample a
period. Why one precomputed plan, re-phased, rather than a plan re-solved online: IPOPT takes
0.1–0.3 s for it here (10–30 periods), and a start off the plan, or a pendulum that a mass
mismatch has put behind it, joins the plan where it is nearest instead of chasing a point it
cannot reach (tests/test_nmpc_swing_up.py: every seeded start near hanging is caught, with
±10 % pendulum mass).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from control_nodes.codegen import compile_functions
from control_nodes.min_time import SwingUpPlan, plan_swing_up
from control_nodes.rti import NmpcDesign, NominalRti, build_rti_functions
from interfaces.config import Section, load_yaml
from interfaces.plant_params import PlantParams
from interfaces.units import wrap_angle

ARM_RATE_ROW = (2,)          # the soft state row: θ̇0
GUESS_LIMIT = 1e3            # a guess with a state beyond this has diverged (rad, rad/s)


@dataclass(frozen=True)
class NmpcSwingUpConfig:
    design: NmpcDesign
    torque_limit_nm: float          # hard bound on every planned input
    plan_torque_limit_nm: float     # the plan's bound (< torque_limit_nm: room to correct)
    arm_rate_limit_rad_s: float     # soft bound on the predicted θ̇0 (and the plan's)
    funnel: float                   # d² beyond which the phase is chosen afresh
    phase_weights: tuple[float, float, float]   # (1, w_a, w_p) on (Δθ1, Δθ̇0, Δθ̇1)
    zone_angle_rad: float           # the plan ended with |θ1| beyond this: start again


def load_nmpc_swing_up_config(plant: PlantParams, path: str | Path) -> NmpcSwingUpConfig:
    """The ``nmpc`` section of swing_up.yaml on this rig, within its swing-up limit u_s
    (ConfigError names file and key)."""
    root = Section(load_yaml(path), str(path))
    root.raw("fuzzy", dict)          # read by control_nodes.swing_up
    root.raw("energy", dict)
    root.raw("identify", dict)       # read by control_nodes.swing_up
    n = root.section("nmpc")
    u_max, torque = plant.torque_limit_nm, plant.swing_up_torque_nm
    plan_fraction = n.number("plan_torque_fraction", 0.1, 1.0)
    design = NmpcDesign(
        sample_time_s=plant.control_period_s,
        horizon=n.integer("horizon", 2, 200),
        substeps=n.integer("integrator_substeps", 1, 20),
        state_weights=tuple(n.numbers("state_weights", 4, 0.0, 1e6)),
        input_weight=n.positive("input_weight", 1e6) / u_max**2,
        terminal="stage", constrained_states=ARM_RATE_ROW,
        slack_weight_linear=n.positive("slack_weight_linear", 1e9),
        slack_weight_quadratic=n.positive("slack_weight_quadratic", 1e9),
    )
    config = NmpcSwingUpConfig(
        design=design, torque_limit_nm=torque, plan_torque_limit_nm=plan_fraction * torque,
        arm_rate_limit_rad_s=plant.arm_rate_limit_rad_s
        - n.number("arm_rate_margin_rad_s", 0.0, plant.arm_rate_limit_rad_s, ),
        funnel=n.positive("funnel", 1e6),
        phase_weights=(1.0, *n.numbers("phase_rate_weights", 2, 0.0, 10.0)),
        zone_angle_rad=n.number("zone_angle_rad", 0.0, math.pi, lo_open=True),
    )
    root.finish()
    return config


class NmpcSwingUp:
    """``feedback(ẑ) -> τ0`` when the estimate arrives, then ``prepare()`` for the next."""

    def __init__(self, plant: PlantParams, config: NmpcSwingUpConfig, *,
                 compiled: bool = True, plan: SwingUpPlan | None = None) -> None:
        self.config = config
        d = config.design
        self.horizon = d.horizon
        self.plan = plan or plan_swing_up(plant, d.sample_time_s, d.substeps,
                                          config.plan_torque_limit_nm,
                                          config.arm_rate_limit_rad_s)
        functions = build_rti_functions(plant, d)
        self.codegen = "interpreted"
        if compiled:
            functions, self.codegen = compile_functions(list(functions.values()),
                                                        f"swing_up_N{d.horizon}")
        self.rti = NominalRti(d, functions)
        self.u_upper = np.full(d.horizon, config.torque_limit_nm)
        self.z_upper = np.full(d.horizon, config.arm_rate_limit_rad_s)
        # the plan and its mirror, held at its last point beyond the end
        self._plans = {1: (self.plan.z, self.plan.u), -1: (-self.plan.z, -self.plan.u)}
        self.mirror, self.phase, self.arm_offset = 1, 0, 0.0
        self.feedback_us = 0.0
        self.rephased = 0
        self._started = False
        # one sample from rest, so that the first real one does not pay for cold code and data
        self.torque(np.array(self.plan.z[0]))
        self.rephased = 0             # phase chosen afresh (start included)
        self._started = False

    # ---- the reference ---------------------------------------------------------------------
    def window(self, phase: int, mirror: int, arm_offset: float):
        """(z* (N+1, 4), u* (N,)) from ``phase`` on; upright, zero torque beyond the end."""
        z_plan, u_plan = self._plans[mirror]
        k = self.plan.samples
        idx = np.minimum(np.arange(phase, phase + self.horizon + 1), k)
        zref = z_plan[idx].copy()
        zref[:, 0] += arm_offset
        steps = np.arange(phase, phase + self.horizon)
        uref = np.where(steps < k, u_plan[np.minimum(steps, k - 1)], 0.0)
        return zref, uref

    def distance2(self, z: np.ndarray, points: np.ndarray) -> np.ndarray:
        """d(z, z*)² for each plan point (θ1 wrapped: any branch)."""
        w = self.config.phase_weights
        return (w[0] * wrap_angle(z[1] - points[:, 1]) ** 2 + w[1] * (z[2] - points[:, 2]) ** 2
                + w[2] * (z[3] - points[:, 3]) ** 2)

    def nearest(self, z: np.ndarray) -> tuple[int, int, float]:
        """(mirror, phase, d²) of the plan point nearest the estimate."""
        best = (1, 0, math.inf)
        for mirror, (z_plan, _) in self._plans.items():
            d2 = self.distance2(z, z_plan)
            j = int(np.argmin(d2))
            if d2[j] < best[2]:
                best = (mirror, j, float(d2[j]))
        return best

    def _on_branch(self, z: np.ndarray, zref0: np.ndarray) -> np.ndarray:
        """ẑ with θ1 on the 2π branch of the reference's (the model is 2π-periodic in θ1)."""
        out = np.array(z, dtype=float)
        out[1] = zref0[1] + wrap_angle(out[1] - zref0[1])
        return out

    # ---- one sample ------------------------------------------------------------------------
    def choose_phase(self, z: np.ndarray) -> None:
        """Phase and mirror of the nearest plan point; the guess rolled out from ẑ along it."""
        self.mirror, self.phase, _ = self.nearest(z)
        self.arm_offset = float(z[0] - self._plans[self.mirror][0][self.phase, 0])
        zref, uref = self.window(self.phase, self.mirror, self.arm_offset)
        self.rti.initialize(self._on_branch(z, zref[0]), uref)
        self.rti.prepare(zref, uref)
        self.rephased += 1
        self._started = True

    def needs_new_phase(self, z: np.ndarray) -> bool:
        """Outside the funnel of the plan's point for now, or past its end outside the zone."""
        if not self._started:
            return True
        if self.phase >= self.plan.samples:
            return abs(wrap_angle(z[1])) > self.config.zone_angle_rad
        point = self._plans[self.mirror][0][self.phase:self.phase + 1]
        return float(self.distance2(z, point)[0]) > self.config.funnel

    def feedback(self, z_hat: np.ndarray) -> float:
        """τ0 for the estimate (prepare must have run for this sample, or the phase is new)."""
        start = time.perf_counter()
        z_hat = np.asarray(z_hat, dtype=float)
        if self.needs_new_phase(z_hat):
            self.choose_phase(z_hat)
        zref0 = self._plans[self.mirror][0][min(self.phase, self.plan.samples)]
        u = self.rti.feedback(self._on_branch(z_hat, zref0), self.u_upper, self.z_upper)
        self.feedback_us = (time.perf_counter() - start) * 1e6
        return min(max(u, -self.config.torque_limit_nm), self.config.torque_limit_nm)

    def prepare(self) -> None:
        """Shift the guess and prepare the next sample's QP along the plan (nothing after
        ``follow``: the next feedback chooses its phase afresh)."""
        if not self._started:
            return
        self.phase += 1
        self.rti.update()
        if not np.all(np.abs(self.rti.x) < GUESS_LIMIT):   # diverged: start afresh
            self._started = False
            return
        zref, uref = self.window(self.phase, self.mirror, self.arm_offset)
        self.rti.prepare(zref, uref)

    def restart(self) -> None:
        """Choose the phase and the guess afresh at the next estimate (a new swing-up)."""
        self._started = False

    def follow(self, z_hat: np.ndarray) -> float:
        """While another law is in charge: the plan's torque at its point nearest the estimate
        (no QP; the proposal a release would command for one period), and the next feedback
        chooses its phase afresh."""
        mirror, phase, _ = self.nearest(np.asarray(z_hat, dtype=float))
        self._started = False
        _, u_plan = self._plans[mirror]
        return float(u_plan[phase]) if phase < self.plan.samples else 0.0

    def torque(self, z: np.ndarray) -> float:
        """feedback then prepare: for simulation loops."""
        u = self.feedback(z)
        self.prepare()
        return u
