"""One served run inside a batch worker process: simulate into the job's folder, say how far.

A :class:`ServedRun` is a :class:`~bas_acc.batch.execute.Task`: the batch
pool's workers run it with :func:`~bas_acc.batch.execute.execute_task` (a run
that raises becomes a ``failed`` row with its one-line reason). Its log is
written to a temporary name and renamed to ``log.mcap`` when complete, so a
killed worker or server leaves no half log under the final name; its progress
(simulated time over duration) goes to the ``progress`` file beside it, which
the server reads. Light: nothing of the web server is imported here.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from bas_acc.batch.execute import INTERRUPTED
from bas_acc.config import RunConfig

__all__ = ["ServedRun", "LOG_NAME", "PROGRESS_NAME", "read_progress"]

LOG_NAME = "log.mcap"
PROGRESS_NAME = "progress"
_EVERY_S = 0.2  # [s] wall time between two progress writes


class _Progress:
    """The run's progress callback: writes ``t/duration`` to a file, at most every 0.2 s."""

    def __init__(self, path: Path, duration: float) -> None:
        self.path, self.duration = path, duration
        self.tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
        self.last = 0.0

    def __call__(self, t: float) -> None:
        now = time.perf_counter()
        if now - self.last < _EVERY_S:
            return
        self.last = now
        self.tmp.write_text(f"{min(1.0, t / self.duration):.6f}\n")
        os.replace(self.tmp, self.path)


def read_progress(folder: str | Path) -> float | None:
    """The progress a running job last wrote (0–1), None if none yet."""
    try:
        return float((Path(folder) / PROGRESS_NAME).read_text())
    except (OSError, ValueError):
        return None


@dataclass(frozen=True)
class ServedRun:
    """A run of the service: its job id, resolved configuration and folder on the server."""

    id: str
    config: RunConfig
    folder: str
    ship_log: bool = False  # a worker on another machine: the log's bytes come back in the row

    def run(self) -> dict[str, Any]:
        """Simulate into ``folder/log.mcap``; the row says how the run ended."""
        if not self.ship_log:
            return self._run(Path(self.folder))
        import tempfile

        with tempfile.TemporaryDirectory(prefix="bas_acc_serve_") as scratch:
            row = self._run(Path(scratch))
            log = Path(scratch) / LOG_NAME
            if log.is_file():
                row["mcap_bytes"] = log.read_bytes()
            return row

    def _run(self, folder: Path) -> dict[str, Any]:
        from bas_acc.cosim.run import run

        folder.mkdir(parents=True, exist_ok=True)
        tmp = folder / f".{LOG_NAME}.{os.getpid()}.tmp"
        try:
            progress = _Progress(folder / PROGRESS_NAME, self.config.duration)
            outcome = run(self.config, out=tmp, progress=progress)
            if outcome.result.reason == INTERRUPTED:
                return {"id": self.id, "status": INTERRUPTED, "error": None}
            os.replace(tmp, folder / LOG_NAME)
        finally:
            tmp.unlink(missing_ok=True)
        return {
            "id": self.id,
            "status": "ok",
            "error": None,
            "end_reason": outcome.result.reason,
            "wall_s": round(outcome.result.wall_s, 4),
        }
