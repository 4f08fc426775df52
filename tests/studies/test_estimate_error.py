"""`furuta study estimate-error`'s measurement: |estimate − truth| per state from a bag, split
by whether a stabiliser is in charge (the supervisor's events), and the box rounded up to
1, 2 or 5 × 10^k. A bag written here with known errors, no graph."""
from __future__ import annotations

import math

import numpy as np
import pytest
from rclpy.serialization import serialize_message

from interfaces import wire
from interfaces.ros import contract as c
from interfaces.ros.node import diagnostics
from ros_ws.bag.qos import profile_yaml
from ros_ws.bag.writer import BagWriter
from ros_ws.studies.estimate_error import ceil_125, estimate_errors

PERIOD_NS = 10_000_000


@pytest.mark.parametrize("value, box", [(0.0013, 0.002), (0.002, 0.002), (0.0006, 0.001),
                                        (0.021, 0.05), (0.11, 0.2), (7.0, 10.0), (1.0, 1.0)])
def test_the_box_is_the_error_rounded_up_to_1_2_or_5(value, box):
    assert ceil_125(value) == box


def test_errors_come_per_state_and_split_by_who_is_in_charge(tmp_path):
    """Truth a swing; the estimate off by a known amount per state, more before the catch
    (at 1 s) than after; θ1 across ±π where it must be wrapped."""
    writer = BagWriter(tmp_path / "bag")
    for topic in (c.ESTIMATE, c.TRUE_STATE, c.SUPERVISOR_EVENTS):
        writer.add_topic(c.absolute_name(topic), c.type_name(topic.type),
                         profile_yaml(topic.qos))
    before, after = np.array([0.004, 0.003, 0.2, 0.3]), np.array([0.001, 0.0005, 0.02, 0.03])
    for k in range(200):
        ns, t = k * PERIOD_NS, k * PERIOD_NS / 1e9
        z = np.array([0.1 * t, math.pi - 1e-4 if k % 2 else -math.pi + 1e-4, 1.0, -2.0])
        off = (before if t < 1.0 else after) * (1 if k % 3 else -1)
        shown = z + off
        shown[1] = math.atan2(math.sin(shown[1]), math.cos(shown[1]))   # wrapped to ±π
        for topic, state in ((c.ESTIMATE, shown), (c.TRUE_STATE, z)):
            writer.write(c.absolute_name(topic), wire.encode_joint_state(
                ns, state[:2], state[2:], (0.0, 0.0), c.JOINT_NAMES, c.BASE_FRAME), ns, k + 1)
        if k == 100:
            event = diagnostics(ns, "supervisor", {"mode": "stabilize", "reason": "caught"})
            writer.write(c.absolute_name(c.SUPERVISOR_EVENTS), serialize_message(event), ns, 1)
    writer.close()
    t, err, in_charge = estimate_errors(tmp_path / "bag")
    assert len(t) == 200 and in_charge.tolist() == [k >= 100 for k in range(200)]
    np.testing.assert_allclose(err[~in_charge].max(axis=0), before, rtol=1e-6)
    np.testing.assert_allclose(err[in_charge].max(axis=0), after, rtol=1e-6)
