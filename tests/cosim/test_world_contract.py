"""The world contract, run on every registered world: one suite, real SUMO and highway-env.

What a world must do that any world can be checked for is
:func:`bas_acc.testing.check_world`, the checker plugin authors run: every world here
passes it. What stays here needs to know the world: numbers from outside it, a
collision, a whole run and its log.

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
import re
from pathlib import Path

import pytest

from bas_acc.config import resolve_run_config
from bas_acc.cosim.run import run
from bas_acc.cosim.sumo import SumoWorld
from bas_acc.cosim.world import (
    WORLDS,
    world_class,
)
from bas_acc.errors import WorldError
from bas_acc.testing import check_world
from bas_acc.vehicle import FollowerState, resistance

libsumo = pytest.importorskip("libsumo")  # installed by the test extra; never skipped in CI

#: Each registered world's contract run: a lead ahead at the start, a few seconds long.
#: A world registered without an entry here runs on its own defaults.
RUNS = {
    "analytic": {},  # the paper's state: lead at 10 m/s, 150 m ahead of the follower at 18 m/s
    "sumo": {"scenario": "paper"},
    "highway": {"highway": {"vehicles_count": 10, "lanes_count": 2}, "seed": 4},
    # a file whose ego's controller is active from t = 0 (the ALKS files hand it over at 3 s)
    "openscenario": {
        "scenario_file": str(Path(__file__).parents[1] / "openscenario" / "data" / "shapes.xosc")
    },  # fmt: skip
}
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
@pytest.mark.filterwarnings("error")  # a built-in world reports plain floats, a lead at the start
def test_every_world_passes_the_checker_plugin_authors_run(name):
    check_world(world_class(name), **RUNS.get(name, {}))
    with make(name) as world:  # these worlds all start with the lead ahead, at the run's dt
        assert world.dt == DT
        first = world.reset(seed=0)
        assert first.ended is None and first.lead is not None and first.D > 0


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
def test_the_logged_configuration_holds_the_worlds_own_options(name):
    names = [o.name for o in world_class(name).options]
    cfg = config(name)
    # the logged configuration holds this world's options and nothing of another world's
    assert set(cfg.world_options) <= set(names)
    assert {k: cfg.to_dict()[k] for k in cfg.world_options} == {
        k: list(v) if isinstance(v, tuple) else v for k, v in cfg.world_options.items()
    }
