"""SIGINT and SIGTERM: stop at a safe point, clean up, exit 130 or 143.

Two modes, for the main thread (in other threads they do nothing: Python runs
signal handlers in the main thread only), never put over a signal the process
ignores (``nohup``):

- :func:`signals_raise` (every ``bas-acc`` command runs in it): the signal
  raises :class:`Interrupted` where the program is, like Ctrl-C's
  ``KeyboardInterrupt``; for code with nothing half-written to protect. It is
  also appended to :data:`PENDING`, so a signal whose exception some code
  swallowed (a library's ``except BaseException``, an exception in a weakref
  callback) still stops the next safe point of a deferred block within.
- :func:`signals_deferred` (around a run, a batch, a worker's task): the signal
  only appends to :data:`PENDING`. The step loop tests ``if PENDING`` between
  steps and ends the run with an ``end`` event ``reason="interrupted"``; SUMO's
  start-up and the batch pool call :func:`check` (raises :class:`Interrupted`)
  or :func:`pending` at their own safe points. So a signal never lands in the
  middle of a step, a log record, a row or a clean-up, unless the work does not
  reach its safe point in time (below).

A step that does not come back (a plugin's controller or world blocked in
``time.sleep``, a busy loop, a C call) cannot reach a safe point, so the outermost
deferred block also runs a watchdog thread, woken by the signal itself
(:func:`signal.set_wakeup_fd`, written even while the main thread is stuck in C):

1. :data:`GRACE_S` after the first signal, or at once on a second one, the signal
   *raises* :class:`Interrupted` in the main thread (re-sent to it, so that a
   blocking call such as ``time.sleep`` returns): the loop ends the log
   ``interrupted`` where the step was and the command exits 130/143 as usual;
2. :data:`ABANDON_S` later, if the main thread still has not left the block (a C
   loop that never returns to Python), the watchdog runs what :func:`on_abandon`
   registered (the run closes its log with an ``interrupted`` end, taking the
   recorder's last step), prints one line and ends the process with ``os._exit``.

:class:`Interrupted` subclasses ``KeyboardInterrupt``: what already handles
Ctrl-C handles SIGTERM the same way. ``exit_code`` is ``128 + signum``.
"""

from __future__ import annotations

import os
import select
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from types import FrameType
from typing import Any

__all__ = [
    "Interrupted",
    "PENDING",
    "SIGNALS",
    "Stop",
    "ABANDON_S",
    "GRACE_S",
    "check",
    "grace",
    "on_abandon",
    "pending",
    "signal_name",
    "signals_deferred",
    "signals_raise",
]

SIGNALS = (signal.SIGINT, signal.SIGTERM)

PENDING: list[int] = []
"""Signals received, oldest first (empty outside signals_deferred() and signals_raise())."""

_deferred = [0]  # nesting depth of signals_deferred()
_raising = [0]  # nesting depth of signals_raise()
_DEFER, _RAISE, _RAISED = 0, 1, 2
_hard = [_DEFER]  # _RAISE: the watchdog gave up waiting, the next signal raises (once)

GRACE_S = 3.0
"""[s] after the first signal, how long deferred work may take to reach its safe point."""
ABANDON_S = 2.0
"""[s] after a signal raised in the main thread, how long before the process is abandoned."""

_GRACE = [GRACE_S]  # the grace in force (see grace())

Abandon = Callable[[int, "FrameType | None"], "str | None"]
_ABANDON: list[Abandon] = []


def signal_name(signum: int) -> str:
    """``SIGINT``, ``SIGTERM``, ... (the number if it has no name)."""
    try:
        return signal.Signals(signum).name
    except ValueError:
        return f"signal {signum}"


class Interrupted(KeyboardInterrupt):
    """A SIGINT or SIGTERM stopped the work; ``exit_code`` is ``128 + signum``."""

    def __init__(self, signum: int, detail: str = "") -> None:
        super().__init__(signal_name(signum))
        self.signum = signum
        self.detail = detail  # what was done before stopping, for the one line on stderr
        self.name = signal_name(signum)
        self.exit_code = 128 + signum


def _handler(signum: int, _frame: FrameType | None) -> None:
    PENDING.append(signum)  # kept even when raised: the exception may be swallowed
    if _deferred[0] > 0:  # raised once (a second signal, or the watchdog's), then deferred
        if _hard[0] == _RAISED or (_hard[0] == _DEFER and len(PENDING) < 2):
            return
        _hard[0] = _RAISED
    raise Interrupted(PENDING[0])


@contextmanager
def grace(seconds: float) -> Iterator[None]:
    """Within: the watchdog waits at least ``seconds`` after a signal (work bounded on its own).

    For code that stops in a bounded time by itself, longer than :data:`GRACE_S`
    (the batch pool gives its workers time to end their runs).
    """
    before = _GRACE[0]
    _GRACE[0] = max(before, seconds)
    try:
        yield
    finally:
        _GRACE[0] = before


@contextmanager
def on_abandon(fn: Abandon) -> Iterator[None]:
    """Within: if the watchdog abandons the process, it calls ``fn(signum, main_frame)`` first.

    ``main_frame`` is the main thread's current frame (where it is stuck). ``fn``
    runs in the watchdog thread while the main thread is stuck elsewhere; it
    closes what must not be left half-written and may return a few words for the
    line the watchdog prints. The latest registered runs first.
    """
    _ABANDON.append(fn)
    try:
        yield
    finally:
        _ABANDON.remove(fn)


class _Watchdog:
    """Wakes on a signal (the wakeup fd); stops or abandons a main thread that does not return."""

    def __init__(self, signals: tuple[int, ...]) -> None:
        self.signals = frozenset(int(s) for s in signals)
        self.done = threading.Event()
        self.read_fd, self.write_fd = os.pipe()
        os.set_blocking(self.write_fd, False)
        self.main = threading.main_thread().ident
        self.thread = threading.Thread(target=self._watch, name="bas_acc-signal-watchdog",
                                       daemon=True)  # fmt: skip
        self.thread.start()
        self.previous = signal.set_wakeup_fd(self.write_fd, warn_on_full_buffer=False)

    def close(self) -> None:
        """The block ended: stop watching, give the wakeup fd back."""
        self.done.set()
        signal.set_wakeup_fd(self.previous)
        os.close(self.write_fd)  # the thread reads the end of the pipe
        self.thread.join(1.0)
        os.close(self.read_fd)

    def _watch(self) -> None:
        first: int | None = None
        deadline = None
        count = 0
        while not self.done.is_set():
            wait = None if deadline is None else max(0.0, deadline - time.monotonic())
            try:
                ready, _, _ = select.select([self.read_fd], [], [], wait)
                data = os.read(self.read_fd, 64) if ready else b""
            except OSError:
                return
            if ready and not data:
                return  # closed: the block ended
            for signum in data:
                if signum in self.signals:
                    count += 1
                    first = signum if first is None else first
            if first is not None and deadline is None:
                deadline = time.monotonic() + _GRACE[0]
            if first is not None and count >= 2:  # the handler raises on the second itself
                self._stop(first, resend=False)
                return
            if first is not None and time.monotonic() >= deadline:  # type: ignore[operator]
                self._stop(first, resend=True)
                return

    def _stop(self, signum: int, resend: bool) -> None:
        """Raise in the main thread; if it still does not come back, abandon the process."""
        if resend and _hard[0] == _DEFER:
            _hard[0] = _RAISE
            try:  # sent again, so that a blocking call (time.sleep) returns and the handler raises
                signal.pthread_kill(self.main, signum)  # type: ignore[arg-type]
            except OSError:  # pragma: no cover - the main thread is gone
                pass
        if self.done.wait(ABANDON_S):
            return
        frame = sys._current_frames().get(self.main)  # type: ignore[arg-type]
        words = []
        for fn in reversed(list(_ABANDON)):
            try:
                said = fn(signum, frame)
            except BaseException:  # noqa: BLE001 - the process ends anyway
                said = None
            if said:
                words.append(said)
        if self.done.is_set():  # it came back meanwhile: let it finish
            return
        detail = f" ({'; '.join(words)})" if words else ""
        line = f"error: interrupted by {signal_name(signum)}: the work did not stop{detail}\n"
        try:
            sys.stdout.flush()
        except Exception:  # noqa: BLE001
            pass
        try:
            os.write(2, line.encode(errors="replace"))
        finally:
            os._exit(128 + signum)


@contextmanager
def _installed(signals: tuple[int, ...]) -> Iterator[None]:
    """Put :func:`_handler` on ``signals`` (main thread only; ignored signals stay ignored)."""
    previous: dict[int, Any] = {}
    if threading.current_thread() is threading.main_thread():
        for s in signals:
            old = signal.getsignal(s)
            if old is not signal.SIG_IGN and old is not _handler:
                previous[s] = old
                signal.signal(s, _handler)
    try:
        yield
    finally:
        for s, old in previous.items():
            signal.signal(s, old)


@contextmanager
def signals_raise(signals: tuple[int, ...] = SIGNALS) -> Iterator[None]:
    """Within: SIGINT and SIGTERM raise :class:`Interrupted` at once (and mark :data:`PENDING`).

    The outermost block clears :data:`PENDING` when it ends.
    """
    _raising[0] += 1
    try:
        with _installed(signals):
            yield
    finally:
        _raising[0] -= 1
        if _raising[0] == 0 and _deferred[0] == 0:
            PENDING.clear()


class Stop:
    """What :func:`signals_deferred` yields: ``signum`` is the first signal received, or None."""

    def __init__(self) -> None:
        self.signum: int | None = None

    @property
    def name(self) -> str | None:
        """The signal's name (``SIGINT``), or None."""
        return None if self.signum is None else signal_name(self.signum)


@contextmanager
def signals_deferred(signals: tuple[int, ...] = SIGNALS) -> Iterator[Stop]:
    """Within: SIGINT and SIGTERM only append to :data:`PENDING`; safe points poll it.

    On the way out the yielded :class:`Stop` holds the first signal received
    (the caller decides: print what it has, then exit 130 or 143). Nests: the
    outermost block clears :data:`PENDING` when it ends, and when it begins unless
    it is inside :func:`signals_raise` (a signal raised there and swallowed still counts).
    """
    stop = Stop()
    if threading.current_thread() is not threading.main_thread():
        yield stop  # signals reach the main thread only: nothing to defer here
        return
    if _deferred[0] == 0 and _raising[0] == 0:
        PENDING.clear()
    outermost = _deferred[0] == 0
    _deferred[0] += 1
    watchdog = None
    try:
        with _installed(signals):
            if outermost:
                try:
                    watchdog = _Watchdog(signals)
                except (OSError, ValueError, RuntimeError):  # no fd or thread left: poll only
                    watchdog = None
            yield stop
    finally:
        _deferred[0] -= 1
        if watchdog is not None:
            watchdog.close()
        if outermost:
            _hard[0] = _DEFER
        stop.signum = PENDING[0] if PENDING else None
        if _deferred[0] == 0 and _raising[0] == 0:
            PENDING.clear()


def pending() -> int | None:
    """The first signal received in deferred mode, or None."""
    return PENDING[0] if PENDING else None


def check() -> None:
    """Raise :class:`Interrupted` if a signal arrived in deferred mode (a safe point)."""
    if PENDING:
        raise Interrupted(PENDING[0])
