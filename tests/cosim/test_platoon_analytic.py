"""N controlled followers in the analytic world (``platoon = N``): runs, logs, inspect, check."""

from __future__ import annotations

import functools
import json

import numpy as np
import pytest
from raw_mcap import by_topic, raw_data

from bas_acc.analysis import check_headway, summarize
from bas_acc.cosim.run import resolve_run_config, run
from bas_acc.log import read_log
from bas_acc.log.scene import VEHICLE_LENGTH

SINE = "sinusoid(mean=15, amp=3, period=20)"
# the per-step topics a run without disturbances writes (it leaves /disturbance out)
STEP_TOPICS = ("/ego/state", "/lead/state", "/acc/gap", "/acc/bas", "/acc/control")


def _run(tmp_path, name, **given):
    cfg = resolve_run_config(world="analytic", **given)
    return run(cfg, out=tmp_path / f"{name}.mcap")


@functools.lru_cache(maxsize=4)
def _raw(path):
    """Every message decoded, by topic (mcap's reader, the official decoders; once per file)."""
    return by_topic(path)


def _speeds(path, topic):
    return np.array([data["v"] for _, data in _raw(path)[topic]])


@pytest.fixture(scope="module")
def paper5(tmp_path_factory):
    """PIDB, a platoon of 5 behind the paper's lead (constant 10 m/s, 150 m ahead)."""
    return _run(tmp_path_factory.mktemp("p5"), "paper5", platoon=5)


def test_pidb_keeps_h_positive_for_every_vehicle_from_the_raw_log(paper5):
    assert paper5.result.reason == "duration" and paper5.result.t_end == pytest.approx(100.0)
    raw = _raw(paper5.path)
    tau = 1.8
    for i in range(1, 6):
        gap = [d for _, d in raw[f"/f{i}/acc/gap"]]
        ego = [d for _, d in raw[f"/f{i}/ego/state"]]
        assert len(gap) == len(ego) == 10001
        D = np.array([g["D"] for g in gap])
        v = np.array([e["v"] for e in ego])
        h = D - tau * v
        assert np.all(h > 0), f"f{i}: min h {h.min()}"
        # the gap is the predecessor's rear bumper minus this front bumper
        x = np.array([e["x"] for e in ego])
        if i == 1:
            ahead = np.array([d["x"] for _, d in raw["/f1/lead/state"]])
        else:
            ahead = np.array([d["x"] for _, d in raw[f"/f{i - 1}/ego/state"]])
            ahead = ahead - VEHICLE_LENGTH
        np.testing.assert_allclose(D, ahead - x, rtol=0, atol=1e-9)
        # every follower starts at the lead's speed, 150 m behind its predecessor
        assert v[0] == 10.0 and D[0] == pytest.approx(150.0)
    # the followers close up to v_d and back: they do move
    assert all(_speeds(paper5.path, f"/f{i}/ego/state").max() > 11.0 for i in range(1, 6))


def test_check_judges_each_vehicle_and_inspect_keys_by_vehicle(paper5):
    log = read_log(paper5.path)
    result = check_headway(log)
    assert result.verdict == "pass" and "vehicles=5" in result.line()
    s = summarize(log)
    assert sorted(s["vehicles"]) == [f"f{i}" for i in range(1, 6)]
    assert s["min_h_m"] == min(v["min_h_m"] for v in s["vehicles"].values()) > 0
    # a constant lead has no disturbance: the string cannot be judged
    assert s["string"]["stable"] is None and "does not vary" in s["string"]["unjudged"]
    assert s["string"]["pairs"][0]["from"] == "lead" and s["string"]["last"] == "f5"


def test_string_amplification_recomputed_with_numpy(tmp_path):
    out = _run(tmp_path, "sine", platoon=4, lead=SINE, initial="15,15,40", duration=60)
    vs = [_speeds(out.path, "/f1/lead/state")]
    vs += [_speeds(out.path, f"/f{i}/ego/state") for i in range(1, 5)]

    def peak(a, b):
        return np.max(np.abs(b - b.mean())) / np.max(np.abs(a - a.mean()))

    def l2(a, b):
        return np.sqrt(np.sum((b - b.mean()) ** 2) / np.sum((a - a.mean()) ** 2))

    string = summarize(read_log(out.path))["string"]
    assert string["amplification_peak"] == pytest.approx(peak(vs[0], vs[-1]), rel=1e-12)
    assert string["amplification_l2"] == pytest.approx(l2(vs[0], vs[-1]), rel=1e-12)
    for k, pair in enumerate(string["pairs"]):
        assert pair["amplification_peak"] == pytest.approx(peak(vs[k], vs[k + 1]), rel=1e-12)
        assert pair["amplification_l2"] == pytest.approx(l2(vs[k], vs[k + 1]), rel=1e-12)
    gains = [g for p in string["pairs"] for g in (p["amplification_peak"], p["amplification_l2"])]
    assert string["stable"] is (max(gains) <= 1 + string["tolerance"])
    # check --string-stable fails it exactly when a pair amplifies
    verdict = check_headway(read_log(out.path), string_stable=True)
    assert (verdict.verdict == "fail") is (not string["stable"])
    if not string["stable"]:
        assert "string unstable" in verdict.line()


def test_a_platoon_of_one_is_the_single_follower_run(tmp_path):
    given = dict(lead=SINE, initial="15,15,40", duration=30)
    one = _run(tmp_path, "one", platoon=1, **given)
    single = _run(tmp_path, "single", **given)
    a, b = raw_data(one.path), raw_data(single.path)
    assert not any(t.startswith("/f") for t in b)  # today's layout: no namespaces
    # neither has a disturbance, so neither writes /disturbance
    assert "/disturbance" not in b and "/f1/disturbance" not in a
    for topic in STEP_TOPICS:  # the same messages, byte for byte, under /f1
        assert a[f"/f1{topic}"] == b[topic], topic
    sa = summarize(read_log(one.path))["vehicles"]["f1"]
    sb = summarize(read_log(single.path))
    for key, value in sa.items():
        assert sb[key] == value, key
    assert one.result.steps == single.result.steps


def test_a_failing_vehicle_is_named(tmp_path):
    out = _run(tmp_path, "mix", platoon=3, controller="pidb,pid,pid",
               lead="brake(v=25, decel=8, at=20)", initial="25,25,60", duration=40)  # fmt: skip
    log = read_log(out.path)
    result = check_headway(log)
    assert result.verdict == "fail"
    per = dict(result.checks)
    assert per["f1"].verdict == "pass"  # PIDB keeps its gap
    failing = [n for n, c in result.checks if c.verdict == "fail"]
    assert failing and all(f"{n}:" in result.line() for n in failing)
    # recomputed: the failing vehicle's own h goes to 0 or below
    for n in failing:
        D = log.topics[f"/{n}/acc/gap"]["D"]
        v = log.topics[f"/{n}/ego/state"]["v"]
        assert np.min(D - 1.8 * v) <= 0
    assert result.message().startswith(f"vehicle {failing[0]}:")
    cfg = json.loads(json.dumps(log.run_config))
    assert cfg["controller"] == "pidb,pid,pid" and cfg["platoon"] == 3


def test_toml_and_batch_axis(tmp_path):
    import pyarrow.parquet as pq

    from bas_acc.batch import parse_batch_spec, run_batch

    text = """
        [base]
        world = "analytic"
        duration = 2.0
        [axes]
        platoon = [1, 3]
    """
    run_batch(parse_batch_spec(text), tmp_path / "b", workers=1)
    rows = {r["platoon"]: r for r in pq.read_table(tmp_path / "b" / "results.parquet").to_pylist()}
    assert {k: r["status"] for k, r in rows.items()} == {1: "ok", 3: "ok"}
    for k, r in rows.items():
        assert summarize(read_log(tmp_path / "b" / r["path"]))["platoon"] == k
        assert r["min_h_m"] > 0


HOSTILE = [
    (["--platoon", "0"], "platoon must be >= 1"),
    (["--platoon", "-1"], "platoon must be >= 1"),
    (["--platoon", "1e9"], "platoon must be <= 1000"),
    (["--platoon", "nan"], "platoon must be an integer"),
    (["--platoon", "2.5"], "platoon must be an integer"),
    (["--platoon", "x"], "platoon must be a number"),
    (["--platoon", "3", "--world", "sumo"], "platoon applies only to world analytic"),
    (["--platoon", "3", "--controller", "pidb,pid"], "one controller per platoon position (3)"),
    (["--controller", "pidb,pid"], "a list of controllers needs a platoon"),
]


@pytest.mark.parametrize(("args", "message"), HOSTILE)
def test_hostile_inputs_are_one_line_exit_2(cli, tmp_path, args, message):
    given = ["run", "--world", "analytic", *args] if "--world" not in args else ["run", *args]
    res = cli(*given, "--duration", "1", "-o", tmp_path / "x.mcap")
    assert res.exit_code == 2, res.output
    lines = res.output.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], res.output
    assert not (tmp_path / "x.mcap").exists()


def _scene_decoder():
    """``decode`` and ``TYPES`` of tests/log/test_scene.py: the official schema's decoder."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).parents[1] / "log" / "test_scene.py"
    spec = importlib.util.spec_from_file_location("_scene_decoder", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.decode, module.TYPES


def test_scene_shows_every_vehicle(paper5):
    decode, types = _scene_decoder()
    raw = _raw(paper5.path)
    log_time, data = raw_data(paper5.path)["/scene"][-1]
    update = decode(types, ".foxglove.SceneUpdate", data)
    entities = {e["id"]: e for e in update["entities"]}
    names = [f"f{i}" for i in range(1, 6)]
    assert set(entities) == {"lead", *names, *(f"{n}/safe_zone" for n in names)}
    # each follower's box ends at its logged front bumper at that time
    for n in names:
        ego = [d for t, d in raw[f"/{n}/ego/state"] if t == log_time][0]
        (cube,) = entities[n]["cubes"]
        front = cube["pose"]["position"]["x"] + 0.5 * cube["size"]["x"]
        assert front == pytest.approx(ego["x"], abs=1e-9)
        (zone,) = entities[f"{n}/safe_zone"]["cubes"]
        assert zone["size"]["x"] == pytest.approx(1.8 * ego["v"])


def test_check_string_stable_exit_codes(cli, tmp_path, paper5):
    sine = _run(tmp_path, "sine1", lead=SINE, initial="15,15,40", duration=30)  # one follower
    string = summarize(read_log(sine.path)).get("string")
    assert string is None  # today's single-follower summary has no string key
    plain = cli("check", sine.path)
    assert plain.exit_code == 0 and plain.output.startswith("PASS")
    res = cli("check", "--string-stable", sine.path)
    from bas_acc.analysis.platoon_log import string_summary

    expected = string_summary(read_log(sine.path))
    assert expected["last"] == "ego" and expected["stable"] is not None
    assert res.exit_code == (0 if expected["stable"] else 1), res.output
    # the paper's constant lead: nothing to amplify, so --string-stable cannot certify it
    res = cli("check", "--string-stable", paper5.path)
    assert res.exit_code == 2 and res.output.startswith("UNJUDGED"), res.output
    assert "does not vary" in res.output


def test_export_reads_a_platoon_log_through_the_app(cli, tmp_path, paper5):
    """plot and export read platoon logs (tests/analysis/test_*_platoon.py); here the app's."""
    out = tmp_path / "x.csv"
    res = cli("export", paper5.path, "-o", out, "--vehicle", "f5")
    assert res.exit_code == 0, res.output
    assert len(out.read_text().splitlines()) == 1 + 10001  # header, one row per step of f5
