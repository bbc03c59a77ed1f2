"""A run's summary, kept as it ran (StepColumns), equals ``inspect --json`` of its log.

Real runs in every world and bundled scenario (real libsumo, highway-env), with a
collision, cut-ins (``lead_changed``) and disturbances; the log is read back by the
real reader in ``inspect``. Plus the no-log summary and the overflow fallback.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from bas_acc.analysis import summarize
from bas_acc.config import resolve_run_config
from bas_acc.cosim.run import run
from bas_acc.log import read_log

# (name, CLI arguments): every world, every bundled scenario, short runs
CASES = [
    ("analytic-paper", ["--world", "analytic", "--scenario", "paper", "--duration", "20"]),
    (
        "analytic-brake-disturbed",
        [
            "--world", "analytic", "--lead", "brake(v=30, decel=8)", "--duration", "20",
            "--disturbance", "actuator:uniform(amp=10*M*g, hold=0.01)",
            "--disturbance", "sensor_D:gauss(sigma=0.5, clip=1.5)+bias(value=0.2)", "--seed", "3",
        ],
    ),
    ("sumo-paper", ["--world", "sumo", "--scenario", "paper", "--duration", "20"]),
    (
        "sumo-emergency_brake-pid",  # a collision
        ["--world", "sumo", "--scenario", "emergency_brake", "--controller", "pid",
         "--duration", "30"],
    ),
    ("sumo-highway_merge", ["--world", "sumo", "--scenario", "highway_merge", "--duration", "30"]),
    ("sumo-ring", ["--world", "sumo", "--scenario", "ring", "--duration", "20"]),
    ("sumo-platoon", ["--world", "sumo", "--scenario", "platoon", "--duration", "25"]),
    (
        "sumo-platoon_brake-disturbed",
        ["--world", "sumo", "--scenario", "platoon_brake", "--duration", "30",
         "--disturbance", "actuator:uniform(amp=1*M*g, hold=0.1)", "--seed", "2"],
    ),
    ("highway", ["--world", "highway", "--duration", "20", "--seed", "4"]),
]  # fmt: skip

INSPECT_ONLY = {"verdict", "unjudgeable_reasons", "warnings", "headway"}


def _same(a: Any, b: Any, where: str = "") -> list[str]:
    """Where ``a`` and ``b`` differ: key by key, recursively, floats to 1e-12."""
    if isinstance(a, dict) and isinstance(b, dict):
        out = [f"{where}: keys {sorted(set(a) ^ set(b))}"] if set(a) != set(b) else []
        for k in set(a) & set(b):
            out += _same(a[k], b[k], f"{where}.{k}")
        return out
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return [f"{where}: {len(a)} items, then {len(b)}"]
        return [
            d
            for i, (x, y) in enumerate(zip(a, b, strict=True))
            for d in _same(x, y, f"{where}[{i}]")
        ]
    if isinstance(a, (int, float)) and isinstance(b, (int, float)) and not isinstance(a, bool):
        if isinstance(b, bool) or not math.isclose(a, b, rel_tol=1e-12, abs_tol=1e-12):
            return [f"{where}: {a!r} != {b!r}"]
        return []
    return [] if a == b and type(a) is type(b) else [f"{where}: {a!r} != {b!r}"]


def _json(cli: Any, args: list[str]) -> dict[str, Any]:
    res = cli(*args)
    assert res.exit_code == 0, res.output
    return json.loads(res.stdout)


@pytest.mark.parametrize("args", [a for _, a in CASES], ids=[n for n, _ in CASES])
def test_run_summary_equals_inspect_of_its_log(cli: Any, tmp_path: Path, args: list[str]) -> None:
    log = tmp_path / "run.mcap"
    ran = _json(cli, ["run", *args, "-o", str(log), "--json"])
    inspected = _json(cli, ["inspect", str(log), "--json"])
    assert ran.pop("wall_s") >= 0
    assert set(ran) <= set(inspected), sorted(set(ran) - set(inspected))
    extra = set(inspected) - set(ran)
    assert extra <= INSPECT_ONLY, sorted(extra - INSPECT_ONLY)
    assert _same(ran, {k: inspected[k] for k in ran}) == []
    assert ran["topics"]["/ego/state"] > 0 and ran["duration_s"] > 0


def test_cases_cover_collision_cut_in_and_disturbance(cli: Any, tmp_path: Path) -> None:
    """The cases above include what the issue names (checked on the logs of two of them)."""
    kinds: set[str] = set()
    for name, args in CASES:
        if name in ("sumo-emergency_brake-pid", "highway", "sumo-highway_merge"):
            out = tmp_path / f"{name}.mcap"
            _json(cli, ["run", *args, "-o", str(out), "--json"])
            kinds |= {e["kind"] for e in read_log(out).events}
    assert {"collision", "lead_changed"} <= kinds
    assert any("--disturbance" in a for _, a in CASES)


def test_no_record_prints_the_full_summary(cli: Any, tmp_path: Path) -> None:
    """``--no-record`` gives the same summary as a logged run of the same seed (no file)."""
    args = ["run", "--world", "analytic", "--scenario", "paper", "--duration", "10", "--json"]
    logged = _json(cli, [*args, "-o", str(tmp_path / "a.mcap")])
    unlogged = _json(cli, [*args, "--no-record", "-o", str(tmp_path / "b.mcap")])
    assert not (tmp_path / "b.mcap").exists()
    assert unlogged.pop("path") is None and logged.pop("path") == str(tmp_path / "a.mcap")
    logged.pop("wall_s"), unlogged.pop("wall_s")
    logged["config"].pop("out"), unlogged["config"].pop("out")
    logged["config"].pop("record"), unlogged["config"].pop("record")
    assert _same(logged, unlogged) == []
    assert unlogged["min_h_m"] is not None and unlogged["iso15622"] is not None


def test_overflow_falls_back_to_reading_the_log(tmp_path: Path, monkeypatch: Any) -> None:
    """Past MAX_STEPS the columns are dropped and the summary is read back from the log."""
    import bas_acc.log.columns as columns

    cfg = resolve_run_config(world="analytic", scenario="paper", duration=5.0)
    full = run(cfg, out=tmp_path / "full.mcap")
    monkeypatch.setattr(columns, "MAX_STEPS", 100)
    small = run(cfg, out=tmp_path / "small.mcap")
    assert small.columns.log() is None and small.columns.overflowed
    assert not full.columns.overflowed
    back = summarize(small.summary_log())  # read from small.mcap
    assert _same(summarize(full.summary_log()), back) == []
    assert _same(back, summarize(read_log(full.path))) == []


# -- --log-rate: the per-step topics decimated, events and metrics not -----------------------

RUN = ["run", "--world", "analytic", "--scenario", "paper", "--json"]


def test_log_rate_decimates_the_per_step_topics_only(cli: Any, tmp_path: Path) -> None:
    # 10.05 s at dt = 0.01: steps 0..1005; every 10th (0, 10, ..., 1000) and the last (1005);
    # with a disturbance, so that /disturbance is written (a run without one leaves it out)
    given = [*RUN, "--duration", "10.05", "--disturbance", "actuator:uniform(amp=1*M*g, hold=0.1)"]
    full = _json(cli, [*given, "--seed", "2", "-o", str(tmp_path / "full.mcap")])
    ran = _json(cli, [*given, "--seed", "2", "--log-rate", "10", "-o", str(tmp_path / "d.mcap")])
    log, ref = read_log(tmp_path / "d.mcap"), read_log(tmp_path / "full.mcap")
    assert ref.counts["/ego/state"] == ref.counts["/disturbance"] == 1006
    assert np.any(log.topic("/disturbance")["actuator"] != 0)
    for topic in ("/ego/state", "/acc/bas", "/acc/control", "/disturbance", "/acc/gap"):
        assert log.counts[topic] == 102, topic
    t = log.topic("/ego/state")["t"]
    assert list(np.round(np.diff(t), 9)) == [0.1] * 100 + [0.05]
    assert t[-1] == ref.topic("/ego/state")["t"][-1]  # the final state is in the log
    assert log.events == ref.events  # events are never decimated
    assert log.run_config["log_decimation"] == {"rate_hz": 10.0, "every_steps": 10}
    # the run's metrics are at full rate: those of the undecimated run
    for key in ("min_h_m", "min_time_headway_s", "max_abs_z", "rms_jerk_mps3", "min_ttc_s"):
        assert ran[key] == full[key], key
    inspected = _json(cli, ["inspect", str(tmp_path / "d.mcap"), "--json"])
    assert any("decimated log" in w and "10 Hz" in w for w in inspected["warnings"])
    assert inspected["verdict"] == "pass", inspected["unjudgeable_reasons"]
    assert inspected["rms_jerk_mps3"] != full["rms_jerk_mps3"]  # recomputed at 10 Hz


@pytest.mark.parametrize(
    ("value", "expected"),
    [
        ("0", "log_rate must be in (0, 100] Hz"),
        ("-5", "log_rate must be in (0, 100] Hz"),
        ("200", "log_rate must be in (0, 100] Hz"),
        ("nan", "log_rate must be a finite number"),
        ("inf", "log_rate must be a finite number"),
        ("30", "log_rate must divide the control rate 1/dt = 100 Hz"),
    ],
)
def test_bad_log_rate_is_one_line_exit_2(
    cli: Any, tmp_path: Path, value: str, expected: str
) -> None:
    out = tmp_path / "x.mcap"
    res = cli(*RUN, "--duration", "1", f"--log-rate={value}", "-o", out)
    assert res.exit_code == 2, res.output
    assert expected in res.output and "Traceback" not in res.output
    assert not out.exists()


def test_log_rate_from_a_toml_and_a_batch(cli: Any, tmp_path: Path) -> None:
    toml = tmp_path / "run.toml"
    toml.write_text('world = "analytic"\nduration = 2.0\nlog_rate = 20\n')
    _json(cli, ["run", "--config", str(toml), "-o", str(tmp_path / "t.mcap"), "--json"])
    assert read_log(tmp_path / "t.mcap").counts["/ego/state"] == 41  # 0, 5, ..., 200
    spec = tmp_path / "b.toml"
    spec.write_text(
        '[batch]\nname = "lr"\n[base]\nworld = "analytic"\nduration = 2.0\nlog_rate = 20\n'
        "[axes]\nseed = [1, 2]\n"
    )
    res = cli("batch", spec, "--workers", "1", "-o", tmp_path / "b")
    assert res.exit_code == 0, res.output
    logs = sorted((tmp_path / "b" / "runs").glob("*.mcap"))
    assert len(logs) == 2 and all(read_log(p).counts["/ego/state"] == 41 for p in logs)


# -- the recorder's step code keeps the columns (no layer between loop and recorder) --------


def test_recorder_columns_equal_the_log_read_back(tmp_path: Path) -> None:
    """Records with gaps, leads coming and going, None and inf: columns == read_log's arrays."""
    from bas_acc.log import Recorder
    from bas_acc.log.columns import BLOCK, StepColumns
    from bas_acc.log.topics import StepRecord

    columns = StepColumns({"tau_d": 1.8})
    path = tmp_path / "c.mcap"
    rng = np.random.default_rng(5)
    with Recorder(path, {"tau_d": 1.8}, columns=columns) as rec:
        for i in range(BLOCK + 350):  # more than a block, several chunk flushes
            t = i * 0.01
            lead = i % 97 > 20
            D = float(rng.uniform(5, 50)) if i % 13 else None
            z = None if i % 5 == 0 else (math.inf if i == 7 else float(rng.normal()))
            rec.record(StepRecord(
                t, float(i), float(rng.uniform(0, 30)), float(rng.normal()), 1.0,
                "L" if lead else None, 3.0 if lead else None,
                (None if i % 11 == 0 else float(rng.uniform(0, 30))) if lead else None,
                0.0 if lead else None, D, None, None if D is None else D - 1.0, z, None,
                0.0, 0.0, 0.0, False, 0.0, 0.0, 0.0,
            ))  # fmt: skip
        rec.event(t, "end", {"reason": "duration"})
    kept, back = columns.log(), read_log(path)
    assert kept is not None and kept.counts == back.counts
    for topic, fields in kept.topics.items():
        for name, x in fields.items():
            y = back.topic(topic)[name]
            if x.dtype == object:
                assert list(x) == list(y), (topic, name)
            else:
                np.testing.assert_array_equal(x, y, err_msg=f"{topic} {name}")
    assert kept.events == back.events and kept.duration_s == back.duration_s


def test_decimated_refuses_a_bad_stride(tmp_path: Path) -> None:
    from bas_acc.errors import ConfigError
    from bas_acc.log import Recorder
    from bas_acc.log.recorder import Decimated

    rec = Recorder(tmp_path / "d.mcap", {})
    for stride in (0, -1, 1.5, True):
        with pytest.raises(ConfigError, match="stride must be an integer >= 1"):
            Decimated(rec, stride)  # type: ignore[arg-type]
