"""Supervisor node: the only writer of the plant's torque command.

For each estimate (stamp t_k) it waits for the swing-up's, the stabiliser's (and the fallback
stabiliser's, if one is configured) proposals stamped t_k, decides with control_nodes.supervisor
and publishes the command stamped t_k. Its watchdog (one-shot wall-clock timers, armed only
while something is due): a proposal that has
not come within proposal_timeout_s, or an estimate that has not come within estimate_timeout_s
after the plant's clock moved to t_k, leads to a decision without it (the fallback, or the safe
action: zero torque for t_k), logged on supervisor/events and the mode. A controller whose
proposal timed out is not waited for again until it proposes again (a restarted node).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from diagnostic_msgs.msg import DiagnosticStatus
from rclpy.node import Node
from std_msgs.msg import String

from control_nodes.supervisor import (
    Decision,
    Mode,
    Proposal,
    Supervisor,
    SupervisorSettings,
    resolve_rates,
)
from control_nodes.tnmpc import CertifiedRegion, load_tnmpc_config
from interfaces.config import ConfigError
from interfaces.paths import TNMPC_FILE
from interfaces.plant_params import PlantFileSetting, load_plant_params
from interfaces.ros import contract as c
from interfaces.ros.node import (
    SpinParameters,
    declare_settings,
    diagnostics,
    run_node,
    subscribe_decoded,
    torque_cdr,
)
from interfaces.settings import setting
from interfaces.units import ns_from_stamp
from interfaces.wire import JointStateData, decode_clock, decode_joint_state

HEALTH_EVERY = 100     # decisions between two statuses on /diagnostics (1 s at 100 Hz)
LIVE_WAIT_S = 60.0     # wall: the longest wait for an answer from a node that is alive

@dataclass(frozen=True)
class SupervisorNodeParameters(PlantFileSetting):
    stabilizer: str = setting("tnmpc", "the stabiliser in charge after a hand-over",
                              choices=c.STABILIZERS)
    fallback: str = setting("", "a second stabiliser, in charge while the first is silent "
                            "('': none)", choices=("", *c.STABILIZERS))
    proposal_timeout_s: float = setting(0.5, "wall clock: a proposal later than this after its "
                                        "estimate is missing", lo=1e-4, hi=60.0)
    estimate_timeout_s: float = setting(0.5, "wall clock: an estimate later than this after the "
                                        "plant's clock moved is missing", lo=1e-4, hi=60.0)
    wait_while_alive: bool = setting(True, "wait for a proposal or estimate from a node that is "
                                     "alive (its writer's liveliness) up to LIVE_WAIT_S "
                                     "instead of the timeouts above: lockstep, where a busy "
                                     "machine must slow a run down, never change it; "
                                     "real-time runs set false")
    tnmpc_file: str = setting(str(TNMPC_FILE), "the T-NMPC's parameter file: the catch zone and "
                              "the release angle must lie in the region its certificate covers")


class SupervisorNode(Node):
    PARAMETERS = (SupervisorNodeParameters, SupervisorSettings, SpinParameters)

    def __init__(self, **kwargs) -> None:
        super().__init__("supervisor", **kwargs)
        node, plant, settings = self._settings()
        self.stabilizer, self.fallback = node.stabilizer, node.fallback or None
        self.proposal_timeout_s = node.proposal_timeout_s
        self.estimate_timeout_s = node.estimate_timeout_s
        self.wait_while_alive = node.wait_while_alive
        self.alive: dict[str, int] = {}      # topic's writers alive: each controller, estimator
        self.logic = Supervisor(settings, plant.control_period_s)
        self.torque_limit_nm = plant.torque_limit_nm
        self.estimates: dict[int, np.ndarray] = {}
        self.estimate_wall: dict[int, float] = {}
        self.proposals: dict[str, dict[int, Proposal]] = {
            name: {} for name in ("swing_up", self.stabilizer, self.fallback) if name}
        self.silent: set[str] = set()       # controllers whose proposal timed out
        self.degraded = False
        self.last_commanded_ns = -1
        self.clock_ns = None
        self.clock_wall = 0.0
        self.decisions = 0
        self._make_topics()
        self._proposal_due, self._estimate_due = self._make_watchdog()
        self.mode_pub.publish(String(data=self.logic.mode.value))

    def _settings(self):
        """(node settings, plant, supervisor settings), checked: the zone lies in the region
        the T-NMPC's certificate covers, the hysteresis is one, the fallback is another
        stabiliser. Unset rates come from that region."""
        node = declare_settings(self, SupervisorNodeParameters)
        plant = load_plant_params(node.plant_file)
        region = CertifiedRegion.of(load_tnmpc_config(plant, node.tnmpc_file))
        rates = resolve_rates(SupervisorSettings(), region.release_rate(math.nan),
                              plant.estimate_error_half_widths[3])
        settings = declare_settings(self, SupervisorSettings, {
            "release_rate_rad_s": rates.release_rate_rad_s,
            "catch_rate_rad_s": rates.catch_rate_rad_s})
        if node.fallback == node.stabilizer:
            raise ConfigError("node 'supervisor': parameter 'fallback' must differ from "
                              "'stabilizer'")
        if settings.release_angle_rad < settings.catch_angle_rad:
            raise ConfigError("node 'supervisor': parameter 'release_angle_rad' must be at least "
                              "'catch_angle_rad' (the hysteresis)")
        outside = region.admits_catch_zone(settings.catch_angle_rad, settings.catch_rate_rad_s,
                                           settings.release_angle_rad,
                                           settings.release_rate_rad_s)
        if outside:
            raise ConfigError(f"node 'supervisor': {outside} ({node.tnmpc_file}: widen the "
                              "certificate's region first)")
        return node, plant, settings

    def _make_topics(self) -> None:
        self.cmd = self.create_publisher(c.COMMAND.type, c.COMMAND.name, c.COMMAND.qos)
        self.mode_pub = self.create_publisher(c.MODE.type, c.MODE.name, c.MODE.qos)
        self.events = self.create_publisher(c.SUPERVISOR_EVENTS.type, c.SUPERVISOR_EVENTS.name,
                                            c.SUPERVISOR_EVENTS.qos)
        # the estimator's health first: published before the estimate it judges, both may wait
        # together on a busy machine, and an executor takes them in the order made here
        self.create_subscription(c.DIAGNOSTICS.type, c.DIAGNOSTICS.name, self._on_diagnostics,
                                 c.DIAGNOSTICS.qos)
        subscribe_decoded(self, c.ESTIMATE, decode_joint_state, self._on_estimate,
                          on_liveliness=lambda n: self.alive.__setitem__("estimator", n))
        self.health = self.create_publisher(c.DIAGNOSTICS.type, c.DIAGNOSTICS.name,
                                            c.DIAGNOSTICS.qos)
        for name in self.proposals:
            subscribe_decoded(self, c.PROPOSALS[name], decode_joint_state,
                              lambda m, n=name: self._on_proposal(n, m),
                              on_liveliness=lambda k, n=name: self.alive.__setitem__(n, k))
        subscribe_decoded(self, c.CLOCK, decode_clock, self._on_clock)

    def _make_watchdog(self):
        """One-shot wall-clock timers, armed by an estimate (its proposals are due within
        proposal_timeout_s) and by the plant's clock (its estimate within estimate_timeout_s)."""
        timers = []
        for timeout in (self.proposal_timeout_s, self.estimate_timeout_s):
            timer = self.create_timer(timeout, self._watchdog, clock=self._wall_clock())
            timer.cancel()
            timers.append(timer)
        return timers

    def _wall_clock(self):
        from rclpy.clock import Clock, ClockType

        return Clock(clock_type=ClockType.STEADY_TIME)

    # ---- inputs ----------------------------------------------------------------------------
    def _on_clock(self, ns: int) -> None:
        if self.clock_ns is None or ns > self.clock_ns:
            self.clock_ns, self.clock_wall = ns, time.monotonic()
            if ns > self.last_commanded_ns and ns not in self.estimates:
                self._estimate_due.reset()      # counts from this clock

    def _on_diagnostics(self, msg) -> None:
        """The estimator's status: degraded while its level is not OK; or, for one period, that
        it has no estimate for it (the safe action for that period then, without waiting)."""
        for status in msg.status:
            if status.name != "estimator":
                continue
            if any(v.key == c.NO_ESTIMATE_KEY and v.value == "False" for v in status.values):
                self._no_estimate(ns_from_stamp(msg.header.stamp))
            else:
                self.degraded = status.level != DiagnosticStatus.OK

    def _no_estimate(self, ns: int) -> None:
        if ns <= self.last_commanded_ns or ns in self.estimates:
            return
        decision = self.logic.decide(np.zeros(4), False, None, None,
                                     f"no estimate for t = {ns / 1e9:.2f} s")
        self._command(ns, decision)
        self._rearm()

    def _on_estimate(self, msg: JointStateData) -> None:
        ns = msg.stamp_ns
        if ns <= self.last_commanded_ns:
            return
        self.estimates[ns] = np.array([*msg.position[:2], *msg.velocity[:2]])
        self.estimate_wall[ns] = time.monotonic()
        self._try_decide(ns)
        self._rearm()

    def _on_proposal(self, name: str, msg: JointStateData) -> None:
        ns = msg.stamp_ns
        torque = msg.effort[0] if len(msg.effort) == 1 else float("nan")   # empty: failed
        self.proposals[name][ns] = Proposal(torque, bool(np.isfinite(torque)))
        if name in self.silent:
            self.silent.discard(name)
            self.get_logger().info(f"'{name}' proposes again (t = {ns / 1e9:.2f} s)")
        self._try_decide(ns)

    # ---- deciding --------------------------------------------------------------------------
    def _waited_out(self, name: str, waited_s: float) -> bool:
        """Has the answer of ``name`` been waited for long enough: past its timeout if the node
        is gone (or liveliness is not waited on), past LIVE_WAIT_S if it is alive."""
        alive = self.wait_while_alive and self.alive.get(name, 0) > 0
        return waited_s > LIVE_WAIT_S if alive else True

    def _try_decide(self, ns: int, force: bool = False, waited_s: float = 0.0) -> None:
        if ns not in self.estimates or ns <= self.last_commanded_ns:
            return
        got = {name: store.get(ns) for name, store in self.proposals.items()}
        roles = {"swing_up": "swing_up", self.stabilizer: "stabilizer"}
        if self.fallback:
            roles[self.fallback] = "fallback"
        needed = self.logic.needs(self.estimates[ns], got[self.stabilizer])
        waiting = [n for n, p in got.items()
                   if p is None and n not in self.silent and roles[n] in needed]
        if waiting and not (force and all(self._waited_out(n, waited_s) for n in waiting)):
            return
        for name in waiting:       # forced: these timed out
            self.silent.add(name)
            self.get_logger().warning(f"no proposal from '{name}' for t = {ns / 1e9:.2f} s")
        decision = self.logic.decide(self.estimates[ns], not self.degraded, got["swing_up"],
                                     got[self.stabilizer], "estimate degraded",
                                     got.get(self.fallback) if self.fallback else None)
        self._command(ns, decision)

    def _command(self, ns: int, decision: Decision) -> None:
        limit = self.torque_limit_nm
        if decision.switched:
            # the mode before the command: the next estimate, which the command causes, then
            # reaches each controller after the mode it is to be answered in (lockstep runs
            # repeat exactly only so; published after, a busy machine let them cross)
            self.mode_pub.publish(String(data=decision.mode.value))
        self.cmd.publish(torque_cdr(ns, min(max(decision.torque_nm, -limit), limit)))
        self.last_commanded_ns = ns
        if decision.switched:
            level = DiagnosticStatus.WARN if decision.mode == Mode.SAFE else DiagnosticStatus.OK
            self.events.publish(diagnostics(ns, "supervisor", {"mode": decision.mode.value,
                                                                "reason": decision.reason},
                                            level=level, message=decision.reason))
            self.get_logger().info(f"t = {ns / 1e9:.2f} s: {decision.mode.value} "
                                   f"({decision.reason})")
        self.decisions += 1
        if self.decisions % HEALTH_EVERY == 0:
            safe = decision.mode == Mode.SAFE
            self.health.publish(diagnostics(
                ns, "supervisor", {"mode": decision.mode.value, "switches": self.logic.switches,
                                   "decisions": self.decisions, "silent": len(self.silent),
                                   "estimate_degraded": self.degraded},
                level=DiagnosticStatus.WARN if safe or self.silent else DiagnosticStatus.OK,
                message="safe: zero torque" if safe else "ok"))
        for store in (self.estimates, self.estimate_wall, *self.proposals.values()):
            for old in [k for k in store if k <= ns]:
                del store[old]
        self._rearm()
        # in real time the next period may be waiting already, for a controller this decision
        # found silent: decide it now rather than after its own timeout (or never, if a later
        # period is decided first)
        for later in sorted(self.estimates):
            self._try_decide(later)

    def _watchdog(self) -> None:
        self._proposal_due.cancel()
        self._estimate_due.cancel()
        now = time.monotonic()
        for ns, wall in list(self.estimate_wall.items()):
            if now - wall > self.proposal_timeout_s:
                self._try_decide(ns, force=True, waited_s=now - wall)
        if self.clock_ns is not None and self.clock_ns > self.last_commanded_ns \
                and self.clock_ns not in self.estimates \
                and now - self.clock_wall > self.estimate_timeout_s \
                and self._waited_out("estimator", now - self.clock_wall):
            decision = self.logic.decide(np.zeros(4), False, None, None,
                                         f"no estimate for t = {self.clock_ns / 1e9:.2f} s")
            self._command(self.clock_ns, decision)
        self._rearm()

    def _rearm(self) -> None:
        """Keep each one-shot armed while something it guards is outstanding."""
        if self.estimates and self._proposal_due.is_canceled():
            self._proposal_due.reset()
        elif not self.estimates and not self._proposal_due.is_canceled():
            self._proposal_due.cancel()
        waiting = (self.clock_ns is not None and self.clock_ns > self.last_commanded_ns
                   and self.clock_ns not in self.estimates)
        if waiting and self._estimate_due.is_canceled():
            self._estimate_due.reset()
        elif not waiting and not self._estimate_due.is_canceled():
            self._estimate_due.cancel()


def main(args: list[str] | None = None) -> int:
    return run_node(SupervisorNode, args)
