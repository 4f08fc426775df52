"""Real-time scheduling: SCHED_FIFO for every thread of a node, refused with a clear reason where
not permitted, asked for real-time runs' loop nodes (never the recorder), recorded by the
launcher, and the controller in charge ranked above the others."""
from __future__ import annotations

import json
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import textwrap

import pytest

from interfaces.ros.contract import LOOP_NODES
from interfaces.scheduling import describe, set_fair_slice, set_fifo
from ros_ws.graph.scenario import LOOP_FAIR_SLICE_US, load_scenario, run_parameters

THREADED_SLEEPER = textwrap.dedent("""
    import threading, time
    for _ in range(3):
        threading.Thread(target=time.sleep, args=(30,), daemon=True).start()
    print("ready", flush=True)
    time.sleep(30)
""")


def _fifo_permitted() -> bool:
    return os.geteuid() == 0 or resource.getrlimit(resource.RLIMIT_RTPRIO)[0] >= 5


@pytest.fixture
def sleeper():
    proc = subprocess.Popen([sys.executable, "-c", THREADED_SLEEPER], stdout=subprocess.PIPE,
                            text=True)
    assert proc.stdout.readline().strip() == "ready"
    yield proc
    proc.kill()
    proc.wait()


def test_a_new_process_runs_at_normal_priority(sleeper):
    assert describe(sleeper.pid) == "SCHED_OTHER nice 0 (4 threads)"


def test_set_fifo_covers_every_thread(sleeper):
    if not _fifo_permitted():
        pytest.skip("SCHED_FIFO is not permitted to this user (no CAP_SYS_NICE, ulimit -r < 5)")
    assert set_fifo(5, sleeper.pid) == 4
    assert describe(sleeper.pid) == "SCHED_FIFO 5 (4 threads)"


def _fair_slices_taken() -> bool:
    """Does this kernel take a custom slice? Asked of a child process, which then exits."""
    probe = ("from interfaces.scheduling import set_fair_slice, fair_slice_us; "
             "set_fair_slice(100.0); assert fair_slice_us() == 100.0")
    return subprocess.run([sys.executable, "-c", probe], capture_output=True).returncode == 0


def test_set_fair_slice_covers_every_thread(sleeper):
    if not _fair_slices_taken():
        pytest.skip("this kernel takes no custom slice (Linux >= 6.12)")
    assert set_fair_slice(100.0, sleeper.pid) == 4
    assert describe(sleeper.pid) == "SCHED_OTHER nice 0 slice 100 µs (4 threads)"


def test_a_refusal_says_what_to_grant(tmp_path):
    """As an unprivileged user (nobody, rtprio limit 0) the call fails with the reason. The
    module (standard library only) is copied where nobody can read it, and run by the system's
    Python: the project and its venv may sit in a folder only root can enter."""
    setpriv, python = shutil.which("setpriv"), shutil.which("python3", path="/usr/bin:/bin")
    if os.geteuid() != 0 or setpriv is None or python is None:
        pytest.skip("needs root, setpriv and /usr/bin/python3 to drop to an unprivileged user")
    import interfaces.scheduling as scheduling

    public = tempfile.mkdtemp(prefix="furuta_sched_")
    try:
        os.chmod(public, 0o755)
        shutil.copy(scheduling.__file__, os.path.join(public, "scheduling.py"))
        os.chmod(os.path.join(public, "scheduling.py"), 0o644)
        out = subprocess.run([setpriv, "--reuid=65534", "--regid=65534", "--clear-groups",
                              "--inh-caps=-all", python, "-c",
                              "from scheduling import set_fifo; set_fifo(5)"],
                             capture_output=True, text=True, cwd=public,
                             env={"PATH": "/usr/bin:/bin", "PYTHONPATH": public})
    finally:
        shutil.rmtree(public, ignore_errors=True)
    assert out.returncode != 0
    assert "PermissionError: SCHED_FIFO priority 5 not permitted (needs CAP_SYS_NICE" in out.stderr


def test_a_priority_out_of_range_is_refused():
    for bad in (0, 99, -3):
        with pytest.raises(ValueError, match=r"outside \[1, 98\]"):
            set_fifo(bad)


def test_only_real_time_runs_ask_it_and_never_for_the_recorder(tmp_path):
    scenario = load_scenario("stabilize_tnmpc")
    realtime = run_parameters(scenario, tmp_path, lockstep=False, realtime_priority=20)
    for name in LOOP_NODES:
        assert realtime[name]["ros__parameters"]["realtime_priority"] == 20, name
    assert "realtime_priority" not in realtime["recorder"]["ros__parameters"]
    for lockstep, priority in ((True, 20), (False, 0)):
        params = run_parameters(scenario, tmp_path, lockstep=lockstep, realtime_priority=priority)
        assert not any("realtime_priority" in section["ros__parameters"]
                       for section in params.values())
    # real time only: the short slice, for a loop node at normal priority (asked, or FIFO not
    # granted); never the recorder
    for priority in (0, 20):
        params = run_parameters(scenario, tmp_path, lockstep=False, realtime_priority=priority)
        for name in LOOP_NODES:
            assert params[name]["ros__parameters"]["fair_slice_us"] == LOOP_FAIR_SLICE_US
        assert "fair_slice_us" not in params["recorder"]["ros__parameters"]
    params = run_parameters(scenario, tmp_path, lockstep=True, realtime_priority=20)
    assert not any("fair_slice_us" in section["ros__parameters"] for section in params.values())


def test_a_node_refused_real_time_scheduling_says_so_and_runs(ros_context, monkeypatch):
    from rclpy.node import Node
    from rclpy.parameter import Parameter

    from interfaces.ros import node as common

    def refuse(priority):
        raise PermissionError(f"SCHED_FIFO priority {priority} not permitted (test)")

    warnings, slices = [], []
    monkeypatch.setattr(common, "set_fifo", refuse)
    monkeypatch.setattr(common, "set_fair_slice", lambda us: slices.append(us) or 1)
    node = Node("rt_probe", context=ros_context,
                parameter_overrides=[Parameter("realtime_priority", value=7),
                                     Parameter("fair_slice_us", value=100.0)])
    monkeypatch.setattr(node.get_logger(), "warning", lambda text, **_: warnings.append(text))
    executor = common.start_spinning(node)
    try:
        assert warnings == ["real-time scheduling: SCHED_FIFO priority 7 not permitted (test); "
                            "running at normal priority"]
        assert slices == [100.0]            # at normal priority after all: the short slice
        executor.spin_once(timeout_sec=0.01)        # and it spins
    finally:
        common.close_node(node, executor)


def test_a_node_refuses_a_bad_priority_parameter(ros_context):
    from rclpy.node import Node
    from rclpy.parameter import Parameter

    from interfaces.config import ConfigError
    from interfaces.ros import node as common

    node = Node("rt_probe", context=ros_context,
                parameter_overrides=[Parameter("realtime_priority", value=150)])
    try:
        with pytest.raises(ConfigError, match="'realtime_priority' = 150 is outside the allowed "
                                              r"range \[0, 98\]"):
            common.start_spinning(node)
    finally:
        node.destroy_node()


@pytest.mark.parametrize("argv, message", [
    (["--rt-priority", "20"], "--rt-priority applies to --realtime runs"),
    (["--realtime", "--rt-priority", "99"], "'99' is not a priority in [0, 98]"),
    (["--realtime", "--rt-priority", "high"], "'high' is not a priority in [0, 98]"),
])
def test_the_cli_refuses_a_misplaced_or_bad_priority(tmp_path, argv, message):
    out = subprocess.run([sys.executable, "-m", "ros_ws.cli", "run", "stabilize_tnmpc", *argv,
                          "--out", str(tmp_path / "run")], capture_output=True, text=True)
    assert out.returncode == 2
    assert message in out.stderr
    assert not (tmp_path / "run").exists()


def test_the_launcher_records_what_each_node_got(tmp_path):
    """A short real-time run: the loop's nodes at SCHED_FIFO (or the launcher says why not),
    the recorder niced; the pendulum stays up and the periods get their commands."""
    from ros_ws.graph import run
    from ros_ws.report import write_report
    from support.runs import scenario_file

    scenario = load_scenario(scenario_file(tmp_path, "rt", initial_state=[0.0, 0.05, 0.0, 0.0],
                                           duration_s=3.0))
    result = run(scenario, tmp_path / "run", realtime=True, progress=False,
                 realtime_priority=20)
    got = json.loads((result.out_dir / "scheduling.json").read_text())
    assert got["requested_fifo_priority"] == 20
    start, end = got["start"], got["end"]
    assert start["recorder"].startswith("SCHED_OTHER nice 10 ")
    if _fifo_permitted():
        assert start["plant"].startswith("SCHED_FIFO 20 (") and "plant" not in end  # done
        for name in ("estimator", "supervisor"):
            assert start[name].startswith("SCHED_FIFO 20 (") and end[name] == start[name]
        # before the start the mode is swing_up; at the end (balancing, unless a late message
        # made the last period safe) the controller in charge at the loop's priority
        assert start["swing_up"].startswith("SCHED_FIFO 20 (")
        assert start["tnmpc"].startswith("SCHED_FIFO 19 (")
        last_mode = _last_mode(result.bag_dir)
        for name, in_charge_in in (("tnmpc", "stabilize"), ("swing_up", "swing_up")):
            want = 20 if last_mode == in_charge_in else 19
            assert end[name].startswith(f"SCHED_FIFO {want} ("), (last_mode, end)
    else:
        for name in ("plant", "estimator", "supervisor", "tnmpc", "swing_up"):
            assert "real-time scheduling" in (result.out_dir / "logs" / f"{name}.log").read_text()
    m = write_report(result.out_dir)
    # every period stepped; a loop that does not answer would miss them all. How many a busy
    # machine misses is a timing figure: `furuta bench graph` and `bench soak --realtime`
    # judge it (a 3 s run on a loaded CI machine missed 9 of 300, an idle one none)
    print(f"\nreal time, 3 s: {m['missed_periods']} of {m['periods']} periods without their "
          f"command in time")
    assert m["periods"] == 300 and m["missed_periods"] < 0.1 * m["periods"]
    assert m["max_abs_e_theta1_rad"] < 0.1


def _last_mode(bag_dir) -> str:
    from rclpy.serialization import deserialize_message

    from interfaces.ros import contract as c
    from ros_ws.bag.reader import BagReader

    modes = [deserialize_message(m.data, c.MODE.type).data
             for m in BagReader(bag_dir).messages([c.absolute_name(c.MODE)])]
    return modes[-1]


def test_a_normal_priority_real_time_run_gives_the_loop_short_slices(tmp_path):
    """Real time at normal priority: every loop node's threads ask for the short slice (where
    the kernel takes one), the recorder keeps the default; the pendulum stays up."""
    if not _fair_slices_taken():
        pytest.skip("this kernel takes no custom slice (Linux >= 6.12)")
    from ros_ws.graph import run
    from ros_ws.report import write_report
    from support.runs import scenario_file

    scenario = load_scenario(scenario_file(tmp_path, "fair", initial_state=[0.0, 0.05, 0.0, 0.0],
                                           duration_s=2.0))
    result = run(scenario, tmp_path / "run", realtime=True, progress=False, realtime_priority=0)
    start = json.loads((result.out_dir / "scheduling.json").read_text())["start"]
    for name in ("estimator", "supervisor", "tnmpc", "swing_up", "plant"):
        assert start[name].startswith(f"SCHED_OTHER nice 0 slice {LOOP_FAIR_SLICE_US:g} µs ("), \
            (name, start[name])
    assert start["recorder"].startswith("SCHED_OTHER nice 10 (")
    assert write_report(result.out_dir)["max_abs_e_theta1_rad"] < 0.1
