"""Outputs a hostile user points at: files they did not name, devices, FIFOs, symlinks.

Every writer goes through :mod:`bas_acc.outputs`: a file the user did not name is
never written over, an existing target that is not a regular file is written
through or refused (never renamed over, never unlinked), a symlink is followed.
Real ``bas-acc`` processes; devices are our own nodes in ``tmp_path`` (``os.mknod``
as root: 1,7 is full, 1,3 is null), FIFOs read by a thread where no node can be
made; the machine's ``/dev/full`` and ``/dev/null`` are never written.
"""

from __future__ import annotations

import errno
import os
import re
import stat
import subprocess
import sys
import threading
from pathlib import Path

import pytest

from bas_acc.errors import ConfigError
from bas_acc.outputs import write_atomic

ROOT = Path(__file__).resolve().parents[1]


def bas_acc(*args: object, cwd: Path) -> subprocess.CompletedProcess[str]:
    """``bas-acc ARGS`` in a real process."""
    path = os.pathsep.join([str(ROOT), *filter(None, [os.environ.get("PYTHONPATH")])])
    return subprocess.run(
        [sys.executable, "-m", "bas_acc.cli", *map(str, args)],
        env=dict(os.environ, PYTHONPATH=path), cwd=cwd, capture_output=True, text=True,
        timeout=120,
    )  # fmt: skip


def one_line(res: subprocess.CompletedProcess[str], message: str) -> None:
    """Exit 2, nothing on stdout, and exactly ``error: MESSAGE`` on stderr."""
    assert res.returncode == 2, res.stderr
    assert res.stdout == ""
    assert re.fullmatch(re.escape(f"error: {message}") + "\n", res.stderr), res.stderr


@pytest.fixture(scope="module")
def log(tmp_path_factory) -> Path:
    """A 2-s analytic run with /traffic (so export writes three tables)."""
    from bas_acc.cosim.run import resolve_run_config, run

    path = tmp_path_factory.mktemp("log") / "run.mcap"
    run(resolve_run_config(world="analytic", duration=2.0), out=path)
    return path


def device(path: Path, minor: int) -> Path | None:
    """Our own character device ``1,minor`` at ``path`` (None: cannot make one here)."""
    if os.geteuid() != 0:
        return None
    try:
        os.mknod(path, stat.S_IFCHR | 0o666, os.makedev(1, minor))
    except OSError:  # a container without CAP_MKNOD
        return None
    return path


class Reader:
    """A FIFO at ``path`` and a thread reading everything written into it."""

    def __init__(self, path: Path) -> None:
        os.mkfifo(path)
        self.path, self.data = path, b""
        self.thread = threading.Thread(target=self._read, daemon=True)
        self.thread.start()

    def _read(self) -> None:
        with open(self.path, "rb") as f:  # blocks until the writer opens it
            self.data = f.read()

    def join(self) -> bytes:
        self.thread.join(timeout=30)
        assert not self.thread.is_alive()
        return self.data


def is_char(path: Path) -> bool:
    return stat.S_ISCHR(os.lstat(path).st_mode)


def test_export_never_writes_over_a_file_the_user_did_not_name(log, tmp_path):
    from bas_acc.analysis import export_log
    from bas_acc.log import read_log

    events = tmp_path / "q.events.csv"
    events.write_text("mine\n")
    res = bas_acc("export", log, "-o", "q.csv", cwd=tmp_path)
    one_line(
        res,
        "events output must be a new file (export writes it beside out), got events "
        "output='q.events.csv' (it exists, and a file not named on the command line is "
        "never written over)",
    )
    assert events.read_text() == "mine\n" and not (tmp_path / "q.csv").exists()
    # the traffic table is checked before anything is written, too
    (tmp_path / "s.traffic.csv").write_bytes(b"\x00old")
    with pytest.raises(ConfigError, match=re.escape("traffic output must be a new file")):
        export_log(read_log(log), tmp_path / "s.csv")
    assert (tmp_path / "s.traffic.csv").read_bytes() == b"\x00old"
    assert not (tmp_path / "s.csv").exists() and not (tmp_path / "s.events.csv").exists()
    # a fresh name: the files written are returned (and printed by the command), all three
    written = export_log(read_log(log), tmp_path / "r.csv")
    assert [p.name for p in written] == ["r.csv", "r.events.csv", "r.traffic.csv"]


def test_layout_never_writes_over_its_default_file(log, tmp_path, cli):
    default = log.with_name("run.layout.json")
    default.write_text("{}\n")
    try:
        res = cli("layout", log)
        assert res.exit_code == 2 and default.read_text() == "{}\n"
        assert res.stderr == (
            f"error: out must be a new file (the default beside LOG), got out='{default}' "
            "(it exists, and a file not named on the command line is never written over)\n"
        )
        named = tmp_path / "mine.json"  # a name given: written (and printed)
        res = cli("layout", log, "-o", named)
        assert res.exit_code == 0 and res.stdout == f"{named}\n" and named.stat().st_size > 2
    finally:
        default.unlink()


def test_export_onto_a_device_is_refused_and_the_node_kept(log, tmp_path):
    from bas_acc.analysis.export import export_paths

    target = device(tmp_path / "full", 7)
    kind = "a character device"
    if target is None:
        target, kind = tmp_path / "full", "a FIFO"
        os.mkfifo(target)
    message = (
        f"out must be a regular file or a new path (export writes its events table "
        f"beside it), got out='{target}' ({kind})"
    )  # parquet: pyarrow's writer unlinks a path it fails on
    one_line(bas_acc("export", log, "-o", target, "--format", "parquet", cwd=tmp_path), message)
    with pytest.raises(ConfigError, match=re.escape(message)):
        export_paths(target, "csv")
    assert os.path.lexists(target) and not target.is_file()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["full"]


def test_junit_writes_through_a_full_device_and_keeps_it(log, tmp_path):
    target = device(tmp_path / "full.xml", 7)
    if target is None:  # no node here: a FIFO is written through just the same
        reader = Reader(tmp_path / "full.xml")
        res = bas_acc("check", log, "--junit", reader.path, cwd=tmp_path)
        assert res.returncode == 0, res.stderr
        assert reader.join().startswith(b"<?xml")
        assert stat.S_ISFIFO(os.lstat(reader.path).st_mode)
        return
    res = bas_acc("check", log, "--junit", target, cwd=tmp_path)
    assert res.returncode == 2 and res.stdout.startswith("PASS ")
    assert res.stderr == f"error: cannot write junit '{target}': No space left on device\n"
    assert is_char(target) and os.stat(target).st_rdev == os.makedev(1, 7)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["full.xml"]  # no temporary left


def test_plot_and_junit_through_a_fifo(log, tmp_path):
    from bas_acc.analysis import check_file, plot_logs, write_junit
    from bas_acc.log import read_log

    reader = Reader(tmp_path / "report.xml")
    result, _, _ = check_file(log, None)
    write_junit([(result, 0.1)], reader.path)
    xml = reader.join()
    assert xml.startswith(b"<?xml") and b"<testcase" in xml
    reader = Reader(tmp_path / "plot.png")
    plot_logs([read_log(log)], reader.path)
    assert reader.join().startswith(b"\x89PNG\r\n\x1a\n")
    for name in ("report.xml", "plot.png"):
        assert stat.S_ISFIFO(os.lstat(tmp_path / name).st_mode)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["plot.png", "report.xml"]


def test_a_log_on_a_device_or_fifo_is_refused_without_library_panic(tmp_path):
    from bas_acc.log import Recorder

    null = device(tmp_path / "null", 3)
    os.mkfifo(tmp_path / "pipe")
    target, kind = (tmp_path / "pipe", "a FIFO") if null is None else (null, "a character device")
    res = bas_acc("run", "--world", "analytic", "--duration", "1", "--out", target, cwd=tmp_path)
    message = (
        "out must be a regular file or a new path (an MCAP log is written with seeks), "
        "got out='{}' ({})"
    )
    one_line(res, message.format(target, kind))  # one line: no "panicked at" from Rust
    with pytest.raises(ConfigError, match=re.escape(message.format(tmp_path / "pipe", "a FIFO"))):
        Recorder(tmp_path / "pipe", {"tau_d": 1.8})  # any writer of a log, not only `run`
    assert stat.S_ISFIFO(os.lstat(tmp_path / "pipe").st_mode)
    assert null is None or is_char(null)


def test_symlinks_are_followed_and_stay_links(tmp_path):
    """Documented: a symlinked output writes its target; the link stays a link."""
    from bas_acc.cosim.run import resolve_run_config, run
    from bas_acc.log import read_log

    real = tmp_path / "real"
    real.mkdir()
    (real / "table.csv").write_text("old\n")
    link = tmp_path / "table.csv"
    link.symlink_to(real / "table.csv")
    write_atomic(link, lambda p: p.write_text("new\n"))
    assert link.is_symlink() and (real / "table.csv").read_text() == "new\n"
    assert sorted(p.name for p in real.iterdir()) == ["table.csv"]
    # a dangling link creates its target; a failure leaves the target as it was
    dangling = tmp_path / "d.csv"
    dangling.symlink_to(real / "made.csv")
    write_atomic(dangling, lambda p: p.write_text("made\n"))
    assert dangling.is_symlink() and (real / "made.csv").read_text() == "made\n"

    def full(p: Path) -> None:
        p.write_text("half")
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    with pytest.raises(ConfigError, match=re.escape(f"cannot write out '{link}': No space")):
        write_atomic(link, full)
    assert (real / "table.csv").read_text() == "new\n" and link.is_symlink()
    assert sorted(p.name for p in real.iterdir()) == ["made.csv", "table.csv"]
    # a run's log through a link: written in place at the target, the link kept
    (tmp_path / "run.mcap").symlink_to(real / "run.mcap")
    run(resolve_run_config(world="analytic", duration=0.5), out=tmp_path / "run.mcap")
    assert (tmp_path / "run.mcap").is_symlink()
    assert read_log(real / "run.mcap").duration_s == pytest.approx(0.5)


def test_a_writer_that_unlinks_on_failure_cannot_remove_a_node(tmp_path):
    """pyarrow's parquet writer removes its path on failure: it only ever sees our temporary."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pa.table({"t": [0.0, 0.01]})
    null = device(tmp_path / "null", 3)
    full = device(tmp_path / "full", 7)
    if null is None or full is None:
        reader = Reader(tmp_path / "pipe")
        write_atomic(reader.path, lambda p: pq.write_table(table, p))
        assert reader.join().startswith(b"PAR1") and stat.S_ISFIFO(os.lstat(reader.path).st_mode)
        return
    write_atomic(null, lambda p: pq.write_table(table, p), "out", (OSError, pa.ArrowException))
    assert is_char(null)
    with pytest.raises(ConfigError, match=re.escape(f"cannot write out '{full}': No space")):
        write_atomic(full, lambda p: pq.write_table(table, p), "out", (OSError,))
    assert is_char(full) and sorted(p.name for p in tmp_path.iterdir()) == ["full", "null"]


def test_an_output_folder_that_is_a_fifo_says_so(tmp_path):
    from bas_acc.outputs import output_folder

    fifo = tmp_path / "runs"
    os.mkfifo(fifo)
    with pytest.raises(
        ConfigError, match=re.escape(f"out must be a folder, got out='{fifo}' (a FIFO)")
    ):
        output_folder(fifo, "out")
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode)
