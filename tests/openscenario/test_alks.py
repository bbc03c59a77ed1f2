"""ASAM's ALKS templates: each runs in the analytic world or is refused in one line."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from bas_acc.config import resolve_run_config
from bas_acc.cosim.run import run
from bas_acc.errors import ConfigError
from bas_acc.log.reader import read_log
from bas_acc.openscenario.reader import DATA

ALKS = DATA / "alks" / "concrete_scenarios"


def template(number):
    (path,) = ALKS.glob(f"alks_scenario_{number.replace('.', '_')}_*_template.xosc")
    return path


#: the templates that run, and the run fields each needs (short durations: 4.1.x end at 300 s)
RUNS = {
    "4.1.1": {"duration": 5.0},
    "4.1.3": {"duration": 5.0},
    "4.2.1": {},
    "4.2.2": {},
    "4.2.4": {},
    "4.3.1": {"tau_d": 1.5},  # its lead starts 1.6 s ahead: unsafe for the default 1.8 s
    "4.3.2": {},
    "4.4.1": {},
    "4.4.2": {},
    "4.5.1": {},
    "4.5.2": {},
    "4.6.1": {},
}
#: the templates refused, with the one line naming the element (file:line, element path)
REFUSED = {
    "4.1.2": "alks_scenario_4_1_2_swerving_lead_vehicle_template.xosc:166: <LaneOffsetAction> at "
    "/OpenSCENARIO/Storyboard/Story[2]/Act/ManeuverGroup/Maneuver/Event[1]/Action/PrivateAction/"
    "LateralAction/LaneOffsetAction is not in bas_acc's OpenSCENARIO subset",
    "4.2.3": "alks_scenario_4_2_3_crossing_pedestrian_template.xosc:101: <Orientation> at "
    "/OpenSCENARIO/Storyboard/Init/Actions/Private[2]/PrivateAction/TeleportAction/Position/"
    "LanePosition/Orientation with a non-zero angle is not in bas_acc's subset",
    "4.6.2": "alks_scenario_4_6_2_lateral_detection_range_template.xosc:161: <LaneOffsetAction> at "
    "/OpenSCENARIO/Storyboard/Story[2]/Act/ManeuverGroup/Maneuver/Event/Action/PrivateAction/"
    "LateralAction/LaneOffsetAction is not in bas_acc's OpenSCENARIO subset",
}


def test_every_template_is_in_one_table():
    numbers = {p.name[14:19].replace("_", ".") for p in ALKS.glob("*_template.xosc")}
    assert numbers == set(RUNS) | set(REFUSED)
    assert {"4.1.1", "4.2.1", "4.3.1", "4.3.2", "4.4.1", "4.4.2", "4.5.1", "4.5.2"} <= set(RUNS)


def test_the_shipped_files_keep_asam_licence():
    for path in ALKS.glob("*.xosc"):
        text = path.read_text(encoding="utf-8-sig")
        assert 'spdxId="MPL-2.0"' in text, path.name
    assert "Mozilla Public License Version 2.0" in (DATA / "alks" / "LICENSE").read_text()


@pytest.mark.parametrize("number", sorted(RUNS))
def test_template_runs(number):
    cfg = resolve_run_config(world="openscenario", scenario_file=str(template(number)),
                             record=False, **RUNS[number])  # fmt: skip
    result = run(cfg).result
    assert result.reason in ("stop_trigger", "duration", "collision")
    kinds = {e["kind"] for e in result.events}
    assert "storyboard" in kinds  # the controller activation at least
    activated = [e for e in result.events if e["kind"] == "storyboard"
                 and e["detail"].get("transition") == "activate"]  # fmt: skip
    assert len(activated) == 1 and activated[0]["t"] == pytest.approx(3.0, abs=1e-9)


@pytest.mark.parametrize("number", sorted(REFUSED))
def test_template_refused_in_one_line(number):
    with pytest.raises(ConfigError, match=f"^{re.escape(REFUSED[number])}$"):
        resolve_run_config(world="openscenario", scenario_file=str(template(number)))


def test_432_lead_speed_in_the_log_is_the_files_brake(tmp_path):
    """The lead holds the ego's initial speed, then brakes at the file's rate from t = 10 s."""
    params = {"Ego_InitSpeed_Ve0_kph": "30", "LeadVehicle_Deceleration_Rate_mps2": "6"}
    out = tmp_path / "432.mcap"
    cfg = resolve_run_config(world="openscenario", scenario_file=str(template("4.3.2")),
                             param=params, out=str(out))  # fmt: skip
    outcome = run(cfg)
    assert outcome.result.reason == "stop_trigger"
    log = read_log(out)
    lead = log.topic("/lead/state")
    t, v = lead["t"], lead["v"]
    v0, decel, t_brake = 30 / 3.6, 6.0, 10.0  # the file's SimulationTimeCondition value="10.0"
    expected = np.where(t < t_brake, v0, np.maximum(0.0, v0 - decel * (t - t_brake)))
    np.testing.assert_allclose(v, expected, atol=1e-9)
    # stop trigger: 10 s after the brake action completes (the lead stopped)
    t_stop = t_brake + v0 / decel
    assert log.duration_s == pytest.approx(math.ceil(round((t_stop + 10.0) / 0.01, 6)) * 0.01,
                                           abs=1e-6)  # fmt: skip
    meta = log.run_config  # the file, the overrides and every resolved parameter
    assert meta["param"] == params
    assert meta["openscenario"]["parameters"]["LeadVehicle_Deceleration_Rate_mps2"] == 6.0
    assert set(log.attachments) == {template("4.3.2").name, "vehicle_catalog.xosc",
                                    "alks_road_straight.xodr"}  # fmt: skip


def _lead_changes(events):
    return [e for e in events if e["kind"] == "lead_changed"]


def _starts(events, name):
    return [
        e["t"]
        for e in events
        if e["kind"] == "storyboard"
        and e["detail"].get("name") == name
        and e["detail"]["transition"] == "start"
    ]


@pytest.mark.parametrize("number, action, old, new", [
    ("4.4.1", "CutInAction", None, "CutInVehicle"),
    ("4.5.1", "CutOutAction", "LeadVehicle", "TargetBlocking"),
])  # fmt: skip
def test_lane_change_switches_the_lead_at_half_the_lane(number, action, old, new):
    """Sinusoidal lane change at peak lateral speed 2 m/s over 3.5 m: half way at T/2."""
    cfg = resolve_run_config(world="openscenario", scenario_file=str(template(number)),
                             record=False)  # fmt: skip
    events = run(cfg).result.events
    (start,) = _starts(events, action)
    changes = _lead_changes(events)
    assert [(c["detail"]["old_id"], c["detail"]["new_id"]) for c in changes][:1] == [(old, new)]
    T = math.pi * 3.5 / (2 * 2.0)  # y = W (1 - cos(pi t/T)) / 2, peak W pi / (2 T) = 2 m/s
    assert changes[0]["t"] - start == pytest.approx(T / 2, abs=0.01 + 1e-9)


def test_the_file_drives_the_ego_until_it_activates_the_controller(tmp_path):
    """ALKS 4.3.2: the ego at its Init speed until t = 3 s, the controller's from then on."""
    out = tmp_path / "ego.mcap"
    cfg = resolve_run_config(world="openscenario", scenario_file="alks:4.3.2", out=str(out),
                             controller="idm", duration=6.0)  # fmt: skip
    run(cfg)
    ego = read_log(out).topic("/ego/state")
    before = ego["t"] <= 3.0 + 1e-9
    np.testing.assert_allclose(ego["v"][before], 60 / 3.6, atol=1e-12)
    assert np.ptp(ego["v"][~before]) > 1e-3  # IDM, not the file, from the takeover


def test_shipped_templates_by_name_and_a_missing_file():
    cfg = resolve_run_config(world="openscenario", scenario_file="alks:4.4.1", record=False)
    assert cfg.world_option("scenario_file") == str(template("4.4.1"))
    with pytest.raises(
        ConfigError,
        match=re.escape(
            "scenario_file 'alks:9' names no shipped ALKS template; one of alks:4.1.1, "
        ),
    ):
        resolve_run_config(world="openscenario", scenario_file="alks:9")
    with pytest.raises(
        ConfigError,
        match="^"
        + re.escape("world openscenario needs scenario_file (an OpenSCENARIO .xosc file)")
        + "$",
    ):
        resolve_run_config(world="openscenario")
    with pytest.raises(
        ConfigError,
        match="^"
        + re.escape(
            "scenario_file must be an OpenSCENARIO file, got scenario_file='/nowhere/x.xosc'"
        ),
    ):
        resolve_run_config(world="openscenario", scenario_file="/nowhere/x.xosc")


@pytest.mark.parametrize("number, params, verdict", [
    ("4.3.2", {"Ego_InitSpeed_Ve0_kph": "30", "LeadVehicle_Deceleration_Rate_mps2": "6"}, "pass"),
    ("4.4.2", {}, "fail"),  # the cut-in lands 0.2 s ahead of the ego: inside the unsafe set
])  # fmt: skip
def test_a_scenario_log_is_judged(tmp_path, number, params, verdict):
    """A log ended by the stop trigger is judged (pass or fail), never unjudged."""
    from bas_acc.analysis import check_file

    out = tmp_path / f"{number}.mcap"
    cfg = resolve_run_config(world="openscenario", scenario_file=f"alks:{number}", param=params,
                             out=str(out))  # fmt: skip
    assert run(cfg).result.reason == "stop_trigger"
    check, _, _ = check_file(out)
    assert check.unjudged == () and check.verdict == verdict
    if verdict == "fail":
        (first, *_) = check.violations
        changes = _lead_changes(read_log(out).events)
        assert first.start_s == pytest.approx(changes[0]["t"], abs=1e-9)  # at the cut-in
