"""Worlds are plugins: the registry is the entry-point group, and a plugin world is one class.

A world of the test's own (``Track``: a lead at constant speed) is loaded as
``package.module:Class`` and, through an entry point of a distribution put on
``sys.path``, as a registered name; it gets the built-ins' treatment: its
options are flat run keys, checked, refused for other worlds, logged, taken by
run TOMLs and batch specs.
"""

from __future__ import annotations

import importlib
import os
import re
import subprocess
import sys
import textwrap
import tomllib
from pathlib import Path

import pytest

from bas_acc import config as config_module
from bas_acc.config import resolve_run_config
from bas_acc.cosim import world as world_module
from bas_acc.cosim.analytic import AnalyticWorld
from bas_acc.cosim.highway import HighwayWorld
from bas_acc.cosim.sumo import SumoWorld
from bas_acc.cosim.world import WORLDS, BaseWorld, declared_world_options, world_class
from bas_acc.errors import ConfigError, UnsafeInitialStateError
from bas_acc.openscenario.world import ScenarioWorld

REPO = Path(__file__).resolve().parents[2]
BUILT_INS = {"analytic": AnalyticWorld, "sumo": SumoWorld, "highway": HighwayWorld,
             "openscenario": ScenarioWorld}  # fmt: skip

TRACK = '''
from bas_acc.cosim.world import BaseWorld, LeadSnapshot, WorldSnapshot
from bas_acc.plugins import Option


class Track(BaseWorld):
    """A lead at constant speed on a straight test track."""

    options = (
        Option("lead_speed", float, 10.0, unit="m/s", minimum=0.0),
        Option("track_gap", float, 100.0, unit="m", minimum=0.0, exclusive=True),
    )

    @classmethod
    def from_config(cls, cfg, disturbance=None):
        return cls(cfg.world_options["lead_speed"], cfg.world_options["track_gap"], cfg.dt)

    def __init__(self, v_l, gap, dt):
        self.v_l, self.gap, self.dt = v_l, gap, dt

    def reset(self, *, seed=None):
        self.t, self.x_l, self.follower = 0.0, self.gap, (0.0, 18.0)
        return self.observe()

    def observe(self):
        x, v = self.follower
        D = self.x_l - x
        lead = LeadSnapshot("lead", self.x_l, self.v_l, 0.0)
        return WorldSnapshot(self.t, x, v, 0.0, lead, D, "collision" if D <= 0 else None)

    def apply(self, follower):
        self.next = (follower.x, follower.v)

    def step(self):
        self.t += self.dt
        self.x_l += self.v_l * self.dt
        self.follower = self.next
        return []

    def close(self):
        pass


class Clashing(Track):
    options = (*Track.options, Option("dt", float, 0.1))
'''


@pytest.fixture
def track(tmp_path, monkeypatch):
    """``track_world`` importable, and registered as world ``track`` by an entry point."""
    (tmp_path / "track_world.py").write_text(TRACK)
    dist = tmp_path / "track_world-0.1.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: track-world\nVersion: 0.1\n")
    (dist / "entry_points.txt").write_text("[bas_acc.worlds]\ntrack = track_world:Track\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    # the registry reads its entry points once: read them again with the plugin installed
    monkeypatch.setattr(WORLDS, "_entries", None)
    monkeypatch.setattr(WORLDS, "_loaded", {})
    monkeypatch.setattr(world_module, "_DECLARED", None)
    yield importlib.import_module("track_world")
    sys.modules.pop("track_world", None)


def test_the_registry_is_the_entry_points_of_pyproject():
    # read independently of importlib.metadata: the built-ins take the plugins' road
    project = tomllib.loads((Path(__file__).parents[2] / "pyproject.toml").read_text())
    group = project["project"]["entry-points"]["bas_acc.worlds"]
    assert set(group) == set(BUILT_INS) <= set(WORLDS.names())
    for name, target in group.items():
        module, _, attr = target.partition(":")
        assert world_class(name) is getattr(importlib.import_module(module), attr)
        assert world_class(name) is BUILT_INS[name] and issubclass(BUILT_INS[name], BaseWorld)


def test_the_built_ins_declare_the_options_of_the_run_table():
    owners = {name: owners for name, (_, owners) in declared_world_options().items()}
    assert owners == {"scenario": ("analytic", "sumo"), "initial": ("analytic",),
                      "lead": ("analytic",), "sumo_config": ("sumo",), "ego": ("sumo",),
                      "platoon": ("analytic",), "highway": ("highway",),
                      "penetration": ("sumo",), "penetration_count": ("sumo",),
                      "controller_by_vtype": ("sumo",), "scenario_file": ("openscenario",),
                      "param": ("openscenario",)}  # fmt: skip
    assert {w: sorted(world_class(w).simulator_models) for w in BUILT_INS} == {
        "analytic": [], "sumo": ["ACC", "CACC", "IDM"], "highway": ["ACC", "IDM"],
        "openscenario": []}  # fmt: skip
    assert [w for w in BUILT_INS if world_class(w).scripted_lead] == ["analytic"]
    # FIELDS, what run TOMLs and batch specs take, holds them as flat keys
    assert set(owners) <= set(config_module.FIELDS)


def test_a_world_named_by_module_and_class_runs_with_its_options(track, tmp_path):
    from bas_acc.cosim.run import run
    from bas_acc.log import read_log

    cfg = resolve_run_config(world="track_world:Track", lead_speed=12, duration=2.0)
    assert cfg.world == "track_world:Track"
    assert cfg.world_options == {"lead_speed": 12.0, "track_gap": 100.0}  # the default filled in
    assert cfg.to_dict()["lead_speed"] == 12.0 and cfg.initial is None and cfg.scenario is None
    outcome = run(cfg, out=tmp_path / "track.mcap")
    assert outcome.result.reason == "duration"
    log = read_log(outcome.path)
    assert log.run_config["world"] == "track_world:Track" and log.run_config["lead_speed"] == 12.0
    lead = log.topic("/lead/state")
    assert lead["x"] == pytest.approx(100.0 + 12.0 * lead["t"], abs=1e-9)  # x_l = gap + v_l·t
    assert resolve_run_config(**{k: v for k, v in log.run_config.items() if k != "versions"}) == cfg


@pytest.mark.parametrize(
    ("given", "message"),
    [
        ({"lead_speed": -1}, "lead_speed must be >= 0 [m/s], got lead_speed=-1"),
        ({"track_gap": "far"}, "track_gap must be a number, got track_gap='far'"),
        ({"initial": "10,18,150"},
         "initial applies only to world analytic, got initial='10,18,150' with "
         "world='track_world:Track'; world track_world:Track takes lead_speed, track_gap"),
        ({"controller": "sumo-acc"},
         "controller sumo-acc is SUMO's own model and needs world highway or sumo, got "
         "world='track_world:Track'"),
        ({"disturbances": ["lead:brake(at=1, decel=3, hold=1)"]},
         "lead disturbances need world analytic, got world='track_world:Track'"),
    ],
)  # fmt: skip
def test_a_plugin_worlds_options_are_checked_like_the_built_ins(track, given, message):
    with pytest.raises(ConfigError, match=re.escape(message)):
        resolve_run_config(world="track_world:Track", **given)


def test_a_plugin_worlds_unsafe_initial_state_is_refused_before_the_run(track, tmp_path):
    from bas_acc.cosim.run import run

    cfg = resolve_run_config(world="track_world:Track", track_gap=30.0)  # h = 30 - 1.8·18 < 0
    with pytest.raises(UnsafeInitialStateError, match=re.escape(
        "initial state must be safe (h = D - tau_d*v_f > 0), got h=-2.400 m with D=30 m"
    )):  # fmt: skip
        run(cfg, out=tmp_path / "x.mcap")
    assert not (tmp_path / "x.mcap").exists()


def test_a_registered_plugin_world_is_a_name_and_its_options_run_keys(track, tmp_path):
    assert "track" in WORLDS.names()
    cfg = resolve_run_config(world="track", lead_speed=8.0)
    assert world_class(cfg.world) is track.Track
    with pytest.raises(ConfigError, match=re.escape(
        "lead_speed applies only to world track, got lead_speed=8.0 with world='sumo'; "
        "world sumo takes scenario, sumo_config, ego"
    )):  # fmt: skip
        resolve_run_config(world="sumo", lead_speed=8.0)
    with pytest.raises(ConfigError, match=re.escape(
        "world must be one of analytic, highway, openscenario, sumo, track or package.module:Class"
    )):  # fmt: skip
        resolve_run_config(world="mars")


def test_an_installed_plugin_worlds_options_are_keys_of_run_tomls_and_batch_specs(track, tmp_path):
    # a fresh process, as after `pip install`: the entry point is read at start
    (tmp_path / "run.toml").write_text('world = "track"\nlead-speed = 9.0\ngains = "K1"\n')
    (tmp_path / "spec.toml").write_text(
        '[base]\nworld = "track"\nduration = 1.0\n[axes]\nlead_speed = [5.0, 6.0]\n'
    )
    code = textwrap.dedent("""
        from bas_acc.batch.spec import load_batch_spec
        from bas_acc.config import load_run_toml, resolve_run_config
        cfg = resolve_run_config(**load_run_toml("run.toml"))
        print(cfg.world, cfg.world_option("lead_speed"), cfg.option("gains"))
        runs = load_batch_spec("spec.toml").runs
        print(*sorted(r.config.world_option("lead_speed") for r in runs))
    """)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(tmp_path), str(REPO)])}
    p = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env=env, capture_output=True,
                       text=True, timeout=120)  # fmt: skip
    assert p.returncode == 0, p.stderr
    assert p.stdout.split("\n")[:2] == ["track 9.0 K1", "5.0 6.0"]


def test_a_class_that_is_not_a_world_or_clashes_with_a_run_field_is_refused(track):
    with pytest.raises(ConfigError, match=re.escape(
        "world track_world:Clashing declares option 'dt', a run field's name"
    )):  # fmt: skip
        resolve_run_config(world="track_world:Clashing")
    with pytest.raises(ConfigError, match=re.escape(
        "world 'collections:OrderedDict' (collections:OrderedDict) is not a world: it lacks "
        "options, simulator_models, scripted_lead, run_defaults, resolve_options, from_config"
    )):  # fmt: skip
        resolve_run_config(world="collections:OrderedDict")
