"""bas-acc serve --dask: runs and batches on a Dask cluster, logs shipped back to the server."""

from __future__ import annotations

import pytest
from serve_helpers import Server, create_token, wait_for


@pytest.fixture(scope="module")
def cluster():
    from distributed import LocalCluster

    with LocalCluster(
        processes=True, n_workers=1, threads_per_worker=1, dashboard_address=None
    ) as c:
        yield c


def test_runs_and_batches_on_a_dask_cluster(cluster, tmp_path):
    data = tmp_path / "data"
    server = Server(data, ("--dask", cluster.scheduler_address))
    server.tokens = {"alice": create_token(data, "alice")}
    server.start()
    spec = '[base]\nworld = "analytic"\nduration = 1.0\n[axes]\nseed = [0, 1]\n'
    try:
        with server.client() as c:
            run_id = c.post("/runs", json={"world": "analytic", "duration": 2.0}).json()["id"]
            batch = c.post("/batches", content=spec,
                           headers={"content-type": "application/toml"}).json()["id"]  # fmt: skip
            job = wait_for(c, f"/runs/{run_id}", timeout=60)
            assert job["status"] == "done", job
            summary = c.get(f"/runs/{run_id}/summary").json()
            assert summary["duration_s"] == pytest.approx(2.0, abs=0.011)
            assert summary["verdict"] == "pass"
            assert (data / "runs" / run_id / "log.mcap").is_file()  # shipped back, renamed
            job = wait_for(c, f"/batches/{batch}", timeout=60)
            assert job["status"] == "done" and job["counts"]["ok"] == 2, job
    finally:
        assert server.stop() == 0
