"""``furuta study montecarlo``: seeded pushes of random size and direction, each run by both
stabilisers in the graph, several graphs at once (each on a domain id of its own)."""
from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

from ros_ws.graph.scenario import TipPushSpec
from ros_ws.studies.runs import markdown_table, run_all, write_scenario


def monte_carlo(out: Path, samples: int = 10, parallel: int = 10, seed: int = 0,
                force_range_n: tuple[float, float] = (0.3, 0.8),
                duration_s: float = 10.0) -> tuple[str, dict]:
    """Paired runs: each push (size and direction from ``seed``) for the T-NMPC and the LMPC."""
    out.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(seed)
    pushes = [(float(rng.uniform(*force_range_n)) * float(rng.choice([-1.0, 1.0])),
               int(rng.integers(0, 2**31 - 1))) for _ in range(samples)]
    push_at = min(5.0, duration_s / 2)
    jobs = []
    for i, (force, noise_seed) in enumerate(pushes):
        for stabilizer in ("tnmpc", "lmpc"):
            name = f"{i:03d}_{stabilizer}"
            path = write_scenario(out / f"{name}.yaml", f"stabilize_{stabilizer}",
                                   pushes=[TipPushSpec(push_at, force, 0.1)], seed=noise_seed,
                                   duration_s=duration_s,
                                   description=f"Monte Carlo {i}: push {force:+.3f} N")
            jobs.append((path, out / name))
    start = time.monotonic()
    metrics = run_all(jobs, parallel)
    wall = time.monotonic() - start
    by = {"tnmpc": metrics[0::2], "lmpc": metrics[1::2]}
    summary = {"samples": samples, "seed": seed, "parallel": parallel, "wall_s": wall,
               "pushes_n": [p[0] for p in pushes]}
    rows = []
    for name, runs in by.items():
        # a run whose bag lost its tail has no push metric: counted apart, not averaged in
        incomplete = sum(1 for m in runs if m["max_abs_e_theta1_rad"] is None)
        e = np.array([m["max_abs_e_theta1_rad"] for m in runs
                      if m["max_abs_e_theta1_rad"] is not None] or [np.nan])
        held = sum(1 for m in runs if m["recovered"] and m["swing_up_reactivations"] == 0)
        violations = sum(m["constraint_violations"] for m in runs)
        summary[name] = {"max_abs_e_theta1_rad": e.tolist(), "held": held,
                         "constraint_violations": violations, "incomplete_runs": incomplete}
        q = np.percentile(e, [0, 25, 50, 75, 100])
        rows.append([name.upper().replace("TNMPC", "T-NMPC"),
                     " / ".join(f"{v:.3f}" for v in q), f"{held} of {samples}", str(violations),
                     str(incomplete)])
    better = sum(1 for a, b in zip(by["tnmpc"], by["lmpc"])
                 if None not in (a["max_abs_e_theta1_rad"], b["max_abs_e_theta1_rad"])
                 and a["max_abs_e_theta1_rad"] < b["max_abs_e_theta1_rad"])
    summary["tnmpc_smaller_e_theta1"] = better
    text = markdown_table(["stabiliser", "max \\|e_θ1\\| rad: min / q25 / median / q75 / max",
                   "held upright", "constraint violations", "incomplete bags"], rows)
    text += (f"\n\nT-NMPC below the LMPC in {better} of {samples} paired runs; pushes "
             f"{force_range_n[0]}–{force_range_n[1]} N either way, seed {seed}, {parallel} "
             f"graphs at once, {wall:.0f} s wall.")
    (out / "montecarlo.md").write_text("# Monte Carlo of the 6.2 push test\n\n" + text + "\n")
    (out / "montecarlo.json").write_text(json.dumps(summary, indent=2))
    return text, summary
