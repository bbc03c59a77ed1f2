"""Hostile logs the reader must refuse: per-vehicle topics checked as the top-level ones, a
summary or index that disagrees with the data, absurd log times.

Every file is a real run's log copied with the official ``mcap`` writer (data-section CRCs
on), then changed either while copying or by rewriting one record with mcap's own record
classes and recomputing every CRC the change touches, so mcap's own reader accepts the
bytes (``_mcap_reads_it``): what is wrong is only that the records disagree.
"""

from __future__ import annotations

import io
import json
import re
import struct
import subprocess
import sys
import zlib
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
import raw_mcap
from mcap.data_stream import ReadDataStream, RecordBuilder
from mcap.opcode import Opcode
from mcap.reader import make_reader
from mcap.records import (
    Chunk,
    ChunkIndex,
    Message,
    MessageIndex,
    Metadata,
    MetadataIndex,
    Statistics,
)
from mcap.stream_reader import StreamReader, breakup_chunk
from mcap.writer import Writer
from mcap_layout import layout

from bas_acc.cosim.run import resolve_run_config, run
from bas_acc.errors import LogError
from bas_acc.log import read_log
from bas_acc.log.scan import CorruptLogError, RecordScanner
from bas_acc.log.topics import TOPICS, json_schema

DT = 0.02  # [s]
DURATION = 2.0  # [s]
STEP_NS = round(DT * 1e9)


@pytest.fixture(scope="module")
def logs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """A real two-follower platoon run and a real single-follower run (analytic world)."""
    folder = tmp_path_factory.mktemp("hostile")
    given = {"initial": (15.0, 15.0, 40.0), "dt": DT, "duration": DURATION}
    platoon, single = folder / "platoon.mcap", folder / "single.mcap"
    run(resolve_run_config(world="analytic", platoon=2, **given), out=platoon)
    run(resolve_run_config(world="analytic", **given), out=single)
    return {"platoon": platoon, "single": single}


# -- copies with mcap's writer ------------------------------------------------------------------

Edit = Callable[[str, dict[str, Any]], dict[str, Any]]


def copy(
    source: Path,
    target: Path,
    *,
    as_json: str | None = None,
    schema: Callable[[str], bytes | None] | None = None,
    body: Edit | None = None,
    twice: tuple[str, int] | None = None,
    extra: tuple[str, int] | None = None,
    metadata: bool = True,
    schema_of: dict[str, str] | None = None,
) -> Path:
    """Copy ``source`` to ``target`` with mcap's ``Writer`` (data CRCs on, small chunks).

    ``as_json``: that channel written as JSON, with ``schema(contract topic)`` as its
    JSON Schema (default: the contract's; None: no schema), each message decoded by the
    official decoders and changed by ``body(topic, message)``; ``twice``: the message of
    that topic at that log time written twice; ``extra``: one more copy of that topic's
    first message at that log time; ``metadata``: copy the ``run`` metadata;
    ``schema_of``: a channel given the schema of another topic's channel.
    """
    with source.open("rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        records = list(reader.iter_metadata())
        messages = list(reader.iter_messages(log_time_order=False))
    with target.open("wb") as out:
        w = Writer(out, chunk_size=16 * 1024, enable_data_crcs=True)
        w.start(profile="", library="tests/log/test_reader_hostile.py")
        for m in records if metadata else ():
            w.add_metadata(m.name, m.metadata)
        schemas = {
            k: w.register_schema(v.name, v.encoding, v.data) for k, v in summary.schemas.items()
        }
        channels, decoders = {}, {}
        by_topic = {ch.topic: ch.schema_id for ch in summary.channels.values()}
        for cid, ch in summary.channels.items():
            if ch.topic == as_json:
                contract = ch.topic if ch.topic in TOPICS else "/" + ch.topic.split("/", 2)[2]
                data = json_schema(TOPICS[contract]) if schema is None else schema(contract)
                sid = (
                    w.register_schema(TOPICS[contract].schema_name, "jsonschema", data)
                    if data
                    else 0
                )
                channels[cid] = w.register_channel(ch.topic, "json", sid)
                decoders[cid] = raw_mcap.decoder(ch.message_encoding, summary.schemas[ch.schema_id])
            else:
                sid = by_topic[(schema_of or {}).get(ch.topic, ch.topic)]
                channels[cid] = w.register_channel(ch.topic, ch.message_encoding, schemas[sid])
        added = False
        for _, ch, m in messages:
            data = m.data
            if ch.id in decoders:
                message = decoders[ch.id](data)
                data = json.dumps(body(ch.topic, message) if body else message).encode()
            w.add_message(channels[ch.id], m.log_time, data, m.publish_time)
            if twice == (ch.topic, m.log_time) or (extra and extra[0] == ch.topic and not added):
                added = extra is not None
                at = extra[1] if extra else m.log_time
                w.add_message(channels[ch.id], at, data, m.publish_time)
        w.finish()
    return target


def _mcap_reads_it(path: Path) -> None:
    """mcap's own readers take the file: chunk and data-section CRCs, the summary."""
    with path.open("rb") as f:
        for _ in StreamReader(f, validate_crcs=True).records:
            pass
    with path.open("rb") as f:
        assert make_reader(f).get_summary() is not None


def _refused(path: Path, message: str, error: type[LogError] = LogError) -> None:
    with pytest.raises(error, match=f"^{re.escape(message)}$"):
        read_log(path)
    if error is CorruptLogError:  # both ways of walking the records find the same first one
        for batches in (False, True):
            with pytest.raises(CorruptLogError, match=f"^{re.escape(message)}$"):
                for _ in RecordScanner(path, batches=batches):
                    pass


def _cli(*args: str) -> subprocess.CompletedProcess[str]:
    """The installed ``bas-acc`` console script, as a user runs it."""
    script = Path(sys.executable).with_name("bas-acc")
    return subprocess.run([str(script), *args], capture_output=True, text=True, timeout=120)


def _both_commands_refuse(path: Path, message: str) -> None:
    """``bas-acc check`` and ``bas-acc inspect`` say ``error: <message>``, exit 2, no traceback."""
    for command in ("check", "inspect"):
        done = _cli(command, str(path))
        assert done.returncode == 2, (command, done.stdout, done.stderr)
        assert done.stderr.strip() == f"error: {message}", (command, done.stderr)
        assert "Traceback" not in done.stdout + done.stderr


# -- 1. per-vehicle topics: the checks of the top-level ones -------------------------------------


def _string_speed(topic: str, message: dict[str, Any]) -> dict[str, Any]:
    return {**message, "v": str(message["v"])}


def _schema_with(kind: str) -> Callable[[str], bytes]:
    def schema(contract: str) -> bytes:
        doc = json.loads(json_schema(TOPICS[contract]))
        doc["properties"]["v"]["type"] = kind
        return json.dumps(doc).encode()

    return schema


JSON_EDITS = {
    # (schema, body) -> what the reader says, {file} and {topic} filled in
    "speeds as strings, schema says number": (
        None, _string_speed,
        "{file}: {topic} field 'v' is string \"15.0\" at log time 0.000 s, "
        "the schema declares number or null",
    ),
    "speeds as strings, schema says string": (
        _schema_with("string"), _string_speed,
        "{file}: {topic} schema declares 'v' as string, the contract says number",
    ),
    "speeds as strings, no schema": (
        lambda contract: None, _string_speed,
        "{file}: {topic} has no JSON Schema with properties",
    ),
    "t that is not the log time": (
        None, lambda topic, m: {**m, "t": m["t"] + 0.5},
        "{file}: {topic} field 't' is 0.5 s at log time 0.000 s; "
        "the contract says t is the log time",
    ),
}  # fmt: skip


@pytest.mark.parametrize("case", JSON_EDITS)
def test_a_vehicle_topic_is_checked_as_the_top_level_one(logs, tmp_path, case):
    schema, body, message = JSON_EDITS[case]
    for log, topic in (("single", "/ego/state"), ("platoon", "/f2/ego/state")):
        bad = copy(logs[log], tmp_path / f"{log}.mcap", as_json=topic, schema=schema, body=body)
        _mcap_reads_it(bad)
        _refused(bad, message.format(file=bad.name, topic=topic))


def test_a_vehicle_topic_as_valid_json_is_read_as_its_protobuf(logs, tmp_path):
    """The contract's own JSON form of /f2/ego/state is accepted and reads the same numbers."""
    good = copy(logs["platoon"], tmp_path / "json.mcap", as_json="/f2/ego/state")
    ours, theirs = (
        read_log(good).topic("/f2/ego/state"),
        read_log(logs["platoon"]).topic("/f2/ego/state"),
    )
    for field in ("t", "x", "v", "a", "F"):
        assert ours[field].tolist() == pytest.approx(theirs[field].tolist(), abs=1e-12)


@pytest.mark.parametrize(("log", "topic"), [("single", "/acc/gap"), ("platoon", "/f2/acc/gap")])
def test_a_repeated_log_time_is_refused_on_every_gap_topic(logs, tmp_path, log, topic):
    bad = copy(logs[log], tmp_path / "twice.mcap", twice=(topic, 50 * STEP_NS))
    _mcap_reads_it(bad)
    _refused(
        bad,
        f"twice.mcap: {topic} has two messages at log time 1.000 s (messages 51 and 52); "
        "a per-step topic has one message per step",
    )


def test_a_vehicle_topic_with_another_topics_schema_is_refused(logs, tmp_path):
    """/f2/acc/gap carrying bas_acc.EgoState: the schema has no gap field."""
    for log, topic in (("single", "/acc/gap"), ("platoon", "/f2/acc/gap")):
        ego = topic.replace("acc/gap", "ego/state")
        bad = copy(logs[log], tmp_path / "swapped.mcap", schema_of={topic: ego})
        _refused(bad, f"swapped.mcap: {topic} schema has no field 'D' (the contract says number)")


def test_check_and_inspect_refuse_a_string_speed_under_a_namespace(logs, tmp_path):
    bad = copy(logs["platoon"], tmp_path / "strings.mcap", as_json="/f2/ego/state",
               schema=_schema_with("string"), body=_string_speed)  # fmt: skip
    _both_commands_refuse(
        bad, "strings.mcap: /f2/ego/state schema declares 'v' as string, the contract says number"
    )


# -- 2. a summary or an index that disagrees with the data --------------------------------------


def _records(data: bytes) -> list[tuple[int, int, bytes]]:
    """(offset, opcode, body) of each top-level record, by the spec's framing."""
    out, off = [], 8
    while off < len(data) - 8:
        op, length = struct.unpack_from("<BQ", data, off)
        out.append((off, op, data[off + 9 : off + 9 + length]))
        off += 9 + length
    return out


_READERS = {
    Opcode.STATISTICS: Statistics.read,
    Opcode.CHUNK_INDEX: ChunkIndex.read,
    Opcode.CHUNK: Chunk.read,
    Opcode.MESSAGE_INDEX: MessageIndex.read,
    Opcode.METADATA_INDEX: MetadataIndex.read,
    Opcode.METADATA: Metadata.read,
}


def rewrite(source: Path, target: Path, op: int, change: Callable[[Any, int], Any | None]) -> Path:
    """Copy ``source`` with each record of opcode ``op`` passed to ``change(record, k)``.

    ``k`` counts the records of that opcode; a record returned is written in place of the
    old one with mcap's record classes (its length unchanged, so no offset moves), then the
    data-section CRC in ``DataEnd`` and the summary CRC in the footer are recomputed.
    """
    data = bytearray(source.read_bytes())
    k = 0
    for off, kind, body in _records(bytes(data)):
        if kind != op:
            continue
        new = change(_READERS[op](ReadDataStream(io.BytesIO(body))), k)
        k += 1
        if new is None:
            continue
        builder = RecordBuilder()
        new.write(builder)
        raw = builder.end()
        assert len(raw) == 9 + len(body), "the rewritten record must keep its length"
        data[off : off + len(raw)] = raw
    records = _records(bytes(data))
    data_end = next(off for off, kind, _ in records if kind == Opcode.DATA_END)
    struct.pack_into("<I", data, data_end + 9, zlib.crc32(bytes(data[:data_end])))
    footer = next(off for off, kind, _ in records if kind == Opcode.FOOTER)
    summary_start = struct.unpack_from("<Q", data, footer + 9)[0]
    crc = zlib.crc32(bytes(data[summary_start : footer + 9 + 16]))
    struct.pack_into("<I", data, footer + 9 + 16, crc)
    target.write_bytes(bytes(data))
    _mcap_reads_it(target)
    return target


def _one(k: int, change: Callable[[Any], None]) -> Callable[[Any, int], Any | None]:
    """A change of the ``k``-th record only."""

    def edit(record: Any, i: int) -> Any | None:
        if i != k:
            return None
        change(record)
        return record

    return edit


def _span(path: Path, op: int, k: int = 0) -> tuple[int, int]:
    """Bytes (start, end) of the ``k``-th record of opcode ``op``, from the spec's framing."""
    r = [r for r in layout(path) if r.op == op][k]
    return r.offset, r.end


@pytest.fixture(scope="module")
def indexed(logs, tmp_path_factory) -> Path:
    """The platoon log copied by mcap's writer: several chunks, every index, data CRCs."""
    path = copy(logs["platoon"], tmp_path_factory.mktemp("indexed") / "indexed.mcap")
    assert len([r for r in layout(path) if r.op == Opcode.CHUNK]) >= 3
    read_log(path)  # the copy itself is read
    return path


def _channel_id(path: Path, topic: str) -> int:
    with path.open("rb") as f:
        channels = make_reader(f).get_summary().channels
    return next(c.id for c in channels.values() if c.topic == topic)


def _chunk_facts(path: Path, k: int) -> ChunkIndex:
    with path.open("rb") as f:
        return sorted(
            make_reader(f).get_summary().chunk_indexes, key=lambda c: c.chunk_start_offset
        )[k]


def test_statistics_counting_another_number_on_a_channel_are_corrupt(indexed, tmp_path):
    gap = _channel_id(indexed, "/f2/acc/gap")
    steps = round(DURATION / DT) + 1

    def more(s: Statistics) -> None:
        assert s.channel_message_counts[gap] == steps  # independent: one per step
        s.channel_message_counts[gap] += 1
        s.channel_message_counts[_channel_id(indexed, "/f1/acc/gap")] -= 1  # the total kept

    bad = rewrite(indexed, tmp_path / "counts.mcap", Opcode.STATISTICS, _one(0, more))
    a, b = _span(bad, Opcode.STATISTICS)
    message = (
        f"counts.mcap: corrupt statistics record at bytes {a}..{b} (summary section): it counts "
        f"{steps - 1} messages on channel {_channel_id(indexed, '/f1/acc/gap')} (/f1/acc/gap), "
        f"the data section holds {steps}"
    )
    _refused(bad, message, CorruptLogError)
    _both_commands_refuse(bad, message)


def test_statistics_with_other_start_and_end_times_are_corrupt(indexed, tmp_path):
    def later(s: Statistics) -> None:
        assert (s.message_start_time, s.message_end_time) == (0, round(DURATION * 1e9))
        s.message_end_time += STEP_NS

    bad = rewrite(indexed, tmp_path / "times.mcap", Opcode.STATISTICS, _one(0, later))
    a, b = _span(bad, Opcode.STATISTICS)
    _refused(bad, f"times.mcap: corrupt statistics record at bytes {a}..{b} (summary section): "
             "it says the messages span log time 0.000..2.020 s, they span 0.000..2.000 s",
             CorruptLogError)  # fmt: skip


def test_a_chunk_index_with_other_times_is_corrupt(indexed, tmp_path):
    chunk = _chunk_facts(indexed, 1)
    start, end = chunk.message_start_time, chunk.message_end_time

    def shifted(c: ChunkIndex) -> None:
        c.message_start_time += STEP_NS

    bad = rewrite(indexed, tmp_path / "index.mcap", Opcode.CHUNK_INDEX, _one(1, shifted))
    a, b = _span(bad, Opcode.CHUNK_INDEX, 1)
    _refused(
        bad,
        f"index.mcap: corrupt chunk_index record at bytes {a}..{b} (summary section): it says "
        f"the chunk at byte {chunk.chunk_start_offset} holds log time "
        f"{(start + STEP_NS) / 1e9:.3f}..{end / 1e9:.3f} s, its messages are at "
        f"{start / 1e9:.3f}..{end / 1e9:.3f} s",
        CorruptLogError,
    )


@pytest.mark.parametrize(
    ("field", "change", "shown"),
    [
        ("length", lambda c: setattr(c, "chunk_length", c.chunk_length + 1), "length"),
        ("message index offsets", lambda c: c.message_index_offsets.update(
            {k: v + 1 for k, v in c.message_index_offsets.items()}), "message index offsets"),
        ("message index length", lambda c: setattr(
            c, "message_index_length", c.message_index_length - 1), "message index length"),
        ("uncompressed size", lambda c: setattr(
            c, "uncompressed_size", c.uncompressed_size + 1), "uncompressed size"),
    ],
)  # fmt: skip
def test_a_chunk_index_that_misplaces_its_chunk_is_corrupt(indexed, tmp_path, field, change, shown):
    chunk = _chunk_facts(indexed, 2)
    bad = rewrite(indexed, tmp_path / "placed.mcap", Opcode.CHUNK_INDEX, _one(2, change))
    a, b = _span(bad, Opcode.CHUNK_INDEX, 2)
    wrong = _chunk_facts(bad, 2)
    said = {
        "length": (wrong.chunk_length, chunk.chunk_length),
        "message index offsets": (wrong.message_index_offsets, chunk.message_index_offsets),
        "message index length": (wrong.message_index_length, chunk.message_index_length),
        "uncompressed size": (wrong.uncompressed_size, chunk.uncompressed_size),
    }[field]
    _refused(
        bad,
        f"placed.mcap: corrupt chunk_index record at bytes {a}..{b} (summary section): it gives "
        f"the chunk at byte {chunk.chunk_start_offset} {shown} {said[0]!r}, the file {said[1]!r}",
        CorruptLogError,
    )


def test_a_chunk_header_with_other_times_is_corrupt(indexed, tmp_path):
    """In the data section, its CRC recomputed: the chunk's own header disagrees."""
    chunk = _chunk_facts(indexed, 1)
    start, end = chunk.message_start_time, chunk.message_end_time

    def later(c: Chunk) -> None:
        c.message_end_time += STEP_NS

    bad = rewrite(indexed, tmp_path / "header.mcap", Opcode.CHUNK, _one(1, later))
    a, b = _span(bad, Opcode.CHUNK, 1)
    body = bad.read_bytes()[a + 9 : b]
    records = breakup_chunk(Chunk.read(ReadDataStream(io.BytesIO(body))), validate_crc=True)
    n = sum(1 for r in records if isinstance(r, Message))
    _refused(
        bad,
        f"header.mcap: corrupt chunk record at bytes {a}..{b}: its header says log time "
        f"{start / 1e9:.3f}..{(end + STEP_NS) / 1e9:.3f} s, its {n} messages are at "
        f"{start / 1e9:.3f}..{end / 1e9:.3f} s",
        CorruptLogError,
    )


def test_a_message_index_that_misdates_a_message_is_corrupt(indexed, tmp_path):
    first_chunk = _chunk_facts(indexed, 0).chunk_start_offset
    entry = {}

    def misdated(m: MessageIndex) -> None:
        entry["log_time"], entry["where"] = m.records[1]
        m.records[1] = (entry["log_time"] + STEP_NS, entry["where"])
        assert m.channel_id == 1

    bad = rewrite(indexed, tmp_path / "misdated.mcap", Opcode.MESSAGE_INDEX, _one(0, misdated))
    indexes = [r for r in layout(bad) if r.op == Opcode.MESSAGE_INDEX and r.offset > first_chunk]
    after = [r for r in indexes if r.offset < _chunk_facts(bad, 1).chunk_start_offset]
    a, b = after[0].offset, after[-1].end
    log_time, where = entry["log_time"], entry["where"]
    _refused(
        bad,
        f"misdated.mcap: corrupt message_index records at bytes {a}..{b} (after the chunk at "
        f"byte {first_chunk}): the entry for chunk byte {where} says channel 1 at log time "
        f"{(log_time + STEP_NS) / 1e9:.3f} s, the message there is on channel 1 at "
        f"{log_time / 1e9:.3f} s",
        CorruptLogError,
    )


def test_a_message_index_listing_a_message_twice_is_corrupt(indexed, tmp_path):
    first_chunk = _chunk_facts(indexed, 0).chunk_start_offset
    entry = {}

    def twice(m: MessageIndex) -> None:
        entry["where"] = m.records[0][1]
        m.records[1] = (m.records[1][0], entry["where"])

    bad = rewrite(indexed, tmp_path / "twice.mcap", Opcode.MESSAGE_INDEX, _one(0, twice))
    indexes = [r for r in layout(bad) if r.op == Opcode.MESSAGE_INDEX]
    after = [r for r in indexes if first_chunk < r.offset < _chunk_facts(bad, 1).chunk_start_offset]
    _refused(
        bad,
        f"twice.mcap: corrupt message_index records at bytes {after[0].offset}..{after[-1].end} "
        f"(after the chunk at byte {first_chunk}): two entries point at chunk byte "
        f"{entry['where']}",
        CorruptLogError,
    )


def test_a_metadata_index_naming_another_record_is_corrupt(indexed, tmp_path):
    def renamed(m: MetadataIndex) -> None:
        assert m.name == "run"
        m.name = "rum"

    bad = rewrite(indexed, tmp_path / "meta.mcap", Opcode.METADATA_INDEX, _one(0, renamed))
    a, b = _span(bad, Opcode.METADATA_INDEX)
    meta, _ = _span(bad, Opcode.METADATA)
    length = _span(bad, Opcode.METADATA)[1] - meta
    _refused(bad, f"meta.mcap: corrupt metadata_index record at bytes {a}..{b} (summary "
             f"section): no metadata record named 'rum' has {length} bytes at byte {meta}",
             CorruptLogError)  # fmt: skip


def test_damage_is_still_reported_before_a_disagreement(indexed, tmp_path):
    """A changed chunk header whose data CRC was not recomputed: the CRC mismatch is reported."""
    later = _one(1, lambda c: setattr(c, "message_end_time", c.message_end_time + 1))
    bad = rewrite(indexed, tmp_path / "header.mcap", Opcode.CHUNK, later)
    data = bytearray(bad.read_bytes())
    data_end, _ = _span(bad, Opcode.DATA_END)
    struct.pack_into("<I", data, data_end + 9, zlib.crc32(indexed.read_bytes()[:data_end]))
    bad.write_bytes(bytes(data))
    with pytest.raises(
        CorruptLogError, match=r"^header\.mcap: corrupt data section .* CRC mismatch"
    ):
        read_log(bad)


def test_the_recorders_own_logs_agree_with_their_summary(logs):
    """Our writer's logs (foxglove-sdk) pass every check: statistics, indexes, times."""
    for path in logs.values():
        log = read_log(path)
        assert log.verified and not log.truncated


# -- 3. absurd log times ------------------------------------------------------------------------

LONGEST_NS = (10**8 + 1) * 10**9  # 1e8 steps of at most 1 s (RunConfig's bounds), one step more


def _beyond(name: str, topic: str, at: int) -> str:
    return (
        f"{name}: {topic} has a message at log time {at} ns ({at / 1e9:.3f} s), beyond "
        "100000001 s: no bas_acc run is that long (at most 1e+08 steps of at most 1 s, one "
        "step more)"
    )


def test_a_scene_message_at_the_largest_log_time_is_refused(logs, tmp_path):
    bad = copy(logs["platoon"], tmp_path / "late.mcap", extra=("/scene", 2**64 - 1))
    _mcap_reads_it(bad)
    message = _beyond("late.mcap", "/scene", 2**64 - 1)
    assert "(18446744073.710 s)" in message
    _refused(bad, message)
    _both_commands_refuse(bad, message)


def test_the_bound_is_the_longest_run_a_configuration_allows(logs, tmp_path):
    """A message at the bound is read (the verdict weighs it); one nanosecond later is not."""
    at_bound = copy(logs["single"], tmp_path / "bound.mcap", extra=("/scene", LONGEST_NS))
    assert read_log(at_bound).duration_s == pytest.approx(LONGEST_NS / 1e9, abs=1e-6)
    bad = copy(logs["single"], tmp_path / "past.mcap", extra=("/scene", LONGEST_NS + 1))
    _refused(bad, _beyond("past.mcap", "/scene", LONGEST_NS + 1))


def test_a_log_time_past_int64_gets_the_same_refusal(logs, tmp_path):
    """2**63 ns and more does not fit the arrays' int64: the same check, the same line."""
    at = 2**63 + 5
    for metadata in (True, False):
        bad = copy(
            logs["single"], tmp_path / "huge.mcap", extra=("/acc/gap", at), metadata=metadata
        )
        _refused(bad, _beyond("huge.mcap", "/acc/gap", at))
