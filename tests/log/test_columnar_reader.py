"""read_log's chunk-at-once decoding agrees with independent readers, bit for bit.

Every bundled scenario's log (the SUMO scenarios, the analytic paper run with PID
and its collision, the highway-env world) is read by ``read_log`` and, as a
reference, by the ``mcap`` library (``make_reader`` with CRCs checked, each
message decoded on its own: json, or mcap-protobuf-support for the protobuf
per-step topics, ``tests/raw_mcap.py``) and by the official TypeScript stream
reader (``tests/log/mcap_ts/dump.mjs``: each message's topic, log time and
JSON text or, for protobuf, its fields as protobufjs decodes them). Every array
read_log returns must equal the reference's values field by field (floats compared
as bytes, null as NaN).
Truncated copies read as a prefix of the full read with the messages the
references saw before the cut; corrupt copies are refused by all three; and the
chunk path gives exactly what the message-by-message path gives (same arrays, or
the same error) on damaged copies and on JSON and protobuf laid out in ways our
writer never does.
"""

from __future__ import annotations

import json
import struct
import subprocess
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np
import orjson
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.records import Channel, Message, Schema
from mcap.stream_reader import StreamReader
from mcap.writer import Writer
from raw_mcap import decoder
from test_independent_reader import NODE_TIMEOUT, ts_reader  # noqa: F401 - the fixture

from bas_acc.cosim.run import resolve_run_config, run
from bas_acc.errors import LogError
from bas_acc.log import SCENE_TOPIC, CorruptLogError, read_log
from bas_acc.log import reader as reader_module

DUMP_MJS = Path(__file__).resolve().parent / "mcap_ts" / "dump.mjs"
SUMO_SCENARIOS = ("paper", "emergency_brake", "highway_merge", "ring")
HIGHWAY = {"env": "highway-v0", "vehicles_count": 10, "lanes_count": 3}

Messages = dict[str, list[tuple[int, Any]]]  # topic -> (log time, decoded message or None)


def _decoded(channel: Channel, schema: Schema | None, data: bytes) -> Any:
    """The message as the official decoders give it (None for /scene: not read as columns)."""
    if channel.topic == SCENE_TOPIC or channel.message_encoding not in ("json", "protobuf"):
        return None
    return decoder(channel.message_encoding, schema)(data)


# -- references ----------------------------------------------------------------------------


def mcap_messages(path: Path) -> Messages:
    """Every message of a complete file, by the mcap library (CRCs checked)."""
    out: Messages = defaultdict(list)
    with path.open("rb") as f:
        for schema, channel, message in make_reader(f, validate_crcs=True).iter_messages():
            out[channel.topic].append((message.log_time, _decoded(channel, schema, message.data)))
    return out


def mcap_stream_prefix(path: Path) -> Messages:
    """The messages mcap's StreamReader yields before a cut file ends (no CRC error allowed)."""
    out: Messages = defaultdict(list)
    channels: dict[int, Channel] = {}
    schemas: dict[int, Schema] = {}
    with path.open("rb") as f:
        try:
            for record in StreamReader(f, validate_crcs=True).records:
                if type(record) is Schema:
                    schemas[record.id] = record
                elif type(record) is Channel:
                    channels[record.id] = record
                elif type(record) is Message:
                    channel = channels[record.channel_id]
                    schema = schemas.get(channel.schema_id)
                    data = _decoded(channel, schema, record.data)
                    out[channel.topic].append((record.log_time, data))
        except McapError as exc:  # the cut: anything but a CRC mismatch
            assert "crc" not in str(exc).lower(), exc
        except struct.error:  # a record head cut short
            pass
    return out


def ts_messages(path: Path) -> tuple[Messages, bool] | None:
    """The TypeScript stream reader's messages, and whether the file was complete; None: refused."""
    done = subprocess.run(
        ["node", str(DUMP_MJS), str(path)], capture_output=True, text=True, timeout=NODE_TIMEOUT
    )
    if done.returncode == 1:
        return None
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    out: Messages = defaultdict(list)
    for line in lines[:-1]:
        m = json.loads(line)
        data = json.loads(m["data"]) if isinstance(m["data"], str) else m["data"]
        out[m["topic"]].append((int(m["log_time"]), data))
    return out, json.loads(lines[-1])["complete"]


def message_path(path: Path) -> Any:
    """read_log's message-by-message path (what it falls back to), for comparison."""

    def refuse(_: Path) -> Any:
        raise reader_module._Fallback

    original = reader_module._read_chunks
    reader_module._read_chunks = refuse
    try:
        return read_log(path)
    finally:
        reader_module._read_chunks = original


# -- comparisons ---------------------------------------------------------------------------


def _as_float(v: Any) -> float:
    return float("nan") if v is None else float(v)


def assert_matches(log: Any, messages: Messages) -> None:
    """Every array of ``log`` equals the values of the reference messages, field by field."""
    for topic, items in messages.items():
        assert log.counts[topic] == len(items), topic
    for topic, arrays in log.topics.items():
        items = messages[topic]
        bodies = [data for _, data in items]
        ns = np.array([t for t, _ in items], dtype=np.int64)
        for name, column in arrays.items():
            values = [b.get(name) for b in bodies]
            if name == "t":  # the log time where a message has no t
                seconds = (ns * 1e-9).tolist()
                expected = np.array(
                    [s if v is None else float(v) for s, v in zip(seconds, values, strict=True)]
                )
            elif column.dtype == np.float64:
                expected = np.array([_as_float(v) for v in values], dtype=np.float64)
            else:
                assert column.tolist() == values, (topic, name)
                continue
            assert column.tobytes() == expected.tobytes(), (topic, name)


def assert_same_log(a: Any, b: Any) -> None:
    """Two reads of a file give the same arrays (bit for bit) and the same flags."""
    assert a.counts == b.counts
    assert a.topics.keys() == b.topics.keys()
    for topic in a.topics:
        assert a.topics[topic].keys() == b.topics[topic].keys(), topic
        for name, x in a.topics[topic].items():
            y = b.topics[topic][name]
            assert x.dtype == y.dtype, (topic, name)
            if x.dtype == object:
                assert x.tolist() == y.tolist(), (topic, name)
            else:
                assert x.tobytes() == y.tobytes(), (topic, name)
    assert (a.truncated, a.truncation, a.warnings) == (b.truncated, b.truncation, b.warnings)
    assert (a.duration_s, a.verified, a.events) == (b.duration_s, b.verified, b.events)
    assert (a.metadata, a.run_config, a.attachments) == (b.metadata, b.run_config, b.attachments)


def assert_prefix(cut: Any, full: Any) -> None:
    """Every array of ``cut`` is the start of the same array of ``full``."""
    for topic, arrays in cut.topics.items():
        n = cut.counts[topic]
        assert n <= full.counts[topic]
        for name, x in arrays.items():
            y = full.topics[topic][name][:n]
            assert x.tobytes() == y.tobytes() if x.dtype != object else x.tolist() == y.tolist()


def outcome(read: Any, path: Path) -> tuple[str, Any]:
    """What a read of ``path`` gives: ("ok", log) or (error class name, message)."""
    try:
        return "ok", read(path)
    except LogError as exc:
        return type(exc).__name__, str(exc)


def assert_same_outcome(path: Path) -> None:
    fast, slow = outcome(read_log, path), outcome(message_path, path)
    assert fast[0] == slow[0], (fast, slow)
    if fast[0] == "ok":
        assert_same_log(fast[1], slow[1])
    else:
        assert fast[1] == slow[1]


# -- the logs ------------------------------------------------------------------------------


def _log(directory: Path, name: str, **options: Any) -> Path:
    path = directory / f"{name}.mcap"
    run(resolve_run_config(**options), out=path)
    return path


@pytest.fixture(scope="module")
def logs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """A log of every bundled scenario and world, a few simulated seconds each."""
    d = tmp_path_factory.mktemp("scenarios")
    out = {
        "analytic-pidb": _log(d, "analytic-pidb", world="analytic", duration=30.0),
        # plain PID hits the lead at 14.05 s: violation and collision events
        "analytic-pid": _log(d, "analytic-pid", world="analytic", controller="pid", duration=20.0),
        "highway": _log(d, "highway", world="highway", duration=5.0, highway=HIGHWAY),
    }
    for scenario in SUMO_SCENARIOS:
        out[scenario] = _log(d, scenario, world="sumo", scenario=scenario, duration=20.0)
    return out


ALL_LOGS = ("analytic-pidb", "analytic-pid", "highway", *SUMO_SCENARIOS)


@pytest.mark.parametrize("name", ALL_LOGS)
def test_every_scenario_agrees_with_mcap_and_typescript(ts_reader, logs, name):  # noqa: F811
    path = logs[name]
    log = read_log(path)
    assert not log.truncated and log.verified
    assert log.counts["/ego/state"] > 100 and log.counts[SCENE_TOPIC] > 0
    assert_matches(log, mcap_messages(path))
    seen = ts_messages(path)
    assert seen is not None
    messages, complete = seen
    assert complete
    assert_matches(log, messages)
    assert_same_log(log, message_path(path))


def test_the_chunk_path_is_taken(logs, monkeypatch):
    """The comparisons above test the whole-topic decoders, not only the fallback."""
    from bas_acc.log import columnar, wire

    results = []
    original, original_many = columnar.decode_columns, wire.ProtoTopic.decode_many

    def spy(*args: Any) -> Any:
        results.append(original(*args))
        return results[-1]

    def spy_many(self: Any, *args: Any) -> Any:
        results.append(out := original_many(self, *args))
        return None if out is None else out

    monkeypatch.setattr(reader_module, "decode_columns", spy)
    monkeypatch.setattr(wire.ProtoTopic, "decode_many", spy_many)
    decoded = 0
    for name in ALL_LOGS:
        log = read_log(logs[name])
        decoded += sum(log.counts.values()) - log.counts[SCENE_TOPIC]
    at_once = 0
    for r in results:
        if r is not None and "t" in r:  # a protobuf topic's arrays
            at_once += len(r["t"])
        elif r is not None:  # JSON: channel id -> field -> values
            at_once += sum(len(v["t"]) for v in r.values())
    # the rest: /traffic (lists, message by message) and the chunks with an event whose
    # detail is an object
    assert at_once > 0.8 * decoded


def _chunk_offsets(path: Path) -> list[tuple[int, int]]:
    with path.open("rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    return sorted((c.chunk_start_offset, c.chunk_length) for c in summary.chunk_indexes)


@pytest.mark.parametrize("name", ["analytic-pid", "highway_merge"])
def test_truncated_copies_agree(ts_reader, logs, tmp_path, name):  # noqa: F811
    path = logs[name]
    full = read_log(path)
    data = path.read_bytes()
    chunks = _chunk_offsets(path)
    start, length = chunks[len(chunks) // 2]
    for cut in (start + length // 2, start + length, start + length + 5, len(data) - 3):
        broken = tmp_path / f"cut-{cut}.mcap"
        broken.write_bytes(data[:cut])
        log = read_log(broken)
        assert log.truncated and log.warnings
        assert_prefix(log, full)
        assert_matches(log, mcap_stream_prefix(broken))
        seen = ts_messages(broken)
        assert seen is not None
        messages, complete = seen
        assert not complete
        assert_matches(log, messages)
        assert_same_outcome(broken)


@pytest.mark.parametrize("name", ["analytic-pid", "ring"])
def test_corrupt_copies_are_refused_by_all(ts_reader, logs, tmp_path, name):  # noqa: F811
    path = logs[name]
    data = bytearray(path.read_bytes())
    for start, length in _chunk_offsets(path)[1::7]:
        broken = tmp_path / f"flip-{start}.mcap"
        damaged = bytearray(data)
        damaged[start + length // 2] ^= 0x10  # inside the compressed records
        broken.write_bytes(damaged)
        with pytest.raises(CorruptLogError):
            read_log(broken)
        with broken.open("rb") as f, pytest.raises(Exception):  # noqa: B017, PT011
            for _ in make_reader(f, validate_crcs=True).iter_messages():
                pass
        assert ts_messages(broken) is None
        assert_same_outcome(broken)


@pytest.fixture(scope="module")
def short_log(logs: dict[str, Path]) -> tuple[bytes, Any, int]:
    path = logs["analytic-pid"]
    return path.read_bytes(), read_log(path), _chunk_offsets(path)[0][0]


@settings(
    max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(fraction=st.floats(min_value=0.0, max_value=1.0, exclude_max=True))
def test_any_cut_reads_as_a_truncated_prefix(short_log, tmp_path_factory, fraction):
    data, full, first_chunk = short_log  # cut past the header and the run metadata
    cut = first_chunk + int(fraction * (len(data) - first_chunk))
    broken = tmp_path_factory.mktemp("cut") / "cut.mcap"
    broken.write_bytes(data[:cut])
    log = read_log(broken)
    assert log.truncated
    assert_prefix(log, full)
    assert_same_log(log, message_path(broken))


@settings(
    max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(at=st.integers(min_value=0), bit=st.integers(min_value=0, max_value=7))
def test_any_flipped_bit_gives_what_the_message_path_gives(short_log, tmp_path_factory, at, bit):
    data, _, _ = short_log
    damaged = bytearray(data)
    damaged[at % len(data)] ^= 1 << bit
    broken = tmp_path_factory.mktemp("flip") / "flip.mcap"
    broken.write_bytes(damaged)
    assert_same_outcome(broken)


# -- JSON our writer never writes ----------------------------------------------------------

ODD_LAYOUTS = {
    "spaces": [b'{ "t": 0.5, "v": 1.25 }', b'{"t":0.6,"v":2}'],
    "reordered": [b'{"t":0.5,"v":1.5}', b'{"v":2.5,"t":0.6}'],
    "escaped key": [b'{"t":0.5,"v":1.5}', b'{"t":0.6,"\\u0076":2.5}'],
    "key swap": [b'{"t":0.5,"v":1.5,"w":3.5}', b'{"t":0.6,"w":2.5,"v":4.5}'],
    "string with structure": [b'{"t":0.5,"s":"a,b"}', b'{"t":0.6,"s":"{x:y}"}'],
    "string splits": [b'{"t":0.5,"s":"a"}', b'{"t":0.6,"s":"b\\"c"}'],
    "nested": [b'{"t":0.5,"o":{"a":1}}', b'{"t":0.6,"o":[1,2]}'],
    "missing field": [b'{"t":0.5,"v":1.5}', b'{"t":0.6}'],
    "extra field": [b'{"t":0.5,"v":1.5}', b'{"t":0.6,"v":2.5,"u":3}'],
    "duplicate key": [b'{"t":0.5,"v":1.5}', b'{"t":0.6,"v":2.5,"v":9.5}'],
    "null and ints": [b'{"t":0.5,"v":null}', b'{"t":0.6,"v":7}'],
    "exact floats": [b'{"t":0.5,"v":0.1}', b'{"t":0.6,"v":2.2250738585072014e-308}'],
    "not an object": [b'{"t":0.5,"v":1.5}', b"[0.6,2.5]"],
    "bad json": [b'{"t":0.5,"v":1.5}', b'{"t":0.6,"v":}'],
    "split over messages": [b'{"t":0.5,"v":[1', b"2]}"],
    "two objects": [b'{"t":0.5,"v":1.5},{"t":0.7,"v":1.5}', b'{"t":0.6,"v":2.5}'],
    "string where number": [b'{"t":0.5,"v":1.5}', b'{"t":0.6,"v":"2.5"}'],
}


def _foreign(path: Path, bodies: list[bytes], schema: bytes | None) -> Path:
    """A file of ``bodies`` on one /foreign JSON channel, repeated over many chunks."""
    with path.open("wb") as f:
        writer = Writer(f, chunk_size=2048)
        writer.start()
        sid = writer.register_schema("foreign", "jsonschema", schema) if schema else 0
        cid = writer.register_channel("/foreign", "json", sid)
        for i in range(600):
            writer.add_message(cid, log_time=i * 10_000_000, data=bodies[i % 2], publish_time=0)
        writer.finish()
    return path


SCHEMA = orjson.dumps(
    {"type": "object", "properties": {"t": {"type": "number"}, "v": {"type": "number"}}}
)


@pytest.mark.parametrize("layout", sorted(ODD_LAYOUTS))
@pytest.mark.parametrize("schema", [SCHEMA, None], ids=["schema", "schemaless"])
def test_odd_json_gives_what_the_message_path_gives(tmp_path, layout, schema):
    path = _foreign(tmp_path / "odd.mcap", ODD_LAYOUTS[layout], schema)
    assert_same_outcome(path)
    kind, log = outcome(read_log, path)
    if kind == "ok":
        assert_matches(log, mcap_messages(path))


# -- protobuf our writer never writes ------------------------------------------------------


def _double(number: int, value: float) -> bytes:
    return struct.pack("<Bd", number << 3 | 1, value)


def _text(number: int, value: bytes) -> bytes:
    assert len(value) < 0x4000
    n = len(value)
    size = bytes([n]) if n < 0x80 else bytes([n & 0x7F | 0x80, n >> 7])
    return bytes([number << 3 | 2]) + size + value


def _lead(t: float, *, order: str = "txvai", x: float = 5.0, lead: bytes = b"lead") -> bytes:
    """A /lead/state message (fields t=1, id=2, x=3, v=4, a=5) in the given field order."""
    parts = {"t": _double(1, t), "i": _text(2, lead), "x": _double(3, x)}
    parts.update(v=_double(4, 2.5), a=_double(5, -0.5))
    return b"".join(parts[k] for k in order)


ODD_PROTOBUF = {
    "ours": lambda t: _lead(t),
    "reordered": lambda t: _lead(t, order="itxva"),
    "missing field": lambda t: _lead(t, order="tiva"),
    "missing t": lambda t: _lead(t, order="ixva"),
    "duplicate field (the last counts)": lambda t: _lead(t) + _double(3, 9.5),
    "unknown field": lambda t: _lead(t) + b"\x48\x07",  # field 9, varint 7
    "long id": lambda t: _lead(t, lead=b"v" * 200),
    "id not UTF-8": lambda t: _lead(t, lead=b"\xff\xfe"),
    "not finite": lambda t: _lead(t, x=float("inf")),
    "cut short": lambda t: _lead(t)[:-3],
    "t with another wire type": lambda t: b"\x08\x05" + _lead(t)[9:],
    "empty": lambda t: b"",
}


def _foreign_proto(path: Path, make: Any) -> Path:
    """A file of /lead/state protobuf messages from ``make(t)``, every other one ours."""
    from bas_acc.log.topics import TOPICS, proto_schema

    topic = TOPICS["/lead/state"]
    with path.open("wb") as f:
        writer = Writer(f, chunk_size=2048)
        writer.start()
        sid = writer.register_schema(topic.schema_name, "protobuf", proto_schema(topic))
        cid = writer.register_channel(topic.name, "protobuf", sid)
        for i in range(600):
            t = i / 100
            body = make(t) if i % 2 else _lead(t)
            writer.add_message(cid, log_time=i * 10_000_000, data=body, publish_time=0)
        writer.finish()
    return path


@pytest.mark.parametrize("layout", sorted(ODD_PROTOBUF))
def test_odd_protobuf_gives_what_the_message_path_and_the_official_decoders_give(
    ts_reader,  # noqa: F811
    tmp_path,
    layout,
):
    path = _foreign_proto(tmp_path / "odd.mcap", ODD_PROTOBUF[layout])
    assert_same_outcome(path)
    kind, log = outcome(read_log, path)
    if layout in ("ours", "reordered", "duplicate field (the last counts)", "unknown field",
                  "long id", "not finite", "missing field"):  # fmt: skip
        assert kind == "ok", log
        assert_matches(log, mcap_messages(path))
        seen = ts_messages(path)
        assert seen is not None
        assert_matches(log, seen[0])
    else:
        assert kind == "LogError", kind
        assert "/lead/state" in log and "log time 0.010 s" in log, log


def _with_schema(path: Path, topic: str, encoding: str, schema_name: str, schema: bytes) -> Path:
    """A file with one message on ``topic`` under the given schema (our message's bytes)."""
    with path.open("wb") as f:
        writer = Writer(f)
        writer.start()
        sid = writer.register_schema(schema_name, encoding, schema)
        cid = writer.register_channel(topic, "protobuf", sid)
        writer.add_message(cid, log_time=0, data=_lead(0.0), publish_time=0)
        writer.finish()
    return path


def _schema_without(field: str, kind: int | None = None) -> bytes:
    """/lead/state's schema with ``field`` removed, or (``kind``) of another protobuf type."""
    from google.protobuf import descriptor_pb2

    from bas_acc.log.topics import TOPICS, proto_schema

    files = descriptor_pb2.FileDescriptorSet.FromString(proto_schema(TOPICS["/lead/state"]))
    message = files.file[0].message_type[0]
    for i, f in enumerate(message.field):
        if f.name == field:
            if kind is None:
                del message.field[i]
            else:
                f.type = kind
            break
    return files.SerializeToString()


BAD_SCHEMAS = {
    "not a descriptor set": (
        "/lead/state", "protobuf", "bas_acc.LeadState", b"\xff\xff",
        "its protobuf schema 'bas_acc.LeadState' is not a FileDescriptorSet",
    ),
    "another message name": (
        "/lead/state", "protobuf", "bas_acc.Other", None,
        "its protobuf schema 'bas_acc.Other' is not a FileDescriptorSet defining that message",
    ),
    "a field missing": (
        "/lead/state", "protobuf", "bas_acc.LeadState", ("v", None),
        "schema has no field 'v' (the contract says number)",
    ),
    "a string where a number is": (
        "/lead/state", "protobuf", "bas_acc.LeadState", ("x", 9),
        "schema declares 'x' as protobuf type 9, the contract says number",
    ),
    "a jsonschema schema": (
        "/lead/state", "jsonschema", "bas_acc.LeadState", b"{}",
        "/lead/state is protobuf with a 'jsonschema' schema",
    ),
    "events as protobuf": (
        "/events", "protobuf", "bas_acc.LeadState", None,
        "/events has message encoding 'protobuf', the bas_acc contract says json",
    ),
}  # fmt: skip


@pytest.mark.parametrize("case", sorted(BAD_SCHEMAS))
def test_a_bad_protobuf_schema_is_one_line(tmp_path, case):
    from bas_acc.log.topics import TOPICS, proto_schema

    topic, encoding, name, schema, expected = BAD_SCHEMAS[case]
    if schema is None:
        schema = proto_schema(TOPICS["/lead/state"])
    elif isinstance(schema, tuple):
        schema = _schema_without(*schema)
    path = _with_schema(tmp_path / "bad.mcap", topic, encoding, name, schema)
    with pytest.raises(LogError) as caught:
        read_log(path)
    message = str(caught.value)
    assert expected in message and "\n" not in message, message
    assert_same_outcome(path)
