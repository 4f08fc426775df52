r"""What no certificate with a fixed quadratic metric can give over the region the T-NMPC is in
charge of, proven by a dual certificate of infeasibility and re-checked in float64.

**The question.** The one-sample map of the plant, x⁺ = φ_σ(x, u) (the exact flow of the model
over the sample time Ts with u held, the pendulum's mass and inertia scaled by σ = (σm, σJ)),
has the Jacobians A_i = ∂φ/∂x, B_i = ∂φ/∂u at the points i of a grid over the region. Is there
one metric P ≻ 0 and gains K_i (one per point and per mass, free) with

    ‖A_i + B_i K_i‖_P ≤ ρ   for every i ?                                                   (P)

A certificate that an ancillary law contracts the error e = x − z by ρ per sample in the metric
P, V(e) = eᵀPe with V(e⁺) ≤ ρ² V(e), needs (P) at every point of the region: with a
differentiable law u = v + k(x, z), k(z, z) = 0, the error obeys e⁺ = (A + B K) e + o(e) with
A, B at the nominal (z, v) and K = ∂k/∂x there, so letting e → 0 gives ‖A + B K‖_P ≤ ρ. A grid
is a subset of the region: if (P) fails on it, it fails on the region, whatever the law (its
gains here may even differ per point and per mass, which no law that does not measure the mass
can do).

**The certificate of infeasibility.** With W = P⁻¹, (P) says (A_i + B_iK_i) W (A_i + B_iK_i)ᵀ ⪯
ρ² W. N_i an orthonormal basis of the null space of B_iᵀ removes the gain, since N_iᵀ(A_i +
B_iK_i) = N_iᵀA_i:

    N_iᵀ (A_i W A_iᵀ − ρ² W) N_i ⪯ 0   for every i.                                          (E)

(P) ⇒ (E) is the elimination lemma's necessary half, which is all the proof uses (the other
half, (E) strict ⇒ gains exist, is what ``find_metric`` relies on, and ``best_rates`` constructs
the gains). Matrices Z_i ⪰ 0, not all zero, with

    S(ρ) = Σ_i ( A_iᵀ N_i Z_i N_iᵀ A_i − ρ² N_i Z_i N_iᵀ ) ≻ 0                              (D)

make (E), and so (P), impossible: 0 < λ_min(S) tr W ≤ ⟨W, S⟩ = Σ_i tr(Z_i N_iᵀ(A_i W A_iᵀ −
ρ² W) N_i) ≤ 0. Since S(ρ') ⪰ S(ρ) for ρ' < ρ, one certificate excludes every rate up to ρ,
and it needs no bound on P's conditioning (a search for P with I ⪯ W ⪯ cI does). By the theorem
of alternatives, (D) exists exactly when no W satisfies (E) strictly; ``find_metric`` searches
that side. The certificate is written as the matrices M_i = N_i Z_i N_iᵀ (Z_i in the state's own
coordinates, free of the choice of basis: M_i ⪰ 0, M_i B_i = 0), and only for the few points
that carry it (Z_i = 0 elsewhere).

**The check.** ``verify`` recomputes, in float64 and without the solver, Z_i = N_iᵀ M_i N_i for
its own basis N_i of freshly computed Jacobians, keeps its positive semidefinite part (so Z_i ⪰
0 holds by construction), and returns the margin λ_min(S) / Σ tr Z_i: > 0 proves (P) infeasible.
A margin is accepted above ``PROVEN_MARGIN``, far above the float64 error of S (≈ 1e-15). The
Jacobians themselves are within ~1e-9 of the exact flow's (``SUBSTEPS`` RK4 steps, fourth
order); a perturbation ‖δA_i‖ ≤ ε moves the margin by at most 2 max‖A_i‖ ε + ε² (‖M_i‖ ≤ tr
M_i), ``jacobian_tolerance``.

**States.** θ0 enters neither the dynamics (∂f/∂θ0 = 0) nor a constraint, so the reduced state
(θ1, θ̇0, θ̇1) has a map of its own whose Jacobians are those of the full one without θ0's row and
column; with ``arm_angle`` the error keeps θ0 (the metric and the gains may use the arm's angle,
as the T-NMPC's do). The coordinates are (θ0,) θ1, θ̇0·``RATE_TIME_S``, θ̇1·``RATE_TIME_S``: all of
one order, for the solver's conditioning only (a metric in these coordinates is one in SI units).

**Grid.** θ1 ≥ 0 only: f(−z, −u) = −f(z, u), so the Jacobians at (−z, −u) are those at (z, u)
and the grid with its mirror image has the same Jacobians (the obstruction needs no symmetry: it
holds on any subset of the region's Jacobians).

Solved by Clarabel on the conic form written out here: well under a second for 2000 points,
where cvxpy's compilation of the 2000 cones of 3 × 3 (the error with θ0) alone takes half a
minute.
"""
from __future__ import annotations

import itertools
from collections.abc import Callable
from dataclasses import asdict, dataclass, replace

import numpy as np

from interfaces.plant_model import casadi_rk4
from interfaces.plant_params import PlantParams

RATE_TIME_S = 0.1                 # the rates enter the coordinates times this (rad/s -> rad)
SUBSTEPS = 10                     # RK4 steps per sample for the Jacobians of the exact flow
MASS_INERTIA_SPREAD = 0.1         # σm, σJ at the corners of [1 − s, 1 + s]²
GRID_COUNTS = (4, 5, 5, 5)        # points on θ1 ∈ [0, max], θ̇0, θ̇1, u ∈ [−max, max]
PROVEN_MARGIN = 1e-9              # a margin above this proves (P) infeasible
SUPPORT_FRACTION = 1e-3           # Z_i with tr Z_i below this × the largest are dropped
DEFAULT_RHO = {False: 1.18, True: 0.99}   # the rate certified by default: reduced, with θ0


@dataclass(frozen=True)
class JacobianGrid:
    """The points the Jacobians are taken at: θ1 on [0, theta1_max_rad], θ̇0, θ̇1 and u on
    symmetric intervals, ``counts`` points each (1: the interval's centre alone), at every
    corner (σm, σJ) of [1 − spread, 1 + spread]² (spread 0: the nominal plant alone)."""

    theta1_max_rad: float
    dtheta0_max_rad_s: float
    dtheta1_max_rad_s: float
    torque_max_nm: float
    mass_inertia_spread: float = MASS_INERTIA_SPREAD
    counts: tuple[int, int, int, int] = GRID_COUNTS

    def axes(self) -> list[np.ndarray]:
        th, d0, d1, u = (self.theta1_max_rad, self.dtheta0_max_rad_s, self.dtheta1_max_rad_s,
                         self.torque_max_nm)
        c = self.counts
        return [np.linspace(0.0, th, c[0]) if c[0] > 1 else np.zeros(1),
                *(np.linspace(-x, x, k) if k > 1 else np.zeros(1)
                  for x, k in zip((d0, d1, u), c[1:]))]

    def corners(self) -> list[tuple[float, float]]:
        s = self.mass_inertia_spread
        return [(1.0, 1.0)] if s == 0.0 else list(itertools.product((1 - s, 1 + s), repeat=2))

    def points(self) -> np.ndarray:
        """(L, 6): θ1, θ̇0, θ̇1, u, σm, σJ; the mass corners outermost."""
        states = np.array(list(itertools.product(*self.axes())))
        return np.vstack([np.hstack([states, np.tile(c, (len(states), 1))])
                          for c in self.corners()])

    def record(self) -> dict:
        return asdict(self)

    @classmethod
    def of_record(cls, record: dict) -> JacobianGrid:
        return cls(**{**record, "counts": tuple(record["counts"])})


def in_charge_grid(region, torque_limit_nm: float, mass_inertia_spread: float =
                   MASS_INERTIA_SPREAD, counts: tuple[int, int, int, int] = GRID_COUNTS
                   ) -> JacobianGrid:
    """The grid over the region the T-NMPC is in charge of (control_nodes.tnmpc.CertifiedRegion:
    |θ1| to the scheduling grid's end, |θ̇0| to the arm-rate constraint, |θ̇1| to the tube's
    bound) and every command |u| ≤ the torque limit."""
    return JacobianGrid(region.theta1_abs_rad[1], region.dtheta0_abs_rad_s[1],
                        region.dtheta1_abs_rad_s[1], torque_limit_nm, mass_inertia_spread,
                        counts)


@dataclass(frozen=True)
class Jacobians:
    """A (L, n, n) and B (L, n) of the one-sample map, in the certificate's coordinates."""

    a: np.ndarray
    b: np.ndarray

    def __len__(self) -> int:
        return len(self.a)

    def take(self, indices) -> Jacobians:
        return Jacobians(self.a[list(indices)], self.b[list(indices)])


def scaled_pendulum(plant: PlantParams, mass_scale: float, inertia_scale: float) -> PlantParams:
    """The plant with m1 → σm m1 and J1 → σJ J1 (J̄0, J̄1, m1 l0 r1 and m1 g r1 follow)."""
    p = plant.pendulum
    return replace(plant, pendulum=replace(p, mass_kg=p.mass_kg * mass_scale,
                                           inertia_kg_m2=p.inertia_kg_m2 * inertia_scale))


def coordinates_scale(arm_angle: bool) -> np.ndarray:
    """D with x_certificate = D x_SI: (θ0,) θ1, θ̇0·RATE_TIME_S, θ̇1·RATE_TIME_S."""
    return np.array(([1.0] if arm_angle else []) + [1.0, RATE_TIME_S, RATE_TIME_S])


def jacobians(plant: PlantParams, grid: JacobianGrid, sample_time_s: float,
              arm_angle: bool = False, substeps: int = SUBSTEPS) -> Jacobians:
    """(A, B) of the one-sample map at every point of the grid (jacobians_at)."""
    return jacobians_at(plant, grid.points(), sample_time_s, arm_angle, substeps)


def jacobians_at(plant: PlantParams, points: np.ndarray, sample_time_s: float,
                 arm_angle: bool = False, substeps: int = SUBSTEPS) -> Jacobians:
    """(A, B) of the one-sample map at points (L, 6) = (θ1, θ̇0, θ̇1, u, σm, σJ): the exact flow
    over sample_time_s with u held, differentiated through ``substeps`` RK4 steps of the model
    (interfaces.plant_model.casadi_rk4), θ0 = 0 (it enters nothing). In the certificate's
    coordinates: A → D A D⁻¹, B → D B."""
    import casadi as ca

    points = np.atleast_2d(np.asarray(points, dtype=float))
    keep = slice(0, 4) if arm_angle else slice(1, 4)
    d = coordinates_scale(arm_angle)
    n = 4 if arm_angle else 3
    a_all, b_all = np.empty((len(points), n, n)), np.empty((len(points), n))
    for corner in sorted({(p[4], p[5]) for p in points}):
        rows = np.flatnonzero((points[:, 4] == corner[0]) & (points[:, 5] == corner[1]))
        step = casadi_rk4(scaled_pendulum(plant, *corner), sample_time_s, substeps)
        z, u = ca.SX.sym("z", 4), ca.SX.sym("u", 1)
        zn = step(z, u)
        jac = ca.Function("one_sample_jacobians", [z, u],
                          [ca.jacobian(zn, z), ca.jacobian(zn, u)])
        states = np.hstack([np.zeros((len(rows), 1)), points[rows, :3]])
        a, b = jac.map(len(rows))(states.T, points[rows, 3][None, :])
        a = np.array(a).reshape(4, len(rows), 4).transpose(1, 0, 2)[:, keep, keep]
        b = np.array(b).reshape(4, len(rows)).T[:, keep]
        a_all[rows] = d[None, :, None] * a / d[None, None, :]
        b_all[rows] = d[None, :] * b
    return Jacobians(a_all, b_all)


# ---- the certificate -----------------------------------------------------------------------

@dataclass(frozen=True)
class Certificate:
    """M_i = N_i Z_i N_iᵀ at the grid points ``indices`` (Z_i = 0 at the others): proves (P)
    infeasible for every rate ≤ rho on the Jacobians ``jacobians(plant, grid, sample_time_s,
    arm_angle, substeps)``."""

    grid: JacobianGrid
    rho: float
    sample_time_s: float
    arm_angle: bool
    substeps: int
    indices: tuple[int, ...]
    m: np.ndarray                 # (k, n, n)


def null_bases(b: np.ndarray) -> np.ndarray:
    """(L, n, n − 1): an orthonormal basis of the null space of each B_iᵀ (batched SVD)."""
    _, _, vh = np.linalg.svd(b[:, None, :])
    return vh[:, 1:, :].transpose(0, 2, 1)


def _psd_part(x: np.ndarray) -> np.ndarray:
    w, v = np.linalg.eigh(0.5 * (x + np.swapaxes(x, -1, -2)))
    return (v * np.clip(w, 0.0, None)[..., None, :]) @ np.swapaxes(v, -1, -2)


def verify(jac: Jacobians, certificate: Certificate, rho: float) -> float:
    """λ_min(S(ρ)) / Σ tr Z_i of (D) on the Jacobians at the certificate's points, in float64
    and independent of the solver: Z_i = the positive semidefinite part of N_iᵀ M_i N_i for this
    function's own bases N_i. > 0 (above PROVEN_MARGIN) proves (P) infeasible at every rate ≤
    rho; −inf if the Z_i are all zero."""
    sub = jac.take(certificate.indices)
    n = null_bases(sub.b)
    z = _psd_part(np.swapaxes(n, 1, 2) @ np.asarray(certificate.m, dtype=float) @ n)
    total = float(np.trace(z, axis1=1, axis2=2).sum())
    if total <= 0.0:
        return -np.inf
    m = n @ z @ np.swapaxes(n, 1, 2)
    s = (np.swapaxes(sub.a, 1, 2) @ m @ sub.a - rho**2 * m).sum(axis=0)
    return float(np.linalg.eigvalsh(0.5 * (s + s.T)).min() / total)


def jacobian_tolerance(jac: Jacobians, certificate: Certificate, rho: float) -> float:
    """The ε such that the certificate still holds if every A_i it rests on is off by up to ε
    in the spectral norm: ΔS ⪯ Σ tr M_i (2‖A_i‖ε + ε²) I, against the margin t: ε = √(a² + t) − a,
    a = max ‖A_i‖."""
    t = verify(jac, certificate, rho)
    if not t > 0.0:
        return 0.0
    a = float(np.linalg.norm(jac.take(certificate.indices).a, ord=2, axis=(1, 2)).max())
    return float(np.sqrt(a * a + t) - a)


# ---- the conic programs (Clarabel: A x + s = b, s in K) --------------------------------------

def _svec_index(m: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rows, columns and weights of Clarabel's svec: the upper triangle by columns, the
    off-diagonal entries times √2."""
    rows, cols = zip(*[(i, j) for j in range(m) for i in range(j + 1)])
    rows, cols = np.array(rows), np.array(cols)
    return rows, cols, np.where(rows == cols, 1.0, np.sqrt(2.0))


def _svec(x: np.ndarray) -> np.ndarray:
    rows, cols, w = _svec_index(x.shape[-1])
    return x[..., rows, cols] * w


def _svec_basis(m: int) -> np.ndarray:
    """(d, m, m): E_k with X = Σ_k svec(X)_k E_k for symmetric X."""
    rows, cols, w = _svec_index(m)
    e = np.zeros((len(rows), m, m))
    for k, (i, j) in enumerate(zip(rows, cols)):
        e[k, i, j] = e[k, j, i] = 1.0 / w[k]
    return e


def _solve(q: np.ndarray, a, b: np.ndarray, cones: list):
    import clarabel
    import scipy.sparse as sp

    settings = clarabel.DefaultSettings()
    settings.verbose = False
    solver = clarabel.DefaultSolver(sp.csc_matrix((len(q), len(q))), q, sp.csc_matrix(a), b,
                                    cones, settings)
    solution = solver.solve()
    ok = str(solution.status) in ("Solved", "AlmostSolved")
    return (np.array(solution.x) if ok else None), float(-solution.obj_val) if ok else -np.inf


def _dual(jac: Jacobians, rho: float) -> tuple[float, np.ndarray | None]:
    """max t s.t. S(ρ) ⪰ t I, Σ tr Z_i = 1, Z_i ⪰ 0: (t*, the Z_i (L, n−1, n−1))."""
    import clarabel
    import scipy.sparse as sp

    count, n = jac.a.shape[:2]
    m = n - 1
    basis_n = null_bases(jac.b)
    e = _svec_basis(m)
    d = len(e)
    c = np.swapaxes(basis_n, 1, 2) @ jac.a                          # N_iᵀ A_i (L, m, n)
    terms = (np.einsum("lan,kab,lbq->lknq", c, e, c)
             - rho**2 * np.einsum("lna,kab,lqb->lknq", basis_n, e, basis_n))
    h = _svec(terms).transpose(2, 0, 1).reshape(-1, count * d)      # svec(S) = H z
    trace = np.tile(_svec(np.eye(m)), count)                        # Σ tr Z_i
    eye_n = _svec(np.eye(n))
    a = sp.vstack([sp.hstack([sp.csr_matrix(trace[None, :]), sp.csr_matrix((1, 1))]),
                   sp.hstack([sp.csr_matrix(-h), sp.csr_matrix(eye_n[:, None])]),
                   sp.hstack([-sp.identity(count * d), sp.csr_matrix((count * d, 1))])])
    b = np.concatenate([[1.0], np.zeros(len(eye_n) + count * d)])
    q = np.zeros(count * d + 1)
    q[-1] = -1.0
    cones = [clarabel.ZeroConeT(1), clarabel.PSDTriangleConeT(n)] + \
        [clarabel.PSDTriangleConeT(m)] * count
    x, t = _solve(q, a, b, cones)
    if x is None:
        return -np.inf, None
    return t, np.einsum("lk,kab->lab", x[:-1].reshape(count, d), e)


def find_certificate(jac: Jacobians, grid: JacobianGrid, rho: float, sample_time_s: float,
                     arm_angle: bool = False, substeps: int = SUBSTEPS) -> Certificate | None:
    """A certificate (D) at rho, verified, on as few points as the solver's answers lead to:
    the points whose Z_i carry more than SUPPORT_FRACTION of the largest, solved again on those
    alone while that drops points and still verifies; None if there is none (the solver's
    t* ≤ 0: a metric may exist, find_metric)."""
    n = null_bases(jac.b)

    def made(indices, zs):
        m = n[indices] @ zs @ np.swapaxes(n[indices], 1, 2)
        return Certificate(grid, float(rho), float(sample_time_s), bool(arm_angle),
                           int(substeps), tuple(int(i) for i in indices), m)

    t, z = _dual(jac, rho)
    if z is None or not t > 0.0:
        return None
    indices = np.arange(len(jac))
    best = None
    while True:
        traces = np.trace(z, axis1=1, axis2=2)
        keep = traces > SUPPORT_FRACTION * traces.max()
        candidate = made(indices[keep], z[keep])
        if verify(jac, candidate, rho) > PROVEN_MARGIN:
            best = candidate
        if keep.all() or best is not candidate:
            return best
        indices = indices[keep]
        t, z = _dual(jac.take(indices), rho)
        if z is None or not t > 0.0:
            return best


# ---- the other side: a metric that exists ------------------------------------------------------

def find_metric(jac: Jacobians, rho: float) -> np.ndarray | None:
    """W = P⁻¹ with (E) strict, by max s s.t. W ⪰ s I, −N_iᵀ(A_i W A_iᵀ − ρ² W) N_i ⪰ s I,
    tr W = 1 (the dual of find_certificate's program); None unless s* > 0. ``best_rates`` then
    gives the rate it achieves with its best gains."""
    import clarabel
    import scipy.sparse as sp

    count, n = jac.a.shape[:2]
    m = n - 1
    basis_n = null_bases(jac.b)
    f = _svec_basis(n)
    dn = len(f)
    awa = np.einsum("lij,kjp,lqp->lkiq", jac.a, f, jac.a) - rho**2 * f[None]
    inner = np.swapaxes(basis_n, 1, 2)[:, None] @ awa @ basis_n[:, None]   # (L, dn, m, m)
    g = _svec(inner).transpose(0, 2, 1).reshape(count * len(_svec_index(m)[0]), dn)
    eye_n, eye_m = _svec(np.eye(n)), _svec(np.eye(m))
    dm = len(eye_m)
    a = sp.vstack([sp.hstack([sp.csr_matrix(eye_n[None, :]), sp.csr_matrix((1, 1))]),
                   sp.hstack([-sp.identity(dn), sp.csr_matrix(eye_n[:, None])]),
                   sp.hstack([sp.csr_matrix(g), sp.csr_matrix(np.tile(eye_m, count)[:, None])])])
    b = np.concatenate([[1.0], np.zeros(dn + count * dm)])
    q = np.zeros(dn + 1)
    q[-1] = -1.0
    cones = [clarabel.ZeroConeT(1), clarabel.PSDTriangleConeT(n)] + \
        [clarabel.PSDTriangleConeT(m)] * count
    x, s = _solve(q, a, b, cones)
    if x is None or not s > 0.0:
        return None
    w = np.einsum("k,kab->ab", x[:-1], f)
    return w if metric_margin(jac, w, rho) > PROVEN_MARGIN else None


def metric_margin(jac: Jacobians, w: np.ndarray, rho: float) -> float:
    """min(λ_min(W), min_i λ_min(−N_iᵀ(A_i W A_iᵀ − ρ² W) N_i)) / tr W, in float64: > 0 means
    W satisfies (E) strictly at rho, so that gains with ‖A_i + B_iK_i‖_P < ρ exist."""
    w = 0.5 * (w + w.T)
    n = null_bases(jac.b)
    inner = np.swapaxes(n, 1, 2) @ (jac.a @ w @ np.swapaxes(jac.a, 1, 2) - rho**2 * w) @ n
    worst = min(np.linalg.eigvalsh(w).min(), np.linalg.eigvalsh(-inner).min())
    return float(worst / np.trace(w))


def best_rates(jac: Jacobians, w: np.ndarray) -> np.ndarray:
    """min over K of ‖A_i + B_i K‖_P for P = W⁻¹, per point: K_i = −(B_iᵀPB_i)⁻¹B_iᵀPA_i takes
    every (A_i + B_iK)x to the P-orthogonal projection of A_i x off B_i, the least for every x
    at once. A constructive check that a metric and gains with these rates exist."""
    p = np.linalg.inv(0.5 * (w + w.T))
    pb = jac.b @ p                                                  # (L, n): B_iᵀ P
    k = -np.einsum("ln,lnj->lj", pb, jac.a) / np.einsum("ln,ln->l", pb, jac.b)[:, None]
    closed = jac.a + jac.b[:, :, None] * k[:, None, :]
    values, vectors = np.linalg.eigh(p)
    root = (vectors * np.sqrt(values)) @ vectors.T                  # P^½
    scaled = root[None] @ closed @ np.linalg.inv(root)[None]
    return np.linalg.norm(scaled, ord=2, axis=(1, 2))


def applied_gain_rates(jac: Jacobians, points: np.ndarray,
                       gain_at: Callable[[float], np.ndarray]) -> np.ndarray:
    """The spectral radius of A_i + B_i K(|θ1_i|) per point, for a law u = v + K(|θ1|)(x̂ − z)
    whose gain (SI units, on the error with θ0) does not know the mass; ``jac`` with θ0
    (arm_angle). A lower bound on the rate any norm can certify for that law at that point:
    a contraction ‖e⁺‖ ≤ ρ‖e‖ of every small error at a nominal (z, v) needs ‖A + BK‖ ≤ ρ in
    that norm (the law is differentiable, as above), and every induced norm is at least the
    spectral radius. A gauge of a bounded convex set symmetric about 0 with 0 inside is a
    norm: the bound holds for an ellipsoid's and a polytope's alike."""
    d = coordinates_scale(True)
    if jac.a.shape[1] != 4:
        raise ValueError("applied_gain_rates needs the Jacobians with theta0 (arm_angle)")
    gains = np.array([np.asarray(gain_at(abs(pt[0])), dtype=float) / d for pt in points])
    closed = jac.a + jac.b[:, :, None] * gains[:, None, :]
    return np.abs(np.linalg.eigvals(closed)).max(axis=1)


# ---- one gain for every point -------------------------------------------------------------------

def single_gain(jac: Jacobians, rho: float) -> tuple[np.ndarray, np.ndarray] | None:
    """(P, K) with ‖A_i + B_i K‖_P ≤ ρ at every point with one gain K, as a law that does not
    know the point (the mass, the rates) must have; None if the LMI finds none. With W = P⁻¹,
    Y = K W: [[ρ² W, (A_i W + B_i Y)ᵀ], [A_i W + B_i Y, W]] ⪰ 0 (a Schur complement of
    (A_i + B_i K) W (A_i + B_i K)ᵀ ⪯ ρ² W), tr W = 1. In the certificate's coordinates. A solve
    that ends short of optimal counts as none found, which can only raise the rate reported."""
    import cvxpy as cp

    n = jac.a.shape[1]
    w, y = cp.Variable((n, n), symmetric=True), cp.Variable((1, n))
    constraints = [w >> 1e-6 * np.eye(n), cp.trace(w) == 1.0]
    for a, b in zip(jac.a, jac.b):
        closed = a @ w + b[:, None] @ y
        block = cp.bmat([[rho**2 * w, closed.T], [closed, w]])
        constraints.append(0.5 * (block + block.T) >> 0)
    problem = cp.Problem(cp.Minimize(0), constraints)
    try:
        problem.solve(solver=cp.CLARABEL)
    except cp.error.SolverError:
        return None
    if problem.status != "optimal" or w.value is None:
        return None
    p = np.linalg.inv(0.5 * (w.value + w.value.T))
    return 0.5 * (p + p.T), (y.value @ p).ravel()


def gain_rates(jac: Jacobians, p: np.ndarray, gain: np.ndarray) -> np.ndarray:
    """‖A_i + B_i K‖_P per point, recomputed in float64 from P and K alone."""
    values, vectors = np.linalg.eigh(0.5 * (p + p.T))
    if values.min() <= 0.0:
        raise ValueError(f"P is not positive definite (smallest eigenvalue {values.min():.3e})")
    root = (vectors * np.sqrt(values)) @ vectors.T
    closed = jac.a + jac.b[:, :, None] * np.asarray(gain, dtype=float)[None, None, :]
    return np.linalg.norm(root[None] @ closed @ np.linalg.inv(root)[None], ord=2, axis=(1, 2))


def single_gain_rate(jac: Jacobians, lo: float = 0.5, hi: float = 1.6, iterations: int = 8
                     ) -> tuple[float, np.ndarray, np.ndarray] | None:
    """The least ρ (bisection on [lo, hi]) for which single_gain finds (P, K), with them; the
    rate is that of gain_rates, not the solver's."""
    found = None
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        solution = single_gain(jac, mid)
        if solution is None:
            lo = mid
            continue
        hi = mid
        found = solution
    if found is None:
        return None
    p, gain = found
    return float(gain_rates(jac, p, gain).max()), p, gain


# ---- the largest excluded rate -------------------------------------------------------------------

@dataclass(frozen=True)
class RateBracket:
    """Every rate ≤ excluded_rho is proven impossible (a verified certificate); a metric with
    gains reaching metric_rho exists (best_rates of a found W); None where none was found."""

    excluded_rho: float | None
    certificate: Certificate | None
    metric_rho: float | None
    models: int


def rate_bracket(jac: Jacobians, grid: JacobianGrid, sample_time_s: float,
                 arm_angle: bool = False, lo: float = 0.0, hi: float = 1.6,
                 iterations: int = 12, progress: Callable[[str], None] | None = None
                 ) -> RateBracket:
    """Bisection on ρ between lo and hi: a verified certificate moves lo up (a certificate at ρ
    is one at every ρ' < ρ); anything else moves hi down, to the rate a verified metric's best
    gains reach where one is found, else to ρ (the search goes on below for the largest rate
    that can be proven excluded)."""
    excluded, cert, metric = None, None, None
    for step in range(iterations):
        mid = 0.5 * (lo + hi)
        if progress:
            progress(f"rho {mid:.4f} ({step + 1}/{iterations})")
        found = find_certificate(jac, grid, mid, sample_time_s, arm_angle)
        if found is not None:
            excluded, cert, lo = mid, found, mid
            continue
        w = find_metric(jac, mid)
        if w is None:
            hi = mid
            continue
        reached = float(best_rates(jac, w).max())
        metric = reached if metric is None else min(metric, reached)
        hi = min(mid, reached)
    return RateBracket(excluded, cert, metric, len(jac))


# ---- as data ----------------------------------------------------------------------------------

def certificate_record(certificate: Certificate, plant: PlantParams, margin: float) -> dict:
    """The certificate as a file: what it proves, the grid, how the Jacobians are computed, and
    M_i at the points that carry it, in the certificate's coordinates."""
    points = certificate.grid.points()
    states = (["theta0_rad"] if certificate.arm_angle else []) + \
        ["theta1_rad", "dtheta0_rad_s", "dtheta1_rad_s"]
    return {
        "proves": (f"no metric P > 0 and no gains K_i give ||A_i + B_i K_i||_P <= rho for any "
                   f"rho <= {certificate.rho} over the Jacobians (A_i, B_i) of the grid"),
        "condition": "S = sum_i (A_i' M_i A_i - rho^2 M_i) is positive definite, with M_i = "
                     "N_i Z_i N_i', Z_i positive semidefinite, N_i a basis of the null space "
                     "of B_i' (Z_i = 0 at the grid points not listed)",
        "rho": certificate.rho,
        "margin": margin,
        "states": states,
        "coordinates_scale": coordinates_scale(certificate.arm_angle).tolist(),
        "grid": certificate.grid.record(),
        "grid_points": "theta1, dtheta0, dtheta1, u: every combination of the axes "
                       "(theta1 in [0, max], the others symmetric, linspace), at every "
                       "(mass, inertia) scale corner, the corners outermost",
        "jacobians": {
            "map": "the exact flow of interfaces.plant_model over sample_time_s with u held, "
                   "pendulum mass and inertia scaled, theta0 = 0; differentiated through "
                   "`substeps` RK4 steps (control_nodes.certificate_limit.jacobians)",
            "sample_time_s": certificate.sample_time_s,
            "substeps": certificate.substeps,
            "arm_angle": certificate.arm_angle,
            "plant": plant.name,
            "plant_model_parameters": {
                "arm": asdict(plant.arm), "pendulum": asdict(plant.pendulum),
                "gravity_m_s2": plant.gravity_m_s2, "arm_damping_nms": plant.arm_damping_nms},
        },
        "models": [{"grid_index": i,
                    **dict(zip(("theta1_rad", "dtheta0_rad_s", "dtheta1_rad_s", "torque_nm",
                                "mass_scale", "inertia_scale"), points[i].tolist())),
                    "M": mi.tolist()}
                   for i, mi in zip(certificate.indices, certificate.m)],
    }


def certificate_of_record(record: dict) -> Certificate:
    grid = JacobianGrid.of_record(record["grid"])
    points = grid.points()
    for model in record["models"]:
        here = points[model["grid_index"]]
        stated = [model[k] for k in ("theta1_rad", "dtheta0_rad_s", "dtheta1_rad_s",
                                     "torque_nm", "mass_scale", "inertia_scale")]
        if not np.allclose(here, stated, rtol=0.0, atol=1e-12):
            raise ValueError(f"grid point {model['grid_index']} is {here.tolist()}, the file "
                             f"says {stated}")
    j = record["jacobians"]
    return Certificate(grid, float(record["rho"]), float(j["sample_time_s"]),
                       bool(j["arm_angle"]), int(j["substeps"]),
                       tuple(m["grid_index"] for m in record["models"]),
                       np.array([m["M"] for m in record["models"]], dtype=float))
