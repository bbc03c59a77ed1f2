"""Where a log goes: `run --out` refused before anything starts, and write errors as one line.

Real processes and real files: /dev/full for a disk that is full from the first
byte, RLIMIT_FSIZE for a file that cannot grow past 200 kB (the write fails in
the middle of the run); no fake streams.
"""

from __future__ import annotations

import os
import resource
import signal
import subprocess
import sys
from pathlib import Path

import pytest
import typer
from typer.testing import CliRunner

from bas_acc.cli.common import one_line_errors
from bas_acc.cosim.scenarios import load_scenario
from bas_acc.log import read_log

ROOT = Path(__file__).resolve().parents[2]
PAPER_NET = load_scenario("paper").sumocfg.parent / "paper.net.xml"


def _run(args: list[str], tmp: Path, **kw) -> subprocess.CompletedProcess[str]:
    (tmp / "tmp").mkdir(exist_ok=True)
    path = os.pathsep.join([str(ROOT), *filter(None, [os.environ.get("PYTHONPATH")])])
    env = dict(os.environ, PYTHONPATH=path, TMPDIR=str(tmp / "tmp"))
    return subprocess.run(
        [sys.executable, "-m", "bas_acc.cli", "run", *args],
        env=env, cwd=tmp, capture_output=True, text=True, timeout=120, **kw,
    )  # fmt: skip


@pytest.mark.parametrize(
    ("out", "message"),
    [
        ("/proc/x/y.mcap", "error: out must be a writable path, got out='/proc/x/y.mcap' "
                           "(cannot create '/proc/x': No such file or directory)"),
        ("FILE/x.mcap", "error: out must be a path in a folder, got out='FILE/x.mcap' "
                        "('FILE' is a file)"),
        ("DIR", "error: out must be a file path, got out='DIR' (a folder)"),
        (str(PAPER_NET), f"error: out must not be an input file, got out='{PAPER_NET}' (the "
                         f"input '{PAPER_NET}'); refusing to write over it"),
        ("/dev/full", "error: out must be a regular file or a new path (an MCAP log is "
                      "written with seeks), got out='/dev/full' (a character device)"),
    ],
)  # fmt: skip
def test_an_unwritable_out_is_one_line_and_exit_2(tmp_path, out, message):
    (tmp_path / "FILE").write_text("mine\n")
    (tmp_path / "DIR").mkdir()
    before = PAPER_NET.read_bytes()
    res = _run(["--world", "sumo", "--duration", "2", "--out", out], tmp_path)
    assert res.returncode == 2, res.stderr
    assert res.stderr == message + "\n"
    assert res.stdout == ""
    assert (tmp_path / "FILE").read_text() == "mine\n" and PAPER_NET.read_bytes() == before
    assert list((tmp_path / "tmp").iterdir()) == []  # SUMO never started, or cleaned up


def _limit_file_size() -> None:
    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # the write then fails with EFBIG
    resource.setrlimit(resource.RLIMIT_FSIZE, (200_000, 200_000))


def test_a_write_failing_mid_run_is_one_line_and_leaves_a_log_that_is_not_complete(tmp_path):
    out = tmp_path / "run.mcap"
    res = _run(
        ["--world", "analytic", "--duration", "100", "--out", str(out)],
        tmp_path,
        preexec_fn=_limit_file_size,
    )
    assert res.returncode == 2, res.stderr
    assert res.stderr == f"error: cannot write log '{out}': File too large\n"
    assert 0 < out.stat().st_size <= 200_000
    log = read_log(out)
    assert log.truncated  # no footer: it does not look complete
    assert 1.0 < log.duration_s < 100.0  # written up to the failure
    assert not [e for e in log.events if e["kind"] == "end"]


@pytest.mark.parametrize(
    ("exc", "line"),
    [
        (OSError(28, "No space left on device", "/x/results.csv"),
         "error: '/x/results.csv': No space left on device"),
        (PermissionError(13, "Permission denied", "/x/a", None, "/x/b"),
         "error: '/x/a' -> '/x/b': Permission denied"),
        (OSError("something odd"), "error: something odd"),
    ],
)  # fmt: skip
def test_one_line_errors_turns_an_os_error_into_one_line_and_exit_2(exc, line):
    app = typer.Typer()

    @app.command()
    @one_line_errors
    def write() -> None:
        raise exc

    res = CliRunner().invoke(app, [])
    assert res.exit_code == 2
    assert res.stderr == line + "\n"


def test_run_takes_o_like_every_command_that_writes(tmp_path):
    done = _run(["--world", "analytic", "--duration", "0.5", "-o", "short.mcap"], tmp_path)
    assert done.returncode == 0, done.stderr
    log = read_log(tmp_path / "short.mcap")
    assert log.events[-1]["kind"] == "end" and log.events[-1]["t"] == pytest.approx(0.5)
