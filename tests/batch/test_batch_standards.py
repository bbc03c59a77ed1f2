"""The batch table and report carry the standards: TTC, TET/TIT, DRAC, the ISO 15622 envelope."""

from __future__ import annotations

import math
from pathlib import Path

import pyarrow.parquet as pq
from raw_mcap import raw_messages

from bas_acc.batch import batch_report


def _raw_min_ttc(path: Path) -> float | None:
    """Min TTC from the raw /acc/gap, /ego/state and /lead/state messages (mcap's reader)."""
    msgs: dict[str, dict[int, dict]] = {"/acc/gap": {}, "/ego/state": {}, "/lead/state": {}}
    for topic, ns, message in raw_messages(path, list(msgs)):
        msgs[topic][ns] = message
    ttcs = []
    for ns, g in msgs["/acc/gap"].items():
        dv = msgs["/ego/state"][ns]["v"] - msgs["/lead/state"][ns]["v"]
        ttcs.append(g["D"] / dv if dv > 0 else math.inf)
    low = min(ttcs)
    return None if math.isinf(low) else low


def test_table_has_the_standards_columns_recomputed_from_each_log(example_batch):
    table = pq.read_table(example_batch / "results.parquet")
    types = {f.name: str(f.type) for f in table.schema}
    for name in ("min_ttc_s", "tet_s", "tit_s2", "max_drac_mps2", "iso15622_max_decel_mps2"):
        assert types[name] == "double"
    assert types["iso15622_ok"] == "bool" and types["iso15622_quantity"] == "string"
    rows = table.to_pylist()
    closing = 0
    for row in rows:
        expected = _raw_min_ttc(example_batch / row["path"])  # relative to the batch folder
        if expected is None:
            assert row["min_ttc_s"] is None
        else:
            closing += 1
            assert abs(row["min_ttc_s"] - expected) <= 1e-9 * expected
        assert 0.0 <= row["tet_s"] <= row["duration_s"]
        assert 0.0 <= row["tit_s2"] <= row["ttc_star_s"] * row["tet_s"] + 1e-12
        assert row["iso15622_ok"] == (row["iso15622_quantity"] is None)
    assert closing > 0


def test_report_groups_summarize_the_standards(example_batch):
    import pandas as pd

    report = batch_report(example_batch, plots=False)
    df = pd.read_parquet(example_batch / "results.parquet")
    for g in report["groups"]:
        sub = df[(df.controller == g["controller"]) & (df.scenario == g["scenario"])]
        assert g["iso15622_ok_rate"] == sub.iso15622_ok.mean()
        assert g["tet_s_median"] == sub.tet_s.median()
        ttc = sub.min_ttc_s.dropna()
        assert g["min_ttc_s_min"] == (ttc.min() if len(ttc) else None)


def test_report_table_shows_the_columns(cli, example_batch):
    res = cli("batch", "report", example_batch, "--no-plots")
    assert res.exit_code == 0, res.output
    for words in ("min TTC", "TET", "ISO ok"):
        assert words in res.stdout
