"""Nominal NMPC (paper (19)–(20)) solved by Real-Time Iteration, on the disturbance-free model.

    min  Σ_{i<N} ‖z̄_i − z_ref,i‖²_Q + ‖ū_i − u_ref,i‖²_R + ‖z̄_N − z_ref,N‖²_P
    s.t. z̄_0 = z̄(t_k),  z̄_{i+1} = F(z̄_i, ū_i)  (RK4, multiple shooting),
         |ū_i| ≤ ū_max,i,  |S z̄_{i+1}| ≤ z̄_max,i + s  (tube-tightened; one slack s ≥ 0)

One Gauss–Newton SQP iteration per sample (the cost is quadratic, so its Hessian is exact; the
dynamics' second derivatives are dropped). Multiple shooting with gaps c_i = F(x_i, u_i) −
x_{i+1}, condensed onto Δu:  ΔX = Φ Δx0 + Γ Δu + g.  The work is split:

* preparation (before the state is known): linearise along the shifted guess and condense
  into the QP's Hessian, constraint matrix and the parts of the gradient and bounds;
* feedback (when z̄(t_k) arrives): Δx0 = z̄(t_k) − x_0, gradient and bounds, one dense QP
  (DAQP, chosen by measurement: benchmarks/bench_controllers.py), ū_0 = u_0 + Δu_0;
* update: expand ΔX, shift the guess one sample (warm start).

Every phase is one compiled CasADi function; data stay CasADi DMs between them, because
converting numpy arrays at each call costs more than the QP itself.

P is the discrete LQR cost-to-go at upright (Riccati): with P = Q the NMPC does not stabilise
from θ1 = 0.3 rad at N = 20 or 40.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from control_nodes.linear import discretize, dlqr
from interfaces.plant_model import casadi_rk4, linearize
from interfaces.plant_params import PlantParams

INF = 1e20


@dataclass(frozen=True)
class NmpcDesign:
    sample_time_s: float
    horizon: int
    substeps: int
    state_weights: tuple[float, float, float, float]
    input_weight: float
    terminal: str                       # "lqr" or "stage"
    constrained_states: tuple[int, ...]  # indices into z with (tightened) bounds
    slack_weight_linear: float
    slack_weight_quadratic: float
    qp_solver: str = "daqp"


def terminal_weight(plant: PlantParams, design: NmpcDesign) -> np.ndarray:
    q = np.diag(design.state_weights)
    if design.terminal == "stage":
        return q
    a, b = linearize(plant)
    ad, bd = discretize(a, b, design.sample_time_s)
    p, _ = dlqr(ad, bd, q, np.array([[design.input_weight]]))
    return p


def build_rti_functions(plant: PlantParams, design: NmpcDesign) -> dict:
    """The RTI's symbolic (SX) functions: step, prepare, feedback data and update."""
    import casadi as ca

    n, horizon, ns = 4, design.horizon, len(design.constrained_states)
    step = casadi_rk4(plant, design.sample_time_s, design.substeps)
    x = ca.SX.sym("x", n, horizon + 1)
    u = ca.SX.sym("u", horizon)
    zref = ca.SX.sym("zref", n, horizon + 1)
    uref = ca.SX.sym("uref", horizon)
    dx0 = ca.SX.sym("dx0", n)
    du = ca.SX.sym("du", horizon)
    q = ca.diag(ca.DM(design.state_weights))
    zs, us = ca.SX.sym("zs", n), ca.SX.sym("us", 1)
    f_zs = step(zs, us)
    jac = ca.Function("rti_jac", [zs, us], [ca.jacobian(f_zs, zs), ca.jacobian(f_zs, us), f_zs])
    dxs, cost = [dx0], 0
    for i in range(horizon):
        a_i, b_i, f_i = jac(x[:, i], u[i])
        e = x[:, i] + dxs[i] - zref[:, i]
        cost += ca.dot(e, q @ e) + design.input_weight * (u[i] + du[i] - uref[i]) ** 2
        dxs.append(a_i @ dxs[i] + b_i * du[i] + (f_i - x[:, i + 1]))
    e_n = x[:, horizon] + dxs[horizon] - zref[:, horizon]
    cost = 0.5 * (cost + ca.dot(e_n, ca.DM(terminal_weight(plant, design)) @ e_n))
    deltas = ca.vertcat(dx0, du)
    no_delta = ca.DM.zeros(n + horizon)
    dx_all = ca.vertcat(*dxs)
    grad = ca.gradient(cost, du)
    phi, gamma = ca.jacobian(dx_all, dx0), ca.jacobian(dx_all, du)
    gvec = ca.substitute(dx_all, deltas, no_delta)
    rows = [(i + 1) * n + s for i in range(horizon) for s in design.constrained_states]
    c_rows = gamma[rows, :]
    ones = ca.DM.ones(ns * horizon)
    hess = ca.blockcat([[ca.hessian(cost, du)[0], ca.DM.zeros(horizon, 1)],
                        [ca.DM.zeros(1, horizon), ca.DM(design.slack_weight_quadratic)]])
    a_qp = ca.vertcat(ca.horzcat(c_rows, -ones), ca.horzcat(c_rows, ones))
    x_flat = ca.reshape(x, n * (horizon + 1), 1)
    prepare = ca.Function(
        "rti_prepare", [x, u, zref, uref],
        [hess, a_qp, ca.substitute(grad, deltas, no_delta), ca.jacobian(grad, dx0),
         (x_flat + gvec)[rows], phi[rows, :], phi, gamma, gvec],
        ["x", "u", "zref", "uref"], ["H", "A", "g0", "Gx", "c0", "Cx", "Phi", "Gamma", "gvec"])

    # feedback data: gradient and bounds for the nominal state z0 and the tightened bounds
    g0, gx = ca.SX.sym("g0", horizon), ca.SX.sym("Gx", horizon, n)
    c0, cx = ca.SX.sym("c0", ns * horizon), ca.SX.sym("Cx", ns * horizon, n)
    x0, z0 = ca.SX.sym("x0", n), ca.SX.sym("z0", n)
    u_upper = ca.SX.sym("u_upper", horizon)
    z_upper = ca.SX.sym("z_upper", ns * horizon)    # stage-major: [i=1: s..., i=2: s..., ...]
    d0 = z0 - x0
    pred = c0 + cx @ d0
    big = INF * ca.DM.ones(ns * horizon)
    feedback_data = ca.Function(
        "rti_feedback_data", [g0, gx, c0, cx, x0, u, z0, u_upper, z_upper],
        [ca.vertcat(g0 + gx @ d0, design.slack_weight_linear),
         ca.vertcat(-big, -z_upper - pred), ca.vertcat(z_upper - pred, big),
         ca.vertcat(-u_upper - u, 0.0), ca.vertcat(u_upper - u, INF), d0],
        ["g0", "Gx", "c0", "Cx", "x0", "u", "z0", "u_upper", "z_upper"],
        ["g", "lba", "uba", "lbx", "ubx", "dx0"])

    # update: expand the step and shift the guess one sample
    y = ca.SX.sym("y", horizon + 1)
    phi_s = ca.SX.sym("Phi", n * (horizon + 1), n)
    gamma_s = ca.SX.sym("Gamma", n * (horizon + 1), horizon)
    gvec_s = ca.SX.sym("gvec", n * (horizon + 1))
    x_new = x + ca.reshape(phi_s @ dx0 + gamma_s @ y[:horizon] + gvec_s, n, horizon + 1)
    u_new = u + y[:horizon]
    update = ca.Function(
        "rti_update", [x, u, dx0, y, phi_s, gamma_s, gvec_s],
        [ca.horzcat(x_new[:, 1:], step(x_new[:, horizon], u_new[horizon - 1])),
         ca.vertcat(u_new[1:], u_new[horizon - 1]), u_new[0]],
        ["x", "u", "dx0", "y", "Phi", "Gamma", "gvec"], ["x_next", "u_next", "u0"])
    return {"furuta_rk4": step, "rti_prepare": prepare, "rti_feedback_data": feedback_data,
            "rti_update": update}


def make_qp(design: NmpcDesign):
    import casadi as ca

    nvar = design.horizon + 1
    ncon = 2 * len(design.constrained_states) * design.horizon
    options = {"error_on_fail": False}
    if design.qp_solver == "qrqp":
        options.update(print_iter=False, print_header=False)
    return ca.conic("rti_qp", design.qp_solver, {"h": ca.Sparsity.dense(nvar, nvar),
                                                 "a": ca.Sparsity.dense(ncon, nvar)}, options)


class NominalRti:
    """RTI on the nominal model: ``prepare``, then ``feedback``, then ``update`` each sample.

    ``functions`` are build_rti_functions' (compiled or not); the guess (x, u) stays a DM.
    """

    def __init__(self, design: NmpcDesign, functions: dict) -> None:
        import casadi as ca

        self.design = design
        self.fn = functions
        self.qp = make_qp(design)
        self.x = ca.DM.zeros(4, design.horizon + 1)
        self.u = ca.DM.zeros(design.horizon)
        self._prep = None
        self._step = None
        self.success = True
        self.status = "not run"
        self.slack = 0.0

    def initialize(self, z0: np.ndarray, u_guess: np.ndarray) -> None:
        """Guess: the model rolled out from z0 under u_guess (e.g. the feedforward)."""
        import casadi as ca

        x = np.zeros((4, self.design.horizon + 1))
        x[:, 0] = z0
        for i in range(self.design.horizon):
            x[:, i + 1] = np.asarray(self.fn["furuta_rk4"](x[:, i], u_guess[i])).ravel()
        self.x, self.u = ca.DM(x), ca.DM(np.asarray(u_guess, dtype=float))

    def predict(self, z: np.ndarray, u: float) -> np.ndarray:
        """z⁺ = F(z, u) on the nominal model."""
        return self.fn["furuta_rk4"](z, u).full().ravel()

    @property
    def x0(self):
        return self.x[:, 0]

    def prepare(self, zref, uref) -> None:
        """Preparation phase: zref (4, N+1) and uref (N,) as DM or numpy."""
        self._prep = self.fn["rti_prepare"](self.x, self.u, zref, uref)

    @property
    def prepared(self):
        return self._prep

    def solve(self, g, lba, uba, lbx, ubx, dx0) -> float:
        """Feedback phase given the QP data; returns ū_0 (the guess's u_0 if the QP fails)."""
        h, a = self._prep[0], self._prep[1]
        sol = self.qp(h=h, g=g, a=a, lba=lba, uba=uba, lbx=lbx, ubx=ubx)
        stats = self.qp.stats()
        y = sol["x"]
        self.success = bool(stats["success"]) and bool(np.all(np.isfinite(y.full())))
        self.status = str(stats.get("return_status", "?"))
        if not self.success:
            self._step = None
            u0 = float(self.u[0])
            return min(max(u0, float(lbx[0] + u0)), float(ubx[0] + u0))
        self._step = (dx0, y)
        self.slack = float(y[self.design.horizon])
        return float(self.u[0] + y[0])

    def feedback(self, z0: np.ndarray, u_upper, z_upper) -> float:
        """Feedback with explicit bounds (|ū_i| ≤ u_upper_i, |S z̄_{i+1}| ≤ z_upper)."""
        p = self._prep
        data = self.fn["rti_feedback_data"](p[2], p[3], p[4], p[5], self.x0, self.u, z0,
                                            u_upper, z_upper)
        return self.solve(*data)

    def update(self) -> None:
        """Expand the QP step into the guess and shift it one sample."""
        import casadi as ca

        p = self._prep
        if self._step is None:
            dx0, y = ca.DM.zeros(4), ca.DM.zeros(self.design.horizon + 1)
        else:
            dx0, y = self._step
        self.x, self.u, _ = self.fn["rti_update"](self.x, self.u, dx0, y, p[6], p[7], p[8])
        self._step = None
