"""Several controlled vehicles in one SUMO run (``ego`` a list, ``penetration``): real libsumo.

Every figure is read back from the raw MCAP messages with mcap's own reader and judged
against an invariant (h > 0, the gap SUMO measures against the positions it reports),
not against the loop's own numbers.
"""

from __future__ import annotations

import functools
import json
import re

import numpy as np
import pytest
from mcap.reader import make_reader
from raw_mcap import decoder

from bas_acc.analysis import check_headway, summarize
from bas_acc.cosim.run import resolve_run_config, run
from bas_acc.log import read_log

FOLLOWERS = [f"f{i}" for i in range(1, 9)]
LENGTH = 5.0  # [m] every vehicle of the platoon scenarios (platoon.rou.xml)


def _run(path, **given):
    return run(resolve_run_config(world="sumo", **given), out=path)


class _Topics(dict):
    """Topic -> its messages, each decoded on first use (json, or protobuf: raw_mcap)."""

    def __init__(self, data, decoders):
        super().__init__()
        self._data = data
        self._decoders = decoders

    def __missing__(self, topic):
        value = self[topic] = list(map(self._decoders[topic], self._data[topic]))
        return value

    def __iter__(self):
        return iter(self._data)

    def __contains__(self, topic):
        return topic in self._data

    def items(self):
        return ((t, self[t]) for t in self._data)


@functools.lru_cache(maxsize=8)
def _raw(path):
    """Every message by topic, decoded when asked for; the run metadata (mcap's reader)."""
    data: dict[str, list[bytes]] = {}
    with open(path, "rb") as f:
        reader = make_reader(f)
        decoders = {}
        for schema, channel, message in reader.iter_messages():
            if channel.topic.endswith("/scene"):
                continue
            if channel.topic not in decoders:
                decoders[channel.topic] = decoder(channel.message_encoding, schema)
            data.setdefault(channel.topic, []).append(message.data)
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
    return _Topics(data, decoders), json.loads(meta["run"]["config"])


def _h(topics, name, tau):
    D = np.array([m["D"] for m in topics[f"/{name}/acc/gap"]])
    v = np.array([m["v"] for m in topics[f"/{name}/ego/state"]])
    return D - tau * v


@pytest.fixture(scope="module")
def brake8(tmp_path_factory):
    """PIDB K2 on all 8 followers of ``platoon_brake``, through the braking and back (60 s)."""
    path = tmp_path_factory.mktemp("brake8") / "brake8.mcap"
    return _run(path, scenario="platoon_brake", ego="all", gains="K2", duration=60)


def test_pidb_keeps_h_positive_for_all_eight_in_platoon_brake(brake8):
    assert brake8.result.reason == "duration"
    topics, config = _raw(brake8.path)
    assert config["ego"] == FOLLOWERS and config["vehicles"] == FOLLOWERS
    assert not any(t.startswith("/ego/") for t in topics)  # no single-follower messages
    lead_v = np.array([m["v"] for m in topics["/f1/lead/state"]])
    assert lead_v.min() == pytest.approx(15.0, abs=0.05)  # the lead did brake to 15 m/s
    for i, name in enumerate(FOLLOWERS):
        h = _h(topics, name, config["tau_d"])
        assert len(h) == 6001
        assert np.all(h > 0), f"{name}: min h {h.min()}"
        # each follows its predecessor, and SUMO's gap is the positions' difference
        leads = topics[f"/{name}/lead/state"]
        ahead = "lead" if i == 0 else FOLLOWERS[i - 1]
        assert {m["id"] for m in leads} == {ahead}
        if i:
            x_ahead = np.array([m["x"] for m in topics[f"/{ahead}/ego/state"]])
            x = np.array([m["x"] for m in topics[f"/{name}/ego/state"]])
            D = np.array([m["D"] for m in topics[f"/{name}/acc/gap"]])
            np.testing.assert_allclose(D, x_ahead - LENGTH - x, atol=1e-6)
        speeds = np.array([m["v"] for m in topics[f"/{name}/ego/state"]])
        assert speeds.min() < 25.0  # every one of them braked
    assert not [e for e in topics["/events"] if e["kind"] == "collision"]


def test_inspect_and_check_judge_each_sumo_vehicle(brake8):
    log = read_log(brake8.path)
    s = summarize(log)
    assert list(s["vehicles"]) == FOLLOWERS and s["platoon"] == 8
    topics, config = _raw(brake8.path)
    for name in FOLLOWERS:
        assert s["vehicles"][name]["min_h_m"] == pytest.approx(
            _h(topics, name, config["tau_d"]).min(), abs=1e-9
        )
    result = check_headway(log)
    assert result.verdict == "pass" and "vehicles=8" in result.line()


def test_a_collision_is_read_from_sumo_and_names_its_vehicle(tmp_path):
    out = _run(tmp_path / "pid.mcap", scenario="platoon_brake", ego="f1,f2,f3",
               controller="pidb,pid,pid", duration=35)  # fmt: skip
    assert out.result.reason == "collision"
    topics, config = _raw(out.path)
    (hit,) = [e for e in topics["/events"] if e["kind"] == "collision"]
    d = hit["detail"]
    assert d["vehicle"] == d["collider"] and d["collider"] in ("f2", "f3")
    assert d["victim"] == FOLLOWERS[FOLLOWERS.index(d["collider"]) - 1]
    # the collider's own logged gap closed to (about) nothing: SUMO's bumpers touched
    D = np.array([m["D"] for m in topics[f"/{d['collider']}/acc/gap"]])
    assert D[-1] < 1.0 and D.max() > 50.0
    # PIDB on f1 kept its headway
    assert np.all(_h(topics, "f1", config["tau_d"]) > 0)
    assert check_headway(read_log(out.path)).verdict == "fail"


CACC = "sumo-cacc"


@pytest.mark.parametrize("controller", ["sumo-acc", CACC])
def test_sumo_models_drive_a_string_logged_with_the_same_topics(tmp_path, controller):
    out = _run(tmp_path / "model.mcap", scenario="platoon_brake", ego="f1,f2,f3",
               controller=controller, duration=30)  # fmt: skip
    assert out.result.reason == "duration"
    topics, config = _raw(out.path)
    assert config["vehicle_controllers"] == {n: controller for n in ("f1", "f2", "f3")}
    for k, name in enumerate(("f1", "f2", "f3")):
        for topic in ("ego/state", "lead/state", "acc/gap", "acc/bas", "acc/control"):
            assert len(topics[f"/{name}/{topic}"]) == 3001
        v = np.array([m["v"] for m in topics[f"/{name}/ego/state"]])
        assert v.min() < 25.0  # SUMO's model brakes behind the braking lead
        if k:  # SUMO's own gap is the positions' difference
            x_ahead = np.array([m["x"] for m in topics[f"/f{k}/ego/state"]])
            x = np.array([m["x"] for m in topics[f"/{name}/ego/state"]])
            D = np.array([m["D"] for m in topics[f"/{name}/acc/gap"]])
            np.testing.assert_allclose(D, x_ahead - LENGTH - x, atol=1e-6)
    if controller == "sumo-acc":  # SUMO's ACC keeps τ = 1.8 s here; its CACC does not
        assert all(np.all(_h(topics, n, config["tau_d"]) > 0) for n in ("f1", "f2", "f3"))


def test_controller_by_vtype_and_a_list_mix_per_vehicle(tmp_path):
    out = _run(tmp_path / "mix.mcap", scenario="ring", ego="ego,v05,v11",
               controller="pidb", controller_by_vtype={"human": "idm"}, duration=5)  # fmt: skip
    _, config = _raw(out.path)
    assert config["vehicle_controllers"] == {"ego": "idm", "v05": "idm", "v11": "idm"}
    assert config["vehicle_vtypes"] == {"ego": "human", "v05": "human", "v11": "human"}


@pytest.fixture(scope="module")
def ring2(tmp_path_factory):
    """Two PIDB vehicles among the ring's 22, chosen by the seed."""
    path = tmp_path_factory.mktemp("ring2") / "ring2.mcap"
    return _run(path, scenario="ring", penetration_count=2, seed=7, duration=60)


def test_ring_with_two_pidb_keeps_h_positive(ring2):
    topics, config = _raw(ring2.path)
    chosen = config["vehicles"]
    assert len(chosen) == 2 and config["penetration_count"] == 2
    ring_ids = {"ego", *(f"v{i:02d}" for i in range(1, 22))}
    assert set(chosen) <= ring_ids
    for name in chosen:
        h = _h(topics, name, config["tau_d"])
        assert len(h) == 6001 and np.all(h > 0), f"{name}: min h {h.min()}"
        # on the ring every vehicle always has one ahead
        assert all(m["id"] in ring_ids - {name} for m in topics[f"/{name}/lead/state"])
    # the same seed chooses the same vehicles; a fraction of 2/22 is the same count
    again = resolve_run_config(world="sumo", scenario="ring", penetration=2 / 22, seed=7)
    from bas_acc.cosim.sumo import controlled_vehicles

    assert list(controlled_vehicles(again.world_options, again.seed)) == chosen


def test_zero_controlled_vehicles_steps_the_traffic_and_logs_the_end(tmp_path):
    out = _run(tmp_path / "zero.mcap", scenario="ring", penetration=0.0, duration=5)
    assert out.result.reason == "duration" and out.result.steps == 500
    topics, config = _raw(out.path)
    assert config["vehicles"] == []
    (end,) = [e for e in topics["/events"] if e["kind"] == "end"]
    assert end["detail"] == {"reason": "duration", "steps": 500, "vehicles": 0}
    # the traffic alone: every one of the ring's 22 cars at 10 Hz, for the traffic metrics
    traffic = topics["/traffic"]
    assert len(traffic) == 51 and all(len(m["ids"]) == 22 for m in traffic)
    assert summarize(read_log(out.path))["traffic"]["vehicles"] == 22


def test_a_single_ego_keeps_the_single_layout(tmp_path):
    out = _run(tmp_path / "one.mcap", scenario="platoon", ego="f3", duration=1)
    topics, config = _raw(out.path)
    assert config["ego"] == "f3" and "vehicles" not in config
    assert len(topics["/ego/state"]) == 101 and not any(t.startswith("/f") for t in topics)


HOSTILE = [
    (
        ["--scenario", "ring", "--ego", "ego,v99"],
        "ego 'v99' is not a vehicle of ring.sumocfg (vehicles: ego, v01, v02",
    ),
    (["--scenario", "ring", "--ego", "v01,v02,v01"], "ego lists 'v01' twice"),
    (["--scenario", "platoon", "--ego", "f1,lead"], "not the scenario's scripted lead, got 'lead'"),
    (["--scenario", "platoon", "--ego", "f1,"], "ego list must name a vehicle in every place"),
    (
        ["--scenario", "platoon", "--ego", "f1,f2", "--controller", "pidb,pid,idm"],
        "one controller per platoon position (2)",
    ),
    (["--scenario", "ring", "--penetration", "1.5"], "penetration must be <= 1"),
    (["--scenario", "ring", "--penetration", "nan"], "penetration must be a finite number"),
    (["--scenario", "ring", "--penetration", "x"], "penetration must be a number"),
    (
        ["--scenario", "ring", "--penetration-count", "23"],
        "penetration_count must be at most the 22 vehicles",
    ),
    (["--scenario", "ring", "--penetration-count", "-1"], "penetration_count must be >= 0"),
    (["--scenario", "ring", "--penetration-count", "2.5"], "penetration_count must be an integer"),
    (
        ["--scenario", "ring", "--ego", "ego,v01", "--penetration", "0.5"],
        "give one of ego (a list), penetration, penetration_count",
    ),
    (
        ["--scenario", "ring", "--ego", "ego,v01", "--controller-by-vtype", "car=idm"],
        "controller_by_vtype names vType 'car', not a vType of ring.sumocfg",
    ),
    (
        ["--scenario", "ring", "--ego", "ego,v01", "--controller-by-vtype", "human"],
        "controller_by_vtype must be VTYPE=CONTROLLER",
    ),
    (
        ["--scenario", "ring", "--controller-by-vtype", "human=idm"],
        "controller_by_vtype needs several controlled vehicles",
    ),
    (["--scenario", "ring", "--ego", "ego,v01", "--controller-by-vtype", "human=nope"], "nope"),
    (
        [
            "--scenario",
            "ring",
            "--ego",
            "ego,v01",
            "--controller-by-vtype",
            "human=sumo-cacc",
        ],
        "SUMO's model CACC needs vType 'ego_cacc'",
    ),
    (
        [
            "--scenario",
            "platoon",
            "--ego",
            "f1,f2",
            "--disturbance",
            "actuator:uniform(amp=1*M*g, hold=0.1)",
        ],
        "disturbances are not yet supported with several",
    ),
    (
        ["--scenario", "ring", "--penetration-count", "1", "--live"],
        "--live does not stream several controlled vehicles yet, got 1",
    ),
    (
        ["--scenario", "ring", "--penetration-count", "1", "--log-rate", "10"],
        "log_rate is not yet supported with several controlled vehicles (1)",
    ),
]


@pytest.mark.parametrize(("args", "message"), HOSTILE)
def test_hostile_inputs_are_one_line_exit_2(cli, tmp_path, args, message):
    res = cli("run", "--world", "sumo", *args, "--duration", "1", "-o", tmp_path / "x.mcap")
    assert res.exit_code == 2, res.output
    lines = res.output.strip().splitlines()
    assert len(lines) == 1 and re.search(re.escape(message), lines[0]), res.output
    assert not (tmp_path / "x.mcap").exists()


def test_a_vehicle_that_arrives_ends_only_its_own_stream(tmp_path):
    import shutil

    from bas_acc.cosim.scenarios import SCENARIO_ROOT

    folder = tmp_path / "platoon_brake"
    shutil.copytree(SCENARIO_ROOT / "platoon_brake", folder)
    routes = folder / "platoon_brake.rou.xml"
    text = routes.read_text()
    routes.write_text(text.replace('id="f1" type="follower_acc"',
                                   'id="f1" type="follower_acc" arrivalPos="700"'))  # fmt: skip
    out = _run(tmp_path / "arrive.mcap", sumo_config=str(folder / "platoon_brake.sumocfg"),
               ego="f1,f2", duration=20)  # fmt: skip
    assert out.result.reason == "duration"
    topics, _ = _raw(out.path)
    f1 = topics["/f1/ego/state"]
    assert 100 < len(f1) < 2001 and f1[-1]["x"] <= 700.0 + 1.0  # it left at its arrivalPos
    (gone,) = [e for e in topics["/events"] if e["kind"] == "warning" and "vehicle" in e["detail"]]
    assert gone["detail"]["vehicle"] == "f1" and gone["detail"]["reason"] == "ego_arrived"
    assert len(topics["/f2/ego/state"]) == 2001  # f2 drove on to the end
    (change,) = [e for e in topics["/events"] if e["kind"] == "lead_changed"]
    assert change["detail"]["vehicle"] == "f2" and change["detail"]["new_id"] == "lead"
    assert {m["id"] for m in topics["/f2/lead/state"]} == {"f1", "lead"}


def test_the_ring_penetration_batch_example_sweeps_0_1_2_5_11_of_22():
    from importlib.resources import files

    from bas_acc.batch import parse_batch_spec

    spec = parse_batch_spec(files("bas_acc.batch").joinpath("ring_penetration.toml").read_text())
    counts = sorted({r.params["penetration_count"] for r in spec.runs})
    assert counts == [0, 1, 2, 5, 11] and len(spec.runs) == 15


@pytest.mark.parametrize("ego", ['["f1", "f2", "f3"]', '"f1,f2,f3"', '"f1, f2 ,f3"'])
def test_a_toml_lists_the_egos_and_a_controller_per_vtype(tmp_path, ego):
    from bas_acc.config import load_run_toml

    path = tmp_path / "run.toml"
    path.write_text(f'world = "sumo"\nscenario = "platoon"\nego = {ego}\n'
                    'controller_by_vtype = {follower_acc = "idm"}\n')  # fmt: skip
    cfg = resolve_run_config(**load_run_toml(path))
    assert cfg.ego == ("f1", "f2", "f3") and cfg.controlled_count == 3
    assert cfg.world_option("controller_by_vtype") == {"follower_acc": "idm"}
    assert cfg.to_dict()["ego"] == ["f1", "f2", "f3"]
    # the logged configuration resolves to the same run
    again = resolve_run_config(**cfg.to_dict())
    assert again.ego == cfg.ego and again.to_dict() == cfg.to_dict()
