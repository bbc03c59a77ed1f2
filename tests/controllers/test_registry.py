"""make_controller and the Controller protocol."""

from __future__ import annotations

import importlib
import math
import re
import tomllib
from pathlib import Path

import pytest

from bas_acc.controllers import (
    CBFQP,
    CONTROLLERS,
    IDM,
    PID,
    PIDB,
    PIDBISO,
    Controller,
    Observation,
    SumoACC,
    SumoCACC,
    SumoIDM,
    declared_options,
    make_controller,
)
from bas_acc.errors import ConfigError
from bas_acc.testing import check_controller
from bas_acc.vehicle import resistance

BUILT_INS = {"pidb": PIDB, "pidb-iso": PIDBISO, "pid": PID, "cbf-qp": CBFQP, "idm": IDM,
             "sumo-acc": SumoACC, "sumo-cacc": SumoCACC, "sumo-idm": SumoIDM}  # fmt: skip


@pytest.mark.parametrize(("name", "cls"), list(BUILT_INS.items()))
def test_make_controller_builds_each(name, cls):
    c = make_controller(name, v_d=20.0, tau_d=2.0)  # every controller takes the run's v_d, tau_d
    assert isinstance(c, cls)
    assert isinstance(c, Controller)
    assert c.name == name


@pytest.mark.parametrize("name", CONTROLLERS.names())
@pytest.mark.filterwarnings("error")  # a built-in has a name, and z and beta in its state
def test_every_controller_passes_the_checker_plugin_authors_run(name):
    check_controller(CONTROLLERS.load(name))


def test_the_registry_is_the_entry_points_of_pyproject():
    # read independently of importlib.metadata: the built-ins take the plugins' road
    project = tomllib.loads((Path(__file__).parents[2] / "pyproject.toml").read_text())
    group = project["project"]["entry-points"]["bas_acc.controllers"]
    assert set(CONTROLLERS.names()) >= set(group) == set(BUILT_INS)
    for name, target in group.items():
        module, _, attr = target.partition(":")
        assert CONTROLLERS.load(name) is getattr(importlib.import_module(module), attr)


def test_make_controller_passes_options():
    c = make_controller("pidb", gains="K1", tau_d=2.0, barrier_mode="computed")
    assert c.gains == (50000.0, 5.0, 50000.0, 50000.0)
    assert c.tau_d == 2.0


def test_options_are_declared_once_and_shared_by_name():
    owners = declared_options()
    assert owners["gains"][1] == ("pid", "pidb", "pidb-iso")
    assert owners["gamma"][1] == ("pidb", "pidb-iso") and owners["gamma"][0].default == 1.0
    assert owners["safety_first"][1] == ("pidb-iso",) and owners["safety_first"][0].kind is bool
    assert owners["barrier_mode"][0].choices == ("integrated", "computed")


def test_unknown_controller_is_a_clear_error():
    with pytest.raises(ConfigError, match=re.escape(
        "controller must be one of cbf-qp, idm, pid, pidb, pidb-iso, sumo-acc, sumo-cacc, "
        "sumo-idm or "
        "package.module:Class, got controller='x'"
    )):  # fmt: skip
        make_controller("x")


def test_a_reference_that_does_not_load_is_a_clear_error():
    with pytest.raises(ConfigError, match=re.escape("controller 'nowhere.mod:X' cannot be loaded")):
        make_controller("nowhere.mod:X")
    with pytest.raises(ConfigError, match=re.escape("must name a class")):
        make_controller("math:pi")


def test_unknown_option_is_a_clear_error():
    with pytest.raises(ConfigError, match=re.escape("bad option for controller='pid'")):
        make_controller("pid", gamma=1.0)


def test_simulator_models_command_nothing():
    for cls in (SumoACC, SumoIDM):
        c = cls()
        obs = Observation(t=0.0, v_f=18.0, a_f=0.3, F=900.0)
        c.reset(obs)
        cmd = c.step(obs, 0.01)
        assert (cmd.u, cmd.F, cmd.a_cmd) == (0.0, 900.0, 0.3)
        assert c.internal_state() == {"z": None, "beta": None}
    assert (SumoACC.simulator_model, SumoIDM.simulator_model) == ("ACC", "IDM")


_QUICK = """
from bas_acc.controllers import command_from_acceleration
from bas_acc.plugins import Option


class Proportional:
    name = "proportional"
    options = (Option("k", float, 0.5, unit="1/s", minimum=0.0, exclusive=True),)

    def __init__(self, *, v_d, tau_d, k):
        self.v_d, self.k = v_d, k

    def reset(self, obs):
        pass

    def step(self, obs, dt):
        return command_from_acceleration(obs, self.k * (self.v_d - obs.v_f), dt)

    def internal_state(self):
        return {"z": None, "beta": None}
"""


def test_a_controller_named_by_module_and_class_runs_with_its_options(tmp_path, monkeypatch):
    from bas_acc.config import resolve_run_config
    from bas_acc.cosim.run import run
    from bas_acc.log import read_log

    (tmp_path / "quick_acc.py").write_text(_QUICK)
    monkeypatch.syspath_prepend(str(tmp_path))
    cfg = resolve_run_config(world="analytic", controller="quick_acc:Proportional", k=2.0,
                             duration=2.0)  # fmt: skip
    assert cfg.controller_options == {"k": 2.0}
    run(cfg, out=tmp_path / "p.mcap")
    log = read_log(tmp_path / "p.mcap")
    assert log.run_config["controller"] == "quick_acc:Proportional" and log.run_config["k"] == 2.0
    v = log.topic("/ego/state")["v"]
    assert v[-1] > v[0]  # 18 m/s, v_d = 22 m/s: it accelerates
    with pytest.raises(ConfigError, match=re.escape("k must be > 0 [1/s], got k=-1")):
        resolve_run_config(world="analytic", controller="quick_acc:Proportional", k=-1)


@pytest.mark.parametrize("name", ["pidb", "pid", "cbf-qp", "idm"])
def test_barrier_state_is_internal_states_z_and_beta(name):
    # the loop logs barrier_state() every step; it must say what internal_state() says,
    # through approach, a lead change, a free road and a cut-in inside the unsafe set
    c = make_controller(name)
    observations = [
        Observation(t=0.0, v_f=18.0, a_f=0.0, F=resistance(18.0), D=150.0, v_l=10.0, lead_id="a"),
        Observation(t=0.01, v_f=18.0, a_f=-0.1, F=resistance(18.0), D=149.9, v_l=10.0, lead_id="a"),
        Observation(t=0.02, v_f=18.0, a_f=-0.1, F=resistance(18.0), D=60.0, v_l=15.0, lead_id="b"),
        Observation(t=0.03, v_f=18.0, a_f=-0.1, F=resistance(18.0)),
        Observation(t=0.04, v_f=18.0, a_f=-0.2, F=resistance(18.0), D=10.0, v_l=12.0, lead_id="c"),
        Observation(t=0.05, v_f=17.9, a_f=-3.0, F=0.0, D=10.1, v_l=12.0, lead_id="c"),
    ]
    c.reset(observations[0])
    kinds = set()
    for obs in observations:
        c.step(obs, 0.01)
        state = c.internal_state()
        assert c.barrier_state() == (state["z"], state["beta"])
        z, beta = state["z"], state["beta"]
        kinds.add("free road" if beta == 0.0 else "no z" if z is None else "z")
    if name == "pidb":  # a finite z, a free road (beta 0), a cut-in inside h <= 0 (z None)
        assert kinds == {"z", "free road", "no z"}


@pytest.mark.parametrize(
    "value, ok", [(1e6, True), (math.nextafter(1e6, math.inf), False), (1e308, False)]
)
def test_an_option_maximum_is_inclusive_and_named_in_the_error(value, ok):
    gamma = declared_options()["gamma"][0]
    if ok:
        assert gamma.parse(value) == value
    else:
        with pytest.raises(ConfigError, match=r"^gamma must be <= 1e\+06 \[1/s\], got gamma="):
            gamma.parse(value)
