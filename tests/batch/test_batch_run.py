"""Running a batch: the table, its agreement with `inspect`, determinism, failures, kill/resume."""

from __future__ import annotations

import json
import re
import shutil
from pathlib import Path

import pyarrow.csv as pacsv
import pyarrow.parquet as pq
import pytest
from batch_helpers import EXAMPLE, check_rows_whole, kill_mid_batch, table_rows

from bas_acc.analysis import summarize
from bas_acc.batch import load_batch_spec, parse_batch_spec, run_batch
from bas_acc.errors import ConfigError
from bas_acc.log import read_log


def test_table_has_one_row_per_run_with_the_axes_and_the_inspect_metrics(example_batch):
    spec = load_batch_spec(EXAMPLE)
    rows = table_rows(example_batch, drop=())
    assert [r["id"] for r in rows] == [r.id for r in spec.runs]
    assert [r["run"] for r in rows] == list(range(1, 25))
    assert {r["status"] for r in rows} == {"ok"}
    for planned, row in zip(spec.runs, rows, strict=True):
        assert {k: row[k] for k in spec.axes} == planned.params
        assert row["world"] == "analytic"
        # the metrics are what `inspect --json` computes from the run's own log
        log = example_batch / row["path"]
        assert log == example_batch / "runs" / f"{planned.id}.mcap"
        s = summarize(read_log(log))
        assert read_log(log).run_config["seed"] == planned.params["seed"]
        assert row["min_h_m"] == s["min_h_m"]
        assert row["min_time_headway_s"] == s["min_time_headway_s"]
        assert row["violations_count"] == s["violations"]["count"]
        assert row["violations_total_s"] == s["violations"]["total_s"]
        assert row["collisions"] == s["collisions"]
        assert row["max_abs_accel_g"] == s["max_abs_accel_g"]
        assert row["rms_jerk_mps3"] == s["rms_jerk_mps3"]
        assert row["end_reason"] == "duration" and row["wall_s"] > 0
    # h > 0 throughout every run of this small, safe grid; seeds change the outcome
    assert all(r["min_h_m"] > 0 for r in rows)
    assert len({r["min_h_m"] for r in rows if r["controller"] == "pidb"}) > 1
    csv = pacsv.read_csv(example_batch / "results.csv").to_pylist()
    assert [r["id"] for r in csv] == [r["id"] for r in rows]
    assert not list(example_batch.rglob(".*.tmp"))


def test_the_same_spec_gives_the_same_table(example_batch, tmp_path):
    run_batch(load_batch_spec(EXAMPLE), tmp_path / "again", workers=1)
    assert table_rows(tmp_path / "again") == table_rows(example_batch)


def test_an_existing_batch_folder_needs_resume(example_batch):
    with pytest.raises(ConfigError, match=re.escape("already holds a batch (24 finished runs)")):
        run_batch(load_batch_spec(EXAMPLE), example_batch, workers=1)


def test_resume_runs_only_what_has_no_result(example_batch, tmp_path):
    out = tmp_path / "b"
    shutil.copytree(example_batch, out)
    spec = load_batch_spec(EXAMPLE)
    gone = [spec.runs[3].id, spec.runs[17].id]
    for rid in gone:
        (out / "results" / f"{rid}.json").unlink()
    summary = run_batch(spec, out, workers=2, resume=True)
    assert (summary.ran, summary.skipped, summary.ok) == (2, 22, 24)
    assert table_rows(out) == table_rows(example_batch)
    again = run_batch(spec, out, workers=2, resume=True)
    assert again.ran == 0 and again.ok == 24


def test_failures_and_timeouts_are_rows_and_the_others_go_on(tmp_path):
    bad = tmp_path / "bad.sumocfg"  # exists (the spec check passes) but names a missing net
    bad.write_text(
        '<configuration><input><net-file value="missing.net.xml"/></input></configuration>'
    )
    text = """
        [batch]
        timeout_s = 0.05
        [base]
        world = "analytic"
        [axes]
        duration = [1.0, 600.0]  # 600 s of PIDB takes far longer than 0.05 s
        controller = ["pidb"]
    """
    out = tmp_path / "out"
    summary = run_batch(parse_batch_spec(text), out, workers=2)
    rows = {r["duration"]: r for r in table_rows(out)}
    assert rows[1.0]["status"] == "ok" and rows[1.0]["error"] is None
    assert rows[600.0]["status"] == "timeout"
    assert rows[600.0]["error"].startswith("timed out after 0.05 s (at t = ")
    assert rows[600.0]["min_h_m"] is None
    assert (summary.ok, summary.timeout) == (1, 1)

    text = f"""
        [base]
        world = "sumo"
        duration = 1.0
        [axes]
        sumo_config = ["{bad}"]
    """
    out = tmp_path / "sumo"
    summary = run_batch(parse_batch_spec(text), out, workers=1)
    (row,) = table_rows(out)
    assert row["status"] == "failed" and summary.failed == 1
    assert row["error"].startswith("ConfigError: bad.sumocfg names a missing file")
    assert row["path"] is None
    # --resume keeps a failed row; --retry-failed runs it again
    assert run_batch(parse_batch_spec(text), out, workers=1, resume=True).ran == 0
    again = run_batch(parse_batch_spec(text), out, workers=1, resume=True, retry_failed=True)
    assert again.ran == 1 and again.failed == 1


def _spec_file(tmp_path: Path, seeds: int) -> Path:
    path = tmp_path / "grid.toml"
    path.write_text(
        EXAMPLE.read_text().replace(
            "seed = { range = [0, 4] }", f"seed = {{ range = [0, {seeds}] }}"
        )
    )
    return path


def _kill_resume_and_compare(tmp_path: Path, seeds: int, fresh: Path | None) -> None:
    spec_path = _spec_file(tmp_path, seeds)
    spec = load_batch_spec(spec_path)
    total = len(spec.runs)
    assert total == 6 * seeds
    out = tmp_path / "killed"
    n = kill_mid_batch(spec_path, out, at_least=max(3, total // 10), total=total)
    check_rows_whole(out)
    # no half-written log under its final name: every final MCAP reads complete
    for mcap in (out / "runs").glob("*.mcap"):
        assert not read_log(mcap).truncated
    summary = run_batch(spec, out, workers=2, resume=True)
    assert summary.skipped == n and summary.ran == total - n and summary.ok == total
    rows = table_rows(out)
    assert sorted(r["id"] for r in rows) == sorted(r.id for r in spec.runs)  # each exactly once
    assert len(rows) == total and not list(out.rglob(".*.tmp"))
    if fresh is None:
        fresh = tmp_path / "fresh"
        run_batch(spec, fresh, workers=2)
    assert rows == table_rows(fresh)
    assert json.loads((out / "results" / f"{spec.runs[0].id}.json").read_text())["id"]


def test_killed_batch_resumes_to_the_fresh_table(tmp_path, example_batch):
    _kill_resume_and_compare(tmp_path, 4, example_batch)


@pytest.mark.slow
def test_216_runs_killed_and_resumed(tmp_path):
    # 2 scenarios x 3 controllers x 36 seeds
    _kill_resume_and_compare(tmp_path, 36, None)


def test_interrupted_batch_keeps_rows_and_writes_the_table(tmp_path, monkeypatch):
    import bas_acc.batch.runner as runner

    def interrupted(tasks, on_row, **kw):
        on_row({"id": tasks[0].id, "status": "ok", "error": None, "wall_s": 0.1, "path": None})
        raise KeyboardInterrupt

    monkeypatch.setattr(runner, "run_local", interrupted)
    spec = load_batch_spec(EXAMPLE)
    with pytest.raises(KeyboardInterrupt):
        run_batch(spec, tmp_path / "b", workers=1)
    rows = pq.read_table(tmp_path / "b" / "results.parquet").to_pylist()
    assert [r["id"] for r in rows] == [spec.runs[0].id]


def test_one_batch_at_a_time_per_folder(tmp_path):
    from bas_acc.batch.results import ResultStore

    holder = ResultStore(tmp_path / "b")
    holder.lock()  # another batch running in this folder
    spec = load_batch_spec(EXAMPLE)
    with pytest.raises(ConfigError, match=re.escape("b is in use by another running batch")):
        run_batch(spec, tmp_path / "b", workers=1, resume=True)
    holder.unlock()
    assert run_batch(spec, tmp_path / "b", workers=2, resume=True).ok == 24
