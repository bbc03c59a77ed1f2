"""The same SUMO runs on a Dask LocalCluster give the same rows as the local pool."""

from __future__ import annotations

import pytest
from batch_helpers import table_rows

from bas_acc.batch import parse_batch_spec, run_batch
from bas_acc.log import read_log

SPEC = """
[base]
world = "sumo"
duration = 3.0
[axes]
scenario = ["paper", "emergency_brake"]
controller = ["pidb", "pid"]
"""


@pytest.fixture(scope="module")
def cluster():
    from distributed import LocalCluster

    with LocalCluster(
        processes=True, n_workers=2, threads_per_worker=1, dashboard_address=None
    ) as c:
        yield c


def test_dask_cluster_gives_the_local_pool_rows(cluster, tmp_path):
    spec = parse_batch_spec(SPEC)
    local = run_batch(spec, tmp_path / "local", workers=2)
    dask = run_batch(spec, tmp_path / "dask", scheduler=cluster.scheduler_address)
    assert local.ok == dask.ok == 4
    rows = table_rows(tmp_path / "dask")
    assert rows == table_rows(tmp_path / "local")
    assert {r["world"] for r in rows} == {"sumo"} and all(r["min_h_m"] > 0 for r in rows)
    # the logs came back from the workers whole, under DIR/runs/<id>.mcap
    for r in rows:
        log = read_log(tmp_path / "dask" / r["path"])
        assert not log.truncated and log.run_config["scenario"] == r["scenario"]
    # resuming on the cluster runs nothing more
    again = run_batch(spec, tmp_path / "dask", scheduler=cluster.scheduler_address, resume=True)
    assert again.ran == 0 and again.ok == 4


def test_unreachable_scheduler_is_one_line(tmp_path):
    import dask

    from bas_acc.errors import ConfigError

    spec = parse_batch_spec(SPEC)
    with (
        dask.config.set({"distributed.comm.timeouts.connect": "1s"}),
        pytest.raises(ConfigError, match="cannot reach the Dask scheduler at 'tcp://127.0.0.1:1'"),
    ):
        run_batch(spec, tmp_path / "x", scheduler="tcp://127.0.0.1:1")
