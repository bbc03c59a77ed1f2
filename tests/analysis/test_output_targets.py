"""`export` and `plot` never write over an input, and never leave half a file that looks whole."""

from __future__ import annotations

import errno
import os
import shutil
import stat
from pathlib import Path

import pytest

from bas_acc.errors import ConfigError
from bas_acc.outputs import write_atomic


@pytest.fixture
def log_copy(pidb_short, tmp_path) -> Path:
    path = tmp_path / "run.mcap"
    shutil.copyfile(pidb_short, path)
    return path


def assert_one_line_exit_2(res, *words: str) -> None:
    assert res.exit_code == 2, res.output
    assert res.stdout == "" and "Traceback" not in res.output
    (line,) = res.stderr.splitlines()
    assert line.startswith("error: ")
    for w in words:
        assert w in line, line


def test_export_onto_its_own_log_is_refused_and_the_log_kept(cli, log_copy):
    before = log_copy.read_bytes()
    res = cli("export", log_copy, "-o", log_copy, "--format", "csv")
    assert_one_line_exit_2(res, "must not be an input file", str(log_copy))
    assert log_copy.read_bytes() == before
    assert sorted(p.name for p in log_copy.parent.iterdir()) == ["run.mcap"]


def test_the_events_file_cannot_land_on_the_log_either(cli, log_copy):
    log = log_copy.rename(log_copy.with_name("run.events.csv"))  # an MCAP log named .csv
    before = log.read_bytes()
    res = cli("export", log, "-o", log.with_name("run.csv"))
    assert_one_line_exit_2(res, "events output must not be an input file")
    assert log.read_bytes() == before and not log.with_name("run.csv").exists()


def test_plot_cannot_overwrite_any_of_its_logs(cli, log_copy, pid_short, tmp_path):
    second = log_copy.rename(tmp_path / "second.png")  # an MCAP log named .png
    before = second.read_bytes()
    res = cli("plot", pid_short, second, "-o", second)
    assert_one_line_exit_2(res, "must not be an input file", "second.png")
    assert second.read_bytes() == before


@pytest.mark.parametrize("command", ["export", "plot"])
def test_unwritable_targets_are_one_line(cli, log_copy, tmp_path, command):
    suffix = ".csv" if command == "export" else ".png"
    a_file = tmp_path / "a-file"
    a_file.write_text("x")
    read_only = tmp_path / f"read-only{suffix}"
    read_only.write_text("keep")
    read_only.chmod(0o444)
    folder = tmp_path / f"folder{suffix}"
    folder.mkdir()
    targets = {
        folder: "(a folder)",
        a_file / f"x{suffix}": "is a file",
        Path(f"/proc/x/y{suffix}"): "cannot create",
    }
    if os.geteuid() != 0:  # root writes through a read-only mode
        targets[read_only] = "(read-only)"
    for target, words in targets.items():
        res = cli(command, log_copy, "-o", target)
        assert_one_line_exit_2(res, words)
    assert read_only.read_text() == "keep"


def test_a_fifo_out_is_refused_and_left_alone(cli, log_copy, tmp_path):
    fifo = tmp_path / "pipe"  # not a regular file: the events table cannot go beside it
    os.mkfifo(fifo)
    res = cli("export", log_copy, "-o", fifo, "--format", "csv")
    assert_one_line_exit_2(res, f"got out='{fifo}' (a FIFO)")
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["pipe", "run.mcap"]


def test_a_write_that_fails_halfway_leaves_no_file(tmp_path):
    target = tmp_path / "table.csv"
    target.write_text("the old table\n")

    def half_then_full(path: Path) -> None:
        path.write_text("t,/ego/state.v\n0.0,1")  # part of the table, then the disk is full
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    with pytest.raises(ConfigError, match="cannot write out .* No space left on device"):
        write_atomic(target, half_then_full)
    assert target.read_text() == "the old table\n"  # untouched
    assert sorted(p.name for p in tmp_path.iterdir()) == ["table.csv"]  # no temporary left
    with pytest.raises(ConfigError):
        write_atomic(tmp_path / "new.csv", half_then_full)
    assert not (tmp_path / "new.csv").exists()


def test_a_successful_export_replaces_the_old_table_whole(cli, log_copy, tmp_path):
    out = tmp_path / "table.csv"
    out.write_text("the old table\n")
    res = cli("export", log_copy, "-o", out)
    assert res.exit_code == 0, res.output
    assert (
        out.read_text().startswith('"t","/ego/state.x",')
        and (tmp_path / "table.events.csv").exists()
    )
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(".tmp")]
