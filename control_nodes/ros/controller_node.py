"""Controller nodes: swing-up, T-NMPC and LMPC, each answering every estimate with a proposal.

A stabiliser that is not the supervisor's active controller restarts itself from each estimate
(the T-NMPC: z̄ = ẑ; the LMPC: from the applied torque), so the proposal it publishes at the
moment of hand-over is the one it would give from there.
"""
from __future__ import annotations

import math
import time
from abc import ABC, abstractmethod
from collections import deque

import numpy as np
from rclpy.node import Node

from control_nodes.lmpc import DEFAULT_LMPC_FILE, LinearMpc, load_lmpc_design
from control_nodes.reference import ArmOscillation, Upright
from interfaces.ros.node import (declare, diagnostics, run_node, subscribe_decoded,
                                     torque_cdr)
from interfaces.scheduling import set_fifo
from control_nodes.swing_up import DEFAULT_SWING_UP_FILE, load_swing_up_laws
from control_nodes.tnmpc import DEFAULT_TNMPC_FILE, TubeNmpc, load_tnmpc_config
from interfaces.ros import contract as c
from interfaces.plant_params import DEFAULT_PLANT_FILE, load_plant_params
from interfaces.units import wrap_angle
from interfaces.wire import JointStateData, decode_joint_state

DIAGNOSTICS_EVERY = 10


class ControllerNode(Node, ABC):
    """Shared wiring; subclasses build their controller in ``setup()`` and implement
    ``compute(t, z, applied_torque) -> (u, extra, health)``. The topics are created only once
    the controller is built, so a node that shows up in the graph is ready to answer."""

    kind = ""

    def __init__(self, **kwargs) -> None:
        super().__init__(self.kind, **kwargs)
        self.plant = load_plant_params(declare(self, "plant_file", str(DEFAULT_PLANT_FILE)))
        self.active = False               # in charge: the supervisor commands this proposal
        self.in_charge_modes = self.declare_in_charge_modes()
        self.realtime_priority = 0        # SCHED_FIFO priority granted (start_spinning), or 0
        self._ranked_active: bool | None = None     # in charge, as its priority says
        self.solve_times_us: deque[float] = deque(maxlen=DIAGNOSTICS_EVERY)
        self.count = 0
        self.setup()
        self.pub = self.create_publisher(c.PROPOSALS[self.kind].type, c.PROPOSALS[self.kind].name,
                                         c.PROPOSALS[self.kind].qos)
        diag = c.CONTROLLER_DIAGNOSTICS[self.kind]
        self.diag = self.create_publisher(diag.type, diag.name, diag.qos)
        subscribe_decoded(self, c.ESTIMATE, decode_joint_state, self._on_estimate)
        self.create_subscription(c.MODE.type, c.MODE.name, self._on_mode, c.MODE.qos)

    def declare_in_charge_modes(self) -> tuple[str, ...]:
        """The supervisor's modes in which this controller is in charge (a stabiliser: the
        parameter active_mode, stabilize or fallback)."""
        return (declare(self, "active_mode", "stabilize", choices=("stabilize", "fallback")),)

    def _on_mode(self, msg) -> None:
        self.active = msg.data in self.in_charge_modes
        if self.realtime_priority > 1 and self.active != self._ranked_active:
            # the controller in charge runs at the loop's priority and the others one below,
            # so on two cores their answers never hold up the one that is commanded
            set_fifo(self.realtime_priority if self.active else self.realtime_priority - 1)
            self._ranked_active = self.active

    def _on_estimate(self, msg: JointStateData) -> None:
        ns = msg.stamp_ns
        z = np.array([*msg.position[:2], *msg.velocity[:2]], dtype=float)
        applied = msg.effort[0] if msg.effort else 0.0
        start = time.perf_counter()
        u, extra, health = self.compute(ns / 1e9, z, applied)
        computed = time.perf_counter()
        self.pub.publish(torque_cdr(ns, u, extra))
        prepare_start = time.perf_counter()
        self.prepare_next(ns / 1e9)     # off the sensor-to-command path
        self.solve_times_us.append(
            (computed - start + time.perf_counter() - prepare_start) * 1e6)
        self.count += 1
        if self.count % DIAGNOSTICS_EVERY == 0:
            values = {"solve_times_us": " ".join(f"{v:.1f}" for v in self.solve_times_us),
                      "active": self.active, **health}
            self.diag.publish(diagnostics(ns, self.kind, values))

    @abstractmethod
    def setup(self) -> None:
        """Declare the controller's parameters and build it (before any topic exists)."""

    @abstractmethod
    def compute(self, t: float, z: np.ndarray, applied: float):
        """(torque N*m, extra values for the proposal's effort, health dict) for estimate z."""

    def prepare_next(self, t: float) -> None:
        """Work for the next sample that can wait until this one's proposal is out."""


class SwingUpNode(ControllerNode):
    kind = "swing_up"

    def declare_in_charge_modes(self) -> tuple[str, ...]:
        return ("swing_up",)

    def setup(self) -> None:
        which = declare(self, "controller", "fuzzy", choices=("fuzzy", "energy", "table_only"))
        fuzzy, energy, guarded = load_swing_up_laws(
            self.plant, declare(self, "swing_up_file", str(DEFAULT_SWING_UP_FILE)))
        self.law = {"fuzzy": guarded, "energy": energy, "table_only": fuzzy}[which]

    def compute(self, t, z, applied):
        return self.law.torque(z), (), {}


def _reference(node: Node, plant):
    kind = declare(node, "reference", "upright", choices=("upright", "arm_oscillation"))
    amplitude = declare(node, "reference_amplitude_deg", 30.0, lo=0.0, hi=90.0)
    period = declare(node, "reference_period_s", 4.0, lo=0.1, hi=600.0)
    if kind == "upright":
        return Upright()
    return ArmOscillation(plant, math.radians(amplitude), period)


def arm_branch(reference, t: float, z: np.ndarray) -> tuple[np.ndarray, float]:
    """(z with θ1 in (−π, π] and θ0 on the turn nearest its reference, θ0_ref(t)).

    The arm is a continuous joint: after a swing-up it may be a turn or two away from 0.
    """
    ref0 = float(reference.at(np.array([t]))[0][0, 0])
    return np.array([ref0 + wrap_angle(z[0] - ref0), wrap_angle(z[1]), z[2], z[3]]), ref0


class TnmpcNode(ControllerNode):
    kind = "tnmpc"

    def setup(self) -> None:
        self.reference = _reference(self, self.plant)
        config = load_tnmpc_config(self.plant, declare(self, "tnmpc_file", str(DEFAULT_TNMPC_FILE)))
        self.ctrl = TubeNmpc(self.plant, config, self.reference)
        self.get_logger().info(f"T-NMPC ready (code: {self.ctrl.codegen}), tube W_e "
                               f"{np.round(self.ctrl.sets.w_half, 6).tolist()}")
        self.arm_rate_upper = self.ctrl.config.state_limits[2] - self.ctrl.sets.d_half[2]

    def compute(self, t, z, applied):
        z, _ = arm_branch(self.reference, t, z)
        if not self.active:
            self.ctrl.reset(t, z)
        out = self.ctrl.feedback(t, z)
        health = {"qp_status": out.qp_status, "recentres": self.ctrl.recentre_count,
                  "tube_half_widths": " ".join(f"{v:.4g}" for v in out.tube_half_widths),
                  "input_upper_nm": f"{out.input_upper_nm:.4f}",
                  "arm_rate_upper_rad_s": f"{self.arm_rate_upper:.3f}",
                  "ok": out.success}
        return out.u, (out.u_ff, out.u_nm, out.u_co, 1.0 if out.success else 0.0), health

    def prepare_next(self, t):
        """RTI's preparation phase: linearise and condense for t + Ts."""
        self.ctrl.prepare(t + self.ctrl.ts)


class LmpcNode(ControllerNode):
    kind = "lmpc"

    def setup(self) -> None:
        self.reference = _reference(self, self.plant)
        design = load_lmpc_design(self.plant, declare(self, "lmpc_file", str(DEFAULT_LMPC_FILE)))
        self.ctrl = LinearMpc(self.plant, design)

    def compute(self, t, z, applied):
        z, ref0 = arm_branch(self.reference, t, z)
        if not self.active:
            self.ctrl.reset(applied)
        u = self.ctrl.torque(t, z, ref0)
        return u, (), {"saturated": self.ctrl.saturated}


def main_swing_up(args=None) -> int:
    return run_node(SwingUpNode, args)


def main_tnmpc(args=None) -> int:
    return run_node(TnmpcNode, args)


def main_lmpc(args=None) -> int:
    return run_node(LmpcNode, args)
