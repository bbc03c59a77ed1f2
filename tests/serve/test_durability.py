"""SIGKILL the server mid-run and mid-batch, start it again on the same folder: nothing is lost."""

from __future__ import annotations

import subprocess
import time

from conftest import CLI, Server, alive, create_token, wait_for, worker_pids_of

SPEC = """[batch]
name = "kill"
[base]
world = "analytic"
duration = 60.0
[axes]
seed = [0, 1, 2, 3, 4, 5]
"""
_SAME = ("run", "id", "seed", "world", "scenario", "controller", "status", "error")


def test_sigkill_and_restart_finishes_every_job(tmp_path):
    import pyarrow.csv as pacsv

    data = tmp_path / "data"
    server = Server(data, ("--workers", "1"))
    server.tokens = {"alice": create_token(data, "alice")}
    server.start()
    toml = {"content-type": "application/toml"}
    try:
        with server.client() as c:
            first = c.post("/runs", json={"world": "analytic", "duration": 900.0}).json()["id"]
            second = c.post("/runs", json={"world": "analytic", "duration": 1.0}).json()["id"]
            batch = c.post("/batches", content=SPEC, headers=toml).json()["id"]
            deadline = time.monotonic() + 60
            while True:
                run, job = c.get(f"/runs/{first}").json(), c.get(f"/batches/{batch}").json()
                if run["progress"] > 0 and (job["counts"] or {}).get("done", 0) >= 1:
                    break
                assert time.monotonic() < deadline, (run, job)
                time.sleep(0.05)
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
    assert job["counts"]["done"] < 6, job  # it was killed mid-batch
    assert not (data / "runs" / first / "log.mcap").exists()
    server.start()
    try:
        with server.client() as c:
            done = [wait_for(c, f"/runs/{i}", timeout=90) for i in (first, second)]
            assert [j["status"] for j in done] == ["done", "done"], done
            assert [j["attempts"] for j in done] == [2, 1]  # the first ran again, once
            assert c.get(f"/runs/{first}/summary").json()["duration_s"] > 899.9
            job = wait_for(c, f"/batches/{batch}", timeout=90)
            assert job["status"] == "done" and job["counts"]["ok"] == 6, job
            table = c.get(f"/batches/{batch}/table").content
    finally:
        assert server.stop() == 0
    spec = tmp_path / "kill.toml"
    spec.write_text(SPEC)
    clean = tmp_path / "clean"
    subprocess.run([*CLI, "batch", str(spec), "-o", str(clean), "--workers", "1", "--json"],
                   check=True, capture_output=True, timeout=120)  # fmt: skip
    served = pacsv.read_csv(__import__("io").BytesIO(table)).to_pylist()
    local = pacsv.read_csv(clean / "results.csv").to_pylist()
    assert len(served) == len(local) == 6
    for a, b in zip(served, local, strict=True):
        assert {k: a[k] for k in _SAME} == {k: b[k] for k in _SAME}
        for key in ("min_h_m", "max_abs_z", "final_speed_mps", "violations_count"):
            assert a[key] == b[key], key  # the same runs: the same numbers
