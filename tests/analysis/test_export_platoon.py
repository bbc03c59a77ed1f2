"""`bas-acc export` of a log of many vehicles: one long table with a ``vehicle`` column.

Every cell is checked against the raw MCAP messages, decoded with mcap's own reader
and the official decoders (protobuf per-step topics, JSON events), not with bas_acc's
reader.
"""

from __future__ import annotations

import json

import numpy as np
import pyarrow.csv as pacsv
import pyarrow.parquet as pq
import pytest
from platoon_logs import platoon_log, raw_topics, rewrite

# a platoon runs without disturbances (not supported yet), so its logs have no /disturbance
PER_STEP = ("/ego/state", "/lead/state", "/acc/gap", "/acc/bas", "/acc/control")


@pytest.fixture(scope="module")
def mixed(tmp_path_factory):
    """PIDB, PID and IDM in one string (PID has no barrier: null z and beta)."""
    return platoon_log(
        tmp_path_factory.mktemp("export") / "mixed.mcap", n=3, duration=3.0,
        controller="pidb,pid,idm",
    )  # fmt: skip


@pytest.fixture(scope="module")
def exported(cli, mixed, tmp_path_factory):
    out = tmp_path_factory.mktemp("exported") / "mixed.parquet"
    res = cli("export", mixed, "-o", out)
    assert res.exit_code == 0, res.output
    assert res.stdout.split() == [str(out), str(out.with_name("mixed.events.parquet"))]
    return out


def test_every_cell_is_the_raw_message_of_its_vehicle(mixed, exported):
    table = pq.read_table(exported)
    raw = raw_topics(mixed)
    assert table.column_names[:2] == ["t", "vehicle"]
    vehicle = np.array(table["vehicle"].to_pylist())
    assert list(dict.fromkeys(vehicle)) == ["f1", "f2", "f3"]  # blocks in string order
    t = table["t"].to_numpy()
    assert not [topic for topic in raw if topic.endswith("/disturbance")]
    assert not [c for c in table.column_names if c.startswith("/disturbance")]
    for name in ("f1", "f2", "f3"):
        rows = np.flatnonzero(vehicle == name)
        ego = raw[f"/{name}/ego/state"]
        assert rows.size == len(ego)  # one row per step of this vehicle
        ns = np.array([log_time for log_time, _ in ego])
        np.testing.assert_array_equal(np.rint(t[rows] * 1e9).astype(np.int64), ns)
        for topic in PER_STEP:
            messages = raw[f"/{name}{topic}"]
            assert [lt for lt, _ in messages] == ns.tolist()
            for field in messages[0][1]:
                if field == "t":
                    continue
                column = table[f"{topic}.{field}"].to_pylist()
                got = [column[r] for r in rows]
                assert got == [m[field] for _, m in messages], f"{name}{topic}.{field}"
    # the controllers really differ: PID logs no barrier state, PIDB does
    z = table["/acc/bas.z"].to_pylist()
    assert all(z[r] is None for r in np.flatnonzero(vehicle == "f2"))
    assert all(z[r] is not None for r in np.flatnonzero(vehicle == "f1"))
    assert table.schema.field("/acc/control.saturated").type == "bool"


def test_events_have_a_vehicle_column(mixed, exported):
    events = pq.read_table(exported.with_name("mixed.events.parquet"))
    raw = [m for _, m in raw_topics(mixed)["/events"]]
    assert events.column_names == ["t", "kind", "vehicle", "detail"]
    assert events["kind"].to_pylist() == [e["kind"] for e in raw]
    assert events["vehicle"].to_pylist() == [(e["detail"] or {}).get("vehicle") for e in raw]
    assert [json.loads(d) for d in events["detail"].to_pylist()] == [e["detail"] for e in raw]


def test_one_vehicle_is_its_rows_of_the_long_table(cli, mixed, exported, pidb_short, tmp_path):
    """``--vehicle f2``: a single-follower table (a single log's columns), f2's rows."""
    res = cli("export", mixed, "--vehicle", "f2", "-o", tmp_path / "f2.csv")
    assert res.exit_code == 0, res.output
    one = pacsv.read_csv(tmp_path / "f2.csv")
    long = pq.read_table(exported)
    single = tmp_path / "single.csv"
    assert cli("export", pidb_short, "-o", single).exit_code == 0
    assert one.column_names == pacsv.read_csv(single).column_names
    rows = np.flatnonzero(np.array(long["vehicle"].to_pylist()) == "f2")
    assert one.num_rows == rows.size
    for name in one.column_names:
        a, b = one[name].to_pylist(), [long[name][int(r)].as_py() for r in rows]
        if name == "/lead/state.id":
            assert a == b == ["f1"] * rows.size  # f2 follows f1
        else:
            np.testing.assert_allclose(
                np.array(a, dtype=float), np.array(b, dtype=float), rtol=1e-15, equal_nan=True
            )


def test_csv_long_table(cli, mixed, tmp_path):
    res = cli("export", mixed, "-o", tmp_path / "mixed.csv")
    assert res.exit_code == 0, res.output
    table = pacsv.read_csv(tmp_path / "mixed.csv")
    raw = raw_topics(mixed)
    assert table.num_rows == sum(len(raw[f"/f{i}/ego/state"]) for i in (1, 2, 3))
    assert sorted(set(table["vehicle"].to_pylist())) == ["f1", "f2", "f3"]


def test_bad_vehicle_and_bad_logs_are_one_line_exit_2(cli, mixed, pidb_short, tmp_path):
    res = cli("export", mixed, "--vehicle", "f9", "-o", tmp_path / "x.csv")
    assert res.exit_code == 2
    assert res.stderr.strip() == (
        "error: vehicle must be one of f1, f2, f3 (the vehicles of mixed.mcap), got vehicle='f9'"
    )
    res = cli("export", pidb_short, "--vehicle", "f1", "-o", tmp_path / "x.csv")
    assert res.exit_code == 2
    assert "is a single-follower log" in res.stderr
    res = cli("export", mixed, "--vehicle", "", "-o", tmp_path / "x.csv")
    assert res.exit_code == 2 and res.stderr.startswith("error: vehicle must be a vehicle name")
    no_ego = rewrite(mixed, tmp_path / "no-ego.mcap", lambda t: None if t == "/f3/ego/state" else t)
    res = cli("export", no_ego, "-o", tmp_path / "no-ego.csv")
    assert res.exit_code == 2 and len(res.stderr.splitlines()) == 1
    assert "but no /f3/ego/state messages" in res.stderr
    data = bytearray(mixed.read_bytes())
    data[len(data) // 2] ^= 0x08
    (tmp_path / "flipped.mcap").write_bytes(bytes(data))
    res = cli("export", tmp_path / "flipped.mcap", "-o", tmp_path / "flipped.csv")
    assert res.exit_code == 2 and res.stderr.startswith("error: flipped.mcap: corrupt chunk")
    assert not list(tmp_path.glob("flipped*.csv")) and not list(tmp_path.glob("x*.csv"))
