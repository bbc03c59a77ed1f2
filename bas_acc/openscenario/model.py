"""The longitudinal subset of OpenSCENARIO 1.x that bas_acc runs, as frozen dataclasses.

Everything here is resolved: parameters substituted, ``${…}`` expressions evaluated,
catalogue entries looked up. Positions are 1-D: ``s`` along the road [m] of an entity's
reference point (OpenSCENARIO's: the rear axle for the ASAM catalogues) and a lateral
lane index (OpenDRIVE lane ids, right of the centre line negative, ``0`` left out).
"""

from __future__ import annotations

from dataclasses import dataclass, field

__all__ = [
    "Box",
    "Entity",
    "Dynamics",
    "SpeedAction",
    "DistanceAction",
    "LaneChangeAction",
    "TeleportAction",
    "ActivateControllerAction",
    "Action",
    "Condition",
    "Trigger",
    "Event",
    "Maneuver",
    "ManeuverGroup",
    "Act",
    "Story",
    "Scenario",
]


@dataclass(frozen=True)
class Box:
    """An entity's bounding box along the road, from its catalogue entry."""

    length: float  # [m]
    center_x: float  # [m] box centre ahead of the reference point

    @property
    def front(self) -> float:
        """Front bumper ahead of the reference point [m]."""
        return self.center_x + 0.5 * self.length

    @property
    def rear(self) -> float:
        """Rear bumper behind the reference point [m] (positive)."""
        return 0.5 * self.length - self.center_x


@dataclass(frozen=True)
class Entity:
    """A scenario object: its catalogue entry's box and performance."""

    name: str
    kind: str  # Vehicle, Pedestrian, MiscObject
    model: str  # the catalogue entry's name
    box: Box
    max_speed: float | None = None  # [m/s]
    max_acceleration: float | None = None  # [m/s²]
    max_deceleration: float | None = None  # [m/s²]
    controller: str | None = None  # the ObjectController's name (the ego has one)


@dataclass(frozen=True)
class Dynamics:
    """A transition's shape (step, linear, cubic, sinusoidal) and dimension (time, distance, rate).

    ``value`` is the duration [s], distance [m] or rate (peak |acceleration| [m/s²] for
    speed, peak |lateral speed| [m/s] for lane changes).
    """

    shape: str
    dimension: str
    value: float


@dataclass(frozen=True)
class SpeedAction:
    """``SpeedAction``: to an absolute speed, or relative to an entity's (delta or factor)."""

    dynamics: Dynamics
    value: float  # [m/s] absolute target, or the delta [m/s] / factor
    relative_to: str | None = None
    relative_kind: str = "delta"  # delta or factor


@dataclass(frozen=True)
class DistanceAction:
    """``LongitudinalDistanceAction``: a distance [m] or time gap [s] to ``entity``."""

    entity: str
    distance: float | None
    time_gap: float | None
    freespace: bool
    leading: bool  # the actor ahead of ``entity`` (displacement leadingReferencedEntity)
    continuous: bool


@dataclass(frozen=True)
class LaneChangeAction:
    """``LaneChangeAction`` to a lane absolute or relative to an entity's."""

    dynamics: Dynamics
    lane: int  # absolute lane id, or the offset in lanes from ``relative_to``'s lane
    relative_to: str | None = None


@dataclass(frozen=True)
class TeleportAction:
    """``TeleportAction`` to a ``LanePosition`` or a ``RelativeLanePosition``."""

    s: float  # [m] absolute s, or ds relative to ``relative_to``
    lane: int  # lane id, or dLane relative to ``relative_to``
    offset: float = 0.0  # [m] lateral offset from the lane's centre, to the left
    relative_to: str | None = None


@dataclass(frozen=True)
class ActivateControllerAction:
    """``ActivateControllerAction``: the controller under test takes the ego over."""

    longitudinal: bool = True


Action = SpeedAction | DistanceAction | LaneChangeAction | TeleportAction | ActivateControllerAction


@dataclass(frozen=True)
class Condition:
    """One condition: ``kind`` and its fields, ``delay`` [s] and ``edge``.

    ``kind`` is ``simulation_time``, ``relative_distance``, ``time_headway``,
    ``time_to_collision``, ``speed`` or ``element_state``. ``triggering`` are the
    triggering entities (``rule`` any/all), ``entity`` the referenced one.
    """

    name: str
    kind: str
    rule: str = "greaterThan"  # greaterThan, lessThan, equalTo, greaterOrEqual, ...
    value: float = 0.0
    delay: float = 0.0
    edge: str = "none"  # none, rising, falling, risingOrFalling
    triggering: tuple[str, ...] = ()
    triggering_rule: str = "any"
    entity: str | None = None
    freespace: bool = False
    element_type: str = ""
    element_ref: str = ""
    state: str = ""


@dataclass(frozen=True)
class Trigger:
    """Condition groups (OR of ANDs); no groups: never fires."""

    groups: tuple[tuple[Condition, ...], ...] = ()


@dataclass(frozen=True)
class Event:
    """An event: its actions (named) start together when its trigger fires."""

    name: str
    actions: tuple[tuple[str, Action], ...]
    start: Trigger
    priority: str = "overwrite"


@dataclass(frozen=True)
class Maneuver:
    """A maneuver: a list of events."""

    name: str
    events: tuple[Event, ...]


@dataclass(frozen=True)
class ManeuverGroup:
    """A maneuver group: its actors and maneuvers."""

    name: str
    actors: tuple[str, ...]
    maneuvers: tuple[Maneuver, ...]


@dataclass(frozen=True)
class Act:
    """An act: starts on its trigger, may stop on one."""

    name: str
    groups: tuple[ManeuverGroup, ...]
    start: Trigger
    stop: Trigger | None = None


@dataclass(frozen=True)
class Story:
    """A story: a list of acts."""

    name: str
    acts: tuple[Act, ...]


@dataclass(frozen=True)
class Scenario:
    """A resolved scenario: entities, Init actions per entity, stories, the stop trigger."""

    path: str
    parameters: dict[str, str | float | int | bool]
    entities: tuple[Entity, ...]
    ego: str
    init: tuple[tuple[str, Action], ...]  # (entity, action) in file order
    stories: tuple[Story, ...]
    stop: Trigger
    lane_width: float = 3.5  # [m] the ego's lane, from the OpenDRIVE road
    road: str | None = None  # the OpenDRIVE file, resolved
    catalogs: tuple[str, ...] = field(default=())  # the catalogue files used

    def entity(self, name: str) -> Entity:
        """The entity ``name``."""
        for e in self.entities:
            if e.name == name:
                return e
        raise KeyError(name)
