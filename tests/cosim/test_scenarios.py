"""Scenario catalogue: loading, validation, and the SUMO inputs checked independently."""

import re
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from bas_acc.cosim.scenarios import (
    SCENARIO_ROOT,
    InitialConditions,
    list_scenarios,
    load_scenario,
    read_routes,
    scenario_for_config,
)
from bas_acc.errors import ConfigError

NAMES = ["emergency_brake", "highway_merge", "paper", "platoon", "platoon_brake", "ring"]


def _vehicles(rou: Path) -> dict[str, dict[str, str]]:
    root = ET.parse(rou).getroot()
    types = {t.get("id"): t.attrib for t in root.iter("vType")}
    out = {}
    for v in root.iter("vehicle"):
        out[v.get("id")] = {**types[v.get("type")], **v.attrib}
    return out


def test_list_scenarios_names_and_files_exist():
    scenarios = list_scenarios()
    assert [s.name for s in scenarios] == NAMES
    for s in scenarios:
        assert s.sumocfg.is_file()
        kinds = {p.suffixes[-2] if len(p.suffixes) > 1 else p.suffix for p in s.files}
        assert {".net", ".rou"} <= kinds, s.files
        assert all(p.is_file() for p in s.files), s.files
        assert s.dt > 0 and s.duration > 0 and s.tau_d > 0 and s.v_desired > 0
        assert s.description


def test_paper_scenario_matches_the_paper():
    s = load_scenario("paper")
    assert s.initial == InitialConditions(v_lead=10.0, v_ego=18.0, gap=150.0)
    assert tuple(s.initial) == (10.0, 18.0, 150.0)
    assert (s.v_desired, s.tau_d, s.dt, s.ego_id, s.lead_id) == (22.0, 1.8, 0.01, "ego", "lead")
    assert s.duration >= 100.0


@pytest.mark.parametrize("name", ["paper", "emergency_brake", "platoon", "platoon_brake"])
def test_route_file_agrees_with_initial_conditions(name):
    """Positions in the routes are front bumpers: gap = lead front − lead length − ego front."""
    s = load_scenario(name)
    (rou,) = s.route_files
    veh = _vehicles(rou)
    ego, lead = veh[s.ego_id], veh[s.lead_id]
    gap = float(lead["departPos"]) - float(lead["length"]) - float(ego["departPos"])
    assert gap == pytest.approx(s.initial.gap)
    assert float(ego["departSpeed"]) == s.initial.v_ego
    assert float(lead["departSpeed"]) == s.initial.v_lead


def test_emergency_profile_brakes_at_8():
    s = load_scenario("emergency_brake")
    assert s.lead_speed_at(0.0) == 30.0
    assert s.lead_speed_at(5.0) == 30.0
    assert s.lead_speed_at(5.0 + 1.875) == pytest.approx(30.0 - 8.0 * 1.875)
    assert s.lead_speed_at(10.0) == 0.0
    assert s.lead_speed_at(12.75 + 5.0) == pytest.approx(2.0 * 5.0)
    assert s.lead_speed_at(1e4) == 30.0


def test_ring_is_230_m_with_22_vehicles():
    import sumolib

    s = load_scenario("ring")
    net = sumolib.net.readNet(str(s.folder / "ring.net.xml"))
    assert sum(e.getLength() for e in net.getEdges()) == pytest.approx(230.0)
    (rou,) = s.route_files
    veh = _vehicles(rou)
    assert len(veh) == 22 and s.ego_id in veh
    assert {v["type"] for v in veh.values()} == {"human"}  # ego too: zero controlled as is
    assert all(v["carFollowModel"] == "IDM" for v in veh.values())


def test_highway_has_three_lanes_and_a_ramp():
    import sumolib

    s = load_scenario("highway_merge")
    net = sumolib.net.readNet(str(s.folder / "highway_merge.net.xml"))
    assert net.getEdge("main_in").getLaneNumber() == 3
    assert net.getEdge("main_out").getLaneNumber() == 3
    assert net.getEdge("ramp").getLaneNumber() == 1
    flows = ET.parse(s.route_files[0]).getroot().findall("flow")
    assert flows and all(f.get("probability") for f in flows)


def test_every_sumo_scenario_has_ego_and_baseline_types():
    for s in list_scenarios():
        root = ET.parse(s.route_files[0]).getroot()
        types = {t.get("id"): t.get("carFollowModel") for t in root.iter("vType")}
        assert types.get("ego_acc") == "ACC", s.name
        assert types.get("ego_idm") == "IDM", s.name


def test_unknown_scenario_lists_the_available_ones():
    msg = (
        "unknown scenario 'nope'; available: emergency_brake, highway_merge, paper, platoon, "
        "platoon_brake, ring"
    )
    with pytest.raises(ConfigError, match=re.escape(msg)):
        load_scenario("nope")


def _copy(tmp_path: Path, name: str = "paper") -> Path:
    dst = tmp_path / name
    shutil.copytree(SCENARIO_ROOT / name, dst)
    return dst


def test_unknown_key_names_key_and_file(tmp_path):
    folder = _copy(tmp_path)
    toml = folder / "scenario.toml"
    toml.write_text("speed_limit = 3\n" + toml.read_text())
    with pytest.raises(ConfigError, match=re.escape(f"unknown key 'speed_limit' in {toml}")):
        load_scenario(folder)
    with pytest.raises(ConfigError, match="unknown key 'speed_limit'"):
        list_scenarios(tmp_path)


def test_bad_values_are_rejected(tmp_path):
    folder = _copy(tmp_path)
    toml = folder / "scenario.toml"
    text = toml.read_text()
    toml.write_text(text.replace("tau_d = 1.8", "tau_d = -1.0"))
    with pytest.raises(ConfigError, match=re.escape("tau_d must be > 0, got tau_d=-1.0")):
        load_scenario(folder)
    toml.write_text(text.replace("[initial]", "[initial]\nv_x = 1"))
    with pytest.raises(ConfigError, match=re.escape("unknown key 'initial.v_x'")):
        load_scenario(folder / "scenario.toml")


def test_scenario_for_config():
    s = scenario_for_config(SCENARIO_ROOT / "ring" / "ring.sumocfg")
    assert s is not None and s.name == "ring"


def _strip(xml: str) -> str:
    return re.sub(r"<!--.*?-->", "", xml, flags=re.S).strip()


@pytest.mark.parametrize(
    ("name", "cmd"),
    [
        ("paper", ["bash", "generate.sh"]),
        ("emergency_brake", ["bash", "generate.sh"]),
        ("highway_merge", ["bash", "generate.sh"]),
        ("ring", [sys.executable, "generate.py"]),
        ("platoon", [sys.executable, "generate.py"]),
        ("platoon_brake", [sys.executable, "generate.py"]),
    ],
)
def test_generate_script_reproduces_the_committed_network(tmp_path, name, cmd):
    folder = _copy(tmp_path, name)
    net = folder / f"{name}.net.xml"
    committed = net.read_text()
    net.unlink()
    env = {"PYTHON": sys.executable, "PATH": "/usr/bin:/bin"}
    subprocess.run(cmd, cwd=folder, check=True, capture_output=True, env=env)
    assert _strip(net.read_text()) == _strip(committed)


def test_read_routes_gives_each_vehicle_its_vtype(tmp_path):
    rou = tmp_path / "r.rou.xml"
    rou.write_text(
        '<routes><vType id="car"/><vehicle id="a" type="car" depart="1.5" route="r"/>'
        '<trip id="b" depart="triggered" from="e" to="f"/>'
        '<flow id="w" type="car" begin="0" end="9" number="3" route="r"/></routes>'
    )
    routes = read_routes([rou])
    assert routes.vehicles == {"a": 1.5, "b": None}
    assert routes.vtype_of == {"a": "car", "b": "DEFAULT_VEHTYPE"}  # SUMO's default vType
    assert routes.flows == ["w"] and routes.vtypes == {"car"}
    with pytest.raises(ConfigError, match=re.escape(f"cannot read route file {tmp_path}")):
        read_routes([tmp_path / "missing.rou.xml"])
