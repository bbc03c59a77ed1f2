"""A local pool of worker processes, one run at a time in each (libsumo: one simulation each).

Workers are started with the ``spawn`` method (never ``fork`` after libsumo
loaded), import the run machinery once and are reused for run after run. The
parent gives each worker one task at a time over its own pipe, so it always
knows which run a worker holds: a worker that dies (a SUMO segfault) fails
exactly that run, and one stuck past its hard limit (a hang inside SUMO, where
the run's own timeout cannot fire) is killed and replaced; the other runs go
on. Workers exit when the parent's end of the pipe closes, and on Linux also
receive SIGKILL when the parent dies.
"""

from __future__ import annotations

import collections
import multiprocessing
import multiprocessing.connection as mpc
import os
import signal
import time
from collections.abc import Callable, Iterable
from typing import Any

from bas_acc.batch.execute import RunTask, failed_row

__all__ = ["run_local", "hard_limit_s", "default_workers"]

_POLL_S = 0.25  # [s] how often the parent looks at hard limits


def hard_limit_s(timeout_s: float | None) -> float | None:
    """When the parent kills a worker: the run's own timeout plus a grace for it to fire."""
    return None if timeout_s is None else 2.0 * timeout_s + 10.0


def _die_with_parent() -> None:
    try:
        import ctypes

        libc = ctypes.CDLL("libc.so.6", use_errno=True)
        libc.prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):  # not Linux: the closed pipe still ends the worker
        pass


def _worker_main(conn: mpc.Connection) -> None:
    """Body of a worker: receive tasks, send back rows, until the pipe closes."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's to handle
    _die_with_parent()
    from bas_acc.batch.execute import execute_task, warm

    warm()
    while True:
        try:
            task = conn.recv()
        except (EOFError, OSError):
            return
        if task is None:
            return
        row = execute_task(task)
        try:
            conn.send(row)
        except (BrokenPipeError, OSError):
            return


class _Worker:
    def __init__(self, ctx: Any) -> None:
        self.conn, child = ctx.Pipe()
        self.proc = ctx.Process(target=_worker_main, args=(child,), daemon=True)
        self.proc.start()
        child.close()
        self.task: RunTask | None = None
        self.started = 0.0

    def give(self, task: RunTask) -> None:
        self.task, self.started = task, time.perf_counter()
        self.conn.send(task)

    def kill(self) -> None:
        if self.proc.is_alive():
            self.proc.kill()
        self.proc.join(5)
        self.conn.close()

    def stop(self) -> None:
        try:
            self.conn.send(None)
        except (BrokenPipeError, OSError):
            pass


def run_local(
    tasks: Iterable[RunTask],
    on_row: Callable[[dict[str, Any]], None],
    *,
    workers: int,
    hard_limit: float | None = None,
) -> None:
    """Run ``tasks`` on ``workers`` processes; ``on_row`` gets each row as it finishes.

    On return or on an exception (Ctrl-C) every worker is stopped or killed.
    """
    pending = collections.deque(tasks)
    if not pending:
        return
    ctx = multiprocessing.get_context("spawn")
    pool = [_Worker(ctx) for _ in range(max(1, min(workers, len(pending))))]
    try:
        while True:
            for i, w in enumerate(pool):
                if w.task is None and pending:
                    try:
                        w.give(pending[0])
                    except (BrokenPipeError, OSError):  # died before its first task
                        w.kill()
                        pool[i] = _Worker(ctx)
                        continue
                    pending.popleft()
            busy = [w for w in pool if w.task is not None]
            if not busy:
                return
            waitables: list[Any] = [w.conn for w in busy] + [w.proc.sentinel for w in busy]
            ready = set(mpc.wait(waitables, timeout=_POLL_S))
            now = time.perf_counter()
            for i, w in enumerate(pool):
                task = w.task
                if task is None:
                    continue
                row = None
                if w.conn in ready:
                    try:
                        row = w.conn.recv()
                    except (EOFError, OSError):
                        row = None
                if row is not None:
                    w.task = None
                    on_row(row)
                    continue
                elapsed = now - w.started
                if w.conn in ready or w.proc.sentinel in ready:
                    w.kill()
                    code = w.proc.exitcode
                    why = f"signal {-code}" if code is not None and code < 0 else f"code {code}"
                    on_row(failed_row(task.id, "failed", f"worker process died ({why})", elapsed))
                elif hard_limit is not None and elapsed > hard_limit:
                    w.kill()
                    why = f"killed after {elapsed:.0f} s (hard limit)"
                    on_row(failed_row(task.id, "timeout", why, elapsed))
                else:
                    continue
                pool[i] = _Worker(ctx)
    finally:
        for w in pool:
            w.stop()
        deadline = time.perf_counter() + 2.0
        for w in pool:
            w.proc.join(max(0.0, deadline - time.perf_counter()))
            w.kill()


def default_workers() -> int:
    """One worker per CPU this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not Linux
        return max(1, os.cpu_count() or 1)
