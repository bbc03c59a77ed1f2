"""The MCAP topics of a run: names, fields, units and their schemas.

This table is the log contract: the recorder writes exactly these fields and
the reader turns them into arrays. The per-step topics are protobuf (proto2,
field number = position in the table, a field left out is null; schema: a
``FileDescriptorSet``), the others JSON with a JSON Schema; either way Foxglove
plots each field. Every field is SI and ``t`` is the simulation time [s] (the
MCAP log time is the same instant in integer nanoseconds).

Protobuf for the per-step topics because it is what a log of thousands of steps
costs: the recorder packs a message with one ``struct`` call and the reader
decodes a whole topic with numpy strides (:func:`wire_layout`), where JSON needed
a float parsed per value both ways (``bench/read.py``, ``bench/loop.py``).

:class:`StepRecord` is what the co-simulation loop hands the recorder once per
control step; each field of a per-step topic names the record field it is
written from (``Field.source``). Adding a topic is one entry here (and the
record fields it needs, if new) plus the code that produces the values.
"""

from __future__ import annotations

import operator
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from types import MappingProxyType
from typing import NamedTuple

import orjson
from google.protobuf import descriptor_pb2

__all__ = [
    "Field",
    "Topic",
    "StepRecord",
    "step_fields",
    "TOPICS",
    "SCENE_TOPIC",
    "TRAFFIC_TOPIC",
    "TRAFFIC_HZ",
    "EVENT_KINDS",
    "WORLD_END_REASONS",
    "JUDGEABLE_END_REASONS",
    "UNJUDGEABLE_END_REASONS",
    "RUN_METADATA",
    "json_schema",
    "proto_schema",
    "wire_layout",
    "WireLayout",
]

RUN_METADATA = "run"  # name of the metadata record holding the resolved configuration
SCENE_TOPIC = "/scene"  # foxglove.SceneUpdate (protobuf)
TRAFFIC_TOPIC = "/traffic"  # every vehicle of the network, controlled or not
#: [Hz] rate of ``/traffic``: on the ring its braking events, fuel and speed spread agree with
#: the per-step figures within 1.6 %, 0.1 % and 1e-4 (README, "Traffic metrics")
TRAFFIC_HZ = 10.0

EVENT_KINDS = frozenset(
    {"violation", "collision", "lead_changed", "end", "error", "warning", "storyboard"}
)

# ``detail.reason`` of the ``end`` event. A run that ended for one of the first reasons ran
# as configured and can be judged; one that ended for one of the second cannot.
JUDGEABLE_END_REASONS = frozenset(
    {
        "duration",
        "collision",
        "ego_arrived",
        "lead_arrived",
        "barrier_state_diverged",
        "stop_trigger",
    }  # stop_trigger: an OpenSCENARIO storyboard's end
)
UNJUDGEABLE_END_REASONS = frozenset({"non_finite_state", "interrupted", "error"})
#: The judgeable end reasons each built-in world can write beyond ``duration``, ``collision``
#: and ``barrier_state_diverged``: an analytic run has no route to arrive at nor a storyboard,
#: so a log that says otherwise contradicts its own ``world`` (a plugin world: any reason).
WORLD_END_REASONS = {
    "analytic": frozenset(),
    "openscenario": frozenset({"stop_trigger"}),
    "sumo": frozenset({"ego_arrived", "lead_arrived"}),
    "highway": frozenset({"ego_arrived", "lead_arrived"}),
}


class StepRecord(NamedTuple):
    """One control step as the loop hands it to the recorder (SI units; None: absent).

    Built positionally once per step (a named tuple is a plain tuple: cheap),
    in this field order. ``lead_*`` are None without a lead, ``D``,
    ``time_headway`` and ``h`` without a gap, ``z`` and ``beta`` for
    controllers without a barrier.
    """

    t: float  # [s] simulation time from the run start
    ego_x: float  # [m] follower's front bumper
    ego_v: float  # [m/s]
    ego_a: float  # [m/s²]
    ego_F: float  # [N] wheel force
    lead_id: str | None
    lead_x: float | None  # [m] lead's rear bumper
    lead_v: float | None  # [m/s]
    lead_a: float | None  # [m/s²]
    D: float | None  # [m] gap
    time_headway: float | None  # [s]
    h: float | None  # [m] D - tau_d * ego_v
    z: float | None  # [1/m] barrier state
    beta: float | None  # [1/m] barrier value
    u: float  # [N/s] control u = dF/dt, disturbance included
    F_cmd: float  # [N] commanded force
    a_cmd: float  # [m/s²] commanded acceleration
    saturated: bool
    d_actuator: float  # [N/s]
    d_sensor_D: float  # [m]
    d_sensor_v: float  # [m/s]


@dataclass(frozen=True)
class Field:
    """One message field: JSON type (``number``, ``boolean``, ``string``, ``object``, ``array``).

    ``source`` is the :class:`StepRecord` field it is written from (empty: the
    field of the same name); fields of ``/events`` and ``/traffic`` have none.
    ``items``: the JSON type of an array's elements. ``summary``: the run keeps it as
    it goes (:class:`~bas_acc.log.columns.StepColumns`), because
    :func:`~bas_acc.analysis.summarize` reads it; the recorder's generated step code
    hands the columns the record, so a summary field costs nothing more to declare.
    """

    name: str
    type: str
    unit: str = ""
    description: str = ""
    nullable: bool = False
    source: str = ""
    items: str = ""
    summary: bool = False


@dataclass(frozen=True)
class Topic:
    """A JSON topic: its name, schema name, what it holds, and its fields in message order.

    ``per_step``: written from every :class:`StepRecord` (``/events`` is not:
    :meth:`Recorder.event` writes it); ``encoding``: ``protobuf`` or ``json``
    (the message encoding, the schema's being ``protobuf`` or
    ``jsonschema``); ``only_if``: the record field that must
    not be None for the step's message to be written; ``usual``: the values
    (after ``t``) most steps carry, which the recorder writes from pre-encoded
    bytes (a speed trick: about 1.5 k instructions a step for ``/disturbance``).
    """

    name: str
    schema_name: str
    description: str
    fields: tuple[Field, ...]
    per_step: bool = True
    encoding: str = "protobuf"
    only_if: str | None = None
    usual: tuple[float | None, ...] | None = None

    def __post_init__(self) -> None:
        if self.encoding not in ("protobuf", "json"):
            raise ValueError(f"topic {self.name}: encoding must be protobuf or json")
        if self.encoding == "protobuf" and len(self.fields) > 15:
            raise ValueError(f"topic {self.name}: a one-byte protobuf tag holds 15 fields")
        if not self.per_step:
            return
        for name in (*self.sources, self.only_if):
            if name is not None and name not in StepRecord._fields:
                raise ValueError(f"topic {self.name}: StepRecord has no field {name!r}")
        if self.sources[0] != "t":
            first = self.sources[0]
            raise ValueError(f"topic {self.name}: the first field must be t, got {first!r}")
        if self.usual is not None and len(self.usual) != len(self.fields) - 1:
            raise ValueError(f"topic {self.name}: usual must give a value for each field after t")

    @property
    def sources(self) -> tuple[str, ...]:
        """The :class:`StepRecord` field each field is written from, in message order."""
        return tuple(f.source or f.name for f in self.fields)


def step_fields(*names: str) -> Callable[[Sequence[object]], object]:
    """A getter of the named :class:`StepRecord` fields, for a record or a plain tuple in its order.

    As :func:`operator.itemgetter`: one name gives the value, several a tuple.
    For code that reads the loop's records (the recorder's ``/scene``, test
    recorders) without building a :class:`StepRecord` each step.
    """
    for name in names:
        if name not in StepRecord._fields:
            raise ValueError(f"StepRecord has no field {name!r}; fields: {StepRecord._fields}")
    return operator.itemgetter(*(StepRecord._fields.index(name) for name in names))


_T = Field("t", "number", "s", "simulation time")
_TS = Field("t", "number", "s", "simulation time", summary=True)  # t of a topic the summary reads


def _num(
    name: str,
    unit: str,
    description: str,
    nullable: bool = False,
    source: str = "",
    summary: bool = False,
) -> Field:
    return Field(name, "number", unit, description, nullable, source, summary=summary)


TOPICS: Mapping[str, Topic] = MappingProxyType(
    {
        t.name: t
        for t in (
            Topic(
                "/ego/state",
                "bas_acc.EgoState",
                "Follower (ego) state",
                (
                    _TS,
                    _num("x", "m", "front bumper position along the road", source="ego_x"),
                    _num("v", "m/s", "speed", source="ego_v", summary=True),
                    _num("a", "m/s^2", "acceleration", source="ego_a", summary=True),
                    _num("F", "N", "wheel force", source="ego_F"),
                ),
            ),
            Topic(
                "/lead/state",
                "bas_acc.LeadState",
                "Vehicle directly ahead of the follower; written only while one exists",
                (
                    _TS,
                    Field("id", "string", "", "simulator id of the lead vehicle", source="lead_id"),
                    _num(
                        "x", "m", "rear bumper position along the follower's road", True, "lead_x"
                    ),
                    _num("v", "m/s", "speed", True, "lead_v", summary=True),
                    _num("a", "m/s^2", "acceleration", True, "lead_a"),
                ),
                only_if="lead_id",
            ),
            Topic(
                "/acc/gap",
                "bas_acc.Gap",
                "Gap as the simulator measures it; written only while a lead exists",
                (
                    _TS,
                    _num("D", "m", "bumper-to-bumper gap", True, summary=True),
                    _num("time_headway", "s", "D / v of the follower", True),
                    _num("h", "m", "safety function h = D - tau_d * v", True),
                ),
                only_if="D",
            ),
            Topic(
                "/acc/bas",
                "bas_acc.BarrierState",
                "Barrier state and barrier value (null for controllers without a barrier)",
                (
                    _TS,
                    _num("z", "1/m", "barrier state", True, summary=True),
                    _num("beta", "1/m", "barrier function beta = 1/h", True),
                ),
                usual=(None, None),
            ),
            Topic(
                "/acc/control",
                "bas_acc.Control",
                "Controller output",
                (
                    _T,
                    _num("u", "N/s", "control u = dF/dt", True),
                    _num("F", "N", "commanded wheel force", True, "F_cmd"),
                    _num("a_cmd", "m/s^2", "commanded acceleration", True),
                    Field("saturated", "boolean", "", "the command hit an actuator limit"),
                ),
            ),
            Topic(
                "/disturbance",
                "bas_acc.Disturbance",
                "Injected disturbances (0 when none)",
                (
                    _T,
                    _num("actuator", "N/s", "added to u", True, "d_actuator"),
                    _num("sensor_D", "m", "added to the measured gap", True, "d_sensor_D"),
                    _num("sensor_v", "m/s", "added to the measured speed", True, "d_sensor_v"),
                ),
                usual=(0.0, 0.0, 0.0),
            ),
            Topic(
                "/events",
                "bas_acc.Event",
                "Discrete events: " + ", ".join(sorted(EVENT_KINDS)),
                (
                    _T,
                    Field("kind", "string", "", "one of " + ", ".join(sorted(EVENT_KINDS))),
                    Field("detail", "object", "", "kind-specific details"),
                ),
                per_step=False,
                encoding="json",
            ),
            Topic(
                TRAFFIC_TOPIC,
                "bas_acc.Traffic",
                f"Every vehicle in the network, controlled or not, at {TRAFFIC_HZ:g} Hz "
                "(worlds that report their traffic)",
                (
                    _T,
                    Field("ids", "array", "", "simulator id of each vehicle", items="string"),
                    Field("v", "array", "m/s", "speed, in the order of ids", items="number"),
                ),
                per_step=False,
                encoding="json",
            ),
        )
    }
)


def json_schema(topic: Topic) -> bytes:
    """Return the JSON Schema (draft 2020-12) of ``topic`` as UTF-8 bytes."""
    properties: dict[str, dict[str, object]] = {}
    for f in topic.fields:
        prop: dict[str, object] = {"type": [f.type, "null"] if f.nullable else f.type}
        text = f.description + (f" [{f.unit}]" if f.unit else "")
        if text:
            prop["description"] = text
        if f.items:
            prop["items"] = {"type": f.items}
        properties[f.name] = prop
    schema = {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": topic.schema_name,
        "description": topic.description,
        "type": "object",
        "properties": properties,
        "required": [f.name for f in topic.fields],
    }
    return orjson.dumps(schema)


_PROTO_TYPES = {
    "number": descriptor_pb2.FieldDescriptorProto.TYPE_DOUBLE,
    "boolean": descriptor_pb2.FieldDescriptorProto.TYPE_BOOL,
    "string": descriptor_pb2.FieldDescriptorProto.TYPE_STRING,
}


def proto_schema(topic: Topic) -> bytes:
    """Return the protobuf schema of ``topic``: a serialized ``FileDescriptorSet``.

    proto2, so every field has presence (left out: null, as in JSON); field
    numbers follow the table; each field's description and unit is its comment.
    """
    package, _, name = topic.schema_name.rpartition(".")
    file = descriptor_pb2.FileDescriptorProto(
        name=topic.schema_name.replace(".", "/") + ".proto", package=package, syntax="proto2"
    )
    message = file.message_type.add(name=name)
    optional = descriptor_pb2.FieldDescriptorProto.LABEL_OPTIONAL
    comment = file.source_code_info.location.add(path=[4, 0])
    comment.leading_comments = f" {topic.description}\n"
    for number, f in enumerate(topic.fields, 1):
        if f.type not in _PROTO_TYPES:
            raise ValueError(f"topic {topic.name}: field {f.name} of type {f.type} is not protobuf")
        message.field.add(name=f.name, number=number, type=_PROTO_TYPES[f.type], label=optional)
        text = f.description + (f" [{f.unit}]" if f.unit else "")
        if text:
            location = file.source_code_info.location.add(path=[4, 0, 2, number - 1])
            location.leading_comments = f" {text}\n"
    return descriptor_pb2.FileDescriptorSet(file=[file]).SerializeToString()


class WireLayout(NamedTuple):
    """Where each field of a bas_acc protobuf message sits, all fields written.

    The recorder writes the numbers and booleans first, in table order (tag byte,
    then 8 little-endian bytes or one 0/1 byte), then the strings (tag, length,
    UTF-8), so every message of a topic has its fixed part at the same offsets
    and a reader can decode a whole topic with numpy strides. ``fixed``: (field,
    tag, offset of the value) in message order; ``struct``: the fixed part's
    :mod:`struct` format (tag and value alternating); ``strings``: (field, tag).
    """

    fixed: tuple[tuple[Field, int, int], ...]
    struct: str
    size: int
    strings: tuple[tuple[Field, int], ...]


def wire_layout(topic: Topic, numbers: Mapping[str, int] | None = None) -> WireLayout:
    """The :class:`WireLayout` of ``topic``'s messages (``numbers``: field numbers by name)."""
    numbers = numbers or {f.name: k for k, f in enumerate(topic.fields, 1)}
    fixed, strings, fmt, offset = [], [], "<", 0
    for f in topic.fields:
        if f.type == "number":
            fixed.append((f, numbers[f.name] << 3 | 1, offset + 1))  # wire type 1: 64-bit
            fmt, offset = fmt + "Bd", offset + 9
        elif f.type == "boolean":
            fixed.append((f, numbers[f.name] << 3, offset + 1))  # wire type 0: varint
            fmt, offset = fmt + "B?", offset + 2
        else:
            strings.append((f, numbers[f.name] << 3 | 2))  # wire type 2: length-delimited
    return WireLayout(tuple(fixed), fmt, offset, tuple(strings))
