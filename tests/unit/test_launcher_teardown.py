"""A node whose own exit hung after the run had ended is noted, not taken for a failed run;
any other non-zero exit still fails it."""
from __future__ import annotations

from ros_ws.graph.session import HANG_MARK, _teardown_hangs


class FakeGraph:
    def __init__(self, logs: dict[str, str]) -> None:
        self.logs = logs

    def last_log_line(self, name: str, containing: str = "") -> str:
        lines = [line for line in self.logs[name].splitlines() if containing in line]
        return lines[-1] if lines else "(no output)"


def test_only_a_hung_exit_is_forgiven():
    graph = FakeGraph({
        "supervisor": f"[INFO] stabilize\n{HANG_MARK}12)!\nThread 0x1 (most recent call first):",
        "lmpc": "Traceback (most recent call last):\nRuntimeError: boom",
        "estimator": "",
        "plant": f"{HANG_MARK}12)!",
    })
    codes = {"supervisor": 1, "lmpc": 1, "estimator": 0, "plant": 1}
    assert _teardown_hangs(graph, codes) == ["supervisor"]
    assert _teardown_hangs(graph, {"supervisor": 2}) == []    # a config error is no hang


def test_a_hung_teardown_in_a_run_folder_is_found(tmp_path):
    """The graph tier's check: a run whose faults.log records a hung teardown is found; an
    injected kill is not one."""
    from ros_ws.graph.session import TEARDOWN_HUNG
    from support.teardown import hung_teardowns

    (tmp_path / "run_a").mkdir()
    (tmp_path / "run_a" / "faults.log").write_text("t = 2.00 s: killed 'tnmpc' (SIGKILL)\n")
    assert hung_teardowns(tmp_path) == []
    (tmp_path / "run_b").mkdir()
    (tmp_path / "run_b" / "faults.log").write_text(f"{TEARDOWN_HUNG} node 'lmpc' after ...\n")
    assert hung_teardowns(tmp_path) == [f"run_b: {TEARDOWN_HUNG} node 'lmpc' after ..."]


def test_an_empty_domain_id_in_the_environment_is_taken_as_unset(tmp_path):
    """ROS reads ROS_DOMAIN_ID="" as unset; so does a graph: it claims a private domain."""
    from ros_ws.graph.processes import Graph
    from ros_ws.graph.scenario import load_scenario
    from support.runs import scenario_file

    scenario = load_scenario(scenario_file(tmp_path, "stabilize_lmpc"))
    for env in ({"ROS_DOMAIN_ID": ""}, {"ROS_DOMAIN_ID": " "}, {}):
        graph = Graph(scenario, tmp_path / "run", False, env)
        try:
            assert graph.env["ROS_DOMAIN_ID"].isdigit(), graph.env["ROS_DOMAIN_ID"]
        finally:
            graph.stop()
    graph = Graph(scenario, tmp_path / "run", False, {"ROS_DOMAIN_ID": "17"})
    assert graph.env["ROS_DOMAIN_ID"] == "17"
    graph.stop()


def test_a_loss_is_forgiven_only_on_what_the_killed_node_wrote(tmp_path):
    """A recorder that lost messages only on topics the killed node writes is a fault's effect
    (noted, and for a node restarted in real time said to be its start before it had matched
    the recorder; in lockstep the plant waits for that match, and a loss fails); any other
    loss fails."""
    from types import SimpleNamespace

    from ros_ws.graph.session import _loss_from_killed_writers

    (tmp_path / "logs").mkdir()
    log = tmp_path / "logs" / "recorder.log"
    graph = SimpleNamespace(out_dir=tmp_path, realtime=True, scenario=SimpleNamespace(
        faults=SimpleNamespace(kills=[SimpleNamespace(node="tnmpc", restart_s=None)])))
    log.write_text("  /diagnostics        received 2359 written 2359  LOST 2\n"
                   "recorder: 2 messages were lost before reaching the recorder\n")
    assert "2 messages lost on ['/diagnostics']" in _loss_from_killed_writers(
        graph, {"recorder": 1})
    assert _loss_from_killed_writers(graph, {"recorder": 0}) == ""
    log.write_text("  /sensors/imu        received 599 written 599  LOST 1\n")
    assert _loss_from_killed_writers(graph, {"recorder": 1}) == ""      # the plant's: fails
    graph.scenario.faults.kills = []
    log.write_text("  /diagnostics        received 2359 written 2359  LOST 2\n")
    assert _loss_from_killed_writers(graph, {"recorder": 1}) == ""      # nothing was killed
    graph.scenario.faults.kills = [SimpleNamespace(node="tnmpc", restart_s=5.0)]
    log.write_text("  /controllers/tnmpc/torque received 5162 written 5162  LOST 81\n")
    assert _loss_from_killed_writers(graph, {"recorder": 1}) == (
        "recorder: 81 messages lost on ['/controllers/tnmpc/torque'], every one a topic the "
        "restarted ['tnmpc'] writes: what it published after its restart before it had matched "
        "the recorder")
    graph.realtime = False                  # lockstep: held until it had matched the recorder
    assert _loss_from_killed_writers(graph, {"recorder": 1}) == ""
    graph.scenario.faults.kills.append(SimpleNamespace(node="lmpc", restart_s=None))
    log.write_text("  /controllers/lmpc/torque received 5162 written 5162  LOST 1\n")
    assert "the killed ['lmpc'] wrote" in _loss_from_killed_writers(graph, {"recorder": 1})


def test_the_plant_holds_at_a_lockstep_restart_only(tmp_path):
    """run_parameters: a restart before the run's end is a hold of the lockstep plant; one at
    the very end is none (nothing is left to wait for), and real time never holds."""
    from ros_ws.graph.scenario import load_scenario, run_parameters
    from support.runs import scenario_file

    kills = [{"node": "tnmpc", "time_s": 1.0, "restart_s": 2.0},
             {"node": "lmpc", "time_s": 3.0, "restart_s": 6.0}]
    scenario = load_scenario(scenario_file(tmp_path, "restarts", duration_s=6.0,
                                           faults={"kills": kills}))

    def plant(lockstep):
        return run_parameters(scenario, tmp_path / "bag", lockstep=lockstep)["plant"][
            "ros__parameters"]

    assert plant(True)["hold_times_s"] == [2.0]
    assert "hold_times_s" not in plant(False)
