"""Repair a log whose writer was killed, so that indexed readers (Foxglove) open it.

A killed run leaves its last chunk open, with a placeholder length that
strict readers (mcap's TypeScript reader, which Foxglove uses) refuse.
:func:`repair_log` copies every complete record, in order, into a new file and
writes the summary section (indexes, statistics) the killed writer never did.
"""

from __future__ import annotations

import os
from pathlib import Path

from mcap.records import Attachment, Channel, DataEnd, Header, Message, Metadata, Schema
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType, Writer

from bas_acc.errors import LogError
from bas_acc.log.reader import _READ_ERRORS, _check_file
from bas_acc.log.recorder import CHUNK_SIZE

__all__ = ["repair_log"]


def repair_log(path: str | os.PathLike[str], out: str | os.PathLike[str] | None = None) -> Path:
    """Copy the readable part of ``path`` into a complete MCAP file; return its path.

    ``out`` defaults to ``<name>.repaired.mcap`` beside the input, which is
    never modified. Raises :class:`LogError` for inputs :func:`read_log` refuses.
    """
    src = Path(path)
    _check_file(src)
    dst = Path(out) if out is not None else src.with_name(src.stem + ".repaired.mcap")
    if dst.resolve() == src.resolve():
        raise LogError(f"{src}: repair_log needs an output path different from its input")
    schema_ids: dict[int, int] = {0: 0}
    channel_ids: dict[int, int] = {}
    with src.open("rb") as f, dst.open("wb") as g:
        writer: Writer | None = None
        records = iter(StreamReader(f, validate_crcs=True).records)
        while True:
            try:
                record = next(records)
            except (StopIteration, *_READ_ERRORS):
                break
            if isinstance(record, Header):
                writer = Writer(g, chunk_size=CHUNK_SIZE, compression=CompressionType.ZSTD)
                writer.start(profile=record.profile, library=record.library)
                continue
            if writer is None or isinstance(record, DataEnd):
                break
            if isinstance(record, Message):
                if record.channel_id in channel_ids:
                    writer.add_message(
                        channel_ids[record.channel_id],
                        record.log_time,
                        record.data,
                        record.publish_time,
                        record.sequence,
                    )
            elif isinstance(record, Schema):
                if record.id not in schema_ids:
                    schema_ids[record.id] = writer.register_schema(
                        record.name, record.encoding, record.data
                    )
            elif isinstance(record, Channel):
                if record.id not in channel_ids and record.schema_id in schema_ids:
                    channel_ids[record.id] = writer.register_channel(
                        record.topic,
                        record.message_encoding,
                        schema_ids[record.schema_id],
                        dict(record.metadata),
                    )
            elif isinstance(record, Metadata):
                writer.add_metadata(record.name, dict(record.metadata))
            elif isinstance(record, Attachment):
                writer.add_attachment(
                    record.create_time, record.log_time, record.name, record.media_type, record.data
                )
        if writer is None:
            raise LogError(f"{src}: no MCAP header to repair from")
        writer.finish()
    return dst
