"""The reader: the only place that parses a run's MCAP file.

One pass over the records (:class:`bas_acc.log.scan.RecordScanner`, which
checks every CRC and tells a file cut short by a killed writer from a damaged
one) collects the metadata, the attachments and every message in file order,
whole chunks at a time: the messages of about 32 chunks are decoded together,
one value list per field (:mod:`bas_acc.log.columnar`, one orjson call), and
whatever that path does not accept is decoded message by message, and any
error is worded by a second, message-by-message pass, so that both paths give
the same arrays and the same errors. The per-step topics are protobuf, read
a whole topic at a time with numpy strides (:mod:`bas_acc.log.wire`); logs of
bas_acc 0.x before protobuf carry them as JSON, which is read as well.
JSON messages are decoded with orjson into per-field columns
typed by the channel's JSON Schema; the values are type-checked as they are
turned into arrays, so a string where a number is declared is a
:class:`LogError` naming the topic and the field. A contract topic (the
:data:`bas_acc.log.topics.TOPICS` table) must carry that table's fields with
its types, its ``t`` must match the log time and grow, and one channel serves
each topic; the per-step topics under a vehicle's namespace (``/f2/acc/gap``) are
the same table entries, checked alike (:func:`contract_topic`). No message may be
later than the longest run a configuration may ask for. A truncated file is
read up to its last complete record, flagged ``truncated`` and explained in
``warnings``; a corrupt one raises :class:`~bas_acc.log.scan.CorruptLogError`.
"""

from __future__ import annotations

import itertools
import os
import re
import stat
from array import array
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from itertools import repeat
from operator import itemgetter
from pathlib import Path
from typing import Any

import numpy as np
import orjson
from mcap.records import Attachment, Channel, Header, Metadata, Schema
from numpy.typing import NDArray

from bas_acc.config import MAX_DT, MAX_STEPS
from bas_acc.errors import LogError
from bas_acc.log.columnar import decode_columns
from bas_acc.log.scan import MCAP_MAGIC, CorruptLogError, MessageBatch, RecordScanner
from bas_acc.log.topics import (
    EVENT_KINDS,
    RUN_METADATA,
    SCENE_TOPIC,
    TOPICS,
    TRAFFIC_TOPIC,
    Topic,
)
from bas_acc.log.wire import ProtoTopic

__all__ = [
    "Log",
    "read_log",
    "check_mcap_file",
    "contract_topic",
    "MCAP_MAGIC",
    "CorruptLogError",
    "STEP_TOPICS",
]

# contract topics with one message per control step: their t grows strictly
STEP_TOPICS = frozenset(name for name, topic in TOPICS.items() if topic.per_step)
# a per-step topic under a vehicle's namespace (a platoon's /f1/ego/state, SUMO's /<id>/acc/gap)
_NAMESPACED = re.compile(
    "^/.+?(" + "|".join(re.escape(name) for name in sorted(STEP_TOPICS)) + ")$", re.DOTALL
)
_T_TOLERANCE_NS = 1000  # [ns] how far a message's t may be from its log time
_FLUSH = 4096  # messages kept as Python rows before they become arrays
# [s] the longest run any configuration may ask for, and one step more
_LONGEST_RUN = MAX_STEPS * MAX_DT + MAX_DT

_NONE = type(None)
# Python types orjson yields for each JSON Schema type
_ALLOWED: dict[str, frozenset[type]] = {
    "number": frozenset({float, int}),
    "boolean": frozenset({bool}),
    "string": frozenset({str}),
    "object": frozenset({dict}),
    "array": frozenset({list}),
}
_JSON_NAME = {float: "number", int: "number", bool: "boolean", str: "string", dict: "object"}
_JSON_NAME.update({list: "array", _NONE: "null"})


@dataclass
class Log:
    """A run as read from its MCAP file.

    ``topics`` maps each JSON topic with messages to its fields as numpy arrays
    (always ``t`` [s]; numbers float64 with JSON null as NaN, booleans bool,
    strings and objects as object arrays). ``counts`` has every channel in the
    file and every contract topic (0 if none), ``/scene`` included.
    ``run_config`` is the resolved configuration from the ``run`` metadata
    record (None if absent). ``duration_s`` is the last log time [s] since the
    run start. ``truncated`` is True for a file cut short (its writer was
    killed), and ``truncation`` says where. ``verified`` is True when the file
    carries a data-section CRC and it matched: every byte up to ``DataEnd``
    (metadata included, which has no CRC of its own) is what the writer wrote.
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
    truncation: str = ""
    verified: bool = False

    def topic(self, name: str) -> dict[str, NDArray[Any]]:
        """Return the arrays of topic ``name``; raise :class:`LogError` if it has no messages."""
        try:
            return self.topics[name]
        except KeyError:
            raise LogError(f"{self.path.name} has no {name} messages") from None


@dataclass(frozen=True)
class _Field:
    name: str
    kind: str  # number, boolean, string, object, array, or any (not checked)
    nullable: bool
    required: bool


class _Columns:
    """The messages of one JSON channel: rows of values, then typed, checked arrays."""

    __slots__ = ("label", "topic", "fields", "contract", "rows", "ns", "parts", "_get", "_strings")

    def __init__(self, file: str, topic: str, fields: list[_Field], contract: Topic | None) -> None:
        self.label = f"{file}: {topic}"
        self.topic = topic
        self.fields = fields
        self.contract = contract
        self.rows: list[tuple[Any, ...]] = []
        self.ns = array("q")
        self.parts: list[list[NDArray[Any]]] = [[] for _ in fields]
        self._strings: dict[str, str] = {}  # one str object per distinct value (lead ids)
        required = [f.name for f in fields if f.required]
        optional = [f.name for f in fields if not f.required]
        if optional or not required:
            req = itemgetter(*required) if required else None
            n_req = len(required)

            def get(d: dict[str, Any]) -> tuple[Any, ...]:
                head = () if req is None else (req(d) if n_req > 1 else (req(d),))
                return head + tuple(map(d.get, optional))

            order = required + optional
            self.fields = [next(f for f in fields if f.name == n) for n in order]
            self.parts = [[] for _ in self.fields]
            self._get = get
        elif len(required) == 1:
            one = itemgetter(required[0])
            self._get = lambda d: (one(d),)
        else:
            self._get = itemgetter(*required)

    def add(self, data: bytes, log_time: int) -> None:
        self.rows.append(self._get(orjson.loads(data)))
        self.ns.append(log_time)
        if len(self.rows) >= _FLUSH:
            self.flush()

    def extend(self, bodies: list[Any], log_times: NDArray[np.int64]) -> None:
        """Add decoded messages at once, field by field; raise where :meth:`add` would."""
        if set(map(type, bodies)) != {dict}:
            raise TypeError("a message that is not a JSON object")
        self.flush()
        first = len(self.ns)
        self.ns.frombytes(log_times.tobytes())
        for i, spec in enumerate(self.fields):
            if spec.required:  # KeyError, as in add
                values = list(map(itemgetter(spec.name), bodies))
            else:
                values = list(map(dict.get, bodies, repeat(spec.name)))
            self.parts[i].append(self._column(spec, values, first))

    def extend_columns(self, values: dict[str, list[Any]], log_times: NDArray[np.int64]) -> None:
        """Add messages given as one value list per field (:mod:`bas_acc.log.columnar`)."""
        self.flush()
        first = len(self.ns)
        self.ns.frombytes(log_times.tobytes())
        missing = [None] * len(log_times)
        for i, spec in enumerate(self.fields):
            column = values[spec.name] if spec.required else values.get(spec.name, missing)
            self.parts[i].append(self._column(spec, column, first))

    def __len__(self) -> int:
        return len(self.ns)

    def flush(self) -> None:
        """Turn the pending rows into one typed array per field, checking every value's type."""
        if not self.rows:
            return
        rows, self.rows = self.rows, []
        first = len(self.ns) - len(rows)
        for i, (spec, values) in enumerate(zip(self.fields, zip(*rows, strict=True), strict=True)):
            self.parts[i].append(self._column(spec, values, first))

    def _column(self, spec: _Field, values: Sequence[Any], first: int) -> NDArray[Any]:
        """One field's values as a typed array; a value of another type is a LogError."""
        kind = spec.kind
        if kind != "any":
            allowed = _ALLOWED[kind]
            if spec.nullable:  # JSON null: NaN in a number column, else None
                allowed = allowed | {_NONE}
            if not set(map(type, values)) <= allowed:
                k = next(j for j, v in enumerate(values) if type(v) not in allowed)
                raise self._type_error(spec, values[k], self.ns[first + k])
        if kind == "number":
            return np.array(values, dtype=np.float64)
        if kind == "boolean" and not spec.nullable:
            return np.array(values, dtype=np.bool_)
        if kind == "string":
            values = tuple(map(self._strings.setdefault, values, values))
        return np.fromiter(values, dtype=object, count=len(values))

    def _type_error(self, spec: _Field, value: Any, log_time: int) -> LogError:
        got = _JSON_NAME.get(type(value), type(value).__name__)
        if value is not None:
            shown = orjson.dumps(value).decode()
            got += " " + (shown if len(shown) <= 40 else shown[:37] + "...")
        return LogError(
            f"{self.label} field {spec.name!r} is {got} at log time {log_time / 1e9:.3f} s, "
            f"the schema declares {spec.kind}" + (" or null" if spec.nullable else "")
        )

    def arrays(self) -> dict[str, NDArray[Any]]:
        self.flush()
        out: dict[str, NDArray[Any]] = {}
        for spec, parts in zip(self.fields, self.parts, strict=True):
            out[spec.name] = parts[0] if len(parts) == 1 else np.concatenate(parts)
        ns = np.frombuffer(self.ns, dtype=np.int64)
        t = out.get("t")
        if t is None or t.dtype != np.float64:
            out["t"] = ns * 1e-9
        elif self.contract is None:
            missing = np.isnan(t)
            if missing.any():
                out["t"] = np.where(missing, ns * 1e-9, t)
        if self.contract is not None:
            self._check_time(out["t"], ns)
        return {"t": out.pop("t"), **out}

    def _check_time(self, t: NDArray[np.float64], ns: NDArray[np.int64]) -> None:
        with np.errstate(over="ignore", invalid="ignore"):
            off = ~(np.abs(t * 1e9 - ns) <= _T_TOLERANCE_NS)
        if off.any():
            k = int(np.argmax(off))
            raise LogError(
                f"{self.label} field 't' is {float(t[k]):.9g} s at log time {ns[k] / 1e9:.3f} s; "
                "the contract says t is the log time"
            )
        step = np.diff(ns)
        back = step <= 0 if self.contract.per_step else step < 0
        if back.any():
            k = int(np.argmax(back))
            if step[k] == 0:
                raise LogError(
                    f"{self.label} has two messages at log time {ns[k] / 1e9:.3f} s (messages "
                    f"{k + 1} and {k + 2}); a per-step topic has one message per step"
                )
            raise LogError(
                f"{self.label} goes back in time: t={ns[k] / 1e9:.3f} s, then "
                f"t={ns[k + 1] / 1e9:.3f} s (message {k + 2})"
            )


class _ProtoColumns(_Columns):
    """The messages of a contract topic's protobuf channel: whole topics, else one by one."""

    __slots__ = ("proto",)

    def __init__(
        self, file: str, topic: str, fields: list[_Field], proto: ProtoTopic, contract: Topic
    ) -> None:
        super().__init__(file, topic, fields, contract)
        self.proto = proto
        self._get = tuple  # rows are decode_one's tuples, in the fields' order

    def add(self, data: bytes, log_time: int) -> None:
        try:
            values = self.proto.decode_one(data)
        except ValueError as exc:
            at = f"at log time {log_time / 1e9:.3f} s"
            raise LogError(f"{self.label} message {at} is {exc}") from None
        self.rows.append(values)
        self.ns.append(log_time)
        if len(self.rows) >= _FLUSH:
            self.flush()

    def extend_wire(
        self,
        data: bytes,
        starts: NDArray[np.int64],
        ends: NDArray[np.int64],
        log_times: NDArray[np.int64],
    ) -> None:
        """Add the messages ``data[starts[i]:ends[i]]``: at once if in bas_acc's layout."""
        columns = self.proto.decode_many(data, starts, ends)
        if columns is None:
            for a, b, ns in zip(starts.tolist(), ends.tolist(), log_times.tolist(), strict=True):
                self.add(data[a:b], ns)
            return
        self.flush()
        self.ns.frombytes(log_times.tobytes())
        for i, spec in enumerate(self.fields):
            self.parts[i].append(columns[spec.name])


class _Count:
    """Counts the messages of a channel that is not decoded (``/scene``, other encodings)."""

    __slots__ = ("n", "last")

    def __init__(self) -> None:
        self.n = 0
        self.last = 0  # [ns] the largest log time

    def add(self, data: bytes, log_time: int) -> None:
        self.n += 1
        if log_time > self.last:
            self.last = log_time

    def extend(self, bodies: list[Any], log_times: NDArray[np.int64]) -> None:
        self.n += len(log_times)
        if len(log_times):
            self.last = max(self.last, int(log_times.max()))

    def __len__(self) -> int:
        return self.n


def _schema_fields(topic: str, schema: Schema | None) -> list[_Field] | None:
    """The fields a channel's JSON Schema declares; None without a usable one."""
    if schema is None or schema.encoding != "jsonschema" or not schema.data:
        return None
    try:
        doc = orjson.loads(schema.data)
    except orjson.JSONDecodeError:
        return None
    properties = doc.get("properties") if isinstance(doc, dict) else None
    if not isinstance(properties, dict):
        return None
    required = doc.get("required")
    required = {r for r in required if isinstance(r, str)} if isinstance(required, list) else set()
    fields = []
    for name, prop in properties.items():
        kind = prop.get("type") if isinstance(prop, dict) else None
        kinds = [k for k in (kind if isinstance(kind, list) else [kind]) if isinstance(k, str)]
        nullable = "null" in kinds
        kinds = ["number" if k == "integer" else k for k in kinds if k != "null"]
        base = kinds[0] if len(kinds) == 1 and kinds[0] in _ALLOWED else "any"
        # a number may always be null: writers put null for NaN and infinities
        fields.append(_Field(str(name), base, nullable or base == "number", name in required))
    return fields


def contract_topic(name: str) -> Topic | None:
    """The :data:`~bas_acc.log.topics.TOPICS` entry a channel named ``name`` carries, or None.

    A contract topic's own name, or a per-step topic under a vehicle's namespace
    (``/f2/acc/gap`` is ``/acc/gap``): both are read and checked alike.
    """
    topic = TOPICS.get(name)
    if topic is None:
        m = _NAMESPACED.match(name)
        topic = TOPICS[m[1]] if m else None
    return topic


def _contract_fields(
    path: Path, channel: Channel, schema: Schema | None, topic: Topic
) -> list[_Field]:
    """The fields of a channel carrying contract topic ``topic``, checked against its schema."""
    allowed = ("protobuf", "json") if topic.per_step else ("json",)
    if channel.message_encoding not in allowed:
        raise LogError(
            f"{path.name}: {channel.topic} has message encoding "
            f"{channel.message_encoding!r}, the bas_acc contract says " + " or ".join(allowed)
        )
    if channel.message_encoding == "protobuf":
        return [
            _Field(f.name, f.type, f.nullable or (f.type == "number" and f.name != "t"), True)
            for f in topic.fields
        ]
    declared = _schema_fields(channel.topic, schema)
    if declared is None:
        raise LogError(f"{path.name}: {channel.topic} has no JSON Schema with properties")
    by_name = {f.name: f for f in declared}
    fields = []
    for f in topic.fields:
        d = by_name.pop(f.name, None)
        if d is None:
            raise LogError(
                f"{path.name}: {channel.topic} schema has no field {f.name!r} "
                f"(the contract says {f.type})"
            )
        if d.kind != f.type:
            raise LogError(
                f"{path.name}: {channel.topic} schema declares {f.name!r} as {d.kind}, "
                f"the contract says {f.type}"
            )
        # null is NaN in a number field (bas_acc writes null for a non-finite value), but t
        # is always a number
        nullable = f.nullable or (f.type == "number" and f.name != "t")
        fields.append(_Field(f.name, f.type, nullable, True))
    # fields beyond the contract are read as their schema declares them
    fields.extend(_Field(d.name, d.kind, d.nullable, False) for d in by_name.values())
    return fields


def _proto_columns(
    path: Path, channel: Channel, schema: Schema | None, fields: list[_Field], topic: Topic
) -> _ProtoColumns:
    """The sink of a protobuf channel carrying contract topic ``topic``, its schema checked."""
    label = f"{path.name}: {channel.topic}"
    if schema is None or schema.encoding != "protobuf":
        got = "no schema" if schema is None else f"a {schema.encoding!r} schema"
        raise LogError(f"{label} is protobuf with {got}; the contract says a protobuf schema")
    proto = ProtoTopic(label, topic, schema.name, schema.data)
    return _ProtoColumns(path.name, channel.topic, fields, proto, topic)


def _fields_from_message(data: bytes) -> list[_Field]:
    """Column types guessed from a first message, for JSON channels without a schema."""
    body = orjson.loads(data)
    if not isinstance(body, dict):
        raise TypeError(f"a JSON {_JSON_NAME.get(type(body), 'value')}, not an object")
    fields = []
    for name, v in body.items():
        kind = _JSON_NAME.get(type(v), "any")
        fields.append(_Field(name, "any" if kind == "null" else kind, True, False))
    return fields


def check_mcap_file(path: Path) -> None:
    """Raise a one-line :class:`LogError` unless ``path`` is a file that starts like MCAP."""
    try:
        st = path.stat()
    except FileNotFoundError:
        raise LogError(f"{path}: no such file") from None
    except OSError as exc:
        raise LogError(f"{path}: cannot read ({exc.strerror or exc})") from None
    if stat.S_ISDIR(st.st_mode):
        raise LogError(f"{path}: is a directory, not an MCAP file")
    if not stat.S_ISREG(st.st_mode):
        raise LogError(f"{path}: not a regular file (a pipe or a device?), not an MCAP file")
    try:
        with path.open("rb") as f:
            head = f.read(len(MCAP_MAGIC))
    except OSError as exc:
        raise LogError(f"{path}: cannot read ({exc.strerror or exc})") from None
    if not head:
        raise LogError(f"{path}: file is empty")
    if head != MCAP_MAGIC:
        raise LogError(f"{path}: not an MCAP file (bad magic bytes)")


class _Reading:
    """What one read collects: channels, schemas, the column builders, metadata."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.schemas: dict[int, Schema] = {}
        self.channels: dict[int, Channel] = {}
        self.by_topic: dict[str, int] = {}
        self.sinks: dict[int, _Columns | _Count] = {}
        self.metadata: dict[str, dict[str, str]] = {}
        self.attachments: dict[str, bytes] = {}
        self.late: dict[int, int] = {}  # channel id -> largest log time beyond 2**63 ns

    def schema(self, record: Schema) -> None:
        old = self.schemas.get(record.id)
        if old is None:
            self.schemas[record.id] = record
        elif (old.name, old.encoding, old.data) != (record.name, record.encoding, record.data):
            raise LogError(f"{self.path.name}: schema id {record.id} is defined twice, differently")

    def channel(self, record: Channel) -> None:
        name = self.path.name
        old = self.channels.get(record.id)
        if old is not None:
            if (old.topic, old.message_encoding, old.schema_id, old.metadata) != (
                record.topic,
                record.message_encoding,
                record.schema_id,
                record.metadata,
            ):
                raise LogError(
                    f"{name}: channel id {record.id} is defined twice, differently "
                    f"({old.topic!r}, then {record.topic!r})"
                )
            return
        if record.topic in self.by_topic:
            raise LogError(
                f"{name}: two channels on {record.topic} (ids {self.by_topic[record.topic]} "
                f"and {record.id}); bas_acc reads one channel per topic"
            )
        if record.schema_id and record.schema_id not in self.schemas:
            raise LogError(
                f"{name}: channel {record.topic} refers to schema id {record.schema_id}, "
                "which is not defined before it"
            )
        self.channels[record.id] = record
        self.by_topic[record.topic] = record.id
        schema = self.schemas.get(record.schema_id)
        topic = contract_topic(record.topic)
        if topic is not None:  # top level or under a vehicle's namespace: the same checks
            fields = _contract_fields(self.path, record, schema, topic)
            if record.message_encoding == "protobuf":
                sink = _proto_columns(self.path, record, schema, fields, topic)
            else:
                sink = _Columns(self.path.name, record.topic, fields, topic)
            self.sinks[record.id] = sink
        elif record.message_encoding != "json":
            self.sinks[record.id] = _Count()
        else:
            fields = _schema_fields(record.topic, schema)
            if fields is not None:
                self.sinks[record.id] = _Columns(self.path.name, record.topic, fields, None)

    def first_message(self, cid: int, data: bytes) -> _Columns | _Count:
        """The sink of a schemaless JSON channel, typed from its first message."""
        channel = self.channels.get(cid)
        if channel is None:
            raise LogError(f"{self.path.name}: message on channel {cid} before its channel record")
        try:
            fields = _fields_from_message(data)
        except (orjson.JSONDecodeError, TypeError) as exc:
            raise LogError(
                f"{self.path.name}: {channel.topic} message is not a JSON object ({exc})"
            ) from None
        sink = self.sinks[cid] = _Columns(self.path.name, channel.topic, fields, None)
        return sink

    def bad_message(self, cid: int, data: bytes, log_time: int, exc: Exception) -> LogError:
        """A one-line error for a message that does not decode as its channel declares."""
        sink = self.sinks[cid]
        topic = self.channels[cid].topic
        at = f"at log time {log_time / 1e9:.3f} s"
        try:
            body = orjson.loads(data)
        except orjson.JSONDecodeError as err:
            return LogError(f"{self.path.name}: {topic} message {at} is not valid JSON ({err})")
        if not isinstance(body, dict):
            got = _JSON_NAME.get(type(body), type(body).__name__)
            return LogError(
                f"{self.path.name}: {topic} message {at} is a JSON {got}, not an object"
            )
        if isinstance(sink, _Columns):
            for f in sink.fields:
                if f.required and f.name not in body:
                    return LogError(
                        f"{self.path.name}: {topic} message {at} has no field {f.name!r}"
                    )
        return LogError(f"{self.path.name}: {topic} message {at} does not decode ({exc})")


def read_log(path: str | os.PathLike[str]) -> Log:
    """Read the MCAP log at ``path`` into per-topic arrays (see :class:`Log`).

    Raises :class:`LogError` for a missing path, an empty file, a file that is
    not MCAP, a file cut before its header, a contract topic whose schema or
    messages break the contract, or messages that do not decode as their schema
    declares, and
    :class:`~bas_acc.log.scan.CorruptLogError` (a :class:`LogError`) for damaged
    bytes (damage is what is reported when both apply: bad content is only
    blamed on the file's writer once the CRCs match). A file cut short (its
    writer was killed) is read up to its last complete record, with
    ``truncated=True`` and a one-line warning.
    """
    path = Path(path)
    check_mcap_file(path)
    try:
        return _read_chunks(path)
    except (LogError, _Fallback):
        pass  # read again message by message, which says exactly what is wrong
    reading = _Reading(path)
    scanner = RecordScanner(path)
    records = iter(scanner)
    try:
        header = _read_records(path, reading, records)
    except CorruptLogError:
        raise
    except LogError as exc:
        # damaged bytes can look like bad content (a skipped channel record, a broken
        # value): read on to the CRCs, and blame the bytes if they do not match
        error = exc
        try:
            for _ in records:
                pass
        except CorruptLogError as corrupt:
            error = corrupt
        except LogError:
            pass
        raise error from None
    if not header:
        raise LogError(f"{path}: truncated before its header record: nothing was recorded")
    return _assemble(reading, scanner)


class _Fallback(Exception):
    """The chunk path met something it leaves to the message-by-message path to word."""


def _read_chunks(path: Path) -> Log:
    """Read ``path`` decoding whole chunks at once; raise for anything but a readable log.

    What it returns is what the message-by-message path returns: the same
    scanner checks every record and CRC, the same column builders type-check
    every value, and a message's bytes are the same slice of the same chunk.
    Anything unusual (a LogError, bytes that do not decode) is left to
    :func:`read_log`'s message-by-message pass, which words the error.
    """
    reading = _Reading(path)
    scanner = RecordScanner(path, batches=True)
    header = False
    for item in scanner:
        kind = type(item)
        if kind is MessageBatch:
            _decode(reading, [item])
        elif kind is tuple:  # a message outside chunks: left to the message path
            raise _Fallback
        else:
            header |= _take_record(path, reading, item)
    if not header:
        raise _Fallback
    return _assemble(reading, scanner)


def _decode(reading: _Reading, batches: list[MessageBatch]) -> None:
    """Decode the messages of ``batches`` channel by channel into the column builders."""
    if len(batches) == 1:
        (b,) = batches
        data, cids, logs, starts, ends = b.data, b.channel_ids, b.log_times, b.starts, b.ends
    else:
        data = b"".join(b.data for b in batches)
        shift = np.cumsum([0] + [len(b.data) for b in batches[:-1]])
        starts = np.concatenate([b.starts + k for b, k in zip(batches, shift, strict=True)])
        ends = np.concatenate([b.ends + k for b, k in zip(batches, shift, strict=True)])
        cids = np.concatenate([b.channel_ids for b in batches])
        logs = np.concatenate([b.log_times for b in batches])
    if int(logs.max()) >= 2**63:  # the message path says which topic
        raise _Fallback
    logs = logs.astype(np.int64)
    order = np.argsort(cids, kind="stable")  # file order within each channel
    grouped = cids[order]
    bounds = [0, *(np.flatnonzero(grouped[1:] != grouped[:-1]) + 1).tolist(), len(order)]
    sinks = reading.sinks
    groups = []
    for a, b in itertools.pairwise(bounds):
        pick = order[a:b]
        cid = int(grouped[a])
        sink = sinks.get(cid)
        if sink is None:
            i = int(pick[0])
            sink = reading.first_message(cid, data[int(starts[i]) : int(ends[i])])
        groups.append((cid, pick, type(sink) is _Columns and sink.topic != TRAFFIC_TOPIC))
    columns = None
    if any(decode for _, _, decode in groups) and all(batch.whole for batch in batches):
        columns = decode_columns(data, starts, ends, groups)
    try:
        for cid, pick, decode in groups:
            sink = sinks[cid]
            if type(sink) is _ProtoColumns:
                sink.extend_wire(data, starts[pick], ends[pick], logs[pick])
            elif not decode and type(sink) is _Columns:  # /traffic: lists, message by message
                _extend_messages(sink, data, starts[pick], ends[pick], logs[pick])
            elif not decode:
                sink.extend([], logs[pick])
            elif columns is not None:
                sink.extend_columns(columns[cid], logs[pick])
            else:
                first, last = starts[pick].tolist(), ends[pick].tolist()
                slices = map(data.__getitem__, map(slice, first, last))
                sink.extend(list(map(orjson.loads, slices)), logs[pick])
    except (orjson.JSONDecodeError, KeyError, TypeError, AttributeError):
        raise _Fallback from None


def _extend_messages(
    sink: _Columns,
    data: bytes,
    starts: NDArray[np.int64],
    ends: NDArray[np.int64],
    log_times: NDArray[np.int64],
) -> None:
    """Decode one channel's messages one by one (``/traffic``: arrays, not columnar)."""
    slices = map(data.__getitem__, map(slice, starts.tolist(), ends.tolist()))
    sink.extend(list(map(orjson.loads, slices)), log_times)


def _check_traffic(path: Path, traffic: dict[str, NDArray[Any]]) -> None:
    """Refuse a ``/traffic`` the metrics cannot use: one :class:`LogError` naming the sample.

    Each message must give as many speeds as ids, the ids distinct strings, every speed
    a finite number >= 0 [m/s] (null, a NaN written as null, is not a speed), and the
    samples must be evenly spaced in time (the metrics difference speeds at one period).
    """
    t = traffic["t"]

    def bad(k: int, what: str) -> LogError:
        return LogError(f"{path.name}: {TRAFFIC_TOPIC} at t={float(t[k]):.3f} s: {what}")

    for k, (ids, v) in enumerate(zip(traffic["ids"], traffic["v"], strict=True)):
        if len(ids) != len(v):
            raise bad(k, f"{len(ids)} ids but {len(v)} speeds")
        if not all(type(i) is str for i in ids):
            raise bad(k, "an id that is not a string")
        if len(set(ids)) != len(ids):
            raise bad(k, "an id given twice")
        if not all(type(x) in (float, int) and 0 <= x < float("inf") for x in v):
            x = next(x for x in v if not (type(x) in (float, int) and 0 <= x < float("inf")))
            shown = orjson.dumps(x).decode()[:40]
            raise bad(k, f"speed {shown} is not a finite number >= 0 [m/s]")
    if len(t) > 1:
        step = np.diff(t)
        uneven = np.abs(step - step[0]) > 1e-6
        if (step <= 0).any() or uneven.any():
            k = int(np.argmax((step <= 0) | uneven)) + 1
            raise bad(k, f"not {float(step[0]):g} s after the sample before (samples must be "
                      "evenly spaced)")  # fmt: skip


def _take_record(path: Path, reading: _Reading, item: Any) -> bool:
    """Take a record that is not a message into ``reading``; return whether it is the header."""
    kind = type(item)
    if kind is Channel:
        reading.channel(item)
    elif kind is Schema:
        reading.schema(item)
    elif kind is Metadata:
        if item.name == RUN_METADATA and RUN_METADATA in reading.metadata:
            raise LogError(f"{path.name}: two {RUN_METADATA!r} metadata records")
        reading.metadata[item.name] = dict(item.metadata)
    elif kind is Attachment:
        reading.attachments[item.name] = item.data
    elif kind is Header:
        return True
    return False


def _read_records(path: Path, reading: _Reading, records: Iterator[Any]) -> bool:
    """Feed the scanner's records to ``reading``; return whether a header was read."""
    sinks = reading.sinks
    header = False
    for item in records:
        if type(item) is tuple:
            cid, log_time, data = item
            sink = sinks.get(cid)
            if sink is None:
                sink = reading.first_message(cid, data)
            try:
                sink.add(data, log_time)
            except (orjson.JSONDecodeError, KeyError, TypeError, AttributeError) as exc:
                raise reading.bad_message(cid, data, log_time, exc) from None
            except OverflowError:  # MCAP log times are unsigned; ours are int64 nanoseconds
                reading.late[cid] = max(reading.late.get(cid, 0), log_time)  # refused in _assemble
            continue
        header |= _take_record(path, reading, item)
    return header


def _check_log_times(reading: _Reading) -> None:
    """Refuse a message at a log time no run can write: one :class:`LogError`.

    No configuration runs longer than :data:`~bas_acc.config.MAX_STEPS` steps of
    at most :data:`~bas_acc.config.MAX_DT`, so a later log time (2**64 - 1 ns would
    be an 18-billion-second run) is not a run's. A log time within that bound but
    past the run's own configured duration is evidence the verdict weighs
    (:mod:`bas_acc.analysis.judgeable`: UNJUDGED), not an unreadable file.
    """
    bound = round(_LONGEST_RUN * 1e9)
    late = [(ns, reading.channels[cid].topic) for cid, ns in reading.late.items()]
    for cid, sink in reading.sinks.items():
        if isinstance(sink, _Count):
            last = sink.last
        elif len(sink.ns):
            last = int(np.frombuffer(sink.ns, dtype=np.int64).max())
        else:
            continue
        if last > bound:
            late.append((last, reading.channels[cid].topic))
    if late:
        log_time, topic = max(late)
        raise LogError(
            f"{reading.path.name}: {topic} has a message at log time {log_time} ns "
            f"({log_time / 1e9:.3f} s), beyond {_LONGEST_RUN:.0f} s: no bas_acc run is that "
            f"long (at most {MAX_STEPS:.0e} steps of at most {MAX_DT:g} s, one step more)"
        )


def _assemble(reading: _Reading, scanner: RecordScanner) -> Log:
    path = reading.path
    _check_log_times(reading)
    topics: dict[str, dict[str, NDArray[Any]]] = {}
    counts: dict[str, int] = dict.fromkeys((*TOPICS, SCENE_TOPIC), 0)
    for cid, channel in reading.channels.items():
        sink = reading.sinks.get(cid)
        n = len(sink) if sink is not None else 0
        counts[channel.topic] = n
        if isinstance(sink, _Columns) and n > 0:
            topics[channel.topic] = sink.arrays()
    if TRAFFIC_TOPIC in topics:
        _check_traffic(path, topics[TRAFFIC_TOPIC])
    events: list[dict[str, Any]] = []
    ev = topics.get("/events")
    if ev is not None:
        events = [
            {"t": float(t), "kind": k, "detail": d}
            for t, k, d in zip(ev["t"], ev["kind"], ev["detail"], strict=True)
        ]
    warnings: list[str] = []
    last_ns = scanner.last_ns
    if scanner.truncated:
        warnings.append(
            f"{path.name}: truncated log without summary section (writer killed?); "
            f"read up to t={last_ns / 1e9:.3f} s, the last complete record "
            f"({scanner.truncation})"
        )
    unknown = sorted({e["kind"] for e in events} - EVENT_KINDS)
    if unknown:
        warnings.append(f"{path.name}: unknown event kinds {unknown}")
    run_config = None
    run = reading.metadata.get(RUN_METADATA)
    if run is not None and "config" in run:
        try:
            run_config = orjson.loads(run["config"])
        except orjson.JSONDecodeError:
            warnings.append(f"{path.name}: run metadata 'config' is not valid JSON")
        if run_config is not None and not isinstance(run_config, dict):
            warnings.append(f"{path.name}: run metadata 'config' is not a JSON object")
            run_config = None
    return Log(
        path=path,
        run_config=run_config,
        metadata=reading.metadata,
        topics=topics,
        counts=counts,
        events=events,
        attachments=reading.attachments,
        truncated=scanner.truncated,
        warnings=warnings,
        duration_s=last_ns / 1e9,
        truncation=scanner.truncation,
        verified=scanner.data_verified,
    )
