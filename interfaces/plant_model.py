r"""The Furuta pendulum's equations of motion, written once for scalar math and for CasADi.

Derivation (Euler–Lagrange, after Cazzolato & Prime 2011, with the paper's Table 1 symbols).
The arm turns about the vertical axis by θ0; the pendulum turns about the arm's axis by θ1,
θ1 = 0 upright. In the arm's rotating frame (radial r̂, tangential t̂, vertical ẑ) the pendulum's
centre of mass sits at  p = l0 r̂ + r1 sinθ1 t̂ + r1 cosθ1 ẑ, so

    |ṗ|² = l0² θ̇0² + 2 l0 r1 cosθ1 θ̇0 θ̇1 + r1² θ̇1² + r1² sin²θ1 θ̇0².

The bar's own rotation adds ½ J1 (θ̇1² + sin²θ1 θ̇0²) (inertia J1 about axes across the bar, none
along it). With J̄0 = J0 + m0 r0² + m1 l0² and J̄1 = J1 + m1 r1²:

    T = ½ (J̄0 + J̄1 sin²θ1) θ̇0² + m1 l0 r1 cosθ1 θ̇0 θ̇1 + ½ J̄1 θ̇1²,
    V = m1 g r1 cosθ1.

d/dt ∂T/∂q̇ − ∂T/∂q + ∂V/∂q = τ − D q̇ + Q_ext, with D = diag(d0, d1), gives M(q) q̈ = b:

    M = [[J̄0 + J̄1 s1²,  m1 l0 r1 c1],
         [m1 l0 r1 c1,   J̄1        ]]
    b0 = τ0 − d0 θ̇0 − 2 J̄1 s1 c1 θ̇0 θ̇1 + m1 l0 r1 s1 θ̇1² + Q0
    b1 =    − d1 θ̇1 +   J̄1 s1 c1 θ̇0²   + m1 g r1 s1         + Q1

(s1 = sin θ1, c1 = cos θ1). Q_ext are the generalised forces of an external force F applied at a
point p_F of the bar: Q_i = F · ∂p_F/∂q_i. This corrects the paper's (4): its G(q) lacks g and
its friction terms are missing. State z = [θ0, θ1, θ̇0, θ̇1], input u = τ0 (N·m), the command.
For a DC-motor rig d0 includes the back-EMF k_t k_m / R_m (``PlantParams.arm_damping_nms``):
the shaft torque is the command minus it times θ̇0.
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from interfaces.plant_params import PlantParams


def _accelerations(z: Sequence[Any], tau: Any, p: PlantParams, sin: Any, cos: Any,
                   q_ext: Sequence[Any] = (0.0, 0.0)) -> tuple[Any, Any]:
    """q̈ = M(q)⁻¹ b(q, q̇, τ) for any scalar algebra (math floats or CasADi symbols)."""
    _, th1, dth0, dth1 = z[0], z[1], z[2], z[3]
    s1, c1 = sin(th1), cos(th1)
    j0, j1, mlr = p.arm_inertia_bar, p.pendulum_inertia_bar, p.coupling
    d0, d1 = p.arm_damping_nms, p.pendulum.viscous_friction_nms
    mgr = p.pendulum.mass_kg * p.gravity_m_s2 * p.pendulum.com_m
    m00 = j0 + j1 * s1 * s1
    m01 = mlr * c1
    b0 = tau - d0 * dth0 - 2.0 * j1 * s1 * c1 * dth0 * dth1 + mlr * s1 * dth1 * dth1 + q_ext[0]
    b1 = -d1 * dth1 + j1 * s1 * c1 * dth0 * dth0 + mgr * s1 + q_ext[1]
    det = m00 * j1 - m01 * m01
    return (j1 * b0 - m01 * b1) / det, (m00 * b1 - m01 * b0) / det


def rhs(z: Sequence[float], tau: float, p: PlantParams,
        q_ext: Sequence[float] = (0.0, 0.0)) -> np.ndarray:
    """ż = f(z, τ0) as a numpy array (scalar math: a few µs a call)."""
    ddth0, ddth1 = _accelerations(z, tau, p, math.sin, math.cos, q_ext)
    return np.array([z[2], z[3], ddth0, ddth1])


def rk4_step(z: np.ndarray, tau: float, dt: float, p: PlantParams,
             q_ext: Sequence[float] = (0.0, 0.0)) -> np.ndarray:
    """One classical Runge–Kutta step of ż = f(z, τ0) with τ0 held over dt."""
    k1 = rhs(z, tau, p, q_ext)
    k2 = rhs(z + 0.5 * dt * k1, tau, p, q_ext)
    k3 = rhs(z + 0.5 * dt * k2, tau, p, q_ext)
    k4 = rhs(z + dt * k3, tau, p, q_ext)
    return z + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def simulate(z0: Sequence[float], duration_s: float, dt: float, p: PlantParams,
             tau: float = 0.0) -> np.ndarray:
    """Open-loop RK4 trajectory, one row per step including z0."""
    steps = int(round(duration_s / dt))
    out = np.empty((steps + 1, 4))
    out[0] = z0
    for k in range(steps):
        out[k + 1] = rk4_step(out[k], tau, dt, p)
    return out


def energy(z: Sequence[float], p: PlantParams) -> float:
    """E = T + V in J, with V = m1 g r1 cosθ1 (zero at the joint's height)."""
    _, th1, dth0, dth1 = z
    s1, c1 = math.sin(th1), math.cos(th1)
    j0, j1, mlr = p.arm_inertia_bar, p.pendulum_inertia_bar, p.coupling
    kinetic = 0.5 * (j0 + j1 * s1 * s1) * dth0**2 + mlr * c1 * dth0 * dth1 + 0.5 * j1 * dth1**2
    return kinetic + p.pendulum.mass_kg * p.gravity_m_s2 * p.pendulum.com_m * c1


def _bar_point(th0, th1, p: PlantParams, distance_m: float, sin, cos) -> tuple:
    radial, tangential = p.arm.length_m, distance_m * sin(th1)
    return (radial * cos(th0) - tangential * sin(th0), radial * sin(th0) + tangential * cos(th0),
            p.pivot_height_m + distance_m * cos(th1))


def bar_point_world(z: Sequence[float], p: PlantParams, distance_m: float) -> np.ndarray:
    """World position (m) of the point at distance_m along the bar from its joint.

    p = h ẑ + l0 r̂ + d (sinθ1 t̂ + cosθ1 ẑ), r̂ = (cosθ0, sinθ0, 0), t̂ = (−sinθ0, cosθ0, 0).
    """
    return np.array(_bar_point(z[0], z[1], p, distance_m, math.sin, math.cos))


def generalized_force(z: Sequence[float], force_world: Sequence[float], p: PlantParams,
                      distance_m: float) -> tuple[float, float]:
    """Q = J(q)ᵀ F for a force F (N, world) at distance_m along the bar: (Q0, Q1) in N·m.

    ∂p/∂θ0 = l0 t̂ − d sinθ1 r̂,  ∂p/∂θ1 = d cosθ1 t̂ − d sinθ1 ẑ.
    """
    th0, th1 = z[0], z[1]
    r_hat = np.array([math.cos(th0), math.sin(th0), 0.0])
    t_hat = np.array([-math.sin(th0), math.cos(th0), 0.0])
    z_hat = np.array([0.0, 0.0, 1.0])
    f = np.asarray(force_world, dtype=float)
    dp_dth0 = p.arm.length_m * t_hat - distance_m * math.sin(th1) * r_hat
    dp_dth1 = distance_m * (math.cos(th1) * t_hat - math.sin(th1) * z_hat)
    return float(f @ dp_dth0), float(f @ dp_dth1)


# ---- CasADi -------------------------------------------------------------------------------

def casadi_rhs(p: PlantParams, parameters=None):
    """CasADi Function f(z[4], u[1]) -> ż[4], the same equations symbolically.

    ``parameters``: a CasADi SX vector that ``p``'s values are expressions of (a rig whose
    parameters are unknowns, as ``furuta identify`` fits them): then f(z, u, parameters)."""
    import casadi as ca

    z = ca.SX.sym("z", 4)
    u = ca.SX.sym("u", 1)
    ddth0, ddth1 = _accelerations([z[i] for i in range(4)], u[0], p, ca.sin, ca.cos)
    inputs, names = ([z, u], ["z", "u"]) if parameters is None else \
        ([z, u, parameters], ["z", "u", "parameters"])
    return ca.Function("furuta_rhs", inputs, [ca.vertcat(z[2], z[3], ddth0, ddth1)],
                       names, ["zdot"])


def casadi_forced_rhs(p: PlantParams):
    """CasADi Function f(z[4], u[1], q_ext[2]) -> ż[4]: ``rhs`` with an external generalised
    force q_ext (N·m on θ0 and θ1), as ``generalized_force`` gives it for a push."""
    import casadi as ca

    z, u, q_ext = ca.SX.sym("z", 4), ca.SX.sym("u", 1), ca.SX.sym("q_ext", 2)
    ddth0, ddth1 = _accelerations([z[i] for i in range(4)], u[0], p, ca.sin, ca.cos,
                                  (q_ext[0], q_ext[1]))
    return ca.Function("furuta_forced_rhs", [z, u, q_ext],
                       [ca.vertcat(z[2], z[3], ddth0, ddth1)], ["z", "u", "q_ext"], ["zdot"])


def casadi_bar_point(z, p: PlantParams, distance_m: float):
    """bar_point_world for a CasADi expression z."""
    import casadi as ca

    return ca.vertcat(*_bar_point(z[0], z[1], p, distance_m, ca.sin, ca.cos))


def casadi_rk4(p: PlantParams, dt: float, substeps: int = 1):
    """CasADi Function F(z, u) -> z⁺: `substeps` RK4 steps over dt with u held."""
    import casadi as ca

    f = casadi_rhs(p)
    z = ca.SX.sym("z", 4)
    u = ca.SX.sym("u", 1)
    h = dt / substeps
    x = z
    for _ in range(substeps):
        k1 = f(x, u)
        k2 = f(x + 0.5 * h * k1, u)
        k3 = f(x + 0.5 * h * k2, u)
        k4 = f(x + h * k3, u)
        x = x + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    return ca.Function("furuta_rk4", [z, u], [x], ["z", "u"], ["z_next"])


def linearize(p: PlantParams, z0: Sequence[float] = (0.0, 0.0, 0.0, 0.0),
              u0: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Continuous-time (A, B) = (∂f/∂z, ∂f/∂u) at (z0, u0); the default is upright at rest."""
    import casadi as ca

    f = casadi_rhs(p)
    z = ca.SX.sym("z", 4)
    u = ca.SX.sym("u", 1)
    jac = ca.Function("furuta_jacobians", [z, u],
                      [ca.jacobian(f(z, u), z), ca.jacobian(f(z, u), u)])
    a, b = jac(np.asarray(z0, dtype=float), u0)
    return np.array(a), np.array(b)
