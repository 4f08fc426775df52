"""Push margins on the model: for each stabiliser, pushes on the tip from 0.1 N upwards in both
directions and at several phases of the arm's motion, with the same measurement noise for all;
the largest push every direction and phase survives.

A run survives when the bar ends upright and at rest (|θ1|, |θ̇1| small at the end) without the
pendulum leaving the release angle or rate (beyond them the supervisor would hand back to the
swing-up; the release rate is the certified region's |θ̇1| bound, the release angle lies inside
its |θ1| bound, so a survived run also kept the pendulum's constraints). Violations count the
samples with |θ̇0| above the arm-rate limit and the torque requests above the actuator limit.
Every run is a function of its arguments and the seed.
"""
from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import asdict, dataclass

import numpy as np

from control_nodes.reference import ArmOscillation, Reference, Upright
from interfaces.plant_params import PlantParams
from interfaces.units import wrap_angle
from ros_ws.studies.closed_loop import TipPush, simulate_closed_loop

PUSH_AT_S = 3.0
RUN_S = 7.0
SETTLED_THETA1_RAD = 0.05
SETTLED_RATE_RAD_S = 0.5


@dataclass(frozen=True)
class PushOutcome:
    force_n: float
    phase: float          # fraction of the reference's period at which the push starts
    max_abs_e_theta1_rad: float
    max_abs_e_dtheta1_rad_s: float
    violations: int
    survived: bool


# a stabiliser: reset(t, z) at the start, then torque(t, z) every period
@dataclass
class Stabiliser:
    name: str
    reset: Callable[[float, np.ndarray], None]
    torque: Callable[[float, np.ndarray], float]
    ts: float


def push_run(stab: Stabiliser, plant: PlantParams, reference: Reference, force_n: float,
             phase: float, period_s: float, noise_half: np.ndarray, release_rad: float,
             arm_rate_limit: float, seed: int, release_rate_rad_s: float = math.inf
             ) -> PushOutcome:
    rng = np.random.default_rng([seed, int(round(1000 * abs(force_n))), int(force_n < 0),
                                 int(round(1000 * phase))])
    start = PUSH_AT_S + phase * period_s
    z0 = reference.at(np.array([0.0]))[0][0]
    stab.reset(0.0, z0)
    asked = []

    def law(t, z):
        u = stab.torque(t, z + rng.uniform(-1.0, 1.0, 4) * noise_half)
        asked.append(u)
        return u

    traj = simulate_closed_loop(law, plant, z0, start + RUN_S, stab.ts,
                                pushes=[TipPush(start, plant.push_duration_s, force_n)])
    after = traj.t >= start
    zr = reference.at(traj.t)[0]
    e = traj.z - zr
    e[:, 1] = wrap_angle(e[:, 1])
    final = np.abs(e[-1])
    survived = bool(np.abs(e[after, 1]).max() <= release_rad
                    and np.abs(traj.z[after, 3]).max() <= release_rate_rad_s
                    and final[1] <= SETTLED_THETA1_RAD and final[3] <= SETTLED_RATE_RAD_S)
    violations = int(np.count_nonzero(np.abs(traj.z[:, 2]) > arm_rate_limit + 1e-6)
                     + np.count_nonzero(np.abs(np.array(asked)) > plant.torque_limit_nm + 1e-9))
    return PushOutcome(force_n, phase, float(np.abs(e[after, 1]).max()),
                       float(np.abs(e[after, 3]).max()), violations, survived)


def margin_curve(stab: Stabiliser, plant: PlantParams, *, max_force_n: float = 3.0,
                 step_n: float = 0.1, phases=(0.0, 0.25, 0.5, 0.75),
                 noise_half: np.ndarray, release_rad: float, arm_rate_limit: float,
                 seed: int = 0, tracking: bool = True,
                 release_rate_rad_s: float = math.inf) -> dict:
    """{"largest_push_survived_n", "largest_push_within_constraints_n", "curve": [...]} for
    one stabiliser. Forces go up until a force fails in some direction or phase (that force is
    the curve's last point). Within constraints: survived with no violation at that force and
    every smaller one."""
    reference = ArmOscillation(plant) if tracking else Upright()
    period = getattr(reference, "period_s", 4.0)
    curve, largest, clean = [], 0.0, 0.0
    for k in range(1, int(round(max_force_n / step_n)) + 1):
        magnitude = round(k * step_n, 6)
        runs = [push_run(stab, plant, reference, sign * magnitude, phase, period, noise_half,
                         release_rad, arm_rate_limit, seed, release_rate_rad_s)
                for sign in (1.0, -1.0) for phase in (phases if tracking else (0.0,))]
        worst = {"force_n": magnitude,
                 "max_abs_e_theta1_rad": max(r.max_abs_e_theta1_rad for r in runs),
                 "max_abs_e_dtheta1_rad_s": max(r.max_abs_e_dtheta1_rad_s for r in runs),
                 "violations": sum(r.violations for r in runs),
                 "survived": all(r.survived for r in runs),
                 "runs": [asdict(r) for r in runs]}
        curve.append(worst)
        if not worst["survived"]:
            break
        largest = magnitude
        if worst["violations"] == 0 and clean == round(magnitude - step_n, 6):
            clean = magnitude
    return {"largest_push_survived_n": largest, "largest_push_within_constraints_n": clean,
            "curve": curve}


def push_step_n(plant: PlantParams) -> float:
    """The margin curves' force step on this rig: m1 g / 10 to one significant digit (0.1 N on
    the paper's rig)."""
    weight = plant.pendulum.mass_kg * plant.gravity_m_s2 / 10.0
    digit = 10.0 ** math.floor(math.log10(weight))
    return round(digit * round(weight / digit), 12)


def push_at_fraction(margins: dict, fraction: float, compared=("tnmpc", "lmpc"),
                     step_n: float = 0.1) -> float:
    """The push the 6.2 comparison uses: ``fraction`` of the smaller of the compared
    stabilisers' largest survived pushes (a rule that favours neither), rounded down to the
    curves' force step (0.1 N on the paper's rig)."""
    smaller = min(margins[name]["largest_push_survived_n"] for name in compared)
    return round(math.floor(fraction * smaller / step_n + 1e-9) * step_n, 12)


MISMATCH_CASES = (
    ("nominal", {}),
    ("pendulum mass x0.8", {"mass": 0.8}), ("pendulum mass x1.2", {"mass": 1.2}),
    ("pendulum inertia x0.8", {"inertia": 0.8}), ("pendulum inertia x1.2", {"inertia": 1.2}),
    ("arm friction x0.5", {"friction": 0.5}), ("arm friction x2", {"friction": 2.0}),
    ("command delay 5 ms", {"delay_s": 0.005}), ("command delay 10 ms", {"delay_s": 0.010}),
    ("command delay 20 ms", {"delay_s": 0.020}),
)


def mismatched_plant(plant: PlantParams, case: dict) -> PlantParams:
    """The plant the stabilisers (designed on ``plant``) meet in one mismatch case."""
    from dataclasses import replace

    p = plant
    pendulum = replace(p.pendulum, mass_kg=p.pendulum.mass_kg * case.get("mass", 1.0),
                       inertia_kg_m2=p.pendulum.inertia_kg_m2 * case.get("inertia", 1.0))
    p = replace(p, pendulum=pendulum)
    return p.with_friction(p.arm.viscous_friction_nms * case.get("friction", 1.0),
                           p.pendulum.viscous_friction_nms)


def mismatch_sweep(stab: Stabiliser, plant: PlantParams, force_n: float,
                   arm_rate_limit: float, release_rad: float,
                   release_rate_rad_s: float = math.inf) -> list[dict]:
    """The 6.2 push (both directions, at rest) under each mismatch case: kept the bar (ended
    upright and at rest without passing the release angle) and the violations."""
    out = []
    for label, case in MISMATCH_CASES:
        kept, violations, worst = _push_at_rest(stab.torque, stab, mismatched_plant(plant, case),
                                                force_n, case.get("delay_s", 0.0),
                                                arm_rate_limit, release_rad, release_rate_rad_s)
        out.append({"case": label, "kept_the_bar": kept, "violations": violations,
                    "max_abs_theta1_rad": worst})
    return out


COMPENSATION_DELAYS_S = (0.002, 0.005, 0.010)


def _push_at_rest(law, stab: Stabiliser, plant: PlantParams, force_n: float, delay_s: float,
                  arm_rate_limit: float, release_rad: float, release_rate_rad_s: float):
    """The 6.2 push at rest in both directions under a command delay: (kept the bar, samples
    or requests over a constraint, max |θ1| after the push)."""
    kept, violations, worst = True, 0, 0.0
    for sign in (1.0, -1.0):
        stab.reset(0.0, np.zeros(4))
        asked: list[float] = []

        def run(t, z, asked=asked):
            u = law(t, z)
            asked.append(u)
            return u

        traj = simulate_closed_loop(run, plant, np.zeros(4), PUSH_AT_S + RUN_S, stab.ts,
                                    pushes=[TipPush(PUSH_AT_S, plant.push_duration_s,
                                                    sign * force_n)],
                                    command_delay_s=delay_s)
        theta1 = np.abs(wrap_angle(traj.z[:, 1]))
        worst = max(worst, float(theta1[traj.t >= PUSH_AT_S].max()))
        kept &= bool(theta1.max() <= release_rad and theta1[-1] <= SETTLED_THETA1_RAD
                     and np.abs(traj.z[:, 3]).max() <= release_rate_rad_s
                     and abs(traj.z[-1, 3]) <= SETTLED_RATE_RAD_S)
        violations += int(np.count_nonzero(np.abs(traj.z[:, 2]) > arm_rate_limit + 1e-6)
                          + np.count_nonzero(np.abs(np.array(asked))
                                             > plant.torque_limit_nm + 1e-9))
    return kept, violations, worst


def delay_compensation_sweep(stab: Stabiliser, plant: PlantParams, force_n: float,
                             arm_rate_limit: float, release_rad: float,
                             release_rate_rad_s: float = math.inf,
                             delays_s=COMPENSATION_DELAYS_S) -> list[dict]:
    """The 6.2 push under each command delay, the stabiliser as it is and with the delay
    compensated (control_nodes.delay: asked for the state at t_k + d, at time t_k + d)."""
    from control_nodes.delay import DelayCompensation

    rows = []
    for delay in delays_s:
        row = {"delay_ms": round(delay * 1e3, 3)}
        for label, compensated in (("without", False), ("with", True)):
            comp = DelayCompensation(plant, stab.ts, delay)

            def law(t, z, comp=comp, compensated=compensated, delay=delay):
                if not compensated:
                    return stab.torque(t, z)
                u = stab.torque(t + delay, comp.predict(z))
                comp.record(u)
                return u

            kept, violations, worst = _push_at_rest(law, stab, plant, force_n, delay,
                                                    arm_rate_limit, release_rad,
                                                    release_rate_rad_s)
            row[label] = {"kept_the_bar": kept, "violations": violations,
                          "max_abs_e_theta1_rad": worst}
        rows.append(row)
    return rows
