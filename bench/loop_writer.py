"""Writer-floor benchmark: what logging one control step costs, side by side in one run.

(a) floor: the recorder's messages (6 JSON per step + /scene at 10 Hz), encoded
    before the clock starts, straight through foxglove-sdk's MCAP writer with the
    recorder's options and 1-s flushes (``bench/floor.py``: ``write_floor``);
(b) the same run through ``Recorder.record`` (encoding included; the loop's call);
(c) the same pre-encoded messages through the pure-Python ``mcap`` writer.

Runs are interleaved and repeated; the minimum is the least noisy figure on a
shared machine, the median is printed too. Usage::

    python bench/loop_writer.py [--steps 10000] [--repeats 11] [--compression zstd|lz4|none]
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time
from pathlib import Path

from floor import (  # bench/floor.py
    DT,
    check_same_messages,
    step_messages,
    synthetic_steps,
    write_floor,
    write_recorder,
)
from mcap.writer import CompressionType, Writer

from bas_acc.log.recorder import CHUNK_SIZE, DEFAULT_TAU_D, FLUSH_INTERVAL_NS
from bas_acc.log.scene import encode_scene
from bas_acc.log.topics import SCENE_TOPIC, TOPICS, proto_schema

__all__ = ["write_floor", "write_mcap_python", "main"]


def write_mcap_python(path: str | os.PathLike[str], n_steps: int, dt: float = DT) -> float:
    """Pre-encoded messages through the pure-Python ``mcap`` writer (zstd, same chunking)."""
    from foxglove.messages import SceneUpdate

    steps = list(synthetic_steps(min(n_steps, 2000), dt))
    encoded = [step_messages(s) for s in steps]
    ns_of = [round(i * dt * 1e9) for i in range(n_steps)]
    scenes = [
        encode_scene(ns_of[i], s.ego_x, s.ego_v, s.lead_x, s.h, DEFAULT_TAU_D)
        for i, s in enumerate(steps)
    ]
    scene_every = round(0.1 / dt)
    t0 = time.perf_counter()
    with open(path, "wb") as f:
        w = Writer(f, chunk_size=CHUNK_SIZE, compression=CompressionType.ZSTD)
        w.start(profile="", library="bench")
        ids = {}
        for name, topic in TOPICS.items():
            if topic.per_step:
                sid = w.register_schema(topic.schema_name, "protobuf", proto_schema(topic))
                ids[name] = w.register_channel(name, "protobuf", sid)
        s = SceneUpdate.get_schema()
        scene_id = w.register_channel(
            SCENE_TOPIC, "protobuf", w.register_schema(s.name, s.encoding, s.data)
        )
        add = w.add_message
        pre = [[(ids[name], data) for name, data in messages] for messages in encoded]
        n_pre = len(pre)
        next_flush = FLUSH_INTERVAL_NS
        for i in range(n_steps):
            ns = ns_of[i]
            for cid, data in pre[i % n_pre]:
                add(cid, ns, data, ns)
            if i % scene_every == 0:
                add(scene_id, ns, scenes[i % n_pre], ns)
            if ns >= next_flush:
                w.flush()
                next_flush += FLUSH_INTERVAL_NS
        w.finish()
    return (time.perf_counter() - t0) / n_steps * 1e6


def main() -> None:
    """Print µs/step for (a), (b), (c) and the ratio (b)/(a)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=10_000)
    parser.add_argument("--repeats", type=int, default=11)
    parser.add_argument("--compression", choices=["zstd", "lz4", "none"], default="zstd")
    args = parser.parse_args()
    runs: dict[str, list[float]] = {"floor": [], "recorder": [], "mcap_python": []}
    sizes: dict[str, int] = {}
    with tempfile.TemporaryDirectory() as tmp:
        check_same_messages(Path(tmp))  # else the floor is no yardstick
        for _ in range(args.repeats):
            for name, fn in (
                ("floor", write_floor),
                ("recorder", write_recorder),
            ):
                p = Path(tmp) / f"{name}.mcap"
                runs[name].append(fn(p, args.steps, compression=args.compression))
                sizes[name] = p.stat().st_size
            p = Path(tmp) / "mcap_python.mcap"
            runs["mcap_python"].append(write_mcap_python(p, args.steps))
            sizes["mcap_python"] = p.stat().st_size
    print(f"{args.steps} steps at dt={DT} s (6 JSON messages/step + /scene at 10 Hz), "
          f"{args.repeats} interleaved repeats, {args.compression} chunks; "
          "µs/step min (median), file size")  # fmt: skip
    labels = {
        "floor": "(a) floor: foxglove-sdk writer, pre-encoded",
        "recorder": "(b) Recorder.record",
        "mcap_python": "(c) pure-Python mcap writer, pre-encoded, zstd",
    }
    for name, label in labels.items():
        v = runs[name]
        size = sizes[name] / 1e6
        print(f"  {label:46s} {min(v):7.2f} ({statistics.median(v):6.2f})  {size:5.2f} MB")
    ratio_min = min(runs["recorder"]) / min(runs["floor"])
    ratio_med = statistics.median(runs["recorder"]) / statistics.median(runs["floor"])
    print(f"  ratio (b)/(a): {ratio_min:.2f} (median {ratio_med:.2f}); target <= 1.3")
    ratio_c = min(runs["mcap_python"]) / min(runs["floor"])
    print(f"  ratio (c)/(a): {ratio_c:.2f}")
    per_step = min(runs["recorder"])
    print(f"  logging alone allows {1e6 / per_step / 100:.0f}x real time at dt={DT} s")


if __name__ == "__main__":
    main()
