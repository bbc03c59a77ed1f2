"""Logs written by earlier versions keep reading and judging the same.

The files in ``data/legacy/`` were written once by ``bas-acc run`` (2026-12-25, before
the one-path work) and are only read from then on: a single follower in the analytic
world (disturbed) and in SUMO, an analytic platoon of three, a SUMO ego list. Each is
decoded independently (mcap's reader and the protobuf library, ``raw_mcap``) and
bas_acc's reader, summary and check must agree with that decoding.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from raw_mcap import by_topic

from bas_acc.analysis import summarize
from bas_acc.analysis.headway import check_file
from bas_acc.log import read_log

DATA = Path(__file__).parent / "data" / "legacy"
LOGS = {  # file: the vehicles' namespaces ("" for the single follower's top level)
    "single-analytic.mcap": [""],
    "single-sumo-paper.mcap": [""],
    "platoon3-analytic.mcap": ["/f1", "/f2", "/f3"],
    "sumo-ego-f1f2.mcap": ["/f1", "/f2"],
}
TAU = 1.8  # [s] every legacy run's tau_d


def _series(raw, topic, field):
    t = np.array([ns for ns, _ in raw[topic]], dtype=np.int64)
    x = np.array([np.nan if m[field] is None else m[field] for _, m in raw[topic]], dtype=float)
    return t, x


def _min_h(raw, ns):
    """min(D − τ·v) over the gap steps, from the raw messages alone."""
    t_gap, D = _series(raw, f"{ns}/acc/gap", "D")
    t_ego, v = _series(raw, f"{ns}/ego/state", "v")
    at = {int(t): float(x) for t, x in zip(t_ego, v, strict=True)}
    return min(d - TAU * at[int(t)] for t, d in zip(t_gap, D, strict=True))


@pytest.mark.parametrize("name", sorted(LOGS))
def test_a_legacy_log_reads_as_its_raw_messages(name):
    path = DATA / name
    raw = by_topic(path)
    log = read_log(path)
    assert not log.truncated and log.verified
    for ns in LOGS[name]:
        for topic, field in (("/ego/state", "v"), ("/acc/gap", "D"), ("/lead/state", "v")):
            t, x = _series(raw, f"{ns}{topic}", field)
            got = log.topic(f"{ns}{topic}")
            np.testing.assert_array_equal(np.rint(np.asarray(got["t"]) * 1e9).astype(np.int64), t)
            np.testing.assert_array_equal(np.asarray(got[field], dtype=float), x)


@pytest.mark.parametrize("name", sorted(LOGS))
def test_a_legacy_log_is_judged_on_its_raw_headway(name):
    path = DATA / name
    raw = by_topic(path)
    result, _, code = check_file(path)
    assert code == 0, result
    expected = min(_min_h(raw, ns) for ns in LOGS[name])
    assert math.isclose(result.min_h_m, expected, rel_tol=1e-12)
    summary = summarize(read_log(path))
    assert math.isclose(summary["min_h_m"], expected, rel_tol=1e-12)
