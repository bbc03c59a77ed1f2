"""Recorded files are valid MCAP for the official mcap reader, with schemas Foxglove can plot."""

import json
import math

import pytest
from google.protobuf.descriptor import FieldDescriptor
from mcap.reader import make_reader
from mcap.stream_reader import StreamReader
from mcap_protobuf.decoder import DecoderFactory

from bas_acc.log import SCENE_TOPIC, TOPICS, Recorder

N = 250

JSON_TYPES = {"number": (int, float), "boolean": (bool,), "string": (str,), "object": (dict,),
              "array": (list,)}  # fmt: skip


@pytest.fixture(scope="module")
def path(tmp_path_factory):
    p = tmp_path_factory.mktemp("valid") / "run.mcap"
    attachment = p.with_name("scenario.rou.xml")
    attachment.write_text("<routes/>")
    with Recorder(p, {"tau_d": 1.8}, attachments=[attachment]) as rec:
        for i in range(N):
            t = i * 0.01
            rec.record_step(
                t,
                ego_x=18.0 * t, ego_v=18.0, ego_a=0.0, ego_F=200.0,
                lead_id="lead" if i < 200 else None,
                lead_x=150.0 + 10 * t, lead_v=10.0, lead_a=0.0,
                D=150.0 - 8 * t, time_headway=(150.0 - 8 * t) / 18.0, h=150.0 - 8 * t - 32.4,
                z=None if i % 2 else 0.01, beta=0.02,
                u=0.0, F_cmd=200.0, a_cmd=0.0, saturated=bool(i % 3),
                d_actuator=0.0, d_sensor_D=math.nan, d_sensor_v=0.0,
            )  # fmt: skip
            if i % 10 == 0:  # /traffic at 10 Hz: every vehicle's id and speed
                rec.traffic(t, ("lead", "ego")[i >= 200 :], (10.0, 18.0)[i >= 200 :])
        rec.event(1.0, "lead_changed", {"from": "lead", "to": None})
    return p


def test_official_reader_with_summary_and_crcs(path):
    with path.open("rb") as f:
        reader = make_reader(f, validate_crcs=True)
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None
        messages = list(reader.iter_messages())
        assert summary.statistics.message_count == len(messages)
        assert len(summary.chunk_indexes) >= 1
        assert {c.topic for c in summary.channels.values()} == set(TOPICS) | {SCENE_TOPIC}
        assert [m.name for m in reader.iter_metadata()] == ["run"]
        assert [a.name for a in reader.iter_attachments()] == ["scenario.rou.xml"]
    times = [m.log_time for _, _, m in messages]
    assert times == sorted(times)


def test_data_section_crc_validates_in_a_full_stream_pass(path):
    with path.open("rb") as f:
        kinds = [type(r).__name__ for r in StreamReader(f, validate_crcs=True).records]
    assert kinds[0] == "Header" and kinds[-1] == "Footer" and "DataEnd" in kinds


def test_every_json_message_matches_its_json_schema(path):
    with path.open("rb") as f:
        seen = set()
        for schema, channel, message in make_reader(f).iter_messages():
            if channel.topic == SCENE_TOPIC or TOPICS[channel.topic].encoding != "json":
                continue  # protobuf: the next test
            assert channel.message_encoding == "json" and schema.encoding == "jsonschema"
            js = json.loads(schema.data)
            assert js["type"] == "object" and js["title"] == TOPICS[channel.topic].schema_name
            body = json.loads(message.data, parse_constant=_reject)
            assert list(body) == [f.name for f in TOPICS[channel.topic].fields]
            assert message.log_time == round(body["t"] * 1e9)
            for name, value in body.items():
                allowed = js["properties"][name]["type"]
                allowed = allowed if isinstance(allowed, list) else [allowed]
                ok = (value is None and "null" in allowed) or any(
                    isinstance(value, JSON_TYPES[a])
                    and not (a == "number" and isinstance(value, bool))
                    for a in allowed
                    if a != "null"
                )
                assert ok, (channel.topic, name, value, allowed)
                items = js["properties"][name].get("items")
                if items is not None:  # /traffic's arrays: of the declared element type
                    kind = JSON_TYPES[items["type"]]
                    assert all(isinstance(x, kind) and not isinstance(x, bool) for x in value)
            seen.add(channel.topic)
    assert seen == {name for name, topic in TOPICS.items() if topic.encoding == "json"}
    assert seen == {"/events", "/traffic"}  # the per-step topics are protobuf


PROTO_TYPES = {"number": FieldDescriptor.TYPE_DOUBLE, "boolean": FieldDescriptor.TYPE_BOOL,
               "string": FieldDescriptor.TYPE_STRING}  # fmt: skip


def test_every_protobuf_message_decodes_with_its_schema_and_has_every_field(path):
    """The protobuf library, from the schema in the file, reads every per-step message whole."""
    with path.open("rb") as f:
        seen: dict[str, int] = {}
        for schema, channel, message in make_reader(f).iter_messages():
            if channel.topic == SCENE_TOPIC or TOPICS[channel.topic].encoding == "json":
                continue
            topic = TOPICS[channel.topic]
            assert channel.message_encoding == "protobuf" and schema.encoding == "protobuf"
            assert schema.name == topic.schema_name
            decoded = DecoderFactory().decoder_for("protobuf", schema)(message.data)
            fields = decoded.DESCRIPTOR.fields
            assert [d.name for d in fields] == [f.name for f in topic.fields]
            assert [d.number for d in fields] == list(range(1, len(topic.fields) + 1))
            assert [d.type for d in fields] == [PROTO_TYPES[f.type] for f in topic.fields]
            # every field written (None is NaN, not left out), nothing beyond the schema
            missing = [d.name for d in fields if not decoded.HasField(d.name)]
            assert not missing, (channel.topic, message.log_time, missing)
            assert decoded.ByteSize() == len(message.data), channel.topic
            assert message.log_time == round(decoded.t * 1e9)
            for f in topic.fields:
                value = getattr(decoded, f.name)
                if f.type == "number" and not math.isfinite(value):
                    assert f.nullable, (channel.topic, f.name, value)  # None written as NaN
            if channel.topic == "/acc/bas":  # z=None on odd steps: NaN on the wire
                step = round(decoded.t / 0.01)
                assert math.isnan(decoded.z) is bool(step % 2) and decoded.beta == 0.02
            seen[channel.topic] = seen.get(channel.topic, 0) + 1
    # every step writes each per-step topic, /lead/state only while there is a lead id
    per_step = {name for name, topic in TOPICS.items() if topic.encoding == "protobuf"}
    assert seen == {name: 200 if name == "/lead/state" else N for name in per_step}


def _reject(name):
    raise AssertionError(f"non-standard JSON constant {name}")


def test_reader_accepts_files_from_other_writers(tmp_path):
    """A file from the pure-Python mcap writer, with a schemaless JSON channel, reads too."""
    from mcap.writer import Writer

    from bas_acc.log import read_log

    p = tmp_path / "other.mcap"
    with p.open("wb") as f:
        w = Writer(f)
        w.start()
        w.add_metadata("run", {"config": '{"dt": 0.1}'})
        cid = w.register_channel("/custom", "json", 0)
        for i in range(5):
            body = {"t": i * 0.1, "value": None if i == 2 else i, "ok": i % 2 == 0, "s": "x"}
            w.add_message(cid, round(i * 0.1 * 1e9), json.dumps(body).encode(), 0)
        w.finish()
    log = read_log(p)
    custom = log.topic("/custom")
    assert custom["value"].tolist()[:2] == [0.0, 1.0] and math.isnan(custom["value"][2])
    assert custom["ok"].tolist() == [True, False, True, False, True]
    assert list(custom["s"]) == ["x"] * 5
    assert log.run_config == {"dt": 0.1} and log.counts["/custom"] == 5 and not log.truncated
