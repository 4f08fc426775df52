"""``furuta study pareto``: how each stabiliser trades the pendulum's deviation after the 6.2 push
against the arm's travel and the input's energy, over a family of its own designs, and the
design each family's rule picks (on the model, no graph).

Every design meets the same test: the rig's 6.2 push (``disturbance.push_force_n`` for
``push_duration_s`` on the tip, tangential) at rest, in both directions, with the graph's
lockstep command delay and the same seeded estimate noise (uniform in the T-NMPC's estimate-error
box, per sample), for every family. The measures, worst of the two directions:

* max |e_θ1| and max |e_θ̇1| from the push on;
* arm travel: the arm's largest excursion from where it was pushed (rad);
* input energy: Σ u² Ts from the push on (N²·m²·s);
* violations: samples over the arm-rate limit, torque requests over the actuator limit, and
  a bar not upright and at rest at the end (counted as lost).

The rule, the same for every family (so it favours none): of the designs that keep the bar,
violate no constraint and keep the arm's travel within the rig's ``arm.travel_limit_rad`` (a
cable), and that also keep the bar within every constraint after twice the push (a design tuned
to the edge of its stability for one push is no design), the one with the smallest max |e_θ1|;
ties by the smaller input energy. A family none of whose designs meets the rule keeps the
design its file holds (the table says so). The families:

* T-NMPC: the nominal stage weights on the arm (θ0, θ̇0) and the input weight scaled by the
  grid below, and the pendulum rate's (θ̇1) by the scales asked for (by default the file's
  alone; the terminal weight follows: the LQR cost-to-go of the same weights);
* LQR: the same weights, the same grid;
* LMPC, the paper's cascade: Γ and the arm loop's K_p, K_d over a grid around the paper's.
"""
from __future__ import annotations

import itertools
import math
from collections.abc import Callable
from dataclasses import asdict, dataclass, replace

import numpy as np

from interfaces.plant_params import PlantParams
from interfaces.units import wrap_angle
from ros_ws.studies.closed_loop import TipPush, simulate_closed_loop
from ros_ws.studies.push_margins import SETTLED_RATE_RAD_S, SETTLED_THETA1_RAD, Stabiliser

PUSH_AT_S = 3.0
RUN_S = 7.0
NOISE_SEED = 20261218
ARM_SCALES = (1.0, 0.3, 0.1, 0.03, 0.01, 0.003, 0.001)     # × the grid's arm weights
INPUT_SCALES = (1.0, 0.1)                                   # × the grid's input weight
PENDULUM_RATE_SCALES = (1.0,)                               # × the grid's θ̇1 weight
# the T-NMPC's and the LQR's grid is anchored here, not at the file (which holds the pick), so
# the sweep is the same whatever the file holds: Q̄ on [θ0, θ1, θ̇0, θ̇1], R̄ on (u/u_max)²
GRID_STATE_WEIGHTS = (5.0, 200.0, 0.5, 5.0)
GRID_INPUT_WEIGHT = 1.0
GAMMA_SCALES = (0.25, 1.0, 4.0)                             # × the paper's Γ
ARM_GAINS = (0.5, 1.0, 2.0, 4.0)                            # × the file's K_p
ARM_DAMPINGS = (0.5, 1.0, 2.0, 3.0)                         # × the file's K_d


@dataclass(frozen=True)
class PushResponse:
    max_abs_e_theta1_rad: float
    max_abs_e_dtheta1_rad_s: float
    arm_travel_rad: float
    input_energy: float
    violations: int
    kept: bool
    kept_twice_the_push: bool = True


def push_response(stab: Stabiliser, plant: PlantParams, noise_half: np.ndarray,
                  arm_rate_limit: float, force_n: float | None = None) -> PushResponse:
    """The 6.2 push at rest, both directions: the worst of each measure (module docstring)."""
    force = plant.push_force_n if force_n is None else force_n
    worst = dict(e=0.0, de=0.0, travel=0.0, energy=0.0)
    violations, kept = 0, True
    for k, sign in enumerate((1.0, -1.0)):
        rng = np.random.default_rng([NOISE_SEED, k])
        stab.reset(0.0, np.zeros(4))
        asked: list[float] = []

        def law(t, z, asked=asked, rng=rng):
            u = stab.torque(t, z + rng.uniform(-1.0, 1.0, 4) * noise_half)
            asked.append(u)
            return u

        traj = simulate_closed_loop(law, plant, np.zeros(4), PUSH_AT_S + RUN_S, stab.ts,
                                    pushes=[TipPush(PUSH_AT_S, plant.push_duration_s,
                                                    sign * force)],
                                    command_delay_s=plant.lockstep_command_delay_s)
        after = traj.t >= PUSH_AT_S
        theta1 = np.abs(wrap_angle(traj.z[:, 1]))
        u = np.array(asked)
        worst["e"] = max(worst["e"], float(theta1[after].max()))
        worst["de"] = max(worst["de"], float(np.abs(traj.z[after, 3]).max()))
        arm = traj.z[after, 0]
        worst["travel"] = max(worst["travel"], float(np.abs(arm - arm[0]).max()))
        worst["energy"] = max(worst["energy"], float(np.sum(u[after[:-1]] ** 2) * stab.ts))
        kept &= bool(theta1[-1] <= SETTLED_THETA1_RAD
                     and abs(traj.z[-1, 3]) <= SETTLED_RATE_RAD_S and np.isfinite(u).all())
        violations += int(np.count_nonzero(np.abs(traj.z[:, 2]) > arm_rate_limit + 1e-6)
                          + np.count_nonzero(np.abs(u) > plant.torque_limit_nm + 1e-9))
    return PushResponse(worst["e"], worst["de"], worst["travel"], worst["energy"],
                        violations, kept)


def admissible(r: PushResponse, travel_limit_rad: float) -> bool:
    return (r.kept and r.violations == 0 and r.arm_travel_rad <= travel_limit_rad
            and r.kept_twice_the_push)


def robust_response(stab: Stabiliser, plant: PlantParams, noise_half: np.ndarray,
                    arm_rate_limit: float) -> PushResponse:
    """The 6.2 push's response, and whether twice the push is ridden out within every
    constraint as well."""
    once = push_response(stab, plant, noise_half, arm_rate_limit)
    twice = push_response(stab, plant, noise_half, arm_rate_limit, 2.0 * plant.push_force_n)
    return replace(once, kept_twice_the_push=twice.kept and twice.violations == 0)


def pick(rows: list[dict], travel_limit_rad: float) -> dict | None:
    """The rule (module docstring): the admissible design with the smallest max |e_θ1|."""
    ok = [r for r in rows if admissible(PushResponse(**r["response"]), travel_limit_rad)]
    return min(ok, key=lambda r: (r["response"]["max_abs_e_theta1_rad"],
                                  r["response"]["input_energy"]), default=None)


def sweep(plant: PlantParams, families: dict[str, list[tuple[dict, Callable[[], Stabiliser]]]],
          noise_half: np.ndarray, arm_rate_limit: float, travel_limit_rad: float,
          show: Callable[[str], None] = lambda _: None) -> dict:
    """{family: {"designs": [{"design", "response"}], "picked": the rule's design}}."""
    out = {}
    for name, designs in families.items():
        rows = []
        for design, make in designs:
            response = robust_response(make(), plant, noise_half, arm_rate_limit)
            rows.append({"design": design, "response": asdict(response)})
            show(f"{name} {design}: max |e_θ1| {response.max_abs_e_theta1_rad:.3f} rad, arm "
                 f"travel {response.arm_travel_rad:.2f} rad, twice the push "
                 f"{'kept' if response.kept_twice_the_push else 'not kept'}")
        out[name] = {"designs": rows, "picked": pick(rows, travel_limit_rad)}
    return out


def weight_designs(rate_scales: tuple[float, ...] = PENDULUM_RATE_SCALES) -> list[dict]:
    """The T-NMPC's and the LQR's grid: scales of the arm's stage weights, of the input's and
    (``rate_scales``, by default the file's alone) of the pendulum rate's."""
    return [{"arm_weight_scale": a, "input_weight_scale": r, "pendulum_rate_weight_scale": q}
            for a, r, q in itertools.product(ARM_SCALES, INPUT_SCALES, rate_scales)]


def scaled_weights(state_weights, input_weight: float, design: dict) -> tuple[tuple, float]:
    """(state weights with θ0's and θ̇0's scaled and θ̇1's, input weight scaled)."""
    w = list(state_weights)
    w[0] *= design["arm_weight_scale"]
    w[2] *= design["arm_weight_scale"]
    w[3] *= design["pendulum_rate_weight_scale"]
    return tuple(w), input_weight * design["input_weight_scale"]


def lmpc_designs() -> list[dict]:
    return [{"gamma_scale": g, "arm_gain_scale": kp, "arm_damping_scale": kd}
            for g, kp, kd in itertools.product(GAMMA_SCALES, ARM_GAINS, ARM_DAMPINGS)]


def lmpc_design(base, design: dict):
    """The cascade's LmpcDesign with Γ, K_p and K_d scaled."""
    return replace(base, gamma=base.gamma * design["gamma_scale"],
                   arm_gain_nm_per_rad=base.arm_gain_nm_per_rad * design["arm_gain_scale"],
                   arm_damping_nms=base.arm_damping_nms * design["arm_damping_scale"])


def travel_limit(plant: PlantParams) -> float:
    """The rig's arm travel limit (rad), or a half turn where the rig file gives none."""
    return getattr(plant.arm, "travel_limit_rad", math.pi)


def families(plant: PlantParams, compiled: bool = False,
             rate_scales: tuple[float, ...] = PENDULUM_RATE_SCALES) -> dict:
    """The three families of the module docstring, each a list of (design, make)."""
    from control_nodes.lmpc import LinearMpc, load_lmpc_design
    from control_nodes.lqr import Lqr
    from control_nodes.tnmpc import TubeNmpc, load_tnmpc_config

    config = load_tnmpc_config(plant)
    base_w, base_r = GRID_STATE_WEIGHTS, GRID_INPUT_WEIGHT / plant.torque_limit_nm ** 2
    base_lmpc = load_lmpc_design(plant)

    def tnmpc(design):
        w, r = scaled_weights(base_w, base_r, design)
        cfg = replace(config, nmpc=replace(config.nmpc, state_weights=w, input_weight=r))

        def make():
            c = TubeNmpc(plant, cfg, compiled=compiled)
            return Stabiliser("tnmpc", c.reset, lambda t, z: c.step(t, z).u, c.ts)
        return make

    def lqr(design):
        w, r = scaled_weights(base_w, base_r, design)

        def make():
            c = Lqr(plant, config.nmpc.sample_time_s, np.diag(w), r, config.torque_limit_nm)
            return Stabiliser("lqr", c.reset, c.torque, c.ts)
        return make

    def lmpc(design):
        d = lmpc_design(base_lmpc, design)

        def make():
            c = LinearMpc(plant, d)
            return Stabiliser("lmpc", lambda t, z: c.reset(), lambda t, z: c.torque(t, z),
                              d.sample_time_s)
        return make

    return {"tnmpc": [(d, tnmpc(d)) for d in weight_designs(rate_scales)],
            "lmpc": [(d, lmpc(d)) for d in lmpc_designs()],
            "lqr": [(d, lqr(d)) for d in weight_designs(rate_scales)]}


def file_design(name: str, plant: PlantParams) -> dict:
    """The design the controller files hold now, in the grid's terms."""
    if name == "lmpc":
        return {"gamma_scale": 1.0, "arm_gain_scale": 1.0, "arm_damping_scale": 1.0}
    from control_nodes.tnmpc import load_tnmpc_config

    d = load_tnmpc_config(plant).nmpc
    return {"arm_weight_scale": round(d.state_weights[0] / GRID_STATE_WEIGHTS[0], 12),
            "input_weight_scale": round(d.input_weight * plant.torque_limit_nm ** 2
                                        / GRID_INPUT_WEIGHT, 12),
            "pendulum_rate_weight_scale": round(d.state_weights[3] / GRID_STATE_WEIGHTS[3], 12)}


def run_pareto(out, plant: PlantParams, show=lambda _: None,
               rate_scales: tuple[float, ...] = PENDULUM_RATE_SCALES) -> dict:
    """The sweep, the rule's picks, pareto.json, pareto.md and pareto.png in ``out``;
    rate_scales: the pendulum rate weight's scales in the T-NMPC's and the LQR's grid."""
    import json
    from pathlib import Path

    from control_nodes.tnmpc import load_tnmpc_config

    out = Path(out)
    config = load_tnmpc_config(plant)
    limit = travel_limit(plant)
    record = sweep(plant, families(plant, rate_scales=rate_scales), config.estimate_half,
                   float(config.state_limits[2]), limit, show)
    record = {"rig": plant.name, "push_n": plant.push_force_n, "travel_limit_rad": limit,
              "file_designs": {name: file_design(name, plant) for name in record},
              "families": record,
              "rule": "of the designs that keep the bar with no constraint violated and the arm "
                      f"within {limit:.3g} rad of where it was pushed, and twice the push within "
                      "every constraint too, the smallest max |e_θ1| (ties: the smaller input "
                      "energy)"}
    out.mkdir(parents=True, exist_ok=True)
    (out / "pareto.json").write_text(json.dumps(record, indent=1))
    (out / "pareto.md").write_text(pareto_table(record) + "\n")
    plot_pareto(record, out / "pareto.png")
    return record


def pareto_table(record: dict) -> str:
    lines = [f"The 6.2 push ({record['push_n']:g} N) at rest on the rig {record['rig']}'s model, "
             "both directions, the lockstep delay and the same estimate noise for every design; "
             f"rule: {record['rule']}.", "",
             "| family | picked design | max \\|e_θ1\\| rad | max \\|e_θ̇1\\| rad/s | arm travel "
             "rad | input energy N²m²s | designs admissible |", "|---|---|---|---|---|---|---|"]
    for name, fam in record["families"].items():
        ok = sum(admissible(PushResponse(**r["response"]), record["travel_limit_rad"])
                 for r in fam["designs"])
        p = fam["picked"]
        if p is None:        # the file's own design, for the reader to compare
            p = next((r for r in fam["designs"] if r["design"] == record["file_designs"][name]),
                     None)
            if p is None:
                lines.append(f"| {name} | none admissible | | | | | 0 of "
                             f"{len(fam['designs'])} |")
                continue
            r = p["response"]
            lines.append(f"| {name} | none admissible: the file's design | "
                         f"{r['max_abs_e_theta1_rad']:.3f} | {r['max_abs_e_dtheta1_rad_s']:.3f} | "
                         f"{r['arm_travel_rad']:.2f} | {r['input_energy']:.2f} | 0 of "
                         f"{len(fam['designs'])} |")
            continue
        r = p["response"]
        design = ", ".join(f"{k} {v:g}" for k, v in p["design"].items())
        lines.append(f"| {name} | {design} | {r['max_abs_e_theta1_rad']:.3f} | "
                     f"{r['max_abs_e_dtheta1_rad_s']:.3f} | {r['arm_travel_rad']:.2f} | "
                     f"{r['input_energy']:.2f} | {ok} of {len(fam['designs'])} |")
    return "\n".join(lines)


def plot_pareto(record: dict, path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4.5))
    limit = record["travel_limit_rad"]
    for name, fam in record["families"].items():
        pts = [r["response"] for r in fam["designs"] if r["response"]["kept"]]
        line, = ax.plot([p["arm_travel_rad"] for p in pts],
                        [p["max_abs_e_theta1_rad"] for p in pts], "o", alpha=0.6, label=name)
        if fam["picked"] is not None:
            r = fam["picked"]["response"]
            ax.plot(r["arm_travel_rad"], r["max_abs_e_theta1_rad"], "*", ms=16,
                    color=line.get_color(), mec="k")
    ax.axvline(limit, color="0.4", ls="--", lw=1)
    ax.set_xlabel("arm travel after the push (rad); dashed: the rig's travel limit")
    ax.set_ylabel("max |e_θ1| after the push (rad)")
    ax.set_title("6.2 push: every design of each family (star: the rule's pick)", fontsize=9)
    ax.set_yscale("log")
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
