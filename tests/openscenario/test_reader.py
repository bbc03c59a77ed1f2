"""The reader: schema, parameters and --param, expressions, refusals in one line."""

from __future__ import annotations

import math
import re
from pathlib import Path

import pytest

from bas_acc.config import resolve_run_config
from bas_acc.errors import ConfigError
from bas_acc.openscenario.parameters import evaluate
from bas_acc.openscenario.reader import DATA, read_scenario

HERE = Path(__file__).parent / "data"
ALKS_432 = (DATA / "alks" / "concrete_scenarios"
            / "alks_scenario_4_3_2_follow_lead_vehicle_emergency_brake_template.xosc")  # fmt: skip
UNSUPPORTED = (
    "unsupported.xosc:36: <VisibilityAction> at /OpenSCENARIO/Storyboard/Story/Act/"
    "ManeuverGroup/Maneuver/Event/Action/PrivateAction/VisibilityAction is not in bas_acc's "
    "OpenSCENARIO subset"
)


@pytest.mark.parametrize("expression, params, expected", [
    ("$a / 3.6", {"a": 60.0}, 60.0 / 3.6),
    ("($t * ($v / 3.6)) + 5.0", {"t": 2.0, "v": 60.0}, 2.0 * 60.0 / 3.6 + 5.0),
    ("-$v", {"v": 7.5}, -7.5),
    ("5000.0 / ($v / 3.6)", {"v": 60.0}, 300.0),
    ("round(2.4) + floor(1.7) + ceil(0.2) + sqrt(16) + pow(2, 3)", {}, 2 + 1 + 1 + 4 + 8),
    ("7 % 4", {}, 3),
    ("$a > 1 and not ($a < 0)", {"a": 2.0}, True),
])  # fmt: skip
def test_expressions(expression, params, expected):
    assert evaluate(expression, params) == pytest.approx(expected, rel=1e-15)


@pytest.mark.parametrize("expression, message", [
    ("$missing + 1", "parameter $missing is not declared"),
    ("__import__('os')", "Call is not an OpenSCENARIO expression"),
    ("1 / 0", "division by zero in '1 / 0'"),
])  # fmt: skip
def test_bad_expressions(expression, message):
    with pytest.raises(ValueError, match=f"^{re.escape(message)}$"):
        evaluate(expression, {})


def test_parameters_resolved_with_overrides():
    s = read_scenario(ALKS_432, {"Ego_InitSpeed_Ve0_kph": "30", "Ego_InitPosition_LaneId": "-3"})
    assert s.parameters["Ego_InitSpeed_Ve0_kph"] == 30.0
    assert s.parameters["Ego_InitPosition_LaneId"] == "-3"  # a string parameter stays one
    (ego_speed,) = [a for who, a in s.init if who == "Ego" and hasattr(a, "dynamics")]
    assert ego_speed.value == pytest.approx(30 / 3.6, rel=1e-15)  # ${$Ego_InitSpeed_Ve0_kph / 3.6}
    ego = s.entity("Ego")  # vehicle_catalog/car_ego: length 5, centre 1.4 ahead of the rear axle
    assert (ego.box.length, ego.box.center_x, ego.max_deceleration) == (5.0, 1.4, 10.0)
    assert ego.controller == "ALKSController" and s.ego == "Ego"
    assert s.lane_width == 3.5  # the OpenDRIVE road's lanes
    assert not math.isnan(s.entity("LeadVehicle").box.front)


@pytest.mark.parametrize("params, message", [
    ({"Speed": "3"}, "param Speed is not declared in {name} (it declares Road, "
     "Ego_InitPosition_LaneId, Ego_InitSpeed_Ve0_kph, LeadVehicle_Model, "
     "LeadVehicle_Init_HeadwayTime_s, LeadVehicle_Deceleration_Rate_mps2, "
     "LeadVehicle_Init_LateralOffset_m), got param=Speed='3'"),
    ({"Ego_InitSpeed_Ve0_kph": "fast"},
     "param Ego_InitSpeed_Ve0_kph must be a double, got Ego_InitSpeed_Ve0_kph=fast"),
    ({"Ego_InitSpeed_Ve0_kph": "80"}, "param Ego_InitSpeed_Ve0_kph must satisfy greaterThan 0.0 "
     "and lessOrEqual 60.0 (ConstraintGroup of {name}), got Ego_InitSpeed_Ve0_kph=80"),
    ({"Ego_InitPosition_LaneId": "-2"}, "param Ego_InitPosition_LaneId must satisfy "
     "(equalTo -3) or (equalTo -4) or (equalTo -5) or (equalTo 3) or (equalTo 4) or (equalTo 5) "
     "(ConstraintGroup of {name}), got Ego_InitPosition_LaneId=-2"),
])  # fmt: skip
def test_bad_param_refused_naming_it(params, message):
    with pytest.raises(ConfigError, match=f"^{re.escape(message.format(name=ALKS_432.name))}$"):
        resolve_run_config(world="openscenario", scenario_file=str(ALKS_432), param=params)


def test_unsupported_action_refused_in_one_line():
    with pytest.raises(ConfigError, match=f"^{re.escape(UNSUPPORTED)}$"):
        read_scenario(HERE / "unsupported.xosc")


def test_schema_violation_refused_with_its_line(tmp_path):
    text = (HERE / "unsupported.xosc").read_text().replace('offset="0" s="10" />', 'offset="0" />')
    bad = tmp_path / "no_s.xosc"
    bad.write_text(text)
    message = ("no_s.xosc:26: not valid OpenSCENARIO 1.1 at /OpenSCENARIO/Storyboard/Init/"
               "Actions/Private/PrivateAction/TeleportAction/Position/LanePosition: "
               "Element 'LanePosition': The attribute 's' is required but missing.")  # fmt: skip
    with pytest.raises(ConfigError, match=f"^{re.escape(message)}$"):
        read_scenario(bad)


def test_cli_refuses_before_the_run(cli, tmp_path):
    out = tmp_path / "never.mcap"
    r = cli.process("run", "--scenario-file", str(HERE / "unsupported.xosc"), "-o", str(out))
    assert r.returncode == 2
    assert r.stderr.strip() == f"error: {UNSUPPORTED}" and r.stdout == ""
    assert not out.exists()


def test_unknown_catalogue_entry_refused_naming_the_reference():
    lines = ALKS_432.read_text(encoding="utf-8-sig").splitlines()
    line = 1 + next(i for i, text in enumerate(lines) if '"$LeadVehicle_Model"' in text)
    catalogs = ALKS_432.parent / "catalogs"
    dirs = ", ".join(str(catalogs / d) for d in ("vehicles", "pedestrians", "misc_objects",
                                                  "controllers"))  # fmt: skip
    message = (f"{ALKS_432.name}:{line}: <CatalogReference> at /OpenSCENARIO/Entities/"
               "ScenarioObject[2]/CatalogReference names catalogue entry vehicle_catalog/bicycle, "
               f"not found in {dirs}")  # fmt: skip
    with pytest.raises(ConfigError, match=f"^{re.escape(message)}$"):
        resolve_run_config(world="openscenario", scenario_file=str(ALKS_432),
                           param={"LeadVehicle_Model": "bicycle"})  # fmt: skip


def test_cli_param_overrides_the_declaration(cli, tmp_path):
    import json

    out = tmp_path / "run.mcap"
    r = cli.process("run", "--scenario-file", str(ALKS_432), "--param", "Ego_InitSpeed_Ve0_kph=36",
            "--param", "LeadVehicle_Init_HeadwayTime_s=3", "-o", str(out), "--json")  # fmt: skip
    assert r.returncode == 0, r.stderr
    summary = json.loads(r.stdout)
    assert summary["config"]["world"] == "openscenario"
    params = summary["config"]["openscenario"]["parameters"]
    assert (
        params["Ego_InitSpeed_Ve0_kph"] == 36.0 and params["LeadVehicle_Init_HeadwayTime_s"] == 3.0
    )
    # the lead starts 3 s ahead of the ego at 10 m/s (freespace): 30 m, not 2 s * 16.7 m/s
    from bas_acc.log.reader import read_log

    gap = read_log(out).topic("/acc/gap")
    assert gap["D"][0] == pytest.approx(3.0 * 36 / 3.6, abs=1e-9)


def test_a_variation_file_is_not_a_scenario():
    path = DATA / "alks" / "alks_scenario_4_3_2_follow_lead_vehicle_emergency_brake_variation.xosc"
    message = (f"{path.name}:7: <ParameterValueDistribution> at /OpenSCENARIO/"
               f"ParameterValueDistribution makes {path.name} a variation file (its cases are a "
               "batch: not yet supported), not a scenario to run")  # fmt: skip
    with pytest.raises(ConfigError, match=f"^{re.escape(message)}$"):
        read_scenario(path)


@pytest.mark.parametrize("param, message", [
    (["Speed"], "param must be NAME=VALUE, got param='Speed'"),
    (5, "param must be a table of NAME = VALUE, got param=5"),
])  # fmt: skip
def test_malformed_param_refused(param, message):
    with pytest.raises(ConfigError, match=f"^{re.escape(message)}$"):
        resolve_run_config(world="openscenario", scenario_file=str(ALKS_432), param=param)


def test_param_from_a_toml_table_may_be_a_number():
    cfg = resolve_run_config(world="openscenario", scenario_file=str(ALKS_432),
                             param={"Ego_InitSpeed_Ve0_kph": 30})  # fmt: skip
    assert cfg.world_option("param") == {"Ego_InitSpeed_Ve0_kph": "30"}
    assert cfg.v_desired == pytest.approx(30 / 3.6, rel=1e-15)  # the ego's Init speed


def test_a_road_file_that_is_not_xml_is_one_line(cli, tmp_path):
    bad = tmp_path / "bad.xodr"
    bad.write_text("not xml")
    res = cli("run", "--scenario-file", "alks:4.3.2", "--param", f"Road={bad}",
              "--duration", "1", "--no-record")  # fmt: skip
    assert res.exit_code == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and "Traceback" not in res.stderr
    assert f"road file {bad} is not an XML file: Start tag expected" in lines[0]
