"""SIGINT and SIGTERM on real `bas-acc run` and `bas-acc batch` processes.

Each test starts the command as a subprocess with TMPDIR pointed at an empty
folder, signals it once it is running, and then checks what it left: the exit
code (130 / 143) within seconds, one line on stderr, a complete log whose last
step is whole on every per-step topic and whose `end` event says
`interrupted`, no temporary folder, and for a batch the rows kept and a
`--resume` that finishes the rest.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from bas_acc.log import read_log

ROOT = Path(__file__).resolve().parents[1]
PER_STEP = ("/ego/state", "/acc/bas", "/acc/control")  # and /disturbance in a disturbed run
WITH_LEAD = ("/lead/state", "/acc/gap")


def _env(tmpdir: Path) -> dict[str, str]:
    tmpdir.mkdir(exist_ok=True)
    path = os.pathsep.join([str(ROOT), *filter(None, [os.environ.get("PYTHONPATH")])])
    return dict(os.environ, TMPDIR=str(tmpdir), PYTHONPATH=path, PYTHONUNBUFFERED="1")


def _wait_for(condition, proc: subprocess.Popen, what: str, timeout: float = 60.0) -> None:
    deadline = time.monotonic() + timeout
    while not condition():
        assert proc.poll() is None, f"ended with code {proc.returncode} before {what}"
        assert time.monotonic() < deadline, f"no {what} within {timeout} s"
        time.sleep(0.005)


def _stop(proc: subprocess.Popen, signum: int) -> tuple[float, str, str]:
    """Send ``signum``; return how long the process took to exit, its stdout and stderr."""
    t0 = time.monotonic()
    proc.send_signal(signum)
    try:
        out, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    return time.monotonic() - t0, out, err


def _check_whole_log(path: Path, signame: str, disturbed: bool = False) -> None:
    """``disturbed``: the run had a disturbance, so it wrote /disturbance (else left it out)."""
    log = read_log(path)
    assert not log.truncated, log.warnings
    ends = [e for e in log.events if e["kind"] == "end"]
    assert len(ends) == 1 and ends[0]["detail"]["reason"] == "interrupted", ends
    assert ends[0]["detail"]["signal"] == signame
    steps = ends[0]["detail"]["steps"]
    topics = PER_STEP + WITH_LEAD + (("/disturbance",) if disturbed else ())
    counts = {t: log.counts[t] for t in topics}
    assert set(counts.values()) == {steps + 1}, counts  # no topic lacks the last step
    assert disturbed or log.counts["/disturbance"] == 0
    last = {t: float(log.topic(t)["t"][-1]) for t in topics}
    assert len(set(last.values())) == 1 and ends[0]["t"] == pytest.approx(last["/ego/state"])


# the SIGINT runs have a disturbance (their /disturbance must be whole too), the SIGTERM ones
# none (they leave /disturbance out)
DISTURBANCE = ("--disturbance", "sensor_D:gauss(sigma=0.1, clip=0.3)", "--seed", "1")


@pytest.mark.parametrize(
    ("world", "signum", "code", "disturbed"),
    [
        ("analytic", signal.SIGINT, 130, True),
        ("analytic", signal.SIGTERM, 143, False),
        ("sumo", signal.SIGINT, 130, True),
        ("sumo", signal.SIGTERM, 143, False),
    ],
)
def test_a_signal_ends_the_run_after_a_whole_step_with_a_complete_log(
    tmp_path, world, signum, code, disturbed
):
    out = tmp_path / "run.mcap"
    tmpdir = tmp_path / "tmp"
    cmd = [sys.executable, "-m", "bas_acc.cli", "run", "--world", world, "--duration", "3000",
           "--out", str(out), "--json", *(DISTURBANCE if disturbed else ())]  # fmt: skip
    proc = subprocess.Popen(
        cmd, env=_env(tmpdir), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    _wait_for(out.exists, proc, "log file")
    time.sleep(0.3)  # some steps into the run
    took, stdout, stderr = _stop(proc, signum)
    name = signal.Signals(signum).name
    assert proc.returncode == code, stderr
    assert took < 10, f"took {took:.1f} s to stop"
    assert stderr.count("\n") == 1 and "Traceback" not in stderr, stderr
    assert stderr.startswith(f"error: interrupted by {name} at t=")
    assert stderr.rstrip().endswith(f"the log is complete: {out}")
    summary = json.loads(stdout)  # the summary is still printed, marked interrupted
    assert summary["end_reason"] == "interrupted" and summary["truncated"] is False
    assert 0 < summary["duration_s"] < 3000
    _check_whole_log(out, name, disturbed)
    assert list(tmpdir.iterdir()) == []  # SUMO's temporary folder is gone


@pytest.mark.parametrize(("signum", "code"), [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_a_signal_while_sumo_starts_ends_cleanly(tmp_path, signum, code):
    out = tmp_path / "run.mcap"
    tmpdir = tmp_path / "tmp"
    cmd = [sys.executable, "-m", "bas_acc.cli", "run", "--world", "sumo", "--duration", "30",
           "--out", str(out)]  # fmt: skip
    proc = subprocess.Popen(
        cmd, env=_env(tmpdir), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    # SUMO's temporary folder appears just before libsumo starts SUMO: signal then
    _wait_for(lambda: any(tmpdir.iterdir()), proc, "SUMO temporary folder", timeout=60)
    took, _, stderr = _stop(proc, signum)
    assert proc.returncode == code, stderr
    assert took < 10
    assert stderr.count("\n") == 1 and "Traceback" not in stderr, stderr
    name = signal.Signals(signum).name
    assert stderr == f"error: interrupted by {name} while SUMO was starting (no log written)\n"
    assert list(tmpdir.iterdir()) == [] and not out.exists()


BATCH = """
[base]
world = "analytic"
controller = "pidb"
[axes]
duration = [1.0, 300.0]   # two short runs finish first; the long ones are running
seed = { range = [0, 2] }
"""


@pytest.mark.parametrize(("signum", "code"), [(signal.SIGTERM, 143)])
def test_a_signal_stops_the_batch_keeps_its_rows_and_resume_finishes(tmp_path, signum, code):
    spec = tmp_path / "grid.toml"
    spec.write_text(BATCH)
    out = tmp_path / "b"
    tmpdir = tmp_path / "tmp"
    cmd = [sys.executable, "-m", "bas_acc.cli", "batch", str(spec), "--workers", "2", "-o",
           str(out)]  # fmt: skip
    proc = subprocess.Popen(
        cmd, env=_env(tmpdir), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    _wait_for(lambda: any((out / "results").glob("*.json")), proc, "first row")
    took, _, stderr = _stop(proc, signum)
    assert proc.returncode == code, stderr
    assert took < 10
    assert stderr.count("\n") == 1 and "Traceback" not in stderr, stderr
    assert stderr.startswith(f"error: interrupted by {signal.Signals(signum).name} after ")
    assert stderr.rstrip().endswith("(finished runs are kept; --resume goes on)")
    rows = pq.read_table(out / "results.parquet").to_pylist()
    stored = sorted(p.stem for p in (out / "results").glob("*.json"))
    assert 1 <= len(rows) < 4 and sorted(r["id"] for r in rows) == stored
    assert {r["duration"] for r in rows} == {1.0} and {r["status"] for r in rows} == {"ok"}
    assert not list(out.rglob("*.tmp")) and list(tmpdir.iterdir()) == []
    for mcap in (out / "runs").glob("*.mcap"):  # only the finished runs' logs
        assert mcap.stem in stored and not read_log(mcap).truncated
    res = subprocess.run(
        [*cmd, "--resume", "--json"], env=_env(tmpdir), capture_output=True, text=True, timeout=120
    )
    assert res.returncode == 0, res.stderr
    summary = json.loads(res.stdout)
    assert (summary["ok"], summary["skipped"], summary["ran"]) == (4, len(rows), 4 - len(rows))
    final = pq.read_table(out / "results.parquet").to_pylist()
    assert {r["id"] for r in rows} <= {r["id"] for r in final} and len(final) == 4
    assert all(r["end_reason"] == "duration" for r in final)
