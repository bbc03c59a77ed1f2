"""Outcomes of PIDB on every bundled SUMO scenario, judged on the log read back."""

import pytest

from bas_acc.analysis import summarize
from bas_acc.cosim.run import resolve_run_config, run
from bas_acc.cosim.scenarios import list_scenarios
from bas_acc.log import read_log


def _violations(log):
    return [e for e in log.events if e["kind"] == "violation"]


@pytest.mark.parametrize("scenario", [s.name for s in list_scenarios()])
def test_pidb_k2_violates_only_after_cut_ins_and_recovers(tmp_path, scenario):
    out = run(
        resolve_run_config(world="sumo", scenario=scenario, gains="K2"), out=tmp_path / "k2.mcap"
    )
    log = read_log(out.path)
    s = summarize(log)
    assert s["collisions"] == 0
    assert s["end_reason"] == "duration"
    starts = [e for e in _violations(log) if e["detail"]["state"] == "start"]
    assert all(e["detail"].get("cause") == "cut_in" for e in starts)
    ends = [e for e in _violations(log) if e["detail"]["state"] == "end"]
    assert len(ends) == len(starts)  # every one of them recovered before the end


def test_cut_in_inside_the_unsafe_set_is_recorded_and_recovered(tmp_path):
    """K1 follows closer than K2: on highway_merge (seed 0) a car cuts in inside its unsafe set."""
    cfg = resolve_run_config(world="sumo", scenario="highway_merge", gains="K1", seed=0)
    log = read_log(run(cfg, out=tmp_path / "k1.mcap").path)
    events = _violations(log)
    starts = [e for e in events if e["detail"]["state"] == "start"]
    assert starts and all(e["detail"]["cause"] == "cut_in" for e in starts)
    assert starts[0]["detail"]["h"] < 0.0
    changes = [e["t"] for e in log.events if e["kind"] == "lead_changed"]
    assert any(abs(t - starts[0]["t"]) <= 0.011 for t in changes)  # it starts at a lead change
    assert [e["detail"]["state"] for e in events].count("end") == len(starts)
    assert summarize(log)["collisions"] == 0
    gap = log.topic("/acc/gap")
    assert gap["h"][-1] > 0.0
