r"""A contraction certificate for the nonlinear plant over a box, proven by interval enclosures,
and the robust invariant set it gives (or the reason it gives none).

**The error system.** The plant over one sample Ts, from the reduced state r = (θ1, θ̇0, θ̇1) (θ0
enters no equation, ∂f/∂θ0 = 0), with the previous command acting for the command delay d and
the new one after it, and the pendulum's mass and inertia scaled by σ = (σm, σJ):

    r⁺ = G_σ(r, a, b),   a the command during [0, d), b during [d, Ts)                     (G)

(RK4 at ``STEP_S``, the physics' step, d a multiple of it). The nominal z moves by the same map
at σ = 1, z⁺ = G_1(z, v_prev, v). The ancillary law sees the error and its own previous output,

    u = v + u_co,   u_co = K x,   x = (e, α),   e = r − z,   α = u_co of the previous sample,

so the delay is part of the state, not a disturbance: the plant's first d runs on v_prev + α.
Without disturbance (same σ in plant and nominal, the state measured exactly),

    e⁺ = G_σ(z + e, v_prev + α, v + Kx) − G_σ(z, v_prev, v),   α⁺ = K x.                    (X)

**The claim.** For every z and z + e in the box Z, every command of the plant and the nominal
within |u| ≤ U, every σ in the mass box Σ:  ‖x⁺‖_P ≤ ρ ‖x‖_P.

**The proof.** By the mean-value theorem along the segment from (z, v_prev, v) to (z + e,
v_prev + α, v + Kx), e⁺ = J̄ (e, α, Kx) with J̄ = ∫₀¹ J(segment(s)) ds, J = ∂G_σ/∂(r, a, b). The
box is convex, so the segment stays in it and J̄ lies in the convex hull of {J(ξ)} over the box.
So x⁺ = (Ā + B̄K) x with (Ā, B̄) in that hull (Ā = [[J_r, J_a], [0, 0]], B̄ = [J_b; 1]), and
‖L(Ā + B̄K)L⁻¹‖₂ (P = LᵀL) is convex in (Ā, B̄): its largest value over the hull is its largest
over the box's points. Those are bounded through a grid over ξ: on a cell of the grid with
half-widths h, the multilinear interpolant of J from the cell's corners is a convex combination
of the corners' J, and it misses J by at most (the 1-D linear interpolation error, one axis
after the other)

    R = Σ_k (h_k² / 2) max_cell |∂²J/∂ξ_k²|                                                 (R)

entrywise, where the maximum is an interval enclosure over the cell (control_nodes.interval,
rigorous up to float rounding, moved outward) and R the largest over the cells. So every closed
loop of the box is Σ_p w_p M_p + Δ, w ≥ 0, Σ w = 1, M_p the grid points' closed loops, |Δ| ≤
R_cl = R_[r,a] + R_b |K| on the error's rows, and

    ‖L(Σ w_p M_p + Δ)L⁻¹‖ ≤ max_p ‖L M_p L⁻¹‖ + ‖ |L| R_cl |L⁻¹| ‖ = ρ.                    (ρ)

L is taken as (D⁻¹PD⁻¹)^½ D (any factor of P gives the same norm; this one keeps |L| R |L⁻¹|
small). Only the points' J are float values (FLOAT_SLACK covers their error) and the map is the
RK4 of the model at the physics' step (its difference to the exact flow, ~1e-12 per sample, is
not bounded here; the tests re-check with CVODES).

**The invariant set.** With the disturbances of what runs, the nominal's mass (σ = 1 against
the plant's σ) and the estimate's error η (the law sees e + η),

    x⁺ = (Ā + B̄K) x + B̄ K_e η + (w_σ, 0),   w_σ = G_σ(z, v_prev, v) − G_1(z, v_prev, v),

and w_σ = ∂G/∂σ(σ̄)(σ − 1) by the mean value in σ, enclosed the same way over the box Z_n the
nominal is kept in (z ∈ Z_n, |v|, |v_prev| ≤ U_n). Upright at rest, G_σ(0, 0, 0) = 0 for every
σ: w_σ shrinks with Z_n, and a nominal kept nearer upright leaves E more room. With δ the
largest ‖L d‖ over the disturbances' box, E = {x : ‖x‖_P ≤ δ / (1 − ρ)} is robustly invariant,
provided the box holds what it needs: z ∈ Z_n ∩ (Z ⊖ E_e) (the nominal box), and |v|, |v_prev|
≤ min(U_n, U − max(max_E |Kx| + |K_e| η, max_E |α|)) (the nominal input bound).
``invariant_set`` reports E and those bounds, or that they are empty.
"""
from __future__ import annotations

import itertools
import warnings
from dataclasses import dataclass

import numpy as np

from control_nodes.certificate_limit import scaled_pendulum
from control_nodes.interval import enclose
from control_nodes.linear import dlqr
from interfaces.plant_model import casadi_rhs
from interfaces.plant_params import PlantParams

STEP_S = 0.001                  # RK4 step of the map: the physics' step
FLOAT_SLACK = 1e-12             # added to the remainder: the float error of the points' J
RATE_SCALE_S = 0.1              # rates enter the metric's coordinates times this (rad/s → rad)
# ξ = (θ1, θ̇0, θ̇1, a, b, σm, σJ)
XI_NAMES = ("theta1", "dtheta0", "dtheta1", "input_before_delay", "input_after_delay",
            "mass_scale", "inertia_scale")


@dataclass(frozen=True)
class CertifiedBox:
    """|θ1| ≤ theta1_rad, |θ̇0| ≤ dtheta0_rad_s, |θ̇1| ≤ dtheta1_rad_s, every command |u| ≤
    input_nm, σm and σJ in [1 − mass_spread, 1 + mass_spread]."""

    theta1_rad: float
    dtheta0_rad_s: float
    dtheta1_rad_s: float
    input_nm: float
    mass_spread: float

    def half_widths(self) -> np.ndarray:
        return np.array([self.theta1_rad, self.dtheta0_rad_s, self.dtheta1_rad_s,
                         self.input_nm, self.input_nm, self.mass_spread, self.mass_spread])

    def state_half(self) -> np.ndarray:
        return np.array([self.theta1_rad, self.dtheta0_rad_s, self.dtheta1_rad_s])


def coordinates() -> np.ndarray:
    """D: x_metric = D x, x = (θ1, θ̇0, θ̇1, α): rates × RATE_SCALE_S, α (N·m) × RATE_SCALE_S."""
    return np.array([1.0, RATE_SCALE_S, RATE_SCALE_S, RATE_SCALE_S])


def error_map(plant: PlantParams, sample_time_s: float, delay_s: float,
              arm_angle: bool = False):
    """(ξ, vec J): the SX symbol ξ (7) and the Jacobian J = ∂G/∂ξ (3 × 7) as a column-major
    vector of 21, an expression of ξ. ``arm_angle``: G also gives θ0⁺ − θ0 (its first row;
    J is 4 × 7, a vector of 28), for a law that uses the arm angle's error."""
    import casadi as ca

    steps = int(round(sample_time_s / STEP_S))
    delay_steps = int(round(delay_s / STEP_S))
    if abs(steps * STEP_S - sample_time_s) > 1e-12 or abs(delay_steps * STEP_S - delay_s) > 1e-12:
        raise ValueError(f"the sample time {sample_time_s} s and the delay {delay_s} s must be "
                         f"multiples of {STEP_S} s")
    xi = ca.SX.sym("xi", 7)
    scales = ca.SX.sym("scales", 2)
    rhs = casadi_rhs(scaled_pendulum(plant, scales[0], scales[1]), scales)

    def f(r, u):
        out = rhs(ca.vertcat(0.0, r[-3:]), u, xi[5:7])
        return out if arm_angle else out[1:]

    r = ca.vertcat(0.0, xi[:3]) if arm_angle else xi[:3]
    for k in range(steps):
        u = xi[3] if k < delay_steps else xi[4]
        k1 = f(r, u)
        k2 = f(r + 0.5 * STEP_S * k1, u)
        k3 = f(r + 0.5 * STEP_S * k2, u)
        k4 = f(r + STEP_S * k3, u)
        r = r + STEP_S / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    rows = 4 if arm_angle else 3
    return xi, ca.reshape(ca.jacobian(r, xi), 7 * rows, 1)


def frozen_spectral_radius(plant: PlantParams, box: CertifiedBox, counts: tuple[int, ...],
                           sample_time_s: float, delay_s: float,
                           gain_of) -> tuple[float, np.ndarray]:
    """(largest spectral radius, ξ where): over the grid's points of ``box``, for the law u_co =
    K(|θ1|) e with e = (e_θ0, e_θ1, e_θ̇0, e_θ̇1) and no use of its previous output (the T-NMPC's
    ancillary law; ``gain_of(θ1)`` gives K), of its frozen closed loop on x = (e, α), α the
    previous u_co acting for the delay:

        M(ξ) = [[A + B K, J_a], [K, 0]],   A = [e_θ0-column 1, J_r],   B = J_b.

    A lower bound of every rate any metric can prove for that law over the box: near ξ, for
    small enough x, x⁺ = M(ξ) x + o(|x|) (the scheduling's own derivative multiplies e), so
    ‖x⁺‖_P ≤ ρ‖x‖_P for all of them needs ‖M(ξ)‖_P ≤ ρ, and every induced norm of M is at least
    its spectral radius."""
    import casadi as ca

    xi, vec = error_map(plant, sample_time_s, delay_s, arm_angle=True)
    jac_fn = ca.Function("error_map_jacobian_arm", [xi], [vec])
    points = np.array(list(itertools.product(*grid_axes(box, counts))))
    jac = np.array(jac_fn.map(len(points))(points.T)).reshape(7, 4, -1).transpose(2, 1, 0)
    worst, where = -1.0, points[0]
    for point, j in zip(points, jac):
        k = np.asarray(gain_of(abs(point[0])), dtype=float)
        m = np.zeros((5, 5))
        m[:4, 0] = (1.0, 0.0, 0.0, 0.0)
        m[:4, 1:4] = j[:, :3]
        m[:4, :4] += j[:, 4:5] * k[None, :]
        m[:4, 4] = j[:, 3]
        m[4, :4] = k
        radius = float(np.abs(np.linalg.eigvals(m)).max())
        if radius > worst:
            worst, where = radius, point
    return worst, where


@dataclass(frozen=True)
class Enclosures:
    """The Jacobians J (points, 3, 7) at the grid's points and the remainder R (3, 7): every
    J(ξ) in the box is a convex combination of the points' J plus a Δ with |Δ| ≤ R ((R) of the
    module docstring)."""

    box: CertifiedBox
    counts: tuple[int, ...]
    points: np.ndarray           # (points, 7)
    jacobian: np.ndarray
    remainder: np.ndarray

    def closed_loop(self, gain: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(M_p, R_cl) for x = (e, α), u_co = K x: M = [[J_r + J_b K_e, J_a + J_b k_α], K], R_cl =
        R_[r,a] + R_b |K| on the first three rows (the last row, α⁺ = K x, is exact)."""
        gain = np.asarray(gain, dtype=float)
        n = len(self.points)
        m = np.zeros((n, 4, 4))
        m[:, :3, :4] = self.jacobian[:, :, :4] + self.jacobian[:, :, 4:5] * gain[None, None, :]
        m[:, 3, :] = gain
        r = np.zeros((4, 4))
        r[:3, :4] = self.remainder[:, :4] + self.remainder[:, 4:5] * np.abs(gain)[None, :]
        return m, r


def grid_axes(box: CertifiedBox, counts: tuple[int, ...]) -> list[np.ndarray]:
    """``counts[k]`` ≥ 2 equally spaced points across ξ_k's interval, the ends included."""
    half = box.half_widths()
    centre = np.array([0, 0, 0, 0, 0, 1.0, 1.0])
    return [np.linspace(c - h, c + h, n) for c, h, n in zip(centre, half, counts)]


def error_map_functions(plant: PlantParams, sample_time_s: float, delay_s: float):
    """(J, ∂²J/∂ξ_k²): CasADi functions of ξ, the Jacobian as a vector of 21 and the seven
    diagonal second derivatives side by side (21 × 7), for a caller that encloses several
    boxes of the same plant to build once."""
    import casadi as ca

    xi, vec = error_map(plant, sample_time_s, delay_s)
    second = ca.jacobian(vec, xi)                                       # (21, 7)
    return (ca.Function("error_map_jacobian", [xi], [vec]),
            ca.Function("error_map_curvature", [xi], [ca.horzcat(
                *[ca.jacobian(second[:, k], xi[k]) for k in range(7)])]))


def enclosures(plant: PlantParams, box: CertifiedBox, counts: tuple[int, ...],
               sample_time_s: float, delay_s: float, functions=None) -> Enclosures:
    """The grid points' Jacobians and the remainder, (R) of the module docstring.
    ``functions``: ``error_map_functions`` of the same plant, sample time and delay (built here
    if None)."""
    return enclosures_of(plant, [box], counts, sample_time_s, delay_s, functions)[0]


def enclosures_of(plant: PlantParams, boxes: list[CertifiedBox], counts: tuple[int, ...],
                  sample_time_s: float, delay_s: float, functions=None,
                  batch: int = 4096) -> list[Enclosures]:
    """``enclosures`` of each box, the same grid counts on each. The interval pass costs about
    the same for one cell as for thousands (it runs over the map's instructions once, every
    cell at a time), so the cells of every box go through it together."""
    if len(counts) != 7 or min(counts) < 2:
        raise ValueError(f"counts: at least two points along each of {XI_NAMES}, got {counts}")
    jac_fn, curvature_fn = functions or error_map_functions(plant, sample_time_s, delay_s)
    points, centres, widths, owner = [], [], [], []
    for index, box in enumerate(boxes):
        axes = grid_axes(box, counts)
        points.append(np.array(list(itertools.product(*axes))))
        centres.append(np.array(list(itertools.product(*[0.5 * (a[1:] + a[:-1]) for a in axes]))))
        widths.append(np.array(list(itertools.product(*[0.5 * (a[1:] - a[:-1]) for a in axes]))))
        owner.append(np.full(len(centres[-1]), index))
    all_points = np.vstack(points)
    jac = np.array(jac_fn.map(len(all_points))(all_points.T)).reshape(7, 3, -1).transpose(2, 1, 0)
    centres, widths, owner = np.vstack(centres), np.vstack(widths), np.concatenate(owner)
    per_cell = np.zeros((len(centres), 3, 7))
    for start in range(0, len(centres), batch):
        c, h = centres[start:start + batch].T, widths[start:start + batch].T
        lo, hi = enclose(curvature_fn, [c - h], [c + h])
        bound = np.maximum(np.abs(lo[0]), np.abs(hi[0])).reshape(7, 21, -1)   # [k, entry, cell]
        cell = (bound * (0.5 * h**2)[:, None, :]).sum(axis=0)                    # (21, cells)
        per_cell[start:start + batch] = cell.T.reshape(-1, 7, 3).transpose(0, 2, 1)
    out, first = [], 0
    for index, box in enumerate(boxes):
        n = len(points[index])
        remainder = per_cell[owner == index].max(axis=0)
        out.append(Enclosures(box, tuple(counts), points[index], jac[first:first + n],
                              remainder + FLOAT_SLACK))
        first += n
    return out


def delay_lqr_gain(plant: PlantParams, sample_time_s: float, delay_s: float,
                   state_weights, input_weight: float) -> np.ndarray:
    """K of the discrete LQR for x = (e, α) on (X) linearised upright at σ = 1: u_co = K x."""
    import casadi as ca

    xi, vec = error_map(plant, sample_time_s, delay_s)
    j = np.array(ca.Function("error_map_jacobian", [xi], [vec])(
        np.array([0, 0, 0, 0, 0, 1.0, 1.0]))).reshape(7, 3).T
    a = np.zeros((4, 4))
    a[:3, :3], a[:3, 3] = j[:, :3], j[:, 3]
    b = np.r_[j[:, 4], 1.0][:, None]
    q = np.diag(np.r_[np.asarray(state_weights, dtype=float), 0.0])
    _, k = dlqr(a, b, q, np.array([[input_weight]]))
    return -k.ravel()


def contraction_metric(enc: Enclosures, gain: np.ndarray, rho: float) -> np.ndarray | None:
    """P with M_pᵀ P M_p ⪯ ρ² P at every grid point, I ⪯ P ⪯ κ I with κ least (a metric
    with room for the radii), in the metric's coordinates mapped back; None if none found."""
    import cvxpy as cp

    d = coordinates()
    m, _ = enc.closed_loop(gain)
    m = d[None, :, None] * m / d[None, None, :]
    p, kappa = cp.Variable((4, 4), symmetric=True), cp.Variable()
    constraints = [p >> np.eye(4), p << kappa * np.eye(4)]
    constraints += [rho**2 * p - mc.T @ p @ mc >> 0 for mc in m]
    problem = cp.Problem(cp.Minimize(kappa), constraints)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)    # "may be inaccurate": checked below
            problem.solve(solver=cp.CLARABEL)
    except cp.error.SolverError:
        return None
    # an inaccurate solution is kept: proven_rate checks whatever P is found, in float64
    if problem.status not in ("optimal", "optimal_inaccurate") or p.value is None:
        return None
    ps = 0.5 * (p.value + p.value.T)
    return d[:, None] * ps * d[None, :]


def _factor(p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """L = P^½ and L⁻¹ (P = LᵀL), refusing a P that is not positive definite."""
    values, vectors = np.linalg.eigh(0.5 * (p + p.T))
    if values.min() <= 0.0:
        raise ValueError(f"P is not positive definite (smallest eigenvalue {values.min():.3e})")
    return (vectors * np.sqrt(values)) @ vectors.T, (vectors / np.sqrt(values)) @ vectors.T


def proven_rate(enc: Enclosures, p: np.ndarray, gain: np.ndarray) -> float:
    """An upper bound of ‖L(M + Δ)L⁻¹‖₂ over every closed loop the box holds: the largest at the
    grid's points plus ‖|L| R_cl |L⁻¹|‖₂ (the module docstring's proof)."""
    d = coordinates()
    root, inverse = _factor(p / np.outer(d, d))           # P = LᵀL with L = (D⁻¹PD⁻¹)^½ D
    root, inverse = root * d[None, :], inverse / d[:, None]
    m, r = enc.closed_loop(gain)
    at_points = np.linalg.norm(root[None] @ m @ inverse[None], 2, axis=(1, 2)).max()
    return float(at_points + np.linalg.norm(np.abs(root) @ r @ np.abs(inverse), 2))


@dataclass(frozen=True)
class InvariantSet:
    """E = {x : xᵀPx ≤ level} with x = (e_θ1, e_θ̇0, e_θ̇1, α), robustly invariant for the
    disturbances of the module docstring when z stays in ``nominal_box_half`` and the nominal
    commands in |v| ≤ ``nominal_input_nm`` (either may be ≤ 0: then there is no tube)."""

    p: np.ndarray
    gain: np.ndarray
    rate: float
    level: float
    disturbance: float             # δ, the largest ‖L d‖ per sample
    half_widths: np.ndarray        # of E along x
    ancillary_limit_nm: float      # max over E of |K x|, plus |K_e| η
    nominal_box_half: np.ndarray
    nominal_input_nm: float

    @property
    def non_empty(self) -> bool:
        return bool((self.nominal_box_half > 0).all() and self.nominal_input_nm > 0)


def nominal_mass_bound(nominal: Enclosures) -> np.ndarray:
    """|w_σ| ≤ this, entrywise on (θ1, θ̇0, θ̇1), for z, v_prev, v in ``nominal``'s box and σ
    in its mass box: |G_σ − G_1| ≤ Σ_j max|∂G/∂σ_j| |σ_j − 1| by the mean value in σ, the
    maximum over the box its points' largest plus the remainder (R)."""
    dg_ds = np.abs(nominal.jacobian[:, :, 5:7]).max(axis=0) + nominal.remainder[:, 5:7]
    return dg_ds.sum(axis=1) * nominal.box.mass_spread


def invariant_set(enc: Enclosures, p: np.ndarray, gain: np.ndarray,
                  estimate_error_half: np.ndarray,
                  nominal: Enclosures | None = None,
                  rate: float | None = None) -> InvariantSet | None:
    """E from the proven rate and the disturbances (the module docstring); None if ρ ≥ 1.
    ``estimate_error_half``: η's box on (θ1, θ̇0, θ̇1). ``nominal``: enclosures over the box
    the nominal is kept in (its states and both commands; ``enc`` itself if None), which bound
    the nominal's mass mismatch w_σ: it vanishes at z = 0, v = 0, so a smaller nominal box has a
    smaller w_σ. The nominal box returned is the smaller of that box and Z ⊖ E. ``rate``:
    ``proven_rate(enc, p, gain)`` if the caller has it (it is computed here if None)."""
    nominal = enc if nominal is None else nominal
    if nominal.box.mass_spread != enc.box.mass_spread:
        raise ValueError("the nominal's enclosures must be over the same mass box as the proof's")
    rate = proven_rate(enc, p, gain) if rate is None else rate
    if rate >= 1.0:
        return None
    d = coordinates()
    root, _ = _factor(p / np.outer(d, d))
    root = root * d[None, :]
    gain = np.asarray(gain, dtype=float)
    eta = np.asarray(estimate_error_half, dtype=float)
    k_eta = float(np.abs(gain[:3]) @ eta)
    # the estimate's error enters as (J_b; 1) s with |s| ≤ k_eta
    b_aug = np.hstack([enc.jacobian[:, :, 4], np.ones((len(enc.points), 1))])
    b_rest = np.r_[enc.remainder[:, 4], 0.0]
    through_input = k_eta * (np.linalg.norm(b_aug @ root.T, axis=1).max()
                             + np.linalg.norm(np.abs(root) @ b_rest))
    w_mass = np.r_[nominal_mass_bound(nominal), 0.0]
    corners = np.array(list(itertools.product((-1.0, 1.0), repeat=4)))
    through_mass = np.linalg.norm((corners * w_mass) @ root.T, axis=1).max()
    delta = float(through_input + through_mass)
    radius = delta / (1.0 - rate)
    p_inv = np.linalg.inv(p)
    half = radius * np.sqrt(np.diag(p_inv))
    ancillary = radius * float(np.sqrt(gain @ p_inv @ gain)) + k_eta
    nominal_box = np.minimum(nominal.box.state_half(), enc.box.state_half() - half[:3])
    nominal_input = min(nominal.box.input_nm, enc.box.input_nm - max(ancillary, half[3]))
    return InvariantSet(p, gain, rate, radius**2, delta, half, ancillary, nominal_box,
                        nominal_input)


def terminal_level(enc: Enclosures, p: np.ndarray, gain: np.ndarray) -> float:
    """The largest c with X_f = {x : xᵀPx ≤ c} inside the box: |z_i| and |α|, |Kx| within it.

    X_f is invariant for the nonlinear nominal under the terminal law v = K x, x = (z, v_prev):
    the error system (X) at the nominal point z = 0, v_prev = v = 0 (in the box, G_1(0, 0, 0) =
    0) is the nominal itself, so ‖x⁺‖_P ≤ ρ‖x‖_P with the proven ρ < 1 on every x whose states
    and commands stay in the box, which every x of X_f does."""
    p_inv = np.linalg.inv(p)
    limits = np.r_[enc.box.state_half(), enc.box.input_nm, enc.box.input_nm] ** 2
    spans = np.r_[np.diag(p_inv), float(gain @ p_inv @ gain)]
    return float((limits / spans).min())
