"""The writer floor: what logging a run costs with no recorder around the MCAP library.

:func:`write_floor` writes the recorder's messages (one protobuf message per
per-step topic of ``TOPICS``, plus ``/scene`` at 10 Hz), encoded before the
clock starts, straight through the same foxglove-sdk writer, options and flush
policy the :class:`Recorder` uses. The recorder's cost is judged against it
(``bench/loop_writer.py``, ``bench/loop.py``), which is fair only if both
write the same bytes: :func:`check_same_messages` makes sure before they time
anything. Benchmark code, not part of the package: the benches import it as
``floor`` (their folder is ``sys.path[0]``).
"""

from __future__ import annotations

import math
import os
import struct
import sys
import time
from collections import defaultdict
from collections.abc import Iterator
from pathlib import Path

import foxglove
from foxglove.messages import SceneUpdate
from mcap.reader import make_reader

from bas_acc.log.recorder import DEFAULT_TAU_D, FLUSH_INTERVAL_NS, Recorder, open_writer
from bas_acc.log.scene import encode_scene
from bas_acc.log.topics import SCENE_TOPIC, TOPICS, StepRecord, proto_schema, wire_layout

__all__ = [
    "synthetic_steps",
    "step_messages",
    "write_floor",
    "write_recorder",
    "check_same_messages",
]

DT = 0.01  # [s]
PREBUILT_STEPS = 2000  # distinct steps encoded ahead; longer runs cycle through them


def synthetic_steps(n_steps: int, dt: float = DT) -> Iterator[StepRecord]:
    """Yield the step records of a smooth car-following run."""
    tau = DEFAULT_TAU_D
    for i in range(n_steps):
        t = i * dt
        v_l = 10.0 + 2.0 * math.sin(0.1 * t)
        x_l = 150.0 + 10.0 * t - 20.0 * math.cos(0.1 * t) + 20.0
        v_f = 18.0 - 6.0 * (1.0 - math.exp(-0.05 * t))
        x_f = 12.0 * t + 120.0 * (1.0 - math.exp(-0.05 * t))
        D = x_l - x_f
        h = D - tau * v_f
        yield StepRecord(
            t=t,
            ego_x=x_f,
            ego_v=v_f,
            ego_a=-0.3 * math.exp(-0.05 * t),
            ego_F=1650.0 * -0.3 * math.exp(-0.05 * t) + 0.1 + 5.0 * v_f + 0.25 * v_f * v_f,
            lead_id="lead",
            lead_x=x_l,
            lead_v=v_l,
            lead_a=0.2 * math.cos(0.1 * t),
            D=D,
            time_headway=D / v_f,
            h=h,
            z=1.0 / h - 1.0 / 39.6,
            beta=1.0 / h,
            u=-12.5 * math.sin(t),
            F_cmd=950.0 + 3.0 * math.cos(t),
            a_cmd=-0.3 * math.exp(-0.05 * t),
            saturated=False,
            d_actuator=0.0,
            d_sensor_D=0.0,
            d_sensor_v=0.0,
        )


def _field(tag: int, kind: str, value: object) -> bytes:
    """One protobuf field as the contract writes it (None: NaN)."""
    if kind == "string":
        data = str(value).encode()
        assert len(data) < 0x80, "the floor's ids are short"
        return bytes((tag, len(data))) + data
    if kind == "boolean":
        return struct.pack("<B?", tag, bool(value))
    return struct.pack("<Bd", tag, math.nan if value is None else value)


def step_messages(s: StepRecord) -> list[tuple[str, bytes]]:
    """The protobuf messages of one step as the topics table defines them (topic, bytes).

    Each message field by field, straight from ``TOPICS`` (field names,
    ``source``, ``only_if``) and :func:`~bas_acc.log.topics.wire_layout` (the
    fields' order and tags): the reference the recorder's generated code is
    checked against.
    """
    out = []
    for name, topic in TOPICS.items():
        if not topic.per_step or (topic.only_if and getattr(s, topic.only_if) is None):
            continue
        source = dict(zip((f.name for f in topic.fields), topic.sources, strict=True))
        layout = wire_layout(topic)
        fields = [(f, tag) for f, tag, _ in layout.fixed] + list(layout.strings)
        body = b"".join(_field(tag, f.type, getattr(s, source[f.name])) for f, tag in fields)
        out.append((name, body))
    return out


def write_floor(
    path: str | os.PathLike[str], n_steps: int, dt: float = DT, compression: str = "zstd"
) -> float:
    """Write ``n_steps`` pre-encoded steps straight through the writer; return µs per step.

    The clock covers opening the file, every message, the once-a-second
    flushes and closing, exactly as the recorder's run would.
    """
    steps = list(synthetic_steps(min(n_steps, PREBUILT_STEPS), dt))
    encoded = [step_messages(s) for s in steps]
    ns_of = [round(i * dt * 1e9) for i in range(n_steps)]
    scene_every = round(0.1 / dt)
    scenes = [
        encode_scene(ns_of[i], s.ego_x, s.ego_v, s.lead_x, s.h, DEFAULT_TAU_D)
        for i, s in enumerate(steps)
    ]
    context = foxglove.Context()
    t0 = time.perf_counter()
    writer = open_writer(Path(path), context, compression)
    logs = {}
    for name, topic in TOPICS.items():
        if not topic.per_step:
            continue
        schema = foxglove.Schema(
            name=topic.schema_name, encoding="protobuf", data=proto_schema(topic)
        )
        channel = foxglove.Channel(
            name, schema=schema, message_encoding="protobuf", context=context
        )
        logs[name] = channel.base.log
    scene_log = foxglove.Channel(
        SCENE_TOPIC, schema=SceneUpdate.get_schema(), message_encoding="protobuf", context=context
    ).base.log
    pre = [[(logs[name], data) for name, data in messages] for messages in encoded]
    n_pre = len(pre)
    next_flush = FLUSH_INTERVAL_NS
    for i in range(n_steps):
        ns = ns_of[i]
        for log, data in pre[i % n_pre]:
            log(data, ns)
        if i % scene_every == 0:
            scene_log(scenes[i % n_pre], ns)
        if ns >= next_flush:
            writer.flush()
            next_flush += FLUSH_INTERVAL_NS
    writer.close()
    return (time.perf_counter() - t0) / n_steps * 1e6


def write_recorder(
    path: str | os.PathLike[str], n_steps: int, dt: float = DT, compression: str = "zstd"
) -> float:
    """Write the same ``n_steps`` through the :class:`Recorder`; return µs per step.

    Steps go through :meth:`Recorder.record` as the co-simulation loop calls
    it: one plain tuple in :class:`StepRecord` order per step, its time ``i·dt``.
    """
    steps = list(synthetic_steps(min(n_steps, PREBUILT_STEPS), dt))
    times = [i * dt for i in range(n_steps)]
    n_pre = len(steps)
    rows = [tuple(s)[1:] for s in steps]
    t0 = time.perf_counter()
    with Recorder(path, {"dt": dt, "tau_d": DEFAULT_TAU_D}, compression=compression) as rec:
        record = rec.record
        for i in range(n_steps):
            record((times[i], *rows[i % n_pre]))
    return (time.perf_counter() - t0) / n_steps * 1e6


def _messages(path: Path) -> dict[str, list[tuple[int, bytes]]]:
    """(log time, data) per topic, read back with the ``mcap`` library (not our reader)."""
    out: dict[str, list[tuple[int, bytes]]] = defaultdict(list)
    with open(path, "rb") as f:
        for _, channel, message in make_reader(f).iter_messages(log_time_order=False):
            out[channel.topic].append((message.log_time, message.data))
    return out


def check_same_messages(folder: Path, n_steps: int = PREBUILT_STEPS + 500) -> None:
    """Exit with one line unless floor and recorder write the same messages (benches call it).

    Byte for byte over the first cycle of pre-built steps, the same log
    times after it (the floor cycles its steps; the recorder's own ``/events``
    aside). ``n_steps`` beyond the cycle covers the cycling too.
    """
    write_floor(folder / "check-floor.mcap", n_steps)
    write_recorder(folder / "check-recorder.mcap", n_steps)
    floor = _messages(folder / "check-floor.mcap")
    recorder = _messages(folder / "check-recorder.mcap")
    recorder.pop("/events", None)
    cycle_ns = round(PREBUILT_STEPS * DT * 1e9)  # the floor repeats its messages after this
    problems = (
        [] if set(floor) == set(recorder) else [f"topics {sorted(floor)}, {sorted(recorder)}"]
    )
    for topic in sorted(set(floor) & set(recorder)):
        first_floor = [m for m in floor[topic] if m[0] < cycle_ns]
        first_recorder = [m for m in recorder[topic] if m[0] < cycle_ns]
        times_differ = [ns for ns, _ in floor[topic]] != [ns for ns, _ in recorder[topic]]
        if not first_floor or first_floor != first_recorder or times_differ:
            problems.append(topic)
    if problems:
        sys.exit(f"error: the floor does not write the recorder's messages: {', '.join(problems)}")
