"""Log size: bytes per simulated second by compression level, chunk size and flush interval.

    python bench/logsize.py [--world sumo] [--scenario paper] [--duration 100] [--floor]

Writes the same run (same seed) once per setting through the real recorder and
foxglove-sdk writer, with the recorder's writer options and flush interval patched
for the run, and prints per setting: bytes per simulated second, the ratio to the
default (zstd level 1, 64 KiB chunks, flush every 1 s), the loop's µs per step, and
whether min h recomputed from the log read back equals the run's own (to 1e-9 m).
With ``--log-rate HZ`` every setting is also written decimated. Prints only.

Without message indexes (``emit_message_indexes=False``; they are optional in MCAP)
a log is about 1.6x smaller, but the official TypeScript ``McapIndexedReader`` (what
Foxglove opens a file with) refuses such a file ("a chunk index without message
indexes and non-zero start and end times"), so the recorder keeps them.

``--floor`` prints the least the run's messages could take at full precision: each
float column of the per-step topics compressed alone by zstd 19, plus the message
indexes. The per-step topics are protobuf, eight bytes a number: rounding them, as
measured on the JSON encoding before (12 significant digits 1.14-1.30x, 6 digits outside
what min h reads 1.29-1.48x), has no binary equivalent short of another type.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np
from foxglove.mcap import MCAPCompression, MCAPWriteOptions

import bas_acc.log.recorder as recorder
from bas_acc.analysis import summarize
from bas_acc.config import resolve_run_config
from bas_acc.cosim.run import run
from bas_acc.log import read_log
from bas_acc.log.topics import TRAFFIC_TOPIC

# (label, compression, level, chunk size [bytes], flush interval [s][, message indexes])
SETTINGS = [
    ("zstd 1, 64 KiB, 1 s (default)", MCAPCompression.Zstd, 1, 64 * 1024, 1),
    ("zstd 3, 64 KiB, 1 s", MCAPCompression.Zstd, 3, 64 * 1024, 1),
    ("zstd 9, 64 KiB, 1 s", MCAPCompression.Zstd, 9, 64 * 1024, 1),
    ("zstd 19, 64 KiB, 1 s", MCAPCompression.Zstd, 19, 64 * 1024, 1),
    ("zstd 1, 1 MiB, 10 s", MCAPCompression.Zstd, 1, 1024 * 1024, 10),
    ("zstd 3, 1 MiB, 10 s", MCAPCompression.Zstd, 3, 1024 * 1024, 10),
    ("zstd 9, 1 MiB, 10 s", MCAPCompression.Zstd, 9, 1024 * 1024, 10),
    ("zstd 19, 1 MiB, 10 s", MCAPCompression.Zstd, 19, 1024 * 1024, 10),
    ("zstd 9, 4 MiB, 30 s", MCAPCompression.Zstd, 9, 4 * 1024 * 1024, 30),
    ("lz4, 64 KiB, 1 s", MCAPCompression.Lz4, 0, 64 * 1024, 1),
    ("zstd 1, 64 KiB, 1 s, no msg index", MCAPCompression.Zstd, 1, 64 * 1024, 1, False),
    ("zstd 3, 64 KiB, 1 s, no msg index", MCAPCompression.Zstd, 3, 64 * 1024, 1, False),
    ("zstd 9, 1 MiB, 10 s, no msg index", MCAPCompression.Zstd, 9, 1024 * 1024, 10, False),
]


def _patched(
    compression: MCAPCompression, level: int, chunk: int, flush_s: float, index: bool = True
) -> None:
    def options(_compression: str = "zstd") -> MCAPWriteOptions:
        return MCAPWriteOptions(compression=compression, compression_level=level,
                                compression_threads=0, chunk_size=chunk,
                                emit_message_indexes=index)  # fmt: skip

    recorder.writer_options = options  # type: ignore[assignment]
    recorder.FLUSH_INTERVAL_NS = round(flush_s * 1e9)


def floor(path: Path) -> None:
    """Print the least a log of this run could take with its messages and their indexes.

    Every float column of the per-step topics compressed alone by zstd 19 (the best case
    for smooth signals, better than any chunk of interleaved messages), plus MCAP's
    message indexes (16 bytes a message, uncompressed, outside the chunks): no encoding,
    compression or chunking of the same messages at full precision goes below it.
    """
    import zstandard

    log = read_log(path)
    seconds = log.duration_s
    zstd = zstandard.ZstdCompressor(level=19)
    columns = 0
    for name, arrays in log.topics.items():
        if name in ("/events", TRAFFIC_TOPIC):
            continue
        for values in arrays.values():
            if values.dtype == np.float64:
                columns += len(zstd.compress(values.tobytes()))
    messages = sum(log.counts.values())
    index = 16 * messages
    actual = path.stat().st_size / seconds
    print(f"{messages} messages in {seconds:g} s; the file as written {actual:.0f} B/sim-s")
    print(f"  message indexes {index / seconds:.0f} B/sim-s; float columns, each alone by "
          f"zstd 19: {columns / seconds:.0f} B/sim-s")  # fmt: skip
    print(f"  floor {(index + columns) / seconds:.0f} B/sim-s: the file is "
          f"{actual * seconds / (index + columns):.2f}x it")  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--world", default="sumo")
    ap.add_argument("--scenario", default="paper")
    ap.add_argument("--duration", type=float, default=100.0)
    ap.add_argument("--log-rate", type=float, default=None, help="also write decimated [Hz]")
    ap.add_argument("--floor", action="store_true", help="the least the messages could take")
    a = ap.parse_args()
    if a.floor:
        with tempfile.TemporaryDirectory() as tmp:
            cfg = resolve_run_config(world=a.world, scenario=a.scenario, duration=a.duration,
                                     seed=1)  # fmt: skip
            floor(run(cfg, out=Path(tmp) / "size.mcap").path)
        return
    default_options, default_flush = recorder.writer_options, recorder.FLUSH_INTERVAL_NS
    rates = [None] if a.log_rate is None else [None, a.log_rate]
    print(f"{a.world} {a.scenario}, {a.duration:g} s simulated")
    print(f"{'setting':34s}{'rate':>8s}{'B/sim-s':>10s}{'vs default':>12s}{'µs/step':>9s}"
          f"{'min h ok':>10s}")  # fmt: skip
    base = None
    with tempfile.TemporaryDirectory() as tmp:
        for label, *setting in SETTINGS:
            for rate in rates:
                _patched(*setting)
                extra = {} if rate is None else {"log_rate": rate}
                cfg = resolve_run_config(world=a.world, scenario=a.scenario,
                                         duration=a.duration, seed=1, **extra)  # fmt: skip
                out = run(cfg, out=Path(tmp) / "size.mcap")
                recorder.writer_options = default_options
                recorder.FLUSH_INTERVAL_NS = default_flush
                size = out.path.stat().st_size
                per_s = size / out.result.t_end
                base = per_s if base is None else base
                own = summarize(out.summary_log())["min_h_m"]
                back = summarize(read_log(out.path))["min_h_m"]
                both = own is not None and back is not None
                ok = abs(own - back) <= 1e-9 if both else own == back
                us = out.result.wall_s / max(out.result.steps, 1) * 1e6
                shown = "full" if rate is None else f"{rate:g} Hz"
                print(f"{label:34s}{shown:>8s}{per_s:>10.0f}{base / per_s:>11.2f}x{us:>9.1f}"
                      f"{'yes' if ok else 'NO':>10s}")  # fmt: skip


if __name__ == "__main__":
    main()
