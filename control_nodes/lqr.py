"""An LQR on the same upright linearisation and sample time as the T-NMPC: a familiar
reference point beside the paper's two controllers.

u = u_ff(t) − K (z − z_ref(t)), saturated at the actuator limit, with K the discrete LQR gain
(control_nodes.linear.dlqr) for the T-NMPC's own stage weights Q and R, and z_ref, u_ff the
same dynamically feasible reference the T-NMPC follows.
"""
from __future__ import annotations

import numpy as np

from control_nodes.linear import discretize, dlqr
from control_nodes.reference import Reference, Upright
from interfaces.plant_model import linearize
from interfaces.plant_params import PlantParams
from interfaces.units import wrap_angle


class Lqr:
    def __init__(self, plant: PlantParams, ts: float, q: np.ndarray, r: float,
                 torque_limit_nm: float, reference: Reference | None = None) -> None:
        a, b = linearize(plant)
        self.ad, self.bd = discretize(a, b, ts)
        _, k = dlqr(self.ad, self.bd, np.asarray(q, dtype=float), np.array([[r]]))
        self.gain = k.ravel()
        self.ts, self.limit = ts, torque_limit_nm
        self.reference = reference or Upright()

    def closed_loop_eigenvalues(self) -> np.ndarray:
        return np.linalg.eigvals(self.ad - self.bd @ self.gain[None, :])

    def reset(self, *_) -> None:
        """Stateless."""

    def torque(self, t: float, z: np.ndarray) -> float:
        zr, uff = self.reference.at(np.array([t]))
        e = np.asarray(z, dtype=float) - zr[0]
        e[1] = wrap_angle(e[1])
        u = float(uff[0] - self.gain @ e)
        return min(max(u, -self.limit), self.limit)
