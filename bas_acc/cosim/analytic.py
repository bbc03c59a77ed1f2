"""The paper's plant with no simulator: a scripted lead and the follower model.

The lead moves along a speed profile (its position integrated with Simpson's
rule, which is RK4 for ``ẋ = v(t)``); the follower is whatever state the loop
applies. The gap is ``D = x_lead − x_follower`` (bumper to bumper); ``D ≤ 0``
is a collision and ends the run.
"""

from __future__ import annotations

from bas_acc.cosim.world import LeadSnapshot, WorldEvent, WorldSnapshot
from bas_acc.errors import ConfigError, check_positive
from bas_acc.lead.scripted import Constant, LeadProfile
from bas_acc.vehicle import PAPER_VEHICLE, FollowerState, VehicleParams, acceleration

__all__ = ["AnalyticWorld"]


class AnalyticWorld:
    """A single lead on a scripted profile ahead of the follower, on an endless road."""

    def __init__(
        self,
        *,
        initial: tuple[float, float, float] = (10.0, 18.0, 150.0),
        lead: LeadProfile | None = None,
        dt: float = 0.01,
        params: VehicleParams = PAPER_VEHICLE,
        lead_id: str = "lead",
    ) -> None:
        self.dt = check_positive("dt", dt)
        v_l0, v_f0, gap0 = initial
        if gap0 <= 0:
            raise ConfigError(f"initial gap must be > 0, got gap={gap0}")
        self.lead = lead if lead is not None else Constant(v=v_l0)
        self.initial = (self.lead.v0(), float(v_f0), float(gap0))
        self.params = params
        self.lead_id = lead_id
        self._closed = False
        self.reset()

    def reset(self, *, seed: int | None = None) -> WorldSnapshot:
        """Put the follower at x = 0 and the lead ``gap`` ahead; the seed is unused."""
        _, v_f0, gap0 = self.initial
        self._t = 0.0
        self._step = 0
        self._x_l = gap0
        self._v_l, self._a_l = self.lead.speed_accel(0.0)
        self._x_f, self._v_f = 0.0, v_f0
        self._a_f = 0.0
        self._ended: str | None = None
        return self.observe()

    def observe(self) -> WorldSnapshot:
        """Current state; the gap is exact."""
        D = self._x_l - self._x_f
        lead = LeadSnapshot(self.lead_id, self._x_l, self._v_l, self._a_l)
        return WorldSnapshot(self._t, self._x_f, self._v_f, self._a_f, lead, D, self._ended)

    def apply(self, follower: FollowerState | None) -> None:
        """Take the follower state the loop integrated for the end of this step."""
        if follower is None:
            raise ConfigError("the analytic world has no follower model of its own; give a state")
        self._next = follower

    def step(self) -> list[WorldEvent]:
        """Advance the lead by one ``dt`` and move the follower to the applied state."""
        dt = self.dt
        t0 = self._t
        v_mid = self.lead.speed_accel(t0 + 0.5 * dt)[0]
        self._step += 1
        t1 = self._step * dt
        v1, a1 = self.lead.speed_accel(t1)
        self._x_l += dt / 6.0 * (self._v_l + 4.0 * v_mid + v1)
        self._v_l, self._a_l = v1, a1
        nxt = self._next
        self._x_f, self._v_f = nxt.x, nxt.v
        self._a_f = acceleration(nxt.v, nxt.F, self.params)
        self._t = t1
        events: list[WorldEvent] = []
        if self._x_l - self._x_f <= 0.0 and self._ended is None:
            self._ended = "collision"
            events.append(WorldEvent(t1, "collision", {"collider": "ego", "victim": self.lead_id}))
        return events

    def close(self) -> None:
        """Nothing to release."""
        self._closed = True

    def __enter__(self) -> AnalyticWorld:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
