"""The ancillary (corrective) gain K(t_k) of the tube MPC: the LMI (17)–(18) of the paper.

The error model (12) is embedded in a polytope of L = 2^np discrete-time linear models, one per
vertex of a parameter box. Here np = 2:
  * the pendulum angle |θ1| at which the model is linearised (a scheduling parameter, measured;
    the linearisation at rest is even in θ1),
  * a scale on the pendulum mass m1 (an uncertain parameter: the model-mismatch box).
The embedding linearises at rest: it describes the error dynamics for moderate arm rates only
(at θ̇0 = 9 rad/s the centrifugal term doubles the pendulum's stiffness). Adding θ̇0 as a third
scheduling parameter was tried: beyond |θ̇0| = 4 rad/s no common P exists with this LMI.
With W = P⁻¹ and Y^l = κ^l W, for every vertex l

    [[W,                 *, *, *],
     [A^l W + B^l Y^l,   W, *, *],
     [Q^½ W,             0, I, *],
     [R^½ Y^l,           0, 0, I]]  ⪰ 0,            maximise trace(W),

which is  P − (A^l + B^l κ^l)ᵀ P (A^l + B^l κ^l) ⪰ Q + κ^lᵀ R κ^l  (15) by a Schur complement.
Alone, max trace(W) degenerates here (W grows along some axes while one semi-axis of the
ellipsoid zᵀPz ≤ 1 goes to zero, and the gains reach ≈ 400 N·m/rad). So the ancillary input
budget ū of the tube is added as the usual input LMI  [[ū², Y^l], [Y^lᵀ, W]] ⪰ 0, i.e.
|κ^l z| ≤ ū on that ellipsoid; the gains then come out of LQR size.
K(t_k) = Σ_l λ_l(t_k) κ^l with bilinear weights: |θ1| from the current state, the mass at
the middle of its range (it is not measured). Solved with cvxpy/Clarabel; the result is cached on
disk under a hash of the vertex models and weights.
"""
from __future__ import annotations

import hashlib
import itertools
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from control_nodes.linear import discretize
from interfaces.paths import cache_dir
from interfaces.plant_model import linearize
from interfaces.plant_params import PlantParams

CACHE_DIR = cache_dir("ancillary")


@dataclass(frozen=True)
class ParameterBox:
    pendulum_angle_rad: tuple[float, float]     # |θ1|
    pendulum_mass_scale: tuple[float, float]

    def vertices(self):
        """(|θ1|, mass scale) at every vertex; mass varies fastest."""
        return list(itertools.product(self.pendulum_angle_rad, self.pendulum_mass_scale))


def vertex_weights(box: ParameterBox, abs_theta1, clip):
    """λ_l: linear in the scheduled |θ1|, ½–½ over the unmeasured mass.

    ``clip`` clips to [0, 1] in the caller's algebra (floats or CasADi), so numpy and the
    compiled code share this one formula.
    """
    lo, hi = box.pendulum_angle_rad
    s = clip((abs_theta1 - lo) / (hi - lo))
    return [w * 0.5 for w in (1 - s, s) for _ in range(2)]


def scaled_plant(plant: PlantParams, mass_scale: float) -> PlantParams:
    return replace(plant, pendulum=replace(plant.pendulum,
                                           mass_kg=plant.pendulum.mass_kg * mass_scale))


def vertex_models(plant: PlantParams, box: ParameterBox, ts: float
                  ) -> list[tuple[np.ndarray, np.ndarray]]:
    """(A_d, B_d) at each vertex of ParameterBox.vertices()."""
    out = []
    for theta1, scale in box.vertices():
        a, b = linearize(scaled_plant(plant, scale), (0.0, theta1, 0.0, 0.0), 0.0)
        out.append(discretize(a, b, ts))
    return out


@dataclass(frozen=True)
class AncillaryGain:
    """P (4×4), the vertex gains κ^l (L×4) and the box they were computed for."""

    p: np.ndarray
    vertex_gains: np.ndarray
    vertices: list[tuple[np.ndarray, np.ndarray]]
    box: ParameterBox

    def weights(self, theta1: float) -> np.ndarray:
        return np.array(vertex_weights(self.box, abs(theta1), lambda x: min(max(x, 0.0), 1.0)))

    def gain(self, theta1: float) -> np.ndarray:
        """K(t_k) = Σ λ_l κ^l (u_co = K (z − z̄))."""
        return self.weights(theta1) @ self.vertex_gains

    def closed_loops(self, gain: np.ndarray) -> np.ndarray:
        """A^l + B^l K for every vertex, (L, 4, 4)."""
        return np.array([a + b @ gain[None, :] for a, b in self.vertices])

    def lyapunov_margins(self, q: np.ndarray, r: np.ndarray) -> np.ndarray:
        """min eigenvalue of P − A_clᵀ P A_cl − Q − κᵀRκ at each vertex (≥ 0 when (15) holds)."""
        out = []
        for (a, b), k in zip(self.vertices, self.vertex_gains):
            acl = a + b @ k[None, :]
            m = self.p - acl.T @ self.p @ acl - q - np.outer(k, k) * float(r[0, 0])
            out.append(np.linalg.eigvalsh(0.5 * (m + m.T)).min())
        return np.array(out)


def _cache_key(vertices, q, r, input_budget_nm) -> str:
    h = hashlib.sha256()
    for a, b in vertices:
        h.update(np.round(a, 12).tobytes())
        h.update(np.round(b, 12).tobytes())
    h.update(np.asarray(q, float).tobytes())
    h.update(np.asarray(r, float).tobytes())
    h.update(np.float64(input_budget_nm).tobytes())
    return h.hexdigest()[:20]


def solve_lmi(vertices, q: np.ndarray, r: np.ndarray, input_budget_nm: float
              ) -> tuple[np.ndarray, np.ndarray]:
    """max trace(W) s.t. (17) and the input LMI at every vertex; P = W⁻¹, κ^l = Y^l W⁻¹."""
    import cvxpy as cp

    n, m = vertices[0][1].shape
    w = cp.Variable((n, n), symmetric=True)
    ys = [cp.Variable((m, n)) for _ in vertices]
    q_half, r_half = np.sqrt(q), np.sqrt(r)
    constraints = [w >> 1e-9 * np.eye(n)]
    for (a, b), y in zip(vertices, ys):
        acl = a @ w + b @ y
        block = cp.bmat([
            [w, acl.T, (q_half @ w).T, (r_half @ y).T],
            [acl, w, np.zeros((n, n)), np.zeros((n, m))],
            [q_half @ w, np.zeros((n, n)), np.eye(n), np.zeros((n, m))],
            [r_half @ y, np.zeros((m, n)), np.zeros((m, n)), np.eye(m)],
        ])
        constraints.append(0.5 * (block + block.T) >> 0)
        budget = cp.bmat([[np.array([[input_budget_nm**2]]), y], [y.T, w]])
        constraints.append(0.5 * (budget + budget.T) >> 0)
    problem = cp.Problem(cp.Maximize(cp.trace(w)), constraints)
    problem.solve(solver=cp.CLARABEL)
    if problem.status not in ("optimal", "optimal_inaccurate"):
        raise RuntimeError(f"the ancillary-gain LMI is {problem.status}: widen the weights or "
                           "shrink the parameter box")
    w_val = w.value
    p = np.linalg.inv(w_val)
    gains = np.array([(y.value @ p).ravel() for y in ys])
    return 0.5 * (p + p.T), gains


def design_ancillary_gain(plant: PlantParams, box: ParameterBox, ts: float, q: np.ndarray,
                          r: np.ndarray, input_budget_nm: float,
                          cache_dir: Path | None = CACHE_DIR) -> AncillaryGain:
    """Solve (or load from the cache) the LMI for this plant, box, sample time and weights."""
    vertices = vertex_models(plant, box, ts)
    path = None
    if cache_dir is not None:
        path = Path(cache_dir) / f"{_cache_key(vertices, q, r, input_budget_nm)}.npz"
        if path.is_file():
            data = np.load(path)
            return AncillaryGain(data["p"], data["gains"], vertices, box)
    p, gains = solve_lmi(vertices, q, r, input_budget_nm)
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(".tmp.npz")
        np.savez(tmp, p=p, gains=gains)
        tmp.replace(path)
    return AncillaryGain(p, gains, vertices, box)
