"""The PyBullet plant: the generated URDF, torque-controlled, with the model's viscous friction."""
from __future__ import annotations

import math
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pybullet

from interfaces.plant_params import PlantParams
from interfaces.urdf import ARM_JOINT, PENDULUM_JOINT, write_urdf


@dataclass
class Push:
    """A force (N) on the pendulum tip from start_s for duration_s.

    frame "world" (ENU) or "arm_link" (x along the arm, y tangential, z up: the same push
    whatever the arm's angle).
    """

    start_s: float
    duration_s: float
    force_n: tuple[float, float, float]
    frame: str = "world"

    def world_force(self, theta0: float) -> tuple[float, float, float]:
        if self.frame == "world":
            return self.force_n
        c0, s0 = math.cos(theta0), math.sin(theta0)
        fx, fy, fz = self.force_n
        return (c0 * fx - s0 * fy, s0 * fx + c0 * fy, fz)

    def active(self, t_s: float) -> bool:
        return self.start_s <= t_s < self.start_s + self.duration_s - 1e-12


@dataclass
class PhysicsState:
    """Joint positions (rad), velocities (rad/s) and accelerations (rad/s², by differencing)."""

    q: np.ndarray = field(default_factory=lambda: np.zeros(2))
    dq: np.ndarray = field(default_factory=lambda: np.zeros(2))
    ddq: np.ndarray = field(default_factory=lambda: np.zeros(2))

    @property
    def z(self) -> np.ndarray:
        """The model's state [θ0, θ1, θ̇0, θ̇1]."""
        return np.concatenate([self.q, self.dq])


class PybulletPlant:
    """One PyBullet world (DIRECT, no GUI) holding the pendulum; several may coexist."""

    def __init__(self, params: PlantParams, z0: Sequence[float] = (0.0, 0.0, 0.0, 0.0)) -> None:
        self.params = params
        self.dt = 1.0 / params.physics_rate_hz
        self.client = pybullet.connect(pybullet.DIRECT)
        pb = dict(physicsClientId=self.client)
        pybullet.setGravity(0.0, 0.0, -params.gravity_m_s2, **pb)
        pybullet.setTimeStep(self.dt, **pb)
        with tempfile.TemporaryDirectory() as tmp:
            urdf = write_urdf(params, Path(tmp) / "furuta.urdf")
            self.body = pybullet.loadURDF(str(urdf), useFixedBase=True,
                                          flags=pybullet.URDF_USE_INERTIA_FROM_FILE, **pb)
        names = {pybullet.getJointInfo(self.body, j, **pb)[1].decode(): j
                 for j in range(pybullet.getNumJoints(self.body, **pb))}
        self.joints = [names[ARM_JOINT], names[PENDULUM_JOINT]]
        for link in range(-1, pybullet.getNumJoints(self.body, **pb)):
            pybullet.changeDynamics(self.body, link, linearDamping=0.0, angularDamping=0.0,
                                    jointDamping=0.0, **pb)
        # Disable the default velocity motors so the joints are free / torque-driven.
        pybullet.setJointMotorControlArray(self.body, self.joints, pybullet.VELOCITY_CONTROL,
                                           forces=[0.0, 0.0], **pb)
        self.friction = np.array([params.arm.viscous_friction_nms,
                                  params.pendulum.viscous_friction_nms])
        self.state = PhysicsState()
        self.reset(z0)

    def reset(self, z0: Sequence[float]) -> None:
        for j, pos, vel in zip(self.joints, z0[:2], z0[2:]):
            pybullet.resetJointState(self.body, j, float(pos), float(vel),
                                     physicsClientId=self.client)
        self.state = self._read(np.zeros(2))

    def _read(self, prev_dq: np.ndarray) -> PhysicsState:
        js = pybullet.getJointStates(self.body, self.joints, physicsClientId=self.client)
        q = np.array([js[0][0], js[1][0]])
        dq = np.array([js[0][1], js[1][1]])
        return PhysicsState(q, dq, (dq - prev_dq) / self.dt)

    def _tip_world(self) -> tuple[float, float, float]:
        pos, orn = pybullet.getLinkState(self.body, self.joints[1], computeForwardKinematics=1,
                                         physicsClientId=self.client)[4:6]
        tip = np.array(pybullet.getMatrixFromQuaternion(orn)).reshape(3, 3) @ \
            np.array([0.0, 0.0, self.params.pendulum.length_m])
        return tuple(np.asarray(pos) + tip)

    def step(self, torque_nm: float,
             tip_forces_n: Sequence[Sequence[float]] = ()) -> PhysicsState:
        """Advance one physics step: arm torque τ0, friction τ_f = −D q̇, forces on the tip."""
        pb = dict(physicsClientId=self.client)
        joint_torques = -self.friction * self.state.dq
        joint_torques[0] += torque_nm
        pybullet.setJointMotorControlArray(self.body, self.joints, pybullet.TORQUE_CONTROL,
                                           forces=joint_torques.tolist(), **pb)
        for force in tip_forces_n:
            pybullet.applyExternalForce(self.body, self.joints[1], list(force),
                                        self._tip_world(), pybullet.WORLD_FRAME, **pb)
        pybullet.stepSimulation(**pb)
        self.state = self._read(self.state.dq)
        return self.state

    def close(self) -> None:
        if self.client is not None and pybullet.isConnected(self.client):
            pybullet.disconnect(self.client)
        self.client = None

    def __del__(self) -> None:  # pragma: no cover - best effort
        try:
            self.close()
        except Exception:
            pass
