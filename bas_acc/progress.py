"""A progress bar on stderr for long work (runs, sweeps, batches), shown only when needed.

Only on a terminal: when stderr is a file or a pipe (CI), nothing is drawn, so
stderr holds only the ``error:`` and ``warning:`` lines.
"""

from __future__ import annotations

import threading
import time
from typing import Any

__all__ = ["LazyProgress", "LazyStatus"]

_NO_BAR = object()  # stderr is not a terminal: draw nothing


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

        console = Console(stderr=True)
        if not console.is_terminal:
            self.bar = _NO_BAR
            return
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
        self.bar = Progress(*columns, console=console, transient=failed is None)
        self.bar.start()
        # the ETA comes from the work done while the bar is shown (rich's speed)
        self.task = self.bar.add_task(self.label, total=total, completed=done, failed=failed or 0)

    def update(self, done: float, total: float, failed: int | None = None) -> None:
        """Report progress; the bar starts on the first call after ``after_s`` seconds."""
        if self.bar is None:
            if time.perf_counter() - self.t0 < self.after_s or done >= total > 0 and failed is None:
                return
            self._start(done, total, failed)
        if self.bar is _NO_BAR:
            return
        fields = {} if failed is None else {"failed": failed}
        self.bar.update(self.task, completed=done, total=total, **fields)

    def close(self) -> None:
        """Stop the bar (if it was shown)."""
        if self.bar is not None and self.bar is not _NO_BAR:
            self.bar.stop()


class LazyStatus:
    """A spinner and the elapsed time on stderr, for work of unknown length, after ``after_s``.

    Use as a context manager around the work (which runs in the calling thread;
    a timer thread shows the spinner if the work is still going after ``after_s``).
    """

    def __init__(self, label: str, *, after_s: float = 1.0) -> None:
        self.label, self.after_s = label, after_s
        self.bar: Any = None
        self._lock = threading.Lock()
        self._done = False
        self._timer = threading.Timer(after_s, self._start)
        self._timer.daemon = True

    def _start(self) -> None:
        from rich.console import Console
        from rich.progress import Progress, SpinnerColumn, TextColumn, TimeElapsedColumn

        with self._lock:
            console = Console(stderr=True)
            if self._done or not console.is_terminal:
                return
            self.bar = Progress(
                SpinnerColumn(),
                TextColumn(self.label),
                TimeElapsedColumn(),
                console=console,
                transient=True,
            )
            self.bar.add_task(self.label, total=None)
            self.bar.start()

    def __enter__(self) -> LazyStatus:
        self._timer.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """Stop the spinner (if it was shown) or keep it from appearing."""
        self._timer.cancel()
        with self._lock:
            self._done = True
            if self.bar is not None:
                self.bar.stop()
                self.bar = None
