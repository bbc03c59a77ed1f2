"""The interface every world implements, and what it reports.

A world owns the lead (and any traffic) and the simulator's view of the
follower. The co-simulation loop integrates the follower with
:func:`bas_acc.vehicle.step_follower` and hands the result to
:meth:`World.apply`; the world moves its follower there and reports the gap
*it* measures, which is the gap that counts for safety. Like Gymnasium's
``Env``: ``reset(*, seed=None)``, ``close()`` and ``with``; no reward, no spaces.
The records are named tuples: immutable, and cheap enough to build every step.
"""

from __future__ import annotations

from typing import Any, NamedTuple, Protocol, runtime_checkable

from bas_acc.vehicle import FollowerState

__all__ = ["LeadSnapshot", "WorldSnapshot", "WorldEvent", "World"]


class LeadSnapshot(NamedTuple):
    """The vehicle directly in front of the follower."""

    id: str
    x: float  # [m] position of its rear bumper along the follower's road
    v: float  # [m/s]
    a: float  # [m/s²]


class WorldEvent(NamedTuple):
    """Something the world noticed during a step.

    ``kind`` is one of ``lead_changed``, ``collision``, ``warning``, ``error`` or
    ``end``; ``detail`` is a JSON-able mapping.
    """

    t: float
    kind: str
    detail: dict[str, Any] | None = None


class WorldSnapshot(NamedTuple):
    """The simulator's truth at time ``t``.

    ``D`` is the bumper-to-bumper gap the simulator measures (``None`` with no
    lead). ``ended`` is a reason string once the world cannot go on (ego or lead
    left, collision that ends the run).
    """

    t: float  # [s]
    ego_x: float  # [m] front bumper position of the follower
    ego_v: float  # [m/s]
    ego_a: float  # [m/s²]
    lead: LeadSnapshot | None
    D: float | None  # [m]
    ended: str | None = None


@runtime_checkable
class World(Protocol):
    """A lead driver plus the simulator's follower, stepped at a fixed ``dt``."""

    dt: float

    def reset(self, *, seed: int | None = None) -> WorldSnapshot:
        """Start (or restart) the world and return the first snapshot."""

    def observe(self) -> WorldSnapshot:
        """Return the current snapshot without advancing time."""

    def apply(self, follower: FollowerState | None) -> None:
        """Set the follower's state for the next step; ``None`` lets the world drive it."""

    def step(self) -> list[WorldEvent]:
        """Advance by ``dt`` and return the events of this step."""

    def close(self) -> None:
        """Release the simulator; safe to call twice."""

    def __enter__(self) -> World: ...

    def __exit__(self, *exc: object) -> None: ...
