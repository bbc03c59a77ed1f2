"""The same runs on a Dask distributed cluster (imported only for ``--scheduler``).

Start a scheduler on one machine and workers wherever bas_acc is installed::

    dask scheduler                                   # listens on tcp://HOST:8786
    dask worker tcp://HOST:8786 --nthreads 1 --nworkers N

Each worker needs ONE thread: libsumo holds one simulation per process, so a
worker with more threads runs its tasks one at a time anyway
(:func:`bas_acc.batch.execute.execute_task` holds a per-process lock). Workers
write each log to a local temporary file and send its bytes back, so they need
no shared file system; the client writes logs and rows into the batch folder.

The client asks the scheduler for its workers every second: a cluster left with
no worker for :data:`NO_WORKERS_S` seconds while runs are pending (its only
worker died, or none was ever started) stops the batch with one
:class:`ClusterError` line naming the workers that left, instead of waiting
for a worker that may never come; the rows already done are kept, and
``--resume`` runs the rest. A worker a nanny restarts within that time is
waited for (its run is retried by Dask).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from typing import Any

from bas_acc.batch.execute import RunTask, execute_task, failed_row
from bas_acc.errors import BasAccError, ConfigError
from bas_acc.interrupt import PENDING, Interrupted

__all__ = ["run_dask", "ClusterError", "NO_WORKERS_S"]

_POLL_S = 0.1  # [s] how often the client looks for finished runs and for signals
_WORKERS_POLL_S = 1.0  # [s] how often it asks the scheduler for its workers
NO_WORKERS_S = 3.0  # [s] a cluster without a worker this long while runs are pending: stop


class ClusterError(BasAccError, RuntimeError):
    """The Dask cluster cannot finish the batch (it has no workers left)."""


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
        watch = _Workers(client, scheduler)
        try:
            done = as_completed(futures)
            left = len(futures)
            while not done.is_empty():
                if PENDING:  # SIGINT/SIGTERM under signals_deferred(): keep what is done
                    raise Interrupted(PENDING[0])
                batch = done.next_batch(block=False)
                if not batch:
                    watch.check(left)
                for future in batch or _wait(done):
                    try:
                        row = future.result()
                    except Exception as exc:  # noqa: BLE001 - KilledWorker, a lost worker, ...
                        text = str(exc).strip().splitlines()
                        why = f"{type(exc).__name__}: {text[0]}" if text else type(exc).__name__
                        row = failed_row(ids[future.key], "failed", why)
                    on_row(row)
                    left -= 1
                    future.release()
        except BaseException:
            client.cancel(futures)
            raise


class _Workers:
    """The scheduler's workers, asked every :data:`_WORKERS_POLL_S`; raises when none is left."""

    def __init__(self, client: Any, scheduler: Any) -> None:
        self.client = client
        self.where = getattr(scheduler, "scheduler_address", scheduler)
        self.seen: set[str] = set()
        self.asked = -math.inf
        self.empty_since: float | None = None

    def check(self, pending: int) -> None:
        """Raise :class:`ClusterError` if the cluster had no worker for :data:`NO_WORKERS_S`."""
        now = time.monotonic()
        if now - self.asked < _WORKERS_POLL_S:
            return
        self.asked = now
        workers = set(self.client.nthreads())
        self.seen |= workers
        if workers:
            self.empty_since = None
            return
        if self.empty_since is None:
            self.empty_since = now
        if now - self.empty_since < NO_WORKERS_S:
            return
        runs = f"{pending} run{'s' if pending != 1 else ''} not finished"
        if self.seen:
            gone = ", ".join(sorted(self.seen))
            died = f"worker {gone} died" if len(self.seen) == 1 else f"workers {gone} died"
            raise ClusterError(
                f"the Dask cluster has no workers left ({died}); {runs}: start workers "
                "and rerun with --resume"
            )
        raise ClusterError(
            f"the Dask cluster at {self.where} has no workers (none for {NO_WORKERS_S:g} s); "
            f"{runs}: start workers (dask worker {self.where}) and rerun with --resume"
        )


def _wait(done: Any) -> list[Any]:
    """Nothing finished yet: wait a little (so that signals are looked at), then none."""
    time.sleep(_POLL_S)
    return []
