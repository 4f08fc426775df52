"""Every graph run of this tier is checked after its test: a node whose own exit hung (the
launcher writes it to the run's faults.log) fails the test, even when the run's data is
complete."""
from __future__ import annotations

import pytest

from support.teardown import hung_teardowns


@pytest.fixture(autouse=True)
def no_hung_teardown(tmp_path):
    yield
    hung = hung_teardowns(tmp_path)
    assert not hung, "a node's teardown hung: " + "; ".join(hung)
