"""A local pool of worker processes, one task at a time in each (libsumo: one simulation each).

:func:`run_local` runs any :class:`~bas_acc.batch.execute.Task` (a batch's
:class:`~bas_acc.batch.execute.RunTask`, a robustness sweep's seed) and hands
each row to a callback as it arrives: ``bas-acc batch`` and ``bas-acc
robustness --workers N`` share this pool and its signal handling.

Workers are fresh interpreters (``python -m bas_acc.batch.worker``: like the
``spawn`` start method, never ``fork`` after libsumo loaded, but independent of
the caller's ``__main__``, so a script without an ``if __name__ == "__main__"``
guard, or a notebook, works). Each imports the run machinery once and is reused
for run after run. The parent gives each worker one task at a time over its own
socket, so it always
knows which run a worker holds: a worker that dies (a SUMO segfault) fails
exactly that run, and one stuck past its hard limit (a hang inside SUMO, where
the run's own timeout cannot fire) is killed and replaced; the other runs go
on. Workers exit when the parent's end of the socket closes, and on Linux also
receive SIGKILL when the parent dies.

Workers run in their own session, so a Ctrl-C at the terminal or a SIGTERM to
the process group reaches only the parent, which decides: under
:func:`bas_acc.interrupt.signals_deferred` it stops handing out runs, sends
each worker SIGTERM (a worker's run ends after its current step, removes its
temporary folders and its unfinished log, and the worker exits), keeps every row
that arrives meanwhile, and raises :class:`~bas_acc.interrupt.Interrupted`.
A worker interrupted by someone else has its run put back in the queue.
"""

from __future__ import annotations

import collections
import multiprocessing.connection as mpc
import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

from bas_acc.batch.execute import INTERRUPTED, Task, failed_row
from bas_acc.errors import WorldFatalError
from bas_acc.interrupt import PENDING, Interrupted, grace

__all__ = ["run_local", "hard_limit_s", "default_workers"]

_POLL_S = 0.25  # [s] how often the parent looks at hard limits and signals
_READY = "ready"  # a worker's first message: imports done, hard-limit clocks may start
STOP_GRACE_S = 5.0  # [s] after SIGTERM, how long a worker may take to end its run
_REQUEUES = 2  # a run whose worker was interrupted (not by us) goes back this often
# exit codes of a worker stopped by a signal: 128 + n from its handler, -n by default
_SIGNAL_CODES = {128 + s for s in (signal.SIGINT, signal.SIGTERM)} | {-signal.SIGTERM}


def hard_limit_s(timeout_s: float | None) -> float | None:
    """When the parent kills a worker: the run's own timeout plus a grace for it to fire."""
    return None if timeout_s is None else 2.0 * timeout_s + 10.0


def _worker_env() -> dict[str, str]:
    """The environment for a worker: ours, with the folder holding bas_acc first on PYTHONPATH."""
    root = str(Path(__file__).resolve().parents[2])
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([root, *filter(None, [env.get("PYTHONPATH")])])
    return env


class _Worker:
    def __init__(self) -> None:
        parent, child = socket.socketpair()
        fd = child.fileno()
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "bas_acc.batch.worker", str(fd)],
            pass_fds=(fd,),
            stdin=subprocess.DEVNULL,
            stdout=2,  # anything a run prints goes to stderr: stdout is for --json
            env=_worker_env(),
            start_new_session=True,  # signals to the terminal's group reach only the parent
        )
        child.close()
        self.conn = mpc.Connection(parent.detach())
        self.ready = False  # set when the worker has imported what a run needs
        self.task: Task | None = None
        self.started = 0.0

    def give(self, task: Task) -> None:
        self.task, self.started = task, time.perf_counter()
        self.conn.send(task)

    def exit_code(self) -> int | None:
        try:
            return self.proc.wait(2.0)
        except subprocess.TimeoutExpired:
            return None

    def kill(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
        try:
            self.proc.wait(5)
        except subprocess.TimeoutExpired:  # pragma: no cover - SIGKILL ignored
            pass
        self.conn.close()

    def stop(self) -> None:
        try:
            self.conn.send(None)
        except OSError:
            pass

    def terminate(self) -> None:
        """SIGTERM: the worker ends its run after the current step, cleans up and exits."""
        if self.proc.poll() is None:
            try:
                self.proc.send_signal(signal.SIGTERM)
            except OSError:  # pragma: no cover - exited meanwhile
                pass


def _stop_all(pool: list[_Worker], on_row: Callable[[dict[str, Any]], None]) -> None:
    """Terminate every worker; keep the rows that still arrive within :data:`STOP_GRACE_S`."""
    for w in pool:
        w.terminate()
    deadline = time.perf_counter() + STOP_GRACE_S
    busy = [w for w in pool if w.task is not None]
    while busy and time.perf_counter() < deadline:
        for conn in mpc.wait([w.conn for w in busy], timeout=0.05):
            w = next(w for w in busy if w.conn is conn)
            try:
                message = w.conn.recv()
            except (EOFError, OSError):
                message = None  # it exited
            if message == _READY:
                continue
            if isinstance(message, dict) and message.get("status") != INTERRUPTED:
                on_row(message)  # finished before the signal reached it
            w.task = None
        busy = [w for w in busy if w.task is not None]


def run_local(
    tasks: Iterable[Task],
    on_row: Callable[[dict[str, Any]], None],
    *,
    workers: int,
    hard_limit: float | None = None,
) -> None:
    """Run ``tasks`` on ``workers`` processes; ``on_row`` gets each row as it finishes.

    Rows come in the order the tasks finish, each with its task's ``id``; a task
    whose worker died is a ``failed`` row (``timeout`` past ``hard_limit`` [s]),
    and the other tasks go on. An exception out of ``on_row`` stops the pool
    and propagates. On return or on an exception every worker is stopped or
    killed: no worker process outlives the call. Under
    :func:`~bas_acc.interrupt.signals_deferred`, a SIGINT or SIGTERM ends the
    workers' runs cleanly (rows that finish meanwhile still reach ``on_row``),
    then :class:`~bas_acc.interrupt.Interrupted` is raised.
    """
    pending = collections.deque(tasks)
    if not pending:
        return
    pool = [_Worker() for _ in range(max(1, min(workers, len(pending))))]
    start_failures = 0
    requeued: dict[str, int] = {}

    def interrupted(task: Task, why: str, elapsed: float) -> None:
        """A worker was stopped by a signal that was not ours: run ``task`` again."""
        requeued[task.id] = requeued.get(task.id, 0) + 1
        if requeued[task.id] > _REQUEUES:
            on_row(failed_row(task.id, "failed", why, elapsed))
        else:
            pending.appendleft(task)

    # the pool stops in a bounded time by itself: the signal watchdog waits for it
    with grace(STOP_GRACE_S + 10.0):
        try:
            while True:
                if PENDING:  # SIGINT/SIGTERM to the parent: stop cleanly, then say so
                    _stop_all(pool, on_row)
                    raise Interrupted(PENDING[0])
                for i, w in enumerate(pool):
                    if w.ready and w.task is None and pending:
                        try:
                            w.give(pending[0])
                        except OSError:  # died between "ready" and its task: replace it
                            w.task = None
                            w.kill()
                            pool[i] = _Worker()
                            continue
                        pending.popleft()
                busy = [w for w in pool if w.task is not None]
                if not busy and not pending:
                    return
                # a worker that dies closes its socket: its connection becomes readable (EOF)
                waiting = [w.conn for w in pool if w.task is not None or not w.ready]
                readable = set(mpc.wait(waiting, timeout=_POLL_S))
                now = time.perf_counter()
                for i, w in enumerate(pool):
                    message: Any = None
                    if w.conn in readable:
                        try:
                            message = w.conn.recv()
                        except (EOFError, OSError):
                            message = None
                    if message == _READY:
                        w.ready = True
                        continue
                    task = w.task
                    elapsed = now - w.started
                    if message is not None and task is not None:
                        w.task = None
                        if isinstance(message, dict) and message.get("status") == INTERRUPTED:
                            w.kill()  # it exits after an interrupted run
                            interrupted(task, "worker process interrupted", elapsed)
                            pool[i] = _Worker()
                            continue
                        on_row(message)
                        continue
                    if w.conn in readable:  # EOF: the worker died
                        code = w.exit_code()
                        w.kill()
                        why = f"signal {-code}" if code is not None and code < 0 else f"code {code}"
                        if task is not None and code in _SIGNAL_CODES:
                            interrupted(task, f"worker process interrupted ({why})", elapsed)
                        elif task is None:
                            start_failures += 1
                            if start_failures >= 3:
                                raise WorldFatalError(
                                    f"batch worker processes fail to start ({why}); "
                                    "their error is on stderr"
                                )
                        else:
                            on_row(failed_row(task.id, "failed", f"worker process died ({why})",
                                              elapsed))  # fmt: skip
                    elif task is not None and hard_limit is not None and elapsed > hard_limit:
                        w.kill()
                        why = f"killed after {elapsed:.0f} s (hard limit)"
                        on_row(failed_row(task.id, "timeout", why, elapsed))
                    else:
                        continue
                    pool[i] = _Worker()
        finally:
            for w in pool:
                if w.task is not None:  # an exception left it running: let it clean up
                    w.terminate()
                w.stop()
            deadline = time.perf_counter() + 2.0
            for w in pool:
                try:
                    w.proc.wait(max(0.0, deadline - time.perf_counter()))
                except subprocess.TimeoutExpired:
                    pass
                w.kill()


def default_workers() -> int:
    """One worker per CPU this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not Linux
        return max(1, os.cpu_count() or 1)
