"""The tube-based NMPC: u = u_ff + u_co + u_nm (paper section 4), as a coherent tube MPC.

* u_ff: the feedforward of a dynamically feasible reference (control_nodes.reference);
* u_nm: the nominal NMPC's correction, ū_0 − u_ff, where ū_0 is the RTI's first input for the
  nominal state z̄ (control_nodes.rti) under the tube-tightened bounds (control_nodes.tube);
* u_co = K(t_k) (ẑ − z̄): the ancillary gain of the LMI (control_nodes.ancillary_gain).

The nominal state evolves by the nominal model, z̄⁺ = F(z̄, ū_0), and is re-centred on the
estimate (z̄ = ẑ) only when the error e = ẑ − z̄ leaves D, the set the tightening covers
(Mayne et al.). The paper's z̄(t_k) = ẑ(t_k) at every step would make u_co vanish identically.

**Tightening and re-centring, consistent.** Let T_∞ be the tube's limit (the error set the
ancillary law keeps a W_e-disturbed error in, propagated from {0}), Est the estimate's error box,
and D = {e : |e_i| ≤ d_i, |κ_j e| ≤ v_j for every grid gain κ_j}, with d the box hull and v_j
the support along κ_j of T_∞ ⊕ Est, so T_∞ ⊕ Est ⊆ D. The controller re-centres exactly when
e_k ∉ D, so e_k ∈ D at every sample. The tightening is Z̄_i = Z ⊖ (D ⊕ Est) ⊖ T_i (componentwise
z_max − d − est − h_i) and Ū_i = U ⊖ V ⊖ K T_i with V = max_j v_j + reserve. Input: u_k = ū_k +
sat_V(K(θ1) e_k); for e ∈ D and K = (1 − s) κ_j + s κ_{j+1}, |K e| ≤ max(v_j, v_{j+1}) < V, so
the saturation is inactive on D and |u_k| ≤ |ū_k| + V ≤ u_max at every sample, in D or not.
State: without a re-centre, z̄_k is the previous plan's stage-1 state, |z̄_k| ≤ z_max − d − est
− h_1, and the true state z_k = ẑ_k − ε_k (ε_k ∈ Est) has z_k − z̄_k = e_k − ε_k ∈ D ⊕ Est, so
|z_k| ≤ z_max. This assumes the slack of the soft state constraint at zero, the RTI's
linearised stage-1 state equal to F(z̄, ū) and the estimate's error within Est (none of them
checked online); that e stays in D without re-centring is not proven (a box-and-gain hull of
T_∞ is not invariant): re-centres are counted.

**Constraints and terminal ingredients.** Z constrains |θ̇0| (the arm-rate limit) and the
pendulum to the certified region, |θ1| ≤ the grid's last angle and |θ̇1| ≤ the rate bound W_e's
mismatch is taken over, so a state that meets Z is one the certificate and W_e speak for; θ0 is
a continuous joint. The terminal cost is the LQR cost-to-go P̄_N, the terminal set Z̄_N the
maximal output-admissible set of that LQR law within the T_∞-tightened constraints
(control_nodes.terminal_set): invariant and admissible on the linearisation. Recursive
feasibility (the slack stays at zero once a QP needed none) is not proven for the nonlinear
model: the Monte Carlo measures it (ros_ws.studies.tube_montecarlo).
"""
from __future__ import annotations

import itertools
import math
import time
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from control_nodes.ancillary_gain import (
    AncillaryGain,
    SchedulingGrid,
    design_ancillary_gain,
    scaled_plant,
)
from control_nodes.codegen import compile_functions
from control_nodes.interrupt import deferred_interrupt
from control_nodes.linear import discretize
from control_nodes.reference import Reference, Upright
from control_nodes.rti import NmpcDesign, NominalRti, build_rti_functions, terminal_lqr
from control_nodes.terminal_set import TerminalSet, cached_maximal_admissible_set
from control_nodes.tube import ZonotopeTube, casadi_tube
from interfaces.config import Section, load_yaml
from interfaces.paths import TNMPC_FILE
from interfaces.plant_model import linearize
from interfaces.plant_params import PlantParams
from interfaces.units import of_limit, wrap_angle

DEFAULT_TNMPC_FILE = TNMPC_FILE
# θ1, θ̇0 and θ̇1 carry state constraints; θ0 is a continuous joint (no stop: Table 1's
# [−π, π] is the range angles are written in)
CONSTRAINED_STATES = (1, 2, 3)
# a guess with a state beyond this (rad, rad/s) has diverged: it is rolled out afresh
GUESS_LIMIT = 1e3


@dataclass(frozen=True)
class TnmpcConfig:
    nmpc: NmpcDesign
    grid: SchedulingGrid
    q_lqr: np.ndarray
    r_lqr: np.ndarray
    input_budget_nm: float
    design_margin: float            # Qd = Q + δ I in the LMI: (15) holds for Q with room δ
    torque_limit_nm: float
    state_limits: np.ndarray        # (4,), inf where unconstrained: Z
    terminal_set: bool              # Z̄_N (control_nodes.terminal_set), or only the weight
    disturbance_half: np.ndarray    # the random part of W_e
    pendulum_rate_bound_rad_s: float   # |θ̇1| of the region W_e's mismatch is taken over
    estimate_half: np.ndarray
    input_reserve_nm: float


@dataclass
class TnmpcStep:
    """One sample's result and health."""

    u: float
    u_ff: float
    u_nm: float
    u_co: float
    success: bool                   # this sample's QP gave a feasible step
    plan_ok: bool                   # ... or the shifted plan of the last solved QP still covers it
    recentred: bool
    input_upper_nm: float           # tightened |ū_0| bound
    tube_half_widths: np.ndarray    # outer box T_N
    feedback_us: float
    qp_status: str
    slack: float


def load_tnmpc_config(plant: PlantParams, path: str | Path = DEFAULT_TNMPC_FILE) -> TnmpcConfig:
    """tnmpc.yaml on this rig: its magnitudes are fractions of the rig file's limits (the
    command's limit u_max, the arm and pendulum rate limits); the input weights are on u/u_max."""
    root = Section(load_yaml(path), str(path))
    n, c, a, t = (root.section(k) for k in ("nmpc", "constraints", "ancillary", "tube"))
    u_max = plant.torque_limit_nm
    torque = of_limit(c.number("torque_limit_fraction", 0.0, 1.0, lo_open=True), u_max)
    design = NmpcDesign(
        sample_time_s=n.number("sample_time_s", 1e-3, 1.0),
        horizon=n.integer("horizon", 2, 200),
        substeps=n.integer("integrator_substeps", 1, 20),
        state_weights=tuple(n.numbers("state_weights", 4, 0.0, 1e6)),
        input_weight=n.positive("input_weight", 1e6) / u_max**2,
        terminal=n.choice("terminal_weight", ("lqr", "stage")),
        constrained_states=CONSTRAINED_STATES,
        slack_weight_linear=n.positive("slack_weight_linear", 1e9),
        slack_weight_quadratic=n.positive("slack_weight_quadratic", 1e9),
        qp_solver=n.choice("qp_solver", ("daqp", "qrqp")),
    )
    limits = np.full(4, np.inf)
    limits[2] = of_limit(c.number("arm_rate_limit_fraction", 0.0, 1.0, lo_open=True),
                         plant.arm_rate_limit_rad_s)
    terminal_set = n.choice("terminal_set", ("maximal_admissible", "none"))
    angles = a.raw("pendulum_angle_grid_rad", list)
    if len(angles) < 2 or not all(isinstance(v, (int, float)) and not isinstance(v, bool)
                                  and 0.0 <= v <= 1.5 for v in angles) \
            or any(y <= x for x, y in zip(angles, angles[1:])):
        raise a.error("pendulum_angle_grid_rad", f"must be at least 2 increasing numbers in "
                      f"[0, 1.5] rad, got {angles!r}")
    mass = a.numbers("pendulum_mass_scale_range", 2, 0.1, 10.0)
    if not mass[0] < mass[1]:
        raise a.error("pendulum_mass_scale_range", f"must be an increasing pair, got {mass}")
    rate_bound = of_limit(t.number("pendulum_rate_bound_fraction", 0.0, 1.0, lo_open=True),
                          plant.pendulum_rate_limit_rad_s)
    # the pendulum's constraints are the certified region: the grid's |θ1| and W_e's |θ̇1|
    limits[1], limits[3] = float(angles[-1]), rate_bound
    config = TnmpcConfig(
        nmpc=design, grid=SchedulingGrid(tuple(float(v) for v in angles), tuple(mass)),
        q_lqr=np.diag(a.numbers("q_lqr", 4, 0.0, 1e6)),
        r_lqr=np.array([[a.positive("r_lqr", 1e6) / u_max**2]]),
        input_budget_nm=of_limit(a.number("input_budget_fraction", 0.0, 1.0, lo_open=True),
                                 torque),
        design_margin=a.number("design_margin", 0.0, 1.0),
        torque_limit_nm=torque, state_limits=limits, terminal_set=terminal_set != "none",
        disturbance_half=np.array(t.numbers("disturbance_half_widths", 4, 0.0, 10.0)),
        pendulum_rate_bound_rad_s=rate_bound,
        estimate_half=np.array(plant.estimate_error_half_widths, dtype=float),   # per rig
        input_reserve_nm=of_limit(t.number("input_reserve_fraction", 0.0, 1.0), torque),
    )
    root.finish()
    return config


@dataclass(frozen=True)
class CertifiedRegion:
    """Where the T-NMPC's certificate and its W_e speak: |θ1| on the scheduling grid, |θ̇0| up
    to the arm-rate constraint, |θ̇1| up to the configured bound, the mass box."""

    theta1_abs_rad: tuple[float, float]
    dtheta0_abs_rad_s: tuple[float, float]
    dtheta1_abs_rad_s: tuple[float, float]
    mass_scale: tuple[float, float]

    @classmethod
    def of(cls, config: TnmpcConfig) -> CertifiedRegion:
        g = config.grid.pendulum_angle_rad
        return cls((g[0], g[-1]), (0.0, float(config.state_limits[2])),
                   (0.0, config.pendulum_rate_bound_rad_s), config.grid.pendulum_mass_scale)

    def release_rate(self, release_rate_rad_s: float) -> float:
        """The supervisor's release rate: as set, or (NaN) the region's |θ̇1| bound."""
        return self.dtheta1_abs_rad_s[1] if math.isnan(release_rate_rad_s) \
            else release_rate_rad_s

    def catch_rate(self, catch_rate_rad_s: float) -> float:
        """The supervisor's catch rate: as set, or (NaN) the region's |θ̇1| bound (the
        stabiliser takes over at the speed a swing-up arrives with, as far as it is
        certified)."""
        return self.release_rate(catch_rate_rad_s)

    def resolve(self, settings):
        """SupervisorSettings with the unset (NaN) rates taken from the region."""
        return replace(settings, catch_rate_rad_s=self.catch_rate(settings.catch_rate_rad_s),
                        release_rate_rad_s=self.release_rate(settings.release_rate_rad_s))

    def admits_catch_zone(self, catch_angle_rad: float, catch_rate_rad_s: float,
                          release_angle_rad: float, release_rate_rad_s: float) -> str:
        """'' if a supervisor with this zone hands over and keeps the T-NMPC in charge inside
        the region only; else why not."""
        lo, hi = self.theta1_abs_rad
        if lo > 0.0:
            return f"the certified |theta1| starts at {lo} rad, not at upright"
        if release_angle_rad > hi or catch_angle_rad > hi:
            return (f"the catch angle {catch_angle_rad:.4g} rad and the release angle "
                    f"{release_angle_rad:.4g} rad must not exceed the certified |theta1| <= "
                    f"{hi:.4g} rad")
        for what, rate in (("catch", catch_rate_rad_s), ("release", release_rate_rad_s)):
            if rate > self.dtheta1_abs_rad_s[1]:
                return (f"the {what} rate {rate:.4g} rad/s exceeds the certified "
                        f"|dtheta1| <= {self.dtheta1_abs_rad_s[1]:.4g} rad/s")
        return ""


def mismatch_bound(plant: PlantParams, config: TnmpcConfig, points: int = 7) -> np.ndarray:
    """max |F_true(z, u) − F_nom(z, u)| per component over the certified region (|θ1|, |θ̇0|,
    |θ̇1| as CertifiedRegion says) and the mass box, for |u| within the torque limit."""
    from interfaces.plant_model import rk4_step

    region = CertifiedRegion.of(config)
    th1, dth0, dth1 = (region.theta1_abs_rad[1], region.dtheta0_abs_rad_s[1],
                       region.dtheta1_abs_rad_s[1])
    grid = itertools.product(np.linspace(-th1, th1, points), np.linspace(-dth0, dth0, points),
                             np.linspace(-dth1, dth1, points),
                             np.linspace(-config.torque_limit_nm, config.torque_limit_nm, 5))
    plants = [scaled_plant(plant, s) for s in config.grid.pendulum_mass_scale]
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
    d_half: np.ndarray            # box hull of D = T_∞ ⊕ Est (the re-centre test's box)
    gain_support_nm: np.ndarray   # v_j = h_D(κ_j) for every grid gain (the test's other rows)
    v_nm: float                   # V = max_j v_j + reserve
    limit_half: np.ndarray        # T_∞, the tube's limit (box hull)
    limit_input_margin_nm: float  # max over the grid of the support of K T_∞

    def contains(self, error: np.ndarray, grid_gains: np.ndarray) -> bool:
        """e ∈ D."""
        rows, bounds = self.halfspaces(grid_gains)
        return bool((np.abs(rows @ error) <= bounds).all())

    def halfspaces(self, grid_gains: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """D = {e : |C e| ≤ c} with C = [I; κ_0; …; κ_G], c = [d; v]."""
        return (np.vstack([np.eye(len(self.d_half)), grid_gains]),
                np.concatenate([self.d_half, self.gain_support_nm]))


def derive_tube_sets(plant: PlantParams, config: TnmpcConfig, ancillary: AncillaryGain,
                     steps: int = 600) -> TubeSets:
    """W_e = W_dist + mismatch; T_∞ by propagation (every cell, its ends and middle);
    D = T_∞ ⊕ Est as a box and the grid gains' supports; V = max_j h_D(κ_j) + reserve."""
    w = config.disturbance_half + mismatch_bound(plant, config)
    probe = ZonotopeTube(w, np.zeros(4), config.state_limits, config.torque_limit_nm, 0.0)
    grid = ancillary.grid.pendulum_angle_rad
    half = np.zeros(4)
    supports = np.zeros(len(grid))
    k_margin = 0.0
    for j in range(ancillary.grid.cells):
        for theta1 in np.linspace(grid[j], grid[j + 1], 3):
            gain = ancillary.gain(theta1)
            loops = ancillary.closed_loops(gain, theta1)
            bounds = probe.propagate(loops, gain, steps)
            half = np.maximum(half, bounds.half_widths[-1])
            k_margin = max(k_margin, float(bounds.input_margin_nm[-1]))
            supports = np.maximum(supports, probe.supports(loops, ancillary.grid_gains, steps))
    est = config.estimate_half
    gain_support = supports + np.abs(ancillary.grid_gains) @ est
    return TubeSets(w, half + est, gain_support,
                    float(gain_support.max()) + config.input_reserve_nm, half, k_margin)


def derive_terminal_set(plant: PlantParams, config: TnmpcConfig, sets: TubeSets
                        ) -> TerminalSet:
    """Z̄_N = O_∞ of the terminal LQR law (the one whose cost-to-go is P̄_N) on the upright
    linearisation, for the constrained states and the input, each tightened as the last
    stage's would be with the tube at its limit: z_max − (d + est) − T_∞ and
    u_max − V − h_{K T_∞}. A terminal state in it keeps the terminal law's trajectory inside
    every later stage's tightened constraints (on the linearisation; the nonlinear model is
    checked by the Monte Carlo)."""
    d = config.nmpc
    _, k_lqr = terminal_lqr(plant, d)
    a, b = linearize(plant)
    ad, bd = discretize(a, b, d.sample_time_s)
    states = list(d.constrained_states)
    z_bound = (config.state_limits - sets.d_half - config.estimate_half - sets.limit_half)[states]
    u_bound = config.torque_limit_nm - sets.v_nm - sets.limit_input_margin_nm
    rows = np.vstack([np.eye(4)[states], k_lqr])
    return cached_maximal_admissible_set(ad - bd @ k_lqr, rows, np.append(z_bound, u_bound))


class TubeNmpc:
    """Call ``feedback(t, ẑ)`` when the estimate arrives, then ``prepare(t + Ts)``."""

    @deferred_interrupt()
    def __init__(self, plant: PlantParams, config: TnmpcConfig,
                 reference: Reference | None = None, *, compiled: bool = True,
                 tightening: bool = True, tube: bool = True) -> None:
        """tightening=False gives the QP the original constraints (for comparison); the tube
        still decides when to re-centre. tube=False is the same nominal controller without
        its tube: no tightening, no ancillary term, the nominal state set to the estimate
        every sample (u = ū₀), what the tube is measured against."""
        tightening = tightening and tube
        self.with_tube = tube
        self.plant, self.config = plant, config
        self.reference = reference or Upright()
        d = config.nmpc
        self.ts, self.horizon = d.sample_time_s, d.horizon
        self.ancillary: AncillaryGain = design_ancillary_gain(
            plant, config.grid, d.sample_time_s, config.q_lqr, config.r_lqr,
            config.input_budget_nm, config.design_margin)
        self.sets = derive_tube_sets(plant, config, self.ancillary)
        self._d_rows, self._d_bounds = self.sets.halfspaces(self.ancillary.grid_gains)
        self.terminal_set = derive_terminal_set(plant, config, self.sets) \
            if config.terminal_set and tightening else None
        if self.terminal_set is not None:
            d = replace(d, terminal_rows=tuple(map(tuple, self.terminal_set.rows)),
                        terminal_bounds=tuple(self.terminal_set.bounds))
        self.design = d
        self.tightening = tightening
        scale = 1.0 if tightening else 0.0
        self.tube = ZonotopeTube(scale * self.sets.w_half,
                                 scale * (self.sets.d_half + config.estimate_half),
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
        self._uref0 = 0.0
        self.recentre_count = 0
        self.actuator_clips = 0           # the final clip to ±u_max acted (never, by design)
        self.failed_in_a_row = 0          # QPs failed since the last solved one (see feedback)
        self._restart_guess = False       # the next prepare rolls the guess out from z̄ afresh
        self.guess_restarts = 0

    def _feedback_data_function(self, rti_functions: dict):
        """The re-centre test, tube(θ1), the RTI's feedback data and the ancillary term in
        one function of the estimate ẑ and the nominal z̄: one call per sample. With e = ẑ − z̄,
        z̄ is kept where e ∈ D (and the tube is on), else it becomes ẑ and e = 0; u_co =
        sat_V(K(θ1) e), θ1 = ẑ's."""
        import casadi as ca

        d = self.design
        tube_fn = casadi_tube(self.ancillary, self.tube, d.constrained_states, d.horizon)
        data_fn = rti_functions["rti_feedback_data"]
        names = data_fn.name_in()[:6]                  # z0 (the 7th) is decided here
        syms = [ca.SX.sym(name, data_fn.sparsity_in(i)) for i, name in enumerate(names)]
        z_hat, z_bar = ca.SX.sym("z_hat", 4), ca.SX.sym("z_nominal", 4)
        error = z_hat - z_bar
        keep = ca.DM(1.0 if self.with_tube else 0.0)
        for row, bound in zip(self._d_rows, self._d_bounds):
            keep = keep * (ca.fabs(ca.dot(ca.DM(row), error)) <= bound)     # e ∈ D
        z0 = ca.if_else(keep, z_bar, z_hat)
        gain, half, k_margin, u_upper, z_upper = tube_fn(z_hat[1])
        outs = data_fn(*syms, z0, u_upper, z_upper)
        v = self.sets.v_nm
        u_co = ca.fmin(ca.fmax(ca.dot(gain, error) * keep, -v), v)   # inactive on D
        return ca.Function("tnmpc_feedback_data", [*syms, z_hat, z_bar],
                           [*outs, ca.densify(half[:, -1]), ca.densify(u_upper[0]),
                            ca.densify(z0), ca.densify(1.0 - keep), ca.densify(u_co)],
                           [*names, "z_hat", "z_nominal"],
                           [*data_fn.name_out(), "half_N", "u_upper0", "z0", "recentred",
                            "u_co"])

    # ---- life cycle ------------------------------------------------------------------------
    def reset(self, t: float, z_hat: np.ndarray) -> None:
        """Start (or restart) at the estimate: z̄ = ẑ, guess from the reference's feedforward."""
        self.z_nominal = np.asarray(z_hat, dtype=float).copy()
        zref, uref = self.reference.horizon(t, self.ts, self.horizon)
        self.rti.initialize(self.z_nominal, uref)
        self.failed_in_a_row = 0
        self._prepare_at(zref, uref)

    def shadow(self, t: float, z_hat: np.ndarray) -> TnmpcStep:
        """While another controller is in charge: iterate on the live estimate (z̄ = ẑ, the
        RTI guess kept and shifted as usual), so that at a hand-over the plan is warm and the
        first torque is not one Gauss–Newton step from a rollout. Call ``prepare`` after it, as
        after ``feedback``. Far from the region (|θ1| beyond the certified grid) the guess is
        useless: restart it from the reference instead (also when the pendulum outruns the
        region's rate: a guess iterated through such a pass can diverge)."""
        z_hat = np.asarray(z_hat, dtype=float)
        if abs(wrap_angle(z_hat[1])) > self.ancillary.grid.pendulum_angle_rad[-1] \
                or abs(z_hat[3]) > self.config.pendulum_rate_bound_rad_s:
            self.reset(t, z_hat)
        self.z_nominal = z_hat.copy()
        return self.feedback(t, z_hat)

    def planned_inputs(self) -> np.ndarray:
        """ū_0 … ū_{N−1} of the plan the last feedback solved (before the shift)."""
        step = self.rti.qp.outputs["x"][:self.horizon] if self.rti.success else 0.0
        return np.asarray(self.rti.u + step, dtype=float).copy()

    def _prepare_at(self, zref: np.ndarray, uref: np.ndarray) -> None:
        self._uref0 = float(uref[0])
        self.rti.prepare(zref, uref)

    def prepare(self, t_next: float) -> None:
        """Preparation phase for the sample at t_next (after this sample's feedback). A guess
        that no longer describes the nominal state (its QP failed just after a re-centre, so
        the shifted plan starts elsewhere; or it has diverged) is rolled out afresh from z̄
        under the reference's feedforward, as at a reset: Gauss–Newton steps along a plan for
        another state can diverge."""
        self.rti.update()
        zref, uref = self.reference.horizon(t_next, self.ts, self.horizon)
        x = self.rti.x
        if self._restart_guess or not -GUESS_LIMIT < x.min() <= x.max() < GUESS_LIMIT:
            self.rti.initialize(self.z_nominal, uref)
            self.guess_restarts += 1
        self._prepare_at(zref, uref)

    def feedback(self, t: float, z_hat: np.ndarray) -> TnmpcStep:
        """Feedback phase: u for the estimate ẑ at time t (prepare must have run for t).

        A QP whose result is not a feasible step (NominalRti checks it: the solver's status
        is not exposed through CasADi's buffered call) leaves the guess, the previous plan
        shifted by one sample, in force: ū_0 is that plan's input (within the bounds), and the
        tube keeps its guarantee for the N samples the last solved plan covers. ``plan_ok``
        turns false only after N failures in a row: then the stabiliser reports itself failed
        and the supervisor hands back."""
        start = time.perf_counter()
        fb = self.rti.fb
        fb.inputs["z_hat"][:] = z_hat
        fb.inputs["z_nominal"][:] = self.z_nominal
        fb()                                  # e ∉ D: z̄ = ẑ (_feedback_data_function)
        recentred = bool(fb.outputs["recentred"][0])
        self.recentre_count += recentred
        u_bar = self.rti.solve()
        half_n = fb.outputs["half_N"].copy()
        u_co = float(fb.outputs["u_co"][0])   # inactive on D (module docstring)
        u_ff = self._uref0
        u = u_bar + u_co
        limit = self.config.torque_limit_nm
        if abs(u) > limit:
            self.actuator_clips += 1
            u = math.copysign(limit, u)
        self.z_nominal = self.rti.predict(fb.outputs["z0"], u_bar)
        self.failed_in_a_row = 0 if self.rti.success else self.failed_in_a_row + 1
        self._restart_guess = recentred and not self.rti.success
        return TnmpcStep(u=u, u_ff=u_ff, u_nm=u_bar - u_ff, u_co=u_co,
                         success=self.rti.success,
                         plan_ok=self.failed_in_a_row < self.horizon, recentred=recentred,
                         input_upper_nm=float(fb.outputs["u_upper0"][0]),
                         tube_half_widths=half_n,
                         feedback_us=(time.perf_counter() - start) * 1e6,
                         qp_status=self.rti.status, slack=self.rti.slack)

    def step(self, t: float, z_hat: np.ndarray) -> TnmpcStep:
        """Feedback at t, then the preparation for t + Ts (for simulation loops)."""
        result = self.feedback(t, z_hat)
        self.prepare(t + self.ts)
        return result
