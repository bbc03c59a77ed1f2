"""The controlled vehicles of a log: one rule for check, inspect, plot, export and layout.

A single-follower log has its messages at the top level (``/ego/state``); a log of
many controlled vehicles has one namespace per vehicle (``/f1/ego/state``,
``/f1/acc/gap``, …; a SUMO run names them by vehicle id, ``/<id>/ego/state``) and its
``run`` metadata says which: ``vehicles`` (the namespaces, in string order; both the
analytic platoon and SUMO write it) and, for the analytic platoon, ``platoon`` = N
(its followers are ``f1 … fN``). :func:`log_vehicles` reads both and the topics and
returns the vehicles with every place where they disagree (:class:`LogVehicles`):
``check`` and ``inspect``'s verdict call such a log unjudged with those reasons; the
views (plot, export, layout) show the vehicles the topics have, so that a log that
disagrees can still be looked at. Vehicles are in string order: the metadata's
``vehicles`` first, in its order, then any other namespace front to back by its first
logged position ``x``, then by name. :func:`vehicle_log` gives one vehicle's part as a
single-follower log (a :class:`VehicleLog`), which every single-follower metric and
check takes unchanged.
"""

from __future__ import annotations

import dataclasses
import re
from collections import Counter
from typing import Any

import numpy as np

from bas_acc.errors import ConfigError, LogError
from bas_acc.log.reader import Log
from bas_acc.log.topics import JUDGEABLE_END_REASONS, SCENE_TOPIC, TOPICS, TRAFFIC_TOPIC

__all__ = [
    "LogVehicles",
    "VehicleLog",
    "log_vehicles",
    "view_vehicles",
    "vehicle_log",
    "one_vehicle",
    "vehicle_topic",
]

_PER_STEP = tuple(name for name, topic in TOPICS.items() if topic.per_step)
#: the per-step topics every vehicle has at every step (the others only with a lead)
_EVERY_STEP = tuple(name for name in _PER_STEP if TOPICS[name].only_if is None)
_NAMESPACED = re.compile(
    r"^/(?P<vehicle>.+?)(?P<topic>" + "|".join(re.escape(t) for t in _PER_STEP) + r")$"
)
_RUN_TOPICS = frozenset({SCENE_TOPIC, TRAFFIC_TOPIC})
_EGO, _GAP, _LEAD = "/ego/state", "/acc/gap", "/lead/state"
_STREAM_END = "ego_arrived"  # a warning with this reason: the vehicle reached its route's end


def vehicle_topic(vehicle: str, topic: str) -> str:
    """``/{vehicle}{topic}``: ``vehicle_topic("f3", "/acc/gap")`` is ``/f3/acc/gap``."""
    return f"/{vehicle}{topic}"


@dataclasses.dataclass
class VehicleLog(Log):
    """One vehicle's part of a log of many (:func:`vehicle_log`): a single-follower log."""

    vehicle: str = ""


@dataclasses.dataclass(frozen=True)
class LogVehicles:
    """What :func:`log_vehicles` found: the vehicles, and where the evidence disagrees.

    ``names``: every namespace with per-step messages, in string order (empty: a
    single-follower log). ``leaderless``: those with steps but never a lead (no
    ``lead/state`` nor ``acc/gap`` message: nothing to judge; reported, not judged).
    ``stepless``: those with per-step messages but no ``ego/state`` (no steps).
    ``judged``: those a check judges (steps and gap messages).
    ``top_level``: the log has top-level per-step messages (``/ego/state``, ...).
    ``unjudged``: one phrase per disagreement between the metadata, the topics and the
    events (a log with any cannot be certified).
    """

    names: tuple[str, ...] = ()
    leaderless: tuple[str, ...] = ()
    stepless: tuple[str, ...] = ()
    judged: tuple[str, ...] = ()
    top_level: bool = False
    unjudged: tuple[str, ...] = ()

    @property
    def many(self) -> bool:
        """Whether the log is judged vehicle by vehicle (namespaces, or anything amiss)."""
        return bool(self.names or self.unjudged)


def _names(value: Any) -> list[str] | None:
    if isinstance(value, list) and all(isinstance(v, str) and v for v in value):
        return value
    return None


def _shown(log: Any) -> tuple[dict[str, set[str]], list[str], list[str]]:
    """Namespace → its per-step topics with messages; the top-level per-step topics; others.

    The others are the topics with messages that are neither the run's own (``/events``,
    ``/scene``, ...) nor a vehicle's per-step topic (``//ego/state``, ``/f1/events``).
    """
    named: dict[str, set[str]] = {}
    top = []
    others = []
    for topic, count in log.counts.items():
        if not count or topic.startswith("/foxglove"):
            continue
        if topic in _PER_STEP:
            top.append(topic)
        elif m := _NAMESPACED.match(topic):
            named.setdefault(m["vehicle"], set()).add(m["topic"])
        elif topic not in TOPICS and topic not in _RUN_TOPICS:
            others.append(topic)
    return named, top, others


def _listed(config: Any, reasons: list[str]) -> list[str] | None:
    """The vehicles the ``run`` metadata lists (``vehicles``, ``platoon``); None: none."""
    if not isinstance(config, dict):
        return None
    listed = None
    if config.get("vehicles") is not None:
        listed = _names(config["vehicles"])
        if listed is None:
            reasons.append(
                f"the run metadata's vehicles is not a list of vehicle names, got "
                f"{config['vehicles']!r}"
            )
            return None
        twice = sorted(v for v, k in Counter(listed).items() if k > 1)
        if twice:
            reasons.append(f"the run metadata lists vehicle {twice[0]!r} twice")
        listed = list(dict.fromkeys(listed))
        _also_listed(config, listed, reasons)
    n = config.get("platoon")
    if n is None:
        return listed
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        reasons.append(f"the run metadata's platoon is not a count of followers, got {n!r}")
        return listed
    followers = [f"f{i}" for i in range(1, n + 1)]
    if listed is None:
        reasons.append(f"the run metadata has platoon {n} but lists no vehicles")
    elif listed != followers:
        reasons.append(
            f"the run metadata has platoon {n} (vehicles f1 … f{n}) but lists vehicles "
            f"{', '.join(listed) or 'none'}"
        )
    return followers if listed is None else listed


def _also_listed(config: dict[str, Any], listed: list[str], reasons: list[str]) -> None:
    """``ego`` (a list), the keys of ``vehicle_controllers`` and ``vehicle_vtypes``: ``vehicles``.

    A SUMO run names its vehicles in each (in string order).
    """
    for key in ("ego", "vehicle_controllers", "vehicle_vtypes"):
        value = config.get(key)
        if isinstance(value, dict):
            value = list(value)
        if isinstance(value, list) and value != listed:
            shown = ", ".join(map(str, value)) or "none"
            reasons.append(
                f"the run metadata's {key} ({shown}) and its vehicles "
                f"({', '.join(listed) or 'none'}) disagree"
            )


def _quoted(names: Any) -> str:
    return ", ".join(sorted(names))


def log_vehicles(log: Any) -> LogVehicles:
    """The controlled vehicles of ``log`` by the one rule (see the module docstring).

    The vehicles are what the ``run`` metadata lists and what the topics show. Every
    disagreement is a reason in ``unjudged``: a vehicle listed without messages or with
    messages but not listed (renamed, extra), listed twice, a ``platoon`` count or a
    SUMO run's other lists that disagree, a namespace nested under another vehicle's,
    a topic under a namespace that is not a per-step one, a vehicle that misses a
    per-step topic the others have or has a lead but no gap (or, in the analytic
    world, where every follower has a lead, no lead at all), a top-level stream
    beside the namespaces, an event naming a vehicle the log does not have (but the
    simulator's warnings, about any car) or a violation or collision of one that never
    had a lead, an ``end`` event that counts other than the namespaces. A
    :class:`VehicleLog` (one vehicle's part) is a single-follower log.
    """
    if isinstance(log, VehicleLog):
        return LogVehicles(top_level=True)
    reasons: list[str] = []
    config = log.run_config
    named, top, others = _shown(log)
    listed = _listed(config, reasons)
    reasons += _listed_reasons(listed, named)
    reasons += _topic_reasons(named, top, others)
    stepless, leaderless, data = _data_reasons(log, named)
    reasons += data
    reasons += _event_reasons(log.events, named, leaderless)
    order = [v for v in (listed or ()) if v in named]

    def front_first(vehicle: str) -> tuple[float, str]:
        ego = log.topics.get(vehicle_topic(vehicle, _EGO)) or {}
        x = np.asarray(ego.get("x", ()), dtype=float)
        first = x[np.isfinite(x)][:1]
        return (-float(first[0]) if first.size else np.inf, vehicle)

    order += sorted(set(named) - set(order), key=front_first)
    return LogVehicles(
        names=tuple(order),
        leaderless=tuple(v for v in order if v in leaderless),
        stepless=tuple(v for v in order if v in stepless),
        judged=tuple(v for v in order if v not in stepless and _GAP in named[v]),
        top_level=bool(top),
        unjudged=tuple(dict.fromkeys(reasons)),
    )


def _listed_reasons(listed: list[str] | None, named: dict[str, set[str]]) -> list[str]:
    """The metadata's vehicles against the namespaces: missing, extra, none listed."""
    if listed is None:
        if not named:
            return []
        return [
            f"the log has vehicle namespaces ({_quoted(named)}) but its run metadata lists "
            "no vehicles"
        ]
    out = []
    missing = [v for v in listed if v not in named]
    extra = sorted(v for v in named if v not in listed)
    if missing:
        more = f" ({len(missing)} vehicles missing: {_quoted(missing)})" if missing[1:] else ""
        out.append(
            f"the run metadata lists vehicle {missing[0]!r}, the log has no "
            f"{vehicle_topic(missing[0], '/…')} messages{more}"
        )
    if extra:
        more = f"; {len(extra)} such namespaces: {_quoted(extra)}" if extra[1:] else ""
        out.append(
            f"the log has {vehicle_topic(extra[0], '/…')} messages, but {extra[0]!r} is not a "
            f"vehicle the run metadata lists ({', '.join(listed) or 'none'}){more}"
        )
    return out


def _topic_reasons(named: dict[str, set[str]], top: list[str], others: list[str]) -> list[str]:
    """A top-level stream beside namespaces, topics of no vehicle's, nested namespaces."""
    out = []
    if named and top:
        out.append(
            f"a top-level {sorted(top)[0]} stream beside the vehicles' namespaces "
            f"({_quoted(named)})"
        )
    for topic in sorted(others):
        owner = [v for v in named if topic.startswith(f"/{v}/")]
        if owner or topic.endswith(_PER_STEP):
            whose = f"under vehicle {owner[0]!r}'s namespace" if owner else "of no vehicle"
            out.append(f"a {topic} topic {whose}, not one of its per-step topics")
    for v in sorted(named):
        outer = [w for w in named if v.startswith(w + "/")]
        if outer:
            out.append(
                f"{vehicle_topic(v, sorted(named[v])[0])} is nested under vehicle "
                f"{outer[0]!r}'s namespace"
            )
    return out


def _data_reasons(log: Any, named: dict[str, set[str]]) -> tuple[list[str], list[str], list[str]]:
    """The vehicles without steps, those without a leader, and what each vehicle's data lacks.

    Every vehicle has the per-step topics the others have, as many messages of each
    as of its ``ego/state``, and a gap wherever it has a lead; one with neither never
    had a leader (in the analytic world that cannot be: every follower has a lead).
    """
    out = []
    stepless = [
        v
        for v in sorted(named)
        if not len((log.topics.get(vehicle_topic(v, _EGO)) or {}).get("t", ()))
    ]
    for v in stepless:
        out.append(
            f"vehicle {v!r} has {vehicle_topic(v, sorted(named[v])[0])} messages but no "
            f"{vehicle_topic(v, _EGO)} messages: no steps"
        )
    every = set().union(*named.values()) & set(_EVERY_STEP) if named else set()
    config = log.run_config if isinstance(log.run_config, dict) else {}
    analytic = config.get("platoon") is not None or config.get("world") == "analytic"
    leaderless = []
    for v in sorted(set(named) - set(stepless)):
        has = named[v]
        out += [f"vehicle {v!r} has no {vehicle_topic(v, t)} messages (others do)"
                for t in sorted(every - has)]  # fmt: skip
        n_ego = log.counts.get(vehicle_topic(v, _EGO), 0)
        for topic in sorted(every & has - {_EGO}):
            n = log.counts.get(vehicle_topic(v, topic), 0)
            if n != n_ego:
                out.append(
                    f"vehicle {v!r} has {n} {vehicle_topic(v, topic)} messages and {n_ego} "
                    f"{vehicle_topic(v, _EGO)} messages"
                )
        gap = vehicle_topic(v, _GAP)
        if _GAP not in has and _LEAD in has:
            out.append(f"vehicle {v!r} has {vehicle_topic(v, _LEAD)} but no {gap} messages")
        elif _GAP not in has and analytic:
            out.append(
                f"vehicle {v!r} has no {gap} messages, yet every follower in the analytic "
                "world has a lead"
            )
        elif _GAP not in has:
            leaderless.append(v)
    return stepless, leaderless, out


def _event_reasons(
    events: list[dict[str, Any]], named: dict[str, set[str]], leaderless: list[str]
) -> list[str]:
    """Events naming a vehicle the log lacks (or without a leader), an end counting others."""
    out = []
    for e in events:
        detail = e.get("detail")
        if not isinstance(detail, dict) or "vehicle" not in detail:
            continue
        kind, who, at = e.get("kind"), detail["vehicle"], f"t={float(e['t']):.3f} s"
        # a warning without a reason is the simulator's, about any car of the traffic
        if (kind != "warning" or "reason" in detail) and (
            not isinstance(who, str) or who not in named
        ):
            article = "an" if str(kind)[:1] in "aeiou" else "a"
            its = f" (its vehicles: {', '.join(sorted(named))})" if named else ""
            out.append(
                f"{article} {kind} event at {at} names vehicle {who!r}, which the log does "
                f"not have{its}"
            )
        elif who in leaderless and kind == "violation":
            out.append(f"a violation event at {at} names vehicle {who!r}, which never had a lead")
        elif who in leaderless and kind == "collision":
            out.append(
                f"a collision event at {at} names vehicle {who!r}, which had no leader: its "
                "headway cannot be judged"
            )
    ends = [e for e in events if e.get("kind") == "end" and isinstance(e.get("detail"), dict)]
    counted = ends[-1]["detail"].get("vehicles") if ends else None
    if named and isinstance(counted, int) and counted != len(named):
        out.append(
            f"the end event counts {counted} controlled vehicles, the log has {len(named)} "
            f"({', '.join(sorted(named))})"
        )
    return out


def view_vehicles(log: Any) -> list[str]:
    """:func:`log_vehicles`' names for the views (plot, export, layout); [] for one follower.

    Raises :class:`LogError` for a vehicle with per-step messages but none on its
    ``ego/state`` (the topic whose times are the vehicle's steps).
    """
    found = log_vehicles(log)
    if found.stepless:
        v = found.stepless[0]
        shown = vehicle_topic(v, sorted(_shown(log)[0][v])[0])
        raise LogError(
            f"{log.path.name} has {shown} messages but no "
            f"{vehicle_topic(v, _EGO)} messages: vehicle {v!r} has no steps"
        )
    return list(found.names)


def _vehicle_of(event: dict[str, Any]) -> Any:
    detail = event.get("detail")
    return detail.get("vehicle") if isinstance(detail, dict) else None


def _own_end(events: list[dict[str, Any]], name: str) -> list[dict[str, Any]]:
    """The events of vehicle ``name``'s view, its arrival (if any) as its ``end`` event.

    A vehicle that reached its route's end (a ``warning`` with ``reason`` ``ego_arrived``
    naming it) ended its own stream there: that warning becomes its end, in place of the
    run's (when the run has one that ended it as configured), and the run's events from
    then on that name no vehicle are left out (they happened after it left), so that it
    is judged over its stream.
    """
    arrived = [
        e for e in events
        if e.get("kind") == "warning" and _vehicle_of(e) == name
        and e["detail"].get("reason") == _STREAM_END
    ]  # fmt: skip
    if not arrived:
        return events
    ends = [e for e in events if e.get("kind") == "end"]
    reason = _reason(ends[0]) if len(ends) == 1 else None
    if reason not in JUDGEABLE_END_REASONS:
        return events  # no end, several, or one that makes the run unjudgeable: as it is
    own = [
        {"t": e["t"], "kind": "end", "detail": {"reason": _STREAM_END, "vehicle": name}}
        for e in arrived
    ]  # each (twice is two ends: unjudged)
    left = min(float(e["t"]) for e in arrived)
    kept = [
        e for e in events
        if e.get("kind") != "end" and all(e is not a for a in arrived)
        and (float(e["t"]) < left or _vehicle_of(e) == name)  # its own, later: evidence
    ]  # fmt: skip
    return sorted(kept + own, key=lambda e: float(e["t"]))


def _reason(end: dict[str, Any]) -> Any:
    detail = end.get("detail")
    return detail.get("reason") if isinstance(detail, dict) else None


def vehicle_log(log: Any, name: str | None, *, own_end: bool = False) -> VehicleLog:
    """Vehicle ``name``'s part of a log of many, as a single-follower log.

    Its per-step topics without the ``/{name}`` prefix (``name`` None: the top-level
    ones), ``/scene`` and ``/events`` (the run's), and the events that carry no vehicle
    or this one, as logged. With ``own_end`` (to judge it over its own stream) a vehicle
    that arrived ends there: its arrival is its ``end`` event.
    """
    own = set(_PER_STEP) if name is None else {vehicle_topic(name, t) for t in _PER_STEP}
    cut = 0 if name is None else len(name) + 1

    def mine(topic: str) -> str | None:
        if topic in own:
            return topic[cut:]
        return topic if topic in ("/scene", "/events") else None

    topics = {k: v for t, v in log.topics.items() if (k := mine(t)) is not None}
    counts = {k: v for t, v in log.counts.items() if (k := mine(t)) is not None}
    events = [e for e in log.events if _vehicle_of(e) in (None, name)]
    if name is not None and own_end:
        events = _own_end(events, name)
    fields = {f.name: getattr(log, f.name) for f in dataclasses.fields(Log)}
    fields.update(topics=topics, counts=counts, events=events)
    return VehicleLog(**fields, vehicle=name or "")


def one_vehicle(log: Any, vehicle: str, vehicles: list[str] | None = None) -> Any:
    """Vehicle ``vehicle``'s part of ``log`` as a single-follower log (``--vehicle``).

    Raises :class:`ConfigError` when ``log`` has no such vehicle (or is a
    single-follower log).
    """
    vehicles = view_vehicles(log) if vehicles is None else vehicles
    if not vehicles:
        raise ConfigError(
            f"vehicle must name a vehicle of a platoon log, got vehicle={vehicle!r} "
            f"({log.path.name} is a single-follower log)"
        )
    if vehicle not in vehicles:
        raise ConfigError(
            f"vehicle must be one of {', '.join(vehicles)} (the vehicles of "
            f"{log.path.name}), got vehicle={vehicle!r}"
        )
    return vehicle_log(log, vehicle)
