"""Controller nodes: swing-up, T-NMPC and LMPC, each answering every estimate with a proposal.

A stabiliser that is not the supervisor's active controller follows each estimate (the T-NMPC
in shadow mode: z̄ = ẑ with its plan kept warm; the LMPC: from the applied torque), so the
proposal it publishes at the moment of hand-over is the one it would give from there.
"""
from __future__ import annotations

import time
from abc import ABC, abstractmethod
from collections import deque
from dataclasses import dataclass

import numpy as np
from diagnostic_msgs.msg import DiagnosticStatus
from rclpy.node import Node

from control_nodes.delay import DelayCompensation
from control_nodes.lmpc import LinearMpc, load_lmpc_design
from control_nodes.nmpc_swing_up import NmpcSwingUp, load_nmpc_swing_up_config
from control_nodes.reference import ArmBranch, ReferenceSettings
from control_nodes.swing_up import load_identification_excitation, load_swing_up_laws
from control_nodes.tnmpc import TubeNmpc, load_tnmpc_config
from interfaces.histogram import StepTimeHistogram
from interfaces.paths import LMPC_FILE, SWING_UP_FILE, TNMPC_FILE
from interfaces.plant_params import PlantFileSetting, load_plant_params
from interfaces.ros import contract as c
from interfaces.ros.node import (
    SpinParameters,
    declare_settings,
    diagnostics,
    joint_state_cdr,
    run_node,
    subscribe_decoded,
    torque_cdr,
)
from interfaces.scheduling import set_fifo
from interfaces.settings import setting
from interfaces.wire import JointStateData, decode_joint_state

DIAGNOSTICS_EVERY = 10
STATE_KEYS = ("theta0", "theta1", "dtheta0", "dtheta1")


@dataclass(frozen=True)
class StabilizerParameters(PlantFileSetting):
    active_mode: str = setting("stabilize", "the supervisor's mode in which this stabiliser is "
                               "in charge", choices=("stabilize", "fallback"))
    delay_compensation_s: float = setting(0.0, "the command delay to compensate: answer for the "
                                          "estimate predicted over it (control_nodes.delay); "
                                          "0: none", lo=0.0, hi=0.1)


@dataclass(frozen=True)
class SwingUpParameters(PlantFileSetting):
    controller: str = setting("fuzzy", "fuzzy (the paper's, energy-guarded), table_only (Table "
                              "2 alone), energy, nmpc (tracking the minimum-time plan), or "
                              "identify (free swing, a chirp, then fuzzy: the identification "
                              "run)", choices=("fuzzy", "energy", "table_only", "nmpc",
                                               "identify"))
    swing_up_file: str = setting(str(SWING_UP_FILE), "the swing-up laws' parameter file")


@dataclass(frozen=True)
class TnmpcParameters(StabilizerParameters):
    tnmpc_file: str = setting(str(TNMPC_FILE), "the T-NMPC's parameter file")


@dataclass(frozen=True)
class LmpcParameters(StabilizerParameters):
    lmpc_file: str = setting(str(LMPC_FILE), "the LMPC's parameter file")


class ControllerNode(Node, ABC):
    """Shared wiring; subclasses build their controller in ``setup()`` and implement
    ``compute(t, z, applied_torque) -> (u, extra, health)``. The topics are created only once
    the controller is built, so a node that shows up in the graph is ready to answer.
    ``PARAMETERS``: the settings classes its parameters are declared from."""

    kind = ""
    PARAMETERS: tuple = ()

    def __init__(self, **kwargs) -> None:
        super().__init__(self.kind, **kwargs)
        self.parameters = declare_settings(self, self.PARAMETERS[0])
        self.plant = load_plant_params(self.parameters.plant_file)
        self.active = False               # in charge: the supervisor commands this proposal
        self.in_charge_modes = self.in_charge()
        self.realtime_priority = 0        # SCHED_FIFO priority granted (start_spinning), or 0
        self._ranked_active: bool | None = None     # in charge, as its priority says
        self.solve_times_us: deque[float] = deque(maxlen=DIAGNOSTICS_EVERY)
        # every step while in charge, over the run: wall time, and the thread's CPU time in
        # the same intervals (wall above CPU: the step waited for a core)
        self.step_wall_us, self.step_cpu_us = StepTimeHistogram(), StepTimeHistogram()
        self.count = 0
        delay = getattr(self.parameters, "delay_compensation_s", 0.0)
        self.compensation = (DelayCompensation(self.plant, self.plant.control_period_s, delay)
                             if delay > 0.0 else None)
        self.setup()
        self.pub = self.create_publisher(c.PROPOSALS[self.kind].type, c.PROPOSALS[self.kind].name,
                                         c.PROPOSALS[self.kind].qos)
        self.diag = self.create_publisher(c.DIAGNOSTICS.type, c.DIAGNOSTICS.name,
                                          c.DIAGNOSTICS.qos)
        self.create_outputs()
        # the mode first: an executor takes ready subscriptions in the order they were made, so
        # a mode and the estimate it was published before, both waiting, are taken in that
        # order (lockstep runs repeat exactly only so, also on a machine too busy to wake the
        # node between the two)
        self.create_subscription(c.MODE.type, c.MODE.name, self._on_mode, c.MODE.qos)
        subscribe_decoded(self, c.ESTIMATE, decode_joint_state, self._on_estimate)

    def in_charge(self) -> tuple[str, ...]:
        """The supervisor's modes in which this controller is in charge (a stabiliser: the
        parameter active_mode, stabilize or fallback)."""
        return (self.parameters.active_mode,)

    def _on_mode(self, msg) -> None:
        self.active = msg.data in self.in_charge_modes
        if self.realtime_priority > 1 and self.active != self._ranked_active:
            # the controller in charge runs at the loop's priority and the others one below,
            # so on two cores their answers never hold up the one that is commanded
            set_fifo(self.realtime_priority if self.active else self.realtime_priority - 1)
            self._ranked_active = self.active

    def _on_estimate(self, msg: JointStateData) -> None:
        ns = self.stamp_ns = msg.stamp_ns
        z = np.array([*msg.position[:2], *msg.velocity[:2]], dtype=float)
        applied = msg.effort[0] if msg.effort else 0.0
        start, cpu_start = time.perf_counter(), time.thread_time()
        t = ns / 1e9
        if self.compensation is not None:       # answer for when the command will act
            z, t = self.compensation.predict(z), t + self.compensation.delay_s
        u, health = self.compute(t, z, applied)
        if self.compensation is not None:
            self.compensation.record(u if u is not None else applied)
        computed, cpu_computed = time.perf_counter(), time.thread_time()
        self.pub.publish(torque_cdr(ns, u))
        self.publish_extras(t)          # off the sensor-to-command path, as is the preparation
        prepare_start, cpu_prepare_start = time.perf_counter(), time.thread_time()
        self.prepare_next(t)
        wall_us = (computed - start + time.perf_counter() - prepare_start) * 1e6
        self.solve_times_us.append(wall_us)
        if self.active:
            self.step_wall_us.add(wall_us)
            self.step_cpu_us.add((cpu_computed - cpu_start + time.thread_time()
                                  - cpu_prepare_start) * 1e6)
        self.count += 1
        if self.count % DIAGNOSTICS_EVERY == 0:
            times = np.array(self.solve_times_us)
            values = {"solve_time_us_p50": float(np.percentile(times, 50)),
                      "solve_time_us_p99": float(np.percentile(times, 99)),
                      "solve_time_us_max": float(times.max()), "window_samples": len(times),
                      "active": self.active, **self._run_step_times(), **health}
            problem = self.problem()
            self.diag.publish(diagnostics(
                ns, self.kind, values, message=problem or "ok",
                level=DiagnosticStatus.WARN if problem else DiagnosticStatus.OK))

    def _run_step_times(self) -> dict:
        """Percentiles of every step while in charge so far (the window's p99 above is its
        largest sample or near it: a run's p99 needs the whole run)."""
        if not self.step_wall_us.count:
            return {}
        return {"run_step_us_p50": self.step_wall_us.percentile(50),
                "run_step_us_p99": self.step_wall_us.percentile(99),
                "run_step_cpu_us_p50": self.step_cpu_us.percentile(50),
                "run_step_cpu_us_p99": self.step_cpu_us.percentile(99),
                "run_steps": self.step_wall_us.count}

    @abstractmethod
    def setup(self) -> None:
        """Declare the controller's parameters and build it (before any topic exists)."""

    @abstractmethod
    def compute(self, t: float, z: np.ndarray, applied: float):
        """(torque N*m, or None for no valid torque; health dict of scalars) for estimate z."""

    def create_outputs(self) -> None:
        """Publishers of the controller's own beside its proposal and diagnostics."""

    def problem(self) -> str:
        """What is wrong, for the diagnostics' level and message ('' = nothing)."""
        return ""

    def prepare_next(self, t: float) -> None:
        """Work for the next sample that can wait until this one's proposal is out (timed with
        the computation: the solve time is the controller's, not its publishing)."""

    def publish_extras(self, t: float) -> None:
        """Messages of the controller's own beside its proposal, after the proposal."""


class SwingUpNode(ControllerNode):
    kind = "swing_up"
    PARAMETERS = (SwingUpParameters, SpinParameters)

    def in_charge(self) -> tuple[str, ...]:
        return ("swing_up",)

    def setup(self) -> None:
        path = self.parameters.swing_up_file
        fuzzy, energy, guarded = load_swing_up_laws(self.plant, path)
        self.nmpc = None
        if self.parameters.controller == "nmpc":
            self.nmpc = NmpcSwingUp(self.plant, load_nmpc_swing_up_config(self.plant, path))
            self.get_logger().info(f"NMPC swing-up ready (code: {self.nmpc.codegen}), plan "
                                   f"{self.nmpc.plan.duration_s:.2f} s")
        self.law = {"fuzzy": guarded, "energy": energy, "table_only": fuzzy,
                    "nmpc": self.nmpc}.get(self.parameters.controller)
        self.timed = None                # a law of the run's clock as well as the state
        if self.parameters.controller == "identify":
            self.timed = load_identification_excitation(self.plant, path)

    def compute(self, t, z, applied):
        if self.timed is not None:
            return self.timed.torque_at(t, z), {}
        if self.nmpc is None:
            return self.law.torque(z), {}
        if not self.active:              # a proposal for a release, and afresh when in charge
            return self.nmpc.follow(z), {"qp_status": "following", "slack": 0.0,
                                         "plan_phase": self.nmpc.phase,
                                         "plan_mirror": self.nmpc.mirror,
                                         "rephased": self.nmpc.rephased}
        u = self.nmpc.feedback(z)
        rti = self.nmpc.rti
        return u, {"qp_status": rti.status, "slack": rti.slack, "plan_phase": self.nmpc.phase,
                   "plan_mirror": self.nmpc.mirror, "rephased": self.nmpc.rephased}

    def prepare_next(self, t):
        if self.nmpc is not None:
            self.nmpc.prepare()


class TnmpcNode(ControllerNode):
    kind = "tnmpc"
    PARAMETERS = (TnmpcParameters, ReferenceSettings, SpinParameters)

    def setup(self) -> None:
        self.reference = declare_settings(self, ReferenceSettings).build(self.plant)
        config = load_tnmpc_config(self.plant, self.parameters.tnmpc_file)
        self.ctrl = TubeNmpc(self.plant, config, self.reference)
        self.branch = ArmBranch()
        self.get_logger().info(f"T-NMPC ready (code: {self.ctrl.codegen}), tube W_e "
                               f"{np.round(self.ctrl.sets.w_half, 6).tolist()}")
        self.arm_rate_upper = self.ctrl.config.state_limits[2] - self.ctrl.sets.d_half[2]

    def create_outputs(self) -> None:
        t, r = c.TNMPC_DECOMPOSITION, c.TNMPC_REFERENCE
        self.decomposition = self.create_publisher(t.type, t.name, t.qos)
        self.reference_pub = self.create_publisher(r.type, r.name, r.qos)

    def compute(self, t, z, applied):
        z = self.branch(self.reference, t, z, self.active)
        out = self.ctrl.feedback(t, z) if self.active else self.ctrl.shadow(t, z)
        self._last = out
        health = {"qp_status": out.qp_status, "plan_ok": out.plan_ok,
                  "qp_failed_in_a_row": self.ctrl.failed_in_a_row,
                  "recentres": self.ctrl.recentre_count, "guess_restarts": self.ctrl.guess_restarts,
                  "actuator_clips": self.ctrl.actuator_clips, "slack": out.slack,
                  **{f"tube_half_width_{name}": float(v) for name, v in
                     zip(STATE_KEYS, out.tube_half_widths)},
                  "input_upper_nm": out.input_upper_nm,
                  "arm_rate_upper_rad_s": self.arm_rate_upper}
        return (out.u if out.plan_ok else None), health

    def publish_extras(self, t):
        """The decomposition and the reference at this sample."""
        out = self._last
        self.decomposition.publish(joint_state_cdr(
            self.stamp_ns, (), effort=(out.u_ff, out.u_nm, out.u_co, out.input_upper_nm),
            names=c.DECOMPOSITION_NAMES))
        zr, ur = self.reference.at(np.array([t]))
        self.reference_pub.publish(joint_state_cdr(self.stamp_ns, zr[0, :2], zr[0, 2:],
                                                   (float(ur[0]), 0.0)))

    def prepare_next(self, t):
        """RTI's preparation phase: linearise and condense for t + Ts."""
        self.ctrl.prepare(t + self.ctrl.ts)

    def problem(self) -> str:
        if not self._last.plan_ok:
            return f"no valid plan: {self.ctrl.failed_in_a_row} QPs failed in a row"
        return "QP failed; on the shifted plan" if not self._last.success else ""


class LmpcNode(ControllerNode):
    kind = "lmpc"
    PARAMETERS = (LmpcParameters, ReferenceSettings, SpinParameters)

    def setup(self) -> None:
        self.reference = declare_settings(self, ReferenceSettings).build(self.plant)
        design = load_lmpc_design(self.plant, self.parameters.lmpc_file)
        self.ctrl = LinearMpc(self.plant, design)
        self.branch = ArmBranch()

    def compute(self, t, z, applied):
        z = self.branch(self.reference, t, z, self.active)
        if not self.active:
            self.ctrl.reset(applied)
        u = self.ctrl.torque(t, z, self.reference)
        return u, {"saturated": self.ctrl.saturated}


def main_swing_up(args=None) -> int:
    return run_node(SwingUpNode, args)


def main_tnmpc(args=None) -> int:
    return run_node(TnmpcNode, args)


def main_lmpc(args=None) -> int:
    return run_node(LmpcNode, args)
