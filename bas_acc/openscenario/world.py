"""An OpenSCENARIO file run in the analytic world: the ego's lane, its lead, cut-ins, cut-outs.

Every entity of the file moves on 1-D lane coordinates (:mod:`.storyboard`). The ego's
lead is the nearest entity ahead (reference point ahead of the ego's) whose lateral
position (lane and offset) is less than half a lane from the ego's: a vehicle changing
lanes becomes the ego's lead, or stops being it, when its lateral move has crossed half
the lane (its centre crosses the lane boundary); each change is a ``lead_changed`` event.
The gap is
the lead's rear bumper minus the ego's front bumper (catalogue boxes); ``D ≤ 0`` is a
collision and ends the run, as is any entity in the ego's lane overlapping its box (one
that cut in beside it, one from behind).

Until the storyboard activates the ego's controller (``ActivateControllerAction``) the
ego follows the file's own actions and the world drives it (:meth:`drives_follower`);
from then on the controller under test does, through the loop's follower model
(:func:`bas_acc.vehicle.step_follower`, as in :class:`bas_acc.cosim.analytic.AnalyticWorld`).
The storyboard's stop trigger ends the run (``stop_trigger``); every storyboard
transition is a ``storyboard`` event in ``/events``.
"""

from __future__ import annotations

import functools
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from bas_acc.config import RunConfig
from bas_acc.cosim.world import BaseWorld, LeadSnapshot, TrafficSnapshot, WorldEvent, WorldSnapshot
from bas_acc.errors import ConfigError, WorldError, check_positive
from bas_acc.openscenario.model import (
    ActivateControllerAction,
    DistanceAction,
    LaneChangeAction,
    Scenario,
    SpeedAction,
    TeleportAction,
)
from bas_acc.openscenario.parameters import parse_params
from bas_acc.openscenario.reader import DATA, read_scenario
from bas_acc.openscenario.storyboard import Storyboard
from bas_acc.plugins import Option
from bas_acc.vehicle import PAPER_VEHICLE, FollowerState, VehicleParams, acceleration

__all__ = ["ScenarioWorld", "load_scenario", "scenario_path", "ALKS", "MAX_DURATION"]

ALKS = DATA / "alks" / "concrete_scenarios"  # the shipped ALKS templates (alks:4.3.2, ...)
MAX_DURATION = 3600.0  # [s] the run's default duration: the file's stop trigger ends it first


def _params_key(params: Mapping[str, Any] | None) -> tuple[tuple[str, str], ...]:
    return tuple(sorted((str(k), _text(v)) for k, v in (params or {}).items()))


def _text(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    return str(value)


@functools.lru_cache(maxsize=64)
def _load(path: str, params: tuple[tuple[str, str], ...]) -> Scenario:
    scenario = read_scenario(path, dict(params))
    _check_subset(scenario)
    Storyboard(scenario, 0.01)  # the Init runs: entities placed, references known
    return scenario


def scenario_path(name: str | os.PathLike[str]) -> Path:
    """A file's path, or a shipped ALKS template named ``alks:4.3.2`` (UN R157 § 4.3.2)."""
    text = os.fspath(name)
    if text.startswith("alks:"):
        number = text[5:].strip().replace(".", "_")
        found = sorted(ALKS.glob(f"alks_scenario_{number}_*_template.xosc")) if number else []
        if len(found) != 1:
            names = sorted(f"alks:{p.name[14:19].replace('_', '.')}"
                           for p in ALKS.glob("*_template.xosc"))  # fmt: skip
            raise ConfigError(
                f"scenario_file {text!r} names no shipped ALKS template; one of {', '.join(names)}"
            )
        return found[0]
    return Path(text).resolve()


def load_scenario(
    path: str | os.PathLike[str], params: Mapping[str, Any] | None = None
) -> Scenario:
    """The file read and checked for this world (cached: a batch reads one file many times)."""
    try:
        return _load(str(scenario_path(path)), _params_key(params))
    except ValueError as exc:
        if isinstance(exc, ConfigError):
            raise
        raise ConfigError(f"{Path(path).name}: {exc}") from None


def _check_subset(scenario: Scenario) -> None:
    """What the 1-D world cannot do with a file that reads well: the ego's own manoeuvres."""
    ego = scenario.ego
    for story in scenario.stories:
        for act in story.acts:
            for g in act.groups:
                for m in g.maneuvers:
                    for ev in m.events:
                        for name, action in ev.actions:
                            if ego not in g.actors:
                                if isinstance(action, ActivateControllerAction):
                                    raise ConfigError(
                                        f"{Path(scenario.path).name}: action {name} activates "
                                        f"the controller of {', '.join(g.actors)}: only the "
                                        f"ego's ({ego}) is supported"
                                    )
                                continue
                            if isinstance(action, (SpeedAction, DistanceAction, LaneChangeAction,
                                                   TeleportAction)):  # fmt: skip
                                raise ConfigError(
                                    f"{Path(scenario.path).name}: action {name} "
                                    f"({type(action).__name__}) moves the ego {ego} in a story: "
                                    "the ego is the controller under test's"
                                )


def _init_speed(scenario: Scenario) -> float:
    sb = Storyboard(scenario, 0.01)
    return sb.states[scenario.ego].v


_FILE = Option("scenario_file", str, None,
               help="an OpenSCENARIO 1.x file (.xosc), or alks:4.3.2 (shipped ALKS)")  # fmt: skip
_PARAM = Option("param", dict, None,
                help="overrides of the file's ParameterDeclarations, NAME = VALUE")  # fmt: skip


class ScenarioWorld(BaseWorld):
    """An OpenSCENARIO file's storyboard on the ego's lane, the ego under the controller."""

    options = (_FILE, _PARAM)

    @classmethod
    def run_defaults(cls, given: Mapping[str, Any]) -> dict[str, Any]:
        """The ego's Init speed as ``v_desired``; ``duration`` long (the stop trigger ends it)."""
        if not given.get("scenario_file"):
            return {}  # refused by resolve_options
        scenario = load_scenario(given["scenario_file"], _param_table(given.get("param")))
        v0 = _init_speed(scenario)
        return {"v_desired": v0 if v0 > 0 else RunConfig.v_desired, "duration": MAX_DURATION}

    @classmethod
    def resolve_options(cls, options: dict[str, Any], run: RunConfig) -> dict[str, Any]:
        """The file read (schema, parameters, subset) and its ``param`` overrides checked."""
        if options.get("scenario_file") is None:
            raise ConfigError("world openscenario needs scenario_file (an OpenSCENARIO .xosc file)")
        path = scenario_path(_FILE.parse(os.fspath(options["scenario_file"])))
        params = _param_table(options.get("param"))
        load_scenario(path, params)
        return {"scenario_file": str(path),
                "param": {k: _text(v) for k, v in params.items()} or None}  # fmt: skip

    @classmethod
    def from_config(cls, cfg: RunConfig, disturbance: Any = None) -> ScenarioWorld:
        """The run's file and parameters (disturbances on the lead are not supported here)."""
        scenario = load_scenario(cfg.world_option("scenario_file"), cfg.world_option("param"))
        return cls(scenario, dt=cfg.dt)

    def __init__(
        self, scenario: Scenario, *, dt: float = 0.01, params: VehicleParams = PAPER_VEHICLE
    ) -> None:
        self.dt = check_positive("dt", dt)
        self.scenario = scenario
        self.params = params
        self.reset()

    def reset(self, *, seed: int | None = None) -> WorldSnapshot:
        """Run the Init: every entity where the file puts it; the seed is unused."""
        self.sb = Storyboard(self.scenario, self.dt)
        self._ended: str | None = None
        self._next: FollowerState | None = None
        self._n_fired = 0
        self._snap = self._measure()
        return self._snap

    def drives_follower(self) -> bool:
        """Whether the world drives the ego now (its controller not yet activated)."""
        return not self.sb.controller_active

    def _lead(self) -> str | None:
        sb, ego = self.sb, self.scenario.ego
        s_ego = sb.states[ego].s
        best, best_s = None, None
        for name, st in sb.states.items():
            if name == ego or st.s <= s_ego or not sb.same_lane(name, ego):
                continue
            if best_s is None or st.s < best_s:
                best, best_s = name, st.s
        return best

    def _overlap(self) -> str | None:
        """An entity in the ego's lane whose box overlaps the ego's along the road, if any."""
        sb, ego = self.sb, self.scenario.ego
        front, rear = sb.front(ego), sb.rear(ego)
        for name in sb.states:
            if name != ego and sb.same_lane(name, ego):
                if sb.rear(name) < front and sb.front(name) > rear:
                    return name
        return None

    def _measure(self) -> WorldSnapshot:
        sb, ego = self.sb, self.scenario.ego
        st = sb.states[ego]
        lead_id = self._lead()
        if lead_id is None:
            lead, D = None, None
        else:
            ls = sb.states[lead_id]
            lead = LeadSnapshot(lead_id, sb.rear(lead_id), ls.v, ls.a)
            D = sb.rear(lead_id) - sb.front(ego)
        return WorldSnapshot(sb.t, sb.front(ego), st.v, st.a, lead, D, self._ended)

    def observe(self) -> WorldSnapshot:
        """The current snapshot; the gap is exact."""
        return self._snap

    def apply(self, follower: FollowerState | None) -> None:
        """The ego's state at the end of the step (ignored while the world drives the ego)."""
        if follower is None and self.sb.controller_active:
            raise ConfigError("the controller is active: the scenario world needs the ego's state")
        self._next = follower

    def step(self) -> list[WorldEvent]:
        """Advance the storyboard by ``dt``; the ego moves to the applied state once active."""
        if self._ended is not None:
            raise WorldError(f"the world has ended ({self._ended}); reset() to run again")
        sb = self.sb
        prev = self._snap
        if sb.controller_active and self._next is not None:
            nxt = self._next
            box = sb.boxes[self.scenario.ego]
            sb.set_ego(nxt.x - box.front, nxt.v, acceleration(nxt.v, nxt.F, self.params))
        sb.step()
        t = sb.t
        # the transitions since the last step (the first step: the Init's, at t = 0 too)
        events = [WorldEvent(at, "storyboard", d) for at, d in sb.fired[self._n_fired :]]
        self._n_fired = len(sb.fired)
        snap = self._measure()
        old = prev.lead.id if prev.lead is not None else None
        new = snap.lead.id if snap.lead is not None else None
        if old != new:
            events.append(WorldEvent(t, "lead_changed", {
                "old_id": old, "new_id": new, "old_gap": prev.D, "new_gap": snap.D}))  # fmt: skip
        hit = self._overlap()
        if snap.D is not None and snap.D <= 0.0:
            self._ended = "collision"
            events.append(WorldEvent(t, "collision", {"collider": "ego", "victim": new,
                                                      "entity": self.scenario.ego}))  # fmt: skip
        elif hit is not None:  # one beside the ego that moved into its lane, or from behind
            self._ended = "collision"
            ahead = sb.states[hit].s > sb.states[self.scenario.ego].s
            collider, victim = ("ego", hit) if ahead else (hit, "ego")
            events.append(WorldEvent(t, "collision", {"collider": collider, "victim": victim,
                                                      "entity": self.scenario.ego}))  # fmt: skip
        elif sb.stopped:
            self._ended = "stop_trigger"
        self._snap = snap._replace(ended=self._ended)
        return events

    def traffic(self) -> TrafficSnapshot:
        """Every entity of the file, the ego included, speeds [m/s]."""
        states = self.sb.states
        return TrafficSnapshot(tuple(states), tuple(s.v for s in states.values()))

    def attachments(self) -> list[Path]:
        """The scenario file, its catalogues and its road."""
        files = [self.scenario.path, *self.scenario.catalogs]
        if self.scenario.road:
            files.append(self.scenario.road)
        return [Path(f) for f in files]

    def metadata(self) -> dict[str, Any]:
        """The file, its resolved parameters and the ego, under ``openscenario``."""
        s = self.scenario
        params = {k: v for k, v in s.parameters.items()}
        return {"openscenario": {"file": s.path, "parameters": params, "ego": s.ego,
                                 "entities": [e.name for e in s.entities],
                                 "lane_width_m": s.lane_width}}  # fmt: skip

    def close(self) -> None:
        """Nothing to release."""

    def __enter__(self) -> ScenarioWorld:
        return self


def _param_table(value: Any) -> dict[str, Any]:
    """``param`` as a table: a mapping, or ``NAME=VALUE`` strings (``--param``)."""
    if value is None:
        return {}
    if isinstance(value, Mapping):
        return {str(k): v for k, v in value.items()}
    if isinstance(value, str):
        value = [value]
    if isinstance(value, (list, tuple)):
        return dict(parse_params([str(v) for v in value]))
    raise ConfigError(f"param must be a table of NAME = VALUE, got param={value!r}")
