"""Recorder.record writes, per step, exactly the messages the topics table defines.

The recorder's ``record`` is generated from ``TOPICS`` (each field names the
``StepRecord`` field it is written from). The reference here is independent of
that code: each message built by the protobuf library from the schema in the
file, every field set from the table (None as NaN), and serialized by it; the
file is read back with the ``mcap`` library, not our reader. A topic without a
string field must match byte for byte (the protobuf library writes fields in
number order, as the recorder does); ``/lead/state``, whose id the recorder
writes last, field for field.
"""

from __future__ import annotations

import math
import re
from collections import defaultdict

import pytest
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

from bas_acc.log.recorder import Recorder
from bas_acc.log.topics import TOPICS, Field, StepRecord, Topic, step_fields, wire_layout

DT = 0.01
IDS = ["lead", "a},{b", 'q"uo}te', "ünï,code", "lead"]


def steps(n: int = 60) -> list[StepRecord]:
    """Odd lead ids, steps without a lead or a gap or a barrier state, disturbances, NaN, inf."""
    out = []
    for i in range(n):
        t = i * DT
        D, v = 150.0 - 8.0 * t, 18.0 - 0.5 * t
        s = StepRecord(
            t, 18.0 * t, v, -0.5, 950.0 + t, IDS[(i // 6) % len(IDS)], 150.0 + 10.0 * t, 10.0,
            0.1 * math.cos(t), D, D / v, D - 1.8 * v, 1.0 / (D - 1.8 * v) - 1.0 / 39.6,
            1.0 / (D - 1.8 * v), -1234.5 * math.sin(2.0 * t), 1.0e3 + t, -0.5, i % 7 == 0,
            0.0, 0.0, 0.0,
        )  # fmt: skip
        if i % 17 == 5:  # no lead and no gap
            s = s._replace(lead_id=None, lead_x=None, lead_v=None, lead_a=None, D=None,
                           time_headway=None, h=None)  # fmt: skip
        if i % 13 == 7:  # a gap without a lead id, and no barrier state
            s = s._replace(lead_id=None, z=None, beta=None)
        if i % 11 == 3:  # a disturbance and NaN / inf values
            s = s._replace(d_actuator=0.5, d_sensor_v=-0.01, z=float("nan"), beta=float("inf"))
        out.append(s)
    return out


def message_classes(path) -> dict[str, type]:
    """Each per-step topic's message class, by the protobuf library from the file's schema."""
    out = {}
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            if channel.topic in TOPICS and channel.topic not in out:
                out[channel.topic] = type(DecoderFactory().decoder_for("protobuf", schema)(
                    message.data
                ))  # fmt: skip
    return out


def expected_message(cls: type, topic, s: StepRecord) -> object:
    """``topic``'s message of step ``s``, every field set from the table (None: NaN)."""
    values = {}
    for f in topic.fields:
        value = getattr(s, f.source or f.name)
        values[f.name] = math.nan if value is None and f.type == "number" else value
    return cls(**values)


def messages(path) -> dict[str, list[tuple[int, bytes]]]:
    out = defaultdict(list)
    with open(path, "rb") as f:
        for _, channel, message in make_reader(f).iter_messages(log_time_order=False):
            out[channel.topic].append((message.log_time, message.data))
    return out


@pytest.mark.parametrize("form", ["record", "plain tuple", "record_step"])
def test_recorder_writes_each_message_as_the_table_defines_it(tmp_path, form):
    records = steps()
    path = tmp_path / "r.mcap"
    with Recorder(path, {"tau_d": 1.8}) as rec:
        for s in records:
            if form == "record":
                rec.record(s)
            elif form == "plain tuple":  # what the co-simulation loop passes
                rec.record(tuple(s))
            else:
                rec.record_step(**s._asdict())
    got = messages(path)
    classes = message_classes(path)
    per_step = {n for n, t in TOPICS.items() if t.per_step}
    assert set(got) - {"/scene", "/events"} == per_step == set(classes)
    for name in sorted(per_step):
        topic = TOPICS[name]
        written = [s for s in records if not (topic.only_if and getattr(s, topic.only_if) is None)]
        assert [ns for ns, _ in got[name]] == [round(s.t * 1e9) for s in written], name
        layout = wire_layout(topic)
        for (_, data), s in zip(got[name], written, strict=True):
            expected = expected_message(classes[name], topic, s)
            if not layout.strings:
                assert data == expected.SerializeToString(), (name, s.t)
            else:
                parsed = classes[name].FromString(data)
                for f in topic.fields:
                    a, b = getattr(parsed, f.name), getattr(expected, f.name)
                    assert a == b or (a != a and b != b), (name, f.name, s.t)
                id_bytes = len(s.lead_id.encode())
                assert len(data) == layout.size + 2 + id_bytes  # the layout the reader expects
    assert len(got["/acc/gap"]) == len(records) - len(range(5, 60, 17))
    assert {len(data) for _, data in got["/acc/bas"]} == {wire_layout(TOPICS["/acc/bas"]).size}
    # both ways of writing /disturbance and /acc/bas (pre-encoded usual values, or encoded):
    # both happened, and both matched the protobuf library above
    zeros = {records[i].d_actuator == 0.0 for i in range(len(records))}
    nulls = {records[i].z is None for i in range(len(records))}
    assert zeros == nulls == {True, False}


def test_every_step_record_field_is_written_by_a_topic():
    used = {s for t in TOPICS.values() if t.per_step for s in (*t.sources, t.only_if) if s}
    assert used == set(StepRecord._fields)


def test_a_topic_naming_an_unknown_record_field_is_refused():
    t = Field("t", "number", "s")
    with pytest.raises(ValueError, match=re.escape("topic /x: StepRecord has no field 'speed'")):
        Topic("/x", "X", "x", (t, Field("v", "number", "m/s", source="speed")))
    with pytest.raises(ValueError, match=re.escape("topic /x: StepRecord has no field 'lead'")):
        Topic("/x", "X", "x", (t,), only_if="lead")
    with pytest.raises(ValueError, match=re.escape("topic /x: the first field must be t")):
        Topic("/x", "X", "x", (Field("h", "number", "m"), t))
    with pytest.raises(ValueError, match=re.escape("topic /x: usual must give a value for each")):
        Topic("/x", "X", "x", (t, Field("h", "number", "m")), usual=(0.0, 0.0))
    Topic("/x", "X", "x", (Field("kind", "string"),), per_step=False)  # not from a record


def test_step_fields_reads_a_record_and_a_plain_tuple_alike():
    s = steps(1)[0]
    h_z = step_fields("h", "z")
    assert h_z(s) == h_z(tuple(s)) == (s.h, s.z)
    assert step_fields("lead_id")(tuple(s)) == "lead"
    with pytest.raises(ValueError, match=re.escape("StepRecord has no field 'gap'")):
        step_fields("h", "gap")


def test_an_omitted_topic_has_no_channel_and_the_others_are_unchanged(tmp_path):
    records = steps()
    full, short = tmp_path / "full.mcap", tmp_path / "short.mcap"
    for path, omit in ((full, ()), (short, ("/disturbance",))):
        with Recorder(path, {"tau_d": 1.8}, omit=omit) as rec:
            for s in records:
                rec.record(s)
    a, b = messages(full), messages(short)
    assert "/disturbance" in a and "/disturbance" not in b
    with open(short, "rb") as f:
        summary = make_reader(f).get_summary()
    assert "/disturbance" not in {c.topic for c in summary.channels.values()}
    a.pop("/disturbance")
    assert a == b  # every other message, byte for byte


@pytest.mark.parametrize("omit", [("/events",), ("/ego/state", "/nope")])
def test_omit_names_only_per_step_topics(tmp_path, omit):
    from bas_acc.errors import ConfigError

    with pytest.raises(ConfigError, match=re.escape("omit names per-step topics (/ego/state")):
        Recorder(tmp_path / "x.mcap", {"tau_d": 1.8}, omit=omit)
    assert not (tmp_path / "x.mcap").exists()
