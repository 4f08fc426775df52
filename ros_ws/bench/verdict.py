"""How every benchmark ends: the missed targets, or that all were met; the exit code."""
from __future__ import annotations


def verdict(failures: list[str]) -> int:
    if failures:
        print("MISSED: " + "; ".join(failures))
        return 1
    print("all targets met")
    return 0
