"""``furuta study estimate-error``: how far the estimator's estimate is from the truth on a rig,
measured in the graph, and the error box to write in the rig file
(``estimator.estimate_error_half_widths``, the box the T-NMPC's tube takes for the estimate).

It runs graph scenarios on the rig (by default the swing-up from rest and the 6.2 push on the
balanced bar: ``swing_up``, ``stabilize_tnmpc``) and compares, stamp by stamp, the estimate
(``estimator/state``) with the simulator's truth (``sim/true_state``) in each bag: per state
|ẑ − z| (angles wrapped), its largest value and its 99th percentile,

* over each run once the filter has settled (after SETTLE_S),
* and while a stabiliser is in charge (the supervisor's events): the periods the tube is for.

The half widths to write are the largest errors while a stabiliser is in charge, over every
run, rounded up to the next 1, 2 or 5 × 10^k: every error seen is inside the box, with at
most a factor 2.5 to spare.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from interfaces.plant_params import load_plant_params
from interfaces.ros import contract as c
from interfaces.units import wrap_angle
from interfaces.wire import decode_joint_state
from ros_ws.bag.reader import BagReader
from ros_ws.bag.writer import BagError
from ros_ws.graph import run
from ros_ws.graph.scenario import load_scenario
from ros_ws.report.extract import load_run

SCENARIOS = ("swing_up", "stabilize_tnmpc")
SETTLE_S = 0.2
STATES = ("theta0", "theta1", "dtheta0", "dtheta1")
IN_CHARGE = ("stabilize", "fallback")


def estimate_errors(bag_dir: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(t s, |ẑ − z| (K, 4), a stabiliser in charge (K,)) at every stamp with both."""
    estimate, truth = {}, {}
    names = {c.absolute_name(c.ESTIMATE): estimate, c.absolute_name(c.TRUE_STATE): truth}
    for m in BagReader(bag_dir).messages():
        into = names.get(m.topic)
        if into is not None:
            msg = decode_joint_state(m.data)
            into[msg.stamp_ns] = np.array([*msg.position[:2], *msg.velocity[:2]])
    stamps = sorted(set(estimate) & set(truth))
    if not stamps:
        raise BagError(f"{bag_dir}: no {c.ESTIMATE.name} beside {c.TRUE_STATE.name}: not a "
                       "simulated run of this graph")
    err = np.abs(np.array([estimate[s] - truth[s] for s in stamps]))
    err[:, :2] = np.abs(wrap_angle(err[:, :2]))
    t = np.array(stamps) / 1e9
    mode = np.full(len(t), False)
    for when, new_mode, _ in sorted(load_run(bag_dir).events):
        mode[t >= when] = new_mode in IN_CHARGE
    return t, err, mode


def ceil_125(value: float) -> float:
    """The smallest 1, 2 or 5 × 10^k at or above value (value > 0)."""
    k = math.floor(math.log10(value))
    for step in (1.0, 2.0, 5.0, 10.0):
        if step * 10.0**k >= value * (1 - 1e-12):
            return float(f"{step * 10.0**k:.1g}")
    return 10.0 ** (k + 1)


def _row(label: str, err: np.ndarray) -> str:
    if not len(err):
        return f"| {label} | – | – |"
    top, p99 = err.max(axis=0), np.percentile(err, 99, axis=0)
    return (f"| {label} | {', '.join(f'{v:.3g}' for v in top)} | "
            f"{', '.join(f'{v:.3g}' for v in p99)} |")


def estimate_error(out: Path, plant_file: str, scenarios=SCENARIOS) -> tuple[str, dict]:
    """Run the scenarios on the rig into ``out``; (markdown, record)."""
    plant = load_plant_params(plant_file)
    out.mkdir(parents=True, exist_ok=True)
    lines = [f"Estimate error on the rig {plant.name} (sensors: {', '.join(plant.sensors)}), "
             f"|estimate - truth| per state ({', '.join(STATES)}; rad, rad/s), graph runs "
             f"after the first {SETTLE_S:g} s:", "",
             "| run | largest | p99 |", "|---|---|---|"]
    charged, record = [], {"rig": plant.name, "runs": {}}
    for name in scenarios:
        print(f"estimate-error: {name} on {plant.name} ...", flush=True)
        result = run(load_scenario(name, plant_file=plant_file), out / name, progress=False)
        t, err, in_charge = estimate_errors(result.bag_dir)
        settled = err[t >= SETTLE_S]
        held = err[(t >= SETTLE_S) & in_charge]
        charged.append(held)
        lines += [_row(f"{name}", settled), _row(f"{name}, a stabiliser in charge", held)]
        record["runs"][name] = {
            "largest": settled.max(axis=0).tolist(),
            "p99": np.percentile(settled, 99, axis=0).tolist(),
            "in_charge_largest": held.max(axis=0).tolist() if len(held) else None,
            "in_charge_p99": np.percentile(held, 99, axis=0).tolist() if len(held) else None}
    every = np.concatenate([h for h in charged if len(h)]) if any(map(len, charged)) else None
    if every is None:
        raise BagError("no period with a stabiliser in charge in these runs: nothing to size "
                       "the tube's box by")
    largest = every.max(axis=0)
    widths = [ceil_125(v) for v in largest]
    record.update(in_charge_largest=largest.tolist(), half_widths=widths)
    lines += ["", "To write in the rig file (the largest errors while a stabiliser is in "
              "charge, rounded up to 1, 2 or 5 x 10^k):", "",
              f"    estimator:\n      estimate_error_half_widths: {widths}   # `furuta study "
              f"estimate-error --plant {plant.name}`: largest "
              f"{[float(f'{v:.3g}') for v in largest]}",
              "", f"The rig file has {list(plant.estimate_error_half_widths)}."]
    text = "\n".join(lines)
    (out / "estimate_error.md").write_text(text + "\n")
    return text, record
