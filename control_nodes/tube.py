"""The tube: reachable sets of the error e = z − z̄ under the ancillary law, and the tightening.

The paper's compact form of the tube is the union over the vertex closed loops
A_cl^l = A^l + B^l K(t_k) of the per-vertex propagations from T(t_k|t_k) = {0}:

    T(t_{k+i}|t_k) = ∪_l  ⊕_{m=0}^{i−1} (A_cl^l)^m W_e .

Each per-vertex set is a centred zonotope (W_e is a box, a zonotope; linear maps of zonotopes
are exact and Minkowski sums concatenate generators), so there is no wrapping: boxes propagated
through |A_cl| blow up here (ρ(|A_cl|) ≈ 10 while ρ(A_cl) ≈ 0.97). The union is taken where it
is used, in the support functions along the constrained directions c:

    h_i(c) = max_l Σ_{m<i} |cᵀ (A_cl^l)^m| w,     w = half-widths of W_e,

computed by the prefix sum  S_i^l = S_{i−1}^l + |(A_cl^l)^{i−1}| diag(w). This is the reachable
set for a parameter that is constant over the horizon (the mass is), which is what the formula
states.

Tightened sets (23):  Z̄_i = Z ⊖ D ⊖ T_i  (per-component bounds z_max − d − h_i) and
Ū_i = U ⊖ V ⊖ K T_i  (u_max − v − max_l Σ_m |K (A_cl^l)^m| w).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class TubeBounds:
    half_widths: np.ndarray      # (N+1, 4): interval hull of T_i, i = 0..N
    input_margin_nm: np.ndarray  # (N+1,): support of K T_i
    state_upper: np.ndarray      # (N+1, 4): tightened |z̄| bounds (inf where unconstrained)
    input_upper_nm: np.ndarray   # (N+1,): tightened |ū| bound

    @property
    def final_half_widths(self) -> np.ndarray:
        return self.half_widths[-1]


class ZonotopeTube:
    """Propagates T_i for i = 0..N and tightens the constraints, once per sample (online)."""

    def __init__(self, w_half: np.ndarray, d_half: np.ndarray, state_limits: np.ndarray,
                 input_limit_nm: float, input_margin_v_nm: float) -> None:
        self.w_half = np.asarray(w_half, dtype=float)
        self.d_half = np.asarray(d_half, dtype=float)
        self.state_limits = np.asarray(state_limits, dtype=float)  # inf = unconstrained
        self.input_limit_nm = input_limit_nm
        self.v_nm = input_margin_v_nm

    def propagate(self, closed_loops: np.ndarray, gain: np.ndarray, steps: int) -> TubeBounds:
        """closed_loops: (L, n, n) vertex matrices A^l + B^l K for the current K."""
        count, n, _ = closed_loops.shape
        power = np.broadcast_to(np.eye(n), (count, n, n)).copy()  # (A_cl^l)^m
        hull = np.zeros((count, n))
        k_support = np.zeros(count)
        half = np.zeros((steps + 1, n))
        k_margin = np.zeros(steps + 1)
        for i in range(1, steps + 1):
            mapped = power * self.w_half            # columns scaled: (A^m) diag(w)
            hull += np.abs(mapped).sum(axis=2)
            k_support += np.abs(gain @ mapped).sum(axis=1)
            half[i] = hull.max(axis=0)
            k_margin[i] = k_support.max()
            power = closed_loops @ power
        state_upper = self.state_limits - self.d_half - half
        input_upper = self.input_limit_nm - self.v_nm - k_margin
        return TubeBounds(half, k_margin, state_upper, input_upper)

    def supports(self, closed_loops: np.ndarray, directions: np.ndarray,
                 steps: int) -> np.ndarray:
        """h_{T_steps}(c) = max_l Σ_{m<steps} |cᵀ (A_cl^l)^m| w for each row c of
        ``directions`` (the support function of the tube along c)."""
        count, n, _ = closed_loops.shape
        power = np.broadcast_to(np.eye(n), (count, n, n)).copy()
        total = np.zeros((count, len(directions)))
        for _ in range(steps):
            total += np.abs(directions @ (power * self.w_half)).sum(axis=2)
            power = closed_loops @ power
        return total.max(axis=0)


def casadi_tube(ancillary, tube: ZonotopeTube, constrained: tuple[int, ...], horizon: int):
    """The same propagation and tightening as a CasADi function of the scheduling state.

    tube(θ1) -> K (4), half (4, N+1), k_margin (N+1), u_upper (N), z_upper (ns·N) where
    u_upper_i bounds |ū_i| (uses T_i) and z_upper the constrained |z̄_{i+1}| (uses T_{i+1}),
    stage-major. K interpolates the grid gains with the weights AncillaryGain.gain uses, and
    the closed loops are those of the four vertex models of θ1's cell, as in
    AncillaryGain.closed_loops.
    """
    import casadi as ca

    from control_nodes.ancillary_gain import interpolation_weights

    grid = ancillary.grid.pendulum_angle_rad
    theta1 = ca.SX.sym("theta1")
    x = ca.fmin(ca.fmax(ca.fabs(theta1), grid[0]), grid[-1])
    weights = ca.vertcat(*interpolation_weights(grid, ca.fabs(theta1), ca.fmin, ca.fmax))
    gain = ca.mtimes(weights.T, ca.DM(ancillary.grid_gains))          # 1 × 4
    last = ancillary.grid.cells - 1
    in_cell = [(x >= grid[j]) * ((x < grid[j + 1]) if j < last else 1)
               for j in range(ancillary.grid.cells)]
    n = 4
    closed = []
    for corner in range(4):        # the order of SchedulingGrid.cell_vertices
        a = sum(in_cell[j] * ca.DM(ancillary.vertices[2 * j + corner][0])
                for j in range(ancillary.grid.cells))
        b = sum(in_cell[j] * ca.DM(ancillary.vertices[2 * j + corner][1])
                for j in range(ancillary.grid.cells))
        closed.append(a + b @ gain)
    w = ca.DM(tube.w_half)
    powers = [ca.SX.eye(n) for _ in closed]
    hull = [ca.SX.zeros(n) for _ in closed]
    k_support = [0 for _ in closed]
    half_cols, k_margin = [ca.SX.zeros(n)], [ca.SX(0.0)]
    for _ in range(horizon):
        for l, acl in enumerate(closed):
            mapped = powers[l] @ ca.diag(w)
            hull[l] = hull[l] + ca.sum2(ca.fabs(mapped))
            k_support[l] = k_support[l] + ca.sum2(ca.fabs(gain @ mapped))
            powers[l] = acl @ powers[l]
        h, km = hull[0], k_support[0]
        for l in range(1, len(closed)):
            h, km = ca.fmax(h, hull[l]), ca.fmax(km, k_support[l])
        half_cols.append(h)
        k_margin.append(km)
    half = ca.horzcat(*half_cols)
    km_all = ca.vertcat(*k_margin)
    u_upper = tube.input_limit_nm - tube.v_nm - km_all[:horizon]
    limits = ca.DM(tube.state_limits[list(constrained)])
    d = ca.DM(tube.d_half[list(constrained)])
    z_upper = ca.vertcat(*[limits - d - half[list(constrained), i + 1] for i in range(horizon)])
    return ca.Function("tube_bounds", [theta1], [gain.T, half, km_all, u_upper, z_upper],
                       ["theta1"], ["K", "half", "k_margin", "u_upper", "z_upper"])
