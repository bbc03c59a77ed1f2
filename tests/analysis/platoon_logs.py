"""Real platoon logs for the view tests (plot, export, layout), and copies changed with mcap.

:func:`platoon_log` runs the analytic world with ``platoon = n`` (a short run behind
a sinusoidal lead). :func:`rewrite` copies a log record by record with mcap's own
reader and pure-Python ``Writer`` (schemas, channels, messages, the ``run``
metadata), renaming or leaving out topics: a log whose vehicles have other names
(as a SUMO run names them by vehicle id) or that misses a topic.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import raw_mcap
from mcap.reader import make_reader
from mcap.writer import Writer

from bas_acc.cosim.run import resolve_run_config, run

SINE = "sinusoid(mean=15, amp=3, period=4)"


def platoon_log(path: Path, n: int = 3, duration: float = 4.0, **options: Any) -> Path:
    """A real analytic platoon run of ``n`` followers behind :data:`SINE`, logged to ``path``."""
    given = {"lead": SINE, "initial": (15.0, 15.0, 40.0), "dt": 0.02, **options}
    run(resolve_run_config(world="analytic", platoon=n, duration=duration, **given), out=path)
    return path


def raw_topics(path: Path) -> dict[str, list[tuple[int, dict[str, Any]]]]:
    """Every message but ``/scene`` by topic as ``(log_time_ns, message)``, decoded by mcap's
    reader and the official decoders (``tests/raw_mcap.py``: protobuf per-step topics, JSON
    ``/events``), not by bas_acc's reader."""
    return raw_mcap.by_topic(path)


def rewrite(
    source: Path,
    target: Path,
    topic: Callable[[str], str | None],
    detail: Callable[[dict[str, Any]], dict[str, Any]] | None = None,
) -> Path:
    """Copy ``source`` to ``target``, each channel's topic renamed by ``topic`` (None: left out).

    ``detail`` changes each ``/events`` message's ``detail`` (to rename a vehicle there).
    """
    with source.open("rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        metadata = list(reader.iter_metadata())
        messages = list(reader.iter_messages())
    with target.open("wb") as out:
        writer = Writer(out)
        writer.start(profile="", library="tests/analysis/platoon_logs.py")
        for m in metadata:
            writer.add_metadata(m.name, m.metadata)
        schema_ids = {
            sid: writer.register_schema(s.name, s.encoding, s.data)
            for sid, s in summary.schemas.items()
        }
        channel_ids = {}
        for cid, ch in summary.channels.items():
            name = topic(ch.topic)
            if name is not None:
                channel_ids[cid] = writer.register_channel(
                    name, ch.message_encoding, schema_ids.get(ch.schema_id, 0), dict(ch.metadata)
                )
        for _, ch, m in messages:
            if ch.id not in channel_ids:
                continue
            data = m.data
            if detail is not None and ch.topic == "/events":
                event = json.loads(data)
                event["detail"] = detail(event.get("detail") or {})
                data = json.dumps(event).encode()
            writer.add_message(channel_ids[ch.id], m.log_time, data, m.publish_time, m.sequence)
        writer.finish()
    return target
