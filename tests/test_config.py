import re

import pytest

from bas_acc.config import ControllerKind, WorldKind, load_run_toml, make_run_config
from bas_acc.errors import ConfigError


def test_defaults_are_the_paper_scenario():
    cfg = make_run_config()
    assert cfg.initial == (10.0, 18.0, 150.0)
    assert (cfg.v_desired, cfg.tau_d, cfg.dt) == (22.0, 1.8, 0.01)
    assert cfg.controller is ControllerKind.PIDB and cfg.gains == "K2"
    assert cfg.world is WorldKind.SUMO and cfg.scenario == "paper"  # `bas-acc run` default


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        ({"dt": -1.0}, "dt must be > 0, got dt=-1.0"),
        ({"dt": 2.0}, "dt must be in (0, 1] s, got dt=2.0"),
        ({"tau_d": 0}, "tau_d must be > 0, got tau_d=0"),
        ({"world": "mars"}, "world must be one of analytic, sumo, highway, got world='mars'"),
        ({"controller": "x"}, "controller must be one of pidb, pid, cbf-qp, idm, sumo-acc"),
        ({"initial": "1,2"}, "initial must be three numbers V_LEAD,V_EGO,GAP, got initial='1,2'"),
        ({"initial": (-1, 2, 3)}, "initial speeds must be >= 0"),
        ({"seed": -3}, "seed must be an integer >= 0, got seed=-3"),
        ({"duration": "long"}, "duration must be a number, got duration='long'"),
        ({"colour": "red"}, "unknown run option 'colour'"),
        (
            {"controller": "sumo-acc", "world": "analytic"},
            "controller sumo-acc needs world sumo or highway",
        ),
    ],
)
def test_bad_values_fail_with_one_line(overrides, message):
    with pytest.raises(ConfigError, match=re.escape(message)) as info:
        make_run_config(**overrides)
    assert "\n" not in str(info.value)


def test_round_trip_through_dict():
    cfg = make_run_config(world="sumo", controller="cbf-qp", initial="12,20,80", seed=3)
    again = make_run_config(**cfg.to_dict())
    assert again == cfg
    assert again.world is WorldKind.SUMO


def test_toml_unknown_key(tmp_path):
    p = tmp_path / "run.toml"
    p.write_text('controller = "pid"\nspeeed = 3\n')
    with pytest.raises(ConfigError, match=re.escape("unknown key 'speeed'")):
        load_run_toml(p)
    p.write_text('controller = "pid"\nv-desired = 20.0\n')
    assert load_run_toml(p) == {"controller": "pid", "v_desired": 20.0}
