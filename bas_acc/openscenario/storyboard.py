"""The storyboard engine on 1-D lane coordinates: transitions, conditions, element states.

Entities move along the road (``s`` of their reference point [m], speed ``v``) and
across lanes (``y``, a lateral position in lanes: the lane index of :func:`lane_index`
plus a position's lateral ``offset`` over the lane width, fractional during a lane
change). The engine holds the storyboard's element states
(standby, running, complete), evaluates the triggers once a step, starts the actions
and advances their transitions. A world asks it where the entities are
(:meth:`Storyboard.step`); the ego, once its controller is active, is moved by the
world and only told to the engine (:meth:`Storyboard.set_ego`).

Rules (OpenSCENARIO 1.1 where it is precise, stated here where it is not):

- A speed transition ``rate`` is the peak |acceleration| [m/s²] (linear: the constant
  one; cubic ``Δv·(3τ²−2τ³)``: duration 1.5·|Δv|/rate; sinusoidal ``Δv·(1−cos πτ)/2``:
  π·|Δv|/(2·rate)); ``distance`` is the distance driven during it (every shape is
  symmetric, so its duration is 2·d/(v0+v1)). A lane change's ``rate`` is the peak
  lateral speed [m/s] over the lane width.
- A new longitudinal (lateral) action on an entity stops its running one.
- Conditions are evaluated every step from t = 0; an edge needs a previous
  evaluation (none at the first); ``delay`` shifts a condition's result by that time.
  A transition state (``endTransition`` …) is true on the step it happened (an action
  ending at ``t`` triggers at ``t``) and the one after (one started by a trigger).
- ``overwrite`` stops the other running events of the maneuver, ``skip`` does not start
  while another runs, ``parallel`` starts anyway.
- The ego's controller takes over at the ``ActivateControllerAction`` (longitudinal) on
  the ego; a file with none in its stories gives the ego to it from t = 0, after the Init.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field
from typing import Any

from bas_acc.openscenario.model import (
    Act,
    ActivateControllerAction,
    Condition,
    DistanceAction,
    Dynamics,
    LaneChangeAction,
    Scenario,
    SpeedAction,
    TeleportAction,
    Trigger,
)

__all__ = ["Storyboard", "EntityState", "lane_index", "shape", "speed_duration"]

_INF = math.inf
_RULES = {
    "greaterThan": lambda a, b: a > b, "lessThan": lambda a, b: a < b,
    "equalTo": lambda a, b: abs(a - b) < 1e-9, "greaterOrEqual": lambda a, b: a >= b,
    "lessOrEqual": lambda a, b: a <= b, "notEqualTo": lambda a, b: abs(a - b) >= 1e-9,
}  # fmt: skip
_STATES = {"standbyState": "standby", "runningState": "running", "completeState": "complete"}
_TRANSITIONS = {"startTransition": "start", "endTransition": "end", "stopTransition": "stop",
                "skipTransition": "skip"}  # fmt: skip


def lane_index(lane_id: int) -> int:
    """OpenDRIVE lane id as a continuous lateral index (…, −2, −1 right of centre, 0, 1 left)."""
    return lane_id if lane_id < 0 else lane_id - 1


def shape(name: str, tau: float) -> tuple[float, float]:
    """The transition shape at ``tau`` in [0, 1]: its value and its derivative."""
    if tau >= 1.0 or name == "step":
        return 1.0, 0.0
    if name == "linear":
        return tau, 1.0
    if name == "cubic":
        return tau * tau * (3.0 - 2.0 * tau), 6.0 * tau * (1.0 - tau)
    return 0.5 * (1.0 - math.cos(math.pi * tau)), 0.5 * math.pi * math.sin(math.pi * tau)


_PEAK = {"linear": 1.0, "cubic": 1.5, "sinusoidal": 0.5 * math.pi, "step": 0.0}


def speed_duration(dyn: Dynamics, v0: float, v1: float) -> float:
    """How long [s] a speed (or, with lateral widths, lane) transition takes."""
    dv = abs(v1 - v0)
    if dyn.shape == "step" or dv == 0.0:
        return 0.0
    if dyn.dimension == "time":
        return dyn.value
    if dyn.dimension == "rate":
        rate = abs(dyn.value)
        return _INF if rate == 0.0 else _PEAK[dyn.shape] * dv / rate
    mean = 0.5 * (v0 + v1)  # distance: the distance driven at the mean speed
    return _INF if mean <= 0.0 else dyn.value / mean


@dataclass
class EntityState:
    """Where an entity is: ``s`` [m] of its reference point, ``v`` [m/s], ``a``, lanes ``y``."""

    s: float = 0.0
    v: float = 0.0
    a: float = 0.0
    y: float = 0.0
    placed: bool = False
    speed: Any = None  # the running speed transition (_Transition) or distance keeping
    lateral: Any = None  # the running lane change


@dataclass
class _Transition:
    """A value going from ``x0`` to ``x1`` over ``duration`` along ``shape`` from ``t0``."""

    action: str
    shape: str
    t0: float
    x0: float
    x1: float
    duration: float  # [s] (time) or [m] (distance driven) when ``by_distance``
    by_distance: bool = False
    s0: float = 0.0

    def at(self, t: float, s: float) -> tuple[float, float, bool]:
        """Value, rate of change [1/s] and done at time ``t`` (``s``: the entity's position)."""
        if self.duration <= 0.0:
            return self.x1, 0.0, True
        elapsed = (s - self.s0) if self.by_distance else (t - self.t0)
        tau = elapsed / self.duration
        f, df = shape(self.shape, min(max(tau, 0.0), 1.0))
        rate = (self.x1 - self.x0) * df / self.duration
        return self.x0 + (self.x1 - self.x0) * f, rate, tau >= 1.0 - 1e-12


@dataclass
class _Element:
    kind: str
    name: str
    state: str = "standby"
    transition: tuple[str, int] | None = None  # (start/end/stop/skip, update index)
    children: list[_Element] = field(default_factory=list)
    parent: _Element | None = None
    data: Any = None  # the model object
    actors: tuple[str, ...] = ()


class _Cond:
    """A condition's edge and delay memory."""

    def __init__(self, c: Condition) -> None:
        self.c = c
        self.prev: bool | None = None
        self.queue: deque[tuple[float, bool]] = deque()
        self.out = False

    def update(self, t: float, raw: bool) -> bool:
        edge = self.c.edge
        prev, self.prev = self.prev, raw
        if edge == "none":
            fired = raw
        elif prev is None:
            fired = False
        elif edge == "rising":
            fired = raw and not prev
        elif edge == "falling":
            fired = prev and not raw
        else:
            fired = raw != prev
        if self.c.delay <= 0.0:
            self.out = fired
            return fired
        self.queue.append((t + self.c.delay, fired))
        while self.queue and self.queue[0][0] <= t + 1e-9:
            self.out = self.queue.popleft()[1]
        return self.out


def _hands_over(scenario: Scenario) -> bool:
    """Whether a story activates the ego's longitudinal controller (else it has it from t = 0)."""
    for story in scenario.stories:
        for act in story.acts:
            for g in act.groups:
                if scenario.ego not in g.actors:
                    continue
                for m in g.maneuvers:
                    for ev in m.events:
                        if any(isinstance(a, ActivateControllerAction) and a.longitudinal
                               for _, a in ev.actions):  # fmt: skip
                            return True
    return False


class Storyboard:
    """One scenario's storyboard, run on the entity states it keeps (``states``)."""

    def __init__(self, scenario: Scenario, dt: float) -> None:
        self.scenario = scenario
        self.dt = dt
        self.boxes = {e.name: e.box for e in scenario.entities}
        self.ego = scenario.ego
        self.states = {e.name: EntityState() for e in scenario.entities}
        self.t = 0.0
        self.steps = 0
        self.update_index = 0
        self.controller_active = False
        self.stopped = False
        self.fired: list[tuple[float, dict[str, Any]]] = []  # storyboard events, for the log
        self._conds: dict[int, _Cond] = {}
        self.elements: dict[tuple[str, str], _Element] = {}
        self.stories: list[_Element] = []
        for story in scenario.stories:
            st = self._element("story", story.name, story)
            st.state = "running"
            for act in story.acts:
                a = self._element("act", act.name, act, st)
                for g in act.groups:
                    ge = self._element("maneuverGroup", g.name, g, a)
                    for m in g.maneuvers:
                        me = self._element("maneuver", m.name, m, ge)
                        for ev in m.events:
                            ee = self._element("event", ev.name, ev, me)
                            ee.actors = g.actors
                            for name, action in ev.actions:
                                self._element("action", name, action, ee).actors = g.actors
            self.stories.append(st)
        for who, action in scenario.init:
            self._start_action(who, action, None)
        for name, st in self.states.items():
            if not st.placed:
                raise ValueError(f"entity {name} has no position in the Init")
        if not self.controller_active and not _hands_over(scenario):
            self.controller_active = True  # no ActivateControllerAction: it drives from t = 0
            self.fired.append((0.0, {"element": "controller", "name": "ObjectController",
                                     "entity": self.ego, "transition": "activate"}))  # fmt: skip
        self._advance(0.0)  # a step transition of the Init takes effect at once

    def _element(self, kind: str, name: str, data: Any, parent: _Element | None = None) -> _Element:
        el = _Element(kind, name, data=data, parent=parent)
        if parent is not None:
            parent.children.append(el)
        self.elements.setdefault((kind, name), el)
        return el

    # --- geometry ---------------------------------------------------------------------

    def front(self, name: str) -> float:
        """Front bumper position [m] of ``name``."""
        return self.states[name].s + self.boxes[name].front

    def rear(self, name: str) -> float:
        """Rear bumper position [m] of ``name``."""
        return self.states[name].s - self.boxes[name].rear

    def gap(self, follower: str, leader: str, freespace: bool) -> float:
        """Distance from ``follower`` to ``leader`` ahead (negative: behind it) [m]."""
        if freespace:
            return self.rear(leader) - self.front(follower)
        return self.states[leader].s - self.states[follower].s

    def distance(self, a: str, b: str, freespace: bool) -> float:
        """Longitudinal distance between ``a`` and ``b`` [m], freespace: between boxes (≥ 0)."""
        sa, sb = self.states[a].s, self.states[b].s
        if not freespace:
            return abs(sb - sa)
        back, ahead = (a, b) if sa <= sb else (b, a)
        return max(0.0, self.rear(ahead) - self.front(back))

    def same_lane(self, a: str, b: str) -> bool:
        """Whether ``a`` and ``b`` are in one lane: their lateral positions < half a lane apart."""
        return abs(self.states[a].y - self.states[b].y) < 0.5

    # --- actions ----------------------------------------------------------------------

    def _start_action(self, who: str, action: Any, el: _Element | None) -> None:
        st = self.states[who]
        name = el.name if el is not None else "Init"
        t = self.t
        if isinstance(action, TeleportAction):
            if action.relative_to is not None:
                ref = self.states[action.relative_to]
                if not ref.placed:
                    raise ValueError(f"{who} is placed relative to {action.relative_to}, "
                                     "which has no position yet")  # fmt: skip
                st.s = ref.s + action.s
                st.y = round(ref.y) + action.lane
            else:
                st.s, st.y = action.s, float(lane_index(action.lane))
            st.y += action.offset / self.scenario.lane_width  # offset [m] to the left
            st.placed = True
            self._done(el)
        elif isinstance(action, SpeedAction):
            self._stop(st.speed)
            v1 = action.value
            if action.relative_to is not None:
                ref_v = self.states[action.relative_to].v
                v1 = ref_v + v1 if action.relative_kind == "delta" else ref_v * v1
            v1 = max(0.0, v1)
            d = action.dynamics
            dur = speed_duration(d, st.v, v1)
            if dur <= 0.0:  # a step: at once (the Init's speeds hold for its later actions)
                st.v, st.a, st.speed = v1, 0.0, None
                self._done(el)
            else:
                st.speed = (_Transition(name, d.shape, t, st.v, v1, dur), el)
        elif isinstance(action, DistanceAction):
            self._stop(st.speed)
            self._keep_distance(who, action)
            if action.continuous:
                st.speed = (action, el)
            else:
                self._done(el)
        elif isinstance(action, LaneChangeAction):
            self._stop(st.lateral)
            if action.relative_to is not None:
                y1 = round(self.states[action.relative_to].y) + action.lane
            else:
                y1 = lane_index(action.lane)
            d = action.dynamics
            width = abs(y1 - st.y) * self.scenario.lane_width
            if d.shape == "step" or width == 0.0:
                dur, by_distance = 0.0, False
            elif d.dimension == "time":
                dur, by_distance = d.value, False
            elif d.dimension == "distance":
                dur, by_distance = d.value, True
            else:
                rate = abs(d.value)
                dur, by_distance = (_INF if rate == 0 else _PEAK[d.shape] * width / rate), False
            if dur <= 0.0:
                st.y, st.lateral = float(y1), None
                self._done(el)
            else:
                st.lateral = (_Transition(name, d.shape, t, st.y, float(y1), dur, by_distance,
                                          st.s), el)  # fmt: skip
        elif isinstance(action, ActivateControllerAction):
            if action.longitudinal and who == self.ego and not self.controller_active:
                self.controller_active = True
                self._stop(st.speed)
                st.speed = None
                self.fired.append((t, {"element": "controller", "name": name, "entity": who,
                                       "transition": "activate"}))  # fmt: skip
            self._done(el)

    def _keep_distance(self, who: str, action: DistanceAction) -> None:
        st, ref = self.states[who], self.states[action.entity]
        follower_v = ref.v if action.leading else st.v
        d = action.distance if action.distance is not None else action.time_gap * follower_v
        if action.leading:
            lead_rear = self.front(action.entity) + d if action.freespace else ref.s + d
            st.s = lead_rear + (self.boxes[who].rear if action.freespace else 0.0)
        else:
            back_front = self.rear(action.entity) - d if action.freespace else ref.s - d
            st.s = back_front - (self.boxes[who].front if action.freespace else 0.0)
        if action.continuous:
            st.v, st.a = ref.v, ref.a

    def _stop(self, running: Any) -> None:
        if running is not None and running[1] is not None:
            self._transition(running[1], "stop")

    def _done(self, el: _Element | None) -> None:
        if el is not None and el.state == "running":
            self._transition(el, "end")

    def _transition(self, el: _Element, name: str) -> None:
        el.state = "running" if name == "start" else ("standby" if name == "skip" else "complete")
        el.transition = (name, self.update_index)
        if el.kind in ("event", "action") or name != "start":
            self.fired.append((self.t, {"element": el.kind, "name": el.name, "transition": name}))
        if name in ("end", "stop"):
            for c in el.children:
                if c.state != "complete":
                    self._transition(c, "stop")
            p = el.parent
            if (
                p is not None
                and p.state == "running"
                and all(c.state == "complete" for c in p.children)
            ):
                self._transition(p, "end")

    # --- conditions -------------------------------------------------------------------

    def _value(self, c: Condition, e: str | None) -> bool:
        rule = _RULES[c.rule]
        k = c.kind
        if k == "simulation_time":
            return rule(self.t, c.value)
        if k == "element_state":
            el = self.elements.get((c.element_type, c.element_ref))
            if el is None:
                return False
            if c.state in _STATES:
                return el.state == _STATES[c.state]
            tr = el.transition
            return (
                tr is not None
                and tr[0] == _TRANSITIONS.get(c.state)
                and (tr[1] >= self.update_index - 1)
            )
        st = self.states[e]  # type: ignore[index]
        if k == "speed":
            return rule(st.v, c.value)
        ref = c.entity
        if k == "relative_distance":
            return rule(self.distance(e, ref, c.freespace), c.value)  # type: ignore[arg-type]
        gap = self.gap(e, ref, c.freespace)  # type: ignore[arg-type]
        if k == "time_headway":
            th = gap / st.v if gap >= 0 and st.v > 0 else _INF
            return rule(th, c.value)
        # time to collision: closing along the road, with ref ahead or behind
        other = self.states[ref]  # type: ignore[index]
        if gap >= 0:
            closing = st.v - other.v
        else:
            gap = self.gap(ref, e, c.freespace)  # type: ignore[arg-type]
            closing = other.v - st.v
        ttc = max(gap, 0.0) / closing if closing > 0 else _INF
        return rule(ttc, c.value)

    def _condition(self, c: Condition) -> bool:
        mem = self._conds.get(id(c))
        if mem is None:
            mem = self._conds[id(c)] = _Cond(c)
        if c.triggering:
            vals = [self._value(c, e) for e in c.triggering]
            raw = all(vals) if c.triggering_rule == "all" else any(vals)
        else:
            raw = self._value(c, None)
        return mem.update(self.t, raw)

    def _trigger(self, trig: Trigger | None) -> bool:
        if trig is None:
            return False
        results = [all([self._condition(c) for c in g]) for g in trig.groups]
        return any(results)

    # --- stepping ---------------------------------------------------------------------

    def set_ego(self, s: float, v: float, a: float) -> None:
        """The ego's reference point, speed and acceleration, as the world moved it."""
        st = self.states[self.ego]
        st.s, st.v, st.a = s, v, a

    def step(self) -> None:
        """Advance every storyboard-driven entity by ``dt``, then run the storyboard."""
        t0, dt = self.t, self.dt
        for name, st in self.states.items():
            if name == self.ego and self.controller_active:
                continue
            running = st.speed
            if running is not None and isinstance(running[0], _Transition):
                tr = running[0]
                v_mid = tr.at(t0 + 0.5 * dt, st.s)[0]
                v1, a1, _ = tr.at(t0 + dt, st.s)
                st.s += dt / 6.0 * (st.v + 4.0 * v_mid + v1)
                st.v, st.a = v1, a1
            else:
                st.s += st.v * dt
        self.steps += 1
        self.t = self.steps * dt  # counted, not summed: SimulationTime 3.0 is step 300
        self._advance(self.t)

    def _advance(self, t: float) -> None:
        """Finish transitions due at ``t``, keep distances, run triggers and start actions."""
        self.update_index += 1
        for name, st in self.states.items():
            if st.speed is not None:
                what, el = st.speed
                if isinstance(what, _Transition):
                    v, a, done = what.at(t, st.s)
                    st.v, st.a = v, a
                    if done:
                        st.a = 0.0
                        st.speed = None
                        self._done(el)
                elif isinstance(what, DistanceAction):
                    self._keep_distance(name, what)
            if st.lateral is not None:
                tr, el = st.lateral
                st.y, _, done = tr.at(t, st.s)
                if done:
                    st.lateral = None
                    self._done(el)
        if self.stopped:
            return
        if self._trigger(self.scenario.stop) and self.scenario.stop.groups:
            self.stopped = True
            self.fired.append((t, {"element": "storyboard", "name": "StopTrigger",
                                   "transition": "stop"}))  # fmt: skip
            return
        for story in self.stories:
            if story.state != "running":
                continue
            for act_el in story.children:
                act: Act = act_el.data
                if act_el.state == "standby":
                    if not act.start.groups or self._trigger(act.start):
                        self._transition(act_el, "start")
                        for g in act_el.children:
                            self._transition(g, "start")
                            for m in g.children:
                                self._transition(m, "start")
                        if not act_el.children:
                            self._transition(act_el, "end")
                elif act_el.state == "running" and self._trigger(act.stop):
                    self._transition(act_el, "stop")
                if act_el.state != "running":
                    continue
                for g in act_el.children:
                    for m in g.children:
                        if m.state != "running":
                            continue
                        for ev in m.children:
                            self._event(ev, m)

    def _event(self, ev: _Element, maneuver: _Element) -> None:
        if ev.state != "standby":
            return
        trig = ev.data.start
        if trig.groups and not self._trigger(trig):
            return
        others = [o for o in maneuver.children if o is not ev and o.state == "running"]
        if others and ev.data.priority == "skip":
            return
        if ev.data.priority == "overwrite":
            for o in others:
                self._transition(o, "stop")
        self._transition(ev, "start")
        for a in list(ev.children):
            self._transition(a, "start")
            for who in a.actors:
                self._start_action(who, a.data, a)
        if not ev.children:
            self._transition(ev, "end")
