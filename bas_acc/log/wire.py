"""Decoding the protobuf per-step topics: whole topics with numpy, odd messages one by one.

bas_acc writes every per-step message with all its fields, in the order of
:func:`~bas_acc.log.topics.wire_layout`, so all messages of a topic have their
numbers at the same offsets. :meth:`ProtoTopic.decode_many` checks that layout
for every message at once (lengths, tag bytes, 0/1 booleans, the string's head)
and then reads each field as one strided array: no Python object per value.
Messages in any other valid protobuf form (fields left out or reordered, another
writer's) fail the check and are decoded one by one by the protobuf library
(:meth:`ProtoTopic.decode_one`), which gives the same values, so both ways read
a file alike. Used only by :mod:`bas_acc.log.reader`.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
from google.protobuf.message import DecodeError
from numpy.lib.stride_tricks import sliding_window_view
from numpy.typing import NDArray

from bas_acc.errors import LogError
from bas_acc.log.topics import Topic, wire_layout

__all__ = ["ProtoTopic", "DecodeError"]

_F = descriptor_pb2.FieldDescriptorProto
_NUMBER_TYPES = frozenset(
    {
        _F.TYPE_DOUBLE, _F.TYPE_FLOAT, _F.TYPE_INT32, _F.TYPE_INT64, _F.TYPE_UINT32,
        _F.TYPE_UINT64, _F.TYPE_SINT32, _F.TYPE_SINT64, _F.TYPE_FIXED32, _F.TYPE_FIXED64,
        _F.TYPE_SFIXED32, _F.TYPE_SFIXED64,
    }
)  # fmt: skip
_KINDS = {
    "number": _NUMBER_TYPES,
    "boolean": frozenset({_F.TYPE_BOOL}),
    "string": frozenset({_F.TYPE_STRING}),
}
# the types bas_acc writes: only these can be read by the layout
_LAYOUT_TYPES = {"number": _F.TYPE_DOUBLE, "boolean": _F.TYPE_BOOL, "string": _F.TYPE_STRING}


class ProtoTopic:
    """How to decode a contract topic's protobuf channel, from its schema (checked here).

    ``label`` names the file and topic in errors. Only the contract's fields are
    read (a foreign schema may declare more; they are not). A number field that is
    left out, or not finite, reads as None (NaN in the arrays), as JSON's null.
    """

    __slots__ = ("label", "names", "kinds", "layout", "_new", "_present", "_strings")

    def __init__(self, label: str, topic: Topic, schema_name: str, schema_data: bytes) -> None:
        self.label = label
        try:
            files = descriptor_pb2.FileDescriptorSet.FromString(schema_data)
            pool = descriptor_pool.DescriptorPool()
            for file in files.file:
                pool.Add(file)
            message = pool.FindMessageTypeByName(schema_name)
        except (DecodeError, TypeError, KeyError, ValueError) as exc:
            raise LogError(
                f"{label}: its protobuf schema {schema_name!r} is not a FileDescriptorSet "
                f"defining that message ({exc})"
            ) from None
        numbers = {}
        for f in topic.fields:
            field = message.fields_by_name.get(f.name)
            if field is None:
                raise LogError(
                    f"{label} schema has no field {f.name!r} (the contract says {f.type})"
                )
            if field.type not in _KINDS[f.type] or _is_repeated(field):
                raise LogError(
                    f"{label} schema declares {f.name!r} as protobuf type {field.type}"
                    f"{' (repeated)' if _is_repeated(field) else ''}, the contract says {f.type}"
                )
            numbers[f.name] = field.number
        self.names = tuple(f.name for f in topic.fields)
        self.kinds = tuple(f.type for f in topic.fields)
        exact = all(
            message.fields_by_name[f.name].type == _LAYOUT_TYPES[f.type]
            and 0 < numbers[f.name] < 16
            for f in topic.fields
        )
        layout = wire_layout(topic, numbers)
        self.layout = layout if exact and len(layout.strings) <= 1 else None
        self._new = message_factory.GetMessageClass(message).FromString
        self._present = tuple(message.fields_by_name[n].has_presence for n in self.names)
        self._strings: dict[bytes, str] = {}

    def decode_one(self, data: bytes) -> tuple[Any, ...]:
        """The contract fields of one message (None: left out or not finite)."""
        try:
            message = self._new(data)
        except DecodeError as exc:
            raise ValueError(f"not a protobuf message of its schema ({exc})") from None
        values = []
        for name, kind, present in zip(self.names, self.kinds, self._present, strict=True):
            if present and not message.HasField(name):
                values.append(None)
                continue
            value = getattr(message, name)
            if kind == "number" and not np.isfinite(value):
                value = None
            elif kind == "string" and not isinstance(value, str):  # proto2 keeps bad UTF-8
                raise ValueError(
                    f"not a protobuf message of its schema (field {name!r} is not UTF-8)"
                )
            values.append(value)
        return tuple(values)

    def decode_many(
        self, data: bytes, starts: NDArray[np.int64], ends: NDArray[np.int64]
    ) -> dict[str, NDArray[Any]] | None:
        """Every field of the messages ``data[starts[i]:ends[i]]`` as arrays, or None.

        None when a message is not in the layout bas_acc writes: the caller then
        decodes them one by one.
        """
        layout = self.layout
        if layout is None or len(starts) == 0:
            return None
        size = layout.size
        buf = np.frombuffer(data, dtype=np.uint8)
        lengths = ends - starts
        if layout.strings:
            if (lengths < size + 2).any() or int(ends.max()) > len(buf):
                return None
            heads, counts = buf[starts + size], buf[starts + size + 1].astype(np.int64)
            if (heads != layout.strings[0][1]).any() or (counts >= 0x80).any():
                return None  # another tag, or a string of 128 bytes or more
            if (lengths != size + 2 + counts).any():
                return None
        elif (lengths != size).any():
            return None
        if int(starts.max()) + size > len(buf):
            return None
        rows = sliding_window_view(buf, size)[starts]  # (messages, fixed bytes): one copy
        out: dict[str, NDArray[Any]] = {}
        for field, tag, offset in layout.fixed:
            if (rows[:, offset - 1] != tag).any():
                return None
            if field.type == "boolean":
                value = rows[:, offset]
                if (value > 1).any():
                    return None
                out[field.name] = value.astype(np.bool_)
            else:
                column = np.ascontiguousarray(rows[:, offset : offset + 8]).view("<f8")[:, 0]
                column = column.astype(np.float64)
                column[~np.isfinite(column)] = np.nan
                out[field.name] = column
        for field, _tag in layout.strings:
            texts = self._texts(data, (starts + size + 2).tolist(), ends.tolist())
            if texts is None:
                return None
            out[field.name] = texts
        return out

    def _texts(self, data: bytes, starts: list[int], ends: list[int]) -> NDArray[Any] | None:
        """The UTF-8 strings ``data[start:end]`` (one str object per distinct value)."""
        known = self._strings
        values = []
        for raw in map(data.__getitem__, map(slice, starts, ends)):
            text = known.get(raw)
            if text is None:
                try:
                    text = known[raw] = raw.decode()
                except UnicodeDecodeError:
                    return None
            values.append(text)
        return np.array(values, dtype=object)


def _is_repeated(field: Any) -> bool:
    repeated = getattr(field, "is_repeated", None)  # protobuf >= 6.31; before: the label
    return bool(field.label == _F.LABEL_REPEATED if repeated is None else repeated)
