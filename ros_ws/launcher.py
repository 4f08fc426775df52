"""The launcher behind ``furuta run``: every node its own process, on a private domain.

Loads every configuration file first (a bad one stops the run before any node starts), starts
the nodes with ``--ros-args --params-file <run>/params.yaml`` and a log file each, waits until
the graph is connected, starts the plant, shows progress (simulated time / total), kills and
restarts nodes at the scenario's fault times, samples each node's memory and CPU, stops
everything on completion, Ctrl-C or SIGTERM, and names any node that died unasked.
"""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path

from interfaces import contract as c
from interfaces.config import REPO_ROOT, ConfigError
from interfaces.ros_env import configure_environment, private_domain_id
from ros_ws.scenario import Scenario, run_parameters, write_parameters

RECORDER_NICENESS = 10        # the loop's nodes come first; the recorder catches up from its queues
REALTIME_PRIORITY = 20        # real-time runs: the loop's nodes at SCHED_FIFO (0: normal priority)
CONNECT_TIMEOUT_S = 180.0     # the first start compiles the T-NMPC (tens of seconds)
STOP_TIMEOUT_S = 15.0
DISCOVERY_SETTLE_S = 2.0      # the graph view is complete before every writer knows its readers
MEMORY_SAMPLE_S = 5.0         # wall clock between samples of each node's resident memory


class LaunchError(RuntimeError):
    """The graph could not run; the message says which node and why."""


@dataclass
class RunResult:
    out_dir: Path
    bag_dir: Path
    wall_s: float
    exit_codes: dict[str, int] = field(default_factory=dict)
    failed: list[str] = field(default_factory=list)


def default_out_dir(scenario: Scenario) -> Path:
    stamp = datetime.now(timezone.utc).strftime("%Y%m%dT%H%M%SZ")
    return REPO_ROOT / "bags" / f"{scenario.name}-{stamp}"


def preflight(params: dict) -> None:
    """Load every configuration file the nodes will read (ConfigError names the file, the key
    and the allowed range), so a bad file stops the run before any node starts."""
    from control_nodes.lmpc import DEFAULT_LMPC_FILE, load_lmpc_design
    from control_nodes.swing_up import DEFAULT_SWING_UP_FILE, load_swing_up_laws
    from control_nodes.tnmpc import DEFAULT_TNMPC_FILE, load_tnmpc_config
    from interfaces.plant_params import DEFAULT_PLANT_FILE, load_plant_params

    files = {"tnmpc": ("tnmpc_file", DEFAULT_TNMPC_FILE, load_tnmpc_config),
             "lmpc": ("lmpc_file", DEFAULT_LMPC_FILE, load_lmpc_design),
             "swing_up": ("swing_up_file", DEFAULT_SWING_UP_FILE, load_swing_up_laws)}
    for name, section in params.items():
        values = section.get("ros__parameters", {})
        plant = load_plant_params(values.get("plant_file", DEFAULT_PLANT_FILE))
        if name in files:
            key, default, loader = files[name]
            loader(plant, values.get(key, default))


def parameter_origin(message: str, scenario: Scenario, node: str) -> str:
    """Where a parameter named in a node's start-up error was set: the scenario or graph.yaml."""
    import re

    from ros_ws.scenario import GRAPH_FILE

    found = re.search(r"parameter '([^']+)'", message)
    if not found:
        return ""
    key = found.group(1)
    if key in scenario.parameters.get(node, {}):
        return f" (set in {scenario.source}, parameters.{node})"
    graph = GRAPH_FILE.read_text() if GRAPH_FILE.is_file() else ""
    return f" (set in {GRAPH_FILE})" if re.search(rf"^\s+{re.escape(key)}:", graph, re.M) else ""


def _expected(scenario: Scenario, realtime: bool) -> list[tuple[str, str, int]]:
    """(kind, topic, count) the graph must show before the plant starts (the /clock readers:
    the estimator's, the supervisor's and the recorder's, and this launcher's for kills)."""
    stab = c.PROPOSALS[scenario.stabilizer].name
    extra = []
    if scenario.fallback:
        backup = c.PROPOSALS[scenario.fallback].name
        extra = [("pub", backup, 1), ("sub", backup, 2), ("sub", c.ESTIMATE.name, 5)]
    clock_readers = 4 if scenario.faults.kills else 3
    return extra + [("sub", c.JOINT_STATES.name, 2), ("sub", c.IMU.name, 2), ("sub", c.RTK.name, 2),
            ("pub", c.ESTIMATE.name, 1), ("sub", c.ESTIMATE.name, 4),
            ("pub", c.SWING_UP_TORQUE.name, 1), ("sub", c.SWING_UP_TORQUE.name, 2),
            ("pub", stab, 1), ("sub", stab, 2),
            ("pub", c.COMMAND.name, 1), ("sub", c.COMMAND.name, 2), ("pub", c.MODE.name, 1),
            ("sub", c.MODE.name, 3), ("sub", c.SUPERVISOR_EVENTS.name, 1),
            ("sub", c.CLOCK.name, clock_readers)]


DISCOVERY_RANGES = ("LOCALHOST", "SUBNET", "SYSTEM_DEFAULT", "OFF")
DISCOVERY_VARIABLES = ("ROS_AUTOMATIC_DISCOVERY_RANGE", "ROS_STATIC_PEERS", "ROS_DOMAIN_ID")


@dataclass(frozen=True)
class Network:
    """Whom the graph may talk to: this host only, on a private domain, unless asked.

    discovery_range and peers become ROS_AUTOMATIC_DISCOVERY_RANGE and ROS_STATIC_PEERS of
    every node (whatever the calling shell had); node_prefix runs a node under a command, e.g.
    {"plant": ["ip", "netns", "exec", "rig"]} for a plant in another network namespace.
    """
    discovery_range: str = "LOCALHOST"
    peers: tuple[str, ...] = ()
    node_prefix: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.discovery_range not in DISCOVERY_RANGES:
            raise ConfigError(f"discovery range {self.discovery_range!r} is not one of "
                              f"{', '.join(DISCOVERY_RANGES)}")

    def apply(self, env: dict) -> dict:
        env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = self.discovery_range
        if self.peers:
            env["ROS_STATIC_PEERS"] = ";".join(self.peers)
        else:
            env.pop("ROS_STATIC_PEERS", None)
        return env


class Graph:
    """The processes of one run."""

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
        self.env.setdefault("ROS_DOMAIN_ID", str(private_domain_id()))
        self.env["PYTHONUNBUFFERED"] = "1"
        self.procs: dict[str, subprocess.Popen] = {}
        self.logs: dict[str, object] = {}
        self.killed: set[str] = set()          # killed on purpose (a fault), not restarted yet
        self.fault_log: list[str] = []
        self._params: Path | None = None

    @property
    def node_names(self) -> list[str]:
        backup = [self.scenario.fallback] if self.scenario.fallback else []
        return ["recorder", "estimator", "swing_up", self.scenario.stabilizer, *backup,
                "supervisor", "plant"]

    def start(self) -> None:
        import dataclasses

        import yaml

        values = run_parameters(self.scenario, self.bag_dir, lockstep=not self.realtime,
                                realtime_priority=self.realtime_priority)
        preflight(values)             # before anything is written or started
        self.out_dir.mkdir(parents=True, exist_ok=True)
        (self.out_dir / "scenario.yaml").write_text(
            yaml.safe_dump(dataclasses.asdict(self.scenario), sort_keys=False))
        params = write_parameters(values, self.out_dir / "params.yaml")
        (self.out_dir / "logs").mkdir(exist_ok=True)
        self._params = params
        for name in self.node_names:
            self._spawn(name, f"{name}.log")

    def _spawn(self, name: str, log_name: str) -> None:
        furuta = str(Path(sys.executable).parent / "furuta")
        log = open(self.out_dir / "logs" / log_name, "w")
        self.logs[log_name] = log
        nice = RECORDER_NICENESS if name == "recorder" else 0
        prefix = list(self.network.node_prefix.get(name, []))
        self.procs[name] = subprocess.Popen(
            prefix + [furuta, "node", name, "--ros-args", "--params-file", str(self._params)],
            env=self.env, stdout=log, stderr=subprocess.STDOUT, start_new_session=True,
            preexec_fn=(lambda: os.nice(nice)) if nice else None)

    def kill(self, name: str, sim_s: float) -> None:
        """A fault: SIGKILL the node (its exit is then expected)."""
        self.killed.add(name)
        self.procs[name].kill()
        self.procs[name].wait()
        self.fault_log.append(f"t = {sim_s:.2f} s: killed '{name}' (SIGKILL)")

    def restart(self, name: str, sim_s: float) -> None:
        self.killed.discard(name)
        count = sum(1 for k in self.logs if k.startswith(f"{name}."))
        self._spawn(name, f"{name}.{count + 1}.log")
        self.fault_log.append(f"t = {sim_s:.2f} s: restarted '{name}'")

    def dead(self) -> list[str]:
        return [n for n, p in self.procs.items()
                if p.poll() is not None and n != "plant" and n not in self.killed]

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
        """How each live node's threads are scheduled (control_nodes.ros.scheduling)."""
        from control_nodes.ros.scheduling import describe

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
        for name, proc in self.procs.items():
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)
        deadline = time.monotonic() + STOP_TIMEOUT_S
        for proc in self.procs.values():
            try:
                proc.wait(timeout=max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
        for log in self.logs.values():
            log.close()
        return {n: p.returncode for n, p in self.procs.items()}

    def last_log_line(self, name: str, containing: str = "") -> str:
        """The node's (latest process's) last log line, or its last one containing a text."""
        path = Path(self.logs[max((k for k in self.logs if k.split(".")[0] == name),
                                  key=len)].name)
        lines = [l for l in path.read_text(errors="replace").splitlines()
                 if l.strip() and containing in l]
        return lines[-1] if lines else "(no output)"


def _progress(sim_s: float, total_s: float, wall_s: float) -> None:
    width = 30
    frac = min(max(sim_s / total_s, 0.0), 1.0)
    bar = "#" * int(frac * width) + "-" * (width - int(frac * width))
    rtf = sim_s / wall_s if wall_s > 0 else 0.0
    sys.stderr.write(f"\r  [{bar}] {sim_s:6.2f} / {total_s:.2f} s sim  (x{rtf:.1f})")
    sys.stderr.flush()


def run(scenario: Scenario, out_dir: Path | None = None, realtime: bool = False,
        progress: bool = True, env: dict | None = None,
        network: Network = Network(), realtime_priority: int = REALTIME_PRIORITY) -> RunResult:
    """Run one scenario end to end; raises LaunchError naming a node that failed.

    realtime_priority: in real time, the loop nodes' SCHED_FIFO priority (0: normal; a lockstep
    run is a simulation and stays at normal priority, a good neighbour to whatever else runs);
    the scheduling each node got is written to scheduling.json and a shortfall is said."""
    import rclpy
    from rclpy.node import Node
    from std_srvs.srv import Trigger

    from control_nodes.ros.common import stamp_ns

    out_dir = Path(out_dir) if out_dir else default_out_dir(scenario)
    if (out_dir / "bag").exists():
        raise ConfigError(f"{out_dir}: already holds a run (choose another --out)")
    graph = Graph(scenario, out_dir, realtime, env, network, realtime_priority)
    stop = {"flag": False}
    previous = {s: signal.signal(s, lambda *_: stop.update(flag=True))
                for s in (signal.SIGINT, signal.SIGTERM)}
    context = rclpy.Context()
    with _discovery_environment(graph.env):    # this launcher's own node joins the same way
        rclpy.init(context=context, domain_id=int(graph.env["ROS_DOMAIN_ID"]))
        probe = Node("launcher", context=context)
    sim = {"ns": 0}     # progress from the plant's diagnostics (once a simulated second)
    probe.create_subscription(c.PLANT_DIAGNOSTICS.type, c.PLANT_DIAGNOSTICS.name,
                              lambda m: sim.update(ns=stamp_ns(m.header.stamp)),
                              c.PLANT_DIAGNOSTICS.qos)
    schedule = sorted([(k.time_s, "kill", k.node) for k in scenario.faults.kills]
                      + [(k.restart_s, "restart", k.node) for k in scenario.faults.kills
                         if k.restart_s is not None])
    if schedule:         # kills at a simulated time: this launcher follows /clock too
        probe.create_subscription(c.CLOCK.type, c.CLOCK.name,
                                  lambda m: sim.update(ns=max(sim["ns"], stamp_ns(m.clock))),
                                  c.CLOCK.qos)
    executor = rclpy.executors.SingleThreadedExecutor(context=context)
    executor.add_node(probe)
    wall_start = time.monotonic()
    memory: list[dict] = []           # resident memory per node over the run
    try:
        graph.start()
        missing = _wait_connected(graph, probe, executor, stop)
        if missing:
            raise LaunchError(missing)
        settle = time.monotonic() + DISCOVERY_SETTLE_S   # every writer matches its readers
        while time.monotonic() < settle:
            executor.spin_once(timeout_sec=0.05)
        client = probe.create_client(Trigger, c.START_SERVICE)
        if not client.wait_for_service(timeout_sec=30.0):
            raise LaunchError("node 'plant' never offered plant/start")
        _record_scheduling(graph, "start")
        future = client.call_async(Trigger.Request())
        executor.spin_until_future_complete(future, timeout_sec=30.0)
        wall_start = time.monotonic()
        next_draw = next_memory = 0.0
        while graph.procs["plant"].poll() is None and not stop["flag"]:
            executor.spin_once(timeout_sec=0.02 if schedule else 0.25)
            while schedule and sim["ns"] / 1e9 >= schedule[0][0] - 1e-9:
                _, action, name = schedule.pop(0)
                getattr(graph, action)(name, sim["ns"] / 1e9)
            dead = graph.dead()
            if dead:
                raise LaunchError(f"node '{dead[0]}' died (exit {graph.procs[dead[0]].returncode}): "
                                  f"{graph.last_log_line(dead[0])}")
            if time.monotonic() >= next_memory:
                next_memory = time.monotonic() + MEMORY_SAMPLE_S
                memory.append({"sim_s": sim["ns"] / 1e9, "mb": graph.memory_mb()})
            if progress and time.monotonic() >= next_draw:
                next_draw = time.monotonic() + 0.25
                _progress(sim["ns"] / 1e9, scenario.duration_s, time.monotonic() - wall_start)
        if progress:
            _progress(scenario.duration_s if not stop["flag"] else sim["ns"] / 1e9,
                      scenario.duration_s, time.monotonic() - wall_start)
            sys.stderr.write("\n")
        if stop["flag"]:
            raise LaunchError("interrupted")
        if graph.procs["plant"].returncode != 0:
            raise LaunchError(f"node 'plant' failed (exit {graph.procs['plant'].returncode}): "
                              f"{graph.last_log_line('plant')}")
    finally:
        wall = time.monotonic() - wall_start
        cpu = graph.cpu_seconds()
        if (graph.out_dir / "scheduling.json").is_file():
            _record_scheduling(graph, "end")
        if graph.out_dir.is_dir():
            (graph.out_dir / "cpu.json").write_text(json.dumps(
                {"wall_s": wall, "cpu_s": cpu}, indent=2))
            (graph.out_dir / "memory.json").write_text(json.dumps(memory))
        codes = graph.stop()
        if graph.fault_log and graph.out_dir.is_dir():
            (graph.out_dir / "faults.log").write_text("\n".join(graph.fault_log) + "\n")
        executor.shutdown()
        probe.destroy_node()
        rclpy.shutdown(context=context)
        for s, handler in previous.items():
            signal.signal(s, handler)
    failed = [n for n, code in codes.items()
              if code not in (0, None) and n not in graph.killed]
    result = RunResult(out_dir, graph.bag_dir, wall, codes, failed)
    if failed:
        raise LaunchError(f"node '{failed[0]}' exited with {codes[failed[0]]}: "
                          f"{graph.last_log_line(failed[0])}")
    return result


def _record_scheduling(graph: Graph, when: str) -> None:
    """scheduling.json: what was asked and what each node got, at the start ("start") and at
    the end of the run ("end"); a real-time run whose loop nodes did not get SCHED_FIFO says so
    at the start (each node's log says why). A controller not in charge runs one priority
    below the others (control_nodes.ros.controller_node)."""
    path = graph.out_dir / "scheduling.json"
    got = graph.scheduling()
    asked = graph.realtime_priority
    record = json.loads(path.read_text()) if when == "end" and path.is_file() else \
        {"requested_fifo_priority": asked}
    record[when] = got
    path.write_text(json.dumps(record, indent=2))
    short = [n for n, how in got.items()
             if asked and n != "recorder" and not how.startswith("SCHED_FIFO ")]
    if short and when == "start":
        print(f"furuta run: real-time scheduling (SCHED_FIFO {asked}) not in effect for "
              f"{', '.join(short)}: {graph.last_log_line(short[0], 'real-time scheduling')}",
              file=sys.stderr, flush=True)


class _discovery_environment:
    """os.environ's discovery variables set as in env while rclpy reads them."""

    def __init__(self, env: dict) -> None:
        self.env, self.saved = env, {}

    def __enter__(self) -> None:
        self.saved = {k: os.environ.get(k) for k in DISCOVERY_VARIABLES}
        for k in DISCOVERY_VARIABLES:
            if k in self.env:
                os.environ[k] = self.env[k]
            else:
                os.environ.pop(k, None)

    def __exit__(self, *_) -> None:
        for k, v in self.saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def _wait_connected(graph: Graph, probe, executor, stop) -> str:
    """'' when the graph is connected, else what is missing (after CONNECT_TIMEOUT_S)."""
    deadline = time.monotonic() + CONNECT_TIMEOUT_S
    expected = _expected(graph.scenario, graph.realtime)
    while time.monotonic() < deadline and not stop["flag"]:
        executor.spin_once(timeout_sec=0.1)
        dead = [n for n, p in graph.procs.items() if p.poll() is not None]
        if dead:
            line = graph.last_log_line(dead[0])
            return (f"node '{dead[0]}' exited at start-up (exit {graph.procs[dead[0]].returncode}):"
                    f" {line}{parameter_origin(line, graph.scenario, dead[0])}")
        short = [(k, t, n) for k, t, n in expected
                 if (probe.count_subscribers(t) if k == "sub" else probe.count_publishers(t)) < n]
        if not short:
            return ""
    return "interrupted" if stop["flag"] else f"graph not connected: {short}"
