"""A passive controller for runs where the world drives the follower (SUMO's own ACC).

``bas_acc.cosim.run`` builds it for ``--controller sumo-acc``: the loop still calls
``step`` and records the state, but the world ignores the command.
"""

from __future__ import annotations

from bas_acc.controllers.base import Command, Observation, no_barrier_state

__all__ = ["Observer"]


class Observer:
    """Commands nothing: ``u = 0`` [N/s], keeps the observed force; no barrier state."""

    name = "observer"

    def __init__(self, **_ignored: object) -> None:
        # run configuration options (v_d, tau_d, ...) do not apply to a passive observer
        pass

    def reset(self, observation: Observation) -> None:
        """Nothing to initialise."""

    def step(self, observation: Observation, dt: float) -> Command:
        """Return a zero force-rate command (the world drives the follower)."""
        return Command(u=0.0, F=observation.F, a_cmd=observation.a_f)

    barrier_state = no_barrier_state

    def internal_state(self) -> dict[str, float | None]:
        """Return ``z`` and ``beta`` as None (no barrier)."""
        return {"z": None, "beta": None}
