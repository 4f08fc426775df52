r"""``furuta identify``: a rig's parameters from a recorded run, grey-box, on the rig's own model.

From a bag's encoder joint states (``sensors/joint_states``: the angles θ0, θ1 at t_k) and the
commands the plant applied (``plant/torque_command``: u_k, stamped t_k, acting from t_k + d,
d the START rig file's ``lockstep_command_delay_s``, until t_{k+1} + d), it fits scale factors s
of the START rig file's

* arm damping D_r and pendulum damping D_p (viscous: the model has no Coulomb term; the
  residual says whether the rig has friction the model lacks),
* pendulum mass m1 and inertia J1 (about its centre; the centre r1 is the file's, so what the
  data tell are m1 r1, m1 l0² and J̄1 = J1 + m1 r1², from which m1 and J1 follow with the arm's
  own inertia, which is the file's: it and the actuator's gain trade against each other),
* for a DC motor, the actuator's gain k_t / R_m, as a resistance R_m (the back-EMF damping
  k_t k_m / R_m follows it, as the rig's model has it); a torque actuator's command is its
  torque, with no gain to fit,

by simulation error over windows (multiple shooting, each window's initial state free):

    min_{s, x_w}  ½ Σ_w Σ_k ‖(ŷ_wk(s, x_w) − y_wk) / σ‖²,

ŷ the angles the rig's model (interfaces.plant_model, RK4 on the command's delay grid) gives
from x_w under the measured commands, y the encoders' angles, σ = Δ/√12 their quantisation
(Δ = 2π / counts_per_rev), solved by IPOPT through CasADi. Windows, because the upright is
unstable and the swings are chaotic: one simulation over a whole run follows the data only
from a perfect start, while each window's start is fitted and the parameters are what all the
windows share.

Intervals (95 %): Gauss–Newton, Cov = σ̂² (JᵀJ)⁻¹ over every unknown (the windows' starts
included, so a parameter's interval counts what they can absorb), σ̂² = RSS / (N − n),
±1.96 √Cov_ii. They assume white residuals; quantisation is close to that, friction the model
lacks is not (the intervals are then too narrow, and the held-out RMS says so).

Held out: the last part of the bag is not fitted; its windows are simulated with the fitted
parameters (their starts fitted alone) and with the START file's, and both RMS (rad) are
reported beside the quantisation floor Δ/√12.
"""
from __future__ import annotations

import math
import re
import textwrap
from dataclasses import dataclass, field, replace
from datetime import UTC, datetime
from pathlib import Path

import numpy as np

from control_nodes.interrupt import interruptible_solve
from interfaces.config import ConfigError
from interfaces.plant_model import casadi_rhs
from interfaces.plant_params import PlantParams, load_plant_params
from interfaces.ros import contract as c
from interfaces.wire import decode_joint_state
from ros_ws.bag.reader import BagReader
from ros_ws.bag.writer import BagError

WINDOW_S = 0.5               # one shooting window: about a swing of the QUBE's bar
HOLD_OUT = 0.25              # the last quarter of the bag is held out
MIN_FIT_S = 3.0              # at least this much to fit on (six windows)
SWING_RAD = 0.2              # a free swing: the bar's angle spans this in its lower half
COMMAND_STD_OF_LIMIT = 0.05  # a varying command: its std at least this share of the swing-up
                             # limit (what the identification run's chirp is a fraction of)
SCALE_BOUNDS = (0.05, 20.0)  # the fit stays within these multiples of the START file's values
Z95 = 1.959963984540054


@dataclass(frozen=True)
class Parameter:
    """A fitted parameter: its rig file key (section, key), what it is, its unit."""
    section: str
    key: str
    label: str
    unit: str


DAMPING_R = Parameter("arm", "viscous_friction_nms", "arm damping D_r", "N*m*s/rad")
DAMPING_P = Parameter("pendulum", "viscous_friction_nms", "pendulum damping D_p", "N*m*s/rad")
MASS_P = Parameter("pendulum", "mass_kg", "pendulum mass m1", "kg")
INERTIA_P = Parameter("pendulum", "inertia_kg_m2", "pendulum inertia J1 (about its centre)",
                      "kg*m^2")
GAIN = Parameter("actuator", "resistance_ohm", "motor resistance R_m (gain k_t / R_m)", "ohm")


def parameters_of(plant: PlantParams) -> tuple[Parameter, ...]:
    """What is fitted on this rig: the gain only for a DC motor."""
    return (DAMPING_R, DAMPING_P, MASS_P, INERTIA_P) + ((GAIN,) if plant.motor else ())


def start_value(plant: PlantParams, parameter: Parameter) -> float:
    if parameter is GAIN:
        return plant.motor.resistance_ohm
    return getattr(getattr(plant, parameter.section), parameter.key)


def scaled_plant(plant: PlantParams, scale) -> tuple[PlantParams, object]:
    """(the rig with its fitted parameters × scale, the command's gain × scale): scale holds
    floats or CasADi symbols, one per ``parameters_of(plant)``. The gain k_t / R_m scales as
    1 / R_m, so the back-EMF damping k_t k_m / R_m with it."""
    s = dict(zip(parameters_of(plant), [scale[i] for i in range(len(parameters_of(plant)))]))
    arm = replace(plant.arm, viscous_friction_nms=plant.arm.viscous_friction_nms * s[DAMPING_R])
    pendulum = replace(plant.pendulum,
                       viscous_friction_nms=plant.pendulum.viscous_friction_nms * s[DAMPING_P],
                       mass_kg=plant.pendulum.mass_kg * s[MASS_P],
                       inertia_kg_m2=plant.pendulum.inertia_kg_m2 * s[INERTIA_P])
    fitted = replace(plant, arm=arm, pendulum=pendulum)
    if GAIN not in s:
        return fitted, 1.0
    return replace(fitted, motor=replace(plant.motor,
                                         resistance_ohm=plant.motor.resistance_ohm
                                         / s[GAIN])), s[GAIN]


# ---- the recording ---------------------------------------------------------------------------

@dataclass(frozen=True)
class Recording:
    """A bag's encoder angles and applied commands on the control period's grid."""
    t: np.ndarray            # s, the encoders' stamps
    q: np.ndarray            # (K, 2) angles, θ1 unwrapped
    u: np.ndarray            # (K,) the command stamped t_k, clamped to the limit (NaN: none)


def read_recording(bag: str | Path, plant: PlantParams) -> Recording:
    """The encoders' joint states and the commands of ``bag``; BagError (one line) if either
    topic is missing or empty."""
    reader = BagReader(bag)
    names = {c.absolute_name(c.JOINT_STATES): "encoders", c.absolute_name(c.COMMAND): "commands"}
    got: dict[str, dict[int, object]] = {"encoders": {}, "commands": {}}
    for m in reader.messages():
        kind = names.get(m.topic)
        if kind is not None:
            msg = decode_joint_state(m.data)
            got[kind][msg.stamp_ns] = msg
    missing = [f"{'/'.join(['', t.name])} ({kind})" for t, kind in
               ((c.JOINT_STATES, "encoders"), (c.COMMAND, "commands")) if not got[kind]]
    if missing:
        raise BagError(f"{bag}: no {' and no '.join(missing)}: identify fits the encoders' "
                       "angles to the commands the plant applied, and needs both")
    stamps = sorted(s for s, m in got["encoders"].items() if len(m.position) >= 2)
    q = np.array([got["encoders"][s].position[:2] for s in stamps], dtype=float)
    q[:, 1] = np.unwrap(q[:, 1])
    limit = plant.torque_limit_nm
    u = np.array([min(max(got["commands"][s].effort[0], -limit), limit)
                  if s in got["commands"] and got["commands"][s].effort else math.nan
                  for s in stamps])
    return Recording(np.array(stamps) / 1e9, q, u)


def check_excitation(rec: Recording, plant: PlantParams, bag: str | Path) -> None:
    """BagError (one line, saying what is missing) unless the part to fit is long enough, has
    a free swing (the bar's angle spanning SWING_RAD in its lower half) and a varying
    command (std at least COMMAND_STD_OF_LIMIT of the swing-up limit u_s)."""
    span = rec.t[-1] - rec.t[0] if len(rec.t) else 0.0
    if span < MIN_FIT_S:
        raise BagError(f"{bag}: {span:.1f} s of encoder samples: too short, identify needs "
                       f"{MIN_FIT_S:g} s to fit (after holding out the last {HOLD_OUT:.0%}), "
                       f"the scenario identify records "
                       f"{_scenario_duration():g} s")
    theta1 = rec.q[:, 1]
    lower = np.abs(np.angle(np.exp(1j * theta1))) > math.pi / 2
    swing = float(np.ptp(theta1[lower])) if lower.any() else 0.0
    u = rec.u[np.isfinite(rec.u)]
    spread = float(np.std(u)) if len(u) else 0.0
    need = COMMAND_STD_OF_LIMIT * plant.swing_up_torque_nm
    missing = []
    if swing < SWING_RAD:
        missing.append(f"no free swing (the bar's angle spans {swing:.2f} rad in its lower "
                       f"half, {SWING_RAD:g} needed)")
    if spread < need:
        missing.append(f"no varying command (std {spread:.3g} N*m, {need:.3g} needed: "
                       f"{COMMAND_STD_OF_LIMIT:.0%} of the swing-up limit)")
    if missing:
        raise BagError(f"{bag}: no excitation to fit: {' and '.join(missing)}; record one with "
                       "`furuta run identify --plant RIG`")


def _scenario_duration() -> float:
    from interfaces.config import load_yaml
    from interfaces.paths import SCENARIO_DIR

    return float(load_yaml(SCENARIO_DIR / "identify.yaml")["duration_s"])


# ---- the fit ---------------------------------------------------------------------------------

def _period_function(plant: PlantParams):
    """CasADi F(z, u_before, u_after, s) -> z one control period later: u_before (the previous
    command) for the command's delay d, then u_after for Ts − d, each times the gain, with RK4
    steps of at most 5 ms."""
    import casadi as ca

    names = parameters_of(plant)
    s = ca.SX.sym("s", len(names))
    model, gain = scaled_plant(plant, s)
    f = casadi_rhs(model, s)
    z, ua, ub = ca.SX.sym("z", 4), ca.SX.sym("ua"), ca.SX.sym("ub")
    ts, d = plant.control_period_s, plant.lockstep_command_delay_s
    x = z
    for span, u in ((d, ua), (ts - d, ub)):
        if span <= 0.0:
            continue
        steps = max(1, math.ceil(span / 0.005 - 1e-9))
        h = span / steps
        for _ in range(steps):
            k1 = f(x, gain * u, s)
            k2 = f(x + 0.5 * h * k1, gain * u, s)
            k3 = f(x + 0.5 * h * k2, gain * u, s)
            k4 = f(x + h * k3, gain * u, s)
            x = x + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    return ca.Function("period", [z, ua, ub, s], [x])


@dataclass(frozen=True)
class Windows:
    """Non-overlapping windows of ``steps`` periods: start indices into the recording."""
    starts: list[int]
    steps: int


def windows(rec: Recording, first: int, last: int, steps: int) -> Windows:
    """The windows within samples [first, last] whose commands are all known (a window needs
    the command before its start too: it acts for the delay)."""
    starts, i = [], max(first, 1)
    while i + steps <= last:
        if np.isfinite(rec.u[i - 1:i + steps]).all():
            starts.append(i)
            i += steps
        else:
            i += 1
    return Windows(starts, steps)


def _initial_states(rec: Recording, w: Windows, ts: float) -> np.ndarray:
    """(4, n) first guesses: the angles at each start, rates by central differences."""
    out = []
    for i in w.starts:
        lo, hi = max(i - 2, 0), min(i + 2, len(rec.t) - 1)
        rate = (rec.q[hi] - rec.q[lo]) / ((hi - lo) * ts)
        out.append([*rec.q[i], *rate])
    return np.array(out).T


class _Problem:
    """The windows' simulation error as a CasADi NLP in x = [s; x_1 .. x_n] (s fixed when
    ``scale`` is given: then only the starts are fitted)."""

    def __init__(self, plant: PlantParams, rec: Recording, w: Windows, sigma: float,
                 scale: np.ndarray | None = None) -> None:
        import casadi as ca

        n_p, n_w, steps = len(parameters_of(plant)), len(w.starts), w.steps
        window = _period_function(plant).mapaccum("window", steps)
        fitted = scale is None
        x = ca.MX.sym("x", (n_p if fitted else 0) + 4 * n_w)
        s = x[:n_p] if fitted else ca.DM(scale)
        starts = ca.reshape(x[n_p if fitted else 0:], 4, n_w)
        residuals = []
        for j, i in enumerate(w.starts):
            states = window(starts[:, j], ca.DM(rec.u[i - 1:i + steps - 1]).T,
                            ca.DM(rec.u[i:i + steps]).T, ca.repmat(s, 1, steps))
            predicted = ca.horzcat(starts[:2, j], states[:2, :])
            residuals.append(ca.vec((predicted - ca.DM(rec.q[i:i + steps + 1].T)) / sigma))
        self.r = ca.vertcat(*residuals)
        self.x, self.n_p, self.fitted = x, (n_p if fitted else 0), fitted
        self.guess = np.concatenate([np.ones(self.n_p),
                                     _initial_states(rec, w, plant.control_period_s)
                                     .ravel(order="F")])
        self.residual = ca.Function("r", [x], [self.r])

    def solve(self) -> np.ndarray:
        import casadi as ca

        lo = np.full(self.x.shape[0], -np.inf)
        hi = np.full(self.x.shape[0], np.inf)
        lo[:self.n_p], hi[:self.n_p] = SCALE_BOUNDS
        solver = ca.nlpsol("identify", "ipopt", {"x": self.x, "f": 0.5 * ca.sumsqr(self.r)},
                           {"print_time": False, "ipopt.print_level": 0, "ipopt.sb": "yes",
                            "ipopt.max_iter": 300, "ipopt.tol": 1e-10})
        with interruptible_solve():
            out = solver(x0=self.guess, lbx=lo, ubx=hi)
        if not solver.stats()["success"]:
            raise ConfigError(f"the fit did not converge ({solver.stats()['return_status']}): "
                              "a longer run, or one with more excitation, may help")
        return np.array(out["x"]).ravel()

    def jacobian(self, x: np.ndarray) -> np.ndarray:
        import casadi as ca

        return np.array(ca.Function("J", [self.x], [ca.jacobian(self.r, self.x)])(x))


@dataclass
class Estimate:
    parameter: Parameter
    start: float
    fitted: float
    low: float                    # the 95 % interval
    high: float


@dataclass
class Fit:
    start_file: str
    bag: str
    estimates: list[Estimate]
    scale: np.ndarray
    scale_std: np.ndarray
    mass_com: tuple[float, float, float]      # m1 r1 (kg*m): fitted, 95 % interval
    floor_rad: float                          # the encoders' quantisation, Δ/√12
    rms_fit_rad: np.ndarray                   # (θ0, θ1) over the fitted windows
    rms_held_out_rad: np.ndarray              # over the held-out ones, fitted parameters
    rms_held_out_start_rad: np.ndarray        # ... the START file's
    sigma_hat: float                          # the residuals' std in units of the floor
    fit_s: float
    held_out_s: float
    windows: tuple[int, int]                  # (fitted, held out)
    notes: list[str] = field(default_factory=list)

    def as_dict(self) -> dict:
        return {"start_file": self.start_file, "bag": self.bag,
                "parameters": [{"section": e.parameter.section, "key": e.parameter.key,
                                "name": e.parameter.label, "unit": e.parameter.unit,
                                "start": e.start, "fitted": e.fitted,
                                "interval_95": [e.low, e.high]} for e in self.estimates],
                "mass_com_kg_m": {"fitted": self.mass_com[0],
                                  "interval_95": list(self.mass_com[1:])},
                "scale": self.scale.tolist(), "scale_std": self.scale_std.tolist(),
                "quantisation_floor_rad": self.floor_rad,
                "rms_fit_rad": self.rms_fit_rad.tolist(),
                "rms_held_out_rad": self.rms_held_out_rad.tolist(),
                "rms_held_out_start_file_rad": self.rms_held_out_start_rad.tolist(),
                "residual_std_of_floor": self.sigma_hat, "fit_s": self.fit_s,
                "held_out_s": self.held_out_s, "windows": list(self.windows),
                "notes": self.notes}


def _rms(residuals: np.ndarray, sigma: float) -> np.ndarray:
    """Per angle (θ0, θ1), rad: the residual vector is σ-scaled, angles interleaved."""
    r = residuals.reshape(-1, 2) * sigma
    return np.sqrt(np.mean(r * r, axis=0))


def identify(bag: str | Path, start_file: str | Path, window_s: float = WINDOW_S,
             hold_out: float = HOLD_OUT) -> Fit:
    """Fit the START rig's parameters to ``bag`` (see the module docstring)."""
    plant = load_plant_params(start_file)
    for p in parameters_of(plant):
        if start_value(plant, p) <= 0.0:
            raise ConfigError(f"{start_file}: '{p.section}.{p.key}' = 0: identify fits scale "
                              "factors of the START file's values, give a positive guess")
    rec = read_recording(bag, plant)
    ts = plant.control_period_s
    split = rec.t[0] + (1.0 - hold_out) * (rec.t[-1] - rec.t[0])
    last_fit = int(np.searchsorted(rec.t, split))
    fit_part = Recording(rec.t[:last_fit], rec.q[:last_fit], rec.u[:last_fit])
    check_excitation(fit_part, plant, bag)
    steps = max(2, round(window_s / ts))
    fit_w = windows(rec, 0, last_fit - 1, steps)
    held_w = windows(rec, last_fit, len(rec.t) - 1, steps)
    sigma = 2.0 * math.pi / plant.encoder.counts_per_rev / math.sqrt(12.0)
    problem = _Problem(plant, rec, fit_w, sigma)
    x = problem.solve()
    r = np.array(problem.residual(x)).ravel()
    jac = problem.jacobian(x)
    n_p = problem.n_p
    dof = max(len(r) - len(x), 1)
    sigma_hat2 = float(r @ r) / dof
    cov = sigma_hat2 * np.linalg.pinv(jac.T @ jac)
    scale, scale_std = x[:n_p], np.sqrt(np.maximum(np.diag(cov)[:n_p], 0.0))
    estimates = []
    for i, p in enumerate(parameters_of(plant)):
        v0 = start_value(plant, p)
        if p is GAIN:       # R_m = R_m0 / s: the interval of 1 / s, by its ends
            lo_s, hi_s = scale[i] - Z95 * scale_std[i], scale[i] + Z95 * scale_std[i]
            estimates.append(Estimate(p, v0, v0 / scale[i], v0 / hi_s,
                                      v0 / lo_s if lo_s > 0 else math.inf))
        else:
            estimates.append(Estimate(p, v0, v0 * scale[i], v0 * (scale[i] - Z95 * scale_std[i]),
                                      v0 * (scale[i] + Z95 * scale_std[i])))
    m = parameters_of(plant).index(MASS_P)
    mr = plant.pendulum.mass_kg * plant.pendulum.com_m
    held_fit = held_start = np.full(2, math.nan)
    if held_w.starts:
        for which, s in (("fit", scale), ("start", np.ones(n_p))):
            held = _Problem(plant, rec, held_w, sigma, scale=s)
            rms = _rms(np.array(held.residual(held.solve())).ravel(), sigma)
            held_fit, held_start = (rms, held_start) if which == "fit" else (held_fit, rms)
    fit = Fit(str(start_file), str(bag), estimates, scale, scale_std,
              (mr * scale[m], mr * (scale[m] - Z95 * scale_std[m]),
               mr * (scale[m] + Z95 * scale_std[m])),
              sigma, _rms(r, sigma), held_fit, held_start, math.sqrt(sigma_hat2),
              len(fit_w.starts) * steps * ts, len(held_w.starts) * steps * ts,
              (len(fit_w.starts), len(held_w.starts)))
    if not held_w.starts:
        fit.notes.append("no complete window in the held-out part: no held-out RMS")
    return fit


# ---- the report and the fitted rig file --------------------------------------------------------

def report_lines(fit: Fit) -> list[str]:
    lines = [f"identify {fit.bag} from {fit.start_file}: {fit.windows[0]} windows fitted "
             f"({fit.fit_s:.1f} s), {fit.windows[1]} held out ({fit.held_out_s:.1f} s)",
             f"{'parameter':<40} {'START':>11} {'fitted':>11}   95 % interval"]
    for e in fit.estimates:
        lines.append(f"{e.parameter.label:<40} {e.start:>11.5g} {e.fitted:>11.5g}   "
                     f"[{e.low:.5g}, {e.high:.5g}] {e.parameter.unit}")
    mr, lo, hi = fit.mass_com
    lines.append(f"{'pendulum mass x centre m1 r1':<40} {'':>11} {mr:>11.5g}   "
                 f"[{lo:.5g}, {hi:.5g}] kg*m")
    floor = fit.floor_rad
    lines.append(f"RMS (theta0, theta1): fitted windows {_mrad(fit.rms_fit_rad)}, held out "
                 f"{_mrad(fit.rms_held_out_rad)} (the START file's: "
                 f"{_mrad(fit.rms_held_out_start_rad)}); the encoders' quantisation floor "
                 f"{floor * 1e3:.2f} mrad")
    lines.append(f"residual std {fit.sigma_hat:.2f} x the floor"
                 + ("" if fit.sigma_hat < 2.0 else ": more than quantisation is left over, "
                    "something the model lacks (friction other than viscous, say)"))
    return lines + fit.notes


def _mrad(v: np.ndarray) -> str:
    return "–" if not np.isfinite(v).all() else f"({v[0] * 1e3:.2f}, {v[1] * 1e3:.2f}) mrad"


_KEY = re.compile(r"^(?P<indent> +)(?P<key>[a-z_0-9]+):(?P<value>[^#\n]*)(?P<comment>#.*)?$")


def write_fitted_rig(fit: Fit, out: str | Path) -> Path:
    """The START rig file with the fitted values (and their intervals in comments), the same
    layout; its name the output's stem. Checked by loading it back."""
    out = Path(out)
    lines = Path(fit.start_file).read_text().splitlines()
    fitted = {(e.parameter.section, e.parameter.key): e for e in fit.estimates}
    result, section, skip_continuation = [], "", None
    for line in lines:
        if skip_continuation is not None:
            stripped = line.lstrip()
            if stripped.startswith("#") and len(line) - len(stripped) > skip_continuation:
                continue                       # the START value's own comment, continued
            skip_continuation = None
        top = re.match(r"^([a-z_]+):", line)
        if top:
            section = top.group(1)
            if section == "name":
                line = f"name: {out.stem}"
        found = _KEY.match(line)
        if found and (section, found.group("key")) in fitted:
            e = fitted[(section, found.group("key"))]
            head = f"{found.group('indent')}{found.group('key')}: {e.fitted:.6g}"
            result.append(f"{head:<33} # fitted: 95 % [{e.low:.4g}, {e.high:.4g}] "
                          f"(START {e.start:.6g})")
            skip_continuation = len(head) - len(head.lstrip())
            continue
        result.append(line)
    text = (f"Fitted by `furuta identify` on {datetime.now(UTC):%Y-%m-%d} to {fit.bag}, "
            f"from START {fit.start_file}: the values marked 'fitted' below. Held-out RMS "
            f"(theta0, theta1): {_mrad(fit.rms_held_out_rad)}, with the START file's "
            f"{_mrad(fit.rms_held_out_start_rad)}; the encoders' quantisation floor "
            f"{fit.floor_rad * 1e3:.2f} mrad. Every other value, and the comments below, are "
            "the START file's (the estimator's error box among them: measure it again, "
            "`furuta study estimate-error`).")
    header = [f"# {line}" for line in textwrap.wrap(text, 96, break_on_hyphens=False)] + ["#"]
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text("\n".join(header + result) + "\n")
    back = load_plant_params(out)
    for e in fit.estimates:
        got = start_value(back, e.parameter)
        if not math.isclose(got, e.fitted, rel_tol=1e-5):
            raise RuntimeError(f"{out}: {e.parameter.section}.{e.parameter.key} reads back as "
                               f"{got}, not {e.fitted}")
    return out
