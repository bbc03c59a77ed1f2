"""The record layer of the reader: walk an MCAP file's records and tell truncation from corruption.

:class:`RecordScanner` reads a file record by record, in one pass, and yields
what the reader needs: each message as a ``(channel_id, log_time, data)``
tuple, and the schemas, channels, metadata and attachments as mcap record
objects. It checks everything the format lets it check: that every record's
fields fit its declared length, the chunk CRCs (over the decompressed records),
the attachment CRCs, the data-section CRC in ``DataEnd`` (every byte from the
magic to ``DataEnd``: header, metadata, chunk headers, message indexes), the
summary CRC in the footer, the closing magic, and that the records which
describe others agree with them: each chunk header's log times and the message
indexes after it with the chunk's messages, and the summary's statistics
(counts per channel, log times), chunk index (offsets, lengths, log times,
sizes, message indexes), metadata and attachment indexes with the data section
(what an indexed reader such as mcap's or Foxglove's reads instead of the data).

A file that **ends early** is *truncated*: its writer was killed, so the file
stops after a complete record or inside its last one (a record header cut
short, a record whose fields need bytes past the end of the file, the open
chunk a streaming writer leaves with the placeholder length ``2**64 - 1``),
and it does not end with the closing magic. Reading stops at the last complete
record and :attr:`RecordScanner.truncated` says where and why.

Everything else is *corruption* and raises :class:`CorruptLogError` with the
byte offset and, for a chunk, the log-time range it held: a CRC mismatch,
records that disagree (the byte range of the one that says otherwise; raised
after the CRCs are checked, so damage is reported as damage), a
record whose fields do not fit it, a record that runs past the end of the file
although its fields end inside it (a damaged length), a damaged record in a
file that ends with the closing magic (a complete file has no excuse), and
bytes that no CRC covers and that the reader cannot interpret (padding after a
record's fields, an unknown record type) unless a later CRC vouches for them.
"""

from __future__ import annotations

import os
import struct
import zlib
from collections.abc import Callable, Iterator
from io import BytesIO
from pathlib import Path
from typing import Any, BinaryIO, NamedTuple

import numpy as np
from mcap.data_stream import ReadDataStream
from mcap.exceptions import EndOfFile
from mcap.opcode import Opcode
from mcap.records import (
    Attachment,
    AttachmentIndex,
    Channel,
    Chunk,
    ChunkIndex,
    DataEnd,
    Footer,
    Header,
    Metadata,
    MetadataIndex,
    Schema,
    Statistics,
    SummaryOffset,
)
from numpy.typing import NDArray

from bas_acc.errors import LogError

__all__ = ["MCAP_MAGIC", "MAX_CHUNK_BYTES", "CorruptLogError", "MessageBatch", "RecordScanner"]

MCAP_MAGIC = b"\x89MCAP0\r\n"
MAX_CHUNK_BYTES = 1 << 30  # [bytes] largest uncompressed chunk accepted (bas_acc writes 64 KiB)
_PLACEHOLDER = 2**64 - 1  # the length a streaming writer leaves in a chunk it has not closed
_HEAD = struct.Struct("<BQ")  # opcode, record length
_MSG = struct.Struct("<HIQQ")  # channel id, sequence, log time, publish time
_MSG_HEAD = _MSG.size  # 22 bytes before a message's data
_FOOTER_SIZE = 9 + 20  # opcode, length, summary start, summary offset start, summary CRC
_MESSAGE = int(Opcode.MESSAGE)
_MESSAGE_INDEX = int(Opcode.MESSAGE_INDEX)
_CHUNKS_TOGETHER = 32  # chunks whose messages are checked in one go (about 2 MB)
# a message record's head (opcode, length, channel id, sequence, log time, publish time), packed
_MSG_RECORD = np.dtype(
    [
        ("op", "u1"),
        ("length", "<u8"),
        ("cid", "<u2"),
        ("seq", "<u4"),
        ("log", "<u8"),
        ("pub", "<u8"),
    ]
)
_MSG_SPAN = np.arange(_MSG_RECORD.itemsize, dtype=np.int64)  # 31 bytes

# what a summary section may hold besides the footer
_SUMMARY_OPS = frozenset(
    {
        Opcode.SCHEMA,
        Opcode.CHANNEL,
        Opcode.CHUNK_INDEX,
        Opcode.ATTACHMENT_INDEX,
        Opcode.METADATA_INDEX,
        Opcode.STATISTICS,
        Opcode.SUMMARY_OFFSET,
    }
)
_PARSERS: dict[int, Callable[[ReadDataStream], Any]] = {
    Opcode.HEADER: Header.read,
    Opcode.SCHEMA: Schema.read,
    Opcode.CHANNEL: Channel.read,
    Opcode.CHUNK: Chunk.read,
    Opcode.METADATA: Metadata.read,
    Opcode.ATTACHMENT: Attachment.read,
    Opcode.DATA_END: DataEnd.read,
    Opcode.CHUNK_INDEX: ChunkIndex.read,
    Opcode.ATTACHMENT_INDEX: AttachmentIndex.read,
    Opcode.METADATA_INDEX: MetadataIndex.read,
    Opcode.STATISTICS: Statistics.read,
    Opcode.SUMMARY_OFFSET: SummaryOffset.read,
    Opcode.FOOTER: Footer.read,
}

try:  # mcap's optional dependencies for compressed chunks
    import zstandard as _zstandard
except ImportError:  # pragma: no cover - installed with mcap
    _zstandard = None  # type: ignore[assignment]
try:
    import lz4.frame as _lz4
except ImportError:  # pragma: no cover
    _lz4 = None  # type: ignore[assignment]


class CorruptLogError(LogError):
    """Bytes inside an MCAP file are damaged (not a file cut short by a killed writer)."""

    def __init__(self, message: str, offset: int) -> None:
        super().__init__(message)
        self.offset = offset  # [bytes] where the damaged record starts


# a message index record after a chunk: its offset, its size, its channel id, its entries
_Index = tuple[int, int, int, bytes]


class _ChunkFacts(NamedTuple):
    """What the data section says about one chunk, for the summary's chunk index."""

    size: int  # [bytes] the chunk record, opcode and length included
    first: int  # [ns] its messages' first log time (0 without messages)
    last: int  # [ns] their last log time
    compression: str
    compressed_size: int
    uncompressed_size: int
    index_offsets: dict[int, int]  # channel id -> offset of its message index record
    index_size: int  # [bytes] the message index records after the chunk


class MessageBatch:
    """Consecutive messages of one chunk, in file order, as arrays over the chunk's bytes.

    Message ``i`` has channel ``channel_ids[i]``, log time ``log_times[i]`` [ns]
    and its data in ``data[starts[i]:ends[i]]``; ``whole`` says that ``data``
    holds nothing but these message records.
    """

    __slots__ = ("data", "channel_ids", "log_times", "starts", "ends", "whole")

    def __init__(
        self, data: bytes, offsets: NDArray[np.int64], heads: NDArray[Any], whole: bool
    ) -> None:
        self.data = data
        self.whole = whole  # the messages are all the records of the chunk
        self.channel_ids: NDArray[np.uint16] = heads["cid"]
        self.log_times: NDArray[np.uint64] = heads["log"]
        self.starts: NDArray[np.int64] = offsets + _MSG_HEAD + 9
        self.ends: NDArray[np.int64] = offsets + 9 + heads["length"].astype(np.int64)

    def __len__(self) -> int:
        return len(self.starts)


def _heads(data: bytes, offsets: NDArray[np.int64]) -> NDArray[Any]:
    """The 31-byte heads of the message records at ``offsets`` of ``data``, parsed in one go."""
    size = _MSG_RECORD.itemsize
    # every byte offset's next 31 bytes as one row (a view, nothing copied), then the rows we want
    rows = np.ndarray((len(data) - size + 1, size), dtype=np.uint8, buffer=data, strides=(1, 1))
    return rows[offsets].view(_MSG_RECORD)[:, 0]


def _chained(offsets: NDArray[np.int64], heads: NDArray[Any], n: int) -> bool:
    """Whether the message records tile the chunk exactly: what a record-by-record walk finds."""
    length = heads["length"]
    if not (heads["op"] == _MESSAGE).all() or not ((length - _MSG_HEAD) <= n - _MSG_HEAD).all():
        return False  # (the uint64 difference wraps for a length under 22 bytes)
    ends = offsets + 9 + length.astype(np.int64)
    return bool(offsets[0] == 0 and ends[-1] == n and (ends[:-1] == offsets[1:]).all())


class _Strict(ReadDataStream):
    """mcap's record stream, except that a short read raises (a field longer than its record)."""

    def read(self, length: int) -> bytes:
        data = super().read(length)
        if len(data) != length:
            raise EndOfFile()
        return data


def _parse(op: int, body: bytes) -> tuple[Any, int]:
    """The record of opcode ``op`` read from ``body``, and how many bytes its fields used."""
    fast = _FAST_PARSERS.get(op)
    if fast is not None:
        parsed = fast(body)
        if parsed is not None:
            return parsed
    stream = _Strict(BytesIO(body))
    return _PARSERS[op](stream), stream.count


_CHUNK_HEAD = struct.Struct("<QQQII")  # start, end, uncompressed size, CRC, compression length
_CHUNK_INDEX_HEAD = struct.Struct("<QQQQI")  # start, end, chunk offset, chunk length, map length


def _chunk_record(body: bytes) -> tuple[Chunk, int] | None:
    """A chunk parsed with struct, as mcap's ``Chunk.read`` would; None if that might fail."""
    if len(body) < 40:
        return None
    start, end, size, crc, n = _CHUNK_HEAD.unpack_from(body)
    if 40 + n > len(body):
        return None
    (length,) = struct.unpack_from("<Q", body, 32 + n)
    used = 40 + n + length
    if used > len(body):
        return None
    try:
        compression = str(body[32 : 32 + n], "utf-8")
    except UnicodeDecodeError:
        return None
    chunk = Chunk(
        compression=compression,
        data=body[40 + n : used],
        message_end_time=end,
        message_start_time=start,
        uncompressed_crc=crc,
        uncompressed_size=size,
    )
    return chunk, used


def _chunk_index_record(body: bytes) -> tuple[ChunkIndex, int] | None:
    """A chunk index parsed with struct, as mcap's ``ChunkIndex.read``; None if it might differ."""
    if len(body) < 36:
        return None
    start, end, offset, length, n = _CHUNK_INDEX_HEAD.unpack_from(body)
    at = 36 + n
    if n % 10 or at + 12 > len(body):
        return None
    index_length, n_compression = struct.unpack_from("<QI", body, at)
    at += 12 + n_compression
    if at + 16 > len(body):
        return None
    try:
        compression = str(body[at - n_compression : at], "utf-8")
    except UnicodeDecodeError:
        return None
    compressed, uncompressed = struct.unpack_from("<QQ", body, at)
    record = ChunkIndex(
        message_index_offsets=dict(struct.iter_unpack("<HQ", body[36 : 36 + n])),
        chunk_start_offset=offset,
        chunk_length=length,
        compression=compression,
        compressed_size=compressed,
        message_end_time=end,
        message_index_length=index_length,
        message_start_time=start,
        uncompressed_size=uncompressed,
    )
    return record, at + 16


# struct parsers for the records a file has thousands of; mcap's own parse the rest
_FAST_PARSERS: dict[int, Callable[[bytes], tuple[Any, int] | None]] = {
    Opcode.CHUNK: _chunk_record,
    Opcode.CHUNK_INDEX: _chunk_index_record,
}


def _name(op: int) -> str:
    try:
        return Opcode(op).name.lower()
    except ValueError:
        return f"unknown (opcode 0x{op:02x})"


def _s(ns: int) -> str:
    return f"{ns / 1e9:.3f}"


def _why(exc: BaseException) -> str:
    text = str(exc).splitlines()[0] if str(exc) else ""
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


_OPCODES = {
    ChunkIndex: Opcode.CHUNK_INDEX,
    MetadataIndex: Opcode.METADATA_INDEX,
    AttachmentIndex: Opcode.ATTACHMENT_INDEX,
    Statistics: Opcode.STATISTICS,
}


def _target(index: Any) -> int:
    """The offset of the record a summary index points at."""
    return index.chunk_start_offset if type(index) is ChunkIndex else index.offset


def _index_mismatch(
    offsets: NDArray[np.int64], heads: NDArray[Any], indexes: list[_Index], complete: bool
) -> str | None:
    """How a chunk's message indexes disagree with its messages (at ``offsets``); None if not.

    Each entry must point at the start of a message of its record's channel, with
    that message's log time, no message twice; ``complete``: every message listed.
    """
    pairs = np.frombuffer(b"".join(index[3] for index in indexes), dtype="<u8").reshape(-1, 2)
    per = [len(index[3]) // 16 for index in indexes]
    cids = np.repeat(np.array([index[2] for index in indexes], dtype=np.uint16), per)
    order = np.argsort(pairs[:, 1], kind="stable")
    where, logs, cids = pairs[order, 1], pairs[order, 0], cids[order]
    n = len(offsets)
    starts = offsets.astype(np.uint64)
    if complete and len(where) != n:
        return f"they list {len(where)} messages, the chunk holds {n}"
    if len(where) == n and (where == starts).all():  # the usual case: every message, once
        if (heads["cid"] == cids).all() and (heads["log"] == logs).all():
            return None
    if (np.diff(where) == 0).any():
        k = int(np.argmax(np.diff(where) == 0))
        return f"two entries point at chunk byte {int(where[k])}"
    at = np.minimum(np.searchsorted(starts, where), max(n - 1, 0))
    found = starts[at] == where if n else np.zeros(len(where), dtype=bool)
    if not found.all():
        k = int(np.argmin(found))
        return f"an entry points at chunk byte {int(where[k])}, where no message starts"
    bad = (heads["cid"][at] != cids) | (heads["log"][at] != logs)
    if bad.any():
        k = int(np.argmax(bad))
        m = int(at[k])
        return (
            f"the entry for chunk byte {int(where[k])} says channel {int(cids[k])} at log time "
            f"{_s(int(logs[k]))} s, the message there is on channel {int(heads['cid'][m])} at "
            f"{_s(int(heads['log'][m]))} s"
        )
    return None


class RecordScanner:
    """One pass over the records of the MCAP file ``path`` (see the module docstring).

    Messages are ``(channel_id, log_time, data)`` tuples, or with
    ``full_messages`` ``(channel_id, log_time, data, sequence, publish_time)``.
    Iterate it once. Afterwards ``truncated`` is True for a file that ended
    early, ``truncation`` says where, and ``data_verified`` says whether the
    data-section CRC was present and matched; ``complete`` is True when the
    footer and the closing magic were read and every CRC present matched.
    """

    def __init__(self, path: Path, *, full_messages: bool = False, batches: bool = False) -> None:
        self.path = path
        self.full_messages = full_messages  # messages as (cid, log time, data, sequence, publish)
        self.batches = batches  # a chunk's messages as MessageBatch objects, not tuples
        # chunks whose messages wait to be checked together: (data, offset, chunk, verified,
        # the message indexes after it, the chunk record's size)
        self._pending: list[tuple[bytes, int, Chunk, bool, list[_Index], int]] = []
        # tuple mode: the last chunk (offset, size, chunk, data, message offsets) and its indexes
        self._open: tuple[int, int, Chunk, bytes, list[int]] | None = None
        self._open_indexes: list[_Index] = []
        # what the data section holds, for the summary (see _check_summary)
        self._channel_counts: dict[int, int] = {}
        self._topics: dict[int, str] = {}  # channel id -> topic, for the errors
        self._schema_ids: set[int] = set()
        self._channel_ids: set[int] = set()
        self._metadata: list[tuple[int, int, str]] = []  # offset, size, name
        self._attachments: list[tuple[int, int, int, int, int, str, str]] = []
        self._chunk_facts: dict[int, _ChunkFacts] = {}
        self._disagreements: list[CorruptLogError] = []  # raised once the CRCs are checked
        self.truncated = False
        self.truncation = ""
        self.complete = False
        self.data_verified = False
        self.messages = 0
        self.chunks = 0
        self.last_ns = 0  # largest message log time read [ns]
        self.first_ns: int | None = None  # smallest message log time read [ns]
        self._chunk_offsets: list[int] = []
        self._unverified: list[tuple[int, str]] = []  # anomalies no CRC has covered yet
        self._summary_ranges: dict[int, tuple[int, int]] | None = None

    # -- errors --------------------------------------------------------------------------------

    def _corrupt(self, offset: int, what: str, op: int | None = None) -> CorruptLogError:
        where = f"{_name(op)} record at byte {offset}" if op is not None else f"byte {offset}"
        span = self._range(offset) if op == Opcode.CHUNK else None
        when = f" (log time {span})" if span else ""
        return CorruptLogError(f"{self.path.name}: corrupt {where}{when}: {what}", offset)

    def _range(self, offset: int, header: Chunk | None = None) -> str | None:
        """The log-time range of the chunk at ``offset``: from the summary, else its header."""
        ranges = self._summary_chunk_ranges()
        if offset in ranges:
            a, b = ranges[offset]
            return f"{_s(a)}..{_s(b)} s"
        if header is not None:
            a, b = header.message_start_time, header.message_end_time
            return f"{_s(a)}..{_s(b)} s per the chunk header"
        return None

    def _summary_chunk_ranges(self) -> dict[int, tuple[int, int]]:
        """Chunk offset → (start, end) [ns] from a CRC-valid summary section; {} without one."""
        if self._summary_ranges is not None:
            return self._summary_ranges
        ranges: dict[int, tuple[int, int]] = {}
        self._summary_ranges = ranges
        try:
            with self.path.open("rb") as f:
                size = os.fstat(f.fileno()).st_size
                if size < 8 + _FOOTER_SIZE + 8:
                    return ranges
                f.seek(size - 8 - _FOOTER_SIZE)
                tail = f.read(_FOOTER_SIZE + 8)
                op, length = _HEAD.unpack_from(tail)
                start, _, crc = struct.unpack_from("<QQI", tail, 9)
                footer_at = size - 8 - _FOOTER_SIZE
                if op != Opcode.FOOTER or length != 20 or tail[-8:] != MCAP_MAGIC:
                    return ranges
                if not 8 < start < footer_at:
                    return ranges
                f.seek(start)
                summary = f.read(footer_at - start)
            if not crc or zlib.crc32(tail[:25], zlib.crc32(summary)) != crc:
                return ranges
            pos = 0
            while pos + 9 <= len(summary):
                op, length = _HEAD.unpack_from(summary, pos)
                if op == Opcode.CHUNK_INDEX:
                    index, _ = _parse(op, summary[pos + 9 : pos + 9 + length])
                    ranges[index.chunk_start_offset] = (
                        index.message_start_time,
                        index.message_end_time,
                    )
                pos += 9 + length
        except Exception:  # noqa: BLE001,S110 - the ranges only word an error message
            pass
        return ranges

    def _unverifiable(self, offset: int, what: str) -> None:
        """Note bytes only a CRC can vouch for: fatal unless a later CRC covers them."""
        self._unverified.append((offset, what))

    def _verified(self, start: int, end: int) -> None:
        """A CRC matched over bytes ``start..end``: the anomalies in there are what was written."""
        self._unverified = [u for u in self._unverified if not start <= u[0] < end]

    def _raise_unverified(self) -> None:
        if self._unverified:
            offset, what = self._unverified[0]
            raise self._corrupt(offset, f"{what}, and no CRC covers it")

    def _defined(self, record: Any) -> None:
        """Note a schema or channel record of the data section (the statistics count them)."""
        kind = type(record)
        if kind is Channel:
            self._channel_ids.add(record.id)
            self._topics.setdefault(record.id, record.topic)
        elif kind is Schema:
            self._schema_ids.add(record.id)

    def _disagree(self, offset: int, where: str, what: str) -> None:
        """Note records that disagree with the data: raised once the CRCs are checked.

        Damaged bytes are reported as damage first (a CRC mismatch), and the
        disagreement at the lowest offset is raised whichever path found it first.
        """
        message = f"{self.path.name}: corrupt {where}: {what}"
        self._disagreements.append(CorruptLogError(message, offset))

    def _raise_disagreement(self) -> None:
        if self._disagreements:
            raise min(self._disagreements, key=lambda e: e.offset)

    def _close_open(self) -> None:
        """Check the chunk the tuple path walked last against its message indexes."""
        if self._open is not None:
            off, size, chunk, data, starts = self._open
            self._open = None
            self._close_chunk(off, size, chunk, data, starts, self._open_indexes)

    def _close_chunk(
        self,
        off: int,
        size: int,
        chunk: Chunk,
        data: bytes,
        starts: list[int],
        indexes: list[_Index],
    ) -> None:
        """Check a walked chunk's header and message indexes against its messages; note it."""
        offsets = np.array(starts, dtype=np.int64)
        heads = _heads(data, offsets) if len(offsets) else np.zeros(0, dtype=_MSG_RECORD)
        logs, cids = heads["log"], heads["cid"]
        first, last = (int(logs.min()), int(logs.max())) if len(logs) else (0, 0)
        self._count(cids, first)
        said = (chunk.message_start_time, chunk.message_end_time)
        if said != (first, last):
            self._disagree(
                off,
                f"chunk record at bytes {off}..{off + size}",
                f"its header says log time {_s(said[0])}..{_s(said[1])} s, its {len(logs)} "
                f"messages are at {_s(first)}..{_s(last)} s",
            )
        index_offsets: dict[int, int] = {}
        problem = None
        for index_off, _, cid, _ in indexes:
            if cid in index_offsets and problem is None:
                problem = f"two of them are for channel {cid}"
            index_offsets.setdefault(cid, index_off)
        if indexes and problem is None:
            # a cut file's last chunk may have lost some of its indexes: those read must agree
            complete = not (self.truncated and off == self._chunk_offsets[-1])
            problem = _index_mismatch(offsets, heads, indexes, complete)
        if problem is not None:
            a, b = indexes[0][0], indexes[-1][0] + indexes[-1][1]
            where = f"message_index records at bytes {a}..{b} (after the chunk at byte {off})"
            self._disagree(a, where, problem)
        self._chunk_facts[off] = _ChunkFacts(
            size, first, last, chunk.compression, len(chunk.data), chunk.uncompressed_size,
            index_offsets, sum(index[1] for index in indexes),
        )  # fmt: skip

    def _agree(
        self,
        pending: list[Any],
        indexes: list[_Index],
        logs: NDArray[np.uint64],
        order: NDArray[np.intp],
        heads: NDArray[Any],
        firsts: NDArray[np.intp],
    ) -> bool:
        """Whether chunks whose indexes tile them agree with them; if so, note them.

        ``logs[k]`` and ``indexes`` (in ``order``) are what the indexes say of the
        message ``heads[k]``; ``firsts`` where each chunk's messages begin. On False
        the chunks are walked one by one, which words what disagrees.
        """
        per = np.array([len(index[3]) // 16 for index in indexes], dtype=np.int64)
        cids = np.repeat(np.array([index[2] for index in indexes], dtype=np.uint16), per)[order]
        log = heads["log"]
        if not ((cids == heads["cid"]).all() and (logs == log).all()):
            return False
        lows = np.minimum.reduceat(log, firsts)
        highs = np.maximum.reduceat(log, firsts)
        facts = []
        for p, low, high in zip(pending, lows.tolist(), highs.tolist(), strict=True):
            _, off, chunk, _, chunk_indexes, size = p
            if (chunk.message_start_time, chunk.message_end_time) != (low, high):
                return False
            index_offsets = {index[2]: index[0] for index in chunk_indexes}
            if len(index_offsets) != len(chunk_indexes):
                return False
            facts.append((off, _ChunkFacts(
                size, low, high, chunk.compression, len(chunk.data), chunk.uncompressed_size,
                index_offsets, sum(index[1] for index in chunk_indexes),
            )))  # fmt: skip
        self._chunk_facts.update(facts)
        self._count(heads["cid"], int(lows.min()))
        return True

    def _count(self, cids: NDArray[np.uint16], first: int) -> None:
        """Add messages on channels ``cids``, the first at log time ``first``, to the totals."""
        if not len(cids):
            return
        counts = np.bincount(cids)
        held = self._channel_counts
        for cid in np.flatnonzero(counts).tolist():
            held[cid] = held.get(cid, 0) + int(counts[cid])
        self.first_ns = first if self.first_ns is None else min(self.first_ns, first)

    # -- the walk ------------------------------------------------------------------------------

    def __iter__(self) -> Iterator[Any]:
        try:
            f = self.path.open("rb")
        except OSError as exc:
            raise LogError(f"{self.path}: cannot read ({exc.strerror or exc})") from None
        with f:
            try:
                yield from self._walk(f)
                yield from self._settle()
                self._close_open()
                self._raise_disagreement()
            except OSError as exc:
                raise LogError(f"{self.path}: cannot read ({exc.strerror or exc})") from None

    def _walk(self, f: BinaryIO) -> Iterator[Any]:
        size = os.fstat(f.fileno()).st_size
        magic = f.read(8)
        if magic != MCAP_MAGIC:
            raise LogError(f"{self.path}: not an MCAP file (bad magic bytes)")
        claimed = False  # the file ends with the closing magic: it says it is complete
        if size >= 16:
            f.seek(size - 8)
            claimed = f.read(8) == MCAP_MAGIC
            f.seek(8)
        crc = zlib.crc32(magic)  # over the data section, then over the summary section
        off = 8
        in_data = True
        summary_start = 0
        summary: list[tuple[int, int, Any]] = []  # (offset, size, record) of the summary
        while True:
            left = size - off
            if left < 9:
                if claimed:
                    raise self._corrupt(off, "the records end without a footer")
                if left == 0:
                    self._cut("the file ends after the last complete record", in_data)
                else:
                    self._cut(f"the file ends inside a record header at byte {off}", in_data)
                return
            head = f.read(9)
            op, length = _HEAD.unpack(head)
            if off == 8 and op != Opcode.HEADER:
                raise self._corrupt(off, f"the first record is {_name(op)}, not a header")
            if length > left - 9:
                if claimed:
                    raise self._corrupt(off, f"length {length} runs past the end of the file", op)
                self._cut_record(f, off, op, length, left - 9, in_data)
                return
            body = f.read(length)
            if len(body) != length:  # the file shrank while being read
                self._cut(f"the file ends inside the record at byte {off}", in_data)
                return
            if in_data:
                if op != _MESSAGE_INDEX:
                    if self._pending and op != Opcode.CHUNK:
                        yield from self._settle()  # what was before this record comes first
                    self._close_open()
                if op == Opcode.DATA_END:
                    self._data_end(body, off, crc)
                    in_data = False
                    summary_start = off + 9 + length
                    crc = 0
                else:
                    crc = zlib.crc32(body, zlib.crc32(head, crc))
                    yield from self._data_record(op, body, off)
            elif op == Opcode.FOOTER:
                summary_crc = zlib.crc32(body[:16], zlib.crc32(head, crc))
                self._footer(f, body, off, summary_start, summary_crc)
                self._check_summary(summary)
                self.complete = not self.truncated
                return
            else:
                crc = zlib.crc32(body, zlib.crc32(head, crc))
                if op in _SUMMARY_OPS:
                    record, _ = self._record(op, body, off)
                    summary.append((off, 9 + length, record))
                elif op in _PARSERS or op in (Opcode.MESSAGE, Opcode.MESSAGE_INDEX):
                    raise self._corrupt(off, "a data record after the data end", op)
                else:
                    self._unverifiable(off, f"an {_name(op)} record in the summary section")
            off += 9 + length

    def _record(self, op: int, body: bytes, off: int) -> tuple[Any, int]:
        """Parse a record whose bytes are all there; bytes after its fields are noted."""
        try:
            record, used = _parse(op, body)
        except Exception as exc:  # noqa: BLE001 - every parse failure means damaged bytes
            raise self._corrupt(
                off, f"its fields do not fit its length ({_why(exc)})", op
            ) from None
        if used != len(body):
            self._unverifiable(off, f"{len(body) - used} bytes after the {_name(op)} record")
        return record, used

    def _data_end(self, body: bytes, off: int, crc: int) -> None:
        try:
            record, used = _parse(Opcode.DATA_END, body)
        except Exception as exc:  # noqa: BLE001
            raise self._corrupt(
                off, f"its fields do not fit ({_why(exc)})", Opcode.DATA_END
            ) from None
        recorded = record.data_section_crc
        if recorded and recorded != crc:
            raise CorruptLogError(
                f"{self.path.name}: corrupt data section (bytes 0..{off}, log time "
                f"0.000..{_s(self.last_ns)} s): CRC mismatch (recorded 0x{recorded:08x}, "
                f"computed 0x{crc:08x}, checked at the data_end record)",
                off,
            )
        if recorded:
            self._verified(0, off)
            self.data_verified = True
        if used != len(body):  # after its CRC field: no CRC covers these bytes
            self._unverifiable(
                off + 9 + used, f"{len(body) - used} bytes after the data_end record"
            )
        self._raise_unverified()
        self._raise_disagreement()

    def _data_record(self, op: int, body: bytes, off: int) -> Iterator[Any]:
        if op == Opcode.CHUNK:
            self.chunks += 1
            self._chunk_offsets.append(off)
            yield from self._chunk(body, off, 9 + len(body))
        elif op == Opcode.MESSAGE_INDEX:
            # channel id, then a length-prefixed array of (log time, offset) pairs
            n = struct.unpack_from("<I", body, 2)[0] if len(body) >= 6 else -1
            if n < 0 or n % 16 or 6 + n > len(body):
                raise self._corrupt(off, "its entries do not fit its length", op)
            if 6 + n != len(body):
                self._unverifiable(off, f"{len(body) - 6 - n} bytes after the message index")
            index = (off, 9 + len(body), struct.unpack_from("<H", body)[0], body[6 : 6 + n])
            if self._pending:  # for the chunk before it (see _settle)
                self._pending[-1][4].append(index)
            elif self._open is not None:
                self._open_indexes.append(index)
            else:
                self._disagree(off, f"message_index record at bytes {off}..{off + 9 + len(body)}",
                               "it follows no chunk")  # fmt: skip
        elif op == Opcode.MESSAGE:
            if len(body) < _MSG_HEAD:
                raise self._corrupt(off, f"a message of {len(body)} bytes", op)
            cid, seq, log_time, pub = _MSG.unpack_from(body)
            self.messages += 1
            self.last_ns = max(self.last_ns, log_time)
            self._channel_counts[cid] = self._channel_counts.get(cid, 0) + 1
            self.first_ns = log_time if self.first_ns is None else min(self.first_ns, log_time)
            if self.full_messages:
                yield (cid, log_time, body[_MSG_HEAD:], seq, pub)
            else:
                yield (cid, log_time, body[_MSG_HEAD:])
        elif op in (Opcode.HEADER, Opcode.FOOTER):
            if op == Opcode.HEADER and off == 8:
                yield self._record(op, body, off)[0]
                return
            raise self._corrupt(off, "a second header, or a footer before the data end", op)
        elif op in _PARSERS:
            record, used = self._record(op, body, off)
            if op == Opcode.ATTACHMENT:
                (recorded,) = struct.unpack_from("<I", body, used - 4)
                if recorded and zlib.crc32(body[: used - 4]) != recorded:
                    raise self._corrupt(off, "attachment CRC mismatch", op)
                self._attachments.append(
                    (off, 9 + len(body), record.log_time, record.create_time, len(record.data),
                     record.name, record.media_type)
                )  # fmt: skip
            elif op == Opcode.METADATA:
                self._metadata.append((off, 9 + len(body), record.name))
            self._defined(record)
            if op in (Opcode.SCHEMA, Opcode.CHANNEL, Opcode.METADATA, Opcode.ATTACHMENT):
                yield record
        else:
            self._unverifiable(off, f"an {_name(op)} record")

    def _chunk(self, body: bytes, off: int, size: int) -> Iterator[Any]:
        chunk, _ = self._record(Opcode.CHUNK, body, off)

        def bad(what: str) -> CorruptLogError:
            span = self._range(off, chunk)
            return CorruptLogError(
                f"{self.path.name}: corrupt chunk at byte {off} (log time {span}): {what}", off
            )

        data = self._decompress(chunk, bad)
        if chunk.uncompressed_crc:
            actual = zlib.crc32(data)
            if actual != chunk.uncompressed_crc:
                raise bad(
                    f"CRC mismatch (recorded 0x{chunk.uncompressed_crc:08x}, "
                    f"computed 0x{actual:08x})"
                )
        verified = chunk.uncompressed_crc != 0
        if self.batches:
            yield from self._chunk_batches(data, off, chunk, verified, size)
            return
        pos, n = 0, len(data)
        unpack_head, unpack_msg = _HEAD.unpack_from, _MSG.unpack_from
        last = self.last_ns
        count = 0
        full = self.full_messages
        starts: list[int] = []  # where each message starts, for the indexes and the summary
        try:
            while pos < n:
                if pos + 9 > n:
                    raise bad(f"a record header cut at chunk byte {pos}")
                op, length = unpack_head(data, pos)
                end = pos + 9 + length
                if end > n:
                    raise bad(f"the record at chunk byte {pos} runs past the chunk's end")
                if op == _MESSAGE:  # the hot path
                    if length < _MSG_HEAD:
                        raise bad(f"a message of {length} bytes at chunk byte {pos}")
                    cid, seq, log_time, pub = unpack_msg(data, pos + 9)
                    if log_time > last:
                        last = log_time
                    count += 1
                    starts.append(pos)
                    if full:
                        yield (cid, log_time, data[pos + 31 : end], seq, pub)
                    else:
                        yield (cid, log_time, data[pos + 31 : end])
                elif op == Opcode.SCHEMA or op == Opcode.CHANNEL:
                    try:
                        record, used = _parse(op, data[pos + 9 : end])
                    except Exception as exc:  # noqa: BLE001
                        raise bad(
                            f"a {_name(op)} record that does not parse ({_why(exc)})"
                        ) from None
                    if used != length and not verified:
                        raise bad(f"{length - used} bytes after a {_name(op)} record, no CRC")
                    self._defined(record)
                    yield record
                elif not verified:
                    raise bad(f"an {_name(op)} record inside it, and no CRC covers it")
                pos = end
        finally:
            self.messages += count
            self.last_ns = last
        self._open = (off, size, chunk, data, starts)
        self._open_indexes = []

    def _chunk_batches(
        self, data: bytes, off: int, chunk: Chunk, verified: bool, size: int
    ) -> Iterator[Any]:
        """A chunk's messages as :class:`MessageBatch` objects, later (see :meth:`_settle`).

        The chunk waits in ``_pending`` while the message indexes after it are
        read (:meth:`_data_record` hands their entries to it).
        """
        if len(self._pending) >= _CHUNKS_TOGETHER:
            yield from self._settle()
        self._pending.append((data, off, chunk, verified, [], size))

    def _settle(self) -> Iterator[Any]:
        """The messages of the pending chunks: one batch if the indexes say where they are.

        The index offsets are a hint: they are used only if the records they
        point at tile the chunks exactly, each chunk starting with one of them
        (what walking each chunk record by record would find, since a tiling
        from the first byte is unique). Otherwise the halves are tried, down to
        single chunks, which are walked.
        """
        pending, self._pending = self._pending, []
        if pending:
            yield from self._settle_chunks(pending)

    def _settle_chunks(self, pending: list[Any]) -> Iterator[Any]:
        """:meth:`_settle` for ``pending``; a group that fails is tried chunk by chunk."""
        data = b"".join(p[0] for p in pending) if len(pending) > 1 else pending[0][0]
        sizes = np.array([len(p[0]) for p in pending], dtype=np.int64)
        bases = np.cumsum(sizes) - sizes
        indexes = [index for p in pending for index in p[4]]
        pairs = np.frombuffer(b"".join(index[3] for index in indexes), dtype="<u8").reshape(-1, 2)
        entries = pairs[:, 1]  # each message's offset in its chunk, then its log time
        counts = np.array([sum(len(i[3]) for i in p[4]) // 16 for p in pending], dtype=np.int64)
        local = np.repeat(sizes, counts)
        n = len(data)
        if len(entries) and (entries < local.astype(np.uint64)).all():
            placed = entries.astype(np.int64) + np.repeat(bases, counts)
            order = np.argsort(placed, kind="stable")
            offsets = placed[order]
            if offsets[-1] <= n - _MSG_RECORD.itemsize:
                heads = _heads(data, offsets)
                firsts = np.searchsorted(offsets, bases)
                if (
                    _chained(offsets, heads, n)
                    and (offsets[np.minimum(firsts, len(offsets) - 1)] == bases).all()
                    and self._agree(pending, indexes, pairs[order, 0], order, heads, firsts)
                ):
                    yield self._batch(data, offsets, heads, whole=True)
                    return
        if len(pending) > 1:  # halves: usually one chunk (the first) holds other records
            half = len(pending) // 2
            yield from self._settle_chunks(pending[:half])
            yield from self._settle_chunks(pending[half:])
            return
        chunk_data, off, chunk, verified, indexes, size = pending[0]
        yield from self._walk_chunk(chunk_data, off, chunk, verified, indexes, size)

    def _walk_chunk(
        self,
        data: bytes,
        off: int,
        chunk: Chunk,
        verified: bool,
        indexes: list[_Index],
        size: int,
    ) -> Iterator[Any]:
        """Walk a chunk record by record (the checks of the tuple path), yielding batches."""

        def bad(what: str) -> CorruptLogError:
            span = self._range(off, chunk)
            return CorruptLogError(
                f"{self.path.name}: corrupt chunk at byte {off} (log time {span}): {what}", off
            )

        n = len(data)
        pos = 0
        starts: list[int] = []
        every: list[int] = []  # every message's offset, for the indexes and the summary
        unpack_head = _HEAD.unpack_from
        while pos < n:
            if pos + 9 > n:
                raise bad(f"a record header cut at chunk byte {pos}")
            op, length = unpack_head(data, pos)
            end = pos + 9 + length
            if end > n:
                raise bad(f"the record at chunk byte {pos} runs past the chunk's end")
            if op == _MESSAGE:
                if length < _MSG_HEAD:
                    raise bad(f"a message of {length} bytes at chunk byte {pos}")
                starts.append(pos)
                every.append(pos)
            elif op == Opcode.SCHEMA or op == Opcode.CHANNEL:
                try:
                    record, used = _parse(op, data[pos + 9 : end])
                except Exception as exc:  # noqa: BLE001
                    raise bad(f"a {_name(op)} record that does not parse ({_why(exc)})") from None
                if used != length and not verified:
                    raise bad(f"{length - used} bytes after a {_name(op)} record, no CRC")
                self._defined(record)
                if starts:
                    yield self._batch(data, np.array(starts, dtype=np.int64))
                    starts = []
                yield record
            elif not verified:
                raise bad(f"an {_name(op)} record inside it, and no CRC covers it")
            pos = end
        if starts:
            yield self._batch(data, np.array(starts, dtype=np.int64))
        self._close_chunk(off, size, chunk, data, every, indexes)

    def _batch(
        self,
        data: bytes,
        offsets: NDArray[np.int64],
        heads: NDArray[Any] | None = None,
        whole: bool = False,
    ) -> MessageBatch:
        if heads is None:
            heads = _heads(data, offsets)
        self.messages += len(offsets)
        last = int(heads["log"].max())
        if last > self.last_ns:
            self.last_ns = last
        return MessageBatch(data, offsets, heads, whole)

    @staticmethod
    def _decompress(chunk: Chunk, bad: Callable[[str], CorruptLogError]) -> bytes:
        size = chunk.uncompressed_size
        if size > MAX_CHUNK_BYTES:
            raise bad(f"uncompressed size {size} exceeds {MAX_CHUNK_BYTES} bytes")
        try:
            if chunk.compression == "zstd" and _zstandard is not None:
                declared = _zstandard.frame_content_size(chunk.data)
                if declared not in (-1, size):
                    raise ValueError(f"the zstd frame holds {declared} bytes")
                data = _zstandard.ZstdDecompressor().decompress(chunk.data, max_output_size=size)
            elif chunk.compression == "lz4" and _lz4 is not None:
                data = _lz4.decompress(chunk.data)
            elif chunk.compression == "":
                data = chunk.data
            else:
                raise ValueError(f"unsupported compression {chunk.compression!r}")
        except Exception as exc:  # noqa: BLE001 - zstd, lz4 and size errors alike
            raise bad(f"cannot decompress ({_why(exc)})") from None
        if len(data) != size:
            raise bad(f"decompressed to {len(data)} bytes, the header says {size}")
        return data

    def _footer(self, f: BinaryIO, body: bytes, off: int, summary_start: int, crc: int) -> None:
        footer, _ = self._record(Opcode.FOOTER, body, off)
        after = off + 9 + len(body)
        tail = f.read(9)
        if len(tail) < 8 and tail == MCAP_MAGIC[: len(tail)]:
            self.truncated = True  # cut inside the closing magic: every record is there
            self.truncation = "the file ends before its closing magic (all data was read)"
        elif len(tail) != 8:
            raise self._corrupt(
                off, "the footer is not followed by the closing magic", Opcode.FOOTER
            )
        elif tail != MCAP_MAGIC:
            raise self._corrupt(after, "bad closing magic bytes")
        start = footer.summary_start
        if start != (0 if off == summary_start else summary_start):
            raise self._corrupt(
                off, f"summary_start={start}, the summary starts at byte {summary_start}",
                Opcode.FOOTER,
            )  # fmt: skip
        if footer.summary_crc:
            if crc != footer.summary_crc:
                raise self._corrupt(
                    off,
                    f"summary CRC mismatch (recorded 0x{footer.summary_crc:08x}, "
                    f"computed 0x{crc:08x})",
                    Opcode.FOOTER,
                )
            self._verified(summary_start, off)
        self._raise_unverified()

    def _check_summary(self, summary: list[tuple[int, int, Any]]) -> None:
        """The summary's statistics and indexes against what the data section held.

        What an indexed reader (mcap's, Foxglove's) reads instead of the data
        section must be what the data section holds: the statistics' counts and
        log times, each chunk index's chunk (offset, length, log times, sizes,
        compression, message indexes), the metadata and attachment indexes.
        """
        for _, _, record in summary:
            if type(record) is Channel:
                self._topics.setdefault(record.id, record.topic)
                self._channel_ids.add(record.id)
            elif type(record) is Schema:
                self._schema_ids.add(record.id)
        for off, size, record in summary:
            kind = type(record)
            what = None
            if kind is Statistics:
                what = self._statistics_disagree(record)
            elif kind is ChunkIndex:
                what = self._chunk_index_disagrees(record)
            elif kind is MetadataIndex:
                key = (record.offset, record.length, record.name)
                if key not in self._metadata:
                    what = (
                        f"no metadata record named {record.name!r} has {record.length} bytes "
                        f"at byte {record.offset}"
                    )
            elif kind is AttachmentIndex:
                key = (
                    record.offset, record.length, record.log_time, record.create_time,
                    record.data_size, record.name, record.media_type,
                )  # fmt: skip
                if key not in self._attachments:
                    what = (
                        f"no attachment record named {record.name!r} with those fields has "
                        f"{record.length} bytes at byte {record.offset}"
                    )
            if what is not None:
                raise CorruptLogError(
                    f"{self.path.name}: corrupt {_name(_OPCODES[kind])} record at bytes "
                    f"{off}..{off + size} (summary section): {what}",
                    off,
                )
        for kind, held in (
            (ChunkIndex, self._chunk_offsets),
            (MetadataIndex, [m[0] for m in self._metadata]),
            (AttachmentIndex, [a[0] for a in self._attachments]),
        ):
            listed = [(off, size, r) for off, size, r in summary if type(r) is kind]
            if listed and sorted(_target(r) for _, _, r in listed) != sorted(held):
                first, last = listed[0][0], listed[-1][0] + listed[-1][1]
                raise CorruptLogError(
                    f"{self.path.name}: corrupt {_name(_OPCODES[kind])} records at bytes "
                    f"{first}..{last} (summary section): they index {len(listed)} records, "
                    f"the data section holds {len(held)}",
                    first,
                )

    def _statistics_disagree(self, stats: Statistics) -> str | None:
        """How the statistics record disagrees with the data section; None if it does not."""
        if stats.message_count != self.messages or stats.chunk_count != self.chunks:
            return (
                f"it counts {stats.message_count} messages in {stats.chunk_count} chunks, "
                f"the data section holds {self.messages} in {self.chunks}"
            )
        counts = stats.channel_message_counts
        for cid in sorted(set(counts) | set(self._channel_counts)):
            said, held = counts.get(cid, 0), self._channel_counts.get(cid, 0)
            if said != held:
                topic = self._topics.get(cid)
                on = f"channel {cid}" + (f" ({topic})" if topic is not None else "")
                return f"it counts {said} messages on {on}, the data section holds {held}"
        if self.messages and (stats.message_start_time, stats.message_end_time) != (
            self.first_ns,
            self.last_ns,
        ):
            return (
                f"it says the messages span log time {_s(stats.message_start_time)}.."
                f"{_s(stats.message_end_time)} s, they span {_s(self.first_ns or 0)}.."
                f"{_s(self.last_ns)} s"
            )
        for name, said, held in (
            ("channels", stats.channel_count, len(self._channel_ids)),
            ("schemas", stats.schema_count, len(self._schema_ids)),
            ("metadata records", stats.metadata_count, len(self._metadata)),
            ("attachments", stats.attachment_count, len(self._attachments)),
        ):
            if said != held:
                return f"it counts {said} {name}, the file defines {held}"
        return None

    def _chunk_index_disagrees(self, index: ChunkIndex) -> str | None:
        """How a chunk index record disagrees with its chunk; None if it does not."""
        at = index.chunk_start_offset
        facts = self._chunk_facts.get(at)
        if facts is None:
            return f"it indexes a chunk at byte {at}, where no chunk starts"
        said = (index.message_start_time, index.message_end_time)
        if said != (facts.first, facts.last):
            return (
                f"it says the chunk at byte {at} holds log time {_s(said[0])}..{_s(said[1])} s, "
                f"its messages are at {_s(facts.first)}..{_s(facts.last)} s"
            )
        for name, said_value, held in (
            ("length", index.chunk_length, facts.size),
            ("compression", index.compression, facts.compression),
            ("compressed size", index.compressed_size, facts.compressed_size),
            ("uncompressed size", index.uncompressed_size, facts.uncompressed_size),
            ("message index offsets", index.message_index_offsets, facts.index_offsets),
            ("message index length", index.message_index_length, facts.index_size),
        ):
            if said_value != held:
                return f"it gives the chunk at byte {at} {name} {said_value!r}, the file {held!r}"
        return None

    def _cut(self, what: str, in_data: bool) -> None:
        """The file ends here: truncated, unless something read so far needed a CRC."""
        self._raise_unverified()
        self.truncated = True
        if in_data:
            self.truncation = what
        else:
            self.truncation = f"{what}, in the summary section (all data was read)"

    def _cut_record(
        self, f: BinaryIO, off: int, op: int, length: int, there: int, in_data: bool
    ) -> None:
        """A record runs past the end of the file: truncation if it was cut, else corruption."""
        if op == Opcode.CHUNK and length == _PLACEHOLDER:
            self._cut(f"the chunk at byte {off} was never closed", in_data)
            return
        what = f"the file ends inside the {_name(op)} record at byte {off}"
        if op == Opcode.MESSAGE_INDEX and there >= 6:
            f.seek(off + 9 + 2)
            (n,) = struct.unpack("<I", f.read(4))
            if 6 + n != length:
                raise self._corrupt(
                    off, f"length {length} does not fit its {n} bytes of entries", op
                )
        if op in (Opcode.MESSAGE, Opcode.MESSAGE_INDEX):  # their data has no length field
            self._cut(what, in_data)
            return
        if op not in _PARSERS:
            raise self._corrupt(off, f"length {length} runs past the end of the file", op)
        try:
            _, used = _parse(op, f.read(there))
        except Exception:  # noqa: BLE001 - its fields need the missing bytes: it was cut
            self._cut(what, in_data)
            return
        raise self._corrupt(
            off, f"length {length} runs past the end of the file, its fields end at {used}", op
        )
