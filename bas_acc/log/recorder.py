"""The recorder: the only writer of a run's MCAP file.

It keeps mcap's order (header, the ``run`` metadata, attachments, channels,
integer-ns messages, summary) and is built for speed: a per-step message is
packed by one :mod:`struct` call straight from the step's floats, in the
protobuf layout of :func:`~bas_acc.log.topics.wire_layout` (None is written as
NaN), events and ``/traffic`` are encoded by orjson (NaN and ±Infinity as
``null``: strict JSON), and all of it goes through foxglove-sdk's Rust MCAP
writer, which measured about 2-3× faster than the pure-Python ``mcap`` writer
(see ``bench/loop_writer.py``). Chunks are closed and flushed
at every whole second of simulated time, so a killed run loses at most about
one second.

The loop hands :meth:`Recorder.record` one :class:`~bas_acc.log.topics.StepRecord`
per step. The method is generated from the topics table when this module is
imported, as :func:`collections.namedtuple` and dataclasses generate theirs:
each per-step topic becomes one ``struct`` call over its fields, read from the
record fields ``TOPICS`` names (``Field.source``), so the table is the only
list of fields and a step costs what hand-written code costs
(``Recorder.record.__source__`` shows the code).

The writer writes through :class:`_Sink`, a thin file object of ours: the
first ``OSError`` (disk full, I/O error) is kept, every later write is
refused, so a log that failed never gets a footer (readers call it truncated),
and the recorder raises one :class:`LogError` naming the file and the reason:
``cannot write log '/dev/full': No space left on device``.
"""

from __future__ import annotations

import contextlib
import importlib.metadata
import linecache
import logging
import math
import mimetypes
import operator
import os
import platform
import struct
from collections import deque
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, is_dataclass
from enum import Enum
from functools import lru_cache
from pathlib import Path
from types import TracebackType
from typing import Any, BinaryIO

import foxglove
import orjson
from foxglove.mcap import MCAPCompression, MCAPWriteOptions, MCAPWriter
from foxglove.messages import SceneUpdate

import bas_acc
from bas_acc.errors import ConfigError, LogError, check_positive
from bas_acc.log.scene import encode_platoon_scene, encode_scene
from bas_acc.log.topics import (
    EVENT_KINDS,
    RUN_METADATA,
    SCENE_TOPIC,
    TOPICS,
    TRAFFIC_TOPIC,
    StepRecord,
    Topic,
    json_schema,
    proto_schema,
    step_fields,
    wire_layout,
)
from bas_acc.outputs import output_file

__all__ = [
    "Recorder",
    "StepRecord",
    "writer_options",
    "open_writer",
    "FLUSH_INTERVAL_NS",
    "COMPRESSIONS",
    "DEFAULT_TAU_D",
    "as_logged",
    "Decimated",
    "check_log_path",
    "log_channels",
]

FLUSH_INTERVAL_NS = 1_000_000_000  # close the chunk at every whole second of simulated time
CHUNK_SIZE = 64 * 1024  # [bytes] upper bound between flushes (about 1.3 s at dt = 0.01)
DEFAULT_TAU_D = 1.8  # [s] zone length factor when run_config has no "tau_d"

_OPT = orjson.OPT_SERIALIZE_NUMPY
_dumps = orjson.dumps
_STEP_TOPICS = tuple(topic for topic in TOPICS.values() if topic.per_step)
_scene_inputs = step_fields("ego_x", "ego_v", "lead_id", "lead_x", "h")  # what /scene draws


COMPRESSIONS = {"zstd": MCAPCompression.Zstd, "lz4": MCAPCompression.Lz4, "none": None}


def writer_options(compression: str = "zstd") -> MCAPWriteOptions:
    """Options of every bas_acc MCAP file: small single-threaded chunks with CRCs.

    ``compression`` is ``zstd`` (level 1, the default: measured fastest of the
    compressed settings on two cores, about a quarter of the raw size),
    ``lz4`` or ``none`` (about 2x faster to write, 2.5x larger).
    """
    if compression not in COMPRESSIONS:
        raise ConfigError(
            f"compression must be one of {sorted(COMPRESSIONS)}, got compression={compression!r}"
        )
    return MCAPWriteOptions(
        compression=COMPRESSIONS[compression],
        compression_level=1 if compression == "zstd" else 0,
        compression_threads=0,
        chunk_size=CHUNK_SIZE,
    )


def open_writer(
    target: str | os.PathLike[str] | BinaryIO,
    context: foxglove.Context,
    compression: str = "zstd",
) -> MCAPWriter:
    """Open a foxglove-sdk MCAP writer on ``target`` bound to ``context`` (overwrites a file)."""
    options = writer_options(compression)
    if isinstance(target, (str, os.PathLike)):
        return foxglove.open_mcap(
            Path(target), allow_overwrite=True, context=context, writer_options=options
        )
    return foxglove.open_mcap(target, context=context, writer_options=options)


def check_log_path(
    path: str | os.PathLike[str],
    inputs: Sequence[str | os.PathLike[str]] = (),
    *,
    make_folder: bool = True,
) -> Path:
    """Check a log's path ``out`` before anything runs (:func:`~bas_acc.outputs.output_file`).

    An existing target must be a regular file (a symlink to one is followed): the
    MCAP writer seeks back in its file, so a device, a FIFO or ``/dev/stdout`` is
    refused in one line, not written until the writer breaks.
    """
    return output_file(
        path,
        "out",
        inputs=inputs,
        through=False,
        why=" (an MCAP log is written with seeks)",
        make_folder=make_folder,
    )


def _jsonable(value: object) -> object:
    """Convert what orjson cannot serialise: enums, sets, dataclasses; the rest by str()."""
    if isinstance(value, Enum):
        return value.value
    if isinstance(value, (set, frozenset)):
        return sorted(value, key=repr)
    if is_dataclass(value) and not isinstance(value, type):
        return asdict(value)
    return str(value)


def as_logged(value: object) -> Any:
    """``value`` as a reader gets it back from the log: its JSON round trip (NaN is None)."""
    return orjson.loads(_dumps(value, default=_jsonable, option=_OPT | orjson.OPT_NON_STR_KEYS))


#: The packages a run's results depend on, recorded in every log's ``run`` metadata.
VERSIONED_PACKAGES = (
    "bas_acc", "numpy", "scipy", "libsumo", "eclipse-sumo", "highway-env", "mcap",
    "foxglove-sdk", "orjson",
)  # fmt: skip


def package_versions() -> dict[str, str]:
    """Python's version and that of each installed package of :data:`VERSIONED_PACKAGES`."""
    out = {"python": platform.python_version()}
    for name in VERSIONED_PACKAGES:
        try:
            out[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            pass
    return out


#: What a recorder without columns hands each record to: a C call that keeps nothing.
_discard = deque(maxlen=0).append
#: What an omitted topic's message and log time go to: a two-argument C call, nothing kept.
_nowhere = operator.is_


def _closed(_data: bytes, _log_time: int | None = None, _sink: int | None = None) -> None:
    raise LogError("Recorder is not recording: call start() first (or it has finished)")


class _Sink:
    """The file the MCAP writer writes to: keeps the first ``OSError`` and refuses all after it.

    So nothing (no summary, no footer) reaches a log once a write failed, and
    the recorder can say why. ``seek(0, SEEK_CUR)``, the writer's way of asking
    the position (about one call in three steps), is answered from the count of
    bytes written: a buffered file's ``tell()`` costs a system call (3 µs here).
    """

    __slots__ = ("file", "error", "on_error", "pos")

    def __init__(self, file: BinaryIO, on_error: Any) -> None:
        self.file = file
        self.error: OSError | None = None
        self.on_error = on_error
        try:
            self.pos = file.tell()
        except (OSError, ValueError):  # a pipe: it starts here
            self.pos = 0

    def _fail(self, exc: OSError) -> OSError:
        if self.error is None:
            self.error = exc
            self.on_error(exc)
        return self.error

    def write(self, data: bytes) -> int:
        if self.error is not None:
            raise self.error
        try:
            n = self.file.write(data)
        except OSError as exc:
            raise self._fail(exc) from None
        self.pos += len(data) if n is None else n
        return len(data) if n is None else n

    def seek(self, offset: int, whence: int = 0) -> int:
        if self.error is not None:
            raise self.error
        if offset == 0 and whence == 1:
            return self.pos
        try:
            self.pos = self.file.seek(offset, whence)
        except OSError as exc:
            raise self._fail(exc) from None
        return self.pos

    def flush(self) -> None:
        if self.error is not None:
            raise self.error
        try:
            self.file.flush()
        except OSError as exc:
            raise self._fail(exc) from None


class _QuietWriteFailures(logging.Filter):
    """Drop foxglove's per-message log lines about a failed write: the recorder reports it once."""

    def filter(self, record: logging.LogRecord) -> bool:
        text = record.getMessage()
        return not (
            text.startswith("error logging message: McapError(")
            and ("Io(" in text or "AttemptedWriteAfterFailure" in text)
        )


logging.getLogger("foxglove.log_sink_set").addFilter(_QuietWriteFailures())


class Recorder:
    """Write one run to an MCAP file that opens in Foxglove.

    ``path`` is a file path (overwritten in place; checked by
    :func:`check_log_path`: a regular file or a new path) or a writable,
    seekable binary stream, which :meth:`finish` leaves open. ``run_config`` is the resolved
    configuration, written whole into the ``run`` metadata record; the files in
    ``attachments`` are attached; ``/scene`` is written at ``scene_hz`` [Hz].
    ``compression`` is ``zstd`` (default), ``lz4`` or ``none`` (see
    :func:`writer_options`). ``context`` is the foxglove ``Context`` the
    channels are made on (default: a new one): another sink on it, such as
    :class:`~bas_acc.log.live.LiveView`'s server, gets every message the file gets.
    ``columns``, a :class:`~bas_acc.log.columns.StepColumns`, gets every record
    and event as well, from inside the generated step code (one ``list.append``
    a step; turned into arrays at every chunk flush): the run's summary, without
    a second layer between the loop and the recorder. ``omit`` names per-step topics this
    run leaves out because the configuration fixes their values (``/disturbance`` in a
    run without disturbances: zeros): one message a step fewer to write and to store.
    """

    __slots__ = (
        "path",
        "run_config",
        "attachments",
        "scene_hz",
        "compression",
        "tau_d",
        "_config_json",
        "_context",
        "_given_context",
        "_writer",
        "_logs",
        "_events",
        "_scene",
        "_traffic",
        "_scene_period_ns",
        "_next_scene_ns",
        "_next_flush_ns",
        "_next_tick_ns",
        "_last_ns",
        "_state",
        "_file",
        "_sink",
        "_failure",
        "_reported",
        "vehicles",
        "_views",
        "columns",
        "_keep",
        "omit",
    )

    def __init__(
        self,
        path: str | os.PathLike[str] | BinaryIO,
        run_config: Mapping[str, object],
        attachments: Sequence[str | os.PathLike[str]] = (),
        scene_hz: float = 10.0,
        *,
        compression: str = "zstd",
        context: foxglove.Context | None = None,
        vehicles: Sequence[str] = (),
        columns: Any = None,
        omit: Sequence[str] = (),
    ) -> None:
        if isinstance(path, (str, os.PathLike)):
            check_log_path(path, make_folder=False)  # start() says why it cannot open it
        elif not path.seekable():
            raise ConfigError("a log stream must be seekable (the MCAP writer seeks back in it)")
        self.path = path
        unknown = sorted(set(omit) - {t.name for t in _STEP_TOPICS})
        if unknown:
            names = ", ".join(t.name for t in _STEP_TOPICS)
            raise ConfigError(f"omit names per-step topics ({names}), got {unknown}")
        self.omit = frozenset(omit)
        self.columns = columns
        self._keep: Callable[[tuple[Any, ...]], None] = (
            _discard if columns is None else columns.keep
        )
        self.vehicles = tuple(vehicles)  # platoon: one topic namespace per vehicle (see vehicle())
        self._views: dict[str, _VehicleChannels] = {}
        self._given_context = context
        self.run_config = run_config
        self.scene_hz = check_positive("scene_hz", scene_hz)
        if columns is not None:
            columns.scene_hz = self.scene_hz  # they count /scene by the recorder's rule
            columns.omit = self.omit  # and the topics it writes
        writer_options(compression)  # a bad choice fails here, before any simulation
        self.compression = compression
        tau = run_config.get("tau_d", DEFAULT_TAU_D)
        self.tau_d = check_positive("run_config['tau_d']", tau)  # type: ignore[arg-type]
        try:
            self._config_json = _dumps(
                run_config, default=_jsonable, option=_OPT | orjson.OPT_NON_STR_KEYS
            ).decode()
        except TypeError as exc:
            raise ConfigError(f"run_config is not JSON-serialisable: {exc}") from exc
        paths = [Path(a) for a in attachments]
        names = [p.name for p in paths]
        for p in paths:
            if not p.is_file():
                raise ConfigError(f"attachment {str(p)!r} is not a readable file")
        duplicates = sorted({n for n in names if names.count(n) > 1})
        if duplicates:
            raise ConfigError(f"attachments must have distinct file names, got {duplicates}")
        self.attachments = tuple(paths)
        self._writer: MCAPWriter | None = None
        self._state = "new"
        self._file: BinaryIO | None = None  # the file we opened (a stream passed in: None)
        self._sink: _Sink | None = None
        self._failure: str | None = None  # "cannot write log ...": set by the first failed write
        self._reported = False  # whether that LogError was raised to the caller
        self._bind(None)

    # -- lifecycle -------------------------------------------------------------------------

    def start(self) -> Recorder:
        """Open the file; write the header, ``run`` metadata, attachments, then the channels."""
        if self._state != "new":
            raise LogError(f"Recorder for {self._name()} was already started")
        given = self._given_context
        self._context = foxglove.Context() if given is None else given
        if isinstance(self.path, (str, os.PathLike)):
            try:
                self._file = open(self.path, "wb", buffering=2 * CHUNK_SIZE)  # noqa: SIM115
            except OSError as exc:
                raise LogError(f"{self._name()}: cannot open for writing ({exc})") from exc
            stream: BinaryIO = self._file
        else:
            stream = self.path
        self._sink = _Sink(stream, self._write_failed)
        options = writer_options(self.compression)
        self._state = "recording"
        try:
            self._writer = foxglove.open_mcap(
                self._sink,  # type: ignore[arg-type]
                context=self._context,
                writer_options=options,
            )
            self._writer.write_metadata(RUN_METADATA, self._run_metadata())
            for p in self.attachments:
                media_type = mimetypes.guess_type(p.name)[0] or "application/octet-stream"
                self._writer.attach(
                    log_time=0,
                    create_time=p.stat().st_mtime_ns,
                    name=p.name,
                    media_type=media_type,
                    data=p.read_bytes(),
                )
        except RuntimeError as exc:
            self._report(exc)
        self._bind(self._context)
        if self._failure is not None:  # failed while binding: the channel records went nowhere
            self._report(None)
        with contextlib.suppress(OSError):  # on disk now: a killed run leaves a readable start
            self._sink.flush()  # (a failure is kept by the sink: the next write reports it)
        self._scene_period_ns = round(1e9 / self.scene_hz)
        self._next_scene_ns = -1
        self._next_flush_ns = FLUSH_INTERVAL_NS
        self._next_tick_ns = -1
        self._last_ns = 0
        return self

    def finish(self) -> None:
        """Write the summary and close the file (a stream passed in stays open); idempotent.

        Raises :class:`LogError` if a write failed and that was not raised yet
        (a log whose writes failed is left without footer: readers call it
        truncated).
        """
        writer, self._writer = self._writer, None
        if writer is None and self._file is None:
            return
        self._bind(None)
        self._state = "finished"
        error: BaseException | None = None
        try:
            if writer is not None:
                writer.close()
        except RuntimeError as exc:
            error = exc
        finally:
            file, self._file = self._file, None
            if file is not None:
                try:
                    file.close()
                except OSError as exc:
                    self._write_failed(exc)
        if (error is not None or self._failure is not None) and not self._reported:
            self._report(error)

    def __enter__(self) -> Recorder:
        if self._state == "new":
            self.start()
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        if exc is not None and self._writer is not None and self._failure is None:
            detail = {"type": type(exc).__name__, "message": str(exc)}
            self.event(self._last_ns / 1e9, "error", detail)
        self.finish()

    # -- writing ---------------------------------------------------------------------------

    def record_step(self, t: float, **fields: Any) -> None:
        """Write one control step at ``t`` [s] from the :class:`StepRecord` fields as keywords.

        The convenience form of :meth:`record` (a keyword call costs ~0.7 µs more).
        """
        self.record(StepRecord(t, **fields))

    def record(self, step: tuple[Any, ...]) -> None:
        """Write one control step: a message on every per-step topic of ``TOPICS``.

        ``step`` is a :class:`StepRecord`, or a plain tuple of its fields in its
        order (what the co-simulation loop passes: a tuple subclass costs a
        per-step allocation the loop does without, see ``bas_acc/cosim/loop.py``).

        A topic with ``only_if`` is written only when that field is not None
        (``/lead/state`` needs ``lead_id``, ``/acc/gap`` needs ``D``); None is
        written as NaN; ``/scene`` at ``scene_hz``.
        """
        # replaced, after the class, by the code _generate_record() writes from TOPICS
        raise NotImplementedError  # pragma: no cover

    def event(self, t: float, kind: str, detail: Mapping[str, object] | None = None) -> None:
        """Write an event at ``t`` [s]; ``error``, ``end`` and ``collision`` are flushed at once."""
        if kind not in EVENT_KINDS:
            raise LogError(f"event kind must be one of {sorted(EVENT_KINDS)}, got kind={kind!r}")
        if not math.isfinite(t):
            raise LogError(f"event time must be finite, got t={t!r}")
        ns = round(t * 1e9)
        message = {"t": t, "kind": kind, "detail": dict(detail or {})}
        self._events(_dumps(message, default=_jsonable, option=_OPT | orjson.OPT_NON_STR_KEYS), ns)
        if self.columns is not None:
            self.columns.event(t, kind, detail)
        if kind in ("error", "end", "collision") and self._writer is not None:
            self._flush()

    def traffic(self, t: float, ids: Sequence[str], v: Sequence[float]) -> None:
        """Write ``/traffic`` at ``t`` [s]: every vehicle's id and speed [m/s], in one order.

        Not per step: the loop calls it at :data:`~bas_acc.log.topics.TRAFFIC_HZ`.
        """
        self._traffic(_dumps({"t": t, "ids": ids, "v": v}, None, _OPT), round(t * 1e9))
        if self.columns is not None:
            self.columns.traffic(t, ids, v)

    # -- internals -------------------------------------------------------------------------

    def _tick(self, step: tuple[Any, ...], ns: int) -> None:
        """The step's ``/scene`` update and the chunk flush, when either is due."""
        if ns >= self._next_scene_ns:
            ego_x, ego_v, lead_id, lead_x, h = _scene_inputs(step)
            lead_x = lead_x if lead_id is not None else None
            self._scene(encode_scene(ns, ego_x, ego_v, lead_x, h, self.tau_d), ns)
            self._next_scene_ns = (ns // self._scene_period_ns + 1) * self._scene_period_ns
        if ns >= self._next_flush_ns:
            self._flush()
            self._next_flush_ns = (ns // FLUSH_INTERVAL_NS + 1) * FLUSH_INTERVAL_NS
            if self.columns is not None:
                self.columns.compact()  # the second's records into arrays
        self._next_tick_ns = min(self._next_scene_ns, self._next_flush_ns)

    def vehicle(self, name: str) -> _VehicleChannels:
        """The per-step writer of platoon vehicle ``name``: ``/{name}/ego/state``, ...

        The same messages as a single-follower log's, under one namespace per vehicle
        (``vehicles`` given to the constructor); ``record`` is the same generated code.
        """
        if self._state != "recording" or name not in self._views:
            raise LogError(f"no vehicle {name!r} recording (vehicles: {list(self.vehicles)})")
        return self._views[name]

    def platoon_tick(
        self, t: float, vehicles: Sequence[tuple[float, float, float | None]], lead_x: float | None
    ) -> int:
        """After every vehicle's record of a step: ``/scene`` of all vehicles and the chunk flush.

        ``vehicles`` holds each follower's (front x, v, h) in platoon order; ``lead_x`` is
        the scripted lead's rear bumper. Returns the log time [ns] when the next is due
        (the caller may skip the calls before it).
        """
        ns = round(t * 1e9)
        self._last_ns = ns
        if ns < self._next_tick_ns:
            return self._next_tick_ns
        if ns >= self._next_scene_ns:
            self._scene(encode_platoon_scene(ns, vehicles, lead_x, self.tau_d), ns)
            self._next_scene_ns = (ns // self._scene_period_ns + 1) * self._scene_period_ns
        if ns >= self._next_flush_ns:
            self._flush()
            self._next_flush_ns = (ns // FLUSH_INTERVAL_NS + 1) * FLUSH_INTERVAL_NS
        self._next_tick_ns = min(self._next_scene_ns, self._next_flush_ns)
        return self._next_tick_ns

    def _flush(self) -> None:
        """Close the chunk and hand it to the file."""
        try:
            self._writer.flush()  # type: ignore[union-attr]
        except RuntimeError as exc:
            self._report(exc)

    def _cannot_write(self, exc: BaseException) -> str:
        reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
        return f"cannot write log '{self._name()}': {reason}"

    def _write_failed(self, exc: OSError) -> None:
        """The sink's first failed write: every later log call raises the same one line."""
        if self._failure is not None:
            return
        self._failure = text = self._cannot_write(exc)

        def broken(_data: bytes, _log_time: int | None = None, _sink: int | None = None) -> None:
            self._reported = True
            raise LogError(text)

        self._logs = (broken,) * len(_STEP_TOPICS)
        self._events = self._scene = self._traffic = broken
        for view in self._views.values():
            view._logs = self._logs

    def _report(self, exc: BaseException | None) -> None:
        """Raise the write failure as one :class:`LogError` (the sink's reason, else ``exc``)."""
        if self._failure is None:
            self._failure = self._cannot_write(exc) if exc is not None else "cannot write log"
        self._reported = True
        raise LogError(self._failure) from None

    def _bind(self, context: foxglove.Context | None) -> None:
        """Create the channels on ``context`` and bind their log functions (None: unbind)."""
        if context is None:
            self._logs = (_closed,) * len(_STEP_TOPICS)
            self._events = self._scene = self._traffic = _closed
            for view in self._views.values():
                view._logs = self._logs
            return
        logs = {}
        for name, topic in TOPICS.items():
            if self.vehicles and topic.per_step:
                continue  # a platoon writes them per vehicle, under its namespace
            logs[name] = _nowhere if name in self.omit else _channel(name, topic, context).base.log
        if self.vehicles:
            self._logs = (_closed,) * len(_STEP_TOPICS)
            for vehicle in self.vehicles:
                self._views[vehicle] = _VehicleChannels(self, vehicle, context)
        else:
            self._logs = tuple(logs[topic.name] for topic in _STEP_TOPICS)
        self._events = logs["/events"]
        self._traffic = logs[TRAFFIC_TOPIC]
        self._scene = _scene_channel(context).base.log

    def _run_metadata(self) -> dict[str, str]:
        return {
            "config": self._config_json,
            "bas_acc_version": bas_acc.__version__,
            "platform": platform.platform(),
            "versions": orjson.dumps(package_versions()).decode(),
            "scene_hz": repr(self.scene_hz),
            "compression": self.compression,
        }

    def _name(self) -> str:
        return str(self.path) if isinstance(self.path, (str, os.PathLike)) else "<stream>"


def _schema_data(topic: Topic) -> bytes:
    return proto_schema(topic) if topic.encoding == "protobuf" else json_schema(topic)


_SCHEMAS = {topic.name: _schema_data(topic) for topic in TOPICS.values()}  # built once


def _channel(name: str, topic: Topic, context: foxglove.Context) -> foxglove.Channel:
    """``topic``'s channel, named ``name``, on ``context``."""
    schema_encoding = "protobuf" if topic.encoding == "protobuf" else "jsonschema"
    schema = foxglove.Schema(
        name=topic.schema_name, encoding=schema_encoding, data=_SCHEMAS[topic.name]
    )
    return foxglove.Channel(name, schema=schema, message_encoding=topic.encoding, context=context)


def _scene_channel(context: foxglove.Context) -> foxglove.Channel:
    """The ``/scene`` channel on ``context``."""
    return foxglove.Channel(
        SCENE_TOPIC, schema=SceneUpdate.get_schema(), message_encoding="protobuf", context=context
    )


def log_channels(context: foxglove.Context, omit: Sequence[str] = ()) -> list[foxglove.Channel]:
    """A one-vehicle log's channels, created on ``context`` ahead of its recorder.

    A recorder started later on ``context`` (with the same ``omit``) logs on these very
    channels (foxglove-sdk returns the channel already there for the same topic,
    encoding and schema), so its log is unchanged. What it is for: a live server
    started after this advertises every channel to a client as the client connects.
    """
    return [*(_channel(name, topic, context) for name, topic in TOPICS.items()
              if name not in omit), _scene_channel(context)]  # fmt: skip


class _VehicleChannels:
    """One platoon vehicle's per-step channels; ``record`` is :meth:`Recorder.record`'s code.

    Its ``/scene`` and flushes are the recorder's (:meth:`Recorder.platoon_tick`), so its
    own tick never comes due.
    """

    __slots__ = ("name", "_logs", "_last_ns", "_next_tick_ns", "_keep")

    def __init__(self, owner: Recorder, name: str, context: foxglove.Context) -> None:
        self.name = name
        self._keep = _discard
        self._last_ns = 0
        self._next_tick_ns = math.inf
        logs = []
        for topic in _STEP_TOPICS:
            omitted = topic.name in owner.omit
            channel = None if omitted else _channel(f"/{name}{topic.name}", topic, context)
            logs.append(_nowhere if channel is None else channel.base.log)
        self._logs = tuple(logs)

    def record(self, step: tuple[Any, ...]) -> None:  # replaced by the generated code
        raise NotImplementedError  # pragma: no cover


# -- Recorder.record, generated from TOPICS --------------------------------------------------


_NAN = float("nan")


@lru_cache(maxsize=4096)
def _text(tag: int, value: str) -> bytes:
    """A protobuf string field: tag, varint length, UTF-8 (the lead ids: a few per run)."""
    data = value.encode()
    n, size = len(data), bytearray()
    while n >= 0x80:
        size.append(n & 0x7F | 0x80)
        n >>= 7
    size.append(n)
    return bytes((tag,)) + bytes(size) + data


def _packer(index: int) -> str:
    return f"_P{index}"


def _message(topic: Topic, index: int) -> list[str]:
    """Lines that encode ``topic``'s message from the record fields (local names) into ``m``."""
    layout = wire_layout(topic)
    sources = dict(zip((f.name for f in topic.fields), topic.sources, strict=True))
    args = ", ".join(f"{tag}, {sources[f.name]}" for f, tag, _ in layout.fixed)
    nulls = ", ".join(
        f"{tag}, " + (f"_NAN if {src} is None else {src}" if f.type == "number" else src)
        for f, tag, _ in layout.fixed
        for src in (sources[f.name],)
    )
    tail = "".join(f" + _text({tag}, {sources[f.name]})" for f, tag in layout.strings)
    pack = _packer(index)
    return [
        "try:",
        f"    m = {pack}({args}){tail}",
        "except _StructError:  # a null number: NaN",
        f"    m = {pack}({nulls}){tail}",
    ]


def _usual_tail(topic: Topic) -> bytes:
    """The bytes after ``t`` of a message holding ``topic.usual`` (None: NaN)."""
    layout = wire_layout(topic)
    values = dict(zip((f.name for f in topic.fields[1:]), topic.usual or (), strict=True))
    assert not layout.strings and layout.fixed[0][0].name == "t"
    parts = []
    for f, tag, _ in layout.fixed[1:]:
        value = _NAN if values[f.name] is None else values[f.name]
        parts.append(struct.pack("<B?" if f.type == "boolean" else "<Bd", tag, value))
    return b"".join(parts)


def _record_source(keep: bool = True) -> str:
    """The source of :meth:`Recorder.record`: one message per per-step topic of ``TOPICS``.

    ``keep``: the record goes to the recorder's columns first (``self._keep``);
    without, the code of ``Recorder._write`` (what :class:`Decimated` writes through).
    """
    names = StepRecord._fields  # the table's sources are checked against them (Topic)
    logs = [f"log{i}" for i in range(len(_STEP_TOPICS))]
    lines = [
        f"def {'record' if keep else '_write'}(self, step):",
        *(["    self._keep(step)  # the run's summary columns (a list.append)"] if keep else []),
        f"    {', '.join(names)} = step",
        "    ns = round(t * 1e9)",
        f"    {', '.join(logs)}{',' if len(logs) == 1 else ''} = self._logs",
    ]
    for index, (log, topic) in enumerate(zip(logs, _STEP_TOPICS, strict=True)):
        body = [*_message(topic, index), f"{log}(m, ns)  # {topic.name}"]
        if topic.usual is not None:  # the usual values: their bytes encoded here, once
            usual = " and ".join(
                f"{src} is None" if v is None else f"{src} == {v!r}"
                for src, v in zip(topic.sources[1:], topic.usual, strict=True)
            )
            tag = wire_layout(topic).fixed[0][1]
            pre_encoded = f"{log}(_T(0x{tag:02x}, t) + {_usual_tail(topic)!r}, ns)"
            body = [f"if {usual}:", f"    {pre_encoded}", "else:", *(f"    {b}" for b in body)]
        if topic.only_if is not None:
            body = [f"if {topic.only_if} is not None:", *(f"    {b}" for b in body)]
        lines += [f"    {b}" for b in body]
    lines += [
        "    self._last_ns = ns",
        "    if ns >= self._next_tick_ns:",
        "        self._tick(step, ns)",
    ]
    return "\n".join(lines) + "\n"


def _compiled(keep: bool) -> Any:
    """Compile :func:`_record_source` (tracebacks show its lines)."""
    source = _record_source(keep)
    name = "record" if keep else "_write"
    filename = f"<bas_acc.log.recorder: Recorder.{name}, generated from TOPICS>"
    namespace: dict[str, Any] = {
        "_NAN": _NAN,
        "_text": _text,
        "_StructError": struct.error,
        "_T": struct.Struct("<Bd").pack,
        **{
            _packer(i): struct.Struct(wire_layout(topic).struct).pack
            for i, topic in enumerate(_STEP_TOPICS)
        },
    }
    exec(compile(source, filename, "exec"), namespace)  # noqa: S102 - our own table
    linecache.cache[filename] = (len(source), None, source.splitlines(True), filename)
    function = namespace[name]
    function.__doc__ = Recorder.record.__doc__ if keep else "Write one step, not kept."
    function.__qualname__ = f"Recorder.{name}"
    function.__module__ = __name__
    function.__annotations__ = {"step": tuple[Any, ...], "return": None}
    function.__source__ = source
    return function


def _generate_record() -> None:
    """``Recorder.record`` and ``Recorder._write``, generated from ``TOPICS``."""
    Recorder.record = _compiled(keep=True)  # type: ignore[method-assign]
    Recorder._write = _compiled(keep=False)  # type: ignore[attr-defined]
    _VehicleChannels.record = Recorder.record  # type: ignore[method-assign]


_generate_record()


class Decimated:
    """A recorder's step sink writing every ``stride``-th record (``--log-rate``).

    The first record and every ``stride``-th after it are written, and the last one
    before the ``end`` event, so the log holds the run's final state; the recorder's
    columns get every record, and events are never decimated.
    """

    __slots__ = ("recorder", "stride", "_countdown", "_pending")

    def __init__(self, recorder: Recorder, stride: int) -> None:
        if not isinstance(stride, int) or isinstance(stride, bool) or stride < 1:
            raise ConfigError(f"stride must be an integer >= 1, got stride={stride!r}")
        self.recorder = recorder
        self.stride = stride
        self._countdown = 0
        self._pending: tuple[Any, ...] | None = None

    def record(self, step: tuple[Any, ...]) -> None:
        """Keep ``step`` in the columns; write it if it is due."""
        recorder = self.recorder
        recorder._keep(step)
        if self._countdown:
            self._countdown -= 1
            self._pending = step
            return
        self._countdown = self.stride - 1
        self._pending = None
        recorder._write(step)  # type: ignore[attr-defined]

    def traffic(self, t: float, ids: Sequence[str], v: Sequence[float]) -> None:
        """Write ``/traffic`` (never decimated: it is 10 Hz)."""
        self.recorder.traffic(t, ids, v)

    def event(self, t: float, kind: str, detail: Mapping[str, object] | None = None) -> None:
        """Write the event (before ``end``, the last record not yet written)."""
        if kind == "end" and self._pending is not None:
            self.recorder._write(self._pending)  # type: ignore[attr-defined]
            self._pending = None
        self.recorder.event(t, kind, detail)
