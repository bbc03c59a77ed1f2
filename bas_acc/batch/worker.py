"""The body of a local batch worker: ``python -m bas_acc.batch.worker FD``.

Started by :mod:`bas_acc.batch.pool` with one end of a socket pair as ``FD``;
receives :class:`~bas_acc.batch.execute.RunTask` objects, sends back rows,
and exits when the socket closes (or, on Linux, when the parent dies).
"""

from __future__ import annotations

import multiprocessing.connection as mpc
import signal
import sys

__all__ = ["worker_main"]


def _die_with_parent() -> None:
    try:
        import ctypes

        libc = ctypes.CDLL("libc.so.6", use_errno=True)
        libc.prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):  # not Linux: the closed pipe still ends the worker
        pass


def worker_main(fd: int) -> None:
    """Body of a worker: receive tasks, send back rows, until the socket closes."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's to handle
    _die_with_parent()
    conn = mpc.Connection(fd)
    from bas_acc.batch.execute import execute_task, warm

    warm()
    conn.send("ready")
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
        except OSError:
            return


if __name__ == "__main__":
    worker_main(int(sys.argv[1]))
