"""The ``furuta`` command."""
from ros_ws.cli.legacy import build_parser, main

__all__ = ["build_parser", "main"]
