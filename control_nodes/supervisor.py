"""The intelligent bypass (paper section 5): a hysteresis switch between swing-up and stabiliser.

Modes: SWING_UP, STABILIZE, FALLBACK (a second stabiliser in charge) and SAFE (zero torque).
Each control period, given the estimate and the proposals:

* SWING_UP → STABILIZE when |θ1| ≤ catch_angle and |θ̇1| ≤ catch_rate (in the zone, at a
  speed the stabiliser's certified region covers: by default its |θ̇1| bound less the
  estimate's error box on θ̇1, ``resolve_rates``);
* STABILIZE → SWING_UP when |θ1| > release_angle (> catch_angle: the hysteresis) or
  |θ̇1| > release_rate (the state left the region the stabiliser is certified for), or the
  stabiliser fails: its QP failed, or it saturated for longer than saturation_time_s;
* STABILIZE → FALLBACK when the stabiliser's proposal is missing (its node died) and a fallback
  stabiliser is configured and has one; FALLBACK → STABILIZE as soon as the stabiliser proposes
  again (and its QP is fine); the fallback is judged like the stabiliser otherwise;
* any mode → SAFE when the estimate is stale or degraded, or the active proposal is missing;
  SAFE → SWING_UP once the estimate and proposals are good again (the swing-up then decides).

Every switch carries its reason. The torque is the active controller's proposal (zero in SAFE).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from enum import StrEnum

from interfaces.settings import setting
from interfaces.units import wrap_angle


class Mode(StrEnum):
    SWING_UP = "swing_up"
    STABILIZE = "stabilize"
    FALLBACK = "fallback"
    SAFE = "safe"


@dataclass(frozen=True)
class SupervisorSettings:
    catch_angle_rad: float = setting(math.pi / 6, "hand over to the stabiliser within "
                                     "|theta1| <= this (the paper's zone, pi/6)", lo=0.0, hi=1.5)
    catch_rate_rad_s: float = setting(math.nan, "... and |dtheta1| <= this (default: the "
                                      "certified region's |dtheta1| bound, from the T-NMPC's "
                                      "file, less the rig's estimate error box on dtheta1)",
                                      lo=0.0, hi=50.0)
    release_angle_rad: float = setting(0.7, "hand back to the swing-up beyond |theta1| > this "
                                       "(the hysteresis; at least catch_angle_rad)",
                                       lo=0.0, hi=3.2)
    release_rate_rad_s: float = setting(math.nan, "... or beyond |dtheta1| > this (default: "
                                        "the certified region's |dtheta1| bound, from the "
                                        "T-NMPC's file, less the rig's estimate error box on "
                                        "dtheta1)", lo=0.0, hi=50.0)
    saturation_limit_nm: float = setting(9.9, "a stabiliser proposing |u| >= this is "
                                         "saturated", lo=0.0, hi=10.0)
    saturation_time_s: float = setting(0.3, "hand back after saturation for this long",
                                       lo=0.0, hi=60.0)


def resolve_rates(settings: SupervisorSettings, region_rate_rad_s: float,
                  estimate_rate_half_width: float) -> SupervisorSettings:
    """The settings with their unset (NaN) catch and release rates at the certified region's
    |θ̇1| bound less the estimate's error on θ̇1 (the rig file's box, its fourth half width).
    The supervisor judges the estimate: an estimate within the box of the region's edge may
    be a state beyond it, and the stabiliser is to be in charge inside the region only (on an
    encoders-only rig a push reaches the estimated rate a period or two late)."""
    edge = region_rate_rad_s - estimate_rate_half_width
    return replace(settings,
                   catch_rate_rad_s=edge if math.isnan(settings.catch_rate_rad_s)
                   else settings.catch_rate_rad_s,
                   release_rate_rad_s=edge if math.isnan(settings.release_rate_rad_s)
                   else settings.release_rate_rad_s)


@dataclass
class Proposal:
    torque_nm: float
    ok: bool = True          # the controller's own health (e.g. QP solved)


@dataclass
class Decision:
    mode: Mode
    torque_nm: float
    switched: bool
    reason: str


class Supervisor:
    def __init__(self, settings: SupervisorSettings, control_period_s: float) -> None:
        if math.isnan(settings.catch_rate_rad_s):
            raise ValueError("catch_rate_rad_s is not set: resolve it from the certified region "
                             "(CertifiedRegion.catch_rate)")
        self.settings = settings
        self.ts = control_period_s
        self.mode = Mode.SWING_UP
        self._saturated_s = 0.0
        self.switches = 0

    def _switch(self, mode: Mode, reason: str, torque: float) -> Decision:
        switched = mode != self.mode
        if switched:
            self.switches += 1
        self.mode = mode
        if mode not in (Mode.STABILIZE, Mode.FALLBACK):
            self._saturated_s = 0.0
        return Decision(mode, torque, switched, reason)

    def needs(self, z, stabilizer: Proposal | None) -> tuple[str, ...]:
        """Which proposals this period's decision depends on ("swing_up", "stabilizer",
        "fallback"), so the supervisor need not wait for the others: stabilising in the zone
        with a sound, unsaturated stabiliser needs only its proposal; swinging up outside the
        catch zone needs only the swing-up's."""
        s = self.settings
        theta1 = abs(wrap_angle(z[1]))
        if self.mode == Mode.STABILIZE and stabilizer is not None and stabilizer.ok \
                and theta1 <= s.release_angle_rad and not abs(z[3]) > s.release_rate_rad_s \
                and (abs(stabilizer.torque_nm) < s.saturation_limit_nm
                     or self._saturated_s + self.ts <= s.saturation_time_s):
            return ("stabilizer",)
        if self.mode == Mode.SWING_UP and not (theta1 <= s.catch_angle_rad
                                               and abs(z[3]) <= s.catch_rate_rad_s):
            return ("swing_up",)
        return ("swing_up", "stabilizer", "fallback")

    def decide(self, z, estimate_ok: bool, swing_up: Proposal | None,
               stabilizer: Proposal | None, why_not_ok: str = "",
               fallback: Proposal | None = None) -> Decision:
        """One period: z is the estimate [θ0, θ1, θ̇0, θ̇1] (θ1 any branch)."""
        s = self.settings
        theta1 = wrap_angle(z[1])
        if not estimate_ok:
            return self._switch(Mode.SAFE, why_not_ok or "estimate not usable", 0.0)
        if self.mode in (Mode.STABILIZE, Mode.FALLBACK):
            if stabilizer is not None and stabilizer.ok:
                reason = "stabiliser back" if self.mode == Mode.FALLBACK else ""
                return self._stabilise(Mode.STABILIZE, stabilizer, swing_up, z, reason)
            if self.mode == Mode.STABILIZE and stabilizer is not None:
                return self._stabilise(Mode.STABILIZE, stabilizer, swing_up, z, "")
            if fallback is not None:
                reason = ("stabiliser proposal missing: fallback" if self.mode == Mode.STABILIZE
                          else "")
                return self._stabilise(Mode.FALLBACK, fallback, swing_up, z, reason)
            return self._switch(Mode.SAFE, "stabiliser proposal missing", 0.0)
        # SWING_UP or SAFE
        caught = abs(theta1) <= s.catch_angle_rad and abs(z[3]) <= s.catch_rate_rad_s
        why = f"caught: |theta1| = {abs(theta1):.2f} rad, |dtheta1| = {abs(z[3]):.2f} rad/s"
        if caught and stabilizer is not None and stabilizer.ok:
            return self._switch(Mode.STABILIZE, why, stabilizer.torque_nm)
        if caught and stabilizer is None and fallback is not None and fallback.ok:
            return self._switch(Mode.FALLBACK, why + " (stabiliser missing)", fallback.torque_nm)
        if swing_up is None:
            return self._switch(Mode.SAFE, "swing-up proposal missing", 0.0)
        reason = "estimate and proposals back" if self.mode == Mode.SAFE else ""
        return self._switch(Mode.SWING_UP, reason, swing_up.torque_nm)

    def _stabilise(self, mode: Mode, proposal: Proposal, swing_up: Proposal | None,
                   z, reason: str) -> Decision:
        """Stay with this stabiliser unless it left the zone, failed or saturated too long."""
        s = self.settings
        theta1 = wrap_angle(z[1])
        saturated = abs(proposal.torque_nm) >= s.saturation_limit_nm
        self._saturated_s = self._saturated_s + self.ts if saturated else 0.0
        if abs(theta1) > s.release_angle_rad:
            why = f"left the zone: |theta1| = {abs(theta1):.2f} rad"
        elif abs(z[3]) > s.release_rate_rad_s:
            why = f"left the zone: |dtheta1| = {abs(z[3]):.2f} rad/s"
        elif not proposal.ok:
            why = "stabiliser failed (QP)"
        elif self._saturated_s > s.saturation_time_s:
            why = f"stabiliser saturated for {self._saturated_s:.2f} s"
        else:
            return self._switch(mode, reason, proposal.torque_nm)
        if swing_up is None:
            return self._switch(Mode.SAFE, why + "; swing-up proposal missing", 0.0)
        return self._switch(Mode.SWING_UP, why, swing_up.torque_nm)
