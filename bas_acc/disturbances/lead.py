"""Lead behaviour, the ``lead`` channel: events on top of a scripted lead profile.

Unlike the shapes they add nothing to the loop's signals but change what the lead does:
:func:`~bas_acc.disturbances.injector.perturb_lead` wraps a
:class:`~bas_acc.lead.scripted.LeadProfile`, which the analytic world then drives.
They are parsed like the shapes and share their
:class:`~bas_acc.disturbances.shapes.Params` base (range checks, canonical text).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

from bas_acc.disturbances.shapes import Params
from bas_acc.lead.scripted import LeadProfile

__all__ = ["LeadEvent", "LeadBrake", "LeadStopGo", "PerturbedLead"]


class LeadEvent(Params):
    """A lead behaviour applied on top of a :class:`LeadProfile` (speed kept ≥ 0)."""

    _prefix: ClassVar[str] = "lead "

    def modify(self, base: LeadProfile, t: float) -> tuple[float, float]:
        """Perturbed speed [m/s] and acceleration [m/s²] at ``t`` [s]."""
        raise NotImplementedError


@dataclass(frozen=True)
class LeadBrake(LeadEvent):
    """From ``at`` [s] brake at ``decel`` [m/s²] to a stop and stand ``hold`` [s].

    Then accelerate at ``accel`` [m/s²] until back on the base profile: the speed
    is min(base, braking envelope), so the lead never goes faster than its profile.
    """

    at: float
    decel: float
    hold: float
    accel: float = 2.0
    name: ClassVar[str] = "brake"
    _rules: ClassVar[dict[str, str]] = {"at": ">= 0", "decel": "> 0", "hold": ">= 0",
                                        "accel": "> 0"}  # fmt: skip

    @property
    def sup_norm(self) -> float | None:  # noqa: D102
        return None  # down to a standstill: the base profile's speed

    def modify(self, base: LeadProfile, t: float) -> tuple[float, float]:  # noqa: D102
        vb, ab = base.speed_accel(t)
        if t < self.at:
            return vb, ab
        v_at = base.speed_accel(self.at)[0]
        t_stop = self.at + v_at / self.decel
        t_go = t_stop + self.hold
        if t < t_stop:
            env, ea = v_at - self.decel * (t - self.at), -self.decel
        elif t < t_go:
            env, ea = 0.0, 0.0
        else:
            env, ea = self.accel * (t - t_go), self.accel
        return (max(vb, 0.0), ab) if vb <= env else (max(env, 0.0), ea)


@dataclass(frozen=True)
class LeadStopGo(LeadEvent):
    """Stop-and-go wave from ``at`` [s]: speed lowered by amp·(1 − cos(2π(t − at)/period))/2.

    Floored at 0, so amp [m/s] ≥ the base speed means a full stop every ``period`` [s].
    """

    period: float
    amp: float
    at: float = 0.0
    name: ClassVar[str] = "stopgo"
    _rules: ClassVar[dict[str, str]] = {"period": "> 0", "amp": ">= 0", "at": ">= 0"}

    def modify(self, base: LeadProfile, t: float) -> tuple[float, float]:  # noqa: D102
        vb, ab = base.speed_accel(t)
        if t < self.at:
            return vb, ab
        w = 2.0 * math.pi / self.period
        ph = w * (t - self.at)
        v = vb - 0.5 * self.amp * (1.0 - math.cos(ph))
        return (0.0, 0.0) if v <= 0.0 else (v, ab - 0.5 * self.amp * w * math.sin(ph))


@dataclass(frozen=True)
class PerturbedLead(LeadProfile):
    """A lead profile with one :class:`LeadEvent` on top."""

    base: LeadProfile
    event: LeadEvent

    @property
    def spec(self) -> str:  # type: ignore[override]  # noqa: D102
        return f"{self.base.spec} + lead:{self.event.spec}"

    def speed_accel(self, t: float) -> tuple[float, float]:
        """Lead speed [m/s] and acceleration [m/s²] at ``t`` [s]."""
        return self.event.modify(self.base, t)
