"""Raw MCAP messages decoded by the official decoders, not by bas_acc's reader.

Tests check bas_acc's reader against these: mcap's own reader for the records,
mcap-protobuf-support (the protobuf library, from the schema in the file) for the
protobuf per-step topics, and json for the JSON ones. A decoded message is a dict
of its fields as the contract reads it: a field left out, or a number that is not
finite (written NaN, or null in JSON), is None.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

from mcap.reader import make_reader
from mcap.records import Schema
from mcap_protobuf.decoder import DecoderFactory

__all__ = ["decoder", "raw_messages", "by_topic", "raw_data"]


def _as_contract(message: Any) -> dict[str, Any]:
    out = dict.fromkeys(message.DESCRIPTOR.fields_by_name)  # left out: None
    for field, value in message.ListFields():
        if isinstance(value, float) and not math.isfinite(value):
            value = None
        out[field.name] = value
    return out


def decoder(message_encoding: str, schema: Schema | None) -> Callable[[bytes], dict[str, Any]]:
    """A function decoding one message of a channel with this encoding and schema."""
    if message_encoding == "json":
        return json.loads
    decode = DecoderFactory().decoder_for(message_encoding, schema)
    if decode is None:
        raise ValueError(f"no decoder for {message_encoding!r} messages")
    return lambda data: _as_contract(decode(data))


def raw_messages(
    path: Path | str, topics: Iterable[str] | None = None
) -> list[tuple[str, int, dict[str, Any]]]:
    """``(topic, log_time_ns, message)`` of every message on ``topics`` (None: all but
    ``/scene``), in file order, read with mcap's reader and the official decoders."""
    wanted = None if topics is None else set(topics)
    decoders: dict[int, Callable[[bytes], dict[str, Any]]] = {}
    out = []
    with Path(path).open("rb") as f:
        for schema, channel, message in make_reader(f).iter_messages(log_time_order=False):
            if (wanted is None and channel.topic == "/scene") or (
                wanted is not None and channel.topic not in wanted
            ):
                continue
            decode = decoders.get(channel.id)
            if decode is None:
                decode = decoders[channel.id] = decoder(channel.message_encoding, schema)
            out.append((channel.topic, message.log_time, decode(message.data)))
    return out


def by_topic(path: Path | str, topics: Iterable[str] | None = None) -> dict[str, list[Any]]:
    """:func:`raw_messages` grouped: topic → [(log_time_ns, message), ...]."""
    out: dict[str, list[Any]] = {}
    for topic, log_time, message in raw_messages(path, topics):
        out.setdefault(topic, []).append((log_time, message))
    return out


def raw_data(path: Path | str) -> dict[str, list[tuple[int, bytes]]]:
    """topic → [(log_time_ns, the message's bytes), ...], by mcap's reader, undecoded."""
    out: dict[str, list[tuple[int, bytes]]] = {}
    with Path(path).open("rb") as f:
        for _, channel, message in make_reader(f).iter_messages(log_time_order=False):
            out.setdefault(channel.topic, []).append((message.log_time, message.data))
    return out
