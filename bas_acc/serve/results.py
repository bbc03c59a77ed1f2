"""A finished run's results read from its log, by the code of ``inspect``, ``check`` and ``plot``.

Each is computed once and kept beside the log (``summary.json``, ``check.json``,
``check.xml``, ``plot.png``, written atomically), so a second request reads a file.
The summary's ``path`` is the log's name (``log.mcap``), never a path on the server.
"""

from __future__ import annotations

import dataclasses
import json
import os
import secrets
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from bas_acc.serve.task import LOG_NAME

__all__ = ["summary", "check", "check_junit", "plot"]


def _write_atomic(path: Path, write: Callable[[Path], object]) -> None:
    """``write(tmp)`` then rename onto ``path``; the temporary name is unique per call."""
    tmp = path.with_name(f".{secrets.token_hex(6)}.tmp{path.suffix}")
    try:
        write(tmp)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def _cached_json(path: Path, make: Any) -> dict[str, Any]:
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        pass
    value = make()
    text = json.dumps(value, allow_nan=False)
    _write_atomic(path, lambda tmp: tmp.write_text(text))
    return value


def summary(folder: Path) -> dict[str, Any]:
    """The object ``bas-acc inspect --json`` prints for the run's log."""

    def make() -> dict[str, Any]:
        from bas_acc.analysis.summary import inspect_log

        out, _ = inspect_log(folder / LOG_NAME)
        out["path"] = LOG_NAME  # the client's name of it (no server path)
        return out

    return _cached_json(folder / "summary.json", make)


def _judge(folder: Path) -> tuple[Any, float]:
    from bas_acc.analysis import check_file

    t0 = time.perf_counter()
    result, _log, _code = check_file(folder / LOG_NAME)
    seconds = time.perf_counter() - t0
    # the verdict names the log as the client knows it, not the server's path
    server_path = str(folder / LOG_NAME)
    if isinstance(getattr(result, "message", None), str):
        result = dataclasses.replace(result, message=result.message.replace(server_path, LOG_NAME))
    return dataclasses.replace(result, path=LOG_NAME), seconds


def check(folder: Path) -> dict[str, Any]:
    """The verdict of ``bas-acc check`` of the log: pass, fail or unjudged, with its reasons."""

    def make() -> dict[str, Any]:
        from bas_acc.analysis.headway import verdict_object

        result, _ = _judge(folder)
        return verdict_object(result)  # one entry of `bas-acc check --json`'s "logs"

    return _cached_json(folder / "check.json", make)


def check_junit(folder: Path) -> Path:
    """The JUnit XML of ``bas-acc check --junit`` for the log (one testcase)."""
    path = folder / "check.xml"
    if not path.is_file():
        from bas_acc.analysis import write_junit

        result = _judge(folder)
        _write_atomic(path, lambda tmp: write_junit([result], tmp))
    return path


def plot(folder: Path) -> Path:
    """The picture of ``bas-acc plot`` of the log (PNG)."""
    path = folder / "plot.png"
    if not path.is_file():
        import matplotlib

        matplotlib.use("Agg")
        from bas_acc.analysis import plot_logs
        from bas_acc.analysis.summary import read_judged_log

        log = read_judged_log(folder / LOG_NAME)
        _write_atomic(path, lambda tmp: plot_logs([log], tmp))
    return path
