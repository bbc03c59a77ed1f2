"""`bas-acc check`: verdicts recomputed independently from the raw MCAP messages."""

from __future__ import annotations

import json
import re
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
import xmlschema
from mcap.writer import Writer

from bas_acc.analysis import check_headway
from bas_acc.log import TOPICS, read_log
from bas_acc.log.topics import json_schema

XSD = Path(__file__).parent / "data" / "junit-10.xsd"
TAU = 1.8  # [s]


def independent_h(raw, path: Path, tau: float = TAU) -> list[tuple[float, float, float]]:
    """``(t, h, D)`` per gap message, h = D − τ·v with v from the ego message at the same time."""
    v_at = {ns: m["v"] for ns, m in raw(path, "/ego/state")}
    return [(ns / 1e9, m["D"] - tau * v_at[ns], m["D"]) for ns, m in raw(path, "/acc/gap")]


def field(line: str, name: str) -> float:
    return float(re.search(rf"\b{name}=(-?[0-9.]+)", line).group(1))


def test_pid_log_fails_at_the_first_h_le_0(cli, pid_log, raw):
    hs = independent_h(raw, pid_log)
    first = next(t for t, h, _ in hs if h <= 0)
    res = cli("check", pid_log)
    assert res.exit_code == 1
    (line,) = res.stdout.splitlines()
    assert line.startswith(f"FAIL {pid_log} ")
    assert field(line, "first") == pytest.approx(first, abs=0.005)
    assert field(line, "min_h") == pytest.approx(min(h for _, h, _ in hs), abs=5e-4)
    check = check_headway(read_log(pid_log))
    assert check.counted[0].start_s == pytest.approx(first, abs=1e-9)
    assert 5.0 < first < 30.0  # the PID overshoots into the unsafe set well before the end


def test_pidb_k2_log_passes(cli, pidb_log, raw):
    hs = independent_h(raw, pidb_log)
    assert min(h for _, h, _ in hs) > 0
    res = cli("check", pidb_log)
    assert res.exit_code == 0, res.output
    (line,) = res.stdout.splitlines()
    assert line == f"PASS {pidb_log} min_h={min(h for _, h, _ in hs):.3f}m"


def test_several_logs_one_line_each_and_exit_1(cli, pid_log, pidb_log):
    res = cli("check", pidb_log, pid_log)
    assert res.exit_code == 1
    lines = res.stdout.splitlines()
    assert [ln.split()[:2] for ln in lines] == [["PASS", str(pidb_log)], ["FAIL", str(pid_log)]]


def test_tau_overrides_the_runs_headway(cli, pidb_log, raw):
    tau = 2.5
    hs = independent_h(raw, pidb_log, tau)
    first = next(t for t, h, _ in hs if h <= 0)
    res = cli("check", pidb_log, "--tau", tau)
    assert res.exit_code == 1
    assert field(res.stdout, "first") == pytest.approx(first, abs=0.005)


def test_min_gap_counts_a_short_gap(cli, pidb_log, raw):
    min_D = min(D for _, _, D in independent_h(raw, pidb_log))
    assert cli("check", pidb_log, "--min-gap", min_D - 0.5).exit_code == 0
    res = cli("check", pidb_log, "--min-gap", min_D + 0.5)
    assert res.exit_code == 1
    assert res.stdout.startswith("FAIL")


def cut_in(steps_log, path: Path, start: float, length: float, change_at: float | None):
    """10 s at v = 10 m/s, D = 30 m (h = 12 m), except D = 15 m (h = −3 m) for ``length`` s."""
    steps = []
    for i in range(100):
        t = round(i * 0.1, 10)
        D = 15.0 if start - 1e-9 <= t < start + length - 1e-9 else 30.0
        steps.append({"t": t, "D": D, "v": 10.0})
    events = [] if change_at is None else [(change_at, "lead_changed", {"lead": "cutter"})]
    return steps_log(path, steps, events)


@pytest.mark.parametrize(
    ("length", "change_at", "grace", "passes"),
    [
        (0.5, 3.0, 1.0, True),  # cut-in at the lead change, cleared within the grace
        (0.5, 2.95, 1.0, True),  # lead change within one step before the violation
        (0.5, 3.0, 0.0, False),  # no grace
        (0.5, 3.0, 0.4, False),  # grace shorter than the violation
        (2.0, 3.0, 1.0, False),  # too long: the controller did not recover in time
        (0.5, 2.8, 1.0, False),  # two steps after the lead change: the controller's doing
        (0.5, None, 1.0, False),  # no lead change at all
    ],
)
def test_grace_after_a_lead_change(cli, steps_log, tmp_path, length, change_at, grace, passes):
    path = cut_in(steps_log, tmp_path / "cut-in.mcap", 3.0, length, change_at)
    res = cli("check", path, "--grace", grace)
    assert res.exit_code == (0 if passes else 1), res.output
    line = res.stdout.strip()
    if passes:
        assert line == f"PASS {path} min_h=-3.000m excused=1"
    else:
        assert field(line, "first") == 3.0
        assert field(line, "duration") == pytest.approx(length)


def test_bad_inputs_exit_2_with_one_line(cli, tmp_path, steps_log, pidb_log):
    empty = tmp_path / "empty.mcap"
    empty.write_bytes(b"")
    text = tmp_path / "notes.mcap"
    text.write_text("not an MCAP file\n")
    no_gap = steps_log(
        tmp_path / "no-lead.mcap", [{"t": i * 0.1, "D": None, "v": 10.0} for i in range(20)]
    )
    no_ego = tmp_path / "no-ego.mcap"
    with no_ego.open("wb") as f:
        w = Writer(f)
        w.start()
        sid = w.register_schema("bas_acc.Gap", "jsonschema", json_schema(TOPICS["/acc/gap"]))
        cid = w.register_channel("/acc/gap", "json", sid)
        for i in range(10):
            w.add_message(
                cid,
                i * 10**8,
                b'{"t":%.1f,"D":30.0,"time_headway":3.0,"h":12.0}' % (i * 0.1),
                i * 10**8,
            )
        w.finish()
    cases = {
        tmp_path / "missing.mcap": "no such file",
        empty: "empty",
        text: "not an MCAP file",
        no_gap: "has no /acc/gap messages",
        no_ego: "has no /ego/state messages",
    }
    for path, words in cases.items():
        res = cli("check", path)
        assert res.exit_code == 2, (path, res.output)
        assert res.stdout == ""
        (line,) = res.stderr.splitlines()
        assert line.startswith("error: ") and words in line, line
    # a bad file among good ones: exit 2, the good one still judged
    res = cli("check", pidb_log, text)
    assert res.exit_code == 2
    assert res.stdout.startswith("PASS")
    # bad options
    for args in (["--tau", "-1"], ["--grace", "-0.5"], ["--min-gap", "-2"], ["--tau", "1e308"]):
        res = cli("check", pidb_log, *args)
        assert res.exit_code == 2
        assert len(res.stderr.splitlines()) == 1


def test_junit_report_validates_one_testcase_per_log(cli, pid_log, pidb_log, raw, tmp_path):
    report = tmp_path / "check.xml"
    text = tmp_path / "notes.mcap"
    text.write_text("hello\n")
    res = cli("check", pid_log, pidb_log, "--junit", report)
    assert res.exit_code == 1
    xmlschema.XMLSchema(XSD).validate(report)
    cases = ET.parse(report).getroot().findall(".//testcase")
    assert [c.get("name") for c in cases] == [str(pid_log), str(pidb_log)]
    first = next(t for t, h, _ in independent_h(raw, pid_log) if h <= 0)
    (failure,) = cases[0].findall("failure")
    assert f"headway violated at t={first:.2f} s" in failure.get("message")
    assert pid_log.name in failure.get("message")
    assert list(cases[1]) == []
    # an unreadable log is an <error>, still valid
    res = cli("check", pidb_log, text, "--junit", report)
    assert res.exit_code == 2
    xmlschema.XMLSchema(XSD).validate(report)
    cases = ET.parse(report).getroot().findall(".//testcase")
    assert [len(c.findall("error")) for c in cases] == [0, 1]


def test_a_violation_ends_where_the_lead_disappears(cli, steps_log, tmp_path):
    # unsafe from 1.0 s, no lead from 1.5 s to 3.5 s, safe again after: 0.5 s of violation
    steps = []
    for i in range(50):
        t = round(i * 0.1, 10)
        D = (
            15.0
            if 1.0 <= t < 1.5 - 1e-9
            else (None if t < 3.5 - 1e-9 and t >= 1.5 - 1e-9 else 30.0)
        )
        steps.append({"t": t, "D": D, "v": 10.0})
    path = steps_log(tmp_path / "gone.mcap", steps)
    res = cli("check", path)
    assert res.exit_code == 1
    assert field(res.stdout, "first") == 1.0
    assert field(res.stdout, "duration") == pytest.approx(0.5)
    summary = json.loads(cli("inspect", path, "--json").stdout)
    assert summary["violations"] == {"count": 1, "first_t_s": 1.0, "total_s": pytest.approx(0.5)}


def test_check_json_is_one_object_with_each_logs_verdict(cli, tmp_path):
    """--json: one object on stdout, each log as its own `check` judges it, the worst code."""
    safe, unsafe, junk = tmp_path / "safe.mcap", tmp_path / "pid.mcap", tmp_path / "junk.mcap"
    base = ["run", "--world", "analytic", "--duration", "20"]
    assert cli(*base, "--controller", "pidb", "-o", str(safe)).exit_code == 0
    cli(*base, "--controller", "pid", "-o", str(unsafe))  # drives into the lead
    junk.write_bytes(b"not an mcap file")
    alone = {p: cli("check", str(p)) for p in (safe, unsafe, junk)}
    assert [alone[p].exit_code for p in (safe, unsafe, junk)] == [0, 1, 2]
    res = cli("check", "--json", str(safe), str(unsafe), str(junk))
    assert res.exit_code == 2
    out = json.loads(res.stdout)  # the whole of stdout is the one object
    assert (out["verdict"], out["exit_code"]) == ("unjudged", 2)
    logs = out["logs"]
    assert [x["path"] for x in logs] == [str(safe), str(unsafe), str(junk)]
    assert [x["verdict"] for x in logs] == ["pass", "fail", "unjudged"]
    assert [x["exit_code"] for x in logs] == [0, 1, 2]
    for x, p in zip(logs[:2], (safe, unsafe), strict=True):
        assert x["line"] == alone[p].stdout.strip()  # the line `check` prints without --json
    assert logs[2]["unjudgeable_reasons"] and logs[2]["min_h_m"] is None
    assert logs[0]["min_h_m"] > 0 > logs[1]["min_h_m"]
