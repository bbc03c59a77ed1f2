"""What a world is: the interface it implements, what it reports, and where worlds are found.

A world owns the lead (and any traffic) and the simulator's view of the
follower. The co-simulation loop integrates the follower with
:func:`bas_acc.vehicle.step_follower` and hands the result to
:meth:`World.apply`; the world moves its follower there and reports the gap
*it* measures, which is the gap that counts for safety. Like Gymnasium's
``Env``: ``reset(*, seed=None)``, ``close()`` and ``with``; no reward, no spaces.
The records are named tuples: immutable, and cheap enough to build every step.

Every world, built-in or a plugin's, is a class registered in the entry-point
group ``bas_acc.worlds`` (:data:`WORLDS`) or named as ``package.module:Class``.
Besides the steps of :class:`World`, the class says which run options it takes
and how it is built from a run; :class:`BaseWorld` holds that contract and its
defaults, and the run configuration and :func:`bas_acc.cosim.run.run` read
nothing else about a world.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar, NamedTuple, Protocol, runtime_checkable

from bas_acc.errors import ConfigError
from bas_acc.plugins import Option, Registry, check_options
from bas_acc.vehicle import FollowerState

if TYPE_CHECKING:
    from bas_acc.config import RunConfig

__all__ = [
    # what a world reports
    "LeadSnapshot",
    "WorldSnapshot",
    "WorldEvent",
    "TrafficSnapshot",
    # what it implements
    "World",
    "ManyWorld",
    "STREAM_END_REASONS",
    "BaseWorld",
    # where worlds are found
    "WORLDS",
    "world_class",
    "declared_world_options",
]


class LeadSnapshot(NamedTuple):
    """The vehicle directly in front of the follower."""

    id: str
    x: float  # [m] position of its rear bumper along the follower's road
    v: float  # [m/s]
    a: float  # [m/s²]


class WorldEvent(NamedTuple):
    """Something the world noticed during a step.

    ``kind`` is one of ``lead_changed``, ``collision``, ``warning``, ``error``, ``end``
    or ``storyboard`` (an OpenSCENARIO transition); ``detail`` is a JSON-able mapping.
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


class TrafficSnapshot(NamedTuple):
    """Every vehicle in the world now, controlled or not: ids and speeds [m/s], one order."""

    ids: tuple[str, ...]
    v: tuple[float, ...]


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


#: ``ended`` reasons of one controlled vehicle's snapshot that end only its own stream.
STREAM_END_REASONS = frozenset({"ego_arrived", "ego_left"})


@runtime_checkable
class ManyWorld(World, Protocol):
    """A world that controls several followers (``vehicles``, in string order).

    :meth:`observe_vehicles` gives one :class:`WorldSnapshot` per controlled vehicle
    (its own measured gap ``D`` and its own lead, ``ended`` once that vehicle is gone),
    :meth:`apply_vehicles` takes one :class:`~bas_acc.vehicle.FollowerState` per vehicle
    (``None``: the world's own model drives it). :meth:`World.observe` is then the
    world's clock and its run-level ``ended`` (a collision that ends the run, a
    simulator error); a vehicle ended for a reason in :data:`STREAM_END_REASONS`
    (arrived, left) ends only its own stream. Collision events carry ``vehicle``.
    """

    vehicles: tuple[str, ...]

    def observe_vehicles(self) -> tuple[WorldSnapshot, ...]:
        """One snapshot per controlled vehicle, in :attr:`vehicles` order."""

    def apply_vehicles(self, states: list[FollowerState | None]) -> None:
        """Set each controlled vehicle's state for the next step (``None``: the world drives it)."""


class BaseWorld:
    """The class side of a world: its run options and how a run builds it.

    A world class (built-in or a plugin's) subclasses this, or defines the same
    names, and implements the steps of :class:`World`. Everything here has a
    default except :meth:`from_config`:

    - ``options``: the run options it takes (:class:`~bas_acc.plugins.Option`), flat
      keys of a run like ``dt`` (``--scenario``, ``initial = "10,18,150"`` in a TOML, a
      batch axis); given to another world they are refused.
    - ``simulator_models``: the controllers' ``simulator_model`` values it can hand
      the follower to (SUMO's ``"ACC"``, ``"IDM"``); empty: only bas_acc's controllers.
    - ``scripted_lead``: whether its lead is a scripted profile that ``lead:``
      disturbances perturb.
    - :meth:`run_defaults`, :meth:`resolve_options`: what a run takes from the world
      before what was given, then the options checked with the run's own fields.
    - :meth:`from_config`; then, on the built world, :meth:`attachments` and
      :meth:`metadata` for the log, and (optional) :meth:`traffic`, every vehicle's speed.
    """

    options: ClassVar[tuple[Option, ...]] = ()
    simulator_models: ClassVar[frozenset[str]] = frozenset()
    scripted_lead: ClassVar[bool] = False

    @classmethod
    def run_defaults(cls, given: Mapping[str, Any]) -> dict[str, Any]:
        """The run's values this world brings before what was ``given`` (flat keys).

        ``given`` holds what the user set (run fields and options, unchecked);
        the result may set run fields (a scenario's ``duration``, ``dt``,
        ``v_desired``, ``tau_d``) and this world's options. Default: nothing.
        """
        return {}

    @classmethod
    def resolve_options(cls, options: dict[str, Any], run: RunConfig) -> dict[str, Any]:
        """The given ``options`` (raw, only this world's names) parsed, defaults filled in.

        ``run``'s own fields (``dt``, ``tau_d``, ``duration``, ``seed``, the
        controller) are already checked. Raises :class:`~bas_acc.errors.ConfigError`
        for a bad value or a contradiction; ``None`` in the result means "not set"
        (left out of the logged configuration). Default: each option parsed by its
        :class:`~bas_acc.plugins.Option`, its default where not given.
        """
        return check_options(f"world {run.world}", cls.options, options)

    @classmethod
    def controlled_count(cls, options: Mapping[str, Any]) -> int | None:
        """Followers the resolved ``options`` control; None: one, today's layout (default)."""
        return None

    @classmethod
    def from_config(cls, cfg: RunConfig, disturbance: Any = None) -> World:
        """The world of the run ``cfg``, not yet reset (``disturbance``: the run's injector)."""
        raise NotImplementedError(f"{cls.__name__} does not implement from_config")

    def attachments(self) -> list[Path]:
        """The input files to attach to the run's log (called after :meth:`World.reset`)."""
        return []

    def metadata(self) -> dict[str, Any]:
        """What to add to the log's ``run`` metadata (called after :meth:`World.reset`)."""
        return {}

    def traffic(self) -> TrafficSnapshot | None:
        """Every vehicle now, for ``/traffic`` and the ``traffic`` metrics; None: not reported.

        Optional (default None): the loop calls it at
        :data:`~bas_acc.log.topics.TRAFFIC_HZ` once the world is reset.
        """
        return None

    def close(self) -> None:
        """Release the simulator; safe to call twice."""

    def __enter__(self) -> Any:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


_CONTRACT = (
    "options", "simulator_models", "scripted_lead", "run_defaults", "resolve_options",
    "from_config", "attachments", "metadata", "reset", "observe", "apply", "step", "close",
    "__enter__", "__exit__",
)  # fmt: skip

#: Every world, from the entry-point group ``bas_acc.worlds`` (built-ins included).
WORLDS = Registry(
    "bas_acc.worlds", "world", contract=_CONTRACT, hint="subclass bas_acc.cosim.world.BaseWorld"
)
_CHECKED: dict[type, type] = {}


def world_class(name: str) -> type[BaseWorld]:
    """The world class ``name`` (registered, or ``package.module:Class``), its contract checked.

    Raises :class:`~bas_acc.errors.ConfigError` in one line for an unknown name, a
    class that cannot be loaded, or one that lacks part of the contract.
    """
    cls = WORLDS.load(name)  # its contract checked
    if cls in _CHECKED:
        return _CHECKED[cls]
    WORLDS.options(name)  # every option an Option
    _CHECKED[cls] = cls
    return cls  # type: ignore[return-value]


_DECLARED: dict[str, tuple[Option, tuple[str, ...]]] | None = None


def declared_world_options() -> dict[str, tuple[Option, tuple[str, ...]]]:
    """Every option a registered world declares: name → (the Option, the worlds declaring it).

    A plugin that cannot be loaded is left out here; its error shows when it is chosen.
    """
    global _DECLARED
    if _DECLARED is None:
        out: dict[str, tuple[Option, tuple[str, ...]]] = {}
        for name in WORLDS.names():
            try:
                declared = world_class(name).options
            except ConfigError:
                continue
            for option in declared:
                first, owners = out.get(option.name, (option, ()))
                out[option.name] = (first, (*owners, name))
        _DECLARED = out
    return _DECLARED
