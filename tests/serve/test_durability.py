"""SIGKILL the server mid-run and mid-batch, start it again on the same folder: nothing is lost."""

from __future__ import annotations

import io
import subprocess
import time
from pathlib import Path

import pytest
from serve_helpers import (
    BACKENDS,
    CLI,
    Server,
    alive,
    create_token,
    database_args,
    wait_for,
    worker_pids_of,
)

SPEC = """[batch]
name = "kill"
[base]
world = "analytic"
duration = 100.0
[axes]
seed = [0, 1, 2, 3, 4, 5, 6, 7]
"""
_SAME = ("run", "id", "seed", "world", "scenario", "controller", "status", "error")


@pytest.fixture(scope="module")
def clean_table(tmp_path_factory) -> Path:
    """The table of the same spec by ``bas-acc batch``, never interrupted."""
    folder = tmp_path_factory.mktemp("clean")
    spec = folder / "kill.toml"
    spec.write_text(SPEC)
    subprocess.run([*CLI, "batch", str(spec), "-o", str(folder / "out"), "--workers", "1"],
                   check=True, capture_output=True, timeout=120)  # fmt: skip
    return folder / "out" / "results.csv"


@pytest.mark.parametrize("backend", BACKENDS)
def test_sigkill_and_restart_finishes_every_job(backend, request, tmp_path, clean_table):
    import pyarrow.csv as pacsv

    data = tmp_path / "data"
    db = database_args(backend, request)
    server = Server(data, ("--workers", "1", *db))
    server.tokens = {"alice": create_token(data, "alice", db)}
    server.start()
    toml = {"content-type": "application/toml"}
    try:
        with server.client() as c:
            batch = c.post("/batches", content=SPEC, headers=toml).json()["id"]
            deadline = time.monotonic() + 60
            while (c.get(f"/batches/{batch}").json()["counts"] or {}).get("done", 0) < 1:
                assert time.monotonic() < deadline  # its workers started, a row is stored
                time.sleep(0.05)
            first = c.post("/runs", json={"world": "analytic", "duration": 600.0}).json()["id"]
            second = c.post("/runs", json={"world": "analytic", "duration": 1.0}).json()["id"]
            while c.get(f"/runs/{first}").json()["progress"] == 0:
                assert time.monotonic() < deadline
                time.sleep(0.05)
            job = c.get(f"/batches/{batch}").json()
            assert c.get(f"/runs/{second}").json()["status"] == "queued"
        workers = worker_pids_of(server.proc.pid)
        assert len(workers) == 2  # the run's, the batch's
        server.kill()
        deadline = time.monotonic() + 10
        while any(alive(p) for p in workers):  # they die with their server
            assert time.monotonic() < deadline
            time.sleep(0.05)
    finally:
        if server.proc.poll() is None:
            server.stop()
    assert job["counts"]["done"] < 8, job  # it was killed mid-batch
    assert not (data / "runs" / first / "log.mcap").exists()
    server.start()
    try:
        with server.client() as c:
            done = [wait_for(c, f"/runs/{i}", timeout=90) for i in (first, second)]
            assert [j["status"] for j in done] == ["done", "done"], done
            assert [j["attempts"] for j in done] == [2, 1]  # the first ran again, once
            assert c.get(f"/runs/{first}/summary").json()["duration_s"] > 599.9
            job = wait_for(c, f"/batches/{batch}", timeout=90)
            assert job["status"] == "done" and job["counts"]["ok"] == 8, job
            table = c.get(f"/batches/{batch}/table").content
            last = c.post("/runs", json={"world": "analytic", "duration": 3600.0}).json()["id"]
            while c.get(f"/runs/{last}").json()["progress"] == 0:
                time.sleep(0.05)
    finally:
        assert server.stop() == 0  # SIGTERM: a clean stop
    from bas_acc.serve.db import Store, default_url

    store = Store(db[1] if db else default_url(data))
    job = store.job(last)
    store.close()
    assert job.status == "queued" and job.started_at is None  # it runs again at the next start
    served = pacsv.read_csv(io.BytesIO(table)).to_pylist()
    local = pacsv.read_csv(clean_table).to_pylist()
    assert len(served) == len(local) == 8
    for a, b in zip(served, local, strict=True):
        assert {k: a[k] for k in _SAME} == {k: b[k] for k in _SAME}
        for key in ("min_h_m", "max_abs_z", "final_speed_mps", "violations_count"):
            assert a[key] == b[key], key  # the same runs: the same numbers
