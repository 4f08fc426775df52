"""A node whose own exit hung: the launcher writes it to its run's faults.log."""
from __future__ import annotations

from pathlib import Path

from ros_ws.graph.session import TEARDOWN_HUNG


def hung_teardowns(folder: Path) -> list[str]:
    """faults.log lines of every run below ``folder`` that record a hung teardown."""
    return [f"{log.parent.name}: {line}" for log in sorted(Path(folder).rglob("faults.log"))
            for line in log.read_text().splitlines() if line.startswith(TEARDOWN_HUNG)]
