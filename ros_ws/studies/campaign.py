"""``furuta campaign``: every paper scenario, one folder each, and report.md beside the paper.

``--plant`` runs it on another rig: the same scenarios (their pushes scaled to the rig), the
same controller files (their magnitudes fractions of the rig's limits). A run that fails (a
node that cannot start on the rig, say) is reported as failed, and the campaign goes on."""
from __future__ import annotations

import json
import time
from datetime import UTC, datetime
from pathlib import Path

from interfaces.paths import PLANT_FILE, new_run_dir
from ros_ws.graph import LaunchError, run
from ros_ws.graph.scenario import load_scenario
from ros_ws.report import write_report
from ros_ws.studies.beyond import BEYOND_SCENARIOS, beyond_section

PAPER_SCENARIOS = ("swing_up", "swing_up_push_inside", "swing_up_push_outside",
                   "stabilize_tnmpc", "stabilize_lmpc", "tracking_tnmpc", "tracking_lmpc")


def _fmt(value, digits: int = 2) -> str:
    if value is None:
        return "–"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return f"{value:.{digits}f}"
    return str(value)


MATCHES, ORDERING, BETTER, DIFFERS = "matches", "same ordering", "better than the paper", "differs"
TNMPC_SCENARIOS = ("swing_up", "swing_up_push_inside", "swing_up_push_outside",
                   "stabilize_tnmpc", "tracking_tnmpc")


def _lower(ours: float | None, paper: float, unit: str, digits: int = 2) -> str:
    """A metric where less is better: better than the paper, or differs (ours / paper)."""
    if ours is None:
        return f"{DIFFERS} (not measured)"
    return BETTER if ours < paper else f"{DIFFERS} ({_fmt(ours, digits)} / {paper} {unit})"


def _ordering(tnmpc: float | None, lmpc: float | None) -> str:
    if tnmpc is None or lmpc is None:
        return f"{DIFFERS} (not measured)"
    return ORDERING if tnmpc < lmpc else f"{DIFFERS} (T-NMPC {_fmt(tnmpc, 3)} ≥ LMPC " \
        f"{_fmt(lmpc, 3)})"


def _bound(value: float | None, bound: float, unit: str) -> str:
    return f"{MATCHES} (≤ {bound} {unit})" if value is not None and value <= bound else \
        f"{DIFFERS} ({_fmt(value)} / ≤ {bound} {unit})"


def _travel(tnmpc: dict, lmpc: dict) -> str:
    return (f"arm travel {_fmt(tnmpc['arm_travel_rad'])} vs {_fmt(lmpc['arm_travel_rad'])} "
            "rad")


def _rows(m: dict[str, dict], push_n: float) -> list[tuple[str, str, str, str]]:
    """(claim, paper, ours, verdict) per paper claim. A verdict is one of: matches (within the
    tolerance it states), same ordering (T-NMPC vs LMPC as in the paper, absolute values not
    compared: the paper's push is unknown), better than the paper, differs (ours / paper)."""
    su, pin, pout = m["swing_up"], m["swing_up_push_inside"], m["swing_up_push_outside"]
    tn, lm = m["stabilize_tnmpc"], m["stabilize_lmpc"]
    ttn, tlm = m["tracking_tnmpc"], m["tracking_lmpc"]
    tnmpc_violations = {name: m[name]["constraint_violations"] for name in TNMPC_SCENARIOS
                        if name in m}
    return [
        ("6.1 swing-up time from rest (to the first hand-over)", "7.5 s",
         f"{_fmt(su['swing_up_time_s'])} s", _lower(su["swing_up_time_s"], 7.5, "s")),
        ("6.1 oscillations before capture", "≈ 4", f"{_fmt(su['swings'])} swing reversals",
         _lower(su["swings"], 4, "")),
        ("6.1 push inside the zone", "no swing-up re-activation",
         f"{pin['swing_up_reactivations']} re-activations, max |θ1| "
         f"{_fmt(pin['max_abs_e_theta1_rad'])} rad",
         MATCHES if pin["swing_up_reactivations"] == 0 and pin["recovered"] else DIFFERS),
        ("6.1 push out of the zone", "swing-up re-activates and recovers",
         f"{pout['swing_up_reactivations']} re-activation(s), recovered: "
         f"{_fmt(pout['recovered'])}",
         MATCHES if (pout["swing_up_reactivations"] or 0) >= 1 and pout["recovered"]
         else DIFFERS),
        (f"6.2 max |e_θ1| after a {push_n} N push, T-NMPC vs LMPC", "1.10 vs 1.55 rad",
         f"{_fmt(tn['max_abs_e_theta1_rad'], 3)} vs {_fmt(lm['max_abs_e_theta1_rad'], 3)} rad "
         f"({_travel(tn, lm)})",
         _ordering(tn["max_abs_e_theta1_rad"], lm["max_abs_e_theta1_rad"])),
        (f"6.2 max |e_θ̇1| after a {push_n} N push, T-NMPC vs LMPC", "1.26 vs 1.56 rad/s",
         f"{_fmt(tn['max_abs_e_dtheta1_rad_s'], 3)} vs "
         f"{_fmt(lm['max_abs_e_dtheta1_rad_s'], 3)} rad/s ({_travel(tn, lm)})",
         _ordering(tn["max_abs_e_dtheta1_rad_s"], lm["max_abs_e_dtheta1_rad_s"])),
        ("6.2 constraints met (|θ̇0|, pendulum region, torque requests)", "yes",
         f"T-NMPC: {tn['arm_rate_violations']} arm-rate samples over, "
         f"{tn['pendulum_violations']} pendulum samples outside, "
         f"{tn['torque_requests_over_limit']} torque requests over; LMPC: "
         f"{lm['arm_rate_violations']} arm-rate samples over, "
         f"{lm['pendulum_violations']} pendulum samples outside, "
         f"{lm['torque_requests_over_limit']} torque requests over",
         MATCHES + " (T-NMPC)" if tn["constraint_violations"] == 0 else DIFFERS),
        ("T-NMPC constraint violations in every scenario it runs in", "none",
         ", ".join(f"{k} {v}" for k, v in tnmpc_violations.items()),
         MATCHES if not any(tnmpc_violations.values()) else DIFFERS),
        ("6.3 T-NMPC tracking: max |θ1|, whole run", "≤ 2.5°",
         f"{_fmt(ttn['max_abs_theta1_deg_whole_run'])}°",
         _bound(ttn["max_abs_theta1_deg_whole_run"], 2.5, "°")),
        ("6.3 T-NMPC tracking: max |θ1|, after the first 0.5 s", "≤ 2.5°",
         f"{_fmt(ttn['max_abs_theta1_deg'])}°", _bound(ttn["max_abs_theta1_deg"], 2.5, "°")),
        ("6.3 T-NMPC tracking: max |θ̇1|, whole run", "≈ ≤ 5°/s",
         f"{_fmt(ttn['max_abs_dtheta1_deg_s_whole_run'])}°/s",
         _bound(ttn["max_abs_dtheta1_deg_s_whole_run"], 5.0, "°/s")),
        ("6.3 T-NMPC tracking: max |θ̇1|, after the first 0.5 s", "≈ ≤ 5°/s",
         f"{_fmt(ttn['max_abs_dtheta1_deg_s'])}°/s",
         _bound(ttn["max_abs_dtheta1_deg_s"], 5.0, "°/s")),
        ("6.3 arm tracking error after the first 0.5 s, T-NMPC vs LMPC",
         "LMPC with visible error",
         f"{_fmt(ttn['max_abs_tracking_error_deg'])}° vs "
         f"{_fmt(tlm['max_abs_tracking_error_deg'])}°",
         _ordering(ttn["max_abs_tracking_error_deg"], tlm["max_abs_tracking_error_deg"])),
    ]


class RunMetrics(dict):
    """A run's metrics; a key the run has not (a failed run has none) reads as None."""

    def __missing__(self, key):
        return None


def _rig(p) -> str:
    if p.motor is None:
        return f"{p.name} (torque actuator, |τ0| ≤ {p.torque_limit_nm:g} N·m)"
    m = p.motor
    return (f"{p.name} (DC motor, ±{m.voltage_limit_v:g} V, R_m = {m.resistance_ohm:g} Ω, "
            f"k_t = {m.torque_constant_nm_per_a:g} N·m/A, k_m = {m.back_emf_v_s_per_rad:g} "
            f"V·s/rad: stall torque {p.torque_limit_nm:.4g} N·m, back-EMF damping "
            f"{p.back_emf_damping_nms:.3g} N·m·s/rad)")


def _pushes(out: Path, names) -> str:
    import yaml

    found = []
    for name in names:
        path = out / name / "scenario.yaml"
        if path.is_file():
            pushes = yaml.safe_load(path.read_text()).get("pushes") or []
            found += [f"{name} {p['force_n']:.4g} N" for p in pushes]
    return ", ".join(found) or "none"


def _parameters(plant_file: Path = PLANT_FILE) -> str:
    from control_nodes.lmpc import load_lmpc_design
    from control_nodes.min_time import swing_up_limits
    from control_nodes.tnmpc import load_tnmpc_config
    from interfaces.plant_params import load_plant_params

    p = load_plant_params(plant_file)
    t = load_tnmpc_config(p)
    lm = load_lmpc_design(p)
    swing_nm = swing_up_limits(p)[0]
    table = "Table 1" if p.name == "paper" else Path(p.source).name
    return (f"Rig: {_rig(p)}; {table}, physics {p.physics_rate_hz:g} Hz, control "
            f"{p.control_rate_hz:g} Hz, "
            f"lockstep computational delay {p.lockstep_command_delay_s * 1e3:g} ms (a command "
            f"acts that long after its samples), "
            f"6.2 push {p.push_force_n} N × {p.push_duration_s} s on the tip, the same for "
            f"both stabilisers (the rig file's disturbance.push_force_n; docs/rig.md says how "
            f"each rig's was chosen). "
            f"T-NMPC: Ts = {t.nmpc.sample_time_s} s, N = {t.nmpc.horizon}, "
            f"Q = {list(t.nmpc.state_weights)}, R = {t.nmpc.input_weight:.4g}, terminal weight "
            f"{t.nmpc.terminal}, terminal set "
            f"{'maximal admissible' if t.terminal_set else 'none'}, |τ0| ≤ "
            f"{t.torque_limit_nm:.4g} N·m, |θ̇0| ≤ {t.state_limits[2]} rad/s, "
            f"|θ1| ≤ {t.state_limits[1]} rad, "
            f"|θ̇1| ≤ {t.state_limits[3]} rad/s (the certified region; the supervisor hands back "
            f"beyond it), mass box {list(t.grid.pendulum_mass_scale)}. "
            f"LMPC: Ts = {lm.sample_time_s} s, "
            f"N = {lm.horizon}, Γ = {lm.gamma:.4g}, K_p = {lm.arm_gain_nm_per_rad:.4g} N·m/rad, "
            f"K_d = {lm.arm_damping_nms:.4g} N·m·s/rad. Swing-up: fuzzy (Table 2 completed), "
            f"|τ0| ≤ {swing_nm:.4g} N·m.")


CAMPAIGN_SECTIONS = ("campaign-paper", "campaign-qube_servo2")


def write_campaign_report(out: Path, metrics: dict[str, dict],
                          plant_file: Path = PLANT_FILE, results: Path | None = None) -> Path:
    """report.md in the campaign's folder (and, with ``results``, its section of the results
    file: the claims table, the parameters, the swing-ups beyond the paper)."""
    from interfaces.plant_params import load_plant_params

    metrics = {name: RunMetrics(m) for name, m in metrics.items()}
    rig = load_plant_params(plant_file)
    title = "# Campaign report" + ("" if rig.name == "paper" else f": rig {rig.name}")
    lines = [title, "",
             f"Generated {datetime.now(UTC):%Y-%m-%d %H:%M UTC} from the bags in this "
             "folder (`furuta report` recomputes any row).", "",
             "Verdicts: *matches* (within the tolerance stated), *same ordering* (T-NMPC vs "
             "LMPC as in the paper; the paper's push is not given, so absolute values are not "
             "compared), *better than the paper*, *differs* (ours / paper).", "",
             *([] if rig.name == "paper" else [
                 f"This campaign ran on the rig `{rig.name}` ({Path(rig.source).name}), not "
                 "the paper's: the paper column is the paper's rig, so only orderings, and "
                 "bounds in degrees, read across; pushes are scaled to the rig (below). Where "
                 "no swing-up reaches the catch zone, `furuta swing-up-limit --plant "
                 f"{rig.name}` says how close the rig can get.", ""]),
             *[f"**Run failed**: {name}: {m['run_failed']}" for name, m in metrics.items()
               if m["run_failed"]],
             "| claim | paper | this run | verdict |", "|---|---|---|---|"]

    def cell(text) -> str:       # a "|" inside a cell (|θ1|) would split the column
        return str(text).replace("|", "\\|")

    pushes = {metrics[k]["push_force_n"] for k in ("stabilize_tnmpc", "stabilize_lmpc")
              if not metrics[k]["run_failed"]}
    if len(pushes) != 1:
        raise ValueError(f"the 6.2 scenarios push differently ({sorted(map(str, pushes))}): "
                         "the comparison needs the same push")
    push_n = pushes.pop() if pushes else None
    claims = [f"| {cell(a)} | {cell(b)} | {cell(c_)} | {cell(d)} |"
              for a, b, c_, d in _rows(metrics, push_n)]
    lines += claims
    rtf = [m["real_time_factor"] for m in metrics.values() if m.get("real_time_factor")]
    lat = [m["sensor_to_command_latency_ms_p99"] for m in metrics.values()
           if m.get("sensor_to_command_latency_ms_p99")]
    lines += ["", f"Lockstep real-time factor: {min(rtf, default=0):.2f}–"
              f"{max(rtf, default=0):.2f}. Sensor-to-command latency p99 (measured by the "
              f"plant): up to {max(lat, default=0):.1f} ms.",
              "", "Parameters: " + _parameters(plant_file), "",
              f"Pushes on this rig: {_pushes(out, metrics)}.", "",
              "| scenario | swing-up s | max e_θ1 rad | max e_θ̇1 rad/s | switches | violations | "
              "solve µs p50/p99 | RTF |", "|---|---|---|---|---|---|---|---|"]
    for name, m in metrics.items():
        if m["run_failed"]:
            lines.append(f"| {name} | run failed: {cell(m['run_failed'])} |||||||")
            continue
        lines.append(f"| [{name}]({name}/figure.png) | {_fmt(m['swing_up_time_s'])} | "
                     f"{_fmt(m['max_abs_e_theta1_rad'], 3)} | "
                     f"{_fmt(m['max_abs_e_dtheta1_rad_s'], 3)} | {m['mode_switches']} | "
                     f"{m['constraint_violations']} | "
                     f"{_fmt(m['solve_time_us_p50'], 0)}/{_fmt(m['solve_time_us_p99'], 0)} | "
                     f"{_fmt(m['real_time_factor'])} |")
    beyond = beyond_section(out, metrics, plant_file)
    lines += beyond
    path = out / "report.md"
    path.write_text("\n".join(lines) + "\n")
    if results is not None:
        from ros_ws.report.results import write_section

        body = ["| claim | paper | this run | verdict |", "|---|---|---|---|", *claims, "",
                "Parameters: " + _parameters(plant_file), "", *beyond]
        write_section(Path(results), f"campaign-{rig.name}", f"The campaign, rig {rig.name}",
                      "\n".join(body), order=CAMPAIGN_SECTIONS)
    return path


def run_campaign(out: Path | None = None,
                 scenarios=PAPER_SCENARIOS + BEYOND_SCENARIOS,
                 plant_file: Path = PLANT_FILE, results: Path | None = None,
                 design_plant_file: Path | None = None) -> Path:
    out = Path(out) if out else new_run_dir("campaign")
    out.mkdir(parents=True, exist_ok=True)
    metrics = {}
    for i, name in enumerate(scenarios, 1):
        scenario = load_scenario(name, plant_file=plant_file,
                                 design_plant_file=design_plant_file)
        print(f"[{i}/{len(scenarios)}] {name}: {scenario.description}", flush=True)
        start = time.monotonic()
        try:
            result = run(scenario, out / name)
        except LaunchError as exc:
            if str(exc) == "interrupted":
                raise
            metrics[name] = {"run_failed": str(exc)}
            print(f"      failed: {exc}", flush=True)
            continue
        metrics[name] = write_report(result.out_dir)
        print(f"      done in {time.monotonic() - start:.0f} s", flush=True)
    (out / "metrics.json").write_text(json.dumps(metrics, indent=2))
    return write_campaign_report(out, metrics, plant_file, results)
