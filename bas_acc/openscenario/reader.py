"""Read an OpenSCENARIO 1.x file into the longitudinal subset of :mod:`.model`.

The file is validated against the standard's schema (the XSDs that the maintained
``scenariogeneration`` package ships, checked by libxml2 through ``lxml``), its parameter
declarations are read with ``scenariogeneration``'s own reader and overridden by
``--param NAME=VALUE`` (type and ``ConstraintGroup`` checked), ``$name`` and ``${…}``
expressions are evaluated, catalogue references resolved. Anything outside the subset
is refused before the run in one line naming the element and its line in the file:
every element of the file is either read here or listed as meaningless in 1-D
(:data:`IGNORED`), so nothing is skipped silently.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from bas_acc.errors import ConfigError
from bas_acc.openscenario.model import (
    Act,
    ActivateControllerAction,
    Box,
    Condition,
    DistanceAction,
    Dynamics,
    Entity,
    Event,
    LaneChangeAction,
    Maneuver,
    ManeuverGroup,
    Scenario,
    SpeedAction,
    Story,
    TeleportAction,
    Trigger,
)
from bas_acc.openscenario.parameters import (
    RULES,
    constraint_groups,
    describe_constraints,
    evaluate,
    typed,
)

__all__ = ["read_scenario", "IGNORED", "DATA"]

#: The scenario files shipped with bas_acc (ASAM's ALKS scenarios, MPL-2.0).
DATA = Path(__file__).parent / "data"

#: Elements that carry nothing for a 1-D longitudinal run (read past, with their subtrees).
IGNORED = frozenset({
    "FileHeader", "ParameterDeclarations", "CatalogLocations", "RoadNetwork",
})  # fmt: skip


@functools.lru_cache(maxsize=4)
def _schema(version: str) -> Any:
    """The OpenSCENARIO XSD of ``version`` (1.0 … 1.3) that scenariogeneration ships (libxml2)."""
    import scenariogeneration
    from lxml import etree

    name = {"1.3": "OpenSCENARIO_1_3_1.xsd"}.get(
        version, f"OpenSCENARIO_{version[0]}_{version[2]}.xsd"
    )
    path = Path(scenariogeneration.__file__).parent.parent / "schemas" / name
    if not path.is_file():
        raise ConfigError(f"no OpenSCENARIO {version} schema in scenariogeneration ({path})")
    return etree.XMLSchema(etree.parse(str(path)))


class _Reader:
    """One file's walk: parameters in, model out, every element accounted for."""

    def __init__(self, path: Path, overrides: Mapping[str, str]) -> None:
        self.path = path
        self.base = path.parent
        self.tree = _parse_xml(path, "scenario_file")
        self.root = self.tree.getroot()
        if self.root.tag != "OpenSCENARIO":
            raise ConfigError(f"{path}: not an OpenSCENARIO file (root <{self.root.tag}>)")
        self.seen: set[Any] = set()
        self._validate()
        self.params = self._parameters(overrides)
        self.catalogs: list[str] = []

    # --- where things are ---------------------------------------------------------------

    def where(self, el: Any) -> str:
        """``FILE:LINE <Tag> (element path)`` for messages."""
        return f"{self.path.name}:{el.sourceline}: <{el.tag}> at {self.tree.getpath(el)}"

    def refuse(self, el: Any, why: str = "is not in bas_acc's OpenSCENARIO subset") -> ConfigError:
        return ConfigError(f"{self.where(el)} {why}")

    def mark(self, el: Any, *, deep: bool = False) -> Any:
        if deep:
            self.seen.update(el.iter())
        else:
            self.seen.add(el)
        return el

    def child(self, el: Any, tag: str, *, required: bool = True) -> Any:
        found = el.find(tag)
        if found is None and required:
            raise self.refuse(el, f"needs a <{tag}>")
        if found is not None:
            self.seen.add(found)
        return found

    def only_child(self, el: Any) -> Any:
        kids = [k for k in el if isinstance(k.tag, str)]
        if len(kids) != 1:
            raise self.refuse(el, f"must have one child element, has {len(kids)}")
        return self.mark(kids[0])

    # --- schema and parameters ----------------------------------------------------------

    def _validate(self) -> None:
        header = self.root.find("FileHeader")
        if header is None:
            raise ConfigError(f"{self.path.name}: no <FileHeader>")
        major, minor = header.get("revMajor", "?"), header.get("revMinor", "?")
        if major != "1" or minor not in ("0", "1", "2", "3"):
            raise ConfigError(
                f"{self.where(header)} OpenSCENARIO must be 1.0 to 1.3, got {major}.{minor}"
            )
        schema = _schema(f"{major}.{minor}")
        if not schema.validate(self.tree):
            first = schema.error_log[0]
            raise ConfigError(
                f"{self.path.name}:{first.line}: not valid OpenSCENARIO {major}.{minor} at "
                f"{first.path}: {first.message}"
            )

    def _parameters(self, overrides: Mapping[str, str]) -> dict[str, Any]:
        from xml.etree import ElementTree as ET

        from scenariogeneration.xosc.utils import ParameterDeclarations

        decl_el = self.root.find("ParameterDeclarations")
        declared: dict[str, Any] = {}
        if decl_el is not None:
            from lxml import etree

            # scenariogeneration's own reader of the declarations (it reads ElementTree)
            decls = ParameterDeclarations.parse(ET.fromstring(etree.tostring(decl_el)))
            for d in decls.parameters:
                declared[d.name] = d
        unknown = sorted(set(overrides) - set(declared))
        if unknown:
            names = ", ".join(declared) or "none"
            raise ConfigError(
                f"param {unknown[0]} is not declared in {self.path.name} (it declares {names}), "
                f"got param={unknown[0]}={overrides[unknown[0]]!r}"
            )
        values: dict[str, Any] = {}
        for name, d in declared.items():
            kind = d.parameter_type.get_name()
            given = name in overrides
            text = overrides[name] if given else str(d.value)
            if text.startswith("$") and not given:  # a declaration referring to another
                text = str(self._substitute(text, values, where=f"ParameterDeclaration {name}"))
            value = typed(name, kind, text, given)
            resolve = functools.partial(
                self._substitute,
                params=values,
                where=f"ParameterDeclaration {name} ConstraintGroup",
            )
            for ok in constraint_groups(d, kind, resolve):
                if ok(value):
                    break
            else:
                if d.constraint_groups:
                    raise ConfigError(
                        f"param {name} must satisfy {describe_constraints(d)} "
                        f"(ConstraintGroup of {self.path.name}), got {name}={text}"
                    )
            values[name] = value
        return values

    def _substitute(self, text: str, params: Mapping[str, Any], *, where: str) -> Any:
        if text.startswith("${") and text.endswith("}"):
            try:
                return evaluate(text[2:-1], params)
            except (ValueError, TypeError, OverflowError) as exc:
                raise ConfigError(f"{self.path.name}: {where}: expression {text}: {exc}") from None
        if text.startswith("$"):
            name = text[1:]
            if name not in params:
                raise ConfigError(f"{self.path.name}: {where}: parameter {text} is not declared")
            return params[name]
        return text

    def attr(self, el: Any, name: str, default: Any = ..., *, kind: type = str) -> Any:
        """Attribute ``name`` of ``el``, parameters and expressions resolved, as ``kind``."""
        raw = el.get(name)
        if raw is None:
            if default is ...:
                raise self.refuse(el, f"needs attribute {name}")
            return default
        value = self._substitute(raw, self.params, where=f"{self.where(el)} {name}")
        try:
            if kind is bool:
                if isinstance(value, bool):
                    return value
                if str(value).lower() in ("true", "false"):
                    return str(value).lower() == "true"
                raise ValueError
            if kind is float:
                out = float(value)
                if not math.isfinite(out):
                    raise ValueError
                return out
            if kind is int:
                f = float(value)
                if not f.is_integer():
                    raise ValueError
                return int(f)
            return str(value)
        except (TypeError, ValueError):
            raise self.refuse(
                el, f"{name} must be a {kind.__name__}, got {name}={raw!r} ({value!r})"
            ) from None

    # --- the file -----------------------------------------------------------------------

    def read(self) -> Scenario:
        self.mark(self.root)
        for kind, what in (("ParameterValueDistribution", "a variation file (its cases are a "
                            "batch: not yet supported)"), ("Catalog", "a catalogue")):  # fmt: skip
            el = self.root.find(kind)
            if el is not None:
                raise self.refuse(el, f"makes {self.path.name} {what}, not a scenario to run")
        for tag in IGNORED:
            for el in self.root.findall(tag):
                self.mark(el, deep=True)
        self.catalog_dirs = self._catalog_locations()
        road, lane_width = self._road()
        entities_el = self.child(self.root, "Entities")
        entities = tuple(self._entity(e) for e in entities_el)
        names = {e.name for e in entities}
        ego = self._ego(entities, entities_el)
        sb = self.child(self.root, "Storyboard")
        init_el = self.child(sb, "Init")
        actions_el = self.child(init_el, "Actions")
        init: list[tuple[str, Any]] = []
        for p in actions_el:
            if not isinstance(p.tag, str):
                continue
            if p.tag != "Private":
                raise self.refuse(p)
            self.mark(p)
            who = self._entity_ref(p, "entityRef", names)
            for pa in p:
                if isinstance(pa.tag, str):
                    init.append((who, self._private_action(self.mark(pa), names)))
        stories = tuple(self._story(s, names) for s in sb.findall("Story"))
        stop_el = sb.find("StopTrigger")
        stop = self._trigger(self.mark(stop_el), names) if stop_el is not None else Trigger()
        self.mark(sb)
        for el in self.root.iter():
            if isinstance(el.tag, str) and el not in self.seen:
                raise self.refuse(el)
        return Scenario(
            path=str(self.path), parameters=dict(self.params), entities=entities, ego=ego,
            init=tuple(init), stories=stories, stop=stop, lane_width=lane_width, road=road,
            catalogs=tuple(sorted(set(self.catalogs))),
        )  # fmt: skip

    def _catalog_locations(self) -> dict[str, Path]:
        out: dict[str, Path] = {}
        loc = self.root.find("CatalogLocations")
        for kind in loc if loc is not None else ():
            if not isinstance(kind.tag, str):
                continue
            d = kind.find("Directory")
            if d is not None:
                out[kind.tag] = self.base / str(self.attr(d, "path"))
        return out

    def _road(self) -> tuple[str | None, float]:
        """The OpenDRIVE file and the width of its lanes [m] (3.5 without a road)."""
        rn = self.root.find("RoadNetwork")
        logic = rn.find("LogicFile") if rn is not None else None
        if logic is None:
            return None, 3.5
        path = self.base / str(self.attr(logic, "filepath"))
        if not path.is_file():
            raise ConfigError(f"{self.where(logic)} road file {path} does not exist")
        road = _parse_xml(path, f"{self.where(logic)} road file")
        widths = {
            float(w.get("a", "nan"))
            for w in road.iter("width")
            if w.getparent().get("type", "driving") == "driving"
        }
        widths = {w for w in widths if math.isfinite(w) and w > 0}
        return str(path), (max(widths) if widths else 3.5)

    def _catalog_entry(self, ref: Any, kinds: tuple[str, ...]) -> Any:
        catalog = str(self.attr(ref, "catalogName"))
        entry = str(self.attr(ref, "entryName"))
        for d in self.catalog_dirs.values():
            for f in sorted(d.glob("*.xosc")) if d.is_dir() else ():
                cat = _parse_xml(f, f"{self.where(ref)} catalogue").getroot().find("Catalog")
                if cat is None or cat.get("name") != catalog:
                    continue
                for item in cat:
                    if item.get("name") == entry and item.tag in kinds:
                        self.catalogs.append(str(f))
                        return item
        where = ", ".join(str(d) for d in self.catalog_dirs.values()) or "no CatalogLocations"
        raise self.refuse(ref, f"names catalogue entry {catalog}/{entry}, not found in {where}")

    def _entity(self, so: Any) -> Entity:
        if so.tag != "ScenarioObject":
            raise self.refuse(so)
        self.mark(so)
        name = str(self.attr(so, "name"))
        ref = so.find("CatalogReference")
        if ref is not None:
            self.mark(ref)
            for k in ref:
                if isinstance(k.tag, str):  # ParameterAssignments: not yet
                    raise self.refuse(k)
            item = self._catalog_entry(ref, ("Vehicle", "Pedestrian", "MiscObject"))
        else:
            item = next((k for k in so if k.tag in ("Vehicle", "Pedestrian", "MiscObject")), None)
            if item is None:
                raise self.refuse(so, "needs a CatalogReference, Vehicle, Pedestrian or MiscObject")
            self.mark(item, deep=True)
        bb = item.find("BoundingBox")
        center, dims = bb.find("Center"), bb.find("Dimensions")
        box = Box(length=_number(dims, "length"), center_x=_number(center, "x"))
        perf = item.find("Performance")
        controller = None
        oc = so.find("ObjectController")
        if oc is not None:
            self.mark(oc, deep=True)
            cref = oc.find("CatalogReference")
            if cref is not None:
                controller = str(self.attr(cref, "entryName"))
            else:
                ctrl = oc.find("Controller")
                controller = ctrl.get("name", "controller") if ctrl is not None else "controller"

        def perf_value(key: str) -> float | None:
            return _number(perf, key) if perf is not None and perf.get(key) else None

        return Entity(
            name=name, kind=item.tag, model=str(item.get("name")), box=box,
            max_speed=perf_value("maxSpeed"), max_acceleration=perf_value("maxAcceleration"),
            max_deceleration=perf_value("maxDeceleration"), controller=controller,
        )  # fmt: skip

    def _ego(self, entities: tuple[Entity, ...], el: Any) -> str:
        controlled = [e.name for e in entities if e.controller is not None]
        if len(controlled) == 1:
            return controlled[0]
        named = [e.name for e in entities if e.name.lower() == "ego"]
        if len(named) == 1:
            return named[0]
        raise self.refuse(
            el,
            "must have one entity under an ObjectController (the ego) or one named Ego, "
            f"has {len(controlled)} controlled: {', '.join(controlled) or 'none'}",
        )

    def _entity_ref(self, el: Any, attr: str, names: set[str]) -> str:
        who = str(self.attr(el, attr))
        if who not in names:
            raise self.refuse(el, f"{attr}={who!r} is not an entity ({', '.join(sorted(names))})")
        return who

    # --- actions ------------------------------------------------------------------------

    def _private_action(self, pa: Any, names: set[str]) -> Any:
        if pa.tag != "PrivateAction":
            raise self.refuse(pa)
        kind = self.only_child(pa)
        if kind.tag == "TeleportAction":
            pos = self.only_child(self.child(kind, "Position"))
            orient = pos.find("Orientation")
            if orient is not None:
                self.mark(orient)
                if any(float(self.attr(orient, k, 0.0, kind=float)) != 0.0 for k in "hpr"):
                    raise self.refuse(orient, "with a non-zero angle is not in bas_acc's subset")
            if pos.tag == "LanePosition":
                return TeleportAction(
                    s=self.attr(pos, "s", kind=float), lane=self.attr(pos, "laneId", kind=int),
                    offset=self.attr(pos, "offset", 0.0, kind=float),
                )  # fmt: skip
            if pos.tag == "RelativeLanePosition":
                if pos.get("ds") is None:
                    raise self.refuse(pos, "without ds (dsLane) is not in bas_acc's subset")
                return TeleportAction(
                    s=self.attr(pos, "ds", kind=float), lane=self.attr(pos, "dLane", kind=int),
                    offset=self.attr(pos, "offset", 0.0, kind=float),
                    relative_to=self._entity_ref(pos, "entityRef", names),
                )  # fmt: skip
            raise self.refuse(pos)
        if kind.tag == "LongitudinalAction":
            act = self.only_child(kind)
            if act.tag == "SpeedAction":
                return self._speed_action(act, names)
            if act.tag == "LongitudinalDistanceAction":
                return self._distance_action(act, names)
            raise self.refuse(act)
        if kind.tag == "LateralAction":
            act = self.only_child(kind)
            if act.tag != "LaneChangeAction":
                raise self.refuse(act)
            if act.get("targetLaneOffset") not in (None, "0", "0.0"):
                raise self.refuse(act, "with a targetLaneOffset is not in bas_acc's subset")
            dyn = self._dynamics(self.child(act, "LaneChangeActionDynamics"))
            target = self.only_child(self.child(act, "LaneChangeTarget"))
            if target.tag == "RelativeTargetLane":
                return LaneChangeAction(dyn, self.attr(target, "value", kind=int),
                                        self._entity_ref(target, "entityRef", names))  # fmt: skip
            if target.tag == "AbsoluteTargetLane":
                return LaneChangeAction(dyn, self.attr(target, "value", kind=int))
            raise self.refuse(target)
        if kind.tag == "ControllerAction":
            act = self.only_child(kind)
            if act.tag != "ActivateControllerAction":
                raise self.refuse(act)
            return ActivateControllerAction(self.attr(act, "longitudinal", True, kind=bool))
        raise self.refuse(kind)

    def _dynamics(self, el: Any) -> Dynamics:
        shape = str(self.attr(el, "dynamicsShape"))
        dim = str(self.attr(el, "dynamicsDimension"))
        if shape not in ("step", "linear", "cubic", "sinusoidal"):
            raise self.refuse(el, f"dynamicsShape={shape!r} is not in bas_acc's subset")
        value = self.attr(el, "value", kind=float)
        if value < 0 and dim != "rate":
            raise self.refuse(el, f"value must be >= 0 for dynamicsDimension={dim}, got {value:g}")
        return Dynamics(shape, dim, value)

    def _speed_action(self, act: Any, names: set[str]) -> SpeedAction:
        dyn = self._dynamics(self.child(act, "SpeedActionDynamics"))
        target = self.only_child(self.child(act, "SpeedActionTarget"))
        if target.tag == "AbsoluteTargetSpeed":
            return SpeedAction(dyn, self.attr(target, "value", kind=float))
        if target.tag == "RelativeTargetSpeed":
            if self.attr(target, "continuous", False, kind=bool):
                raise self.refuse(target, "with continuous=true is not in bas_acc's subset")
            kind = str(self.attr(target, "speedTargetValueType", "delta"))
            if kind not in ("delta", "factor"):
                raise self.refuse(target, f"speedTargetValueType={kind!r} is not delta or factor")
            return SpeedAction(dyn, self.attr(target, "value", kind=float),
                               self._entity_ref(target, "entityRef", names), kind)  # fmt: skip
        raise self.refuse(target)

    def _distance_action(self, act: Any, names: set[str]) -> DistanceAction:
        for k in act:
            if isinstance(k.tag, str):
                raise self.refuse(k)  # DynamicConstraints: not yet
        cs = str(self.attr(act, "coordinateSystem", "entity"))
        if cs not in ("entity", "lane", "road"):
            raise self.refuse(act, f"coordinateSystem={cs!r} is not in bas_acc's subset")
        disp = str(self.attr(act, "displacement", "any"))
        if disp not in ("leadingReferencedEntity", "trailingReferencedEntity"):
            raise self.refuse(act, f"displacement={disp!r} is not in bas_acc's subset")
        distance = self.attr(act, "distance", None, kind=float)
        gap = self.attr(act, "timeGap", None, kind=float)
        if (distance is None) == (gap is None):
            raise self.refuse(act, "needs one of distance or timeGap")
        return DistanceAction(
            entity=self._entity_ref(act, "entityRef", names), distance=distance, time_gap=gap,
            freespace=self.attr(act, "freespace", kind=bool),
            leading=disp == "leadingReferencedEntity",
            continuous=self.attr(act, "continuous", kind=bool),
        )  # fmt: skip

    # --- the storyboard -----------------------------------------------------------------

    def _story(self, el: Any, names: set[str]) -> Story:
        self.mark(el)
        acts = []
        for a in el:
            if not isinstance(a.tag, str):
                continue
            if a.tag != "Act":
                raise self.refuse(a)
            acts.append(self._act(self.mark(a), names))
        return Story(str(self.attr(el, "name")), tuple(acts))

    def _act(self, el: Any, names: set[str]) -> Act:
        groups = []
        for mg in el.findall("ManeuverGroup"):
            self.mark(mg)
            if self.attr(mg, "maximumExecutionCount", 1, kind=int) != 1:
                raise self.refuse(mg, "with maximumExecutionCount other than 1 is not in "
                                      "bas_acc's subset")  # fmt: skip
            actors_el = self.child(mg, "Actors")
            if self.attr(actors_el, "selectTriggeringEntities", False, kind=bool):
                raise self.refuse(actors_el, "with selectTriggeringEntities=true is not in "
                                             "bas_acc's subset")  # fmt: skip
            actors = tuple(self._entity_ref(self.mark(r), "entityRef", names)
                           for r in actors_el.findall("EntityRef"))  # fmt: skip
            maneuvers = []
            for m in mg.findall("Maneuver"):
                self.mark(m)
                events = tuple(self._event(self.mark(e), actors, names)
                               for e in m.findall("Event"))  # fmt: skip
                maneuvers.append(Maneuver(str(self.attr(m, "name")), events))
            groups.append(ManeuverGroup(str(self.attr(mg, "name")), actors, tuple(maneuvers)))
        start = self._trigger(self.child(el, "StartTrigger", required=False), names)
        stop_el = self.child(el, "StopTrigger", required=False)
        stop = self._trigger(stop_el, names) if stop_el is not None else None
        return Act(str(self.attr(el, "name")), tuple(groups), start, stop)

    def _event(self, el: Any, actors: tuple[str, ...], names: set[str]) -> Event:
        if self.attr(el, "maximumExecutionCount", 1, kind=int) != 1:
            raise self.refuse(el, "with maximumExecutionCount other than 1 is not in "
                                  "bas_acc's subset")  # fmt: skip
        priority = str(self.attr(el, "priority", "overwrite"))
        if priority == "override":  # the 1.2 name of 1.1's overwrite
            priority = "overwrite"
        actions = []
        for a in el.findall("Action"):
            self.mark(a)
            pa = self.only_child(a)
            action = self._private_action(pa, names)
            if isinstance(action, ActivateControllerAction) and not actors:
                raise self.refuse(a, "has no actor")
            actions.append((str(self.attr(a, "name")), action))
        start = self._trigger(self.child(el, "StartTrigger", required=False), names)
        return Event(str(self.attr(el, "name")), tuple(actions), start, priority)

    def _trigger(self, el: Any, names: set[str]) -> Trigger:
        if el is None:
            return Trigger()
        groups = []
        for g in el:
            if not isinstance(g.tag, str):
                continue
            if g.tag != "ConditionGroup":
                raise self.refuse(g)
            self.mark(g)
            groups.append(tuple(self._condition(self.mark(c), names)
                                for c in g if isinstance(c.tag, str)))  # fmt: skip
        return Trigger(tuple(groups))

    def _condition(self, el: Any, names: set[str]) -> Condition:
        if el.tag != "Condition":
            raise self.refuse(el)
        base: dict[str, Any] = {
            "name": str(self.attr(el, "name")),
            "delay": self.attr(el, "delay", 0.0, kind=float),
            "edge": str(self.attr(el, "conditionEdge")),
        }
        if base["delay"] < 0:
            raise self.refuse(el, f"delay must be >= 0, got delay={base['delay']:g}")
        by = self.only_child(el)
        if by.tag == "ByValueCondition":
            c = self.only_child(by)
            if c.tag == "SimulationTimeCondition":
                return Condition(kind="simulation_time", rule=self._rule(c),
                                 value=self.attr(c, "value", kind=float), **base)  # fmt: skip
            if c.tag == "StoryboardElementStateCondition":
                return Condition(
                    kind="element_state", element_type=str(self.attr(c, "storyboardElementType")),
                    element_ref=str(self.attr(c, "storyboardElementRef")),
                    state=str(self.attr(c, "state")), **base,
                )  # fmt: skip
            raise self.refuse(c)
        if by.tag != "ByEntityCondition":
            raise self.refuse(by)
        te = self.child(by, "TriggeringEntities")
        triggering = tuple(self._entity_ref(self.mark(r), "entityRef", names)
                           for r in te.findall("EntityRef"))  # fmt: skip
        base["triggering"] = triggering
        base["triggering_rule"] = str(self.attr(te, "triggeringEntitiesRule"))
        c = self.only_child(self.child(by, "EntityCondition"))
        if c.tag in ("RelativeDistanceCondition", "TimeHeadwayCondition"):
            if c.tag == "RelativeDistanceCondition":
                rdt = str(self.attr(c, "relativeDistanceType"))
                if rdt != "longitudinal":
                    raise self.refuse(c, f"relativeDistanceType={rdt!r} is not in bas_acc's subset")
            else:
                if not self.attr(c, "alongRoute", True, kind=bool):
                    raise self.refuse(c, "with alongRoute=false is not in bas_acc's subset")
            cs = str(self.attr(c, "coordinateSystem", "entity"))
            if cs not in ("entity", "lane", "road"):
                raise self.refuse(c, f"coordinateSystem={cs!r} is not in bas_acc's subset")
            kind = "relative_distance" if c.tag == "RelativeDistanceCondition" else "time_headway"
            return Condition(
                kind=kind, rule=self._rule(c), value=self.attr(c, "value", kind=float),
                entity=self._entity_ref(c, "entityRef", names),
                freespace=self.attr(c, "freespace", kind=bool), **base,
            )  # fmt: skip
        if c.tag == "TimeToCollisionCondition":
            target = self.only_child(self.child(c, "TimeToCollisionConditionTarget"))
            if target.tag != "EntityRef":
                raise self.refuse(target, "(a position target) is not in bas_acc's subset")
            return Condition(
                kind="time_to_collision", rule=self._rule(c),
                value=self.attr(c, "value", kind=float),
                entity=self._entity_ref(target, "entityRef", names),
                freespace=self.attr(c, "freespace", kind=bool), **base,
            )  # fmt: skip
        if c.tag == "SpeedCondition":
            if c.get("direction") not in (None, "longitudinal"):
                raise self.refuse(c, f"direction={c.get('direction')!r} is not in bas_acc's subset")
            return Condition(kind="speed", rule=self._rule(c),
                             value=self.attr(c, "value", kind=float), **base)  # fmt: skip
        raise self.refuse(c)

    def _rule(self, el: Any) -> str:
        rule = str(self.attr(el, "rule"))
        if rule not in RULES:
            raise self.refuse(el, f"rule={rule!r} is not one of {', '.join(RULES)}")
        return rule


def _number(el: Any, name: str) -> float:
    """A catalogue entry's number (an entry's own parameters are not in the subset)."""
    raw = el.get(name)
    try:
        value = float(raw)
        if not math.isfinite(value):
            raise ValueError
        return value
    except (TypeError, ValueError):
        where = f"{Path(el.getroottree().docinfo.URL or '?').name}:{el.sourceline}: <{el.tag}>"
        raise ConfigError(
            f"{where} {name} must be a number, got {name}={raw!r} (parameters inside a "
            "catalogue entry are not in bas_acc's subset)"
        ) from None


def read_scenario(path: str | Path, params: Mapping[str, str] | None = None) -> Scenario:
    """The scenario of the OpenSCENARIO file ``path``, ``params`` overriding its declarations.

    Raises :class:`~bas_acc.errors.ConfigError` in one line for a file that is not valid
    OpenSCENARIO, an undeclared or ill-typed parameter, an unresolved catalogue entry, or
    an element outside the subset (named with its line and element path).
    """
    p = Path(path)
    if not p.is_file():
        raise ConfigError(
            f"scenario_file must be an OpenSCENARIO file, got scenario_file={str(path)!r}"
        )
    return _Reader(p.resolve(), dict(params or {})).read()


def _parse_xml(path: Path, what: str) -> Any:
    """The XML tree of ``path`` (``what`` names it), or one line saying why it has none."""
    from lxml import etree

    try:
        return etree.parse(str(path))
    except OSError as exc:
        raise ConfigError(f"{what} {path} cannot be read: {exc}") from None
    except etree.XMLSyntaxError as exc:
        first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise ConfigError(f"{what} {path} is not an XML file: {first}") from None
