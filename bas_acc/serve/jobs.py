"""The server's job runner: queued runs on the batch pool's worker processes, batches by run_batch.

Runs: one thread hands each queued run (oldest first) to an idle worker of the
batch machinery (:mod:`bas_acc.batch.pool`'s worker processes, one run at a
time each, reused run after run), reads their progress and records how each
ended. A run is claimed in the database before it is handed out (``queued`` →
``running``), so it runs once even with two servers on one database. Cancel
sends the worker SIGTERM: its run ends after the current step, its unfinished
log is removed, and the job is ``cancelled``. A worker that dies fails its run
with the reason (``worker process died (signal 9)``); one stopped by a signal
that was not ours puts its run back in the queue once. Batches: one thread runs
them one after another with :func:`bas_acc.batch.run_batch` on their own folder
(``resume``: a batch started again goes on from its stored rows).

On start every job the database says is running (its server was killed) goes
back to the queue, so a job accepted is never lost: a run starts again from
the beginning, a batch resumes. With ``dask`` (a scheduler address) runs go to that
cluster instead, their logs shipped back (no progress until done), and batches too.
"""

from __future__ import annotations

import json
import multiprocessing.connection as mpc
import threading
import time
from pathlib import Path
from typing import Any

from bas_acc.batch.execute import INTERRUPTED
from bas_acc.batch.pool import _SIGNAL_CODES, STOP_GRACE_S, _Worker
from bas_acc.errors import BasAccError
from bas_acc.serve.checks import Limits, check_batch_text, resolve_client_run
from bas_acc.serve.db import Store
from bas_acc.serve.task import LOG_NAME, PROGRESS_NAME, ServedRun, read_progress

__all__ = ["Runner"]

_POLL_S = 0.1  # [s] how often the runner looks for queued jobs and cancels
_PROGRESS_S = 0.5  # [s] how often running jobs' progress goes to the database
_REQUEUES = 1  # a run whose worker was stopped by someone else's signal runs again once


def _one_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return text[0] if text else type(exc).__name__


class Runner:
    """Runs the queued jobs of ``store``; their files under ``data``."""

    def __init__(
        self, store: Store, data: Path, *, workers: int, limits: Limits, dask: str | None = None
    ) -> None:
        self.store, self.data, self.workers, self.limits = store, Path(data), workers, limits
        self.dask = dask  # a Dask scheduler address: runs and batches go there
        self._stop = threading.Event()
        self._cancel: set[str] = set()  # asked for, not yet sent
        self._stopping: set[str] = set()  # runs whose worker was sent SIGTERM to cancel them
        self._lock = threading.Lock()
        self._threads: list[threading.Thread] = []

    def run_folder(self, job_id: str) -> Path:
        """``DATA/runs/<id>``: a run's log, its progress, its cached summary and plot."""
        return self.data / "runs" / job_id

    def batch_folder(self, job_id: str) -> Path:
        """``DATA/batches/<id>``: a batch folder of :func:`bas_acc.batch.run_batch`."""
        return self.data / "batches" / job_id

    def start(self) -> Runner:
        """Requeue what a killed server left running, then start the two threads."""
        self.store.requeue_unfinished()
        runs = self._runs if self.dask is None else self._runs_dask
        for name, target in (("runs", runs), ("batches", self._batches)):
            t = threading.Thread(target=target, name=f"bas-acc-{name}", daemon=True)
            t.start()
            self._threads.append(t)
        return self

    def stop(self) -> None:
        """Stop handing out jobs; running runs go back to the queue (for the next start)."""
        self._stop.set()
        for t in self._threads:
            t.join(timeout=STOP_GRACE_S + 5.0)

    def cancel(self, job_id: str) -> None:
        """Ask the runner to stop the running run ``job_id`` (the caller checked it runs)."""
        with self._lock:
            self._cancel.add(job_id)

    # -- runs ----------------------------------------------------------------------------

    def _task(self, job_id: str, spec: str) -> ServedRun:
        cfg, _ = resolve_client_run(json.loads(spec), self.limits)
        folder = self.run_folder(job_id)
        if folder.is_dir():  # what a killed worker or server left
            for tmp in folder.glob(".*.tmp"):
                tmp.unlink(missing_ok=True)
            (folder / PROGRESS_NAME).unlink(missing_ok=True)
        return ServedRun(job_id, cfg, str(folder), ship_log=self.dask is not None)

    def _claimed(self, limit: int) -> list[ServedRun]:
        """Up to ``limit`` queued runs, oldest first, claimed and ready to run."""
        tasks: list[ServedRun] = []
        if limit <= 0:
            return tasks
        for job in self.store.jobs(kind="run", status="queued"):
            if len(tasks) >= limit:
                break
            if not self.store.claim(job.id):
                continue  # cancelled meanwhile, or another server took it
            try:
                tasks.append(self._task(job.id, job.spec))
            except BasAccError as exc:  # the server's limits changed since it was accepted
                self.store.finish(job.id, "failed", _one_line(exc))
        return tasks

    def _hand_out(self, pool: list[_Worker]) -> None:
        idle = [w for w in pool if w.ready and w.task is None]
        for task in self._claimed(len(idle)):
            w = idle.pop()
            try:
                w.give(task)
            except OSError:  # died between "ready" and its task: the job waits for another
                w.task = None
                self.store.requeue(task.id)

    def _ended(self, w: _Worker, row: dict[str, Any] | None, code: int | None) -> bool:
        """Record how ``w``'s run ended (``row``, or its exit ``code``); whether to replace it."""
        task = w.task
        w.task = None
        if task is None:
            return row is None
        cancelling = task.id in self._stopping
        self._stopping.discard(task.id)
        if row is not None and row.get("status") == "ok":
            self.store.finish(task.id, "done")
            return False
        if cancelling:
            p = read_progress(self.run_folder(task.id))
            if p is not None:
                self.store.progress(task.id, p)  # how far it got
            self.store.finish(task.id, "cancelled", "cancelled while it ran")
        elif row is not None and row.get("status") != INTERRUPTED:
            self.store.finish(task.id, "failed", row.get("error") or row.get("status"))
            return False
        elif row is not None or code in _SIGNAL_CODES:  # stopped by a signal not ours
            job = self.store.job(task.id)
            if job is not None and job.attempts <= _REQUEUES:
                self.store.requeue(task.id)
            else:
                self.store.finish(task.id, "failed", "worker process interrupted")
        else:
            why = f"signal {-code}" if code is not None and code < 0 else f"code {code}"
            self.store.finish(task.id, "failed", f"worker process died ({why})")
        return True  # an interrupted worker exits; a dead one is gone

    def _runs(self) -> None:
        pool = [_Worker() for _ in range(self.workers)]
        last_progress = 0.0
        try:
            while not self._stop.is_set():
                self._hand_out(pool)
                with self._lock:
                    cancels, self._cancel = self._cancel, set()
                for w in pool:
                    if w.task is not None and w.task.id in cancels:
                        self._stopping.add(w.task.id)
                        w.terminate()  # the run ends after its current step
                waiting = [w.conn for w in pool if w.task is not None or not w.ready]
                if waiting:
                    readable = set(mpc.wait(waiting, timeout=_POLL_S))
                else:
                    readable = set()
                    self._stop.wait(_POLL_S)
                for i, w in enumerate(pool):
                    if w.conn not in readable:
                        continue
                    try:
                        message: Any = w.conn.recv()
                    except (EOFError, OSError):
                        message = None
                    if message == "ready":
                        w.ready = True
                        continue
                    code = None if message is not None else w.exit_code()
                    if self._ended(w, message if isinstance(message, dict) else None, code):
                        w.kill()
                        pool[i] = _Worker()
                now = time.perf_counter()
                if now - last_progress > _PROGRESS_S:
                    last_progress = now
                    for w in pool:
                        if w.task is not None:
                            p = read_progress(self.run_folder(w.task.id))
                            if p is not None:
                                self.store.progress(w.task.id, p)
        finally:
            self._shutdown(pool)

    def _shutdown(self, pool: list[_Worker]) -> None:
        """Stop every worker; their runs go back to the queue for the next start."""
        for w in pool:
            if w.task is not None:
                self.store.requeue(w.task.id)
                w.kill()
            else:
                w.stop()
        for w in pool:
            w.kill()

    def _runs_dask(self) -> None:
        """Runs on the Dask cluster at ``self.dask``; their logs come back to the run folders.

        Dask reruns a task whose worker died on another worker; one that kills workers
        repeatedly fails with the reason. A running task cannot be stopped on a Dask
        worker: a cancelled run is marked at once and its result dropped when it comes.
        """
        from distributed import Client

        from bas_acc.batch.execute import execute_task

        client = Client(self.dask)
        running: dict[str, Any] = {}  # job id -> future
        try:
            while not self._stop.is_set():
                for task in self._claimed(256 - len(running)):
                    running[task.id] = client.submit(
                        execute_task, task, key=f"bas-acc-serve-{task.id}", pure=False
                    )
                with self._lock:
                    cancels, self._cancel = self._cancel, set()
                for job_id in cancels & set(running):
                    client.cancel(running.pop(job_id))
                    self.store.finish(job_id, "cancelled", "cancelled while it ran")
                for job_id, future in list(running.items()):
                    if not future.done():
                        continue
                    del running[job_id]
                    self._dask_ended(job_id, future)
                self._stop.wait(_POLL_S)  # no progress: a Dask worker's files are not here
        finally:
            for job_id, future in running.items():
                future.release()
                self.store.requeue(job_id)
            client.close()

    def _dask_ended(self, job_id: str, future: Any) -> None:
        try:
            row = future.result()
        except Exception as exc:  # noqa: BLE001 - KilledWorker, a lost worker, ...
            self.store.finish(job_id, "failed", f"{type(exc).__name__}: {_one_line(exc)}")
            return
        finally:
            future.release()
        data = row.pop("mcap_bytes", None)
        if row.get("status") == "ok" and data is not None:
            folder = self.run_folder(job_id)
            folder.mkdir(parents=True, exist_ok=True)
            tmp = folder / f".{LOG_NAME}.server.tmp"
            tmp.write_bytes(data)
            tmp.replace(folder / LOG_NAME)
            self.store.finish(job_id, "done")
        elif row.get("status") == INTERRUPTED:
            self.store.requeue(job_id)
        else:
            self.store.finish(job_id, "failed", row.get("error") or row.get("status"))

    # -- batches -------------------------------------------------------------------------

    def _batches(self) -> None:
        while not self._stop.is_set():
            queued = self.store.jobs(kind="batch", status="queued")
            job = next((j for j in queued if self.store.claim(j.id)), None)
            if job is None:
                self._stop.wait(_POLL_S * 5)
                continue
            self._run_batch(job.id, job.spec)

    def _run_batch(self, job_id: str, text: str) -> None:
        from bas_acc.batch import run_batch

        def progress(done: int, failed: int, total: int) -> None:
            counts = {"done": done, "failed": failed, "total": total}
            self.store.progress(job_id, done / total if total else 1.0, counts)

        try:
            spec = check_batch_text(text, self.limits)
            where = {"workers": self.workers} if self.dask is None else {"scheduler": self.dask}
            summary = run_batch(
                spec, self.batch_folder(job_id), resume=True, on_progress=progress, **where
            )
        except BasAccError as exc:
            self.store.finish(job_id, "failed", _one_line(exc))
            return
        except Exception as exc:  # noqa: BLE001 - a batch that breaks fails, the server goes on
            self.store.finish(job_id, "failed", f"{type(exc).__name__}: {_one_line(exc)}")
            return
        counts = {k: getattr(summary, k) for k in ("runs", "ok", "failed", "timeout", "missing")}
        self.store.progress(job_id, 1.0, counts)
        self.store.finish(job_id, "done")
