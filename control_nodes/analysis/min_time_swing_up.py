"""The physical lower bound on swing-up time: a minimum-time optimal-control problem.

    min T  s.t.  z(0) = [0, π, 0, 0],  ż = f(z, τ0),  |τ0| ≤ τ_max,
                 θ1(T) = 0, θ̇1(T) = 0, θ̇0(T) = 0   (upright, at rest; θ0 free)

Direct multiple shooting with RK4 on the CasADi model, solved by IPOPT. A bang-bang-like
initial guess is not needed: a linear interpolation of the states from hanging to upright and
T = 1 s converge.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from interfaces.plant_model import casadi_rhs
from interfaces.plant_params import PlantParams


@dataclass
class MinTimeSwingUp:
    time_s: float
    t: np.ndarray
    z: np.ndarray
    u: np.ndarray
    swing_reversals: int


def solve_min_time_swing_up(plant: PlantParams, torque_limit_nm: float = 3.0,
                            intervals: int = 100) -> MinTimeSwingUp:
    import casadi as ca

    opti = ca.Opti()
    total = opti.variable()
    z = opti.variable(4, intervals + 1)
    u = opti.variable(1, intervals)
    h = total / intervals
    zs, us, hs = ca.MX.sym("z", 4), ca.MX.sym("u", 1), ca.MX.sym("h")
    f = casadi_rhs(plant)
    k1 = f(zs, us)
    k2 = f(zs + hs / 2 * k1, us)
    k3 = f(zs + hs / 2 * k2, us)
    k4 = f(zs + hs * k3, us)
    step = ca.Function("min_time_step", [zs, us, hs], [zs + hs / 6 * (k1 + 2 * k2 + 2 * k3 + k4)])
    for k in range(intervals):
        opti.subject_to(z[:, k + 1] == step(z[:, k], u[:, k], h))
    opti.subject_to(opti.bounded(-torque_limit_nm, u, torque_limit_nm))
    opti.subject_to(z[:, 0] == ca.DM([0.0, math.pi, 0.0, 0.0]))
    opti.subject_to(z[1, -1] == 0.0)
    opti.subject_to(z[3, -1] == 0.0)
    opti.subject_to(z[2, -1] == 0.0)
    opti.subject_to(opti.bounded(0.05, total, 5.0))
    opti.minimize(total)
    opti.set_initial(total, 1.0)
    opti.set_initial(z[1, :], np.linspace(math.pi, 0.0, intervals + 1))
    opti.solver("ipopt", {"print_time": False}, {"print_level": 0, "max_iter": 500,
                                                  "sb": "yes"})
    sol = opti.solve()
    t_total = float(sol.value(total))
    z_opt = np.array(sol.value(z))
    rates = z_opt[3]
    reversals = int(np.count_nonzero(np.diff(np.sign(rates[np.abs(rates) > 1e-3])) != 0))
    return MinTimeSwingUp(t_total, np.linspace(0.0, t_total, intervals + 1), z_opt.T,
                          np.array(sol.value(u)).ravel(), reversals)
