"""The storyboard engine on its own: triggers by headway, TTC, distance; edges and delays."""

from __future__ import annotations

import dataclasses
import math

import pytest

from bas_acc.openscenario.model import (
    Act,
    ActivateControllerAction,
    Box,
    Condition,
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
from bas_acc.openscenario.storyboard import Storyboard, lane_index, shape

DT = 0.01
BOX = Box(length=4.0, center_x=0.0)  # bumpers 2 m either side of the reference point
ALWAYS = Trigger(((Condition("t0", "simulation_time", "greaterOrEqual", 0.0),),))


def scenario(condition, *, lead_v=10.0, ego_v=20.0, gap=100.0, action=None, handover=1e3):
    """Ego at ``ego_v``, lead ``gap`` ahead (bumper to bumper) at ``lead_v``; one event.

    The file drives the ego until its controller is activated at ``handover`` [s] (None:
    no ActivateControllerAction at all).
    """
    action = action or SpeedAction(Dynamics("step", "time", 0.0), 0.0)
    event = Event("E", (("A", action),), Trigger(((condition,),)))
    story = Story("S", (Act("Act", (ManeuverGroup("G", ("Lead",), (Maneuver("M", (event,)),)),),
                            ALWAYS),))  # fmt: skip
    stories = (story,)
    if handover is not None:
        at = Trigger(((Condition("h", "simulation_time", "greaterOrEqual", handover),),))
        activate = Event("H", (("Activate", ActivateControllerAction()),), at)
        stories += (Story("Ego", (Act("EgoAct", (ManeuverGroup("EG", ("Ego",), (
            Maneuver("EM", (activate,)),)),), ALWAYS),)),)  # fmt: skip
    init = (
        ("Ego", TeleportAction(0.0, -1)),
        ("Ego", SpeedAction(Dynamics("step", "time", 0.0), ego_v)),
        ("Lead", TeleportAction(gap + 4.0, 0, relative_to="Ego")),
        ("Lead", SpeedAction(Dynamics("step", "time", 0.0), lead_v)),
    )
    entities = (Entity("Ego", "Vehicle", "car", BOX, controller="c"),
                Entity("Lead", "Vehicle", "car", BOX))  # fmt: skip
    return Scenario("test.xosc", {}, entities, "Ego", init, stories, Trigger())


def start_time(sc, until=30.0):
    sb = Storyboard(sc, DT)
    while sb.t < until:
        sb.step()
        for t, d in sb.fired:
            if d["name"] == "E" and d["transition"] == "start":
                return t
    return None


def first_step_after(t):
    """The first step time at or after ``t`` (the engine evaluates once a step)."""
    return math.ceil(round(t / DT, 9)) * DT


@pytest.mark.parametrize("kind, value, freespace, t_expected", [
    # gap(t) = 100 - 10 t (freespace); TTC = gap / 10 < 4 s from t = 6 s
    ("time_to_collision", 4.0, True, 6.0),
    # headway = gap / v_ego = (100 - 10 t) / 20 < 2 s from t = 6 s
    ("time_headway", 2.0, True, 6.0),
    # reference points 104 m apart at first: 104 - 10 t < 30 m from t = 7.4 s
    ("relative_distance", 30.0, False, 7.4),
])  # fmt: skip
def test_entity_conditions(kind, value, freespace, t_expected):
    c = Condition("c", kind, "lessThan", value, triggering=("Ego",), entity="Lead",
                  freespace=freespace)  # fmt: skip
    t = start_time(scenario(c))
    # strict "lessThan": the step at t_expected itself may or may not count (rounding)
    assert t_expected <= t + 1e-9 <= t_expected + DT + 1e-9


def test_speed_condition_all_and_any():
    c_any = Condition("c", "speed", "greaterThan", 15.0, triggering=("Ego", "Lead"),
                      triggering_rule="any")  # fmt: skip
    c_all = Condition("c", "speed", "greaterThan", 15.0, triggering=("Ego", "Lead"),
                      triggering_rule="all")  # fmt: skip
    assert start_time(scenario(c_any), until=1.0) == 0.0  # the ego is > 15 from the start
    assert start_time(scenario(c_all), until=1.0) is None  # the lead is not


def test_delay_shifts_and_rising_edge_needs_a_previous_evaluation():
    rising = Condition("c", "simulation_time", "greaterOrEqual", 2.0, delay=1.5, edge="rising")
    assert start_time(scenario(rising)) == pytest.approx(3.5, abs=1e-9)
    at_start = Condition("c", "simulation_time", "greaterOrEqual", 0.0, edge="rising")
    assert start_time(scenario(at_start), until=2.0) is None  # true from the first evaluation
    falling = Condition("c", "time_headway", "lessThan", 2.0, triggering=("Ego",),
                        entity="Lead", freespace=True, edge="falling")  # fmt: skip
    assert start_time(scenario(falling, lead_v=30.0, ego_v=20.0, gap=30.0), until=5.0) == (
        pytest.approx(first_step_after(1.0), abs=DT + 1e-9)  # 30 + 10 t >= 40 m from t = 1 s
    )


def test_lane_change_moves_the_lead_out_at_half_the_lane():
    """A linear lane change over 2 s by time: y = -1 + t/2 crosses -0.5 at t0 + 1 s."""
    change = LaneChangeAction(Dynamics("linear", "time", 2.0), 1, relative_to="Ego")
    c = Condition("c", "simulation_time", "greaterOrEqual", 1.0)
    sb = Storyboard(scenario(c, action=change, lead_v=20.0), DT)
    assert sb.same_lane("Ego", "Lead")
    in_lane = []
    while sb.t < 4.0:
        sb.step()
        in_lane.append((sb.t, sb.same_lane("Ego", "Lead")))
    t_out = next(t for t, same in in_lane if not same)
    # in the ego's lane while less than half a lane away: out from half a lane (t = 2 s;
    # rounding may put that one step later)
    assert 2.0 - 1e-9 <= t_out <= 2.0 + DT + 1e-9
    assert sb.states["Lead"].y == lane_index(-1) + 1


@pytest.mark.parametrize("name", ["linear", "cubic", "sinusoidal"])
def test_shapes_start_at_0_end_at_1_and_their_derivative_integrates(name):
    n = 20000
    assert shape(name, 0.0)[0] == 0.0 and shape(name, 1.0) == (1.0, 0.0)
    integral = sum(shape(name, (k + 0.5) / n)[1] for k in range(n)) / n
    assert integral == pytest.approx(1.0, abs=1e-8)


@pytest.mark.parametrize("offset, in_lane", [(1.7, True), (-1.7, True), (1.8, False)])
def test_a_lateral_offset_counts_against_half_the_lane(offset, in_lane):
    """Lanes 3.5 m wide: a vehicle is in the ego's lane while its centre is (|offset| < 1.75)."""
    sc = scenario(Condition("c", "simulation_time", "greaterOrEqual", 99.0))
    init = tuple(
        (who, TeleportAction(a.s, a.lane, offset, a.relative_to))
        if who == "Lead" and isinstance(a, TeleportAction) else (who, a)
        for who, a in sc.init
    )  # fmt: skip
    sb = Storyboard(dataclasses.replace(sc, init=init), DT)
    assert sb.same_lane("Ego", "Lead") is in_lane


def test_without_an_activate_controller_action_the_controller_has_the_ego_from_the_start():
    never = Condition("c", "simulation_time", "greaterOrEqual", 1e3)
    sb = Storyboard(scenario(never, handover=None), DT)
    assert sb.controller_active
    assert sb.fired[0] == (0.0, {"element": "controller", "name": "ObjectController",
                                 "entity": "Ego", "transition": "activate"})  # fmt: skip
    sb = Storyboard(scenario(never, handover=1.0), DT)
    assert not sb.controller_active
    while sb.t < 1.0 - 1e-9:
        sb.step()
    assert sb.controller_active and sb.t == pytest.approx(1.0)


def test_a_cut_in_beside_the_ego_is_a_collision_at_half_the_lane():
    """A car 1 m ahead in the next lane moves in over 1 s (linear): it hits at t = 1.5 s."""
    from bas_acc.openscenario.world import ScenarioWorld

    change = LaneChangeAction(Dynamics("linear", "time", 1.0), 0, relative_to="Ego")
    sc = scenario(Condition("c", "simulation_time", "greaterOrEqual", 1.0), action=change,
                  lead_v=20.0, ego_v=20.0)  # fmt: skip
    init = tuple((who, TeleportAction(1.0, -1, 0.0, "Ego")) if who == "Lead"
                 and isinstance(a, TeleportAction) else (who, a) for who, a in sc.init)  # fmt: skip
    world = ScenarioWorld(dataclasses.replace(sc, init=init), dt=DT)
    snap = world.reset()
    assert snap.lead is None  # beside the ego, not ahead in its lane
    events = []
    while snap.ended is None and snap.t < 3.0:
        world.apply(None)
        events += world.step()
        snap = world.observe()
    (hit,) = [e for e in events if e.kind == "collision"]
    assert snap.ended == "collision"
    assert 1.5 - 1e-9 <= hit.t <= 1.5 + DT + 1e-9
    assert (hit.detail["collider"], hit.detail["victim"]) == ("ego", "Lead")


@pytest.mark.parametrize("priority, second_starts_at", [
    ("overwrite", 1.0),  # stops the first (still running)
    ("parallel", 1.0),
    ("skip", 3.0),  # waits until the first, 3 s long from t = 0, has ended
])  # fmt: skip
def test_event_priorities(priority, second_starts_at):
    slow = SpeedAction(Dynamics("linear", "time", 3.0), 5.0)
    first = Event("First", (("Slow", slow),), ALWAYS)
    at1 = Trigger(((Condition("t1", "simulation_time", "greaterOrEqual", 1.0),),))
    second = Event("Second", (("Hold", SpeedAction(Dynamics("step", "time", 0.0), 8.0)),), at1,
                   priority)  # fmt: skip
    sc = scenario(Condition("never", "simulation_time", "greaterOrEqual", 1e3))
    story = Story("P", (Act("PA", (ManeuverGroup("PG", ("Lead",), (
        Maneuver("PM", (first, second)),)),), ALWAYS),))  # fmt: skip
    sb = Storyboard(dataclasses.replace(sc, stories=(*sc.stories, story)), DT)
    while sb.t < 5.0:
        sb.step()
    fired = {(d["name"], d["transition"]): t for t, d in sb.fired}
    assert fired[("Second", "start")] == pytest.approx(second_starts_at, abs=DT + 1e-9)
    if priority == "overwrite":
        assert fired[("First", "stop")] == pytest.approx(1.0, abs=1e-9)
    else:
        assert ("First", "stop") not in fired
