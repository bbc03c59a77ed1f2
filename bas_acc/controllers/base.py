"""What every controller sees and returns, and the interface it implements.

A controller is a pure function of its observations plus its own internal state
(integrators, barrier state). It never imports a simulator. Every controller
commands the follower through the force rate ``u = Ḟ`` [N/s], as in the paper;
a controller that thinks in force or acceleration converts with
:func:`command_from_force`.
"""

from __future__ import annotations

from typing import NamedTuple, Protocol, runtime_checkable

from bas_acc.vehicle import PAPER_VEHICLE, VehicleParams, acceleration, force_for_acceleration

__all__ = [
    "Observation",
    "Command",
    "Controller",
    "command_from_force",
    "command_from_acceleration",
    "no_barrier_state",
]


class Observation(NamedTuple):
    """What the follower's ACC knows at one control step (after sensor disturbances).

    ``D`` and the lead fields are ``None`` when no vehicle is ahead (free road).
    Immutable; a named tuple because one is built every control step.
    """

    t: float  # [s] simulation time
    v_f: float  # [m/s] follower speed
    a_f: float  # [m/s²] follower acceleration (v̇_f)
    F: float  # [N] follower wheel force (the integrated state)
    D: float | None = None  # [m] bumper-to-bumper gap to the lead
    v_l: float | None = None  # [m/s] lead speed
    a_l: float | None = None  # [m/s²] lead acceleration
    lead_id: str | None = None

    @property
    def has_lead(self) -> bool:
        """Whether a lead vehicle is in range."""
        return self.D is not None


class Command(NamedTuple):
    """One control step's output.

    ``u`` is what the loop integrates into the wheel force; ``F`` and ``a_cmd``
    are the force and acceleration the controller asks for at the end of the
    step, kept for logging. ``saturated`` says a bound was active.
    """

    u: float  # [N/s] force rate Ḟ
    F: float  # [N] commanded wheel force at the end of the step
    a_cmd: float  # [m/s²] acceleration implied by F at the current speed
    saturated: bool = False


@runtime_checkable
class Controller(Protocol):
    """Interface of an ACC controller: ``reset`` once, then ``step`` every ``dt``."""

    name: str

    def reset(self, observation: Observation) -> None:
        """Initialise the internal state from the first observation."""

    def step(self, observation: Observation, dt: float) -> Command:
        """Return the command for the next ``dt`` [s]."""

    def internal_state(self) -> dict[str, float | None]:
        """Return the internal state for logging, at least ``z`` and ``beta`` (or ``None``).

        A controller may also define ``barrier_state() -> (z, beta)``, the same two
        values without building a dict; the loop calls it every step when present.
        """


def no_barrier_state(_controller: object) -> tuple[None, None]:
    """``barrier_state`` of a controller without a barrier: ``(z, beta) = (None, None)``.

    Bind it in the class body: ``barrier_state = no_barrier_state``.
    """
    return None, None


def command_from_force(
    obs: Observation,
    F_target: float,
    dt: float,
    params: VehicleParams = PAPER_VEHICLE,
    saturated: bool = False,
) -> Command:
    """Command that ramps the wheel force from ``obs.F`` to ``F_target`` [N] over ``dt``."""
    u = (F_target - obs.F) / dt
    return Command(
        u=u, F=F_target, a_cmd=acceleration(obs.v_f, F_target, params), saturated=saturated
    )


def command_from_acceleration(
    obs: Observation,
    a_target: float,
    dt: float,
    params: VehicleParams = PAPER_VEHICLE,
    saturated: bool = False,
) -> Command:
    """Command that reaches acceleration ``a_target`` [m/s²] at the end of ``dt``."""
    F_target = force_for_acceleration(obs.v_f, a_target, params)
    return command_from_force(obs, F_target, dt, params, saturated)
