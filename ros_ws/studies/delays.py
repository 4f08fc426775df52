"""``furuta study delays``: the 6.2 test for the T-NMPC and the LMPC with a command delay of
2 ± 1 ms and of 10 ms, graph runs."""
from __future__ import annotations

import dataclasses
import json
from pathlib import Path

from interfaces.config import ConfigError
from ros_ws.graph.scenario import FaultSpec, load_scenario
from ros_ws.studies.runs import markdown_table, run_all, write_scenario

DELAYS_MS = ((0.0, 0.0), (2.0, 1.0), (10.0, 0.0))     # (delay, jitter)


def delay_study(out: Path, parallel: int = 2, duration_s: float | None = None
                ) -> tuple[str, list[dict]]:
    """The 6.2 test for both stabilisers at each delay; (markdown table, metrics rows).
    duration_s: the runs' length (default: the 6.2 scenario's); a shorter run has the push
    at half its length, or where the scenario has it if that is earlier."""
    bases = {s: f"stabilize_{s}" for s in ("tnmpc", "lmpc")}
    timings = {s: {} if duration_s is None else _shortened(base, duration_s)
               for s, base in bases.items()}
    out.mkdir(parents=True, exist_ok=True)
    jobs, keys = [], []
    for stabilizer, base in bases.items():
        timing = timings[stabilizer]
        for delay, jitter in DELAYS_MS:
            name = f"{stabilizer}_delay_{delay:g}ms"
            path = write_scenario(out / f"{name}.yaml", base,
                                   faults=FaultSpec(command_delay_ms=delay,
                                                    command_jitter_ms=jitter),
                                   description=f"6.2 with a {delay:g} ± {jitter:g} ms delay",
                                   **timing)
            jobs.append((path, out / name))
            keys.append((stabilizer, delay, jitter))
    metrics = run_all(jobs, parallel)
    rows, table = [], []
    for (stabilizer, delay, jitter), m in zip(keys, metrics):
        held = m["recovered"] and m["swing_up_reactivations"] == 0
        rows.append({"stabilizer": stabilizer, "delay_ms": delay, "jitter_ms": jitter,
                     "held": held, **{k: m[k] for k in (
                         "max_abs_e_theta1_rad", "max_abs_e_dtheta1_rad_s",
                         "constraint_violations", "swing_up_reactivations")}})
        table.append([stabilizer.upper().replace("TNMPC", "T-NMPC"), f"{delay:g} ± {jitter:g}",
                      f"{m['max_abs_e_theta1_rad']:.3f}", f"{m['max_abs_e_dtheta1_rad_s']:.2f}",
                      str(m["constraint_violations"]),
                      "yes" if held else f"no ({m['swing_up_reactivations']} swing-up "
                                         "re-activation)"])
    text = markdown_table(["stabiliser", "delay ms", "max \\|e_θ1\\| rad",
                           "max \\|e_θ̇1\\| rad/s", "violations", "held upright"], table)
    push = load_scenario(str(jobs[0][0])).pushes[0]
    text = (f"The 6.2 test (a push of {push.force_n:g} N for {push.duration_s:g} s on the tip at "
            f"{push.time_s:g} s) under a command delay:\n\n" + text)
    (out / "delays.md").write_text("# Command delay, 6.2 test\n\n" + text + "\n")
    (out / "delays.json").write_text(json.dumps(rows, indent=2))
    return text, rows


def _shortened(base: str, duration_s: float) -> dict:
    """The scenario's duration and pushes for a run of duration_s."""
    scenario = load_scenario(base)
    if not 0.0 < duration_s <= scenario.duration_s:
        raise ConfigError(f"the delay study's runs last at most the 6.2 scenario's "
                          f"{scenario.duration_s:g} s, got {duration_s:g}")
    pushes = [dataclasses.replace(p, time_s=min(p.time_s, duration_s / 2))
              for p in scenario.pushes]
    return {"duration_s": duration_s, "pushes": pushes}
