"""The interval enclosures and the error's contraction proof (control_nodes.tube_certificate),
re-checked on the nonlinear model integrated by CVODES: an engine the proof does not use."""
from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from control_nodes.certificate_limit import scaled_pendulum
from control_nodes.interval import enclose
from control_nodes.tube_certificate import (
    CertifiedBox,
    contraction_metric,
    delay_lqr_gain,
    enclosures,
    enclosures_of,
    frozen_spectral_radius,
    nominal_mass_bound,
    proven_rate,
)
from interfaces.paths import PLANT_FILE
from interfaces.plant_model import casadi_rhs
from interfaces.plant_params import load_plant_params

TS, DELAY = 0.01, 0.002
# small enough to prove in seconds; the study's own box is larger (ros_ws.studies)
BOX = CertifiedBox(theta1_rad=0.02, dtheta0_rad_s=0.5, dtheta1_rad_s=0.2, input_nm=0.4,
                   mass_spread=0.1)
COUNTS = (3, 5, 2, 2, 2, 3, 3)
GAIN_WEIGHTS = ((10.0, 3.0, 1.0), 1.0)


def test_an_interval_enclosure_holds_every_sampled_value():
    x = ca.SX.sym("x", 3)
    f = ca.Function("f", [x], [ca.vertcat(ca.sin(x[0]) * x[1] - ca.cos(x[2]) / x[1],
                                          x[0] ** 2 - 2 * x[2], 1 / (2 + x[0] * x[0]))])
    rng = np.random.default_rng(0)
    centre = rng.uniform(-3, 3, (3, 200)) + np.array([[0.0], [6.0], [0.0]])
    half = rng.uniform(0, 1, (3, 200))
    lo, hi = enclose(f, [centre - half], [centre + half])
    for _ in range(200):
        values = np.array(f(centre + half * rng.uniform(-1, 1, (3, 200))))
        assert (values >= lo[0]).all() and (values <= hi[0]).all()


def test_a_divisor_that_holds_zero_gives_an_unbounded_enclosure():
    x = ca.SX.sym("x")
    lo, hi = enclose(ca.Function("f", [x], [1 / x]), [[[-1.0]]], [[[1.0]]])
    assert lo[0][0, 0] == -np.inf and hi[0][0, 0] == np.inf


@pytest.fixture(scope="module")
def proof():
    plant = load_plant_params(PLANT_FILE)
    enc = enclosures(plant, BOX, COUNTS, TS, DELAY)
    gain = delay_lqr_gain(plant, TS, DELAY, *GAIN_WEIGHTS)
    p = contraction_metric(enc, gain, 0.97)
    assert p is not None
    rate = proven_rate(enc, p, gain)
    assert rate < 1.0, f"the test's box is not proven (rho {rate:.4f})"
    return plant, gain, p, rate, enc


def _full_flow(plant, mass_scale, inertia_scale):
    """(x, a, b) -> the state after TS: the previous command a for DELAY, then b; CVODES."""
    f = casadi_rhs(scaled_pendulum(plant, mass_scale, inertia_scale))
    z, u = ca.MX.sym("z", 4), ca.MX.sym("u")
    opts = {"abstol": 1e-13, "reltol": 1e-13}
    first = ca.integrator("first", "cvodes", {"x": z, "p": u, "ode": f(z, u)}, 0.0, DELAY, opts)
    rest = ca.integrator("rest", "cvodes", {"x": z, "p": u, "ode": f(z, u)}, 0.0, TS - DELAY,
                         opts)

    def step(x, a, b):
        return np.array(rest(x0=first(x0=x, p=a)["xf"], p=b)["xf"]).ravel()
    return step


def _flow(plant, mass_scale, inertia_scale):
    """(r, a, b) -> the reduced state (θ1, θ̇0, θ̇1) after TS (θ0 enters nothing)."""
    full = _full_flow(plant, mass_scale, inertia_scale)
    return lambda r, a, b: full(np.r_[0.0, r], a, b)[1:]


def _samples(rng, gain, count, scale):
    """(z, e, α, v_prev, v) with z, z + e in the box and every command within it."""
    half = BOX.state_half()
    out = []
    while len(out) < count:
        z = rng.uniform(-1, 1, 3) * half
        e = rng.uniform(-1, 1, 3) * half * scale
        alpha = rng.uniform(-1, 1) * BOX.input_nm * scale
        # on the box's faces too: push z + e to a corner now and then
        if rng.uniform() < 0.3:
            e = np.sign(rng.uniform(-1, 1, 3)) * half - z
            e *= min(1.0, scale * 4)
        x = np.r_[e, alpha]
        v_prev, v = rng.uniform(-0.5, 0.5, 2) * BOX.input_nm
        if (np.abs(z + e) > half).any() or abs(v_prev + alpha) > BOX.input_nm \
                or abs(v + gain @ x) > BOX.input_nm:
            continue
        out.append((z, x, v_prev, v))
    return out


def test_the_proven_rate_holds_for_the_nonlinear_model_integrated_by_cvodes(proof):
    """x⁺ = (G_σ(z + e, v_prev + α, v + Kx) − G_σ(z, v_prev, v), Kx): ‖x⁺‖_P ≤ ρ ‖x‖_P at every
    sample, small errors and errors reaching the box's corners, at the mass box's corners and
    inside it."""
    plant, gain, p, rate, _ = proof
    rng = np.random.default_rng(1)
    worst = 0.0
    for sigma in [(0.9, 0.9), (0.9, 1.1), (1.1, 0.9), (1.1, 1.1), (1.0, 1.0), (0.97, 1.06)]:
        step = _flow(plant, *sigma)
        for scale in (1e-3, 0.3, 1.0):
            for z, x, v_prev, v in _samples(rng, gain, 12, scale):
                e_next = step(z + x[:3], v_prev + x[3], v + gain @ x) - step(z, v_prev, v)
                x_next = np.r_[e_next, gain @ x]
                ratio = np.sqrt(x_next @ p @ x_next / (x @ p @ x))
                worst = max(worst, ratio)
                assert ratio <= rate * (1 + 1e-9), (sigma, z, x, ratio, rate)
    # the samples reach rates near the bound: the check measures the bound, not a slack region
    assert worst > 0.9 * rate, worst
    print(f"worst sampled rate {worst:.4f}, proven {rate:.4f}")


def test_a_gain_the_proof_was_not_made_for_breaks_the_sampled_rate(proof):
    """The same oracle fails a claim that is false: three times the gain is not contracting in
    the metric at the proven rate somewhere in the box."""
    plant, gain, p, rate, _ = proof
    rng = np.random.default_rng(2)
    step = _flow(plant, 1.0, 1.0)
    worst = 0.0
    for z, x, v_prev, v in _samples(rng, 3 * gain, 40, 1e-3):
        e_next = step(z + x[:3], v_prev + x[3], v + 3 * gain @ x) - step(z, v_prev, v)
        x_next = np.r_[e_next, 3 * gain @ x]
        worst = max(worst, np.sqrt(x_next @ p @ x_next / (x @ p @ x)))
    assert worst > rate


def test_a_metric_that_is_not_positive_definite_is_refused(proof):
    _, gain, p, _, enc = proof
    with pytest.raises(ValueError, match="not positive definite"):
        proven_rate(enc, -p, gain)


EXPORT = Path(__file__).resolve().parents[2] / "docs" / "certificate" / "tube-certificate.json"


def _boundary_or_inside(rng, p, level, count):
    """Points x with xᵀPx = level (half of them) or below it."""
    root = np.linalg.cholesky(np.linalg.inv(p))
    out = []
    for k in range(count):
        direction = rng.normal(size=4)
        direction /= np.linalg.norm(direction)
        radius = 1.0 if k % 2 == 0 else rng.uniform(0.0, 1.0)
        out.append(np.sqrt(level) * radius * (root @ direction))
    return out


def test_the_exported_invariant_set_holds_for_the_nonlinear_plant_integrated_by_cvodes():
    """`furuta model tube-certificate --json`'s tube_rpi, re-checked from the file alone: for z
    in its nominal box, |v|, |v_prev| within its input bound, x on E's boundary or inside, the
    pendulum's mass and inertia anywhere in its mass box and the nominal at 1, x⁺ is in E."""
    record = json.loads(EXPORT.read_text())
    tube = record["tube_rpi"]
    assert tube is not None
    p, level = np.array(tube["set"]["P"]), tube["set"]["level"]
    gain = np.array(tube["gains"][0]["gain"])
    box = np.array(tube["nominal_box_half"][1:])
    v_max = tube["nominal_input_abs_nm"]
    lo, hi = tube["mass_scale"]
    assert tube["contraction"] <= 0.99
    assert (box > 0).all() and v_max > 0
    plant = load_plant_params(PLANT_FILE)
    nominal = _flow(plant, 1.0, 1.0)
    rng = np.random.default_rng(3)
    worst = 0.0
    for sigma in [(lo, lo), (lo, hi), (hi, lo), (hi, hi), tuple(rng.uniform(lo, hi, 2))]:
        true = _flow(plant, *sigma)
        for x in _boundary_or_inside(rng, p, level, 30):
            z = rng.choice([-1.0, 1.0], 3) * box if rng.uniform() < 0.5 else \
                rng.uniform(-1, 1, 3) * box
            v_prev, v = rng.uniform(-1, 1, 2) * v_max
            e_next = true(z + x[:3], v_prev + x[3], v + gain @ x) - nominal(z, v_prev, v)
            x_next = np.r_[e_next, gain @ x]
            worst = max(worst, float(x_next @ p @ x_next) / level)
            assert x_next @ p @ x_next <= level, (sigma, z, x, v_prev, v)
    print(f"largest x+'Px+ / level {worst:.4f}")


def test_the_exported_terminal_set_is_invariant_for_the_nonlinear_nominal():
    """terminal_set, re-checked from the file: from x = (z, v_prev) on X_f's boundary or inside,
    the nominal (mass and inertia × 1) under v = K x stays in X_f, its command within bounds."""
    record = json.loads(EXPORT.read_text())
    terminal = record["terminal_set"]
    p, level = np.array(terminal["set"]["P"]), terminal["set"]["level"]
    gain = np.array(terminal["gain"])
    nominal = _flow(load_plant_params(PLANT_FILE), 1.0, 1.0)
    rng = np.random.default_rng(4)
    for x in _boundary_or_inside(rng, p, level, 60):
        command = gain @ x
        assert abs(command) <= terminal["input_limit_nm"]
        x_next = np.r_[nominal(x[:3], x[3], command), command]
        assert x_next @ p @ x_next <= terminal["contraction"] ** 2 * (x @ p @ x) * (1 + 1e-9)


def test_an_operation_without_an_interval_rule_is_refused_by_name():
    x = ca.SX.sym("x")
    with pytest.raises(NotImplementedError, match="no interval rule"):
        enclose(ca.Function("f", [x], [ca.exp(x)]), [[[0.0]]], [[[1.0]]])


def test_the_nominal_mass_bound_holds_and_shrinks_with_the_nominal_box(proof):
    """|G_σ(z, v_prev, v) − G_1(z, v_prev, v)| ≤ nominal_mass_bound, entrywise, with CVODES for
    G, at the corners of a nominal box a quarter of the proof's and inside it, at the mass box's
    corners; the samples come near the bound (it is not slack), and the bound over the quarter
    box is about a quarter of the bound over the whole one (the mismatch vanishes upright)."""
    plant, _, _, _, enc = proof
    quarter = replace(BOX, theta1_rad=BOX.theta1_rad / 4, dtheta0_rad_s=BOX.dtheta0_rad_s / 4,
                      dtheta1_rad_s=BOX.dtheta1_rad_s / 4, input_nm=BOX.input_nm / 4)
    small, whole = enclosures_of(plant, [quarter, BOX], (2,) * 7, TS, DELAY)
    bound = nominal_mass_bound(small)
    nominal = _flow(plant, 1.0, 1.0)
    rng = np.random.default_rng(5)
    worst = np.zeros(3)
    for sigma in [(0.9, 0.9), (0.9, 1.1), (1.1, 0.9), (1.1, 1.1)]:
        true = _flow(plant, *sigma)
        for k in range(12):
            pick = (lambda n: rng.choice([-1.0, 1.0], n)) if k % 2 == 0 else \
                (lambda n: rng.uniform(-1, 1, n))
            z = pick(3) * quarter.state_half()
            v_prev, v = pick(2) * quarter.input_nm
            mismatch = np.abs(true(z, v_prev, v) - nominal(z, v_prev, v))
            assert (mismatch <= bound).all(), (sigma, z, v_prev, v, mismatch, bound)
            worst = np.maximum(worst, mismatch / bound)
    assert worst[1:].max() > 0.5, worst
    ratio = bound / nominal_mass_bound(whole)
    assert (ratio > 0.2).all() and (ratio < 0.3).all(), ratio


def test_the_applied_laws_frozen_loop_is_the_one_cvodes_gives():
    """frozen_spectral_radius at its worst point, rebuilt from finite differences of the one-
    sample flow integrated by CVODES (θ0 included, the previous command for DELAY): the same
    closed loop, so the same spectral radius. The exported bounds for the T-NMPC's law, as
    README.md and docs/design.md state them: above 0.99 on the study's box, above 1 over the
    region it is in charge of."""
    plant = load_plant_params(PLANT_FILE)
    gain = np.array([1.8, 40.0, 2.0, 7.8])            # the T-NMPC's upright gain, rounded
    radius, xi = frozen_spectral_radius(plant, BOX, (2,) * 7, TS, DELAY, lambda _: gain)
    flow = _full_flow(plant, xi[5], xi[6])
    base = np.r_[0.0, xi[:3]]
    h = 1e-6
    columns = []
    for k in range(6):          # θ0, θ1, θ̇0, θ̇1, the command before and after the delay
        d = np.zeros(6)
        d[k] = h
        plus = flow(base + d[:4], xi[3] + d[4], xi[4] + d[5])
        minus = flow(base - d[:4], xi[3] - d[4], xi[4] - d[5])
        columns.append((plus - minus) / (2 * h))
    j = np.array(columns).T                       # 4 × 6
    m = np.zeros((5, 5))
    m[:4, :4] = j[:, :4] + j[:, 5:6] * gain[None, :]
    m[:4, 4] = j[:, 4]
    m[4, :4] = gain
    assert abs(np.abs(np.linalg.eigvals(m)).max() - radius) < 1e-6
    bounds = json.loads(EXPORT.read_text())["applied_law_lower_bounds"]
    assert bounds["box"]["largest_frozen_spectral_radius"] > 0.99
    assert bounds["in_charge_region"]["largest_frozen_spectral_radius"] > 1.0
