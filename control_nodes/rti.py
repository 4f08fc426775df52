"""Nominal NMPC (paper (19)–(20)) solved by Real-Time Iteration, on the disturbance-free model.

    min  Σ_{i<N} ‖z̄_i − z_ref,i‖²_Q + ‖ū_i − u_ref,i‖²_R + ‖z̄_N − z_ref,N‖²_P
    s.t. z̄_0 = z̄(t_k),  z̄_{i+1} = F(z̄_i, ū_i)  (RK4, multiple shooting),
         |ū_i| ≤ ū_max,i,  |S z̄_{i+1}| ≤ z̄_max,i + s  (tube-tightened),
         |H (z̄_N − z_ref,N)| ≤ h + s  (terminal set Z̄_N; one slack s ≥ 0 for all state rows)

One Gauss–Newton SQP iteration per sample (the cost is quadratic, so its Hessian is exact; the
dynamics' second derivatives are dropped). Multiple shooting with gaps c_i = F(x_i, u_i) −
x_{i+1}, condensed onto Δu:  ΔX = Φ Δx0 + Γ Δu + g.  The work is split:

* preparation (before the state is known): linearise along the shifted guess and condense
  into the QP's Hessian, constraint matrix and the parts of the gradient and bounds;
* feedback (when z̄(t_k) arrives): Δx0 = z̄(t_k) − x_0, gradient and bounds, one dense QP
  (DAQP, chosen by measurement: ros_ws/bench/bench_controllers.py; with a terminal set,
  first with a few of its rows, ``TerminalWorkingSet``), ū_0 = u_0 + Δu_0;
* update: expand ΔX, shift the guess one sample (warm start).

Every phase is one compiled CasADi function; data stay CasADi DMs between them, because
converting numpy arrays at each call costs more than the QP itself.

P is the discrete LQR cost-to-go at upright (Riccati): with P = Q the NMPC does not stabilise
from θ1 = 0.3 rad at N = 20 or 40.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from control_nodes.fast_call import BufferedFunction
from control_nodes.interrupt import deferred_interrupt, raise_if_interrupt
from control_nodes.linear import discretize, dlqr
from interfaces.plant_model import casadi_rk4, linearize
from interfaces.plant_params import PlantParams

INF = 1e20
# terminal-set rows the first QP of a sample carries (TerminalWorkingSet); more go to the full QP
TERMINAL_WORKING_ROWS = 16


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
    terminal_rows: tuple[tuple[float, ...], ...] = ()   # H of Z̄_N (none: no terminal set)
    terminal_bounds: tuple[float, ...] = ()             # h

    @property
    def constraint_rows(self) -> int:
        """Soft state rows of the QP: the constrained states at stages 1..N, then Z̄_N."""
        return len(self.constrained_states) * self.horizon + len(self.terminal_rows)


def terminal_lqr(plant: PlantParams, design: NmpcDesign) -> tuple[np.ndarray, np.ndarray]:
    """(P, K): the discrete LQR at upright for the stage weights, u = −K z, cost-to-go zᵀPz."""
    a, b = linearize(plant)
    ad, bd = discretize(a, b, design.sample_time_s)
    return dlqr(ad, bd, np.diag(design.state_weights), np.array([[design.input_weight]]))


def terminal_weight(plant: PlantParams, design: NmpcDesign) -> np.ndarray:
    if design.terminal == "stage":
        return np.diag(design.state_weights)
    return terminal_lqr(plant, design)[0]


@deferred_interrupt()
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
    last = list(range(horizon * n, (horizon + 1) * n))
    h_term = ca.DM(np.array(design.terminal_rows, dtype=float).reshape(-1, n))
    c_stage = gamma[rows, :]
    guess = ca.reshape(x, n * (horizon + 1), 1) + gvec    # the predicted z̄ for no step
    pred0 = ca.vertcat(guess[rows], h_term @ (guess[last] - zref[:, horizon]))
    pred_x = ca.vertcat(phi[rows, :], h_term @ phi[last, :])
    ones = ca.DM.ones(len(rows))
    hess = ca.blockcat([[ca.hessian(cost, du)[0], ca.DM.zeros(horizon, 1)],
                        [ca.DM.zeros(1, horizon), ca.DM(design.slack_weight_quadratic)]])
    # the stage rows' two sides; the terminal rows' are H Γ_N (NominalRti builds them: most
    # samples need a few of them only, TerminalWorkingSet)
    a_stage = ca.vertcat(ca.horzcat(c_stage, -ones), ca.horzcat(c_stage, ones))
    prepare = ca.Function(
        "rti_prepare", [x, u, zref, uref],
        [ca.densify(e) for e in
         (hess, a_stage, gamma[last, :], ca.substitute(grad, deltas, no_delta),
          ca.jacobian(grad, dx0), pred0, pred_x, phi, gamma, gvec)],
        ["x", "u", "zref", "uref"],
        ["H", "A_stage", "Gamma_N", "g0", "Gx", "c0", "Cx", "Phi", "Gamma", "gvec"])

    # feedback data: gradient and bounds for the nominal state z0 and the tightened bounds
    g0, gx = ca.SX.sym("g0", horizon), ca.SX.sym("Gx", horizon, n)
    nc = design.constraint_rows
    c0, cx = ca.SX.sym("c0", nc), ca.SX.sym("Cx", nc, n)
    x0, z0 = ca.SX.sym("x0", n), ca.SX.sym("z0", n)
    u_upper = ca.SX.sym("u_upper", horizon)
    z_upper = ca.SX.sym("z_upper", ns * horizon)    # stage-major: [i=1: s..., i=2: s..., ...]
    d0 = z0 - x0
    pred = c0 + cx @ d0
    big = INF * ca.DM.ones(nc)
    upper = ca.vertcat(z_upper, ca.DM(np.array(design.terminal_bounds, dtype=float)))
    feedback_data = ca.Function(
        "rti_feedback_data", [g0, gx, c0, cx, x0, u, z0, u_upper, z_upper],
        [ca.densify(e) for e in
         (ca.vertcat(g0 + gx @ d0, design.slack_weight_linear),
          ca.vertcat(-big, -upper - pred), ca.vertcat(upper - pred, big),
          ca.vertcat(-u_upper - u, 0.0), ca.vertcat(u_upper - u, INF), d0)],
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
        [ca.densify(e) for e in
         (ca.horzcat(x_new[:, 1:], step(x_new[:, horizon], u_new[horizon - 1])),
          ca.vertcat(u_new[1:], u_new[horizon - 1]), u_new[0])],
        ["x", "u", "dx0", "y", "Phi", "Gamma", "gvec"], ["x_next", "u_next", "u0"])
    return {"furuta_rk4": step, "rti_prepare": prepare, "rti_feedback_data": feedback_data,
            "rti_update": update}


def make_qp(design: NmpcDesign):
    """The condensed QP's solver with every soft state row of the design, both sides."""
    return make_qp_rows(design, 2 * design.constraint_rows)


def make_qp_rows(design: NmpcDesign, ncon: int):
    """The condensed QP's solver for ``ncon`` rows of A (one side or two each)."""
    import casadi as ca

    nvar = design.horizon + 1
    options = {"error_on_fail": False}
    if design.qp_solver == "qrqp":
        options.update(print_iter=False, print_header=False)
    return ca.conic("rti_qp", design.qp_solver, {"h": ca.Sparsity.dense(nvar, nvar),
                                                 "a": ca.Sparsity.dense(ncon, nvar)}, options)


class TerminalWorkingSet:
    """The QP with the terminal set's rows taken a few at a time: the same solution, faster.

    Most of the QP's rows are Z̄_N's (some 150 against the stages' 60) and at a sample few of
    them are near active. The first QP of a sample carries every stage row and only
    ``size`` terminal rows: those with the least room (in units of their bound) at the last
    solution of the full QP. It is a relaxation of the full QP, so if its solution meets every
    row of the full one it is the full QP's solution (the QP is strictly convex); otherwise the
    full QP is solved, and its solution chooses the rows from then on. The result is that of
    the full QP either way; only the time differs."""

    def __init__(self, design: NmpcDesign, size: int, rows: ConstraintRows,
                 fb: BufferedFunction, hessian: np.ndarray, solution: np.ndarray) -> None:
        self.terminal_bounds = np.array(design.terminal_bounds, dtype=float)
        self.size = min(size, len(self.terminal_bounds))
        self._rows = rows
        s, n, k, horizon = rows.stage_rows, rows.total_rows, self.size, design.horizon
        # the QP's rows: the stages' upper sides, the carried terminal rows' upper sides, then
        # the same two lower (the full QP's order, row r of the terminal set at s + r)
        self.qp = BufferedFunction(make_qp_rows(design, 2 * (s + k)))
        self.qp.bind_input("h", hessian)
        for name in ("g", "lbx", "ubx"):
            self.qp.bind_input(name, fb.outputs[name])
        self.qp.bind_output("x", solution)
        a = self.qp.view("a", output=False)
        self._stage_a = (a[:s], a[s + k:2 * s + k])
        self._terminal_a = (a[s:s + k, :horizon], a[2 * s + k:, :horizon])
        a[s:s + k, horizon], a[2 * s + k:, horizon] = -1.0, 1.0
        self._lba, self._uba = fb.outputs["lba"], fb.outputs["uba"]
        self.rows = np.concatenate([np.arange(s), s + np.arange(k),
                                    n + np.arange(s), n + s + np.arange(k)])
        self._chosen = np.arange(k)
        self._room = np.empty(len(self.terminal_bounds))
        self.full_solves = 0            # samples whose relaxation missed a row (full QP solved)

    def __call__(self) -> None:
        s = self._rows.stage_rows
        a_stage = self._rows.a_stage
        self._stage_a[0][:] = a_stage[:s]
        self._stage_a[1][:] = a_stage[s:]
        np.matmul(self._rows.terminal_rows[self._chosen], self._rows.gamma_n,
                  out=self._terminal_a[0])
        self._terminal_a[1][:] = self._terminal_a[0]
        np.take(self._lba, self.rows, out=self.qp.inputs["lba"])
        np.take(self._uba, self.rows, out=self.qp.inputs["uba"])
        self.qp()

    def choose(self, rows_at_solution: np.ndarray) -> None:
        """The next sample's rows: those with the least room at this solution (A y), in
        units of their bound."""
        s, n, k = self._rows.stage_rows, self._rows.total_rows, self.size
        room = self._room
        np.minimum(self._uba[s:n] - rows_at_solution[s:n],
                   rows_at_solution[n + s:] - self._lba[n + s:], out=room)
        room /= self.terminal_bounds
        chosen = np.argpartition(room, k - 1)[:k] if k < len(room) else np.arange(k)
        self._chosen[:] = chosen
        self.rows[s:s + k] = s + chosen
        self.rows[2 * s + k:] = n + s + chosen


class ConstraintRows:
    """The full QP's soft state rows, A = [[C, −1], [C, +1]] with C = [C_stage; H Γ_N] (the
    upper sides, then the lower), from the preparation's stage rows and Γ_N: ``rows_at(y)``
    is A y; ``fill(a)`` writes A (only the full QP needs it whole)."""

    def __init__(self, design: NmpcDesign, prep: BufferedFunction) -> None:
        self.terminal_rows = np.array(design.terminal_rows, dtype=float).reshape(-1, 4)
        self.total_rows = design.constraint_rows
        self.stage_rows = self.total_rows - len(self.terminal_rows)
        self.horizon = design.horizon
        self.a_stage = prep.view("A_stage")
        self.gamma_n = prep.view("Gamma_N")
        self._ay = np.empty(2 * self.total_rows)

    def rows_at(self, y: np.ndarray) -> np.ndarray:
        """A y (a buffer overwritten at the next call)."""
        s, n, ay = self.stage_rows, self.total_rows, self._ay
        stage = self.a_stage @ y
        ay[:s], ay[n:n + s] = stage[:s], stage[s:]
        if n > s:
            terminal = self.terminal_rows @ (self.gamma_n @ y[:self.horizon])
            slack = y[self.horizon]
            np.subtract(terminal, slack, out=ay[s:n])
            np.add(terminal, slack, out=ay[n + s:])
        return ay

    def fill(self, a: np.ndarray) -> None:
        """A into ``a`` (2 n × (N + 1))."""
        s, n, N = self.stage_rows, self.total_rows, self.horizon
        a[:s], a[n:n + s] = self.a_stage[:s], self.a_stage[s:]
        terminal = self.terminal_rows @ self.gamma_n
        a[s:n, :N], a[n + s:, :N] = terminal, terminal
        a[s:n, N], a[n + s:, N] = -1.0, 1.0


class NominalRti:
    """RTI on the nominal model: ``prepare``, then ``feedback``, then ``update`` each sample.

    ``functions`` are build_rti_functions' (compiled or not). ``feedback_data`` replaces
    rti_feedback_data (the T-NMPC computes its nominal state and bounds inside it); its first
    six inputs and first six outputs must be rti_feedback_data's. Every call goes through a
    FunctionBuffer and the phases share their arrays, so nothing is converted or copied
    between them.
    """

    def __init__(self, design: NmpcDesign, functions: dict, feedback_data=None) -> None:
        self.design = design
        self.prep = BufferedFunction(functions["rti_prepare"])
        self.upd = BufferedFunction(functions["rti_update"])
        self.rk4 = BufferedFunction(functions["furuta_rk4"])
        self.fb = BufferedFunction(feedback_data or functions["rti_feedback_data"])
        self.qp_function = make_qp(design)
        self.qp = BufferedFunction(self.qp_function)
        x, u = self.prep.inputs["x"], self.prep.inputs["u"]
        for name, array in (("x", x), ("u", u), ("Phi", self.prep.outputs["Phi"]),
                            ("Gamma", self.prep.outputs["Gamma"]),
                            ("gvec", self.prep.outputs["gvec"]),
                            ("dx0", self.fb.outputs["dx0"]), ("y", self.qp.outputs["x"])):
            self.upd.bind_input(name, array)
        for name in ("g0", "Gx", "c0", "Cx"):
            self.fb.bind_input(name, self.prep.outputs[name])
        self.fb.bind_input("u", u)
        self.fb.bind_input("x0", x[:4])
        self.qp.bind_input("h", self.prep.outputs["H"])
        self.rows = ConstraintRows(design, self.prep)
        if not design.terminal_rows:                # the stage rows are all of A
            self.qp.bind_input("a", self.prep.outputs["A_stage"])
        self._a_stale = False                       # A's terminal rows are behind Γ_N
        for name in ("g", "lba", "uba", "lbx", "ubx"):
            self.qp.bind_input(name, self.fb.outputs[name])
        self.working_set = TerminalWorkingSet(
            design, TERMINAL_WORKING_ROWS, self.rows, self.fb, self.prep.outputs["H"],
            self.qp.outputs["x"]) if len(design.terminal_rows) > TERMINAL_WORKING_ROWS else None
        self._qp_bounds = tuple(self.fb.outputs[k] for k in ("lbx", "ubx", "lba", "uba"))
        self.x, self.u = x, u
        self.success = True
        self.status = "not run"
        self.slack = 0.0

    def initialize(self, z0: np.ndarray, u_guess: np.ndarray) -> None:
        """Guess: the model rolled out from z0 under u_guess (e.g. the feedforward)."""
        x = self.x.reshape(4, -1, order="F")
        x[:, 0] = z0
        self.u[:] = u_guess
        for i in range(self.design.horizon):
            x[:, i + 1] = self.predict(x[:, i], float(u_guess[i]))

    def predict(self, z: np.ndarray, u: float) -> np.ndarray:
        """z⁺ = F(z, u) on the nominal model (a new array)."""
        self.rk4.inputs["z"][:] = z
        self.rk4.inputs["u"][0] = u
        self.rk4()
        return self.rk4.outputs["z_next"].copy()

    def prepare(self, zref: np.ndarray, uref: np.ndarray) -> None:
        """Preparation phase: zref (N+1, 4) and uref (N,) for the coming sample."""
        self.prep.inputs["zref"][:] = np.ravel(zref)
        self.prep.inputs["uref"][:] = uref
        self.prep()
        self._a_stale = len(self.rows.terminal_rows) > 0

    def _qp_ok(self, y: np.ndarray, tol: float = 1e-6) -> np.ndarray | None:
        """A y (every row of the full QP) if y is a feasible step, else None. (A sum is finite
        exactly when every term is, short of an overflow, which only refuses a step.)"""
        if not math.isfinite(y.sum()):
            return None
        lbx, ubx, lba, uba = self._qp_bounds
        if (lbx - y).max() > tol or (y - ubx).max() > tol:
            return None
        ay = self.rows.rows_at(y)
        return None if (lba - ay).max() > tol or (ay - uba).max() > tol else ay

    def full_qp(self) -> None:
        """The QP with every row, into the solution y (A built once per preparation)."""
        if self._a_stale:
            self.rows.fill(self.qp.view("a", output=False))
            self._a_stale = False
        self.qp()

    def _solve_qp(self, y: np.ndarray) -> np.ndarray | None:
        """The full QP's solution in y (through the working set where there is one); A y."""
        if self.working_set is not None:
            try:
                self.working_set()
                rows = self._qp_ok(y)
            except RuntimeError as exc:      # refused to start: the full QP decides
                raise_if_interrupt(exc)
                rows = None
            if rows is not None:
                return rows
            self.working_set.full_solves += 1
        self.full_qp()
        rows = self._qp_ok(y)
        if rows is not None and self.working_set is not None:
            self.working_set.choose(rows)
        return rows

    def solve(self) -> float:
        """Feedback phase after ``fb`` has run: the QP, then ū_0 (guess's u_0 on failure). A QP
        the solver refuses to start (bounds crossed, from a guess gone astray) is a failed one."""
        y = self.qp.outputs["x"]
        try:
            self.success = self._solve_qp(y) is not None
        except RuntimeError as exc:
            raise_if_interrupt(exc)
            self.success = False
        self.status = "solved" if self.success else "failed"
        if not self.success:
            y[:] = 0.0
            self.fb.outputs["dx0"][:] = 0.0
            lo, hi = self.fb.outputs["lbx"][0], self.fb.outputs["ubx"][0]
            return float(self.u[0] + min(max(0.0, lo), hi))
        self.slack = float(y[self.design.horizon])
        return float(self.u[0] + y[0])

    def feedback(self, z0: np.ndarray, u_upper: np.ndarray, z_upper: np.ndarray) -> float:
        """Feedback with explicit bounds (|ū_i| ≤ u_upper_i, |S z̄_{i+1}| ≤ z_upper)."""
        self.fb.inputs["z0"][:] = z0
        self.fb.inputs["u_upper"][:] = u_upper
        self.fb.inputs["z_upper"][:] = np.ravel(z_upper)
        self.fb()
        return self.solve()

    def update(self) -> None:
        """Expand the QP step into the guess and shift it one sample."""
        self.upd()
        self.x[:] = self.upd.outputs["x_next"]
        self.u[:] = self.upd.outputs["u_next"]
