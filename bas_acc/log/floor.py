"""The writer floor: what logging a run costs with no recorder around the MCAP library.

:func:`write_floor` writes the recorder's messages (six JSON messages per step
plus ``/scene`` at 10 Hz), encoded before the clock starts, straight through
the same foxglove-sdk writer, options and flush policy the :class:`Recorder`
uses. The recorder's cost is judged against it (``bench/loop_writer.py``).
"""

from __future__ import annotations

import inspect
import math
import os
import time
from collections.abc import Iterator
from pathlib import Path

import foxglove
import orjson
from foxglove.messages import SceneUpdate

from bas_acc.log.recorder import DEFAULT_TAU_D, FLUSH_INTERVAL_NS, Recorder, open_writer
from bas_acc.log.scene import encode_scene
from bas_acc.log.topics import SCENE_TOPIC, TOPICS, json_schema

__all__ = ["synthetic_steps", "write_floor", "write_recorder", "step_messages"]

DT = 0.01  # [s]
_PREBUILT_STEPS = 2000  # distinct steps encoded ahead; longer runs cycle through them


def synthetic_steps(n_steps: int, dt: float = DT) -> Iterator[dict[str, object]]:
    """Yield ``record_step`` keyword arguments of a smooth car-following run (with ``t``)."""
    tau = DEFAULT_TAU_D
    for i in range(n_steps):
        t = i * dt
        v_l = 10.0 + 2.0 * math.sin(0.1 * t)
        x_l = 150.0 + 10.0 * t - 20.0 * math.cos(0.1 * t) + 20.0
        v_f = 18.0 - 6.0 * (1.0 - math.exp(-0.05 * t))
        x_f = 12.0 * t + 120.0 * (1.0 - math.exp(-0.05 * t))
        D = x_l - x_f
        h = D - tau * v_f
        yield {
            "t": t,
            "ego_x": x_f,
            "ego_v": v_f,
            "ego_a": -0.3 * math.exp(-0.05 * t),
            "ego_F": 1650.0 * -0.3 * math.exp(-0.05 * t) + 0.1 + 5.0 * v_f + 0.25 * v_f * v_f,
            "lead_id": "lead",
            "lead_x": x_l,
            "lead_v": v_l,
            "lead_a": 0.2 * math.cos(0.1 * t),
            "D": D,
            "time_headway": D / v_f,
            "h": h,
            "z": 1.0 / h - 1.0 / 39.6,
            "beta": 1.0 / h,
            "u": -12.5 * math.sin(t),
            "F_cmd": 950.0 + 3.0 * math.cos(t),
            "a_cmd": -0.3 * math.exp(-0.05 * t),
            "saturated": False,
            "d_actuator": 0.0,
            "d_sensor_D": 0.0,
            "d_sensor_v": 0.0,
        }


def step_messages(s: dict[str, object]) -> list[tuple[str, bytes]]:
    """The six JSON messages of one step as the recorder writes them (topic, bytes)."""
    t = s["t"]
    bodies = {
        "/ego/state": {"t": t, "x": s["ego_x"], "v": s["ego_v"], "a": s["ego_a"], "F": s["ego_F"]},
        "/lead/state": {
            "t": t, "id": s["lead_id"], "x": s["lead_x"], "v": s["lead_v"], "a": s["lead_a"]
        },
        "/acc/gap": {"t": t, "D": s["D"], "time_headway": s["time_headway"], "h": s["h"]},
        "/acc/bas": {"t": t, "z": s["z"], "beta": s["beta"]},
        "/acc/control": {
            "t": t, "u": s["u"], "F": s["F_cmd"], "a_cmd": s["a_cmd"], "saturated": s["saturated"]
        },
        "/disturbance": {
            "t": t, "actuator": s["d_actuator"], "sensor_D": s["d_sensor_D"],
            "sensor_v": s["d_sensor_v"],
        },
    }  # fmt: skip
    return [(topic, orjson.dumps(body)) for topic, body in bodies.items()]


def write_floor(
    path: str | os.PathLike[str], n_steps: int, dt: float = DT, compression: str = "zstd"
) -> float:
    """Write ``n_steps`` pre-encoded steps straight through the writer; return µs per step.

    The clock covers opening the file, every message, the once-a-second
    flushes and closing, exactly as the recorder's run would.
    """
    steps = list(synthetic_steps(min(n_steps, _PREBUILT_STEPS), dt))
    pre = [[m for _, m in step_messages(s)] for s in steps]
    ns_of = [round(i * dt * 1e9) for i in range(n_steps)]
    scene_every = round(0.1 / dt)
    scenes = [
        encode_scene(ns_of[i], s["ego_x"], s["ego_v"], s["lead_x"], s["h"], DEFAULT_TAU_D)  # type: ignore[arg-type]
        for i, s in enumerate(steps)
    ]
    context = foxglove.Context()
    t0 = time.perf_counter()
    writer = open_writer(Path(path), context, compression)
    logs = []
    for name, topic in TOPICS.items():
        schema = foxglove.Schema(
            name=topic.schema_name, encoding="jsonschema", data=json_schema(topic)
        )
        logs.append(
            foxglove.Channel(name, schema=schema, message_encoding="json", context=context).base.log
        )
    scene_log = foxglove.Channel(
        SCENE_TOPIC, schema=SceneUpdate.get_schema(), message_encoding="protobuf", context=context
    ).base.log
    ego, lead, gap, bas, control, disturbance = logs[:6]
    n_pre = len(pre)
    next_flush = FLUSH_INTERVAL_NS
    for i in range(n_steps):
        m = pre[i % n_pre]
        ns = ns_of[i]
        ego(m[0], ns)
        lead(m[1], ns)
        gap(m[2], ns)
        bas(m[3], ns)
        control(m[4], ns)
        disturbance(m[5], ns)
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

    Steps go through :meth:`Recorder.record`, the positional form the
    co-simulation loop calls (``record_step``'s keywords cost ~0.7 µs more).
    """
    steps = list(synthetic_steps(min(n_steps, _PREBUILT_STEPS), dt))
    times = [i * dt for i in range(n_steps)]
    n_pre = len(steps)
    order = list(inspect.signature(Recorder.record).parameters)[2:]  # after self, t
    rows = [tuple(s[k] for k in order) for s in steps]
    t0 = time.perf_counter()
    with Recorder(path, {"dt": dt, "tau_d": DEFAULT_TAU_D}, compression=compression) as rec:
        record = rec.record
        for i in range(n_steps):
            record(times[i], *rows[i % n_pre])  # type: ignore[arg-type]
    return (time.perf_counter() - t0) / n_steps * 1e6
