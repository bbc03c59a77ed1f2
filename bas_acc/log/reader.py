"""The reader: the only place that parses a run's MCAP file.

One streaming pass over the records with mcap's ``StreamReader`` (the reader
``make_reader`` uses for non-seekable or summary-less files) collects the
metadata, the attachments and every message in file order, chunk by chunk, so
memory stays bounded by the arrays themselves. JSON messages are decoded with
orjson into growing typed arrays per field (8 bytes a number, no dict per
message kept); the columns come from each channel's JSON Schema. A file whose
writer was killed has no summary section: it is read up to its last complete
chunk, flagged ``truncated`` and explained in ``warnings``.
"""

from __future__ import annotations

import math
import os
import struct
from array import array
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import orjson
from mcap.exceptions import McapError
from mcap.records import Attachment, Channel, DataEnd, Footer, Message, Metadata, Schema
from mcap.stream_reader import StreamReader
from numpy.typing import NDArray

from bas_acc.errors import LogError
from bas_acc.log.topics import EVENT_KINDS, RUN_METADATA, SCENE_TOPIC, TOPICS

__all__ = ["Log", "read_log", "MCAP_MAGIC"]

MCAP_MAGIC = b"\x89MCAP0\r\n"

try:  # zstandard is what mcap decompresses chunks with; its error is not a McapError
    from zstandard import ZstdError as _ZstdError
except ImportError:  # pragma: no cover - mcap depends on zstandard
    _ZstdError = McapError  # type: ignore[assignment,misc]

# What a damaged or cut-off file raises while its records are being read.
_READ_ERRORS = (McapError, EOFError, struct.error, ValueError, _ZstdError)

_NAN = math.nan


@dataclass
class Log:
    """A run as read from its MCAP file.

    ``topics`` maps each JSON topic with messages to its fields as numpy arrays
    (always ``t`` [s]; numbers float64 with JSON null as NaN, booleans bool,
    strings and objects as object arrays). ``counts`` has every channel in the
    file and every contract topic (0 if none), ``/scene`` included.
    ``run_config`` is the resolved configuration from the ``run`` metadata
    record (None if absent). ``duration_s`` is the last log
    time [s] since the run start.
    """

    path: Path
    run_config: dict[str, Any] | None
    metadata: dict[str, dict[str, str]]
    topics: dict[str, dict[str, NDArray[Any]]]
    counts: dict[str, int]
    events: list[dict[str, Any]]
    attachments: dict[str, bytes]
    truncated: bool = False
    warnings: list[str] = field(default_factory=list)
    duration_s: float = 0.0

    def topic(self, name: str) -> dict[str, NDArray[Any]]:
        """Return the arrays of topic ``name``; raise :class:`LogError` if it has no messages."""
        try:
            return self.topics[name]
        except KeyError:
            raise LogError(f"{self.path.name} has no {name} messages") from None


class _Columns:
    """Growing per-field arrays for one JSON channel, typed from its JSON Schema."""

    __slots__ = ("t", "numbers", "booleans", "objects", "_num", "_bool", "_obj", "_strings")

    def __init__(self, fields: list[tuple[str, str]]) -> None:
        self.t = array("d")
        self.numbers = {n: array("d") for n, kind in fields if kind == "number" and n != "t"}
        self.booleans = {n: array("b") for n, kind in fields if kind == "boolean"}
        self.objects: dict[str, list[Any]] = {
            n: [] for n, kind in fields if kind not in ("number", "boolean") and n != "t"
        }
        self._num = [(n, a.append) for n, a in self.numbers.items()]
        self._bool = [(n, a.append) for n, a in self.booleans.items()]
        self._obj = [(n, a.append) for n, a in self.objects.items()]
        self._strings: dict[str, str] = {}  # one str object per distinct value (lead ids)

    def add(self, data: bytes, log_time: int) -> None:
        get = orjson.loads(data).get
        t = get("t")
        self.t.append(log_time * 1e-9 if t is None else t)
        for name, append in self._num:
            v = get(name)
            append(_NAN if v is None else v)
        for name, append in self._bool:
            append(1 if get(name) else 0)
        for name, append in self._obj:
            v = get(name)
            if type(v) is str:
                v = self._strings.setdefault(v, v)
            append(v)

    def arrays(self) -> dict[str, NDArray[Any]]:
        out: dict[str, NDArray[Any]] = {"t": np.frombuffer(self.t, dtype=np.float64)}
        for name, a in self.numbers.items():
            out[name] = np.frombuffer(a, dtype=np.float64)
        for name, b in self.booleans.items():
            out[name] = np.frombuffer(b, dtype=np.int8).view(np.bool_)
        for name, values in self.objects.items():
            column = np.empty(len(values), dtype=object)
            column[:] = values
            out[name] = column
        return out


def _schema_fields(schema: Schema | None) -> list[tuple[str, str]] | None:
    """(name, JSON type) of a JSON Schema's properties, or None if it has none usable."""
    if schema is None or schema.encoding != "jsonschema" or not schema.data:
        return None
    try:
        properties = orjson.loads(schema.data).get("properties")
    except (orjson.JSONDecodeError, AttributeError):
        return None
    if not isinstance(properties, dict):
        return None
    fields = []
    for name, prop in properties.items():
        kind = prop.get("type") if isinstance(prop, dict) else None
        if isinstance(kind, list):
            kind = next((k for k in kind if k != "null"), None)
        fields.append((name, "number" if kind == "integer" else str(kind)))
    return fields


def _fields_from_message(data: bytes) -> list[tuple[str, str]]:
    """Column types guessed from a first message, for JSON channels without a schema."""
    fields = []
    for name, v in orjson.loads(data).items():
        if isinstance(v, bool):
            fields.append((name, "boolean"))
        elif isinstance(v, (int, float)) or v is None:
            fields.append((name, "number"))
        else:
            fields.append((name, "object"))
    return fields


def _check_file(path: Path) -> None:
    """Raise a one-line :class:`LogError` unless ``path`` starts like an MCAP file."""
    if not path.exists():
        raise LogError(f"{path}: no such file")
    if path.is_dir():
        raise LogError(f"{path}: is a directory, not an MCAP file")
    with path.open("rb") as f:
        head = f.read(len(MCAP_MAGIC))
    if not head:
        raise LogError(f"{path}: file is empty")
    if head != MCAP_MAGIC:
        raise LogError(f"{path}: not an MCAP file (bad magic bytes)")


def read_log(path: str | os.PathLike[str]) -> Log:
    """Read the MCAP log at ``path`` into per-topic arrays (see :class:`Log`).

    Raises :class:`LogError` for a missing path, an empty file, a file that is
    not MCAP, or messages that do not decode as JSON objects. A file without
    summary section (its writer was killed) is read up to its last complete
    chunk, with ``truncated=True`` and a one-line warning.
    """
    path = Path(path)
    _check_file(path)
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    columns: dict[int, _Columns] = {}
    adders: dict[int, Callable[[bytes, int], None] | None] = {}
    counts: dict[int, int] = {}
    metadata: dict[str, dict[str, str]] = {}
    attachments: dict[str, bytes] = {}
    last_ns = 0
    complete = False
    failure = ""
    in_data = True
    with path.open("rb") as f:
        records = iter(StreamReader(f, validate_crcs=True).records)
        while True:
            try:
                record = next(records)
            except StopIteration:
                break
            except _READ_ERRORS as exc:
                failure = f"{type(exc).__name__}: {exc}".splitlines()[0]
                break
            kind = type(record)
            if kind is Message:
                cid = record.channel_id
                add = adders.get(cid)
                if add is None and cid not in adders:
                    add = _adder_for(path, cid, channels, schemas, columns, record.data)
                    adders[cid] = add
                if add is not None:
                    try:
                        add(record.data, record.log_time)
                    except (orjson.JSONDecodeError, AttributeError, TypeError) as exc:
                        topic = channels[cid].topic if cid in channels else f"channel {cid}"
                        raise LogError(
                            f"{path.name}: {topic} message at log time {record.log_time} ns "
                            f"is not a valid JSON object of its schema ({exc})"
                        ) from None
                counts[cid] = counts.get(cid, 0) + 1
                if record.log_time > last_ns:
                    last_ns = record.log_time
            elif not in_data:
                if kind is Footer:
                    complete = True
            elif kind is Channel:
                channels.setdefault(record.id, record)
                counts.setdefault(record.id, 0)
            elif kind is Schema:
                schemas.setdefault(record.id, record)
            elif kind is Metadata:
                metadata[record.name] = dict(record.metadata)
            elif kind is Attachment:
                attachments[record.name] = record.data
            elif kind is DataEnd:
                in_data = False
    return _assemble(
        path, channels, columns, counts, metadata, attachments, last_ns, complete, failure
    )


def _adder_for(
    path: Path,
    cid: int,
    channels: dict[int, Channel],
    schemas: dict[int, Schema],
    columns: dict[int, _Columns],
    first: bytes,
) -> Callable[[bytes, int], None] | None:
    """The column builder's ``add`` for a JSON channel; None for other encodings (/scene)."""
    channel = channels.get(cid)
    if channel is None:
        raise LogError(f"{path.name}: message on channel {cid} before its channel record")
    if channel.message_encoding != "json":
        return None
    fields = _schema_fields(schemas.get(channel.schema_id))
    if fields is None:
        try:
            fields = _fields_from_message(first)
        except (orjson.JSONDecodeError, AttributeError) as exc:
            raise LogError(
                f"{path.name}: {channel.topic} message is not a JSON object ({exc})"
            ) from None
    columns[cid] = _Columns(fields)
    return columns[cid].add


def _assemble(
    path: Path,
    channels: dict[int, Channel],
    columns: dict[int, _Columns],
    counts: dict[int, int],
    metadata: dict[str, dict[str, str]],
    attachments: dict[str, bytes],
    last_ns: int,
    complete: bool,
    failure: str,
) -> Log:
    topics: dict[str, dict[str, NDArray[Any]]] = {}
    topic_counts: dict[str, int] = dict.fromkeys((*TOPICS, SCENE_TOPIC), 0)
    for cid, channel in channels.items():
        topic_counts[channel.topic] = topic_counts.get(channel.topic, 0) + counts.get(cid, 0)
        if cid in columns and counts.get(cid, 0) > 0:
            topics[channel.topic] = columns[cid].arrays()
    events: list[dict[str, Any]] = []
    ev = topics.get("/events")
    if ev is not None and "kind" in ev:
        details = ev.get("detail", np.full(len(ev["t"]), None, dtype=object))
        events = [
            {"t": float(t), "kind": k, "detail": d if isinstance(d, dict) else {}}
            for t, k, d in zip(ev["t"], ev["kind"], details, strict=True)
        ]
    warnings: list[str] = []
    if not complete:
        why = f" ({failure})" if failure else ""
        warnings.append(
            f"{path.name}: truncated log without summary section (writer killed?); "
            f"read up to t={last_ns / 1e9:.3f} s, the last complete chunk{why}"
        )
    unknown = sorted({e["kind"] for e in events} - EVENT_KINDS)
    if unknown:
        warnings.append(f"{path.name}: unknown event kinds {unknown}")
    run_config = None
    run = metadata.get(RUN_METADATA)
    if run is not None and "config" in run:
        try:
            run_config = orjson.loads(run["config"])
        except orjson.JSONDecodeError:
            warnings.append(f"{path.name}: run metadata 'config' is not valid JSON")
    return Log(
        path=path,
        run_config=run_config,
        metadata=metadata,
        topics=topics,
        counts=topic_counts,
        events=events,
        attachments=attachments,
        truncated=not complete,
        warnings=warnings,
        duration_s=last_ns / 1e9,
    )
