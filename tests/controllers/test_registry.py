"""make_controller and the Controller protocol."""

from __future__ import annotations

import math
import re

import pytest

from bas_acc.controllers import (
    CBFQP,
    CONTROLLER_NAMES,
    IDM,
    PID,
    PIDB,
    Controller,
    Observation,
    make_controller,
)
from bas_acc.errors import ConfigError
from bas_acc.vehicle import resistance


@pytest.mark.parametrize(
    ("name", "cls"), [("pidb", PIDB), ("pid", PID), ("cbf-qp", CBFQP), ("idm", IDM)]
)
def test_make_controller_builds_each(name, cls):
    c = make_controller(name)
    assert isinstance(c, cls)
    assert isinstance(c, Controller)
    assert c.name == name
    obs = Observation(t=0.0, v_f=18.0, a_f=0.0, F=resistance(18.0), D=150.0, v_l=10.0, a_l=0.0)
    c.reset(obs)
    cmd = c.step(obs, 0.01)
    assert all(math.isfinite(x) for x in (cmd.u, cmd.F, cmd.a_cmd))
    state = c.internal_state()
    assert "z" in state and "beta" in state


def test_make_controller_passes_options():
    c = make_controller("pidb", gains="K1", tau_d=2.0, barrier_mode="computed")
    assert c.gains == (50000.0, 5.0, 50000.0, 50000.0)
    assert c.tau_d == 2.0


def test_names_match_the_command_line():
    assert CONTROLLER_NAMES == ("pidb", "pid", "cbf-qp", "idm", "sumo-acc")


def test_unknown_controller_is_a_clear_error():
    with pytest.raises(
        ConfigError,
        match=re.escape(
            "controller must be one of pidb, pid, cbf-qp, idm, sumo-acc, got controller='x'"
        ),
    ):
        make_controller("x")


def test_sumo_acc_needs_the_sumo_world():
    with pytest.raises(ConfigError, match=re.escape("needs --world sumo")):
        make_controller("sumo-acc")


def test_unknown_option_is_a_clear_error():
    with pytest.raises(ConfigError, match=re.escape("bad option for controller='pid'")):
        make_controller("pid", gamma=1.0)


@pytest.mark.parametrize("name", ["pidb", "pid", "cbf-qp", "idm", "observer"])
def test_every_controller_takes_the_run_options(name):
    """bas_acc.cosim.run passes v_d and tau_d to every controller."""
    make_controller(name, v_d=20.0, tau_d=2.0)


def test_observer_commands_nothing():
    c = make_controller("observer")
    obs = Observation(t=0.0, v_f=18.0, a_f=0.3, F=900.0)
    c.reset(obs)
    cmd = c.step(obs, 0.01)
    assert (cmd.u, cmd.F, cmd.a_cmd) == (0.0, 900.0, 0.3)
    assert c.internal_state() == {"z": None, "beta": None}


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
