"""No fixed quadratic metric contracts every linearisation of the T-NMPC's in-charge region
(control_nodes.certificate_limit): the committed certificates, re-checked on Jacobians computed
afresh from the model, and the check shown to refuse what it must refuse."""
from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from control_nodes.certificate_limit import (
    PROVEN_MARGIN,
    Certificate,
    JacobianGrid,
    Jacobians,
    best_rates,
    certificate_of_record,
    coordinates_scale,
    find_certificate,
    find_metric,
    gain_rates,
    jacobians,
    jacobians_at,
    metric_margin,
    null_bases,
    rate_bracket,
    scaled_pendulum,
    single_gain,
    single_gain_rate,
    verify,
)
from control_nodes.tnmpc import CertifiedRegion, load_tnmpc_config
from interfaces.plant_model import casadi_rk4
from ros_ws.cli import main
from support import ROOT

CERTIFICATE_DIR = ROOT / "docs" / "certificate"
COMMITTED = ("obstruction-full.json", "obstruction-full-arm-angle.json",
             "obstruction-nominal.json", "obstruction-nominal-arm-angle.json")
TS = 0.01
UPRIGHT = JacobianGrid(0.0, 0.0, 0.0, 0.0, 0.0, (1, 1, 1, 1))


def load(name: str) -> tuple[dict, Certificate]:
    record = json.loads((CERTIFICATE_DIR / name).read_text())
    return record, certificate_of_record(record)


def without_heaviest(cert: Certificate) -> Certificate:
    """The certificate without the point of largest tr M_i: the others admit a metric."""
    heaviest = int(np.argmax(np.trace(cert.m, axis1=1, axis2=2)))
    rest = [k for k in range(len(cert.indices)) if k != heaviest]
    return replace(cert, indices=tuple(cert.indices[k] for k in rest), m=cert.m[rest])


@pytest.fixture(scope="module")
def full(plant_params):
    """The full region's certificate on the reduced error, and its grid's Jacobians afresh."""
    record, cert = load("obstruction-full.json")
    return cert, jacobians(plant_params, cert.grid, cert.sample_time_s, cert.arm_angle,
                           cert.substeps)


@pytest.mark.parametrize("name", COMMITTED)
def test_a_committed_certificate_holds_on_jacobians_computed_afresh(name, plant_params):
    """Neither the Jacobians nor S come from the file: the model gives (A_i, B_i) again, the
    check its own null-space bases and Z_i; and with twice the RK4 substeps (closer to the
    exact flow) it holds too."""
    record, cert = load(name)
    for substeps in (cert.substeps, 2 * cert.substeps):
        jac = jacobians(plant_params, cert.grid, cert.sample_time_s, cert.arm_angle, substeps)
        assert len(jac) == len(cert.grid.points())
        assert verify(jac, cert, cert.rho) > PROVEN_MARGIN
    assert record["margin"] > 1e-5 and len(cert.indices) <= 10


def test_the_certificates_cover_what_the_design_states(plant_params):
    """1.18 on the reduced error and 0.99 with theta0, on 2000 Jacobians at ±10 % mass and
    inertia and on 500 at the nominal pendulum; the box is the region the T-NMPC is in charge
    of (a subset of it is all the proof needs), at its sample time."""
    config = load_tnmpc_config(plant_params)
    region = CertifiedRegion.of(config)
    stated = {"obstruction-full.json": (1.18, False, 2000),
              "obstruction-full-arm-angle.json": (0.99, True, 2000),
              "obstruction-nominal.json": (1.18, False, 500),
              "obstruction-nominal-arm-angle.json": (0.99, True, 500)}
    for name, (rho, arm_angle, count) in stated.items():
        record, cert = load(name)
        assert (cert.rho, cert.arm_angle, len(cert.grid.points())) == (rho, arm_angle, count)
        assert cert.sample_time_s == config.nmpc.sample_time_s
        g = cert.grid
        assert g.theta1_max_rad <= region.theta1_abs_rad[1]
        assert g.dtheta0_max_rad_s <= region.dtheta0_abs_rad_s[1]
        assert g.dtheta1_max_rad_s <= region.dtheta1_abs_rad_s[1]
        assert g.torque_max_nm <= config.torque_limit_nm
        assert record["jacobians"]["plant"] == plant_params.name
    nominal = load("obstruction-nominal.json")[1].grid
    assert nominal.mass_inertia_spread == 0.0        # inside the T-NMPC's own mass box
    assert region.mass_scale[0] <= 1.0 <= region.mass_scale[1]


def test_a_rate_where_a_metric_exists_is_refused(full):
    """At rho = 1.19 a metric with gains exists on the same 2000 Jacobians (found, and its
    gains' rates computed), so no certificate can hold there: the check must say no."""
    cert, jac = full
    w = find_metric(jac, 1.19)
    assert w is not None and metric_margin(jac, w, 1.19) > 0.0
    assert best_rates(jac, w).max() <= 1.19
    assert verify(jac, cert, 1.19) <= 0.0
    assert verify(jac, cert, cert.rho) > PROVEN_MARGIN


def test_a_negated_or_a_thinned_certificate_is_refused(full, plant_params):
    cert, jac = full
    assert verify(jac, replace(cert, m=-cert.m), cert.rho) <= 0.0
    assert verify(jac, replace(cert, m=0.0 * cert.m), cert.rho) == -np.inf
    thinned = without_heaviest(cert)
    # the points left admit a metric at rho, so the check must refuse them
    assert find_metric(jac.take(thinned.indices), cert.rho) is not None
    assert verify(jac, thinned, cert.rho) <= 0.0
    # the same M_i against the upright Jacobian, where a metric exists at rho
    up = jacobians(plant_params, UPRIGHT, TS)
    assert find_metric(up, cert.rho) is not None
    tiled = Jacobians(np.repeat(up.a, len(jac), axis=0), np.repeat(up.b, len(jac), axis=0))
    assert verify(tiled, cert, cert.rho) <= 0.0


def test_an_indefinite_z_is_not_a_certificate(full):
    """S is linear in the Z_i: on points that admit a metric, indefinite Z_i can still make S
    positive definite (solved for S = I here); the check keeps only their positive
    semidefinite part and refuses them."""
    cert, jac = full
    rho = cert.rho
    points = without_heaviest(cert).indices
    sub = jac.take(points)
    assert find_metric(sub, rho) is not None
    n = null_bases(sub.b)
    basis = [np.array([[1.0, 0.0], [0.0, 0.0]]), np.array([[0.0, 1.0], [1.0, 0.0]]),
             np.array([[0.0, 0.0], [0.0, 1.0]])]
    columns = [(a.T @ ni @ e @ ni.T @ a - rho**2 * ni @ e @ ni.T).ravel()
               for a, ni in zip(sub.a, n) for e in basis]
    c, *_ = np.linalg.lstsq(np.array(columns).T, np.eye(3).ravel(), rcond=None)
    z = [sum(ck * e for ck, e in zip(c[3 * i:3 * i + 3], basis)) for i in range(len(points))]
    m = np.array([ni @ zi @ ni.T for ni, zi in zip(n, z)])
    s = sum(a.T @ mi @ a - rho**2 * mi for a, mi in zip(sub.a, m))
    assert np.allclose(s, np.eye(3), atol=1e-9)                  # S = I: would pass unclipped
    assert min(np.linalg.eigvalsh(zi).min() for zi in z) < 0.0
    assert verify(jac, replace(cert, indices=points, m=m), rho) <= 0.0


def test_the_search_finds_no_certificate_where_a_metric_exists(plant_params):
    """The positive control: upright at the nominal mass every rate is reachable; at 0.95 a
    metric with gains is found and no certificate."""
    jac = jacobians(plant_params, UPRIGHT, TS)
    assert find_certificate(jac, UPRIGHT, 0.95, TS) is None
    w = find_metric(jac, 0.95)
    assert w is not None and best_rates(jac, w).max() <= 0.95


def test_the_search_brackets_a_small_box(plant_params):
    """Upright at ±10 % mass and inertia (4 Jacobians): excluded at 0.92, a metric at 0.925."""
    grid = replace(UPRIGHT, mass_inertia_spread=0.1)
    jac = jacobians(plant_params, grid, TS)
    cert = find_certificate(jac, grid, 0.92, TS)
    assert cert is not None and verify(jac, cert, 0.92) > PROVEN_MARGIN
    assert find_certificate(jac, grid, 0.925, TS) is None
    w = find_metric(jac, 0.925)
    assert w is not None and best_rates(jac, w).max() <= 0.925


def test_the_bisection_brackets_the_rate_from_both_sides(plant_params):
    grid = replace(UPRIGHT, mass_inertia_spread=0.1)
    bracket = rate_bracket(jacobians(plant_params, grid, TS), grid, TS)
    assert 0.92 <= bracket.excluded_rho < bracket.metric_rho <= 0.922
    assert bracket.certificate is not None and bracket.certificate.rho == bracket.excluded_rho


def test_the_mirror_points_have_the_same_jacobians(plant_params):
    """f(-z, -u) = -f(z, u): the grid takes theta1 >= 0 only and loses no Jacobian."""
    points = JacobianGrid(0.75, 15.0, 6.0, 10.0, 0.1, (3, 3, 3, 3)).points()
    mirror = points.copy()
    mirror[:, :4] *= -1.0
    for arm_angle in (False, True):
        a, b = (jacobians_at(plant_params, p, TS, arm_angle) for p in (points, mirror))
        assert np.allclose(a.a, b.a, rtol=0.0, atol=1e-12)
        assert np.allclose(a.b, b.b, rtol=0.0, atol=1e-12)


def test_a_file_whose_points_are_not_its_grids_is_refused():
    record, _ = load("obstruction-full.json")
    record["models"][0]["dtheta0_rad_s"] += 1.0
    with pytest.raises(ValueError, match="grid point"):
        certificate_of_record(record)


def test_the_command_writes_a_certificate_that_holds(tmp_path, plant_params, capsys):
    out = tmp_path / "obstruction.json"
    assert main(["model", "obstruction", "--box", "nominal", "--out", str(out)]) == 0
    assert "certificate at rho = 1.18" in capsys.readouterr().out
    cert = certificate_of_record(json.loads(out.read_text()))
    jac = jacobians(plant_params, cert.grid, cert.sample_time_s)
    assert verify(jac, cert, 1.18) > PROVEN_MARGIN
    assert main(["model", "obstruction", "--box", "nominal", "--rho", "1.19", "--out",
                 str(tmp_path / "none.json")]) == 1
    assert "NO CERTIFICATE at rho = 1.19" in capsys.readouterr().out
    assert not (tmp_path / "none.json").exists()


SMALL_BOX = JacobianGrid(0.05, 2.0, 0.5, 1.0, 0.1, (2, 2, 2, 2))   # 64 Jacobians


def test_one_gain_reaches_no_rate_the_proof_excludes_and_none_per_point_gains_do_not(
        plant_params):
    """One gain for every point is a special case of per-point gains: its least rate lies at
    or above the rate a metric with per-point gains reaches, and no (P, K) exists at a rate
    the dual certificate excludes."""
    jac = jacobians(plant_params, SMALL_BOX, TS)
    bracket = rate_bracket(jac, SMALL_BOX, TS)
    rate, p, gain = single_gain_rate(jac)
    assert bracket.excluded_rho < bracket.metric_rho <= rate < 1.0
    assert single_gain(jac, bracket.excluded_rho) is None
    assert gain_rates(jac, p, gain).max() == pytest.approx(rate)


def nonlinear_rates(plant, grid: JacobianGrid, p: np.ndarray, gain: np.ndarray,
                    h: float = 1e-5) -> np.ndarray:
    """||dphi/de||_P per point of the grid, with u = v + K e: central differences of the
    model's one-sample map (40 RK4 steps with u held; the design's Jacobians are automatic
    derivatives through 10), reduced state, certificate coordinates."""
    d = coordinates_scale(False)
    values, vectors = np.linalg.eigh(p)
    root = (vectors * np.sqrt(values)) @ vectors.T
    rates = []
    for point in grid.points():
        step = casadi_rk4(scaled_pendulum(plant, point[4], point[5]), TS, 40)
        z = np.array([0.0, *point[:3]])
        columns = []
        for e in h * np.eye(3):
            e_si = np.concatenate([[0.0], e / d])
            plus = np.array(step(z + e_si, point[3] + gain @ e)).ravel()[1:]
            minus = np.array(step(z - e_si, point[3] - gain @ e)).ravel()[1:]
            columns.append(d * (plus - minus) / (2.0 * h))
        rates.append(np.linalg.norm(root @ np.array(columns).T @ np.linalg.inv(root), 2))
    return np.array(rates)


def test_one_gains_rate_holds_for_the_nonlinear_map_at_each_point(plant_params):
    """The oracle is the model's one-sample map differenced, not the design's Jacobians: at
    every point of the box the linearised error map under the one gain contracts by the rate
    found, and the same gain 2 % larger does not (the check sees a change that small)."""
    jac = jacobians(plant_params, SMALL_BOX, TS)
    rate, p, gain = single_gain_rate(jac)
    assert nonlinear_rates(plant_params, SMALL_BOX, p, gain).max() <= rate + 1e-6
    assert nonlinear_rates(plant_params, SMALL_BOX, p, 1.02 * gain).max() > rate + 1e-5


def test_a_metric_that_is_not_positive_definite_is_refused(plant_params):
    jac = jacobians(plant_params, UPRIGHT, TS)
    _, p, gain = single_gain_rate(jac)
    with pytest.raises(ValueError, match="not positive definite"):
        gain_rates(jac, -p, gain)
