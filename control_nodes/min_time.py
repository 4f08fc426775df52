"""Minimum-time swing-up: the physical bound, and the plan the NMPC swing-up tracks.

    min T  s.t.  z(0) = z_start,  ż = f(z, τ0),  |τ0| ≤ τ_max,  |θ̇0| ≤ θ̇0_max,  z(T) ∈ target

Direct multiple shooting (RK4 on the plant file's CasADi model, ``intervals`` intervals of T/n),
free final time, solved by IPOPT from several initial guesses (both swing directions, a few
durations); the best is kept and the guesses that reach it within ``AGREEMENT`` are counted.
Two targets: upright at rest (θ1 = θ̇0 = θ̇1 = 0, θ0 free) and a catch set (|θ1| ≤ a,
|θ̇1| ≤ r: a state the supervisor hands over in).

``plan_swing_up`` gives the trajectory on the controller's own grid: K samples of Ts with the
controller's discrete model z_{k+1} = F(z_k, u_k), from rest to upright at rest with
|u| ≤ plan limit, for the smallest K that is feasible, so the tracking NMPC's reference is a
solution of its own prediction model. Plans are cached (the plant file and the settings are
the key).
"""
from __future__ import annotations

import hashlib
import json
import math
from dataclasses import asdict, dataclass

import numpy as np

from control_nodes.interrupt import deferred_interrupt, raise_if_interrupt
from interfaces.paths import cache_dir
from interfaces.plant_model import casadi_rhs, casadi_rk4
from interfaces.plant_params import PlantParams

HANGING = (0.0, math.pi, 0.0, 0.0)
AGREEMENT = 0.01                 # guesses "agree" within 1 % of the best time
GUESS_DURATIONS_S = (0.5, 1.0, 2.0)
CACHE = cache_dir("swing_up")


@dataclass(frozen=True)
class CatchSet:
    """|θ1| ≤ angle_rad and |θ̇1| ≤ rate_rad_s (θ1 on any branch near upright)."""

    angle_rad: float
    rate_rad_s: float


@dataclass
class MinTimeResult:
    time_s: float                # the best time over the guesses
    t: np.ndarray
    z: np.ndarray                # (intervals + 1, 4)
    u: np.ndarray                # (intervals,)
    swing_reversals: int         # sign changes of θ̇1 on the way
    times_s: list[float | None]  # each guess's time (None: IPOPT did not converge)
    agreeing: int                # guesses within AGREEMENT of the best

    @property
    def guesses(self) -> int:
        return len(self.times_s)


def _reversals(rates: np.ndarray) -> int:
    moving = rates[np.abs(rates) > 1e-3]
    return int(np.count_nonzero(np.diff(np.sign(moving)) != 0))


def _solve_quietly(opti, max_iter: int):
    """IPOPT on ``opti`` without its output; the solution, or None if it did not converge."""
    opti.solver("ipopt", {"print_time": False},
                {"print_level": 0, "max_iter": max_iter, "sb": "yes"})
    try:
        return opti.solve()
    except RuntimeError as exc:
        raise_if_interrupt(exc)
        return None


@deferred_interrupt()
def _solve_one(plant: PlantParams, start, target: CatchSet | None, torque_limit_nm: float,
               arm_rate_limit_rad_s: float, intervals: int, duration_s: float, direction: int):
    """One IPOPT solve from a guess: θ1 interpolated from the start to upright the way
    ``direction`` (±1) says, over duration_s. (T, z, u), or None if it did not converge."""
    import casadi as ca

    opti = ca.Opti()
    total = opti.variable()
    z = opti.variable(4, intervals + 1)
    u = opti.variable(1, intervals)
    f = casadi_rhs(plant)
    h = total / intervals
    for k in range(intervals):
        zk, uk = z[:, k], u[:, k]
        k1 = f(zk, uk)
        k2 = f(zk + h / 2 * k1, uk)
        k3 = f(zk + h / 2 * k2, uk)
        k4 = f(zk + h * k3, uk)
        opti.subject_to(z[:, k + 1] == zk + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4))
    opti.subject_to(opti.bounded(-torque_limit_nm, u, torque_limit_nm))
    opti.subject_to(opti.bounded(-arm_rate_limit_rad_s, z[2, :], arm_rate_limit_rad_s))
    opti.subject_to(z[:, 0] == ca.DM(list(start)))
    # upright on the branch the guess heads for: θ1 falls (direction 1) or rises (−1) by ≈ π
    up = 2 * math.pi * round((start[1] - direction * math.pi) / (2 * math.pi))
    if target is None:
        opti.subject_to(z[1, -1] == up)
        opti.subject_to(z[2, -1] == 0.0)
        opti.subject_to(z[3, -1] == 0.0)
    else:
        opti.subject_to(opti.bounded(up - target.angle_rad, z[1, -1], up + target.angle_rad))
        opti.subject_to(opti.bounded(-target.rate_rad_s, z[3, -1], target.rate_rad_s))
    opti.subject_to(opti.bounded(0.05, total, 5.0))
    opti.minimize(total)
    opti.set_initial(total, duration_s)
    opti.set_initial(z[1, :], np.linspace(start[1], up, intervals + 1))
    sol = _solve_quietly(opti, max_iter=1000)
    if sol is None:
        return None
    return float(sol.value(total)), np.array(sol.value(z)).T, np.array(sol.value(u)).ravel()


def swing_up_limits(plant: PlantParams, torque_limit_nm: float | None = None,
                    arm_rate_limit_rad_s: float | None = None) -> tuple[float, float]:
    """(|τ0|, |θ̇0|) bounds of a swing-up on this rig: as given, else the swing-up laws'
    torque limit u_s (the rig file's swing_up.torque_fraction of u_max: 3 N·m on the paper's
    rig) and the rig's arm rate limit."""
    if torque_limit_nm is None:
        torque_limit_nm = plant.swing_up_torque_nm
    return (torque_limit_nm, plant.arm_rate_limit_rad_s if arm_rate_limit_rad_s is None
            else arm_rate_limit_rad_s)


def solve_min_time(plant: PlantParams, *, target: CatchSet | None = None,
                   start=HANGING, torque_limit_nm: float | None = None,
                   arm_rate_limit_rad_s: float | None = None, intervals: int = 100,
                   durations_s=GUESS_DURATIONS_S) -> MinTimeResult:
    """The minimum time from ``start`` to upright at rest (target None) or into ``target``,
    best of the guesses (both directions × durations_s), within ``swing_up_limits``.
    RuntimeError if none converged."""
    torque_limit_nm, arm_rate_limit_rad_s = swing_up_limits(plant, torque_limit_nm,
                                                            arm_rate_limit_rad_s)
    best = None
    times: list[float | None] = []
    for direction in (1, -1):
        for duration in durations_s:
            got = _solve_one(plant, start, target, torque_limit_nm, arm_rate_limit_rad_s,
                             intervals, duration, direction)
            times.append(None if got is None else got[0])
            if got is not None and (best is None or got[0] < best[0]):
                best = got
    if best is None:
        raise RuntimeError("the minimum-time problem did not converge from any initial guess")
    total, z, u = best
    agreeing = sum(1 for t in times if t is not None and t <= total * (1.0 + AGREEMENT))
    return MinTimeResult(total, np.linspace(0.0, total, intervals + 1), z, u,
                         _reversals(z[:, 3]), times, agreeing)


@dataclass(frozen=True)
class SwingUpPlan:
    """The tracked trajectory: z (K+1, 4) at the controller's samples, u (K,) held over each."""

    sample_time_s: float
    z: np.ndarray
    u: np.ndarray

    @property
    def samples(self) -> int:
        return len(self.u)

    @property
    def duration_s(self) -> float:
        return self.samples * self.sample_time_s


def _plan_fixed(plant: PlantParams, ts: float, substeps: int, samples: int,
                torque_limit_nm: float, arm_rate_limit_rad_s: float):
    import casadi as ca

    step = casadi_rk4(plant, ts, substeps)
    opti = ca.Opti()
    z = opti.variable(4, samples + 1)
    u = opti.variable(1, samples)
    for k in range(samples):
        opti.subject_to(z[:, k + 1] == step(z[:, k], u[:, k]))
    opti.subject_to(opti.bounded(-torque_limit_nm, u, torque_limit_nm))
    opti.subject_to(opti.bounded(-arm_rate_limit_rad_s, z[2, :], arm_rate_limit_rad_s))
    opti.subject_to(z[:, 0] == ca.DM(list(HANGING)))
    opti.subject_to(z[1:, -1] == 0.0)
    # among the feasible plans of this length: the least effort and arm speed
    opti.minimize(1e-3 * ca.sumsqr(u) + 1e-4 * ca.sumsqr(z[2, :]))
    opti.set_initial(z[1, :], np.linspace(math.pi, 0.0, samples + 1))
    sol = _solve_quietly(opti, max_iter=2000)
    if sol is None:
        return None
    return np.array(sol.value(z)).T, np.array(sol.value(u)).ravel()


def plan_swing_up(plant: PlantParams, sample_time_s: float, substeps: int,
                  torque_limit_nm: float, arm_rate_limit_rad_s: float,
                  use_cache: bool = True) -> SwingUpPlan:
    """The shortest plan on the controller's grid (see the module docstring), cached."""
    key_data = json.dumps({"plant": repr(asdict(plant)), "ts": sample_time_s,
                           "substeps": substeps, "tau": torque_limit_nm,
                           "rate": arm_rate_limit_rad_s, "v": 1}, sort_keys=True)
    path = CACHE / f"plan_{hashlib.sha256(key_data.encode()).hexdigest()[:16]}.npz"
    if use_cache and path.is_file():
        data = np.load(path)
        return SwingUpPlan(sample_time_s, data["z"], data["u"])
    try:
        bound = solve_min_time(plant, torque_limit_nm=torque_limit_nm,
                               arm_rate_limit_rad_s=arm_rate_limit_rad_s, durations_s=(1.0,))
    except RuntimeError as exc:
        raise RuntimeError(f"no swing-up plan on the rig '{plant.name}' within |tau0| <= "
                           f"{torque_limit_nm:.4g} N*m, |dtheta0| <= {arm_rate_limit_rad_s:g} "
                           f"rad/s: {exc}") from None
    first = max(2, math.ceil(bound.time_s / sample_time_s - 1e-9))
    for samples in range(first, first + 20):
        got = _plan_fixed(plant, sample_time_s, substeps, samples, torque_limit_nm,
                          arm_rate_limit_rad_s)
        if got is not None:
            z, u = got
            path.parent.mkdir(parents=True, exist_ok=True)
            tmp = path.with_suffix(".tmp.npz")
            np.savez(tmp, z=z, u=u)
            tmp.replace(path)
            return SwingUpPlan(sample_time_s, z, u)
    raise RuntimeError(f"no swing-up plan within {first + 19} samples of {sample_time_s} s")


def swing_up_bounds(plant: PlantParams, catch: CatchSet, *, start=HANGING,
                    torque_limit_nm: float | None = None,
                    arm_rate_limit_rad_s: float | None = None,
                    use_cache: bool = True) -> dict:
    """{"upright": {...}, "catch": {...}}, each {time_s, guesses, agreeing, times_s}, within
    ``swing_up_limits`` (the swing-up's torque and the rig's arm rate, unless given); time_s is
    None (and "error" says why) where no guess converged."""
    torque_limit_nm, arm_rate_limit_rad_s = swing_up_limits(plant, torque_limit_nm,
                                                            arm_rate_limit_rad_s)
    key = json.dumps({"plant": repr(asdict(plant)), "catch": asdict(catch),
                      "start": [float(v) for v in start], "tau": torque_limit_nm,
                      "rate": arm_rate_limit_rad_s, "v": 2}, sort_keys=True)
    path = CACHE / f"bounds_{hashlib.sha256(key.encode()).hexdigest()[:16]}.json"
    if use_cache and path.is_file():
        return json.loads(path.read_text())
    out = {}
    for name, target in (("upright", None), ("catch", catch)):
        try:
            r = solve_min_time(plant, target=target, start=start,
                               torque_limit_nm=torque_limit_nm,
                               arm_rate_limit_rad_s=arm_rate_limit_rad_s)
        except RuntimeError as exc:       # no guess converged: no bound to state
            out[name] = {"time_s": None, "guesses": 2 * len(GUESS_DURATIONS_S), "agreeing": 0,
                         "times_s": [], "swing_reversals": None, "t": [], "theta1": [],
                         "error": str(exc)}
            continue
        out[name] = {"time_s": r.time_s, "guesses": r.guesses, "agreeing": r.agreeing,
                     "times_s": r.times_s, "swing_reversals": r.swing_reversals,
                     "t": r.t.tolist(), "theta1": r.z[:, 1].tolist()}
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(out))
    return out
