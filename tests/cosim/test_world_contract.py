"""The world contract, run on every registered world: one suite, real SUMO and highway-env.

Each world is built the way a run builds it (``from_config`` of a resolved
configuration) and driven by the test, not by a controller: the follower is put
where the loop would put it (speed commanded, position advanced by the trapezoid
of the speed), so what the world reports can be checked against numbers from
outside it: the closed-form lead of the analytic world, SUMO's own positions and
lengths read through libsumo for the worlds that run SUMO.
"""

from __future__ import annotations

import itertools
import json
import math
import re
from pathlib import Path

import pytest

from bas_acc.config import resolve_run_config
from bas_acc.cosim.run import run
from bas_acc.cosim.sumo import SumoWorld
from bas_acc.cosim.world import (
    WORLDS,
    LeadSnapshot,
    World,
    WorldEvent,
    WorldSnapshot,
    world_class,
)
from bas_acc.errors import WorldError
from bas_acc.vehicle import FollowerState, resistance

libsumo = pytest.importorskip("libsumo")  # installed by the test extra; never skipped in CI

#: Each registered world's contract run: a lead ahead at the start, a few seconds long.
#: A world registered without an entry here runs on its own defaults.
RUNS = {
    "analytic": {},  # the paper's state: lead at 10 m/s, 150 m ahead of the follower at 18 m/s
    "sumo": {"scenario": "paper"},
    "highway": {"highway": {"vehicles_count": 10, "lanes_count": 2}, "seed": 4},
    # a file whose ego's controller is active from t = 0 (the ALKS files hand it over at 3 s)
    "openscenario": {"scenario_file": str(Path(__file__).parents[1] / "openscenario" / "data"
                                          / "shapes.xosc")},  # fmt: skip
}
KINDS = {"lead_changed", "collision", "warning", "error", "end", "storyboard"}  # WorldEvent.kind
DT = 0.01


def config(name, **extra):
    return resolve_run_config(world=name, duration=30.0, dt=DT, record=False,
                              **{**RUNS.get(name, {}), **extra})  # fmt: skip


def make(name, **extra):
    return world_class(name).from_config(config(name, **extra))


@pytest.fixture(autouse=True)
def _no_world_left_open():
    yield
    if SumoWorld._open is not None:
        SumoWorld._open.close()


def command(world, snap, v):
    """Apply speed ``v`` for the next step; the follower ends it where the loop's update puts it."""
    x = snap.ego_x + 0.5 * (snap.ego_v + v) * world.dt
    world.apply(FollowerState(x=x, v=v, F=resistance(v)))
    return x


def drive(world, speed, steps):
    """Yield (commanded x, commanded v, snapshot, events) after each of ``steps`` steps."""
    s = world.observe()
    for _ in range(steps):
        if s.ended is not None:
            return
        v = speed(s)
        x = command(world, s, v)
        events = world.step()
        s = world.observe()
        yield x, v, s, events


def assert_plain_types(s):
    assert type(s) is WorldSnapshot
    assert all(type(x) is float for x in (s.t, s.ego_x, s.ego_v, s.ego_a)), s
    assert all(math.isfinite(x) for x in (s.t, s.ego_x, s.ego_v, s.ego_a)), s
    assert s.ended is None or type(s.ended) is str
    if s.lead is None:
        assert s.D is None
    else:
        assert type(s.lead) is LeadSnapshot and type(s.lead.id) is str and s.lead.id
        assert all(type(x) is float for x in (s.lead.x, s.lead.v, s.lead.a, s.D)), s


def assert_events(events, t_now):
    assert type(events) is list
    for e in events:
        assert type(e) is WorldEvent and e.kind in KINDS, e
        assert type(e.t) is float and e.t <= t_now + 1e-9
        assert e.detail is None or type(e.detail) is dict
        json.dumps(e.detail, allow_nan=False)  # the recorder writes it as JSON


# ------------------------------------------------------------------ independent gaps
def _sumo_gap(s):
    """D from SUMO's positions: lead rear bumper − ego front bumper, on ego's lane.

    Also: SUMO's own leader gap leaves out ego's minGap, which the world adds back.
    """
    vh = libsumo.vehicle
    assert vh.getLaneID(s.lead.id) == vh.getLaneID("ego")
    geometric = vh.getLanePosition(s.lead.id) - vh.getLength(s.lead.id) - vh.getLanePosition("ego")
    leader, gap = vh.getLeader("ego", 10_000.0)
    assert leader == s.lead.id
    assert s.D - gap == pytest.approx(vh.getMinGap("ego"), abs=1e-9)
    return geometric


def _analytic_gap(s):
    """The paper's lead holds 10 m/s from 150 m ahead of x = 0: x_lead = 150 + 10·t."""
    return 150.0 + 10.0 * s.t - s.ego_x


INDEPENDENT_GAP = {"analytic": _analytic_gap, "sumo": _sumo_gap, "highway": _sumo_gap}


# ------------------------------------------------------------------ the contract
def test_every_built_in_world_is_registered():
    assert {"analytic", "sumo", "highway"} <= set(WORLDS.names())


@pytest.mark.parametrize("name", WORLDS.names())
def test_reset_and_observe_report_plain_records(name):
    with make(name) as world:
        assert isinstance(world, World)
        assert world.dt == DT
        first = world.reset(seed=0)
        assert_plain_types(first)
        assert first == world.observe()  # observe does not advance
        assert first.ended is None and first.lead is not None and first.D > 0


@pytest.mark.parametrize("name", WORLDS.names())
def test_a_step_is_dt_and_the_follower_ends_it_where_it_was_put(name):
    with make(name) as world:
        s0 = world.reset(seed=0)
        v0 = s0.ego_v

        def speed(s):  # 0.5 s at +2 m/s², then 0.5 s at -3 m/s²
            k = round((s.t - s0.t) / world.dt)
            return max(0.0, v0 + (2.0 * k if k < 50 else 100.0 - 3.0 * (k - 50)) * world.dt)

        prev = s0
        for x, v, s, events in drive(world, speed, 100):
            assert s.t - prev.t == pytest.approx(world.dt, abs=1e-9)
            assert s.ego_v == pytest.approx(v, abs=1e-12)
            assert s.ego_x == pytest.approx(x, abs=1e-6)
            assert_plain_types(s)
            assert_events(events, s.t)
            prev = s
        assert prev.t - s0.t == pytest.approx(100 * world.dt, abs=1e-6)


@pytest.mark.parametrize("name", WORLDS.names())
def test_the_gap_is_lead_rear_bumper_minus_follower_front_bumper(name):
    independent = INDEPENDENT_GAP.get(name)
    with make(name) as world:
        first = world.reset(seed=0)
        checked = 0
        steps = drive(world, lambda s: s.ego_v, 200)  # lazily: libsumo is read after each step
        for _, _, s, _ in itertools.chain([(None, None, first, None)], steps):
            if s.lead is None:
                continue
            assert s.D == pytest.approx(s.lead.x - s.ego_x, abs=1e-9)
            if independent is not None:
                assert s.D == pytest.approx(independent(s), abs=1e-6)
            checked += 1
        assert checked > 100


@pytest.mark.parametrize("name", WORLDS.names())
def test_the_same_seed_gives_the_same_first_snapshots(name):
    def first(world, seed):
        world.reset(seed=seed)
        steps = drive(world, lambda s: s.ego_v + 0.5, 60)
        return [step[2:] for step in steps]

    with make(name, seed=7) as world:
        a = first(world, 3)
        assert first(world, 3) == a  # reset starts afresh
        assert first(world, None) == first(world, 7)  # no seed: the run's
    with make(name, seed=7) as other:
        assert first(other, 3) == a  # another world of the same run


@pytest.mark.parametrize("name", WORLDS.names())
def test_driving_into_the_lead_ends_the_run_with_a_collision(name):
    with make(name) as world:
        world.reset(seed=0)
        steps = list(drive(world, lambda s: (s.lead.v if s.lead else s.ego_v) + 15.0, 3000))
        last = steps[-1][2]
        assert last.ended == "collision", last
        collisions = [e for _, _, _, events in steps for e in events if e.kind == "collision"]
        assert len(collisions) == 1 and "ego" in (
            collisions[0].detail["collider"], collisions[0].detail["victim"])  # fmt: skip
        assert collisions[0].t == last.t
        before = steps[-2][2]
        assert before.D > 0.0 >= last.D  # the bumpers met in that very step
        with pytest.raises(WorldError, match=re.escape("the world has ended (collision)")):
            world.step()


@pytest.mark.parametrize("name", WORLDS.names())
def test_a_run_ends_with_its_reason_and_logs_the_worlds_files(name, tmp_path):
    from bas_acc.log import read_log

    cfg = resolve_run_config(world=name, duration=1.0, dt=DT, **RUNS.get(name, {}))
    outcome = run(cfg, out=tmp_path / "run.mcap")
    assert outcome.result.reason == "duration"
    assert outcome.result.t_end == pytest.approx(1.0, abs=1e-9)
    end = outcome.result.events[-1]
    assert end["kind"] == "end" and end["detail"]["reason"] == "duration"
    log = read_log(outcome.path)
    world = world_class(name).from_config(cfg)
    try:
        world.reset(seed=cfg.seed)
        files = world.attachments()
        extra = world.metadata()
    finally:
        world.close()
    assert all(p.is_file() for p in files)
    assert sorted(log.attachments) == sorted(p.name for p in files)
    for key, value in extra.items():  # the world's own metadata, beside the configuration
        assert log.run_config[key] == json.loads(json.dumps(value))


@pytest.mark.parametrize("name", WORLDS.names())
def test_close_twice_is_safe_and_with_closes(name):
    world = make(name)
    world.reset(seed=0)
    world.close()
    world.close()
    for _ in range(2):  # a closed world released its simulator: another starts
        with make(name) as again:
            assert again.reset(seed=0).lead is not None
    again.close()


@pytest.mark.parametrize("name", WORLDS.names())
def test_the_world_class_states_what_it_takes(name):
    cls = world_class(name)
    assert isinstance(cls.simulator_models, frozenset)
    assert type(cls.scripted_lead) is bool
    names = [o.name for o in cls.options]
    assert len(names) == len(set(names))
    cfg = config(name)
    # the logged configuration holds this world's options and nothing of another world's
    assert set(cfg.world_options) <= set(names)
    assert {k: cfg.to_dict()[k] for k in cfg.world_options} == {
        k: list(v) if isinstance(v, tuple) else v for k, v in cfg.world_options.items()
    }
