"""`bas-acc export`: one row per control step, `/topic.field` columns, events on their own."""

from __future__ import annotations

import json

import numpy as np
import pyarrow.csv as pacsv
import pyarrow.parquet as pq
import pytest

from bas_acc.cosim.run import resolve_run_config, run


def test_csv_has_one_row_per_control_step(cli, pid_log, raw, tmp_path):
    out = tmp_path / "pid.csv"
    res = cli("export", pid_log, "--format", "csv", "-o", out)
    assert res.exit_code == 0, res.output
    written = [str(out), str(tmp_path / "pid.events.csv"), str(tmp_path / "pid.traffic.csv")]
    assert res.stdout.split() == written
    table = pacsv.read_csv(out)
    control = raw(pid_log, "/acc/control")
    assert table.num_rows == len(control)
    for name in (
        "t",
        "/ego/state.v",
        "/lead/state.v",
        "/lead/state.id",
        "/acc/gap.D",
        "/acc/gap.h",
        "/acc/bas.z",
        "/acc/control.a_cmd",
        "/acc/control.saturated",
    ):
        assert name in table.column_names
    # an undisturbed run logs no /disturbance, and the table has no columns for it
    assert raw(pid_log, "/disturbance") == []
    assert not [name for name in table.column_names if name.startswith("/disturbance")]
    t = table["t"].to_numpy()
    gap = raw(pid_log, "/acc/gap")
    ns, msg = gap[777]
    row = int(np.flatnonzero(np.rint(t * 1e9) == ns)[0])
    assert table["/acc/gap.D"][row].as_py() == pytest.approx(msg["D"], rel=1e-12)
    assert table["/acc/control.u"][row].as_py() == pytest.approx(control[row][1]["u"], rel=1e-12)
    assert table["/lead/state.id"][row].as_py() == "lead"
    events = pacsv.read_csv(tmp_path / "pid.events.csv")
    raw_events = [m for _, m in raw(pid_log, "/events")]
    assert events["kind"].to_pylist() == [e["kind"] for e in raw_events]
    assert json.loads(events["detail"][0].as_py()) == raw_events[0]["detail"]
    # /traffic (10 Hz, every vehicle) is its own long table, not columns of the step table
    assert not [name for name in table.column_names if name.startswith("/traffic")]
    traffic = pacsv.read_csv(tmp_path / "pid.traffic.csv")
    raw_traffic = [m for _, m in raw(pid_log, "/traffic")]
    assert traffic.column_names == ["t", "id", "v"]
    assert traffic["t"].to_pylist() == [m["t"] for m in raw_traffic for _ in m["ids"]]
    assert traffic["id"].to_pylist() == [i for m in raw_traffic for i in m["ids"]]
    assert traffic["v"].to_pylist() == [v for m in raw_traffic for v in m["v"]]


def test_a_disturbed_run_has_the_disturbance_columns_of_its_messages(cli, raw, tmp_path):
    log = tmp_path / "disturbed.mcap"
    run(
        resolve_run_config(
            world="analytic", controller="pid", duration=2.0, seed=2,
            disturbances=(
                "actuator:uniform(amp=1*M*g, hold=0.1)", "sensor_v:gauss(sigma=0.5, clip=1.5)",
            ),
        ),
        out=log,
    )  # fmt: skip
    out = tmp_path / "disturbed.csv"
    res = cli("export", log, "-o", out)
    assert res.exit_code == 0, res.output
    table = pacsv.read_csv(out)
    disturbance = raw(log, "/disturbance")
    assert table.num_rows == len(disturbance) == len(raw(log, "/acc/control"))
    ns = np.rint(table["t"].to_numpy() * 1e9).astype(np.int64)
    np.testing.assert_array_equal(ns, [log_time for log_time, _ in disturbance])
    for field in ("actuator", "sensor_D", "sensor_v"):
        expected = np.array([m[field] for _, m in disturbance])
        column = table[f"/disturbance.{field}"].to_numpy()
        np.testing.assert_allclose(column, expected, rtol=1e-15, atol=0)
    assert np.ptp(table["/disturbance.actuator"].to_numpy()) > 0  # really disturbed
    assert np.ptp(table["/disturbance.sensor_v"].to_numpy()) > 0
    assert not table["/disturbance.sensor_D"].to_numpy().any()  # not disturbed: zeros


def test_parquet_from_suffix_and_empty_cells_without_lead(cli, steps_log, tmp_path):
    steps = [{"t": i * 0.1, "D": None if 10 <= i < 15 else 30.0, "v": 10.0} for i in range(30)]
    log = steps_log(tmp_path / "gap.mcap", steps, [(1.5, "lead_changed", {"lead": "b"})])
    out = tmp_path / "gap.parquet"
    res = cli("export", log, "-o", out)
    assert res.exit_code == 0, res.output
    table = pq.read_table(out)
    assert table.num_rows == 30
    D = table["/acc/gap.D"].to_pylist()
    assert D[9] == 30.0 and D[10:15] == [None] * 5 and D[15] == 30.0
    assert table["/lead/state.id"].to_pylist()[12] is None
    assert table.schema.field("/acc/control.saturated").type == "bool"
    events = pq.read_table(tmp_path / "gap.events.parquet")
    assert events["kind"].to_pylist() == ["lead_changed", "end"]
    res = cli("export", log, "-o", tmp_path / "gap.xlsx")
    assert res.exit_code == 2
    assert res.stderr.startswith("error: format must be csv or parquet")
