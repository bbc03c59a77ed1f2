"""One task inside a worker process: a batch run (simulate, summarize, its row) or any other.

:func:`execute_task` is what the local pool and Dask workers call. A task is
any picklable object with an ``id`` and a ``run()`` that returns its row (a
dict with ``id`` and ``status``, see :class:`Task`); :class:`RunTask` is a
batch's run, and :mod:`bas_acc.robustness` sends its own seeds the same way.
It never raises for a failing task: an exception, a SUMO failure, a plugin
that raises or returns what it must not, or a timeout becomes a row with
``status`` ``failed`` or ``timeout`` and a one-line ``error``. A run whose
plugin step does not return after SIGTERM is ended by the watchdog of
:mod:`bas_acc.interrupt`; its unfinished log is removed. The log
is written to a temporary name and renamed when complete, so a killed worker
leaves no half-written ``<id>.mcap``. libsumo holds one simulation per process,
so runs in one process are serialized by a lock (a Dask worker with several
threads then runs one at a time; give it ``--nthreads 1``).
"""

from __future__ import annotations

import math
import os
import tempfile
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

from bas_acc.config import RunConfig

__all__ = [
    "INTERRUPTED",
    "RunTask",
    "RunTimeout",
    "Task",
    "execute_task",
    "failed_row",
    "flatten_summary",
    "METRIC_COLUMNS",
    "warm",
]

# The metrics of `inspect --json`, flattened (violations.count -> violations_count).
METRIC_COLUMNS: dict[str, str] = {
    "duration_s": "float",
    "min_h_m": "float",
    "min_time_headway_s": "float",
    "violations_count": "int",
    "violations_first_t_s": "float",
    "violations_total_s": "float",
    "collisions": "int",
    "max_abs_z": "float",
    "max_abs_accel_g": "float",
    "rms_jerk_mps3": "float",
    "final_speed_mps": "float",
    "time_to_v_desired_s": "float",
    "end_reason": "str",
    "truncated": "bool",
    "tau_d_s": "float",
    "verdict": "str",  # check's: pass, fail or unjudged
}
_SKIP = ("topics", "config", "path", "warnings")
_ONE_RUN = threading.Lock()
INTERRUPTED = "interrupted"  # the status of a run a signal stopped: not a result, never stored


class RunTimeout(Exception):
    """A run went past its wall-clock limit."""


class Task(Protocol):
    """What a pool worker runs: picklable, with an ``id``; ``run()`` returns the task's row.

    The row is a dict with the task's ``id`` and a ``status``: ``ok`` (or
    ``failed``/``timeout``, with an ``error`` line), or :data:`INTERRUPTED` when a
    signal stopped it (the pool then stops, or runs it again if the signal was
    not its own). ``run`` is called in the worker's main thread under
    :func:`bas_acc.interrupt.signals_deferred`, so a run of the co-simulation
    loop inside it ends after a whole step on SIGTERM.
    """

    id: str

    def run(self) -> dict[str, Any]:
        """Do the work in this process and return the row."""


@dataclass(frozen=True)
class RunTask:
    """What a worker needs for one run.

    ``mcap`` is the final log path on the worker's file system; with
    ``ship_log`` the log is written to a local temporary file instead and its
    bytes come back in the row (``mcap_bytes``), for workers on other machines.
    """

    id: str
    config: RunConfig
    mcap: str | None
    timeout_s: float | None = None
    ship_log: bool = False

    def run(self) -> dict[str, Any]:
        """Simulate, summarize, return the batch row (see :func:`execute_task`)."""
        return _execute(self)


def warm() -> None:
    """Import what a run needs, once per worker process."""
    import bas_acc.analysis.summary  # noqa: F401
    import bas_acc.cosim.run  # noqa: F401
    import bas_acc.log  # noqa: F401


def flatten_summary(summary: dict[str, Any]) -> dict[str, Any]:
    """The summary of ``inspect --json`` as flat columns (nested keys joined by ``_``)."""
    out: dict[str, Any] = {}
    for key, value in summary.items():
        if key in _SKIP:
            continue
        if isinstance(value, dict):
            for sub, v in value.items():
                out[f"{key}_{sub}"] = v
        else:
            out[key] = value
    return out


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip()
    line = text.splitlines()[0] if text else ""
    return f"{type(exc).__name__}: {line}" if line else type(exc).__name__


def execute_task(task: Task) -> dict[str, Any]:
    """Run ``task`` in this process and return its row (never raises for a failed task).

    In the main thread a SIGINT or SIGTERM ends the run after its current step
    (:func:`bas_acc.interrupt.signals_deferred`): a batch run's log is removed and
    the row's status is ``interrupted`` (not a result: the batch runs it again on
    --resume). An exception out of ``task.run()`` becomes a ``failed`` row.
    """
    from bas_acc.interrupt import signals_deferred

    t0 = time.perf_counter()
    with _ONE_RUN, signals_deferred():
        try:
            return task.run()
        except Exception as exc:  # noqa: BLE001 - a failing task is a row, the pool goes on
            return failed_row(task.id, "failed", _first_line(exc), time.perf_counter() - t0)
        except KeyboardInterrupt:  # interrupt.check() at a safe point before the first step
            return {"id": task.id, "status": INTERRUPTED, "error": None}


def _execute(task: RunTask) -> dict[str, Any]:
    from bas_acc.analysis.summary import summarize
    from bas_acc.cosim.run import run
    from bas_acc.interrupt import on_abandon

    t0 = time.perf_counter()
    scratch: tempfile.TemporaryDirectory[str] | None = None
    if task.ship_log or task.mcap is None:
        scratch = tempfile.TemporaryDirectory(prefix="bas_acc_batch_")
        final = Path(scratch.name) / f"{task.id}.mcap"
    else:
        final = Path(task.mcap)
    final.parent.mkdir(parents=True, exist_ok=True)
    tmp = final.with_name(f".{final.name}.{os.getpid()}.tmp")
    deadline = t0 + task.timeout_s if task.timeout_s else math.inf

    def watch(t: float) -> None:
        if time.perf_counter() > deadline:
            raise RunTimeout(f"timed out after {task.timeout_s:g} s (at t = {t:.2f} s simulated)")

    def abandon(_signum: int, _frame: Any) -> str:  # the process ends in a step: no row
        tmp.unlink(missing_ok=True)
        if scratch is not None:
            scratch.cleanup()
        return "the batch run's unfinished log is removed"

    row: dict[str, Any] = {"id": task.id, "status": "ok", "error": None}
    try:
        try:
            with on_abandon(abandon):
                outcome = run(task.config, out=tmp, progress=watch)
            if outcome.result.reason == INTERRUPTED:
                tmp.unlink(missing_ok=True)
                return {"id": task.id, "status": INTERRUPTED, "error": None}
            summary = summarize(outcome.summary_log())  # not read back
            row.update(flatten_summary(summary))
        except RunTimeout as exc:
            row.update(status="timeout", error=str(exc))
        except Exception as exc:  # noqa: BLE001 - a failing run is a row, the batch goes on
            row.update(status="failed", error=_first_line(exc))
        except KeyboardInterrupt:  # a signal before the run's first step (SUMO starting)
            return {"id": task.id, "status": INTERRUPTED, "error": None}
        wrote = tmp.exists()
        if wrote:
            os.replace(tmp, final)
            if task.ship_log:
                row["mcap_bytes"] = final.read_bytes()
        kept = wrote and (task.ship_log or scratch is None)  # a scratch log without ship is gone
        row["path"] = f"runs/{task.id}.mcap" if kept else None
    finally:
        if tmp.exists():
            tmp.unlink()
        if scratch is not None:
            scratch.cleanup()
    row["wall_s"] = round(time.perf_counter() - t0, 6)
    return row


def failed_row(
    task_id: str, status: str, error: str, wall_s: float | None = None
) -> dict[str, Any]:
    """The row of a task that raised, or whose worker died or was killed (no log)."""
    return {"id": task_id, "status": status, "error": error, "wall_s": wall_s, "path": None}
