"""The launcher behind ``furuta run``: every node its own process, on a private domain.

* ``preflight``: every configuration file loaded before any node starts; a node's start-up
  error traced to the file that set the parameter it names;
* ``processes``: the node processes, their logs, kills and restarts, /proc sampling;
* ``probe``: the launcher's own node, which waits for the graph of the contract's node table,
  starts the plant and follows simulated time;
* ``network``: the discovery policy (this host and a private domain unless asked);
* ``artifacts``: what a run leaves beside its bag;
* ``session``: ``run()``, one scenario end to end.
"""
from ros_ws.graph.network import Network
from ros_ws.graph.probe import LaunchError
from ros_ws.graph.processes import Graph
from ros_ws.graph.session import REALTIME_PRIORITY, RunResult, run

__all__ = ["Graph", "LaunchError", "Network", "REALTIME_PRIORITY", "RunResult", "run"]
