"""The loop's floor on this machine: what a control period costs with nothing in the way.

A period of the graph is a chain: plant → estimator → stabiliser → supervisor → plant, four
processes, each one's message waiting for the one before. Two parts of it are measured here,
each alone:

* **the hops**: a ring of four processes that forward a JointState the way the graph's nodes do
  (rclpy's EventsExecutor, the contract's reliable QoS, raw CDR decoded and encoded with
  interfaces.wire, one publish per hop) and compute nothing. Back to back, as in lockstep (the
  next period starts when the last command arrives), at normal priority; and paced, as in real
  time: stage 0 publishes from a thread stepping the plant file's physics steps on absolute
  deadlines, once a control period, the ring at SCHED_FIFO where permitted.
* **each node's computation per period**, hot, in this process: the plant's period (its
  command, ten physics steps, the sensor samples and their CDR), the estimator's (decode, EKF
  prediction and updates, encode), the T-NMPC's feedback phase (estimate in, torque out) and
  the supervisor's decision (decode, decide, encode).

Chained (each part's median, summed), they give the floor of the graph's medians:
    lockstep period ≳ ring back to back + plant + estimator + T-NMPC + supervisor,
    so real-time factor ≲ Ts / that;
    real-time latency (samples out → command in) ≳ paced ring + estimator + T-NMPC + supervisor
    (and its p99 ≳ the paced ring's p99 + the computation's medians).
The graph itself adds what runs beside the chain on the same cores (the recorder, the swing-up's
shadow proposals, /clock, the true state, diagnostics, the T-NMPC's preparation phase) and the
cold caches of processes that sleep between periods.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np

RING_STAGES = 4           # plant, estimator, stabiliser, supervisor
RING_TOPIC = "floor/ring_{}"
SETTLE_S = 1.5            # wall: discovery before the first message


def _percentiles(samples) -> dict:
    a = np.asarray(samples, dtype=float)
    return {"p50": float(np.percentile(a, 50)), "p99": float(np.percentile(a, 99)),
            "max": float(a.max())}


# ---- the ring -----------------------------------------------------------------------------
def _stage(index: int, periods: int, paced: bool, priority: int, physics_step_s: float,
           steps_per_period: int) -> int:
    """One stage of the ring (a process of its own). Stage 0 starts each lap and prints the
    laps' wall times (ms) as JSON on stdout; the others forward."""
    import rclpy

    from interfaces.ros import contract as c
    from interfaces.ros.node import joint_state_cdr, make_executor, subscribe_decoded
    from interfaces.scheduling import set_fifo
    from interfaces.wire import decode_joint_state

    rclpy.init()
    node = rclpy.create_node(f"floor_stage_{index}")
    topic = c.Topic(RING_TOPIC.format((index + 1) % RING_STAGES), c.JOINT_STATES.type,
                    c.JOINT_STATES.qos, "")
    pub = node.create_publisher(topic.type, topic.name, topic.qos)
    mine = c.Topic(RING_TOPIC.format(index), c.JOINT_STATES.type, c.JOINT_STATES.qos, "")
    executor = make_executor(node.context)
    executor.add_node(node)

    def forward(msg) -> None:
        pub.publish(joint_state_cdr(msg.stamp_ns, msg.position, msg.velocity, msg.effort))

    if index:
        subscribe_decoded(node, mine, decode_joint_state, forward)
    laps_ms: list[float] = []
    sent = {"wall": 0.0, "back": threading.Event()}

    def back(_msg) -> None:
        laps_ms.append((time.perf_counter() - sent["wall"]) * 1e3)
        sent["back"].set()

    if index == 0:
        subscribe_decoded(node, mine, decode_joint_state, back)
    if priority:
        try:
            set_fifo(priority)
        except PermissionError:
            pass
    if index:
        while rclpy.ok():
            executor.spin_once(timeout_sec=0.1)
        return 0

    while pub.get_subscription_count() == 0 or node.count_publishers(mine.name) == 0:
        executor.spin_once(timeout_sec=0.05)
    deadline = time.monotonic() + SETTLE_S
    while time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.05)

    def send(k: int) -> None:
        sent["back"].clear()
        sent["wall"] = time.perf_counter()
        pub.publish(joint_state_cdr(k, (0.0, 0.1), (0.0, 0.0), (0.0, 0.0)))

    warm_up = 50
    if not paced:                       # lockstep: the next lap starts when the last is back
        for k in range(periods + warm_up):
            send(k)
            while not sent["back"].is_set():
                executor.spin_once(timeout_sec=0.5)
    else:                               # real time: a physics thread on absolute deadlines
        def physics() -> None:
            start, step = time.monotonic_ns(), 0
            while len(laps_ms) < periods + warm_up:
                step += 1
                wait_ns = start + round(step * physics_step_s * 1e9) - time.monotonic_ns()
                if wait_ns > 0:
                    time.sleep(wait_ns / 1e9)
                if step % steps_per_period == 0:
                    send(step)

        thread = threading.Thread(target=physics, daemon=True)
        thread.start()
        while len(laps_ms) < periods + warm_up and thread.is_alive():
            executor.spin_once(timeout_sec=0.1)
    print(json.dumps(laps_ms[warm_up:]), flush=True)
    return 0


def ring_laps_ms(periods: int, paced: bool, priority: int, domain_id: int,
                 physics_step_s: float = 1e-3, steps_per_period: int = 10) -> list[float]:
    """The wall time (ms) of each lap of an empty four-process ring (see the module's doc);
    paced: a lap every steps_per_period physics steps of physics_step_s (the plant file's)."""
    from interfaces.ros_env import configure_environment

    env = configure_environment(dict(os.environ))
    env["ROS_DOMAIN_ID"] = str(domain_id)
    command = [sys.executable, "-m", "ros_ws.bench.loop_floor", "--stage"]
    flags = ["--periods", str(periods), "--priority", str(priority), "--physics-step-s",
             repr(physics_step_s), "--steps-per-period", str(steps_per_period)]
    flags += ["--paced"] if paced else []
    forwarders = [subprocess.Popen(command + [str(i)] + flags, env=env,
                                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
                  for i in range(1, RING_STAGES)]
    try:
        out = subprocess.run(command + ["0"] + flags, env=env, capture_output=True,
                             text=True, timeout=120 + periods * 0.05)
    finally:
        for proc in forwarders:
            proc.terminate()
        for proc in forwarders:
            try:
                proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                proc.kill()
    if out.returncode != 0 or not out.stdout.strip():
        raise RuntimeError(f"ring stage 0 failed: {out.stderr.strip()[-500:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


# ---- the nodes' computation ---------------------------------------------------------------
def compute_us(plant_file: str = "paper", periods: int = 500, warm_up: int = 20) -> dict:
    """Each loop node's computation per period, hot (µs p50 / p99 / max), in one closed loop
    balancing the bar from θ1 = 0.05 rad: the bytes each stage makes are the next one's input,
    as on the wire; the T-NMPC's preparation runs between periods (after its proposal, off
    the chain) and is not counted."""
    from control_nodes.estimator import StateEstimator
    from control_nodes.ros.estimator_node import EstimatorSettings
    from control_nodes.supervisor import Proposal, Supervisor, SupervisorSettings
    from control_nodes.tnmpc import CertifiedRegion, TubeNmpc, load_tnmpc_config
    from interfaces.plant_params import load_plant_params
    from interfaces.ros.node import joint_state_cdr, torque_cdr
    from interfaces.wire import decode_imu, decode_joint_state
    from ros_ws.graph.nodes import configured_settings
    from sim_node.faults import FaultSettings
    from sim_node.ros.messages import imu_cdr, rtk_msg
    from sim_node.sensors import EncoderReading, ImuReading, RtkReading
    from sim_node.simulation import PlantSimulation

    plant = load_plant_params(plant_file)
    upright = [0.0, 0.05, 0.0, 0.0]
    sim = PlantSimulation(plant, upright, 0, [], FaultSettings(), plant.lockstep_command_delay_s)
    est = StateEstimator(plant, EstimatorSettings())
    est.initialize(np.array(upright), sim.now_ns)
    config = load_tnmpc_config(plant)
    tnmpc = TubeNmpc(plant, config)
    tnmpc.reset(0.0, np.array(upright))
    zone = CertifiedRegion.of(config).resolve(configured_settings(SupervisorSettings,
                                                                  "supervisor"))
    supervisor = Supervisor(zone, plant.control_period_s)
    times: dict[str, list[float]] = {n: [] for n in ("plant", "estimator", "tnmpc",
                                                     "supervisor")}
    command = torque_cdr(sim.now_ns, 0.0)
    try:
        for k in range(periods + warm_up):
            marks = [time.perf_counter()]
            cmd = decode_joint_state(command)                   # plant
            sim.command(cmd.effort[0], cmd.stamp_ns)
            imu = encoder = b""
            for s in sim.advance_period():
                r = s.reading
                if isinstance(r, ImuReading):
                    imu = imu_cdr(s.stamp_ns, r)
                elif isinstance(r, EncoderReading):
                    encoder = joint_state_cdr(s.stamp_ns, r.position_rad, r.velocity_rad_s,
                                              r.effort_nm)
                elif isinstance(r, RtkReading):
                    rtk_msg(s.stamp_ns, r)
                else:                                           # the true state
                    joint_state_cdr(s.stamp_ns, r.position_rad, r.velocity_rad_s, r.effort_nm)
            marks.append(time.perf_counter())
            i, enc = decode_imu(imu), decode_joint_state(encoder)   # estimator
            est.predict_to(enc.stamp_ns, enc.effort[0])
            est.update_orientation(i.orientation, i.orientation_covariance[0])
            est.update_gyro(i.angular_velocity, i.angular_velocity_covariance[0])
            est.update_encoders(enc.position[:2], enc.velocity[:2])
            estimate = joint_state_cdr(enc.stamp_ns, est.z[:2], est.z[2:],
                                       [enc.effort[0], 0.0])
            marks.append(time.perf_counter())
            msg = decode_joint_state(estimate)                  # T-NMPC, feedback phase
            t = msg.stamp_ns / 1e9
            z = np.array([*msg.position[:2], *msg.velocity[:2]])
            out = tnmpc.feedback(t, z)
            proposal = torque_cdr(msg.stamp_ns, out.u)
            marks.append(time.perf_counter())
            msg, got = decode_joint_state(estimate), decode_joint_state(proposal)  # supervisor
            z = np.array([*msg.position[:2], *msg.velocity[:2]])
            stabiliser = Proposal(got.effort[0], True)
            supervisor.needs(z, stabiliser)
            decision = supervisor.decide(z, True, None, stabiliser, "estimate degraded")
            command = torque_cdr(msg.stamp_ns, decision.torque_nm)
            marks.append(time.perf_counter())
            tnmpc.prepare(t + tnmpc.ts)
            if k >= warm_up:
                for name, start, end in zip(times, marks, marks[1:]):
                    times[name].append((end - start) * 1e6)
        if abs(sim.state[1]) > 0.2:
            raise RuntimeError(f"the closed loop of the floor fell (theta1 {sim.state[1]:.2f} "
                               "rad): its timings would not be the balancing loop's")
    finally:
        sim.close()
    return {name: _percentiles(t) for name, t in times.items()}


# ---- the floor ----------------------------------------------------------------------------
def loop_floor(plant_file: str = "paper", periods: int = 1000, priority: int = 20,
               domain_id: int | None = None) -> dict:
    """The floor of the lockstep period and of the real-time latency (see the module's doc):
    rings and computation measured here, in ms (each part's median, summed)."""
    from interfaces.plant_params import load_plant_params
    from interfaces.ros_env import private_domain_id

    domain = domain_id if domain_id is not None else private_domain_id()
    plant = load_plant_params(plant_file)
    ts_ms = plant.control_period_s * 1e3
    physics = {"physics_step_s": 1.0 / plant.physics_rate_hz,
               "steps_per_period": round(plant.physics_rate_hz * plant.control_period_s)}
    lockstep_ring = _percentiles(ring_laps_ms(periods, paced=False, priority=0,
                                              domain_id=domain, **physics))
    realtime_ring = _percentiles(ring_laps_ms(periods, paced=True, priority=priority,
                                              domain_id=domain, **physics))
    work = compute_us(plant_file)
    loop = sum(work[n]["p50"] for n in ("estimator", "tnmpc", "supervisor")) / 1e3
    period = lockstep_ring["p50"] + work["plant"]["p50"] / 1e3 + loop
    return {"ring_lockstep_ms": lockstep_ring, "ring_realtime_ms": realtime_ring,
            "compute_us": work, "period_ms_p50": period, "real_time_factor": ts_ms / period,
            "latency_ms_p50": realtime_ring["p50"] + loop,
            "latency_ms_p99": realtime_ring["p99"] + loop}


def floor_table(floor: dict) -> str:
    """The floor as a markdown table and its two bounds."""
    lines = ["| part | p50 | p99 | max |", "|---|---|---|---|"]
    for key, label in (("ring_lockstep_ms", "four-hop ring, back to back (lockstep), ms"),
                       ("ring_realtime_ms", "four-hop ring, paced by the physics steps "
                                            "(real time), ms")):
        r = floor[key]
        lines.append(f"| {label} | {r['p50']:.3f} | {r['p99']:.3f} | {r['max']:.3f} |")
    for name, label in (("plant", "plant's period (10 physics steps, samples, CDR)"),
                        ("estimator", "estimator's period (decode, EKF, encode)"),
                        ("tnmpc", "T-NMPC feedback phase (decode, solve, encode)"),
                        ("supervisor", "supervisor's decision (decode, decide, encode)")):
        w = floor["compute_us"][name]
        lines.append(f"| {label}, µs | {w['p50']:.0f} | {w['p99']:.0f} | {w['max']:.0f} |")
    lines.append("")
    lines.append("Floor (the parts' p50s summed): lockstep period "
                 f"{floor['period_ms_p50']:.2f} ms, "
                 f"so real-time factor ≤ {floor['real_time_factor']:.1f}; real-time latency "
                 f"≥ {floor['latency_ms_p50']:.2f} ms (p50), ≥ {floor['latency_ms_p99']:.2f} ms "
                 "(the paced ring's p99 plus the computation's p50)")
    return "\n".join(lines)


RING_LAPS = 1000


def add_arguments(parser) -> None:
    parser.add_argument("--periods", type=int, default=RING_LAPS,
                        help=f"laps of each ring (default {RING_LAPS})")
    parser.add_argument("--json", metavar="FILE", default=None,
                        help="also write the numbers as JSON to FILE")


def bench(args) -> int:
    """args: periods, json, plant."""
    from interfaces.plant_params import rig_file_or_exit

    floor = loop_floor(str(rig_file_or_exit(args.plant)), args.periods)
    print(floor_table(floor))
    if args.json:
        Path(args.json).write_text(json.dumps(floor, indent=2) + "\n")
    return 0


def main(argv: list[str] | None = None) -> int:
    """``python -m ros_ws.bench.loop_floor``: the bench, or (--stage) one process of a ring."""
    import argparse

    parser = argparse.ArgumentParser(prog="furuta bench floor", description=__doc__.splitlines()[0])
    parser.add_argument("--stage", type=int, default=None, help=argparse.SUPPRESS)
    parser.add_argument("--paced", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--priority", type=int, default=20, help=argparse.SUPPRESS)
    parser.add_argument("--physics-step-s", type=float, default=1e-3, help=argparse.SUPPRESS)
    parser.add_argument("--steps-per-period", type=int, default=10, help=argparse.SUPPRESS)
    add_arguments(parser)
    parser.add_argument("--plant", default="paper", metavar="NAME_OR_PATH")
    args = parser.parse_args(argv)
    if args.stage is not None:
        return _stage(args.stage, args.periods, args.paced, args.priority, args.physics_step_s,
                      args.steps_per_period)
    return bench(args)


if __name__ == "__main__":
    sys.exit(main())
