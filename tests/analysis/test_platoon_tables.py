"""docs/make_tables.py platoon and openacc: the tables' numbers against the raw logs.

Each test runs something short (a few simulated seconds, 2–5 followers) and recomputes
what the table shows from the MCAP messages themselves (read with mcap's own reader and
the official decoders, ``tests/raw_mcap.py``, not bas_acc's), from SUMO's own positions,
or from the OpenACC file's columns. The full tables take minutes (``python
docs/make_tables.py platoon``, ``openacc``), so no test regenerates the docs' blocks;
one checks that the blocks are there and have the columns the script writes.
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

import numpy as np
import pytest
from raw_mcap import raw_messages

from bas_acc.cosim.run import resolve_run_config, run
from bas_acc.cosim.scenarios import load_scenario
from bas_acc.datasets import read_openacc
from bas_acc.log import read_log

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "docs"))
import make_tables as mt  # noqa: E402
from openacc_synthetic import H_GAP, S0, write_openacc  # noqa: E402
from sumo_platoon import run_sumo_platoon  # noqa: E402

TAU = 1.8


def raw_topics(path: Path, fields: tuple[str, ...] = ("v", "D")) -> dict[str, dict]:
    """Every topic's ``t`` and the given fields as arrays, straight from the MCAP's messages."""
    out: dict[str, dict[str, list]] = {}
    for topic, log_time, m in raw_messages(path):
        if topic == "/events":
            continue
        cols = out.setdefault(topic, {"t": []})
        cols["t"].append(log_time / 1e9)
        for k in fields:
            if k in m:
                cols.setdefault(k, []).append(m[k])
    return {k: {c: np.asarray(v, dtype=float) for c, v in cols.items()} for k, cols in out.items()}


def gain_peak(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(b - b.mean())) / np.max(np.abs(a - a.mean())))


def gain_l2(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.std(b) / np.std(a))  # equal samples: the ratio of the L2 norms


@pytest.fixture(scope="module")
def sine_platoon(tmp_path_factory):
    """3 PIDB K2 followers behind a sinusoidal lead, 20 s, analytic world."""
    cfg = resolve_run_config(world="analytic", platoon=3, controller="pidb", gains="K2",
                             lead="sinusoid(mean=15, amp=3, period=8)", initial=(15, 15, 33),
                             v_desired=18.0, duration=20.0)  # fmt: skip
    return run(cfg, out=tmp_path_factory.mktemp("tables") / "sine.mcap").path


def test_platoon_row_matches_the_raw_messages(sine_platoon):
    row = mt.row_from_log("PIDB K2", "analytic", read_log(sine_platoon))
    raw = raw_topics(sine_platoon)
    lead = raw["/f1/lead/state"]["v"]
    v = [raw[f"/f{i}/ego/state"]["v"] for i in (1, 2, 3)]
    assert row.string["amplification_peak"] == pytest.approx(gain_peak(lead, v[-1]), rel=1e-9)
    assert row.string["amplification_l2"] == pytest.approx(gain_l2(lead, v[-1]), rel=1e-9)
    chain = [lead, *v]
    for pair, a, b in zip(row.string["pairs"], chain[:-1], chain[1:], strict=True):
        assert pair["amplification_peak"] == pytest.approx(gain_peak(a, b), rel=1e-9)
    for i in (1, 2, 3):
        h = raw[f"/f{i}/acc/gap"]["D"] - TAU * raw[f"/f{i}/ego/state"]["v"]
        assert row.vehicles[f"f{i}"]["min_h_m"] == pytest.approx(h.min(), abs=1e-9)
        assert h.min() > 0
    assert mt.headway_cell(row) == "all 3"
    # the SUMO rows' own computation, on the same speeds, gives the log summary's string
    mine = mt.string_gains(["lead", "f1", "f2", "f3"], chain)
    assert mine["stable"] == row.string["stable"]
    for k in ("amplification_peak", "amplification_l2"):
        assert mine[k] == pytest.approx(row.string[k], rel=1e-12)


def test_windowed_gains_are_numpy_on_the_raw_messages_from_t_from(sine_platoon):
    # the sine's table rows take the gains from t_from on (the start transient left out)
    t_from = 10.0
    row = mt.row_from_log("PIDB K2", "analytic", read_log(sine_platoon), t_from=t_from)
    raw = raw_topics(sine_platoon)
    lead, ego = raw["/f1/lead/state"], [raw[f"/f{i}/ego/state"] for i in (1, 2, 3)]
    common = lead["t"]
    for e in ego:
        common = np.intersect1d(common, e["t"])
    common = common[common >= t_from]
    chain = [x["v"][np.isin(x["t"], common)] for x in (lead, *ego)]
    assert all(c.size == common.size for c in chain) and common.size > 500
    s = row.string
    assert s["t_from"] == t_from and s["samples"] == common.size
    assert s["amplification_peak"] == pytest.approx(gain_peak(chain[0], chain[-1]), rel=1e-9)
    assert s["amplification_l2"] == pytest.approx(gain_l2(chain[0], chain[-1]), rel=1e-9)
    for pair, a, b in zip(s["pairs"], chain[:-1], chain[1:], strict=True):
        assert pair["amplification_l2"] == pytest.approx(gain_l2(a, b), rel=1e-9)
    whole = mt.row_from_log("PIDB K2", "analytic", read_log(sine_platoon)).string
    assert "t_from" not in whole and whole["samples"] > s["samples"]
    assert mt._window(s) == "t ≥ 10 s" and mt._window(whole) == "whole run"
    # the SUMO rows' computation with the same window gives the same string
    mine = mt.string_gains(["lead", "f1", "f2", "f3"], chain, common, t_from)
    assert mine["amplification_l2"] == pytest.approx(s["amplification_l2"], rel=1e-12)


def test_a_window_past_the_end_is_unjudged_and_a_nan_window_refused(sine_platoon):
    from bas_acc.analysis.platoon_log import string_summary

    log = read_log(sine_platoon)
    late = string_summary(log, t_from=1e6)
    assert late["stable"] is None and "from t = 1e+06 s" in late["unjudged"]
    with pytest.raises(ValueError, match="t_from must be a finite time"):
        string_summary(log, t_from=float("nan"))


def test_sumo_sine_rows_run_above_the_leads_maximum_and_window_their_gains():
    r = run_sumo_platoon("platoon", "ACC", duration=30.0, v_desired=35.0)
    assert r.v_desired == 35.0
    # maxSpeed 35 m/s: f1 follows the lead's upswing (to 32 m/s) above the scenario's 30
    assert r.speeds[1].max() > 30.5
    row = mt.row_from_sumo("SUMO ACC", r, t_from=25.0)
    keep = r.t >= 25.0
    assert row.string["samples"] == int(keep.sum())
    assert row.string["amplification_l2"] == pytest.approx(
        gain_l2(r.speeds[0][keep], r.speeds[-1][keep]), rel=1e-9
    )
    assert 'maxSpeed="35"' in row.source
    with pytest.raises(ValueError, match="v_desired must be a finite speed"):
        run_sumo_platoon("platoon", "ACC", duration=1.0, v_desired=float("inf"))


def test_a_failing_platoon_says_who_when_and_how_it_ended(tmp_path):
    # PID cruises to v_d = 22 m/s into a lead held at 10 m/s: f1 violates, then collides
    cfg = resolve_run_config(world="analytic", platoon=2, controller="pid", gains="K2",
                             initial=(10, 10, 30), duration=20.0)  # fmt: skip
    path = run(cfg, out=tmp_path / "pid.mcap").path
    row = mt.row_from_log("PID", "analytic", read_log(path))
    raw = raw_topics(path)
    h = raw["/f1/acc/gap"]["D"] - TAU * raw["/f1/ego/state"]["v"]
    first = raw["/f1/acc/gap"]["t"][np.argmax(h <= 0)]
    cell = mt.headway_cell(row)
    m = re.fullmatch(r"h ≤ 0 for (\S+), first f1 at (\d+\.\d\d) s, deepest (\S+) (-\d+\.\d\d) m; "
                     r"run ended: collision \(f1 into lead at (\d+\.\d\d) s\)", cell)  # fmt: skip
    assert m, cell
    assert m.group(2) == f"{first:.2f}"
    worst = m.group(3)
    h_worst = raw[f"/{worst}/acc/gap"]["D"] - TAU * raw[f"/{worst}/ego/state"]["v"]
    assert float(m.group(4)) == pytest.approx(h_worst.min(), abs=0.006)
    assert float(m.group(5)) == pytest.approx(raw["/f1/ego/state"]["t"][-1], abs=0.011)


def test_sumo_driver_scripts_the_lead_and_measures_gaps_from_positions():
    sc = load_scenario("platoon_brake")
    r = run_sumo_platoon("platoon_brake", "ACC", duration=30.0)
    assert r.names == ("lead", *(f"f{i}" for i in range(1, 9)))
    # the lead drives the scenario's profile exactly (speed mode 0), sampled each step
    lead = np.array([sc.lead_speed_at(t) for t in r.t])
    assert np.max(np.abs(r.speeds[0][1:] - lead[1:])) < 1e-6
    # the scenario's start: 60 m bumper to bumper for every pair, all at 30 m/s
    assert [g[0] for g in r.gaps] == pytest.approx([60.0] * 8, abs=1e-6)
    row = mt.row_from_sumo("SUMO ACC", r)
    for name, v, D in zip(r.names[1:], r.speeds[1:], r.gaps, strict=True):
        assert row.vehicles[name]["min_h_m"] == pytest.approx(np.min(D - TAU * v), abs=1e-9)
    assert row.string["amplification_peak"] == pytest.approx(
        gain_peak(r.speeds[0], r.speeds[-1]), rel=1e-9
    )
    assert 'carFollowModel="ACC"' in row.source and row.end_reason == "duration"


def test_sumo_cacc_runs_in_this_sumo():
    r = run_sumo_platoon("platoon_brake", "CACC", duration=25.0)
    assert r.end_reason == "duration" and len(r.speeds) == 9
    # the lead brakes at 6 m/s² from t = 20 s; the CACC string answers
    assert min(v.min() for v in r.speeds[1:]) < 29.0


@pytest.fixture(scope="module")
def synthetic(tmp_path_factory):
    return write_openacc(tmp_path_factory.mktemp("openacc") / "synthetic.csv")


def test_the_synthetic_file_is_a_string_unstable_platoon_in_the_openacc_format(synthetic):
    data = read_openacc(synthetic)
    assert data.n_vehicles == 6 and np.median(np.diff(data.t)) == pytest.approx(0.1)
    v1, v6 = data.speed(1), data.speed(6)
    # the five followers start at the ACC's equilibrium spacing s0 + h·v
    assert np.nanmean(data.spacings[0][:5]) == pytest.approx(S0 + H_GAP * v1[0], abs=0.2)
    both = np.isfinite(v1) & np.isfinite(v6)
    assert gain_l2(v1[both], v6[both]) > 1.1  # the recorded-like followers amplify
    rows = mt.openacc_markdown([("recorded", "the file", _summary(synthetic), None)])
    assert rows.splitlines()[2].startswith("| recorded | the file | ")


def _summary(path):
    from bas_acc.analysis.platoon import summarize_openacc

    return summarize_openacc(read_openacc(path))


def test_openacc_row_is_the_logs_10_hz_samples(synthetic, tmp_path):
    rows = mt.openacc_rows(tmp_path, synthetic, controllers=[mt.PLATOON_CONTROLLERS[1]],
                           duration=8.0)  # fmt: skip
    (_, _, recorded, none), (label, how, ours, row) = rows
    assert none is None and label == "PIDB K2" and "`--platoon 5`" in how
    data = read_openacc(synthetic)
    keep = data.t <= 8.0 + 1e-9
    assert recorded["samples"] == int(keep.sum())
    std2 = np.nanstd(data.speed(2)[keep])
    assert recorded["followers"][0]["speed_std_mps"] == pytest.approx(std2, rel=1e-9)
    raw = raw_topics(next(tmp_path.glob("openacc-PIDB-K2.mcap")))
    t10 = np.round(np.arange(0, 81) * 0.1, 6)
    for i, follower in enumerate(ours["followers"], start=1):
        ego, gap = raw[f"/f{i}/ego/state"], raw[f"/f{i}/acc/gap"]
        at = np.isin(np.round(ego["t"], 6), t10)
        assert at.sum() == 81
        assert follower["speed_std_mps"] == pytest.approx(np.std(ego["v"][at]), rel=1e-9)
        assert follower["min_spacing_m"] == pytest.approx(gap["D"][at].min(), rel=1e-9)
        gaps_t = gap["D"][at] / ego["v"][at]
        assert follower["min_time_gap_s"] == pytest.approx(gaps_t.min(), rel=1e-9)
    assert ours["vehicles"] == 6 and mt.headway_cell(row) == "all 5"


def test_replace_block_and_the_readme_blocks():
    text = "a\n<!-- table:platoon -->\nold\n<!-- /table:platoon -->\nb\n"
    assert mt.replace_block(text, "platoon", "| new |") == (
        "a\n<!-- table:platoon -->\n| new |\n<!-- /table:platoon -->\nb\n"
    )
    with pytest.raises(ValueError, match=re.escape("<!-- table:openacc -->")):
        mt.replace_block(text, "openacc", "x")
    for name, page, header in (
        ("platoon", "docs/explanation/string-stability.md", mt.platoon_markdown([])),
        ("openacc", "docs/how-to/replay.md", mt.openacc_markdown([])),
    ):
        text = (ROOT / page).read_text()
        block = text.split(f"<!-- table:{name} -->\n", 1)[1].split(f"<!-- /table:{name} -->")[0]
        assert block.startswith(header + "\n"), f"{page}: block {name} has other columns"
        assert len(block.splitlines()) > 2


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["platoon", "--duration", "nan"], "--duration must be a finite number of seconds > 0"),
        (["platoon", "--duration", "-1"], "--duration must be a finite number of seconds > 0"),
        (["platoon", "--world", "mars"], "--world must be one of"),
        (["openacc", "--file", "/nonexistent.csv"], "--file must be an OpenACC CSV file"),
        (["analytic", "--page", "README.md"], "--page takes an existing page"),
    ],
)
def test_bad_arguments_are_one_line_and_exit_2(args, message, capsys):
    with pytest.raises(SystemExit) as info:
        mt.main(args)
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert err.startswith("error: " + message) and err.count("\n") == 1
