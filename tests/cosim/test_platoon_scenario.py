"""The platoon scenarios: files, scripted lead, runs with 0 and 1 controlled vehicles."""

import filecmp
import math
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from bas_acc.analysis import summarize
from bas_acc.analysis.traffic import speed_std
from bas_acc.cosim.run import resolve_run_config, run
from bas_acc.cosim.scenarios import SCENARIO_ROOT, load_scenario
from bas_acc.errors import ConfigError
from bas_acc.log import read_log

NAMES = ("platoon", "platoon_brake")
FOLLOWERS = [f"f{k}" for k in range(1, 9)]


def sine(t: float) -> float:
    """The sinusoidal lead as ``platoon/scenario.toml`` states it."""
    return 30.0 if t < 20.0 else 30.0 + 2.0 * math.sin(2 * math.pi * (t - 20.0) / 10.0)


@pytest.mark.parametrize("name", NAMES)
def test_lead_and_eight_followers_60_m_apart(name):
    s = load_scenario(name)
    assert (s.ego_id, s.lead_id, s.tau_d, s.v_desired) == ("f1", "lead", 1.8, 30.0)
    root = ET.parse(s.route_files[0]).getroot()
    types = {t.get("id"): t.attrib for t in root.iter("vType")}
    veh = {v.get("id"): {**types[v.get("type")], **v.attrib} for v in root.iter("vehicle")}
    assert sorted(veh) == sorted(["lead", *FOLLOWERS])
    order = ["lead", *FOLLOWERS]  # front to back
    for ahead, behind in zip(order, order[1:], strict=False):
        a, b = veh[ahead], veh[behind]
        gap = float(a["departPos"]) - float(a["length"]) - float(b["departPos"])
        assert gap == pytest.approx(60.0)
        assert 60.0 - s.tau_d * float(b["departSpeed"]) > 0  # every pair starts safe
    assert {veh[f]["carFollowModel"] for f in FOLLOWERS} == {"ACC"}
    assert all(float(v["departSpeed"]) == 30.0 for v in veh.values())


def test_both_folders_carry_the_same_generator():
    a, b = (SCENARIO_ROOT / n / "generate.py" for n in NAMES)
    assert filecmp.cmp(a, b, shallow=False)


def test_sinusoidal_lead_profile():
    s = load_scenario("platoon")
    for t in (0.0, 10.0, 20.0, 22.5, 25.0, 27.5, 100.3, 299.9):
        assert s.lead_speed_at(t) == pytest.approx(sine(t), abs=1e-9)
    # between samples: linear interpolation of a sine sampled every 0.1 s errs at most
    # amp·ω²·step²/8 = 2·(2π/10)²·0.01/8 ≈ 1.0e-3 m/s
    ts = np.arange(20.0, 300.0, 0.0137)
    err = max(abs(s.lead_speed_at(t) - sine(t)) for t in ts)
    assert 1e-5 < err < 1.0e-3
    assert s.lead_speed_at(1e4) == s.lead_profile[-1][1]  # held after the end


def test_braking_lead_profile():
    s = load_scenario("platoon_brake")
    assert s.lead_speed_at(20.0) == 30.0
    assert (s.lead_speed_at(20.0) - s.lead_speed_at(22.5)) / 2.5 == pytest.approx(6.0)
    assert s.lead_speed_at(30.0) == 15.0
    assert (s.lead_speed_at(42.5) - s.lead_speed_at(32.5)) / 10.0 == pytest.approx(1.5)
    assert s.lead_speed_at(100.0) == 30.0


def test_bad_lead_sine_is_refused(tmp_path):
    import shutil

    folder = tmp_path / "platoon"
    shutil.copytree(SCENARIO_ROOT / "platoon", folder)
    toml = folder / "scenario.toml"
    text = toml.read_text()
    toml.write_text(text.replace("amp = 2.0", "amp = 40.0"))
    with pytest.raises(ConfigError, match="lead_sine needs .* 0 <= amp <= mean"):
        load_scenario(folder)
    toml.write_text(text.replace("start = 20.0", "start = 20.0, phase = 1"))
    with pytest.raises(ConfigError, match="unknown key 'lead_sine.phase'"):
        load_scenario(folder)
    toml.write_text(text.replace("lead_sine", "lead_speed = 3.0\nlead_sine"))
    with pytest.raises(ConfigError, match="give one of lead_speed, lead_profile, lead_sine"):
        load_scenario(folder)


def test_zero_controlled_vehicles_the_string_follows_the_scripted_lead():
    """All 9 in SUMO; the lead set from the profile every step as SumoWorld does."""
    libsumo = pytest.importorskip("libsumo")
    s = load_scenario("platoon")
    dt = 0.1
    libsumo.start(["sumo", "-c", str(s.sumocfg), "--step-length", str(dt),
                   "--step-method.ballistic", "true", "--no-step-log", "true",
                   "--no-warnings", "true", "--collision.action", "warn"])  # fmt: skip
    try:
        libsumo.simulationStep()
        veh = libsumo.vehicle
        assert sorted(veh.getIDList()) == sorted(["lead", *FOLLOWERS])
        veh.setSpeedMode("lead", 0)
        order = ["lead", *FOLLOWERS]
        rows, collisions = [], 0
        for _ in range(int(120 / dt)):
            t_next = libsumo.simulation.getTime() + dt
            veh.setSpeed("lead", s.lead_speed_at(t_next))
            libsumo.simulationStep()
            collisions += libsumo.simulation.getCollidingVehiclesNumber()
            rows.append([veh.getSpeed(v) for v in order])
            assert veh.getSpeed("lead") == pytest.approx(s.lead_speed_at(t_next), abs=1e-9)
            leader = veh.getLeader("f1", 500.0)
            assert leader[0] == "lead"
    finally:
        libsumo.close()
    v = np.array(rows)
    assert collisions == 0
    late = v[600:]  # after t = 60 s: the oscillation has reached the whole string
    assert late[:, 0].max() - late[:, 0].min() == pytest.approx(4.0, abs=0.01)  # the lead's ±2
    swing = late.max(axis=0) - late.min(axis=0)
    assert (swing[1:] > 0.1).all()  # every follower oscillates too
    # SUMO's ACC (τ = 1.8 s) damps this 0.1-Hz oscillation along the string (measured:
    # 2.8 m/s peak to peak at f1 down to 0.4 m/s at f8): string stable here
    assert (np.diff(swing) < 0).all()
    assert speed_std(late) > 0.2


@pytest.mark.parametrize("name", NAMES)
def test_run_with_f1_controlled_follows_the_scripted_lead(tmp_path, name):
    cfg = resolve_run_config(world="sumo", scenario=name, duration=40.0)
    assert (cfg.ego, cfg.controller) == ("f1", "pidb")
    log = read_log(run(cfg, out=tmp_path / "run.mcap").path)
    summary = summarize(log)
    assert summary["collisions"] == 0 and summary["violations"]["count"] == 0
    assert summary["min_h_m"] > 0
    lead = log.topic("/lead/state")
    assert set(lead["id"]) == {"lead"}
    scenario = load_scenario(name)
    # log time starts at ego's insertion, one dt after SUMO's clock (cosim/sumo/world.py)
    expected = [scenario.lead_speed_at(t + cfg.dt) for t in lead["t"]]
    np.testing.assert_allclose(lead["v"], expected, atol=1e-9)
