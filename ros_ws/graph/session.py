"""One run end to end: parameters checked, nodes started, the graph awaited, the plant started,
timed faults applied, progress shown, everything stopped, the artefacts written."""
from __future__ import annotations

import signal
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from interfaces.config import ConfigError
from interfaces.paths import new_run_dir
from interfaces.plant_params import load_plant_params
from interfaces.ros import contract as c
from ros_ws.graph import artifacts
from ros_ws.graph.build import ensure_built
from ros_ws.graph.network import Network
from ros_ws.graph.preflight import parameter_origin, preflight
from ros_ws.graph.probe import CONNECT_LIMIT_S, STALL_S, LaunchError, Probe
from ros_ws.graph.processes import Graph
from ros_ws.graph.scenario import Scenario, run_parameters

REALTIME_PRIORITY = 20        # real-time runs: the loop's nodes at SCHED_FIFO (0: normal priority)
MEMORY_SAMPLE_S = 5.0         # wall clock between samples of each node's resident memory
PROGRESS_DRAW_S = 0.25


@dataclass
class RunResult:
    out_dir: Path
    bag_dir: Path
    wall_s: float
    exit_codes: dict[str, int] = field(default_factory=dict)
    failed: list[str] = field(default_factory=list)
    teardown_hangs: list[str] = field(default_factory=list)   # exits that hung (faults.log)


@dataclass
class _Session:
    """What one run tracks while the plant steps."""
    graph: Graph
    probe: Probe
    faults: list[tuple[float, str, str]]      # (sim time, "kill" | "restart", node), in order
    progress: bool
    stop_requested: bool = False
    wall_start: float = field(default_factory=time.monotonic)
    memory: list[dict] = field(default_factory=list)
    next_memory: float = 0.0
    next_draw: float = 0.0

    def request_stop(self, *_) -> None:
        self.stop_requested = True

    def wait_connected(self, when: str = "at start-up") -> None:
        """Until the graph shows every connection of the contract's node table and every
        endpoint has matched its topic's others (Probe.unmatched: what is published before
        then may never reach the recorder, or reach a node only seconds later), for the nodes
        alive (not killed by a fault). The wait follows progress, not a fixed time: a node
        that is not up yet but uses CPU (building, planning, loading on a busy machine) is
        waited for; one that has used none for STALL_S is named as stuck, with the last line
        of its log; a node that exits first is named with its last log line (and where its
        parameter came from)."""
        graph, start = self.graph, time.monotonic()
        progress: dict[str, tuple[float, float]] = {}     # node -> (CPU s, when it last grew)
        next_look, all_up_since = start, None
        while not self.stop_requested:
            self.probe.spin(0.1)
            graph.reap_self_kills()
            nodes = [n for n in graph.node_names if n not in graph.killed]
            exited = [n for n in graph.exited() if n in nodes]
            if exited:
                name = exited[0]
                line = graph.last_log_line(name)
                raise LaunchError(f"node '{name}' exited {when} (exit "
                                  f"{graph.procs[name].returncode}): {line}"
                                  f"{parameter_origin(line, graph.scenario, name)}")
            missing = self.probe.missing_connections(nodes) or self.probe.unmatched(nodes)
            if not missing:
                return
            now = time.monotonic()
            if now < next_look:
                continue
            next_look = now + 1.0
            cpu = graph.cpu_seconds()
            for name in nodes:
                if cpu.get(name, 0.0) > progress.get(name, (-1.0, start))[0] + 0.02:
                    progress[name] = (cpu.get(name, 0.0), now)
            down = self.probe.nodes_not_up(nodes)
            all_up_since = None if down else (all_up_since or now)
            stuck = [n for n in down if now - progress.get(n, (0.0, start))[1] > STALL_S]
            if stuck:
                raise LaunchError(f"node '{stuck[0]}' is not up after {now - start:.0f} s and "
                                  f"has used no CPU for {STALL_S:g} s: "
                                  f"{graph.last_log_line(stuck[0])}")
            if all_up_since is not None and now - all_up_since > STALL_S \
                    or now - start > CONNECT_LIMIT_S:
                raise LaunchError(f"graph not connected after {now - start:.0f} s (every node "
                                  f"is up; not matched yet: {missing})")
        raise LaunchError("interrupted")

    def step(self) -> None:
        """One pass of the loop while the plant runs: faults due, dead nodes, samples,
        progress."""
        graph, probe = self.graph, self.probe
        probe.spin(0.02 if self.faults else 0.25)
        if self.faults:
            probe.catch_up()
        while self.faults and probe.sim_s >= self.faults[0][0] - 1e-9:
            _, action, name = self.faults.pop(0)
            getattr(graph, action)(name, probe.sim_s)
            if action == "restart" and not graph.realtime \
                    and probe.sim_s < graph.scenario.duration_s - 1e-9:   # (none at the end)
                self.resume_after_restart(name)
        graph.reap_self_kills()
        dead = graph.dead()
        if dead:
            name, line = dead[0], graph.last_log_line(dead[0])
            if probe.sim_s <= 0.0:      # before the first period: it failed starting up
                raise LaunchError(f"node '{name}' exited at start-up (exit "
                                  f"{graph.procs[name].returncode}): {line}"
                                  f"{parameter_origin(line, graph.scenario, name)}")
            raise LaunchError(f"node '{name}' died (exit {graph.procs[name].returncode}): "
                              f"{line}")
        now = time.monotonic()
        if now >= self.next_memory:
            self.next_memory = now + MEMORY_SAMPLE_S
            self.memory.append({"sim_s": probe.sim_s, "mb": graph.memory_mb()})
        if self.progress and now >= self.next_draw:
            self.next_draw = now + PROGRESS_DRAW_S
            self.draw(probe.sim_s)

    def resume_after_restart(self, name: str) -> None:
        """Lockstep: the plant holds at the restart's time (its hold_times_s) until the
        restarted node's endpoints have matched the graph's, as at the start, so that nothing
        it publishes is lost to the recorder or to the supervisor; then it steps on."""
        held_at, held_from = self.probe.sim_s, time.monotonic()
        self.wait_connected(when=f"at its restart ('{name}')")
        self.probe.start_plant()
        self.graph.fault_log.append(
            f"t = {held_at:.2f} s: plant held {time.monotonic() - held_from:.1f} s "
            f"(wall clock) until the restarted '{name}' had matched the graph")

    def draw(self, sim_s: float, end: str = "") -> None:
        total_s = self.graph.scenario.duration_s
        width = 30
        frac = min(max(sim_s / total_s, 0.0), 1.0)
        bar = "#" * int(frac * width) + "-" * (width - int(frac * width))
        wall = time.monotonic() - self.wall_start
        rtf = sim_s / wall if wall > 0 else 0.0
        sys.stderr.write(f"\r  [{bar}] {sim_s:6.2f} / {total_s:.2f} s sim  (x{rtf:.1f}){end}")
        sys.stderr.flush()


HANG_MARK = "Timeout (0:00:"     # faulthandler's header when a node's exit hung (node.py)
TEARDOWN_HUNG = "teardown hung:"  # faults.log: a node whose own exit hung (tests fail on it)


def plant_done(graph: Graph) -> bool:
    """The plant ran its whole scenario and exited 0: the run itself is complete."""
    return graph.procs["plant"].poll() == 0


def _teardown_hangs(graph: Graph, codes: dict) -> list[str]:
    """Nodes that exited 1 because their own exit hung (the stack dump of interfaces.ros.node's
    watch_exit in their log), after the plant had finished."""
    return [name for name, code in codes.items() if code == 1 and name != "plant"
            and graph.last_log_line(name, HANG_MARK) != "(no output)"]


# what a node of the run writes every period, from its first to the run's end
EVERY_PERIOD = {"plant": (c.CLOCK, c.TRUE_STATE), "estimator": (c.ESTIMATE,),
                "supervisor": (c.COMMAND,)}


def recorder_summary(graph: Graph) -> dict[str, tuple[int, int]]:
    """{topic: (received, lost)} from the summary the recorder writes to its log at close
    (RecorderNode.summary); {} when it wrote none."""
    path = graph.out_dir / "logs" / "recorder.log"
    summary = {}
    for line in (path.read_text() if path.is_file() else "").splitlines():
        parts = line.split()
        if len(parts) >= 5 and parts[0].startswith("/") and parts[1] == "received":
            lost = int(parts[parts.index("LOST") + 1]) if "LOST" in parts else 0
            summary[parts[0]] = (int(parts[2]), lost)
    return summary


def streams_never_recorded(graph: Graph) -> list[str]:
    """The topics of EVERY_PERIOD whose writer ran the whole run (no kill fault) and of which
    the recorder received nothing. The recorder counts the gaps and the missing start of a
    stream it has heard from, but it cannot tell a writer it never heard from from one that
    wrote nothing; for these topics the run can. [] when the recorder wrote no summary (its
    own exit code speaks for it)."""
    if "recorder" not in graph.node_names:
        return []
    summary = recorder_summary(graph)
    killed = {k.node for k in graph.scenario.faults.kills}
    return [c.absolute_name(t) for node, topics in EVERY_PERIOD.items()
            if node in graph.node_names and node not in killed
            for t in topics if summary.get(c.absolute_name(t), (None, 0))[0] == 0]


def _written_by(names) -> set[str]:
    return {c.absolute_name(t) for name in names if name in c.NODE_TOPICS
            for t in c.NODE_TOPICS[name].publishes}


def _loss_from_killed_writers(graph: Graph, codes: dict) -> str:
    """A recorder that lost messages only on topics a node killed by the scenario writes: a
    fault's effect, said in faults.log, not a bag the graph failed to record. '' when that is
    not the case (any other loss fails the run). The recorder counts a stream's gaps and its
    missing start (TopicCounts), not its missing end, so what a SIGKILLed writer had in
    flight is not in the count; a restarted writer's missing start is, in real time: what it
    published before it had matched the recorder. In lockstep the plant holds at a restart
    until the node has matched the graph (Session.resume_after_restart), so there a restarted
    node's loss is not forgiven."""
    kills = graph.scenario.faults.kills
    restarted = {k.node for k in kills if k.restart_s is not None}
    killed = {k.node for k in kills} - (set() if graph.realtime else restarted)
    if codes.get("recorder") != 1 or not killed:
        return ""
    lost = {topic: n for topic, (_, n) in recorder_summary(graph).items() if n}
    if not lost or not set(lost) <= _written_by(killed):
        return ""
    if set(lost) <= _written_by(restarted):
        why = (f"every one a topic the restarted {sorted(restarted)} writes: what it "
               "published after its restart before it had matched the recorder")
    else:
        why = (f"every one a topic the killed {sorted(killed)} wrote (what a SIGKILLed writer "
               "has in flight dies with it)")
    return f"recorder: {sum(lost.values())} messages lost on {sorted(lost)}, {why}"


def _timed_faults(scenario: Scenario, realtime: bool) -> list[tuple[float, str, str]]:
    """The launcher's faults in time order. In lockstep a kill is the node's own
    (``_self_kills``): the launcher would land it as late as it lags behind the clock."""
    kills = scenario.faults.kills
    return sorted([(k.time_s, "kill", k.node) for k in kills if realtime]
                  + [(k.restart_s, "restart", k.node) for k in kills if k.restart_s is not None])


def _self_kills(scenario: Scenario, realtime: bool) -> dict[str, list[float]]:
    out: dict[str, list[float]] = {}
    for k in ([] if realtime else scenario.faults.kills):
        out.setdefault(k.node, []).append(k.time_s)
    return {name: sorted(times) for name, times in out.items()}


def run(scenario: Scenario, out_dir: Path | None = None, realtime: bool = False,
        progress: bool = True, env: dict | None = None,
        network: Network = Network(), realtime_priority: int = REALTIME_PRIORITY,
        observers: tuple[str, ...] = ()) -> RunResult:
    """Run one scenario end to end; raises LaunchError naming a node that failed.

    progress: a progress bar on stderr, drawn only where stderr is a terminal.
    realtime_priority: in real time, the loop nodes' SCHED_FIFO priority (0: normal; a lockstep
    run is a simulation and stays at normal priority, a good neighbour to whatever else runs);
    the scheduling each node got is written to scheduling.json and a shortfall is said.
    observers: tools started beside the graph that read its topics (contract.OBSERVER_NAMES:
    the live view); the plant starts once every writer has matched their readers too."""
    unknown = sorted(set(observers) - set(c.OBSERVER_NAMES))
    if unknown:
        raise ConfigError(f"unknown observer {unknown[0]!r} (known: "
                          f"{', '.join(c.OBSERVER_NAMES)})")
    out_dir = Path(out_dir) if out_dir else new_run_dir(scenario.name)
    if (out_dir / "bag").exists():
        raise ConfigError(f"{out_dir}: already holds a run (choose another --out)")
    graph = Graph(scenario, out_dir, realtime, env, network, realtime_priority)
    params = run_parameters(scenario, graph.bag_dir, lockstep=not realtime,
                            realtime_priority=graph.realtime_priority)
    preflight(params)                  # before anything is written or started
    ensure_built(params, scenario.nodes)   # no node compiles or plans while it is awaited
    faults = _timed_faults(scenario, realtime)
    sensors = load_plant_params(scenario.plant_file).sensors
    session = _Session(graph, Probe(graph.env, follow_clock=bool(faults), sensors=sensors,
                                    observers=tuple(observers)),
                       faults, progress and sys.stderr.isatty())
    previous = {s: signal.signal(s, session.request_stop) for s in (signal.SIGINT, signal.SIGTERM)}
    codes: dict[str, int] = {}
    try:
        graph.start(artifacts.write_inputs(out_dir, scenario, params),
                    _self_kills(scenario, realtime))
        session.wait_connected()
        artifacts.record_scheduling(graph, "start")
        session.probe.start_plant()
        session.wall_start = time.monotonic()
        while graph.procs["plant"].poll() is None and not session.stop_requested:
            session.step()
        if session.progress:
            session.draw(scenario.duration_s if not session.stop_requested
                         else session.probe.sim_s, end="\n")
        if session.stop_requested:
            raise LaunchError("interrupted")
        if graph.procs["plant"].returncode != 0:
            raise LaunchError(f"node 'plant' failed (exit {graph.procs['plant'].returncode}): "
                              f"{graph.last_log_line('plant')}")
    finally:
        wall = time.monotonic() - session.wall_start
        cpu = graph.cpu_seconds()
        if (out_dir / "scheduling.json").is_file():
            artifacts.record_scheduling(graph, "end")
        if out_dir.is_dir():
            artifacts.write_usage(out_dir, wall, cpu, session.memory)
        codes = graph.stop()
        hung = _teardown_hangs(graph, codes) if plant_done(graph) else []
        expected_loss = _loss_from_killed_writers(graph, codes)
        if expected_loss:                  # recorded as a fault's effect, not a failed run
            graph.fault_log.append(expected_loss)
        for name in hung:
            note = (f"{TEARDOWN_HUNG} node '{name}' after the run had ended (rclpy's "
                    f"destroy_node; its log has every thread's stack): its data is complete, "
                    f"its exit is recorded here")
            graph.fault_log.append(note)
            print(f"furuta run: {note}", file=sys.stderr, flush=True)
        if out_dir.is_dir():
            artifacts.write_fault_log(out_dir, graph.fault_log)
        session.probe.close()
        for s, handler in previous.items():
            signal.signal(s, handler)
    failed = [n for n, code in codes.items() if code not in (0, None) and n not in graph.killed
              and n not in hung and not (n == "recorder" and expected_loss)]
    if failed:
        raise LaunchError(f"node '{failed[0]}' exited with {codes[failed[0]]}: "
                          f"{graph.last_log_line(failed[0])}")
    never = streams_never_recorded(graph) if plant_done(graph) else []
    if never:
        raise LaunchError(f"recorder: no message of {', '.join(never)} reached the bag, though "
                          "its writer ran the whole run (it had not matched the recorder when "
                          "the plant started; a tool beside the graph that reads its topics "
                          "and is not declared as an observer can cause this)")
    return RunResult(out_dir, graph.bag_dir, wall, codes, failed, hung)
