"""A recorder held still (SIGSTOP) while a run's later nodes come up: a niced recorder on a busy
machine, taken to the extreme. The launcher must not start the plant before every writer has
matched the recorder's readers, whatever else reads the topics."""
from __future__ import annotations

import os
import signal
import threading
import time
from pathlib import Path

from interfaces.ros import contract as c

HOLD_S = 10.0     # wall: the held recorder's stop, longer than the later nodes take to come up


def recorder_pid(out_dir: Path) -> int:
    """The pid of the run's recorder process (its command line names the run's params file)."""
    for entry in Path("/proc").iterdir():
        try:
            cmdline = (entry / "cmdline").read_bytes()
        except OSError:
            continue
        if b"node\0recorder\0" in cmdline and str(out_dir).encode() in cmdline:
            return int(entry.name)
    raise LookupError(f"no recorder process for {out_dir}")


def gated(flag: Path) -> list[str]:
    """A node prefix (Network.node_prefix): the node starts once ``flag`` exists."""
    return ["sh", "-c", 'while [ ! -e "$0" ]; do sleep 0.05; done; exec "$@"', str(flag)]


def recorder_reads(node, topics) -> bool:
    """Does the graph, as ``node`` sees it, show the recorder's reader of every topic (by the
    reader's node name: another reader of the topic does not count)?"""
    return all(any(info.node_name == "recorder"
                   for info in node.get_subscriptions_info_by_topic(c.absolute_name(t)))
               for t in topics)


def hold_recorder(out_dir: Path, probes: list, flag: Path, held: list) -> None:
    """Once the launcher's graph view holds the recorder's readers (held before that, the
    recorder would keep the graph from looking complete), SIGSTOP the recorder, let the later
    nodes start (``flag``) and SIGCONT it HOLD_S later: they come up while the recorder does
    no discovery."""
    # among the recorder's readers, supervisor/events is its last made
    topics = (c.TNMPC_TORQUE, c.TNMPC_DECOMPOSITION, c.TNMPC_REFERENCE, c.SUPERVISOR_EVENTS)
    try:
        deadline = time.monotonic() + 120.0
        while time.monotonic() < deadline and not (probes and recorder_reads(probes[0].node,
                                                                             topics)):
            time.sleep(0.01)
        pid = recorder_pid(out_dir)
        os.kill(pid, signal.SIGSTOP)
        held.append(pid)
        try:
            flag.touch()
            time.sleep(HOLD_S)
        finally:
            os.kill(pid, signal.SIGCONT)
    finally:
        flag.touch()


def run_with_recorder_held(scenario, out_dir: Path, later_nodes: tuple[str, ...], monkeypatch,
                           **run_args):
    """Run ``scenario`` with ``later_nodes`` started only once the recorder is held still
    (hold_recorder); the launcher's result, and whether the recorder was held."""
    from ros_ws.graph import run, session
    from ros_ws.graph.network import Network

    probes: list = []

    class WatchedProbe(session.Probe):
        def __init__(self, *args, **kwargs) -> None:
            super().__init__(*args, **kwargs)
            probes.append(self)

    monkeypatch.setattr(session, "Probe", WatchedProbe)
    flag, held = out_dir.parent / f"{out_dir.name}_later_nodes_start", []
    network = Network(node_prefix={n: gated(flag) for n in later_nodes})
    holder = threading.Thread(target=hold_recorder, args=(out_dir, probes, flag, held),
                              daemon=True)
    holder.start()
    try:
        result = run(scenario, out_dir, progress=False, network=network, **run_args)
    finally:
        flag.touch()
        holder.join()
    return result, bool(held)
