"""The processes of one run: one per node, each with its log, started, killed, restarted and
stopped on request, and sampled from /proc (memory, CPU, scheduling)."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from interfaces.ros_env import (
    KILL_AT_ENV,
    claim_private_domain,
    clear_dead_shm_ports,
    configure_environment,
)
from interfaces.scheduling import set_normal
from ros_ws.graph.network import Network
from ros_ws.graph.scenario import Scenario

RECORDER_NICENESS = 10        # the loop's nodes come first; the recorder catches up from its queues
STOP_TIMEOUT_S = 15.0


class Graph:
    """The node processes of one run, started with ``furuta node NAME --ros-args
    --params-file <params>`` in the environment of ``network`` on a private domain."""

    def __init__(self, scenario: Scenario, out_dir: Path, realtime: bool,
                 env: dict | None = None, network: Network = Network(),
                 realtime_priority: int = 0) -> None:
        self.scenario = scenario
        self.realtime_priority = realtime_priority if realtime else 0
        self.out_dir = out_dir
        self.bag_dir = out_dir / "bag"
        self.realtime = realtime
        self.network = network
        self.env = network.apply(configure_environment(dict(env or os.environ)))
        self._claim = None
        if not self.env.get("ROS_DOMAIN_ID", "").strip():   # unset or empty (ROS: unset): a
            # private one, claimed while the graph runs
            self._claim = claim_private_domain()
            self.env["ROS_DOMAIN_ID"] = str(self._claim.domain_id)
        self.env["PYTHONUNBUFFERED"] = "1"
        self.procs: dict[str, subprocess.Popen] = {}
        self.logs: dict[str, object] = {}
        self.killed: set[str] = set()          # killed on purpose (a fault), not restarted yet
        self.self_kills: dict[str, list[float]] = {}   # lockstep: node -> the clocks it
        #                                               SIGKILLs itself at, in order
        self.fault_log: list[str] = []
        self.params_file: Path | None = None

    @property
    def node_names(self) -> list[str]:
        return self.scenario.nodes

    def start(self, params_file: Path, self_kills: dict[str, list[float]] | None = None
              ) -> None:
        """``self_kills``: nodes that SIGKILL themselves at these simulated times (lockstep kill
        faults, exact to the period; interfaces.ros.node.arm_self_kill), each process armed
        with the next one."""
        self.params_file = params_file
        self.self_kills = {name: list(times) for name, times in (self_kills or {}).items()}
        (self.out_dir / "logs").mkdir(exist_ok=True)
        clear_dead_shm_ports()          # dead participants' leftovers (an empty port would
        #                                 keep the node that takes it from ever coming up)
        for name in self.node_names:
            self._spawn(name, f"{name}.log", self._armed(name))

    def _armed(self, name: str) -> dict | None:
        times = self.self_kills.get(name)
        return {KILL_AT_ENV: repr(times[0])} if times else None

    def reap_self_kills(self) -> None:
        """Note the nodes that killed themselves on their clock (as the fault asked)."""
        for name, times in self.self_kills.items():
            if not times or name in self.killed:
                continue
            code = self.procs[name].poll()
            if code is not None and code == -signal.SIGKILL:
                at = times.pop(0)
                self.killed.add(name)
                self.fault_log.append(f"t = {at:.2f} s: killed '{name}' (SIGKILL, at its own "
                                      "clock)")

    def _spawn(self, name: str, log_name: str, extra_env: dict | None = None) -> None:
        furuta = str(Path(sys.executable).parent / "furuta")
        log = open(self.out_dir / "logs" / log_name, "w")
        self.logs[log_name] = log
        nice = RECORDER_NICENESS if name == "recorder" else 0
        prefix = list(self.network.node_prefix.get(name, []))
        self.procs[name] = subprocess.Popen(
            prefix + [furuta, "node", name, "--ros-args", "--params-file", str(self.params_file)],
            env=dict(self.env, **(extra_env or {})), stdout=log, stderr=subprocess.STDOUT,
            start_new_session=True,
            preexec_fn=(lambda: os.nice(nice)) if nice else None)

    def kill(self, name: str, sim_s: float) -> None:
        """A fault: SIGKILL the node (its exit is then expected). A SCHED_FIFO node is first
        set to normal priority: the kernel tears a killed process down in its own context, at
        its priority, and at the loop's that competes with the nodes that must answer for it
        (the fault is the node's death, not its teardown). In real time ``sim_s`` is the
        launcher's view of the clock, which lags the plant's (the launcher is at normal
        priority beside the loop's)."""
        self.killed.add(name)
        if self.realtime_priority:
            set_normal(self.procs[name].pid)
        self.procs[name].kill()
        self.procs[name].wait()
        self.fault_log.append(f"t = {sim_s:.2f} s: killed '{name}' (SIGKILL)")

    def restart(self, name: str, sim_s: float) -> None:
        self.reap_self_kills()
        if name not in self.killed and self.procs[name].poll() is None:
            times = self.self_kills.get(name) or []    # its own kill has not come: make it now
            while times and times[0] <= sim_s:
                times.pop(0)
            self.kill(name, sim_s)
        self.killed.discard(name)
        count = sum(1 for k in self.logs if k.startswith(f"{name}."))
        self._spawn(name, f"{name}.{count + 1}.log", self._armed(name))
        self.fault_log.append(f"t = {sim_s:.2f} s: restarted '{name}'")

    def exited(self) -> list[str]:
        """Nodes whose process has ended, for whatever reason."""
        return [n for n, p in self.procs.items() if p.poll() is not None]

    def dead(self) -> list[str]:
        """Nodes that died unasked while the plant runs."""
        return [n for n in self.exited() if n != "plant" and n not in self.killed]

    def memory_mb(self) -> dict[str, float]:
        """Resident memory of each live node process (MB, from /proc)."""
        out = {}
        for name, proc in self.procs.items():
            try:
                for line in Path(f"/proc/{proc.pid}/status").read_text().splitlines():
                    if line.startswith("VmRSS:"):
                        out[name] = int(line.split()[1]) / 1024.0
            except (OSError, ValueError):
                continue
        return out

    def scheduling(self) -> dict[str, str]:
        """How each live node's threads are scheduled (interfaces.scheduling)."""
        from interfaces.scheduling import describe

        return {name: describe(proc.pid) for name, proc in self.procs.items()
                if proc.poll() is None}

    def cpu_seconds(self) -> dict[str, float]:
        """User + system CPU time of each live node process so far (from /proc)."""
        tick = os.sysconf("SC_CLK_TCK")
        out = {}
        for name, proc in self.procs.items():
            try:
                fields = Path(f"/proc/{proc.pid}/stat").read_text().rsplit(")", 1)[1].split()
                out[name] = (int(fields[11]) + int(fields[12])) / tick
            except (OSError, IndexError, ValueError):
                continue
        return out

    def stop(self) -> dict[str, int]:
        """SIGINT to every live node but the recorder, then, once they are gone, to the
        recorder (the writers flush into a reader that is still there, and the recorder then
        drains what it holds); SIGKILL to any still alive after STOP_TIMEOUT_S; the exit
        codes."""
        last = [n for n in self.procs if n.split(".")[0] == "recorder"]
        for group in ([n for n in self.procs if n not in last], last):
            for name in group:
                if self.procs[name].poll() is None:
                    self.procs[name].send_signal(signal.SIGINT)
            deadline = time.monotonic() + STOP_TIMEOUT_S
            for name in group:
                proc = self.procs[name]
                try:
                    proc.wait(timeout=max(0.1, deadline - time.monotonic()))
                except subprocess.TimeoutExpired:
                    proc.kill()
                    proc.wait()
        for log in self.logs.values():
            log.close()
        if self._claim is not None:
            self._claim.release()
        return {n: p.returncode for n, p in self.procs.items()}

    def last_log_line(self, name: str, containing: str = "") -> str:
        """The node's (latest process's) last log line, or its last one containing a text."""
        path = Path(self.logs[max((k for k in self.logs if k.split(".")[0] == name),
                                  key=len)].name)
        lines = [line for line in path.read_text(errors="replace").splitlines()
                 if line.strip() and containing in line]
        return lines[-1] if lines else "(no output)"
