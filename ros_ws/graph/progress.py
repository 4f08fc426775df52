"""Progress of a long command: redrawn in place on a terminal, a plain line per step elsewhere
(CI and container logs get no carriage returns)."""
from __future__ import annotations

import sys


def show(text: str, last: bool = False) -> None:
    if sys.stderr.isatty():
        sys.stderr.write(f"\r  {text}" + ("\n" if last else ""))
    else:
        sys.stderr.write(f"  {text}\n")
    sys.stderr.flush()
