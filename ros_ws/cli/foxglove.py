"""``furuta foxglove``: the graph's topics served live to Foxglove (WebSocket)."""
from __future__ import annotations

import argparse

from ros_ws.cli.common import add_plant, rig


def foxglove(args: argparse.Namespace) -> int:
    from ros_ws.bag.foxglove import main

    return main(args.host, args.port, str(rig(args)))


def register(parser: argparse.ArgumentParser) -> None:
    from ros_ws.bag.foxglove import DEFAULT_HOST, DEFAULT_PORT

    parser.add_argument("--port", type=int, default=DEFAULT_PORT,
                        help=f"TCP port (default {DEFAULT_PORT}; 0: any)")
    parser.add_argument("--host", default=DEFAULT_HOST,
                        help=f"address to bind (default {DEFAULT_HOST}: this machine only)")
    add_plant(parser)
    parser.set_defaults(func=foxglove)
