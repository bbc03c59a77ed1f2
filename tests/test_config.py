"""The run configuration: every field typed and in its domain, contradictions refused.

The tables are the hostile inputs of the trust issue (NaN, inf, negatives, wrong types,
contradictions); each must be one line naming the field, and exit 2 from the CLI,
before anything runs.
"""

import json
import math
import re
import warnings

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bas_acc.config import (
    MAX_SEED,
    load_run_toml,
    make_run_config,
    resolve_run_config,
)
from bas_acc.errors import ConfigError, ConfigWarning, UnsafeInitialStateError


def test_defaults_are_the_paper_scenario_in_sumo():
    cfg = make_run_config()
    assert cfg.world == "sumo" and cfg.scenario == "paper" and cfg.ego == "ego"
    assert (cfg.v_desired, cfg.tau_d, cfg.dt) == (22.0, 1.8, 0.01)
    assert cfg.controller == "pidb"
    assert cfg.controller_options == {"gains": "K2", "gamma": 1.0, "barrier_mode": "integrated"}
    # what does not apply to SUMO is not set (and not logged)
    assert cfg.initial is None and cfg.lead is None and cfg.highway is None
    assert not {"initial", "lead", "highway", "sumo_config"} & set(cfg.to_dict())


def test_analytic_defaults_are_the_papers_initial_state():
    cfg = make_run_config(world="analytic")
    assert cfg.initial == (10.0, 18.0, 150.0) and cfg.ego is None


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        ({"dt": -1.0}, "dt must be in (0, 1] s, got dt=-1.0"),
        ({"dt": 2.0}, "dt must be in (0, 1] s, got dt=2.0"),
        ({"dt": math.nan}, "dt must be a finite number, got dt=nan"),
        ({"tau_d": 0}, "tau_d must be in (0, 60] s, got tau_d=0"),
        ({"tau_d": 1e308}, "tau_d must be in (0, 60] s"),
        ({"v_desired": math.inf}, "v_desired must be a finite number, got v_desired=inf"),
        ({"v_desired": 500}, "v_desired must be in (0, 100] m/s"),
        ({"gamma": -1}, "gamma must be > 0 [1/s], got gamma=-1"),
        ({"duration": "long"}, "duration must be a number, got duration='long'"),
        ({"duration": True}, "duration must be a number, got duration=True"),
        ({"duration": 1e12}, "duration/dt must be at most 1e+08 steps"),
        ({"duration": 0.001}, "duration must be at least dt=0.01 s"),
        ({"world": "mars"}, "world must be one of analytic, highway, openscenario, sumo or package.module:Class, got world='mars'"),
        ({"world": 5}, "world must be one of analytic, highway, openscenario, sumo or package.module:Class, got world=5"),
        ({"world": "nowhere.mod:World"}, "world 'nowhere.mod:World' cannot be loaded"),
        ({"world": "fractions:Fraction"}, "world 'fractions:Fraction' (fractions:Fraction) is not a world: it lacks options, simulator_models"),
        ({"controller": "x"}, "controller must be one of cbf-qp, idm, pid, pidb, pidb-iso, sumo-acc, sumo-cacc, sumo-idm or package.module:Class"),
        ({"controller": 3}, "controller must be a non-empty string, got controller=3"),
        ({"barrier_mode": "guess"}, "barrier_mode must be one of integrated, computed"),
        ({"seed": -3}, f"seed must be an integer in [0, {MAX_SEED}], got seed=-3"),
        ({"seed": 10**23}, "seed must be an integer in [0, 2147483647]"),
        ({"seed": 1.5}, "seed must be an integer"),
        ({"record": "yes"}, "record must be true or false, got record='yes'"),
        ({"record": 0}, "record must be true or false, got record=0"),
        ({"out": 9}, "out must be a non-empty string, got out=9"),
        ({"ego": ""}, "ego must be a non-empty string"),
        ({"disturbances": 7}, "disturbances must be a list of disturbance specs"),
        ({"disturbances": ["actuator:uniform(amp=nan)"]}, "amp must be a number or a product"),
        ({"disturbances": ["actuator:uniform(amp=1e308*M)"]}, "amp must be finite"),
        ({"gains": "K3"}, "gains must be K1, K2 or four numbers KP,KI,KD,KB"),
        ({"gains": "1,2,3,inf"}, "gains must be finite"),
        ({"sumo_config": 5}, "sumo_config must be a non-empty string, got sumo_config=5"),
        ({"sumo_config": "/nonexistent.sumocfg"}, "sumo_config must be an existing .sumocfg"),
        ({"colour": "red"}, "unknown run option 'colour'"),
        ({"world": "analytic", "initial": "1,2"}, "initial must be three numbers V_LEAD,V_EGO,GAP"),
        ({"world": "analytic", "initial": (-1, 2, 3)}, "initial V_LEAD must be a speed in [0, 100]"),
        ({"world": "analytic", "initial": "10,18,nan"}, "initial GAP must be a distance"),
        ({"world": "analytic", "initial": "nan,18,150"}, "initial V_LEAD must be a speed"),
        ({"world": "analytic", "initial": "10,inf,150"}, "initial V_EGO must be a speed"),
        ({"world": "analytic", "initial": "10,18,30"}, "initial state must be safe"),
        ({"world": "analytic", "lead": 5}, "lead must be a non-empty string, got lead=5"),
        ({"world": "analytic", "lead": "constant(v=nan)"}, "lead constant v must be a finite"),
        ({"world": "analytic", "lead": "constant(v=inf)"}, "lead constant v must be a finite"),
        ({"world": "analytic", "lead": "constant(v=-5)"}, "lead constant v must be a finite number >= 0"),
        ({"world": "analytic", "lead": "constant(v=10, v=20)"}, "lead constant v given twice"),
        ({"world": "analytic", "lead": "sinusoid(mean=15, amp=-30, period=2)"}, "amp must be a finite number >= 0"),
        ({"world": "analytic", "lead": "sinusoid(period=1e-308)"}, "period must be at least 2*dt=0.02 s"),
        ({"world": "analytic", "lead": "steps(t=20;40, v=10;-15;5)"}, "lead steps v must be a finite number >= 0"),
        ({"world": "analytic", "lead": "brake(v=30, hold=-50)"}, "lead brake hold must be a finite number >= 0"),
        ({"world": "analytic", "lead": "piecewise(t=0;nan, v=1;2)"}, "lead piecewise t must be a finite number"),
        ({"world": "highway", "highway": 3}, "highway must be a table of options, got highway=3"),
        ({"world": "highway", "highway": {"vehicles_count": "many"}}, "highway vehicles_count must be a number"),
        ({"world": "highway", "highway": {"vehicles_count": -3}}, "highway vehicles_count must be a number >= 0"),
        ({"world": "highway", "highway": {"vehicles_count": 2.5}}, "highway vehicles_count must be an integer"),
        ({"world": "highway", "highway": {"vehicles_count": 10**9}}, "highway vehicles_count must be at most 1000"),
        ({"controller": "sumo-acc", "world": "analytic"}, "controller sumo-acc is SUMO's own model and needs world highway or sumo, got world='analytic'"),
        ({"controller": "idm", "gains": "K1"}, "gains applies only to controller pid, pidb, pidb-iso, got gains='K1' with controller='idm'"),
    ],
)  # fmt: skip
def test_bad_values_fail_with_one_line(overrides, message):
    with pytest.raises(ConfigError, match=re.escape(message)) as info:
        make_run_config(**overrides)
    assert "\n" not in str(info.value)


@pytest.mark.parametrize(
    ("given", "message"),
    [
        ({"world": "sumo", "lead": "constant(v=3)"}, "lead applies only to world analytic"),
        ({"world": "sumo", "initial": "10,18,150"}, "initial applies only to world analytic"),
        ({"world": "highway", "initial": "10,18,150"}, "initial applies only to world analytic"),
        ({"scenario": "ring", "sumo_config": "sumo_configs/paper/paper.sumocfg"},
         "give scenario or sumo_config, not both"),
        ({"world": "analytic", "sumo_config": "/nonexistent"}, "sumo_config applies only to world sumo"),
        ({"world": "analytic", "ego": "ego"}, "ego applies only to world sumo"),
        ({"world": "highway", "scenario": "ring"}, "scenario applies only to worlds analytic and sumo"),
        ({"world": "sumo", "highway": {"lanes_count": 2}}, "highway applies only to world highway"),
        ({"ego": "lead"}, "ego must be the follower, not the scenario's lead, got ego='lead'"),
        ({"world": "analytic", "lead": "constant(v=20)", "initial": "10,18,150"},
         "initial V_LEAD=10 m/s contradicts lead constant(v=20)"),
        ({"world": "sumo", "disturbances": ["lead:brake(at=1, decel=3, hold=1)"]},
         "lead disturbances need world analytic"),
        ({"world": "sumo", "controller": "sumo-acc", "disturbances": ["actuator:bias(value=1)"]},
         "disturbances need a controller of bas_acc"),
        ({"world": "sumo", "controller": "sumo-idm", "disturbances": ["sensor_D:bias(value=1)"]},
         "disturbances need a controller of bas_acc"),
        ({"scenario": "nowhere"}, "unknown scenario 'nowhere'"),
    ],
)  # fmt: skip
def test_contradictions_are_refused(given, message):
    with pytest.raises(ConfigError, match=re.escape(message)) as info:
        resolve_run_config(**given)
    assert "\n" not in str(info.value)


@pytest.mark.parametrize(
    ("controller", "option", "value"),
    [("idm", "gains", "K1"), ("cbf-qp", "gains", "K2"), ("pid", "gamma", 2.0),
     ("idm", "barrier_mode", "computed")],
)  # fmt: skip
def test_an_option_the_controller_does_not_take_is_named_and_left_out(controller, option, value):
    with pytest.warns(ConfigWarning, match=re.escape(f"{option} is not used by controller")):
        cfg = resolve_run_config(world="analytic", controller=controller, **{option: value})
    assert cfg.option(option) is None and option not in cfg.to_dict()


def test_a_lead_without_initial_starts_the_lead_at_its_own_speed():
    cfg = resolve_run_config(world="analytic", lead="constant(v=20)")
    assert cfg.initial == (20.0, 18.0, 150.0)
    # a scenario's initial state keeps its follower and gap
    cfg = resolve_run_config(world="analytic", scenario="emergency_brake", lead="constant(v=12)")
    assert cfg.initial[0] == 12.0


def test_round_trip_through_dict():
    for cfg in (
        resolve_run_config(world="sumo", controller="cbf-qp", seed=3),
        resolve_run_config(world="analytic", lead="brake(v=30, decel=8)", initial="30,30,80"),
        resolve_run_config(world="analytic", scenario="emergency_brake", controller="pid"),
    ):
        with warnings.catch_warnings():
            warnings.simplefilter("error")  # the logged config has nothing to drop
            again = resolve_run_config(**cfg.to_dict())
        assert again == cfg


def test_the_logged_config_is_what_ran(tmp_path):
    from bas_acc.cosim.run import run
    from bas_acc.log import read_log

    cfg = resolve_run_config(world="analytic", lead="constant(v=12)", duration=1.0, seed=4)
    out = tmp_path / "a.mcap"
    run(cfg, out=out)
    logged = read_log(out).run_config
    assert logged["lead"] == "constant(v=12)" and logged["initial"] == [12.0, 18.0, 150.0]
    assert "ego" not in logged and "sumo_config" not in logged
    assert resolve_run_config(**{k: v for k, v in logged.items() if k != "versions"}) == cfg


def test_toml_unknown_and_doubled_keys(tmp_path):
    p = tmp_path / "run.toml"
    p.write_text('controller = "pid"\nspeeed = 3\n')
    with pytest.raises(ConfigError, match=re.escape("unknown key 'speeed'")):
        load_run_toml(p)
    p.write_text('controller = "pid"\nv-desired = 20.0\n')
    assert load_run_toml(p) == {"controller": "pid", "v_desired": 20.0}
    p.write_text("tau_d = 1.5\ntau-d = 2.0\n")
    with pytest.raises(ConfigError, match=re.escape("tau_d given twice (as 'tau_d' and 'tau-d')")):
        load_run_toml(p)
    p.write_bytes(b"\xff\xfe garbage")
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_run_toml(p)


def test_a_run_toml_takes_the_world_and_controller_options(tmp_path):
    # flat keys, as on the command line: the world's (initial, lead) and the controller's (gains)
    p = tmp_path / "run.toml"
    p.write_text('world = "analytic"\ninitial = [12, 18, 150]\ngains = [1, 2, 3, 4]\n')
    cfg = resolve_run_config(**load_run_toml(p))
    assert cfg.initial == (12.0, 18.0, 150.0) and cfg.option("gains") == "1,2,3,4"
    p.write_text('world = "analytic"\nego = "ego"\n')  # another world's option: taken, then refused
    with pytest.raises(
        ConfigError, match=re.escape("ego applies only to world sumo, got ego='ego'")
    ):
        resolve_run_config(**load_run_toml(p))


def test_world_options_are_the_worlds_and_start_afresh_with_another_world():
    cfg = make_run_config(world="analytic", initial="10,18,100")
    assert dict(cfg.world_options) == {"scenario": "paper", "initial": (10.0, 18.0, 100.0)}
    assert (cfg.initial, cfg.world_option("initial")) == ((10.0, 18.0, 100.0),) * 2
    sumo = make_run_config(cfg, world="sumo")  # the analytic initial state does not follow
    assert dict(sumo.world_options) == {"scenario": "paper", "ego": "ego"} and sumo.initial is None
    assert make_run_config(cfg, lead="constant(v=10)").initial == (10.0, 18.0, 100.0)
    with pytest.raises(
        ConfigError, match=re.escape("world_options must be a table, got world_options=3")
    ):
        make_run_config(world_options=3)


def _cli_run(cli, *args):
    res = cli("run", *args)
    return res.exit_code, res.stdout, res.stderr


@pytest.mark.parametrize(
    ("toml", "words"),
    [
        ("lead = 5", "lead must be a non-empty string"),
        ("disturbances = 7", "disturbances must be a list"),
        ("out = 9", "out must be a non-empty string"),
        ('record = "yes"', "record must be true or false"),
        ('world = "sumo"\nsumo_config = 5', "sumo_config must be a non-empty string"),
        ("sumo_config = 5", "sumo_config applies only to world sumo, got sumo_config=5 with world='analytic'"),
        ("highway = 3", "run.toml: highway must be a table of options, got highway=3"),
        ('world = "highway"\nhighway = 3', "highway must be a table"),
        ('world = "highway"\n[highway]\nvehicles_count = "many"', "vehicles_count must be a number"),
        ('world = "highway"\n[highway]\nvehicles_count = -3', "vehicles_count must be a number >= 0"),
        ("tau_d = 1.5\ntau-d = 2.0", "tau_d given twice"),
        ("seed = 99999999999999999999", "seed must be an integer in [0, 2147483647]"),
        ("seed = 9999999999999", "seed must be an integer in [0, 2147483647]"),
        ("duration = nan", "duration must be a finite number"),
        ("dt = inf", "dt must be a finite number"),
    ],
)  # fmt: skip
def test_wrong_types_in_a_run_toml_are_one_line_and_exit_2(tmp_path, cli, toml, words):
    p = tmp_path / "run.toml"
    p.write_text(
        'world = "analytic"\n' + toml + "\n"
        if "world" not in toml and "highway" not in toml
        else toml + "\n"
    )
    code, out, err = _cli_run(cli, "--config", p)
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and err.startswith("error: ") and words in err, err
    assert "Traceback" not in err


def test_record_false_in_a_toml_runs_without_a_log(tmp_path, monkeypatch, cli):
    p = tmp_path / "run.toml"
    p.write_text('world = "analytic"\nduration = 2.0\nrecord = false\n')
    monkeypatch.chdir(tmp_path)
    code, out, err = _cli_run(cli, "--config", p, "--json")
    assert code == 0, err
    summary = json.loads(out)
    assert summary["path"] is None and summary["end_reason"] == "duration"
    assert summary["duration_s"] == pytest.approx(2.0)
    assert not list(tmp_path.rglob("*.mcap"))


def test_cli_usage_errors_are_one_line(cli):
    for args in (("--duration", "abc"), ("--bogus",), ("--seed", "x")):
        code, out, err = _cli_run(cli, *args)
        assert code == 2 and out == "" and err.count("\n") == 1 and err.startswith("error: "), err


# -- random garbage in every field of a run TOML: exit 2, one line, never a traceback --------

_NUMBERS = ("v_desired", "tau_d", "gamma", "duration", "dt")
_STRINGS = ("world", "scenario", "sumo_config", "ego", "controller", "lead", "barrier_mode", "out")
_scalar_junk = st.one_of(
    st.booleans(),
    st.integers(min_value=-(2**63), max_value=2**63 - 1),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=12),
)
_junk = st.one_of(
    _scalar_junk,
    st.lists(_scalar_junk, max_size=3),
    st.dictionaries(st.from_regex(r"[a-z]{1,6}", fullmatch=True), _scalar_junk, max_size=2),
)


def _wrong_for(field):
    """Values of a type the field does not take, or out of its domain."""
    if field in _NUMBERS:
        return st.one_of(
            _junk.filter(lambda v: isinstance(v, (str, bool, list, dict))),
            st.sampled_from([math.nan, math.inf, -math.inf, -1.0, 0.0, 1e308, -(2**62)]),
        )
    if field == "seed":
        return _junk.filter(
            lambda v: not isinstance(v, int) or isinstance(v, bool) or not 0 <= v <= MAX_SEED
        )
    if field == "record":
        return _junk.filter(lambda v: not isinstance(v, bool))
    if field == "initial":
        return _junk.filter(
            lambda v: (
                not isinstance(v, (str, list)) or v == [] or isinstance(v, list) and len(v) != 3
            )
        )
    if field == "disturbances":
        return _junk.filter(
            lambda v: (
                not isinstance(v, (str, list))
                or isinstance(v, list)
                and any(not isinstance(x, str) for x in v)
            )
        )
    if field == "highway":
        return _junk.filter(lambda v: not isinstance(v, dict))
    if field == "gains":
        return _junk.filter(lambda v: not isinstance(v, (str, list)))
    return _junk.filter(lambda v: not isinstance(v, str))  # the string fields


def _toml(v):
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return (
            "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf") if math.isinf(v) else repr(v)
        )
    if isinstance(v, int):
        return str(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(_toml(x) for x in v) + "]"
    return "{" + ", ".join(f"{k} = {_toml(x)}" for k, x in v.items()) + "}"


_FIELDS = (*_NUMBERS, *_STRINGS, "seed", "record", "initial", "disturbances", "highway", "gains")


@settings(max_examples=200, deadline=None)
@given(field=st.sampled_from(_FIELDS), data=st.data())
def test_garbage_in_any_run_toml_field_is_one_line_and_exit_2(cli, tmp_path_factory, field, data):
    value = data.draw(_wrong_for(field))
    p = tmp_path_factory.mktemp("garbage") / "run.toml"
    base = {"world": "analytic", "duration": 0.05, "record": False}
    base[field] = value
    p.write_text("\n".join(f"{k} = {_toml(v)}" for k, v in base.items()) + "\n")
    res = cli("run", "--config", p)
    text = res.stderr
    assert res.exit_code == 2, (field, value, text, res.stdout)
    assert text.startswith("error: ") and text.count("\n") == 1, (field, value, text)
    assert "Traceback" not in text


def test_unsafe_initial_state_is_its_own_error_type():
    with pytest.raises(UnsafeInitialStateError):
        resolve_run_config(world="analytic", initial="10,18,30")
