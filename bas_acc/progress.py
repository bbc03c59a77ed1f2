"""A progress bar on stderr for long work (runs, sweeps, batches), shown only when needed."""

from __future__ import annotations

import time
from typing import Any

__all__ = ["LazyProgress"]


class LazyProgress:
    """A rich progress bar on stderr that appears once the work has taken ``after_s`` seconds.

    ``update(done, total, failed=None)``; ``unit`` labels the counts ("runs",
    "s simulated"); with ``failed`` given, the failures and the elapsed time are
    shown too. stdout is left alone (it may carry ``--json``).
    """

    def __init__(self, label: str, *, unit: str = "", after_s: float = 2.0) -> None:
        self.label, self.unit, self.after_s = label, unit, after_s
        self.t0 = time.perf_counter()
        self.bar: Any = None
        self.task: Any = None

    def _start(self, done: float, total: float, failed: int | None) -> None:
        from rich.console import Console
        from rich.progress import (
            BarColumn,
            Progress,
            TextColumn,
            TimeElapsedColumn,
            TimeRemainingColumn,
        )

        columns: list[Any] = [
            TextColumn("{task.description}"),
            BarColumn(),
            TextColumn(f"{{task.completed:.0f}}/{{task.total:.0f}} {self.unit}".rstrip()),
        ]
        if failed is not None:
            columns += [
                TextColumn("· [red]{task.fields[failed]} failed[/red] ·"),
                TimeElapsedColumn(),
            ]
        columns += [TextColumn("· ETA"), TimeRemainingColumn()]
        self.bar = Progress(*columns, console=Console(stderr=True), transient=failed is None)
        self.bar.start()
        # the ETA comes from the work done while the bar is shown (rich's speed)
        self.task = self.bar.add_task(self.label, total=total, completed=done, failed=failed or 0)

    def update(self, done: float, total: float, failed: int | None = None) -> None:
        """Report progress; the bar starts on the first call after ``after_s`` seconds."""
        if self.bar is None:
            if time.perf_counter() - self.t0 < self.after_s or done >= total > 0 and failed is None:
                return
            self._start(done, total, failed)
        fields = {} if failed is None else {"failed": failed}
        self.bar.update(self.task, completed=done, total=total, **fields)

    def close(self) -> None:
        """Stop the bar (if it was shown)."""
        if self.bar is not None:
            self.bar.stop()
