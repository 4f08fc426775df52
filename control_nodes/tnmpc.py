"""The tube-based NMPC: u = u_ff + u_co + u_nm (paper section 4), as a coherent tube MPC.

* u_ff: the feedforward of a dynamically feasible reference (control_nodes.reference);
* u_nm: the nominal NMPC's correction, ū_0 − u_ff, where ū_0 is the RTI's first input for the
  nominal state z̄ (control_nodes.rti) under the tube-tightened bounds (control_nodes.tube);
* u_co = K(t_k) (ẑ − z̄): the ancillary gain of the LMI (control_nodes.ancillary_gain).

The nominal state evolves by the nominal model, z̄⁺ = F(z̄, ū_0), and is re-centred on the
estimate (z̄ = ẑ) only when the error leaves the tube's outer box T_N ⊕ D (Mayne et al.). The
paper's z̄(t_k) = ẑ(t_k) at every step would make u_co vanish identically.
"""
from __future__ import annotations

import itertools
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from control_nodes.ancillary_gain import (AncillaryGain, ParameterBox, design_ancillary_gain,
                                         scaled_plant)
from control_nodes.codegen import compile_functions
from control_nodes.reference import Reference, Upright
from control_nodes.rti import NmpcDesign, NominalRti, build_rti_functions
from control_nodes.tube import ZonotopeTube, casadi_tube
from interfaces.config import Section, load_yaml
from interfaces.paths import TNMPC_FILE
from interfaces.plant_params import PlantParams

DEFAULT_TNMPC_FILE = TNMPC_FILE
CONSTRAINED_STATES = (2,)   # θ̇0 carries the state constraint (θ0 is a continuous joint)


@dataclass(frozen=True)
class TnmpcConfig:
    nmpc: NmpcDesign
    box: ParameterBox
    q_lqr: np.ndarray
    r_lqr: np.ndarray
    input_budget_nm: float
    torque_limit_nm: float
    state_limits: np.ndarray        # (4,), inf where unconstrained
    disturbance_half: np.ndarray    # the random part of W_e
    mismatch_region: tuple[float, float, float]
    estimate_half: np.ndarray
    input_reserve_nm: float


@dataclass
class TnmpcStep:
    """One sample's result and health."""

    u: float
    u_ff: float
    u_nm: float
    u_co: float
    success: bool
    recentred: bool
    input_upper_nm: float           # tightened |ū_0| bound
    tube_half_widths: np.ndarray    # outer box T_N
    feedback_us: float
    qp_status: str
    slack: float


def load_tnmpc_config(plant: PlantParams, path: str | Path = DEFAULT_TNMPC_FILE) -> TnmpcConfig:
    root = Section(load_yaml(path), str(path))
    n, c, a, t = (root.section(k) for k in ("nmpc", "constraints", "ancillary", "tube"))
    torque = c.number("torque_limit_nm", 0.0, plant.torque_limit_nm, lo_open=True)
    design = NmpcDesign(
        sample_time_s=n.number("sample_time_s", 1e-3, 1.0),
        horizon=n.integer("horizon", 2, 200),
        substeps=n.integer("integrator_substeps", 1, 20),
        state_weights=tuple(n.numbers("state_weights", 4, 0.0, 1e6)),
        input_weight=n.positive("input_weight", 1e6),
        terminal=n.choice("terminal_weight", ("lqr", "stage")),
        constrained_states=CONSTRAINED_STATES,
        slack_weight_linear=n.positive("slack_weight_linear", 1e9),
        slack_weight_quadratic=n.positive("slack_weight_quadratic", 1e9),
        qp_solver=n.choice("qp_solver", ("daqp", "qrqp")),
    )
    limits = np.full(4, np.inf)
    limits[2] = c.positive("arm_rate_limit_rad_s", 1000.0)
    angle = a.numbers("pendulum_angle_range_rad", 2, 0.0, 1.5)
    mass = a.numbers("pendulum_mass_scale_range", 2, 0.1, 10.0)
    for name, (lo, hi) in (("pendulum_angle_range_rad", angle),
                           ("pendulum_mass_scale_range", mass)):
        if not lo < hi:
            raise a.error(name, f"must be an increasing pair, got [{lo}, {hi}]")
    config = TnmpcConfig(
        nmpc=design, box=ParameterBox(tuple(angle), tuple(mass)),
        q_lqr=np.diag(a.numbers("q_lqr", 4, 0.0, 1e6)),
        r_lqr=np.array([[a.positive("r_lqr", 1e6)]]),
        input_budget_nm=a.positive("input_budget_nm", torque),
        torque_limit_nm=torque, state_limits=limits,
        disturbance_half=np.array(t.numbers("disturbance_half_widths", 4, 0.0, 10.0)),
        mismatch_region=tuple(t.numbers("mismatch_region", 3, 0.0, 1000.0)),
        estimate_half=np.array(t.numbers("estimate_half_widths", 4, 0.0, 10.0)),
        input_reserve_nm=t.number("input_reserve_nm", 0.0, torque),
    )
    root.finish()
    return config


def mismatch_bound(plant: PlantParams, config: TnmpcConfig, points: int = 7) -> np.ndarray:
    """max |F_true(z, u) − F_nom(z, u)| per component over the region and the mass box."""
    from interfaces.plant_model import rk4_step

    th1, dth0, dth1 = config.mismatch_region
    grid = itertools.product(np.linspace(-th1, th1, points), np.linspace(-dth0, dth0, points),
                             np.linspace(-dth1, dth1, points),
                             np.linspace(-config.torque_limit_nm, config.torque_limit_nm, 5))
    plants = [scaled_plant(plant, s) for s in config.box.pendulum_mass_scale]
    worst = np.zeros(4)
    ts = config.nmpc.sample_time_s
    for a, b, c, u in grid:
        z = np.array([0.0, a, b, c])
        nominal = rk4_step(z, u, ts, plant)
        for true in plants:
            worst = np.maximum(worst, np.abs(rk4_step(z, u, ts, true) - nominal))
    return worst


@dataclass(frozen=True)
class TubeSets:
    """W_e, D and V as used by the tube (derived at start-up, reported in diagnostics)."""

    w_half: np.ndarray
    d_half: np.ndarray
    v_nm: float
    limit_half: np.ndarray        # T_inf, the tube's limit
    limit_k_nm: float             # max |K e| over T_inf


def derive_tube_sets(plant: PlantParams, config: TnmpcConfig, ancillary: AncillaryGain,
                     steps: int = 600) -> TubeSets:
    """W_e = W_dist + mismatch; T_inf by propagation; D = T_inf + estimate; V = K T_inf + reserve."""
    w = config.disturbance_half + mismatch_bound(plant, config)
    probe = ZonotopeTube(w, np.zeros(4), config.state_limits, config.torque_limit_nm, 0.0)
    half, k_margin = np.zeros(4), 0.0
    for theta1 in np.linspace(*config.box.pendulum_angle_rad, 4):
        gain = ancillary.gain(theta1)
        bounds = probe.propagate(ancillary.closed_loops(gain), gain, steps)
        half = np.maximum(half, bounds.half_widths[-1])
        k_margin = max(k_margin, float(bounds.input_margin_nm[-1]))
    return TubeSets(w, half + config.estimate_half, k_margin + config.input_reserve_nm,
                    half, k_margin)


class TubeNmpc:
    """Call ``feedback(t, ẑ)`` when the estimate arrives, then ``prepare(t + Ts)``."""

    def __init__(self, plant: PlantParams, config: TnmpcConfig,
                 reference: Reference | None = None, *, compiled: bool = True,
                 tightening: bool = True) -> None:
        """tightening=False gives the QP the original constraints (for comparison); the tube
        still decides when to re-centre."""
        self.plant, self.config = plant, config
        self.reference = reference or Upright()
        d = config.nmpc
        self.ts, self.horizon = d.sample_time_s, d.horizon
        self.ancillary: AncillaryGain = design_ancillary_gain(
            plant, config.box, d.sample_time_s, config.q_lqr, config.r_lqr,
            config.input_budget_nm)
        self.sets = derive_tube_sets(plant, config, self.ancillary)
        self.tightening = tightening
        scale = 1.0 if tightening else 0.0
        self.tube = ZonotopeTube(scale * self.sets.w_half, scale * self.sets.d_half,
                                 config.state_limits, config.torque_limit_nm,
                                 scale * self.sets.v_nm)
        functions = build_rti_functions(plant, d)
        functions["tnmpc_feedback_data"] = self._feedback_data_function(functions)
        how = "interpreted"
        if compiled:
            functions, how = compile_functions(list(functions.values()),
                                               f"tnmpc_N{d.horizon}")
        self.codegen = how
        self.rti = NominalRti(d, functions, functions["tnmpc_feedback_data"])
        self.z_nominal = np.zeros(4)
        self._e_bound = np.full(4, np.inf)
        self._uref0 = 0.0
        self.recentre_count = 0

    def _feedback_data_function(self, rti_functions: dict):
        """tube(θ1) and the RTI's feedback data in one function: one call per sample."""
        import casadi as ca

        d = self.config.nmpc
        tube_fn = casadi_tube(self.ancillary, self.tube, d.constrained_states, d.horizon)
        data_fn = rti_functions["rti_feedback_data"]
        syms = [ca.SX.sym(name, data_fn.sparsity_in(i)) for i, name in
                enumerate(data_fn.name_in()[:7])]
        theta1 = ca.SX.sym("theta1")
        gain, half, k_margin, u_upper, z_upper = tube_fn(theta1)
        outs = data_fn(*syms, u_upper, z_upper)
        return ca.Function("tnmpc_feedback_data", [*syms, theta1],
                           [*outs, ca.densify(gain), ca.densify(half[:, -1]),
                            ca.densify(u_upper[0])],
                           [*data_fn.name_in()[:7], "theta1"],
                           [*data_fn.name_out(), "K", "half_N", "u_upper0"])

    # ---- life cycle ------------------------------------------------------------------------
    def reset(self, t: float, z_hat: np.ndarray) -> None:
        """Start (or restart) at the estimate: z̄ = ẑ, guess from the reference's feedforward."""
        self.z_nominal = np.asarray(z_hat, dtype=float).copy()
        zref, uref = self.reference.horizon(t, self.ts, self.horizon)
        self.rti.initialize(self.z_nominal, uref)
        self._e_bound = np.full(4, np.inf)
        self._prepare_at(zref, uref)

    def _prepare_at(self, zref: np.ndarray, uref: np.ndarray) -> None:
        self._uref0 = float(uref[0])
        self.rti.prepare(zref, uref)

    def prepare(self, t_next: float) -> None:
        """Preparation phase for the sample at t_next (after this sample's feedback)."""
        self.rti.update()
        self._prepare_at(*self.reference.horizon(t_next, self.ts, self.horizon))

    def feedback(self, t: float, z_hat: np.ndarray) -> TnmpcStep:
        """Feedback phase: u for the estimate ẑ at time t (prepare must have run for t)."""
        start = time.perf_counter()
        z_hat = np.asarray(z_hat, dtype=float)
        error = z_hat - self.z_nominal
        recentred = bool(np.any(np.abs(error) > self._e_bound))
        if recentred:
            self.z_nominal = z_hat.copy()
            error = np.zeros(4)
            self.recentre_count += 1
        fb = self.rti.fb
        fb.inputs["z0"][:] = self.z_nominal
        fb.inputs["theta1"][0] = z_hat[1]
        fb()
        u_bar = self.rti.solve()
        gain, half_n = fb.outputs["K"], fb.outputs["half_N"].copy()
        self._e_bound = (half_n if self.tightening else self.sets.limit_half) + self.sets.d_half
        u_co = float(gain @ error)
        u_ff = self._uref0
        u = u_bar + u_co
        self.z_nominal = self.rti.predict(self.z_nominal, u_bar)
        return TnmpcStep(u=u, u_ff=u_ff, u_nm=u_bar - u_ff, u_co=u_co,
                         success=self.rti.success, recentred=recentred,
                         input_upper_nm=float(fb.outputs["u_upper0"][0]),
                         tube_half_widths=half_n,
                         feedback_us=(time.perf_counter() - start) * 1e6,
                         qp_status=self.rti.status, slack=self.rti.slack)

    def step(self, t: float, z_hat: np.ndarray) -> TnmpcStep:
        """Feedback at t, then the preparation for t + Ts (for simulation loops)."""
        result = self.feedback(t, z_hat)
        self.prepare(t + self.ts)
        return result
