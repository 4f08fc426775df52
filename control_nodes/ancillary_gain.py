"""The ancillary (corrective) gain K(|θ1|) of the tube MPC and its certificate: the LMI (17)–(18)
of the paper over a scheduling grid, solved so that the gain that is applied is certified.

**Models.** The error model (12) is embedded in a polytope of discrete-time linear models
(A, B), linearised at rest at the vertices of a box: the pendulum angle |θ1| on a grid
g_0 < … < g_G (a scheduling parameter, measured; the linearisation at rest is even in θ1), times
a scale on the pendulum mass m1 in [m_lo, m_hi] (the model mismatch, not measured). Cell j is
[g_j, g_{j+1}] × [m_lo, m_hi]; its four vertex models are those at its corners.

**Applied gain.** One gain κ_j per grid point (none per mass: the mass is not measured), and
between grid points the piecewise-linear interpolation K(θ) = (1 − s) κ_j + s κ_{j+1},
s = (|θ1| − g_j) / (g_{j+1} − g_j); |θ1| beyond g_G is held at κ_G (outside the certified
region: the supervisor hands back before, see ``CertifiedRegion``).

**LMI.** With W = P⁻¹ and Y_j = κ_j W, for every cell j, each of its two gains κ ∈ {κ_j,
κ_{j+1}} and each of its four vertex models (A, B):

    [[W,            *, *, *],
     [A W + B Y,    W, *, *],
     [Qd^½ W,       0, I, *],
     [R^½ Y,        0, 0, I]]  ⪰ 0,      and   [[ū², Y], [Yᵀ, W]] ⪰ 0,      maximise trace(W),

the first being P − (A + Bκ)ᵀ P (A + Bκ) ⪰ Qd + κᵀ R κ by a Schur complement, with the design
weight Qd = Q + δI (δ = ``design_margin``), so that condition (15) for the weight Q holds with
room for the solver's tolerance; the second bounds |κ e| ≤ ū on the ellipsoid eᵀPe ≤ 1 (without
it max trace(W) degenerates into gains of ≈ 400 N·m/rad).

**Why the applied gain is certified.** For fixed P and (A, B) the margin
m(K) = λ_min(P − (A + BK)ᵀ P (A + BK) − Q − KᵀRK) is a concave function of K (K ↦ (A + BK)ᵀ P
(A + BK) + KᵀRK is matrix-convex, λ_min is concave and non-decreasing), so on the segment
between κ_j and κ_{j+1} it is at least its value at one of the two ends. The LMI makes it
≥ δ λ_min(I) > 0 at both ends for every vertex model of the cell: (15) holds for every gain the
controller applies in cell j, at every vertex of that cell ("all vertex pairs"), and for every
model in their convex hull (the same argument in (A, B)). ``condition_15_margins`` re-checks
this from the numbers alone; ``furuta certify --json`` writes them.

**What is not proven.** The linearisation between grid points and masses is not exactly the
convex combination of the vertex models, and the rates enter the error dynamics only through
W_e (the mismatch bound over the region, tnmpc.mismatch_bound): both are checked numerically
(the true linearisation on a fine grid, and Monte Carlo runs), not proven.

Solved with cvxpy/Clarabel; the result is cached on disk under a hash of the vertex models and
weights.
"""
from __future__ import annotations

import hashlib
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from control_nodes.linear import discretize
from interfaces.paths import cache_dir
from interfaces.plant_model import linearize
from interfaces.plant_params import PlantParams

CACHE_DIR = cache_dir("ancillary")


@dataclass(frozen=True)
class SchedulingGrid:
    """The parameter box of the polytope: |θ1| on a grid (scheduled) × the mass scale range."""

    pendulum_angle_rad: tuple[float, ...]       # g_0 < … < g_G, |θ1|
    pendulum_mass_scale: tuple[float, float]    # [m_lo, m_hi]

    def __post_init__(self) -> None:
        g = self.pendulum_angle_rad
        if len(g) < 2 or any(b <= a for a, b in zip(g, g[1:])) or g[0] < 0.0:
            raise ValueError(f"the scheduling grid must increase from >= 0, got {g}")

    @property
    def cells(self) -> int:
        return len(self.pendulum_angle_rad) - 1

    def vertices(self) -> list[tuple[float, float]]:
        """(|θ1|, mass scale) of every vertex model, grid point major, mass fastest."""
        return [(t, m) for t in self.pendulum_angle_rad for m in self.pendulum_mass_scale]

    def cell_vertices(self, j: int) -> list[int]:
        """Indices (into vertices()) of the four vertex models of cell j."""
        return [2 * j, 2 * j + 1, 2 * j + 2, 2 * j + 3]

    def certified_pairs(self) -> list[tuple[int, int]]:
        """(grid gain, vertex model) of every pair the LMI certifies: each cell's two gains
        with each of its four vertex models (pairs shared by neighbouring cells once)."""
        return sorted({(g, v) for j in range(self.cells) for g in (j, j + 1)
                       for v in self.cell_vertices(j)})

    def cell(self, abs_theta1: float) -> tuple[int, float]:
        """(cell index, s in [0, 1]) of |θ1| (clipped to the grid)."""
        g = self.pendulum_angle_rad
        x = min(max(abs_theta1, g[0]), g[-1])
        j = min(int(np.searchsorted(g, x, side="right")) - 1, self.cells - 1)
        return j, (x - g[j]) / (g[j + 1] - g[j])


def interpolation_weights(grid: tuple[float, ...], abs_theta1, fmin, fmax) -> list:
    """The weights of the grid gains in K(|θ1|): hat functions, summing to 1 on [g_0, g_G]
    (|θ1| clipped to it). ``fmin``/``fmax`` are the caller's algebra's (floats or CasADi), so
    numpy and the compiled code share this one formula."""
    x = fmin(fmax(abs_theta1, grid[0]), grid[-1])
    weights = []
    for i, g in enumerate(grid):
        rise = (x - grid[i - 1]) / (g - grid[i - 1]) if i > 0 else 1.0
        fall = (grid[i + 1] - x) / (grid[i + 1] - g) if i < len(grid) - 1 else 1.0
        weights.append(fmax(fmin(fmin(rise, fall), 1.0), 0.0))
    return weights


def scaled_plant(plant: PlantParams, mass_scale: float) -> PlantParams:
    return replace(plant, pendulum=replace(plant.pendulum,
                                           mass_kg=plant.pendulum.mass_kg * mass_scale))


def linear_model(plant: PlantParams, abs_theta1: float, mass_scale: float, ts: float
                 ) -> tuple[np.ndarray, np.ndarray]:
    """(A_d, B_d) of the linearisation at rest at θ1, with the pendulum mass scaled."""
    a, b = linearize(scaled_plant(plant, mass_scale), (0.0, abs_theta1, 0.0, 0.0), 0.0)
    return discretize(a, b, ts)


def vertex_models(plant: PlantParams, grid: SchedulingGrid, ts: float
                  ) -> list[tuple[np.ndarray, np.ndarray]]:
    """(A_d, B_d) at each vertex of grid.vertices()."""
    return [linear_model(plant, t, m, ts) for t, m in grid.vertices()]


def condition_15_margin(p: np.ndarray, a: np.ndarray, b: np.ndarray, gain: np.ndarray,
                        q: np.ndarray, r: float) -> float:
    """λ_min(P − A_clᵀ P A_cl − Q − KᵀRK) with A_cl = A + B K (≥ 0: (15) holds)."""
    acl = a + b @ np.asarray(gain, dtype=float)[None, :]
    m = p - acl.T @ p @ acl - q - np.outer(gain, gain) * r
    return float(np.linalg.eigvalsh(0.5 * (m + m.T)).min())


@dataclass(frozen=True)
class AncillaryGain:
    """P (4×4), the grid gains κ_j (G+1 × 4), the vertex models and the grid."""

    p: np.ndarray
    grid_gains: np.ndarray
    vertices: list[tuple[np.ndarray, np.ndarray]]
    grid: SchedulingGrid

    def weights(self, theta1: float) -> np.ndarray:
        return np.array(interpolation_weights(self.grid.pendulum_angle_rad, abs(theta1),
                                              min, max))

    def gain(self, theta1: float) -> np.ndarray:
        """K(|θ1|) (u_co = K (ẑ − z̄))."""
        return self.weights(theta1) @ self.grid_gains

    def cell_models(self, theta1: float) -> list[tuple[np.ndarray, np.ndarray]]:
        """The four vertex models of the cell |θ1| is in."""
        j, _ = self.grid.cell(abs(theta1))
        return [self.vertices[i] for i in self.grid.cell_vertices(j)]

    def closed_loops(self, gain: np.ndarray, theta1: float) -> np.ndarray:
        """A^l + B^l K for the vertex models of θ1's cell, (4, 4, 4)."""
        return np.array([a + b @ gain[None, :] for a, b in self.cell_models(theta1)])

    def vertex_pair_margins(self, q: np.ndarray, r: np.ndarray) -> np.ndarray:
        """Condition (15)'s margin for every certified (gain, vertex model) pair."""
        return np.array([condition_15_margin(self.p, *self.vertices[v], self.grid_gains[g], q,
                                             float(r[0, 0]))
                         for g, v in self.grid.certified_pairs()])


def _cache_key(vertices, grid: SchedulingGrid, q, r, input_budget_nm, margin) -> str:
    h = hashlib.sha256(b"grid-all-pairs-v2")
    for a, b in vertices:
        h.update(np.round(a, 12).tobytes())
        h.update(np.round(b, 12).tobytes())
    for value in (grid.pendulum_angle_rad, q, r, input_budget_nm, margin):
        h.update(np.asarray(value, float).tobytes())
    return h.hexdigest()[:20]


def solve_lmi(vertices, grid: SchedulingGrid, q: np.ndarray, r: np.ndarray,
              input_budget_nm: float, design_margin: float) -> tuple[np.ndarray, np.ndarray]:
    """max trace(W) s.t. (17) for every certified pair and the input LMI for every grid gain;
    P = W⁻¹, κ_j = Y_j W⁻¹.

    Solved in the input scaled by the budget (ũ = u / budget: B̃ = B budget, R̃ = R budget²,
    |K̃ e| ≤ 1, K = budget K̃), the same problem, so a rig whose inputs are small numbers (a
    0.05 N·m motor) is as well conditioned as one of 10 N·m."""
    import cvxpy as cp

    scale = float(input_budget_nm)
    vertices = [(a, b * scale) for a, b in vertices]
    r = r * scale**2
    input_budget_nm = 1.0
    n, m = vertices[0][1].shape
    w = cp.Variable((n, n), symmetric=True)
    ys = [cp.Variable((m, n)) for _ in grid.pendulum_angle_rad]
    q_half = np.linalg.cholesky(q + design_margin * np.eye(n)).T
    r_half = np.sqrt(r)
    constraints = [w >> 1e-9 * np.eye(n)]
    for g, v in grid.certified_pairs():
        a, b = vertices[v]
        y = ys[g]
        acl = a @ w + b @ y
        block = cp.bmat([
            [w, acl.T, (q_half @ w).T, (r_half @ y).T],
            [acl, w, np.zeros((n, n)), np.zeros((n, m))],
            [q_half @ w, np.zeros((n, n)), np.eye(n), np.zeros((n, m))],
            [r_half @ y, np.zeros((m, n)), np.zeros((m, n)), np.eye(m)],
        ])
        constraints.append(0.5 * (block + block.T) >> 0)
    for y in ys:
        budget = cp.bmat([[np.array([[input_budget_nm**2]]), y], [y.T, w]])
        constraints.append(0.5 * (budget + budget.T) >> 0)
    problem = cp.Problem(cp.Maximize(cp.trace(w)), constraints)
    problem.solve(solver=cp.CLARABEL)
    if problem.status not in ("optimal", "optimal_inaccurate"):
        raise RuntimeError(f"the ancillary-gain LMI is {problem.status}: widen the weights, "
                           "refine or shorten the scheduling grid, or shrink the mass box")
    p = np.linalg.inv(w.value)
    gains = scale * np.array([(y.value @ p).ravel() for y in ys])
    return 0.5 * (p + p.T), gains


def design_ancillary_gain(plant: PlantParams, grid: SchedulingGrid, ts: float, q: np.ndarray,
                          r: np.ndarray, input_budget_nm: float, design_margin: float,
                          cache_dir: Path | None = CACHE_DIR) -> AncillaryGain:
    """Solve (or load from the cache) the LMI for this plant, grid, sample time and weights."""
    vertices = vertex_models(plant, grid, ts)
    path = None
    if cache_dir is not None:
        key = _cache_key(vertices, grid, q, r, input_budget_nm, design_margin)
        path = Path(cache_dir) / f"{key}.npz"
        if path.is_file():
            data = np.load(path)
            return AncillaryGain(data["p"], data["gains"], vertices, grid)
    p, gains = solve_lmi(vertices, grid, q, r, input_budget_nm, design_margin)
    margins = AncillaryGain(p, gains, vertices, grid).vertex_pair_margins(q, r)
    if margins.min() < 0.0:        # the solver's tolerance ate the design margin
        raise RuntimeError(f"the ancillary-gain LMI's solution misses (15) by {margins.min():.2e}:"
                           " raise ancillary.design_margin")
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(".tmp.npz")
        np.savez(tmp, p=p, gains=gains)
        tmp.replace(path)
    return AncillaryGain(p, gains, vertices, grid)
