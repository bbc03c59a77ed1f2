"""The rest of the hostile list: a Dask cluster that loses its only worker, OpenACC times
closer than a microsecond, disturbance periods faster than the loop, a wrong type in a run
TOML under a command-line override, and the replayed lead's first speed printed in full.

Real ``bas-acc`` processes for the command line; each bad input is one ``error:`` line on
stderr, exit 2, nothing written.
"""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from bas_acc.config import resolve_run_config
from bas_acc.datasets import read_openacc
from bas_acc.errors import ConfigError

ROOT = Path(__file__).resolve().parents[1]
OPENACC = (
    "Date,2019-07-04\nVehicle_order,A,B\nNumber_of_vehicles,2\nACC,1\nDistance_setting,short\n"
    "Time,Speed1,IVS1,Speed2\n"
)


def bas_acc(*args: object, cwd: Path, **kw) -> subprocess.Popen[str] | subprocess.CompletedProcess:
    """``bas-acc ARGS`` in a real process (``Popen`` with ``popen=True``)."""
    path = os.pathsep.join([str(ROOT), *filter(None, [os.environ.get("PYTHONPATH")])])
    cmd = [sys.executable, "-m", "bas_acc.cli", *map(str, args)]
    env = dict(os.environ, PYTHONPATH=path)
    if kw.pop("popen", False):
        return subprocess.Popen(cmd, env=env, cwd=cwd, text=True, stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE)  # fmt: skip
    return subprocess.run(cmd, env=env, cwd=cwd, capture_output=True, text=True, timeout=120)


def one_line(res: subprocess.CompletedProcess[str], message: str) -> None:
    """Exit 2, nothing on stdout, and exactly ``error: MESSAGE`` on stderr."""
    assert res.returncode == 2, res.stderr
    assert res.stdout == ""
    assert re.fullmatch(re.escape(f"error: {message}") + "\n", res.stderr), res.stderr


def test_a_dask_cluster_that_loses_its_only_worker_stops_within_seconds(tmp_path):
    """A real scheduler, one real worker process killed mid-run: one line, exit 2, no hang."""
    from distributed import Client, LocalCluster

    from bas_acc.batch.cluster import NO_WORKERS_S

    spec = tmp_path / "spec.toml"  # two runs of about a minute each: the kill comes first
    spec.write_text(
        '[base]\nworld = "analytic"\nduration = 20000.0\nlog_rate = 1.0\n[axes]\nseed = [0, 1]\n'
    )
    with (
        LocalCluster(n_workers=0, processes=True, dashboard_address=None) as cluster,
        Client(cluster.scheduler_address) as client,
    ):
        address = cluster.scheduler_address
        worker = subprocess.Popen(
            [sys.executable, "-m", "distributed.cli.dask_worker", address, "--no-nanny",
             "--nthreads", "1", "--no-dashboard"],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
        )  # fmt: skip
        batch = bas_acc("batch", spec, "--scheduler", address, "-o", "out", cwd=tmp_path,
                        popen=True)  # fmt: skip  # starts while the worker does
        try:
            client.wait_for_workers(1, timeout=60)
            (name,) = client.nthreads()
            deadline = time.monotonic() + 60
            while not any(client.processing().values()) and time.monotonic() < deadline:
                time.sleep(0.1)
            assert any(client.processing().values()), "the run never started"
            os.kill(worker.pid, signal.SIGKILL)
            killed = time.monotonic()
            out, err = batch.communicate(timeout=60)
            waited = time.monotonic() - killed
        finally:
            worker.kill()
            worker.wait()
            if batch.poll() is None:
                batch.kill()
    assert batch.returncode == 2, err
    assert err == (
        f"error: the Dask cluster has no workers left (worker {name} died); 2 runs not "
        "finished: start workers and rerun with --resume\n"
    )
    assert NO_WORKERS_S <= waited < NO_WORKERS_S + 10  # seconds, not minutes


def test_openacc_times_closer_than_a_microsecond_are_refused(tmp_path):
    csv = tmp_path / "close.csv"
    csv.write_text(OPENACC + "0.0,11,60,12\n1e-10,11.2,60,12\n0.2,11.3,60,12\n")
    message = (
        f"{csv.name}: line 8: Time must grow by at least 1e-06 s a sample, got 1e-10 after 0.0"
    )
    with pytest.raises(ConfigError, match=re.escape(f"{csv.parent}/{message}")):
        read_openacc(csv)
    res = bas_acc("run", "--world", "analytic", "--lead", f"openacc(path={csv.name}, vehicle=1)",
                  "--no-record", cwd=tmp_path)  # fmt: skip
    one_line(res, message)  # no numpy warnings, no 5e-09-s run
    # a microsecond apart is a recording (if an odd one)
    csv.write_text(OPENACC + "0.0,11,60,12\n1e-6,11,60,12\n0.2,11.3,60,12\n")
    assert read_openacc(csv).t[1] == pytest.approx(1e-6)


def test_disturbance_periods_are_checked_like_the_lead_sinusoid(tmp_path):
    spec = "actuator:sine(amp=1, period=1e-308)"
    toml = tmp_path / "run.toml"
    toml.write_text(f'world = "analytic"\nduration = 1.0\ndisturbances = ["{spec}"]\n')
    res = bas_acc("run", "--config", toml, "--no-record", cwd=tmp_path)
    one_line(
        res,
        "disturbance sine period must be at least 2*dt=0.02 s (the control period cannot "
        f"follow a faster signal), got period=1e-308 in '{spec}'",
    )
    lead = "lead sinusoid period must be at least 2*dt=0.002 s (the control period cannot"
    with pytest.raises(ConfigError, match=re.escape(lead)):  # the same rule, the same words
        resolve_run_config(world="analytic", dt=0.001, lead="sinusoid(period=0.0015)")
    for bad in (
        "actuator:pulse(amp=1, period=0.015, width=0.01)",
        "lead:stopgo(period=0.01, amp=1)",
    ):
        with pytest.raises(ConfigError, match=r"period must be at least 2\*dt=0\.02 s"):
            resolve_run_config(world="analytic", duration=1.0, disturbances=[bad])
    fast = "sensor_D:sine(amp=1, period=0.02)"  # 2·dt exactly: allowed
    assert resolve_run_config(world="analytic", duration=1.0, disturbances=[fast]).disturbances == (
        fast,
    )


def test_a_wrong_type_in_a_run_toml_is_refused_under_an_override(tmp_path):
    toml = tmp_path / "run.toml"
    toml.write_text('world = "analytic"\nduration = 1.0\nout = 9\n')
    before = toml.read_bytes()
    res = bas_acc("run", "--config", toml.name, "--out", "x.mcap", cwd=tmp_path)
    one_line(res, "run.toml: out must be a non-empty string, got out=9")
    assert toml.read_bytes() == before and sorted(p.name for p in tmp_path.iterdir()) == [
        "run.toml"
    ]


def test_the_replayed_lead_speed_is_printed_in_full_and_pastes(tmp_path, monkeypatch):
    v0 = 11.127171558284447
    csv = tmp_path / "lead.csv"
    csv.write_text(OPENACC + f"0.0,{v0!r},60,12\n0.1,11.2,60,12\n0.2,11.3,60,12\n")
    lead = f"openacc(path={csv.name}, vehicle=1)"
    res = bas_acc("run", "--world", "analytic", "--lead", lead, "--initial", "11.1272,12,60",
                  "--no-record", cwd=tmp_path)  # fmt: skip
    one_line(
        res,
        f"initial V_LEAD=11.1272 m/s contradicts lead {lead}, which starts at "
        "11.127171558284447 m/s; give one of them",
    )
    printed = re.search(r"which starts at (\S+) m/s", res.stderr).group(1)
    assert float(printed) == v0  # exact, not rounded
    monkeypatch.chdir(tmp_path)  # the lead's path is relative, as typed
    cfg = resolve_run_config(world="analytic", lead=lead, initial=f"{printed},12,60")
    assert cfg.initial == (v0, 12.0, 60.0)
