"""`bas-acc inspect`: the summary of a real log against numbers recomputed from raw messages."""

from __future__ import annotations

import json
from collections import Counter
from pathlib import Path

import pytest
from mcap.reader import make_reader

TAU = 1.8  # [s]


def raw_counts(path: Path) -> Counter:
    with path.open("rb") as f:
        return Counter(ch.topic for _, ch, _ in make_reader(f).iter_messages())


def test_inspect_json_is_one_object_with_independent_numbers(cli, pid_log, raw):
    res = cli("inspect", pid_log, "--json")
    assert res.exit_code == 0, res.output
    assert res.stderr == ""
    assert res.stdout.count("\n") == 1
    s = json.loads(res.stdout)
    ego = raw(pid_log, "/ego/state")
    v_at = {ns: m["v"] for ns, m in ego}
    hs = [(ns / 1e9, m["D"] - TAU * v_at[ns]) for ns, m in raw(pid_log, "/acc/gap")]
    events = [m for _, m in raw(pid_log, "/events")]
    assert s["duration_s"] == pytest.approx(ego[-1][0] / 1e9)
    assert s["topics"] == {**{k: 0 for k in s["topics"]}, **raw_counts(pid_log)}
    # an undisturbed run leaves /disturbance out: counted 0, as in the file
    assert s["topics"]["/disturbance"] == 0 and "/disturbance" not in raw_counts(pid_log)
    assert s["topics"]["/acc/control"] == len(ego) > 0
    assert s["min_h_m"] == pytest.approx(min(h for _, h in hs))
    assert s["violations"]["count"] == 1
    assert s["violations"]["first_t_s"] == pytest.approx(next(t for t, h in hs if h <= 0))
    assert s["collisions"] == sum(e["kind"] == "collision" for e in events) == 1
    assert s["max_abs_accel_g"] == pytest.approx(max(abs(m["a"]) for _, m in ego) / 9.81)
    assert s["config"]["controller"] == "pid"
    assert s["truncated"] is False
    for key in ("min_time_headway_s", "max_abs_z", "path", "warnings"):
        assert key in s


def test_inspect_table(cli, pidb_log):
    res = cli("inspect", pidb_log)
    assert res.exit_code == 0, res.output
    for words in ("min h", "headway violations", "/acc/gap", "configuration", "pidb"):
        assert words in res.stdout


def test_truncated_copy_is_inspected_with_a_warning(cli, pidb_log, tmp_path):
    data = pidb_log.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) // 2])
    res = cli("inspect", cut, "--json")
    assert res.exit_code == 0, res.output
    lines = res.stderr.splitlines()
    assert lines and all(ln.startswith("warning: ") for ln in lines)
    s = json.loads(res.stdout)
    assert s["truncated"] is True
    assert 0 < s["duration_s"] < 60.0
    assert s["warnings"]
    assert s["verdict"] == "unjudged"
    assert s["unjudgeable_reasons"][0].startswith(f"truncated at t={s['duration_s']:.3f} s of 60 s")
    # check reads it too, but cannot certify half a run: exit 2, the reason on one line
    res = cli("check", cut)
    assert res.exit_code == 2
    assert res.stdout == f"UNJUDGED {cut}: " + "; ".join(s["unjudgeable_reasons"]) + "\n"
    assert "(no end event)" in res.stdout
    assert res.stderr.startswith("warning: ")


@pytest.mark.parametrize("command", ["inspect", "plot", "export"])
def test_bad_input_exits_2_with_one_line(cli, tmp_path, command):
    text = tmp_path / "notes.txt"
    text.write_text("just text\n")
    empty = tmp_path / "empty.mcap"
    empty.write_bytes(b"")
    extra = {
        "inspect": [],
        "plot": ["-o", tmp_path / "p.png"],
        "export": ["-o", tmp_path / "x.csv"],
    }
    for path in (tmp_path / "missing.mcap", empty, text):
        res = cli(command, path, *extra[command])
        assert res.exit_code == 2, res.output
        assert len(res.stderr.splitlines()) == 1
        assert res.stderr.startswith("error: ")
