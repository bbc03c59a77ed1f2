"""Run a batch: plan, skip what already has a result, execute, store each row, build the table."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from bas_acc.batch.execute import RunTask
from bas_acc.batch.pool import default_workers, hard_limit_s, run_local
from bas_acc.batch.results import ResultStore, write_table
from bas_acc.batch.spec import BatchSpec
from bas_acc.errors import ConfigError

__all__ = ["BatchSummary", "run_batch", "default_out"]

# on_progress(done, failed, total): called once before the first run and after each row
ProgressFn = Callable[[int, int, int], None]


@dataclass
class BatchSummary:
    """What a batch did: counts over all its runs, and where the table is."""

    out: Path
    runs: int  # runs in the spec
    ran: int  # executed by this call
    skipped: int  # already had a result (--resume)
    ok: int
    failed: int
    timeout: int
    missing: int  # still without a result (interrupted)
    table: Path
    csv: Path
    wall_s: float

    def to_dict(self) -> dict[str, Any]:
        """A JSON-able dict."""
        return {k: str(v) if isinstance(v, Path) else v for k, v in self.__dict__.items()}


def default_out(spec: BatchSpec) -> Path:
    """``logs/batch-<name>``."""
    return Path("logs") / f"batch-{spec.name}"


def run_batch(
    spec: BatchSpec,
    out: str | Path | None = None,
    *,
    workers: int | None = None,
    scheduler: Any = None,
    resume: bool = False,
    retry_failed: bool = False,
    on_progress: ProgressFn | None = None,
) -> BatchSummary:
    """Run every run of ``spec`` without a result into ``out``; return the counts.

    Without ``resume`` the folder must not hold results yet. With it, runs that
    have a row are skipped (``retry_failed`` also reruns failed and timed-out
    ones). Ids are configuration hashes, so a resumed spec may also have grown.
    On Ctrl-C the rows finished so far are kept and the table is still written.
    """
    t0 = time.perf_counter()
    if workers is not None and scheduler is not None:
        raise ConfigError("give --workers or --scheduler, not both")
    if workers is not None and workers < 1:
        raise ConfigError(f"workers must be >= 1, got workers={workers}")
    store = ResultStore(out if out is not None else default_out(spec))
    if store.has_results() and not resume:
        raise ConfigError(
            f"{store.out} already holds batch results; pass --resume to continue it "
            "or choose another -o DIR"
        )
    if store.out.exists() and not store.out.is_dir():
        raise ConfigError(f"-o must be a folder, got '{store.out}' (a file)")
    store.lock()
    try:
        return _run_locked(spec, store, workers, scheduler, retry_failed, on_progress, t0)
    finally:
        store.unlock()


def _run_locked(
    spec: BatchSpec,
    store: ResultStore,
    workers: int | None,
    scheduler: Any,
    retry_failed: bool,
    on_progress: ProgressFn | None,
    t0: float,
) -> BatchSummary:
    store.prepare()
    (store.out / "spec.toml").write_text(spec.text)
    done = store.read()
    keep = ("ok",) if retry_failed else ("ok", "failed", "timeout")
    todo = [r for r in spec.runs if not (r.id in done and done[r.id]["status"] in keep)]
    skipped = len(spec.runs) - len(todo)
    counts = {"done": skipped, "failed": sum(
        1 for r in spec.runs if r.id in done and done[r.id]["status"] != "ok"
        and done[r.id]["status"] in keep)}  # fmt: skip
    total = len(spec.runs)
    if on_progress:
        on_progress(counts["done"], counts["failed"], total)

    def on_row(row: dict[str, Any]) -> None:
        store.write(row)
        counts["done"] += 1
        counts["failed"] += row["status"] != "ok"
        if on_progress:
            on_progress(counts["done"], counts["failed"], total)

    tasks = [
        RunTask(r.id, r.config, str(store.mcap_path(r.id)), timeout_s=spec.timeout_s) for r in todo
    ]
    try:
        if scheduler is not None:
            from bas_acc.batch.cluster import run_dask

            run_dask(tasks, on_row, scheduler=scheduler)
        else:
            run_local(
                tasks,
                on_row,
                workers=workers or default_workers(),
                hard_limit=hard_limit_s(spec.timeout_s),
            )
    finally:
        table, csv, _ = write_table(spec, store)
    rows = store.read()
    status = [rows[r.id]["status"] for r in spec.runs if r.id in rows]
    return BatchSummary(
        out=store.out,
        runs=total,
        ran=counts["done"] - skipped,
        skipped=skipped,
        ok=status.count("ok"),
        failed=status.count("failed"),
        timeout=status.count("timeout"),
        missing=total - len(status),
        table=table,
        csv=csv,
        wall_s=round(time.perf_counter() - t0, 3),
    )
