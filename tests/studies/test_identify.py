"""`furuta identify` refuses, in one line that says what is missing, a bag it cannot fit: one
without the commands, one too short, one without excitation (a balanced run: no free swing,
a command that barely varies). Bags written here, no graph."""
from __future__ import annotations

import math

import numpy as np
import pytest

from interfaces import wire
from interfaces.paths import RIG_DIR
from interfaces.ros import contract as c
from ros_ws.bag.qos import profile_yaml
from ros_ws.bag.writer import BagWriter

QUBE_FILE = RIG_DIR / "qube_servo2.yaml"
PERIOD_NS = 10_000_000


def write_bag(path, theta1, commands=True, theta0=None):
    """A bag of encoder joint states (θ1 as given, θ0 still unless given) and, with
    ``commands``, the commands stamped as them (a slow 1 Hz sine of 1 % of the QUBE's limit)."""
    writer = BagWriter(path)
    topics = [c.JOINT_STATES] + ([c.COMMAND] if commands else [])
    for topic in topics:
        writer.add_topic(c.absolute_name(topic), c.type_name(topic.type),
                         profile_yaml(topic.qos))
    theta0 = np.zeros(len(theta1)) if theta0 is None else theta0
    for k, (a, b) in enumerate(zip(theta0, theta1)):
        ns = k * PERIOD_NS
        writer.write(c.absolute_name(c.JOINT_STATES), wire.encode_joint_state(
            ns, (a, b), (0.0, 0.0), (0.0, 0.0), c.JOINT_NAMES, c.BASE_FRAME), ns, k + 1)
        if commands:
            u = 0.0005 * math.sin(2 * math.pi * k * PERIOD_NS / 1e9)
            writer.write(c.absolute_name(c.COMMAND), wire.encode_joint_state(
                ns, (), (), (u,), (c.ARM_JOINT_NAME,), c.BASE_FRAME), ns, k + 1)
    writer.close()
    return path


def identify(tmp_path, bag, capsys) -> tuple[int, str, str]:
    """`furuta identify BAG --plant qube_servo2 --out ...`: (exit code, stdout, stderr)."""
    from ros_ws.cli import main

    code = main(["identify", str(bag), "--plant", str(QUBE_FILE),
                 "--out", str(tmp_path / "fit.yaml")])
    out = capsys.readouterr()
    return code, out.out, out.err


def refused(done: tuple[int, str, str]) -> str:
    code, out, err = done
    lines = err.strip().splitlines()
    assert code == 1 and len(lines) == 1 and not out, out + err
    assert lines[0].startswith("furuta identify: ")
    return lines[0]


def swinging(seconds: float) -> np.ndarray:
    t = np.arange(int(seconds * 100)) / 100.0
    return math.pi + 0.5 * np.cos(10.7 * t) * np.exp(-0.2 * t)      # a decaying free swing


def test_a_bag_without_the_commands_is_refused_in_one_line(tmp_path, capsys):
    line = refused(identify(tmp_path, write_bag(tmp_path / "bag", swinging(10.0), False),
                            capsys))
    assert "no /plant/torque_command (commands)" in line and "needs both" in line
    assert not (tmp_path / "fit.yaml").exists()


def test_a_bag_too_short_to_fit_is_refused_in_one_line(tmp_path, capsys):
    line = refused(identify(tmp_path, write_bag(tmp_path / "bag", swinging(3.0)), capsys))
    assert "too short" in line and "identify needs 3 s to fit" in line


@pytest.mark.parametrize("which", ["balanced", "swing without a varying command"])
def test_a_bag_without_excitation_is_refused_saying_what_is_missing(tmp_path, which,
                                                                  capsys):
    rng = np.random.default_rng(0)
    if which == "balanced":      # the bar held up within a few counts, the arm still
        theta1 = 0.003 * rng.standard_normal(1000)
    else:
        theta1 = swinging(10.0)
    bag = write_bag(tmp_path / "bag", theta1)
    line = refused(identify(tmp_path, bag, capsys))
    assert "no excitation to fit" in line and "furuta run identify" in line
    assert "no varying command" in line          # 1 % of the swing-up limit: 5 % needed
    assert ("no free swing" in line) == (which == "balanced")
