"""bas-acc serve over real HTTP: runs, their results, tokens, bad input, cancel, batches."""

from __future__ import annotations

import hashlib
import io
import json
import re
import subprocess
import time
from pathlib import Path

import pytest
from serve_helpers import CLI, wait_for

RUN = {"world": "analytic", "duration": 2.0}
_CLI: dict[tuple[str, ...], subprocess.CompletedProcess] = {}


def cli(*args: str) -> subprocess.CompletedProcess:
    """``bas-acc ARGS`` once per session (both databases' servers compare with the same)."""
    if args not in _CLI:
        _CLI[args] = subprocess.run([*CLI, *args], capture_output=True, text=True, timeout=60)
    return _CLI[args]


def downloaded(content: bytes, tmp_path_factory) -> Path:
    """The log saved under its hash: the same log is the same file (runs are deterministic)."""
    path = tmp_path_factory.getbasetemp() / f"{hashlib.sha256(content).hexdigest()[:16]}.mcap"
    path.write_bytes(content)
    return path


@pytest.fixture(scope="module")
def done_run(server):
    with server.client() as c:
        r = c.post("/runs", json=RUN)
        assert r.status_code == 202, r.text
        job = wait_for(c, f"/runs/{r.json()['id']}")
    assert job["status"] == "done", job
    return job


def test_token_create_stores_only_the_hash(server):
    from sqlalchemy import create_engine, text

    engine = create_engine(server.database)
    with engine.connect() as conn:
        rows = conn.execute(text("select name, hash from tokens")).fetchall()
    engine.dispose()
    assert sorted(n for n, _ in rows) == ["alice", "bob"]
    for name, digest in rows:
        secret = server.tokens[name]
        assert len(secret) >= 43
        assert digest == hashlib.sha256(secret.encode()).hexdigest()
    if server.backend == "sqlite":  # the secret is nowhere in the database's files
        files = [server.data / "bas_acc.db", *server.data.glob("bas_acc.db-*")]
        raw = b"".join(p.read_bytes() for p in files)
        assert not any(s.encode() in raw for s in server.tokens.values())


def test_health_needs_no_token_and_the_rest_does(server):
    with server.client(None) as anon:
        assert anon.get("/health").json()["status"] == "ok"
        routes = (("GET", "/runs"), ("POST", "/runs"), ("GET", "/scenarios"),
                  ("GET", "/batches"), ("DELETE", "/runs/0123456789abcdef"))  # fmt: skip
        for method, path in routes:
            r = anon.request(method, path)
            assert r.status_code == 401, (method, path, r.text)
            assert r.headers["www-authenticate"] == "Bearer"
        token = server.tokens["alice"]
        wrong = token[:-1] + ("x" if token[-1] != "x" else "y")
        for header in (f"Bearer {wrong}", token, f"Basic {token}", "Bearer"):
            assert anon.get("/runs", headers={"Authorization": header}).status_code == 401
        assert "/runs/{job_id}/summary" in anon.get("/openapi.json").json()["paths"]


def test_summary_over_http_is_inspect_json_of_the_downloaded_log(
    server, done_run, tmp_path_factory
):
    with server.client() as c:
        log = c.get(f"/runs/{done_run['id']}/log")
        assert log.status_code == 200
        summary = c.get(f"/runs/{done_run['id']}/summary").json()
    path = downloaded(log.content, tmp_path_factory)
    out = cli("inspect", "--json", str(path))
    assert out.returncode == 0, out.stderr
    local = json.loads(out.stdout)
    assert summary.pop("path") == "log.mcap" and local.pop("path") == str(path)
    assert summary == local
    assert summary["duration_s"] == pytest.approx(2.0, abs=0.011)
    assert summary["config"]["world"] == "analytic"


def test_log_answers_range_requests(server, done_run):
    with server.client() as c:
        whole = c.get(f"/runs/{done_run['id']}/log").content
        part = c.get(f"/runs/{done_run['id']}/log", headers={"Range": "bytes=0-7"})
        tail = c.get(f"/runs/{done_run['id']}/log", headers={"Range": "bytes=-8"})
    assert whole[:8] == b"\x89MCAP0\r\n" and whole[-8:] == b"\x89MCAP0\r\n"  # the MCAP magic
    assert part.status_code == 206 and part.content == whole[:8]
    assert part.headers["content-range"] == f"bytes 0-7/{len(whole)}"
    assert tail.status_code == 206 and tail.content == whole[-8:]


def test_check_is_the_verdict_of_bas_acc_check(server, done_run, tmp_path_factory):
    from junitparser import JUnitXml

    with server.client() as c:
        verdict = c.get(f"/runs/{done_run['id']}/check").json()
        xml = c.get(f"/runs/{done_run['id']}/check", params={"junit": 1})
        path = downloaded(c.get(f"/runs/{done_run['id']}/log").content, tmp_path_factory)
    out = cli("check", str(path))
    assert out.returncode == 0, out.stderr
    assert verdict["verdict"] == "pass" and verdict["unjudgeable_reasons"] == []
    assert verdict["line"] == out.stdout.strip().replace(str(path), "log.mcap")
    as_json = json.loads(cli("check", "--json", str(path)).stdout)["logs"][0]
    assert verdict == {**as_json, "path": "log.mcap", "line": verdict["line"]}
    assert xml.headers["content-type"].startswith("application/xml")
    suite = next(iter(JUnitXml.fromstring(xml.content)))
    cases = list(suite)
    assert [c.name for c in cases] == ["log.mcap"] and cases[0].is_passed


def test_plot_is_a_png(server, done_run):
    from PIL import Image

    with server.client() as c:
        r = c.get(f"/runs/{done_run['id']}/plot")
    assert r.headers["content-type"] == "image/png"
    image = Image.open(io.BytesIO(r.content))
    assert image.format == "PNG" and image.width > 300 and image.height > 300


def test_a_token_sees_only_its_own_jobs(server, done_run):
    run_id = done_run["id"]
    with server.client("bob") as bob:
        for path in ("", "/summary", "/log", "/check", "/plot"):
            r = bob.get(f"/runs/{run_id}{path}")
            assert r.status_code == 404, (path, r.text)
            assert r.json()["detail"] == f"no run {run_id!r}"
        assert bob.delete(f"/runs/{run_id}").status_code == 404
        assert run_id not in [j["id"] for j in bob.get("/runs").json()["runs"]]
        assert bob.get("/runs/nonsense").status_code == 404
    with server.client() as alice:
        assert run_id in [j["id"] for j in alice.get("/runs").json()["runs"]]
        assert alice.get(f"/batches/{run_id}").status_code == 404  # a run is not a batch


REFUSED = [
    ({"world": "analytic", "out": "/tmp/x.mcap"}, "out is a path on the server"),
    ({"world": "sumo", "sumo_config": "/etc/x.sumocfg"}, "sumo_config names a file on the server"),
    ({"world": "analytic", "lead": "cycle(path=/etc/passwd)"}, "lead reads a file on the server"),
    ({"world": "analytic", "lead": "mcap( path = x.mcap)"}, "lead reads a file on the server"),
    ({"world": "analytic", "lead": "openacc(vehicle=2, path=a.csv)"}, "lead reads a file"),
    ({"world": "analytic", "scenario": "/etc"}, "scenario must be the name of a bundled scenario"),
    ({"world": "analytic", "scenario": "../x"}, "scenario must be the name of a bundled"),
    ({"world": "analytic", "controller": "os:system"}, "controller must be a registered name"),
    ({"world": "json:loads"}, "world must be a registered name"),
    ({"world": "analytic", "record": False}, "record must be true on the server"),
    ({"world": "analytic", "duration": 5000}, "duration must be at most 3600 s on this server"),
    ({"world": "analytic", "duration": 1000, "dt": 0.0001},
     "duration/dt must be at most 1000000 steps on this server"),
]  # fmt: skip


@pytest.mark.parametrize(("keys", "message"), REFUSED)
def test_a_client_names_no_server_path_and_stays_in_the_limits(server, keys, message):
    with server.client() as c:
        before = len(c.get("/runs").json()["runs"])
        r = c.post("/runs", json=keys)
        assert r.status_code == 422, r.text
        assert r.json()["detail"].startswith(message)
        assert len(c.get("/runs").json()["runs"]) == before  # nothing queued


def test_bad_input_is_the_cli_message_and_nothing_is_queued(server):
    out = cli("run", "--world", "analytic", "--tau", "-1", "--no-record")
    assert out.returncode == 2
    cli_line = out.stderr.strip().removeprefix("error: ")
    assert "tau_d" in cli_line
    with server.client() as c:
        before = len(c.get("/runs").json()["runs"])
        r = c.post("/runs", json={"world": "analytic", "tau_d": -1.0})
        assert r.status_code == 422 and r.json()["detail"] == cli_line
        unknown = c.post("/runs", json={"world": "analytic", "speed_limit": 3})
        assert unknown.status_code == 422
        assert unknown.json()["detail"].startswith("unknown run option 'speed_limit'; allowed: ")
        malformed = c.post(
            "/runs", content=b'{"world": ', headers={"content-type": "application/json"}
        )
        assert malformed.status_code == 400
        assert malformed.json()["detail"].startswith("the body is not valid JSON")
        assert c.post("/runs", json=[1, 2]).status_code == 422
        big = c.post("/runs", json={"world": "analytic", "lead": "x" * 5000})
        assert big.status_code == 413
        assert big.json()["detail"] == "request body must be at most 4096 bytes"
        assert len(c.get("/runs").json()["runs"]) == before


def test_cancel_a_running_and_a_queued_run(server):
    long = {"world": "analytic", "duration": 3600.0}
    with server.client() as c:
        ids = [c.post("/runs", json=long).json()["id"] for _ in range(3)]  # 2 workers: 1 waits
        deadline = time.monotonic() + 30
        while sum(c.get(f"/runs/{i}").json()["progress"] > 0 for i in ids) < 2:
            assert time.monotonic() < deadline
            time.sleep(0.1)
        queued = next(i for i in ids if c.get(f"/runs/{i}").json()["status"] == "queued")
        r = c.delete(f"/runs/{queued}")
        assert r.status_code == 202 and r.json()["status"] == "cancelled"
        assert r.json()["reason"] == "cancelled before it started"
        running = [i for i in ids if i != queued]
        for i in running:
            assert c.delete(f"/runs/{i}").status_code == 202
        for i in running:
            job = wait_for(c, f"/runs/{i}", timeout=20)
            assert job["status"] == "cancelled" and job["reason"] == "cancelled while it ran"
            assert 0 < job["progress"] < 1
            assert c.get(f"/runs/{i}/log").status_code == 409
            assert not list((server.data / "runs" / i).glob("*.mcap*"))  # no log left
        assert c.delete(f"/runs/{queued}").status_code == 409
        assert c.get(f"/runs/{queued}").json()["started_at"] is None


def test_a_batch_runs_into_its_table(server):
    import pyarrow.csv as pacsv
    import pyarrow.parquet as pq

    spec = ('[batch]\nname = "grid"\n[base]\nworld = "analytic"\nduration = 1.0\n'
            '[axes]\ncontroller = ["pidb", "pid"]\nseed = { range = [0, 2] }\n')  # fmt: skip
    toml = {"content-type": "application/toml"}
    with server.client() as c:
        r = c.post("/batches", content=spec, headers=toml)
        assert r.status_code == 202 and r.json()["runs"] == 4, r.text
        wait_for(c, f"/batches/{r.json()['id']}", ("running", "done"), timeout=30)
        second = c.post("/batches", content=spec, headers=toml).json()["id"]  # waits its turn
        r2 = c.delete(f"/batches/{second}")
        assert r2.status_code == 202 and r2.json()["status"] == "cancelled", r2.text
        assert c.delete(f"/batches/{r.json()['id']}").status_code == 409  # running or done
        job = wait_for(c, f"/batches/{r.json()['id']}", timeout=60)
        assert job["status"] == "done", job
        assert job["counts"] == {"runs": 4, "ok": 4, "failed": 0, "timeout": 0, "missing": 0}
        csv = c.get(f"/batches/{job['id']}/table", params={"format": "csv"})
        parquet = c.get(f"/batches/{job['id']}/table", params={"format": "parquet"})
        assert c.get(f"/batches/{job['id']}/table", params={"format": "x"}).status_code == 422
        bad = c.post("/batches", content=spec.replace("1.0", "-1.0"), headers=toml)
        assert bad.status_code == 422
        assert bad.json()["detail"].startswith("batch.toml: run 1 (controller='pidb', seed=0): ")
        sneaky = spec + '[ranges]\nlead = ["mcap(path=/etc/passwd)"]\n'
        r = c.post("/batches", content=sneaky, headers=toml)
        assert r.status_code == 422 and r.json()["detail"].startswith(
            "batch.toml [ranges]: lead reads a file on the server"
        )
        assert c.post("/batches", content=spec).status_code == 415
        assert c.post("/batches", content="[base", headers=toml).status_code == 422
        with server.client("bob") as bob:
            assert bob.get(f"/batches/{job['id']}").status_code == 404
    rows = pacsv.read_csv(io.BytesIO(csv.content)).to_pylist()
    table = pq.read_table(io.BytesIO(parquet.content)).to_pylist()
    assert [r["id"] for r in rows] == [r["id"] for r in table] and len(rows) == 4
    assert {(r["controller"], r["seed"]) for r in rows} == {
        (c, s) for c in ("pidb", "pid") for s in (0, 1)
    }
    assert all(r["status"] == "ok" for r in rows)


def test_scenarios_and_controllers(server):
    out = cli("scenarios", "--json")
    listed = cli("controllers", "--json")
    with server.client() as c:
        assert c.get("/scenarios").json() == json.loads(out.stdout)
        served = c.get("/controllers").json()
    assert served == json.loads(listed.stdout)  # the same object as the command line's
    from bas_acc.controllers import CONTROLLERS

    names = [x["name"] for x in served["controllers"]]
    assert names == list(CONTROLLERS.names()) and "pidb" in names


def test_ids_are_hex(server, done_run):
    assert re.fullmatch(r"[0-9a-f]{16}", done_run["id"])


def test_a_worker_that_dies_fails_its_run_with_the_reason(server):
    import os
    import signal
    from pathlib import Path

    from serve_helpers import worker_pids_of

    with server.client() as c:
        run_id = c.post("/runs", json={"world": "analytic", "duration": 3600.0}).json()["id"]
        deadline = time.monotonic() + 30
        while c.get(f"/runs/{run_id}").json()["progress"] == 0:
            assert time.monotonic() < deadline
            time.sleep(0.05)

        def holds(pid: int) -> bool:  # the worker writing this run's log
            fds = Path(f"/proc/{pid}/fd")
            return any(run_id in os.readlink(fd) for fd in fds.iterdir())

        (pid,) = [p for p in worker_pids_of(server.proc.pid) if holds(p)]
        os.kill(pid, signal.SIGKILL)
        job = wait_for(c, f"/runs/{run_id}", timeout=20)
        assert job["status"] == "failed" and job["reason"] == "worker process died (signal 9)"
        assert not (server.data / "runs" / run_id / "log.mcap").exists()
        after = c.post("/runs", json={"world": "analytic", "duration": 1.0}).json()["id"]
        assert wait_for(c, f"/runs/{after}")["status"] == "done"  # the pool goes on
