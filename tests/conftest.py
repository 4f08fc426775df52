"""Shared fixtures: every ROS graph a test makes runs on localhost discovery, its own domain."""
from __future__ import annotations

import os

import pytest

from interfaces.ros_env import (
    claim_private_domain,
    clear_dead_shm_ports,
    configure_environment,
)

configure_environment()
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"


@pytest.fixture(scope="session")
def plant_params():
    from interfaces.plant_params import load_plant_params

    return load_plant_params()


@pytest.fixture
def ros_domain() -> int:
    """A private domain id, claimed on this machine for the test (interfaces.ros_env)."""
    claim = claim_private_domain()
    yield claim.domain_id
    claim.release()


@pytest.fixture
def ros_context(ros_domain):
    """A fresh rclpy context on a private ROS_DOMAIN_ID, shut down after the test."""
    import rclpy

    clear_dead_shm_ports()
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=ros_domain)
    yield context
    if context.ok():
        rclpy.shutdown(context=context)


TIERS = ("unit", "studies", "graph", "system")


def pytest_collection_modifyitems(config, items):
    """Each test's tier is the folder it is in (tests/unit, tests/studies, tests/graph,
    tests/system), as a marker: ``pytest -m unit`` selects one."""
    from pathlib import Path

    here = Path(__file__).parent
    for item in items:
        tier = Path(item.fspath).resolve().relative_to(here).parts[0]
        if tier not in TIERS:
            raise pytest.UsageError(f"{item.nodeid}: a test belongs in one of tests/{TIERS}")
        item.add_marker(getattr(pytest.mark, tier))
