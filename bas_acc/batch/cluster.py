"""The same runs on a Dask distributed cluster (imported only for ``--scheduler``).

Start a scheduler on one machine and workers wherever bas_acc is installed::

    dask scheduler                                   # listens on tcp://HOST:8786
    dask worker tcp://HOST:8786 --nthreads 1 --nworkers N

Each worker needs ONE thread: libsumo holds one simulation per process, so a
worker with more threads runs its tasks one at a time anyway
(:func:`bas_acc.batch.execute.execute_task` holds a per-process lock). Workers
write each log to a local temporary file and send its bytes back, so they need
no shared file system; the client writes logs and rows into the batch folder.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from typing import Any

from bas_acc.batch.execute import RunTask, execute_task, failed_row
from bas_acc.errors import ConfigError
from bas_acc.interrupt import PENDING, Interrupted

__all__ = ["run_dask"]

_POLL_S = 0.1  # [s] how often the client looks for finished runs and for signals


def run_dask(
    tasks: Sequence[RunTask],
    on_row: Callable[[dict[str, Any]], None],
    *,
    scheduler: Any,
) -> None:
    """Run ``tasks`` on the cluster at ``scheduler`` (an address or a cluster object).

    A task whose worker dies is retried by Dask on another worker; one that kills
    workers repeatedly (``KilledWorker``) becomes a failed row.
    """
    try:
        from distributed import Client, as_completed
    except ImportError as exc:  # pragma: no cover - distributed is a dependency
        raise ConfigError(f"--scheduler needs dask distributed: {exc}") from None
    if not tasks:
        return
    shipped = [RunTask(t.id, t.config, None, timeout_s=t.timeout_s, ship_log=True) for t in tasks]
    try:
        client = Client(scheduler)  # waits distributed.comm.timeouts.connect (30 s)
    except (OSError, TimeoutError, ValueError) as exc:
        raise ConfigError(f"cannot reach the Dask scheduler at {scheduler!r}: {exc}") from None
    with client:
        futures = client.map(
            execute_task, shipped, key=[f"bas-acc-run-{t.id}" for t in shipped], pure=False
        )
        ids = {f.key: t.id for f, t in zip(futures, shipped, strict=True)}
        try:
            done = as_completed(futures)
            while not done.is_empty():
                if PENDING:  # SIGINT/SIGTERM under signals_deferred(): keep what is done
                    raise Interrupted(PENDING[0])
                for future in done.next_batch(block=False) or _wait(done):
                    try:
                        row = future.result()
                    except Exception as exc:  # noqa: BLE001 - KilledWorker, a lost worker, ...
                        text = str(exc).strip().splitlines()
                        why = f"{type(exc).__name__}: {text[0]}" if text else type(exc).__name__
                        row = failed_row(ids[future.key], "failed", why)
                    on_row(row)
                    future.release()
        except BaseException:
            client.cancel(futures)
            raise


def _wait(done: Any) -> list[Any]:
    """Nothing finished yet: wait a little (so that signals are looked at), then none."""
    time.sleep(_POLL_S)
    return []
