"""``furuta margins --out DIR``: push margins of every stabiliser on the model (no graph),
margins.json and a figure (ros_ws.studies.push_margins)."""
from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

from control_nodes.lmpc import LinearMpc, load_lmpc_design
from control_nodes.lqr import Lqr
from control_nodes.reference import ArmOscillation, Reference, Upright
from control_nodes.supervisor import SupervisorSettings
from control_nodes.tnmpc import CertifiedRegion, TubeNmpc, load_tnmpc_config
from interfaces.paths import PLANT_FILE
from interfaces.plant_params import load_plant_params
from ros_ws.studies.push_margins import (
    Stabiliser,
    delay_compensation_sweep,
    margin_curve,
    mismatch_sweep,
    push_at_fraction,
    push_step_n,
)

PUSH_FRACTION = 0.5     # the 6.2 push: this fraction of the smaller margin


def stabilisers(plant, reference: Reference, without_tube: bool = False
                ) -> dict[str, Stabiliser]:
    """The T-NMPC, the paper's cascade LMPC and an LQR, all at the T-NMPC's sample time and on
    the same reference; ``without_tube`` adds ``tnmpc_no_tube``, the same nominal controller
    without tightening and without its ancillary term (the nominal set to the estimate every
    sample): what the tube is measured against."""
    config = load_tnmpc_config(plant)
    tnmpc = TubeNmpc(plant, config, reference)
    lmpc = LinearMpc(plant, load_lmpc_design(plant))
    d = config.nmpc
    lqr = Lqr(plant, d.sample_time_s, np.diag(d.state_weights), d.input_weight,
              config.torque_limit_nm, reference)
    extra = {}
    if without_tube:
        bare = TubeNmpc(plant, config, reference, tube=False)
        extra["tnmpc_no_tube"] = Stabiliser("tnmpc_no_tube", bare.reset,
                                            lambda t, z: bare.step(t, z).u, bare.ts)
    return {
        "tnmpc": Stabiliser("tnmpc", tnmpc.reset, lambda t, z: tnmpc.step(t, z).u, tnmpc.ts),
        **extra,
        "lmpc": Stabiliser("lmpc", lambda t, z: lmpc.reset(),
                           lambda t, z: lmpc.torque(t, z, reference), lmpc.design.sample_time_s),
        "lqr": Stabiliser("lqr", lqr.reset, lqr.torque, lqr.ts),
    }


def plot(margins: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4))
    for name, m in margins.items():
        f = [p["force_n"] for p in m["curve"]]
        e = [p["max_abs_e_theta1_rad"] for p in m["curve"]]
        line, = ax.plot(f, e, "-", label=f"{name}: survives {m['largest_push_survived_n']} N, "
                        f"within constraints {m['largest_push_within_constraints_n']} N")
        for x, y, p in zip(f, e, m["curve"]):
            ax.plot(x, y, "o", color=line.get_color(),
                    mfc=line.get_color() if p["violations"] == 0 else "none")
    ax.set_xlabel("push on the tip (N), worst of both directions and all phases; "
                  "hollow: a constraint violated")
    ax.set_ylabel("max |e_θ1| after the push (rad)")
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def run_margins(out: Path, max_force_n: float | None = None, step_n: float | None = None,
                plant_file: Path = PLANT_FILE) -> dict:
    """Margins of every stabiliser on this rig's model; the forces step by ``step_n`` (default
    ``push_step_n``) up to ``max_force_n`` (default 30 steps)."""
    plant = load_plant_params(plant_file)
    step_n = push_step_n(plant) if step_n is None else step_n
    max_force_n = 30 * step_n if max_force_n is None else max_force_n
    config = load_tnmpc_config(plant)
    release = SupervisorSettings().release_angle_rad
    release_rate = CertifiedRegion.of(config).release_rate(
        SupervisorSettings().release_rate_rad_s)
    noise = config.estimate_half
    print(f"margins on the rig {plant.name}'s model: pushes in steps of {step_n:g} N up to "
          f"{max_force_n:g} N, both directions, four phases; into {out}", file=sys.stderr,
          flush=True)
    result = {}
    for name, stab in stabilisers(plant, ArmOscillation(plant), without_tube=True).items():
        start = time.monotonic()
        result[name] = margin_curve(stab, plant, max_force_n=max_force_n, step_n=step_n,
                                    noise_half=noise, release_rad=release,
                                    arm_rate_limit=float(config.state_limits[2]),
                                    release_rate_rad_s=release_rate)
        print(f"{name}: survives pushes up to {result[name]['largest_push_survived_n']} N "
              f"({time.monotonic() - start:.0f} s)", file=sys.stderr, flush=True)
    push = push_at_fraction(result, PUSH_FRACTION, step_n=step_n)
    mismatch = {name: mismatch_sweep(stab, plant, push, float(config.state_limits[2]), release,
                                     release_rate)
                for name, stab in stabilisers(plant, Upright()).items()}
    at_rest = stabilisers(plant, Upright())
    compensation = {name: delay_compensation_sweep(at_rest[name], plant, push,
                                                   float(config.state_limits[2]), release,
                                                   release_rate)
                    for name in ("tnmpc", "lmpc")}
    record = {"stabilizers": result, "mismatch": {"push_n": push, "cases": mismatch},
              "delay_compensation": {"push_n": push, "rows": compensation},
              "rule": f"6.2 push = {PUSH_FRACTION} x the smaller of the T-NMPC's and the "
                      f"LMPC's largest survived push, rounded down to {step_n:g} N",
              "rig": plant.name, "step_n": step_n,
              "push_for_6_2_n": push,
              "noise_half_widths": noise.tolist(), "release_angle_rad": release,
              "release_rate_rad_s": release_rate}
    out.mkdir(parents=True, exist_ok=True)
    (out / "margins.json").write_text(json.dumps(record, indent=1))
    plot(result, out / "margins.png")
    (out / "mismatch.md").write_text(mismatch_table(mismatch, push) + "\n")
    (out / "delay_compensation.md").write_text(compensation_table(compensation, push) + "\n")
    plot_mismatch(mismatch, out / "mismatch.png")
    return record


def compensation_table(rows: dict, push_n: float) -> str:
    """max |e_θ1| after the 6.2 push under a command delay, without and with compensation."""
    lines = [f"The 6.2 push ({push_n} N, both directions, at rest) under a command delay: max "
             "|e_θ1| (rad) after the push, without and with the delay compensated "
             "(control_nodes/delay.py); NO: the bar was lost; (n): samples or requests over a "
             "constraint", "", "| delay | " + " | ".join(
                 f"{name} without | {name} with" for name in rows) + " |",
             "|---|" + "---|---|" * len(rows)]

    def cell(r: dict) -> str:
        text = f"{r['max_abs_e_theta1_rad']:.3f}" if r["kept_the_bar"] else "NO"
        return text + (f" ({r['violations']})" if r["violations"] else "")

    first = next(iter(rows.values()))
    for i, row in enumerate(first):
        cells = [f"{cell(rows[n][i]['without'])} | {cell(rows[n][i]['with'])}" for n in rows]
        lines.append(f"| {row['delay_ms']:g} ms | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def mismatch_table(mismatch: dict, push_n: float) -> str:
    names = list(mismatch)
    lines = [f"The 6.2 push ({push_n} N, both directions) under model mismatch: kept the bar / "
             "samples or requests over a constraint", "",
             "| case | " + " | ".join(names) + " |", "|---|" + "---|" * len(names)]
    for i, row in enumerate(mismatch[names[0]]):
        cells = []
        for name in names:
            r = mismatch[name][i]
            cells.append(f"{'yes' if r['kept_the_bar'] else 'NO'} / {r['violations']}")
        lines.append(f"| {row['case']} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def plot_mismatch(mismatch: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(mismatch)
    cases = [r["case"] for r in mismatch[names[0]]]
    fig, ax = plt.subplots(figsize=(8, 4))
    width = 0.8 / len(names)
    for k, name in enumerate(names):
        values = [r["max_abs_theta1_rad"] for r in mismatch[name]]
        bars = ax.bar(np.arange(len(cases)) + k * width, values, width, label=name)
        for bar, r in zip(bars, mismatch[name]):
            if not r["kept_the_bar"] or r["violations"]:
                bar.set_hatch("//")
    ax.set_xticks(np.arange(len(cases)) + 0.4 - width / 2, cases, rotation=35, ha="right",
                  fontsize=8)
    ax.set_ylabel("max |θ1| (rad)")
    ax.set_yscale("log")
    ax.set_title("6.2 push under mismatch (hatched: bar lost or a constraint violated)",
                 fontsize=9)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def margins_summary(record: dict, out: Path) -> str:
    """The study's result in a few lines: each stabiliser's margins and the 6.2 push."""
    lines = [f"{name}: largest push survived {m['largest_push_survived_n']} N, within "
             f"constraints {m['largest_push_within_constraints_n']} N"
             for name, m in record["stabilizers"].items()]
    lines.append(f"{record['rule']}: {record['push_for_6_2_n']} N")
    lines.append(f"report: {out / 'margins.json'}")
    return "\n".join(lines)
