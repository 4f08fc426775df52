"""``furuta study push-limit``: the largest push a plan exists for, with the push known in
advance: an upper bound of every stabiliser's margin within constraints.

For each push of the margin curves (ros_ws.studies.push_margins: both directions, the same
phases of the arm's oscillation, the same start, length and force steps), a plan is sought for
the plant's model from the reference's state at the push, with the push's force in the model:

    find u_0 … u_{M−1} (held over each sample, the margins' sample time and substeps)
    s.t.  z_{k+1} = F(z_k, u_k, push_k),   z_0 = z_ref(t_push),
          |u_k| ≤ u_max,   |θ̇0_k| ≤ the arm-rate limit,                   (every sample)
          |θ1_k − θ1_ref| ≤ release angle,   |θ̇1_k| ≤ release rate,       (after the push)
          |θ1_M − θ1_ref| ≤ settled angle,   |θ̇1_M − θ̇1_ref| ≤ settled rate   (at the end)

which is what a margin run asks of a stabiliser (survived, no violation), over the same 7 s.
It is solved by multiple shooting with IPOPT (minimising Σ e_θ1² + 10⁻³ Σ u²). A stabiliser
that keeps every constraint after a push has made such a plan (its inputs, held over each
sample), whatever it knew of the push and however noisy its estimate: so the largest force
every case has a plan for bounds every margin within constraints from above, for a push that
starts on the reference.

Measured, not proven: IPOPT is a local solver. A plan it finds is a plan (the test replays one
through the margins' own simulator); a case it reports infeasible may have a plan it missed, so
the limit is "no plan found", stated as such.
"""
from __future__ import annotations

import math
import sys
from dataclasses import dataclass

import numpy as np

from control_nodes.interrupt import interruptible_solve, raise_if_interrupt
from control_nodes.reference import ArmOscillation
from control_nodes.supervisor import SupervisorSettings
from control_nodes.tnmpc import CertifiedRegion, load_tnmpc_config
from interfaces.plant_model import casadi_forced_rhs
from interfaces.plant_params import PlantParams
from ros_ws.studies.push_margins import (
    PUSH_AT_S,
    RUN_S,
    SETTLED_RATE_RAD_S,
    SETTLED_THETA1_RAD,
    push_step_n,
)

PHASES = (0.0, 0.25, 0.5, 0.75)       # the margin curves' phases
SUBSTEPS = 10                         # RK4 steps a sample: the margins' simulator's


@dataclass(frozen=True)
class PushCase:
    force_n: float          # signed, tangential to the arm at the tip
    phase: float            # of the reference's period, at which the push starts


@dataclass(frozen=True)
class Limits:
    torque_nm: float
    arm_rate_rad_s: float
    release_rad: float
    release_rate_rad_s: float
    sample_time_s: float

    @classmethod
    def of(cls, plant: PlantParams) -> Limits:
        """The margin study's limits on this rig (ros_ws.studies.margins.run_margins)."""
        config = load_tnmpc_config(plant)
        return cls(plant.torque_limit_nm, float(config.state_limits[2]),
                   SupervisorSettings().release_angle_rad,
                   CertifiedRegion.of(config).release_rate(
                       SupervisorSettings().release_rate_rad_s),
                   config.nmpc.sample_time_s)


def pushed_step(plant: PlantParams, sample_time_s: float):
    """CasADi F(z, u, force) -> z⁺: SUBSTEPS RK4 steps with u held, as the margins' simulator
    steps (ros_ws.studies.closed_loop): the tip's force, along the arm's tangent, enters as the
    generalised force Q = (F l0, F L cos θ1) (plant_model.generalized_force of that force),
    evaluated at each substep's start and held over it."""
    import casadi as ca

    f = casadi_forced_rhs(plant)
    z, u, force = ca.SX.sym("z", 4), ca.SX.sym("u"), ca.SX.sym("force")
    h, x = sample_time_s / SUBSTEPS, z
    for _ in range(SUBSTEPS):
        q = ca.vertcat(force * plant.arm.length_m, force * plant.pendulum.length_m * ca.cos(x[1]))
        k1 = f(x, u, q)
        k2 = f(x + 0.5 * h * k1, u, q)
        k3 = f(x + 0.5 * h * k2, u, q)
        k4 = f(x + h * k3, u, q)
        x = x + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    return ca.Function("pushed_step", [z, u, force], [x])


@dataclass(frozen=True)
class Plan:
    inputs: np.ndarray      # (M,) N·m, sample k's from the push's start
    states: np.ndarray      # (M + 1, 4) at the samples


def plan(plant: PlantParams, case: PushCase, limits: Limits, step=None,
         reference: ArmOscillation | None = None, run_s: float = RUN_S) -> Plan | None:
    """A plan for ``case`` meeting every limit (module docstring) over ``run_s`` from the
    push's start; None if IPOPT finds none."""
    import casadi as ca

    reference = reference or ArmOscillation(plant)
    step = step or pushed_step(plant, limits.sample_time_s)
    ts = limits.sample_time_s
    samples = int(round(run_s / ts))
    pushed = int(round(plant.push_duration_s / ts))
    times = PUSH_AT_S + case.phase * reference.period_s + ts * np.arange(samples + 1)
    z_ref = reference.at(times)[0]
    opti = ca.Opti()
    x, u = opti.variable(4, samples + 1), opti.variable(1, samples)
    forces = np.r_[np.full(pushed, case.force_n), np.zeros(samples - pushed)][None, :]
    opti.subject_to(x[:, 0] == z_ref[0])
    opti.subject_to(x[:, 1:] == step.map(samples)(x[:, :samples], u, forces))
    opti.subject_to(opti.bounded(-limits.torque_nm, u, limits.torque_nm))
    opti.subject_to(opti.bounded(-limits.arm_rate_rad_s, x[2, :], limits.arm_rate_rad_s))
    e_theta1 = x[1, 1:] - z_ref[1:, 1][None, :]
    opti.subject_to(opti.bounded(-limits.release_rad, e_theta1, limits.release_rad))
    if math.isfinite(limits.release_rate_rad_s):
        opti.subject_to(opti.bounded(-limits.release_rate_rad_s, x[3, 1:],
                                     limits.release_rate_rad_s))
    opti.subject_to(opti.bounded(-SETTLED_THETA1_RAD, x[1, samples] - z_ref[samples, 1],
                                 SETTLED_THETA1_RAD))
    opti.subject_to(opti.bounded(-SETTLED_RATE_RAD_S, x[3, samples] - z_ref[samples, 3],
                                 SETTLED_RATE_RAD_S))
    opti.minimize(ca.sumsqr(e_theta1) + 1e-3 * ca.sumsqr(u))
    opti.set_initial(x, z_ref.T)
    opti.solver("ipopt", {"print_time": False},
                {"print_level": 0, "sb": "yes", "max_iter": 1000, "constr_viol_tol": 1e-9})
    try:
        with interruptible_solve():          # Ctrl-C stops the study, never reads as "none"
            solution = opti.solve()
    except RuntimeError as exc:              # infeasible, or no convergence: no plan found
        raise_if_interrupt(exc)
        return None
    return Plan(np.atleast_1d(np.asarray(solution.value(u), dtype=float)),
                np.asarray(solution.value(x), dtype=float).T)


def push_limit(plant: PlantParams, step_n: float | None = None, max_force_n: float = 5.0,
               phases=PHASES, show=lambda _: None) -> dict:
    """Forces up by ``step_n`` (default the margins' step) until some case has no plan:
    {"largest_plannable_push_n", "first_unplannable_n", "step_n", "cases": [...]}."""
    step_n = push_step_n(plant) if step_n is None else step_n
    limits = Limits.of(plant)
    step = pushed_step(plant, limits.sample_time_s)
    reference = ArmOscillation(plant)
    largest, first_failed, rows = 0.0, None, []
    for k in range(1, int(round(max_force_n / step_n)) + 1):
        force = round(k * step_n, 6)
        found = {}
        for sign in (1.0, -1.0):
            for phase in phases:
                found[(sign, phase)] = plan(plant, PushCase(sign * force, phase), limits,
                                            step, reference) is not None
        rows.append({"force_n": force, "cases": [
            {"force_n": s * force, "phase": p, "plan_found": ok}
            for (s, p), ok in found.items()]})
        show(f"{force:g} N: a plan for {sum(found.values())} of {len(found)} cases")
        if not all(found.values()):
            first_failed = force
            break
        largest = force
    return {"rig": plant.name, "step_n": step_n, "largest_plannable_push_n": largest,
            "first_unplannable_n": first_failed, "limits": limits.__dict__,
            "push_duration_s": plant.push_duration_s, "run_s": RUN_S, "forces": rows}


def push_limit_text(record: dict, margins: dict | None = None) -> str:
    """The limit and, with a margins.json's stabilisers, each margin as a fraction of it."""
    lim = record["limits"]
    failed = record["first_unplannable_n"]
    lines = [f"Pushes of {record['push_duration_s']:g} s on the tip in steps of "
             f"{record['step_n']:g} N, both directions, phases "
             + ", ".join(f"{p:g}" for p in PHASES) + " of the arm's oscillation, the push known "
             f"in advance; a plan must keep |u| <= {lim['torque_nm']:g} N*m, |dtheta0| <= "
             f"{lim['arm_rate_rad_s']:g} rad/s, |e_theta1| <= {lim['release_rad']:g} rad, "
             f"|dtheta1| <= {lim['release_rate_rad_s']:g} rad/s and settle within "
             f"{record['run_s']:g} s (a margin run's criteria).", "",
             f"Largest push with a plan in every case: **{record['largest_plannable_push_n']:g}"
             " N**" + (f"; at {failed:g} N IPOPT finds none for "
                       + ", ".join(f"{c['force_n']:+g} N at phase {c['phase']:g}"
                                   for c in record["forces"][-1]["cases"]
                                   if not c["plan_found"]) if failed is not None
                       else " (no force tried failed)") + "."]
    if margins:
        limit = record["largest_plannable_push_n"]
        lines += ["", "| stabiliser | largest push within constraints | of the limit |",
                  "|---|---|---|"]
        for name, m in margins.items():
            within = m["largest_push_within_constraints_n"]
            lines.append(f"| {name} | {within:g} N | "
                         f"{within / limit:.0%} |" if limit else f"| {name} | {within:g} N | - |")
    lines += ["", "A stabiliser that keeps every constraint after a push has made a plan for it "
              "(its own inputs, held over each sample), whatever it knew of the push: so no "
              "margin within constraints exceeds the limit, for a push that starts on the "
              "reference. Measured with IPOPT, a local solver: a plan found is a plan (the "
              "tests step one through the margins' simulator); \"none\" is none found."]
    return "\n".join(lines)


def read_margins(path) -> dict:
    """The stabilisers of a margins.json (``furuta study margins``), or a ConfigError saying
    what is wrong with the file."""
    import json

    from interfaces.config import ConfigError

    try:
        stabilisers = json.loads(path.read_text())["stabilizers"]
        for m in stabilisers.values():
            float(m["largest_push_within_constraints_n"])
            float(m["largest_push_survived_n"])
    except (OSError, ValueError, KeyError, TypeError, AttributeError) as exc:
        raise ConfigError(f"--margins {path}: not a margins.json of furuta study margins "
                          f"({type(exc).__name__}: {exc})") from exc
    return stabilisers


def main_text(plant: PlantParams, margins_file=None) -> tuple[dict, dict | None, str]:
    """Run the study (progress on stderr): (record, the margins.json's stabilisers if given,
    text)."""
    margins = None
    if margins_file is not None:
        margins = read_margins(margins_file)
    record = push_limit(plant, show=lambda s: print(s, file=sys.stderr, flush=True))
    return record, margins, push_limit_text(record, margins)


def plot_push_limit(record: dict, margins: dict, path) -> None:
    """Each stabiliser's largest push within constraints and survived, against the limit."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(margins)
    y = np.arange(len(names))
    fig, ax = plt.subplots(figsize=(7, 0.6 * len(names) + 2.2))
    ax.barh(y + 0.18, [margins[n]["largest_push_survived_n"] for n in names], 0.36,
            color="0.75", label="largest push survived")
    ax.barh(y - 0.18, [margins[n]["largest_push_within_constraints_n"] for n in names], 0.36,
            color="tab:blue", label="largest push within every constraint")
    limit = record["largest_plannable_push_n"]
    ax.axvline(limit, color="tab:red", ls="--",
               label=f"a plan within every constraint exists (push known): {limit:g} N")
    ax.set_yticks(y, names)
    ax.invert_yaxis()
    ax.set_xlabel("push on the tip (N), worst of both directions and all phases")
    ax.grid(axis="x", alpha=0.3)
    ax.legend(loc="lower center", bbox_to_anchor=(0.5, 1.0), fontsize=8, ncol=1, frameon=False)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
