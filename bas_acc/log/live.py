"""Live view: a run streamed to Foxglove while it runs, paced to a multiple of real time.

:class:`LiveView` starts foxglove-sdk's WebSocket server on a foxglove
``Context`` of its own, and the :class:`~bas_acc.log.recorder.Recorder` logs on
that context (``Recorder(..., context=live.context)``): the server and the MCAP
writer are two sinks of the same channels, so a client sees the file's topics,
schemas, log times and payloads, and the file does not depend on whether
anyone watches. The channels are created before the server starts
(:func:`~bas_acc.log.recorder.log_channels`), so a client learns of them all
as it connects: foxglove-sdk refuses a subscription to a channel advertised
while the client was connected if the subscription comes back before the
server has noted the advertisement ("attempted to subscribe to unknown
channel"), and such a subscription stays refused. :meth:`LiveView.paced`
wraps the recorder for the step loop (which knows nothing of this): before a
step is written it waits until the wall clock is ``t / speed`` past the first
step, after it broadcasts the step's time (the server has the ``time``
capability, so Foxglove's clock is the simulation's).
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from types import TracebackType
from typing import Any, Protocol

import foxglove
from foxglove.websocket import Capability, WebSocketServer

from bas_acc.errors import ConfigError
from bas_acc.interrupt import PENDING
from bas_acc.log.recorder import log_channels

__all__ = ["LiveView", "check_port", "check_speed", "DEFAULT_PORT", "DEFAULT_SPEED"]

DEFAULT_PORT = 8765  # Foxglove's default for a WebSocket data source
DEFAULT_SPEED = 1.0  # [× real time]
MAX_SLEEP = 0.1  # [s] a long wait is cut in slices, so Ctrl-C is seen within this
LINGER = 0.25  # [s] between a run's end and the server's stop: its last messages go out


def check_port(port: object) -> int:
    """``port`` if it is an integer in 0..65535 (0: any free port), else :class:`ConfigError`."""
    if not isinstance(port, int) or isinstance(port, bool) or not 0 <= port <= 65535:
        raise ConfigError(
            f"port must be an integer in 0..65535 (0: any free port), got port={port!r}"
        )
    return port


def check_speed(speed: object) -> float:
    """``speed`` [× real time] if it is a finite number >= 0 (0: as fast as it goes)."""
    if (
        not isinstance(speed, (int, float))
        or isinstance(speed, bool)
        or not math.isfinite(speed)
        or speed < 0
    ):
        raise ConfigError(
            f"speed must be a finite number >= 0 (times real time, 0: as fast as it goes), "
            f"got speed={speed!r}"
        )
    return float(speed)


class _Recorder(Protocol):
    def record(self, step: tuple[Any, ...]) -> None: ...

    def event(self, t: float, kind: str, detail: Mapping[str, object] | None = None) -> None: ...


class LiveView:
    """A Foxglove WebSocket server on ``host:port`` showing a run paced to ``speed``× real time.

    :meth:`start` binds the port (a port in use is a :class:`ConfigError`, so
    it fails before the run); :meth:`stop` (or leaving ``with``) closes every
    client's connection. ``speed`` 0 runs as fast as it goes (a slow client
    then misses messages: the server drops the oldest it cannot send; the log
    has them all). ``omit``: the per-step topics the run's log leaves out (see
    :func:`bas_acc.cosim.run.fixed_topics`), which it then does not advertise.
    """

    def __init__(
        self,
        *,
        host: str = "127.0.0.1",
        port: int = DEFAULT_PORT,
        speed: float = DEFAULT_SPEED,
        name: str = "bas_acc",
        omit: Sequence[str] = (),
    ) -> None:
        self.host = host
        self.omit = tuple(omit)  # the per-step topics the run's log leaves out (Recorder's omit)
        self.port = check_port(port)
        self.speed = check_speed(speed)
        self.name = name
        self.context = foxglove.Context()
        self._server: WebSocketServer | None = None
        self._channels: list[foxglove.Channel] = []
        self._wall0: float | None = None  # perf_counter at the first step

    def start(self) -> LiveView:
        """Create the log's channels, then start the server (``port`` 0: the free port it got)."""
        # before any client (see the module's note), and only the log's
        self._channels = log_channels(self.context, self.omit)
        try:
            self._server = foxglove.start_server(
                name=self.name,
                host=self.host,
                port=self.port,
                capabilities=[Capability.Time],
                context=self.context,
            )
        except RuntimeError as exc:
            reason = str(exc).removeprefix("FoxgloveError: ")
            raise ConfigError(
                f"port {self.port} on {self.host} cannot be used for --live ({reason}); "
                "choose another with --port (0: any free port)"
            ) from None
        self.port = self._server.port
        self._server.broadcast_time(0)
        return self

    @property
    def url(self) -> str:
        """``ws://host:port``: what Foxglove's "Open connection…" takes."""
        return f"ws://{self.host}:{self.port}"

    def app_url(self) -> str | None:
        """The Foxglove app's address that opens this server (None once stopped)."""
        return None if self._server is None else self._server.app_url()

    def at(self, t: float) -> None:
        """Wait until the wall clock is ``t / speed`` [s] past the first step (``t`` [s])."""
        now = time.perf_counter()
        if self._wall0 is None:
            self._wall0 = now - (t / self.speed if self.speed > 0 else 0.0)
        if self.speed == 0:
            return
        due = self._wall0 + t / self.speed
        while now < due and not PENDING:  # a signal: the loop ends after this step
            time.sleep(min(due - now, MAX_SLEEP))
            now = time.perf_counter()

    def broadcast_time(self, t: float) -> None:
        """Tell the clients the simulation is at ``t`` [s]."""
        if self._server is not None:
            self._server.broadcast_time(round(t * 1e9))

    def paced(self, recorder: _Recorder) -> _PacedRecorder:
        """``recorder`` for the step loop, each step written at its time and then broadcast."""
        return _PacedRecorder(self, recorder)

    def stop(self) -> None:
        """Stop the server (clients are disconnected); idempotent.

        After a run it first waits :data:`LINGER`, so the clients get the run's
        last messages (its ``end`` event), which the server still had to send.
        """
        server, self._server = self._server, None
        if server is not None:
            if self._wall0 is not None:
                time.sleep(LINGER)
            server.stop()

    def __enter__(self) -> LiveView:
        if self._server is None:
            self.start()
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.stop()


class _PacedRecorder:
    """What the step loop records through with a live view: pace, write, broadcast the time."""

    __slots__ = ("_live", "_recorder", "event", "traffic")

    def __init__(self, live: LiveView, recorder: _Recorder) -> None:
        self._live = live
        self._recorder = recorder
        self.event = recorder.event
        self.traffic = getattr(recorder, "traffic", None)  # /traffic, between steps

    def record(self, step: tuple[Any, ...]) -> None:
        """Write ``step`` (a ``StepRecord``, t [s] first) at its wall time, then send its time."""
        t = step[0]
        self._live.at(t)
        self._recorder.record(step)
        self._live.broadcast_time(t)
