"""Truncation versus corruption: a file cut short is read to its last complete record, a damaged
one is refused with the byte offset and the log time it affects. Real logs from real runs; the
offsets to damage come from the spec's framing and mcap's own summary reader, not from ours."""

from __future__ import annotations

import re
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from mcap.opcode import Opcode
from mcap_layout import Record, chunk_ranges, layout

from bas_acc.errors import LogError
from bas_acc.log import read_log
from bas_acc.log.scan import CorruptLogError

CHUNK_HEAD = 8 + 8 + 8 + 4 + 4 + len("zstd") + 8  # chunk fields before the compressed records


def records(path: Path, op: int) -> list[Record]:
    return [r for r in layout(path) if r.op == op]


def chunk_at(path: Path, t_s: float) -> tuple[Record, tuple[int, int]]:
    """The chunk holding log time ``t_s``, and its (first, last) log time [ns] per the summary."""
    ranges = chunk_ranges(path)
    for r in records(path, Opcode.CHUNK):
        a, b = ranges[r.offset]
        if a <= t_s * 1e9 <= b:
            return r, (a, b)
    raise AssertionError(f"no chunk holds t={t_s}")


def damaged(path: Path, tmp: Path, offset: int, xor: int = 0x10) -> Path:
    data = bytearray(path.read_bytes())
    data[offset] ^= xor
    out = tmp / f"{path.stem}-{offset}.mcap"
    out.write_bytes(bytes(data))
    return out


def _metadata_digit(path: Path) -> int:
    """The byte of the configured duration's first digit inside the ``run`` metadata record."""
    meta = records(path, Opcode.METADATA)[0]
    data = path.read_bytes()
    at = data.index(b'"duration":', meta.body, meta.end) + len(b'"duration":')
    assert data[at : at + 4] == b"20.0"
    return at


# (case, offset to damage, words the error must contain); offsets are functions of the log
CORRUPTIONS: list[tuple[str, Callable[[Path], int], list[str]]] = [
    (
        "chunk data at 5 s",
        lambda p: (lambda r: r.body + CHUNK_HEAD + r.length // 2)(chunk_at(p, 5.5)[0]),
        ["corrupt chunk"],
    ),  # fmt: skip
    ("chunk opcode", lambda p: chunk_at(p, 5.5)[0].offset, ["corrupt", "data section"]),
    ("chunk length, low byte", lambda p: chunk_at(p, 5.5)[0].offset + 1, ["corrupt"]),
    ("chunk length, high byte", lambda p: chunk_at(p, 5.5)[0].offset + 8, ["runs past the end"]),
    ("chunk start time", lambda p: chunk_at(p, 5.5)[0].body, ["data section", "CRC mismatch"]),
    ("chunk size", lambda p: chunk_at(p, 5.5)[0].body + 16, ["corrupt chunk", "decompress"]),
    ("chunk CRC", lambda p: chunk_at(p, 5.5)[0].body + 24, ["corrupt chunk", "CRC mismatch"]),
    ("chunk compression", lambda p: chunk_at(p, 5.5)[0].body + 32, ["unsupported compression"]),
    ("header length field", lambda p: 8 + 9 + 2, ["corrupt header record at byte 8"]),
    ("header library", lambda p: layout(p)[0].end - 1, ["data section", "CRC mismatch"]),
    ("run metadata value", _metadata_digit, ["data section", "CRC mismatch"]),
    ("message index", lambda p: records(p, Opcode.MESSAGE_INDEX)[3].body + 10, ["data section"]),
    ("data end CRC", lambda p: records(p, Opcode.DATA_END)[0].body, ["data section", "CRC"]),
    ("summary chunk index", lambda p: records(p, Opcode.CHUNK_INDEX)[2].body + 3, ["summary CRC"]),
    ("summary statistics", lambda p: records(p, Opcode.STATISTICS)[0].body, ["summary CRC"]),
    ("footer opcode", lambda p: records(p, Opcode.FOOTER)[0].offset, ["corrupt"]),
    ("footer summary start", lambda p: records(p, Opcode.FOOTER)[0].body, ["summary_start"]),
    ("footer summary CRC", lambda p: records(p, Opcode.FOOTER)[0].body + 16, ["summary CRC"]),
    ("closing magic", lambda p: p.stat().st_size - 3, ["bad closing magic"]),
]


@pytest.mark.parametrize(("case", "where", "words"), CORRUPTIONS, ids=[c[0] for c in CORRUPTIONS])
def test_a_damaged_byte_is_corruption_with_where(pid20, tmp_path, case, where, words):
    offset = where(pid20)
    bad = damaged(pid20, tmp_path, offset)
    with pytest.raises(CorruptLogError) as info:
        read_log(bad)
    message = str(info.value)
    assert "\n" not in message and message.startswith(f"{bad.name}: corrupt")
    for w in words:
        assert w in message, (case, message)
    assert re.search(r"\bbytes? \d+", message), message  # where it is


def test_the_chunk_at_5_s_names_its_offset_and_log_times(pid20, tmp_path):
    chunk, (a, b) = chunk_at(pid20, 5.5)
    bad = damaged(pid20, tmp_path, chunk.body + CHUNK_HEAD + chunk.length // 2, xor=0x01)
    with pytest.raises(CorruptLogError) as info:
        read_log(bad)
    assert info.value.offset == chunk.offset
    assert f"corrupt chunk at byte {chunk.offset} (log time {a / 1e9:.3f}..{b / 1e9:.3f} s)" in str(
        info.value
    )
    # the chunks close every simulated second: the one holding 5.5 s lies within [5 s, 6 s]
    # (protobuf steps are small: none reaches CHUNK_SIZE first, so it spans the whole second)
    assert 5.0e9 <= a < 5.5e9 < b <= 6.0e9


def test_the_opening_magic_is_not_mcap(pid20, tmp_path):
    with pytest.raises(LogError, match="not an MCAP file"):
        read_log(damaged(pid20, tmp_path, 2))


def _cuts(p: Path) -> dict[str, tuple[int, bool]]:
    """Where to cut the file, and whether every message is still before the cut."""
    recs = layout(p)
    chunks = [r for r in recs if r.op == Opcode.CHUNK]
    index = next(r for r in recs if r.op == Opcode.MESSAGE_INDEX and r.offset > chunks[2].offset)
    data_end = next(r for r in recs if r.op == Opcode.DATA_END)
    size = p.stat().st_size
    return {
        "after the header": (recs[1].offset, False),
        "inside the run metadata": (recs[1].offset + 40, False),
        "inside a chunk's header": (chunks[2].offset + 5, False),
        "inside a chunk's data": (chunks[2].body + chunks[2].length // 2, False),
        "right after a chunk": (chunks[2].end, False),
        "inside a message index": (index.offset + 12, False),
        "right before the data end": (data_end.offset, True),
        "inside the data end": (data_end.offset + 4, True),
        "in the summary": ((data_end.end + size) // 2, True),
        "inside the footer": (size - 8 - 10, True),
        "before the closing magic": (size - 8, True),
        "one byte short": (size - 1, True),
    }


CUTS = [
    "after the header",
    "inside the run metadata",
    "inside a chunk's header",
    "inside a chunk's data",
    "right after a chunk",
    "inside a message index",
    "right before the data end",
    "inside the data end",
    "in the summary",
    "inside the footer",
    "before the closing magic",
    "one byte short",
]


@pytest.fixture(scope="module")
def full(pid20):
    return read_log(pid20)


def assert_prefix_of(log, full) -> None:
    """Every array of ``log`` is the start of the same array of the complete log."""
    for name, arrays in log.topics.items():
        n = len(arrays["t"])
        assert n == log.counts[name] <= full.counts[name]
        for key, values in arrays.items():
            np.testing.assert_array_equal(values, full.topics[name][key][:n], err_msg=name)


@pytest.mark.parametrize("where", CUTS)
def test_a_file_cut_short_is_truncated_never_corrupt(pid20, full, tmp_path, where):
    cut_at, all_data = _cuts(pid20)[where]
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(pid20.read_bytes()[:cut_at])
    log = read_log(cut)
    assert log.truncated and log.truncation
    (warning,) = log.warnings
    assert warning.startswith("cut.mcap: truncated log") and "\n" not in warning
    assert_prefix_of(log, full)
    if all_data:
        assert log.counts == full.counts and log.events == full.events
        # past the data end every record of the data section was read and its CRC checked
        assert ("all data was read" in log.truncation) == ("data end" not in where)
    else:
        assert sum(log.counts.values()) < sum(full.counts.values())
    if where.startswith("inside a chunk") or where == "right after a chunk":
        # read up to the end of the last complete chunk, per mcap's summary of the full file
        chunks = records(pid20, Opcode.CHUNK)
        last = chunks[2] if where == "right after a chunk" else chunks[1]
        assert log.duration_s == chunk_ranges(pid20)[last.offset][1] / 1e9


def test_cut_before_the_header_is_refused(pid20, tmp_path):
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(pid20.read_bytes()[:12])
    with pytest.raises(LogError, match="truncated before its header record"):
        read_log(cut)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(fraction=st.floats(min_value=0.0, max_value=1.0, exclude_max=True))
def test_every_prefix_is_read_as_truncated(pidb_short, tmp_path_factory, fraction):
    data = pidb_short.read_bytes()
    header_end = layout(pidb_short)[0].end
    cut_at = header_end + int(fraction * (len(data) - header_end))
    cut = tmp_path_factory.mktemp("prefix") / "p.mcap"
    cut.write_bytes(data[:cut_at])
    log = read_log(cut)
    assert log.truncated
    assert_prefix_of(log, read_log(pidb_short))


def test_a_damaged_chunk_before_a_cut_is_still_corruption(pid20, tmp_path):
    """No footer, no CRC over the data section: a chunk's own CRC still catches it."""
    chunk, _ = chunk_at(pid20, 5.5)
    data = bytearray(pid20.read_bytes()[: chunk_at(pid20, 9.5)[0].offset + 100])
    data[chunk.body + CHUNK_HEAD + 10] ^= 0x04
    bad = tmp_path / "cut-and-damaged.mcap"
    bad.write_bytes(bytes(data))
    with pytest.raises(CorruptLogError, match=f"corrupt chunk at byte {chunk.offset}"):
        read_log(bad)
    # and a damaged length that points past the end, with the record's fields intact
    data = bytearray(pid20.read_bytes()[: chunk_at(pid20, 9.5)[0].offset + 100])
    data[chunk.offset + 4] ^= 0x01
    bad.write_bytes(bytes(data))
    with pytest.raises(CorruptLogError, match=f"chunk record at byte {chunk.offset}"):
        read_log(bad)


def test_damage_that_looks_like_bad_content_is_blamed_on_the_bytes(pid20, tmp_path):
    """The first chunk's opcode turned into a message index: its schema and channel records
    are skipped, so the next chunk's messages come before any channel. The data-section CRC
    shows the bytes were damaged, and that is what is reported."""
    first = records(pid20, Opcode.CHUNK)[0]
    bad = damaged(pid20, tmp_path, first.offset, xor=Opcode.CHUNK ^ Opcode.MESSAGE_INDEX)
    with pytest.raises(CorruptLogError, match=r"corrupt data section .* CRC mismatch"):
        read_log(bad)
