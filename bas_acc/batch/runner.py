"""Run a batch: plan, skip what already has a result, execute, store each row, build the table.

Whose folder: a new or empty ``-o`` becomes a batch folder (``batch.json`` is
written first); a folder with files of someone else's is refused before
anything is written; a batch folder needs ``--resume``, and ``--resume`` needs
the spec it holds or one that only adds runs to it (stored beside it as
``spec.2.toml``, ...; the first ``spec.toml`` is never rewritten and no row is
ever dropped).
"""

from __future__ import annotations

import time
import tomllib
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from bas_acc.batch.execute import RunTask
from bas_acc.batch.pool import default_workers, hard_limit_s, run_local
from bas_acc.batch.results import MARKER, ResultStore, write_table
from bas_acc.batch.spec import BatchSpec, parse_batch_spec
from bas_acc.errors import ConfigError
from bas_acc.interrupt import Interrupted
from bas_acc.outputs import output_folder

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

    ``out`` must be new, empty, or a batch folder (with its ``batch.json``);
    anything else is refused before a file is written. Without ``resume`` it
    must not be a batch folder yet. With it, ``spec`` must have every run of
    the spec stored there (it may add runs: ids are configuration hashes, and
    the extension is stored beside the first spec); runs that have a row are
    skipped (``retry_failed`` also reruns failed and timed-out ones). On Ctrl-C
    or SIGTERM the rows finished so far are kept, the table is still written,
    and :class:`~bas_acc.interrupt.Interrupted` is raised.
    """
    t0 = time.perf_counter()
    if workers is not None and scheduler is not None:
        raise ConfigError("give --workers or --scheduler, not both")
    if workers is not None and workers < 1:
        raise ConfigError(f"workers must be >= 1, got workers={workers}")
    folder = Path(out) if out is not None else default_out(spec)
    store = ResultStore(folder)
    _refuse_foreign(store)  # before anything is created or written in it
    output_folder(folder, "-o")
    store.lock()
    try:
        _refuse_foreign(store)  # again, now that no other batch can be writing it
        _claim(spec, store, resume)
        return _run_locked(spec, store, workers, scheduler, retry_failed, on_progress, t0)
    finally:
        store.unlock()


def _refuse_foreign(store: ResultStore) -> None:
    foreign = store.foreign()
    if foreign:
        more = f", ... ({len(foreign)} in all)" if len(foreign) > 5 else ""
        shown = ", ".join(foreign[:5]) + more
        raise ConfigError(
            f"-o must be a new or empty folder or a batch folder, got -o='{store.out}' "
            f"(it holds {shown}, and no {MARKER}); refusing to write there"
        )


def _claim(spec: BatchSpec, store: ResultStore, resume: bool) -> None:
    """Make ``store`` this batch's folder, or check that it is (the --resume rules)."""
    marker = store.marker()
    if marker is None:
        marker = store.claim(spec.name)
    elif not resume:
        rows = len(store.read())
        raise ConfigError(
            f"-o '{store.out}' already holds a batch ({rows} finished runs); pass --resume "
            "to continue it, or choose another -o"
        )
    if not marker["specs"]:
        store.add_spec(marker, spec.text)
        return
    latest = marker["specs"][-1]
    try:
        stored = parse_batch_spec(
            (store.out / latest).read_text(), source=latest, name=marker.get("name", spec.name)
        )
    except OSError as exc:
        raise ConfigError(f"cannot read the spec of batch '{store.out}': {exc}") from None
    added = _compare(stored, spec, store.out / latest)
    if added or stored.timeout_s != spec.timeout_s:
        store.add_spec(marker, spec.text)


def _compare(stored: BatchSpec, given: BatchSpec, where: Path) -> int:
    """How many runs ``given`` adds to ``stored``; ConfigError if it leaves any out."""
    have = {r.id for r in given.runs}
    removed = [r for r in stored.runs if r.id not in have]
    if not removed:
        return len(have) - len(stored.runs)
    old = {r.id for r in stored.runs}
    added = sum(1 for r in given.runs if r.id not in old)
    key = _first_difference(stored.text, given.text)
    raise ConfigError(
        f"--resume needs the batch's spec or one that only adds runs to it; this spec "
        f"{('changes ' + key + ', ') if key else ''}leaves out {len(removed)} of the "
        f"{len(stored.runs)} runs of '{where}' (first: {removed[0].label()}) and adds "
        f"{added}; the batch and its rows stay as they are: use a new -o for this spec"
    )


def _flat(table: Any, prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    if isinstance(table, dict):
        for k, v in table.items():
            out.update(_flat(v, f"{prefix}.{k.replace('-', '_')}" if prefix else k))
    else:
        out[prefix] = table
    return out


def _first_difference(old_text: str, new_text: str) -> str:
    """``base.duration (10.0 -> 20.0)``: the first key whose value differs, in file order."""
    try:
        old, new = _flat(tomllib.loads(old_text)), _flat(tomllib.loads(new_text))
    except tomllib.TOMLDecodeError:
        return ""
    for key in [*new, *(k for k in old if k not in new)]:
        if key not in old:
            return f"{key} (added: {new[key]!r})"
        if key not in new:
            return f"{key} (removed: was {old[key]!r})"
        if old[key] != new[key]:
            return f"{key} ({old[key]!r} -> {new[key]!r})"
    return ""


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
    except Interrupted as exc:
        exc.detail = exc.detail or f"after {counts['done']} of {total} runs"
        raise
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
