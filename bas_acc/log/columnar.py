"""Columnar decoding of JSON messages: whole chunks at once, one value list per field.

A chunk of a bas_acc log holds thousands of flat JSON objects whose keys come
in the same order on each topic (``{"t":0.01,"x":12.5,...}``). Rather than
building a dict per message, :func:`decode_columns` checks with numpy that
every message has exactly its topic's layout (the structural bytes
``{ : , }`` where the first message of the topic puts them, and the same key
texts between them), blanks the record heads, the keys and the braces, and
parses all values of the chunks in one ``orjson.loads`` call as one flat
JSON array. Values are therefore parsed by the same parser as message by
message, bit for bit.

The check is what makes this exact: a value holds no structural byte (a
string value with a comma, a colon or a brace, a nested object or array, a
key out of order, a missing or extra key, whitespace around a brace, a key
that needs escaping: any of these changes the structural bytes), so every
value is the bytes between its colon and the next comma or brace, and one
JSON value or a parse error. Whatever fails the check returns None and is
decoded message by message.
"""

from __future__ import annotations

from operator import itemgetter
from typing import Any

import numpy as np
import orjson
from numpy.typing import NDArray

__all__ = ["decode_columns"]

_COLON, _COMMA, _OPEN, _CLOSE = 1, 2, 3, 4
_STRUCTURE = bytes(
    {ord(":"): _COLON, ord(","): _COMMA, ord("{"): _OPEN, ord("}"): _CLOSE}.get(i, 0)
    for i in range(256)
)
_HEAD = 31  # bytes of a message record before its data
_SPACE = 32


def _rows(buffer: Any, width: int) -> NDArray[np.uint8]:
    """Every byte offset's next ``width`` bytes of ``buffer`` as one row (a view)."""
    n = len(buffer) - width + 1
    return np.ndarray((max(n, 0), width), dtype=np.uint8, buffer=buffer, strides=(1, 1))


def _keys(data: bytes) -> list[str] | None:
    """The keys of the JSON object ``data``, in order; None if it is not a non-empty object."""
    try:
        body = orjson.loads(data)
    except orjson.JSONDecodeError:
        return None
    if type(body) is not dict or not body:
        return None
    return list(body)


def _spans(begins: NDArray[np.int64], lengths: NDArray[np.int64]) -> NDArray[np.int64]:
    """The indices ``begins[i] .. begins[i] + lengths[i] - 1`` of every span, concatenated."""
    offsets = np.cumsum(lengths) - lengths
    return np.repeat(begins - offsets, lengths) + np.arange(int(lengths.sum()))


def _expand(parts: list[NDArray[Any]], which: NDArray[np.intp]) -> NDArray[Any]:
    """``parts[which[0]]``, ``parts[which[1]]``, ... concatenated."""
    lengths = np.array([len(x) for x in parts], dtype=np.int64)
    table = np.concatenate(parts)
    return table[_spans((np.cumsum(lengths) - lengths)[which], lengths[which])]


def decode_columns(
    data: bytes,
    starts: NDArray[np.int64],
    ends: NDArray[np.int64],
    groups: list[tuple[int, NDArray[np.intp], bool]],
) -> dict[int, dict[str, list[Any]]] | None:
    """Decode the JSON messages of whole chunks into one value list per field and channel.

    ``data`` is whole chunks' records, message records only; message ``i``'s
    data is ``data[starts[i]:ends[i]]``. ``groups`` lists each channel as
    ``(channel id, its messages' indices in file order, decode?)``; messages
    of channels not decoded are skipped. Returns channel id → field name →
    values in file order, or None if some message does not have its
    channel's layout (then decode message by message).
    """
    buffer = bytearray(len(data) + 1)  # one more byte for the closing bracket
    buffer[: len(data)] = data
    a = np.frombuffer(buffer, dtype=np.uint8)
    _rows(buffer, _HEAD)[starts - _HEAD] = _SPACE  # record heads: binary, may hold any byte
    template = np.full(len(starts), -1, dtype=np.intp)  # each message's layout
    layouts: list[tuple[int, NDArray[np.intp], list[str]]] = []
    for cid, pick, decode in groups:
        if not decode:  # e.g. /scene: protobuf
            a[_spans(starts[pick], ends[pick] - starts[pick])] = _SPACE
            continue
        i = int(pick[0])
        keys = _keys(data[int(starts[i]) : int(ends[i])])
        if keys is None:
            return None
        template[pick] = len(layouts)
        layouts.append((cid, pick, keys))
    decoded = np.flatnonzero(template >= 0)
    if not len(decoded):
        return {}
    which = template[decoded]
    n_keys = np.array([len(keys) for _, _, keys in layouts], dtype=np.int64)
    # the structural bytes, in file order, must be each message's layout: {, then a key and
    # a colon before each value, commas between values, }
    code = np.frombuffer(buffer.translate(_STRUCTURE), dtype=np.uint8)
    pos = np.flatnonzero(code.view(np.bool_))
    kinds = code[pos]
    shapes = [
        np.array([_OPEN, *[_COLON, _COMMA] * (len(keys) - 1), _COLON, _CLOSE], dtype=np.uint8)
        for _, _, keys in layouts
    ]
    if (
        int((2 * n_keys[which] + 1).sum()) != len(kinds)
        or not (kinds == _expand(shapes, which)).all()
    ):
        return None
    opens, closes = pos[kinds == _OPEN], pos[kinds == _CLOSE]
    if not ((opens == starts[decoded]).all() and (closes == ends[decoded] - 1).all()):
        return None
    # one flat array: key, value, key, value, ... of every message in file order
    a[pos[kinds == _COLON]] = ord(",")
    a[opens] = _SPACE
    a[closes] = _SPACE
    heads = starts[decoded] - _HEAD
    a[heads] = ord(",")
    a[heads[0]] = ord("[")
    a[-1] = ord("]")
    try:
        flat = orjson.loads(buffer)
    except orjson.JSONDecodeError:
        return None
    n_values = np.zeros(len(starts), dtype=np.int64)
    n_values[decoded] = 2 * n_keys[which]
    if len(flat) != int(n_values.sum()):  # then every key and value is one JSON value
        return None
    first = np.cumsum(n_values) - n_values  # index of each message's first key in flat
    out: dict[int, dict[str, list[Any]]] = {}
    for cid, pick, keys in layouts:
        fields = _fields(flat, first[pick], 2 * len(keys))
        for name, found in zip(keys, fields[::2], strict=True):
            if found.count(name) != len(found):  # a key out of order, or another key
                return None
        out[cid] = dict(zip(keys, fields[1::2], strict=True))
    return out


def _fields(flat: list[Any], base: NDArray[np.int64], k: int) -> list[list[Any]]:
    """The ``k`` value lists of messages whose first values are at ``base`` in ``flat``."""
    n = len(base)
    steps = np.diff(base)
    if n > 1 and (steps == steps[0]).all():  # the same topics every step: slices
        b, step = int(base[0]), int(steps[0])
        return [flat[b + j : b + j + step * (n - 1) + 1 : step] for j in range(k)]
    if n == 1:
        b = int(base[0])
        return [[flat[b + j]] for j in range(k)]
    return [list(itemgetter(*(base + j).tolist())(flat)) for j in range(k)]
