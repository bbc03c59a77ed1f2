"""A run's metrics inputs, kept as it goes: the summary without reading the log back.

:class:`StepColumns` keeps, of the loop's records, exactly the per-step fields
that :func:`bas_acc.analysis.summarize` reads (the fields the topics table marks
``summary``: ``/ego/state`` t, v, a; ``/acc/gap`` t, D; ``/lead/state`` t, v;
``/acc/bas`` t, z), with the value mapping of the reader (None and non-finite are
NaN), plus the events as JSON gives them back, the ``/traffic`` samples (10 Hz,
for the ``traffic`` key), the message counts and the last log time.
:meth:`StepColumns.log` then builds the :class:`~bas_acc.log.reader.Log` that
:func:`~bas_acc.log.reader.read_log` would give for those fields, so a run's
summary comes from the very same metrics code as ``inspect``'s
(``tests/log/test_columns.py`` checks they agree for every world and bundled
scenario).

A logged run's records reach the columns from inside the recorder's generated
step code (``Recorder(columns=...)``: one ``list.append`` of the record a step);
a run without a log calls :meth:`StepColumns.record`. The records are turned
into float arrays a block at a time (:meth:`StepColumns.compact`: at every chunk
flush of the recorder, every :data:`BLOCK` records without one), so the memory
is 8 doubles a step. Above :data:`MAX_STEPS` steps the buffers are dropped and
:meth:`StepColumns.log` returns None: the caller reads the log back instead (or,
without a log, has only the events).
"""

from __future__ import annotations

import math
import operator
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from bas_acc.log.reader import Log
from bas_acc.log.recorder import as_logged
from bas_acc.log.topics import SCENE_TOPIC, TOPICS, TRAFFIC_TOPIC, StepRecord

__all__ = ["StepColumns", "MAX_STEPS", "BLOCK", "SUMMARY_COLUMNS"]

#: Steps kept in memory (64 MB at 8 doubles a step; 2.8 h at dt = 0.01 s); beyond, read back.
MAX_STEPS = 1_000_000
#: Records held as tuples before they are turned into arrays (a run without a log).
BLOCK = 1024

_NAN = math.nan


def _summary_columns() -> dict[str, tuple[str | None, tuple[tuple[str, str], ...]]]:
    """Per topic with ``summary`` fields: its ``only_if`` and the (field, record field) kept."""
    out = {}
    for name, topic in TOPICS.items():
        kept = tuple(
            (f.name, s) for f, s in zip(topic.fields, topic.sources, strict=True) if f.summary
        )
        if topic.per_step and kept:
            out[name] = (topic.only_if, kept)
    return out


#: topic -> (the record field that must not be None, ((field, record field), ...))
SUMMARY_COLUMNS = _summary_columns()
_SOURCES = tuple(
    dict.fromkeys(
        s
        for only_if, kept in SUMMARY_COLUMNS.values()
        for s in ((only_if,) if only_if else ()) + tuple(src for _, src in kept)
    )
)
_at = {s: i for i, s in enumerate(_SOURCES)}
_kept = operator.itemgetter(*(StepRecord._fields.index(s) for s in _SOURCES))


def _floats(values: tuple[Any, ...]) -> np.ndarray:
    """Float64 of the values, None as NaN (±inf is mapped in :meth:`StepColumns.log`)."""
    try:
        return np.fromiter(values, dtype=np.float64, count=len(values))
    except TypeError:  # a None among them
        return np.array([_NAN if x is None else x for x in values], dtype=np.float64)


def _finite(x: np.ndarray) -> np.ndarray:
    """``x`` with ±inf as NaN (orjson writes them as null, read as NaN)."""
    x = x.copy()
    x[np.isinf(x)] = _NAN
    return x


class StepColumns:
    """The fields :func:`~bas_acc.analysis.summarize` reads, gathered step by step.

    ``record`` and ``event`` have the recorder's signatures (a run without a log
    calls them; a :class:`~bas_acc.log.recorder.Recorder` given ``columns=`` hands
    them on); ``scene_hz`` is the recorder's, for the ``/scene`` count (the
    recorder sets it); ``path`` names the log (None: not recorded); ``max_steps``
    defaults to :data:`MAX_STEPS`.
    """

    __slots__ = (
        "run_config",
        "path",
        "events",
        "overflowed",
        "max_steps",
        "scene_hz",
        "keep",
        "_rows",
        "_blocks",
        "_steps",
        "_last_event_ns",
        "_traffic",
        "omit",
    )

    def __init__(
        self,
        run_config: Mapping[str, object],
        *,
        scene_hz: float = 10.0,
        path: str | Path | None = None,
        max_steps: int | None = None,
        omit: Sequence[str] = (),
    ) -> None:
        self.run_config = as_logged(run_config)
        self.omit = frozenset(omit)  # per-step topics the log leaves out (Recorder's omit)
        self.path = path
        self.events: list[dict[str, Any]] = []
        self.overflowed = False
        self.max_steps = MAX_STEPS if max_steps is None else max_steps
        self.scene_hz = scene_hz
        self._rows: list[tuple[Any, ...]] = []
        #: keeps one record (a bound ``list.append``: what the recorder's step code calls)
        self.keep = self._rows.append
        self._blocks: dict[str, list[dict[str, np.ndarray]]] = {n: [] for n in SUMMARY_COLUMNS}
        self._steps = 0  # records compacted
        self._last_event_ns = 0
        self._traffic: list[tuple[float, Any, Any]] = []  # /traffic samples: (t, ids, v)

    def record(self, step: tuple[Any, ...]) -> None:
        """Keep one :class:`~bas_acc.log.topics.StepRecord` (or plain tuple in its order)."""
        rows = self._rows
        rows.append(step)
        if len(rows) >= BLOCK:
            self.compact()

    def event(self, t: float, kind: str, detail: Mapping[str, object] | None = None) -> None:
        """Keep one event as the reader gives it back (its JSON round trip)."""
        message = as_logged({"t": t, "kind": kind, "detail": dict(detail or {})})
        self.events.append({**message, "t": float(message["t"])})
        self._last_event_ns = max(self._last_event_ns, round(t * 1e9))

    def traffic(self, t: float, ids: Any, v: Any) -> None:
        """Keep one ``/traffic`` sample (the recorder's :meth:`~bas_acc.log.Recorder.traffic`)."""
        if not self.overflowed:
            self._traffic.append((t, ids, v))

    def _traffic_columns(self) -> dict[str, np.ndarray]:
        """The ``/traffic`` arrays as the reader gives them: t, and each message's lists."""
        logged = as_logged([(ids, v) for _, ids, v in self._traffic])
        ids = np.empty(len(logged), dtype=object)
        v = np.empty(len(logged), dtype=object)
        for k, (names, speeds) in enumerate(logged):  # one list per cell, never a 2-D array
            ids[k], v[k] = names, speeds
        t = np.array([t for t, _, _ in self._traffic], dtype=np.float64)
        return {"t": t, "ids": ids, "v": v}

    def compact(self) -> None:
        """Turn the records kept since the last call into the topics' float arrays."""
        rows = self._rows
        n = len(rows)
        if not n:
            return
        if self.overflowed or self._steps + n > self.max_steps:
            self._overflow()
            return
        cols = tuple(zip(*map(_kept, rows), strict=True))
        rows.clear()
        self._steps += n
        for name, (only_if, kept) in SUMMARY_COLUMNS.items():
            if only_if is None:
                block = {f: _floats(cols[_at[s]]) for f, s in kept}
            else:
                present = np.array(cols[_at[only_if]], dtype=object) != None  # noqa: E711
                if not present.any():
                    continue
                block = {f: _floats(cols[_at[s]])[present] for f, s in kept}
            self._blocks[name].append(block)

    def _overflow(self) -> None:
        self.overflowed = True
        self._traffic = []
        self._rows.clear()
        self._blocks = {n: [] for n in SUMMARY_COLUMNS}

    @property
    def steps(self) -> int:
        """The steps kept (0 once overflowed)."""
        return 0 if self.overflowed else self._steps + len(self._rows)

    def log(self) -> Log | None:
        """The :class:`Log` ``read_log`` would give for the fields kept (None once overflowed).

        ``topics`` holds only the fields the summary reads; ``metadata`` and
        ``attachments`` are empty; ``truncated`` is False and ``verified`` True (the
        run's own records, no file bytes to check), so the summary's verdict is ``check``'s.
        """
        self.compact()
        if self.overflowed:
            return None
        columns: dict[str, dict[str, np.ndarray]] = {}
        counts = dict.fromkeys((*TOPICS, SCENE_TOPIC), 0)
        for name, (_, kept) in SUMMARY_COLUMNS.items():
            blocks = self._blocks[name]
            if blocks:
                cols = {f: np.concatenate([b[f] for b in blocks]) for f, _ in kept}
                columns[name] = {f: x if f == "t" else _finite(x) for f, x in cols.items()}
                counts[name] = len(columns[name]["t"])
        n = self._steps
        for name, topic in TOPICS.items():
            if topic.per_step and name not in SUMMARY_COLUMNS:
                counts[name] = 0 if name in self.omit else n  # written every step
        t = columns["/ego/state"]["t"] if n else np.zeros(0)
        # the recorder's /scene rule (Recorder._tick: a step whose log time is in a later
        # scene period than the last drawn one) is one message per period with a step
        ns = np.rint(t * 1e9).astype(np.int64)  # round(t * 1e9), as the recorder
        n_scene = len(np.unique(ns // round(1e9 / self.scene_hz)))
        last_ns = max(int(ns[-1]) if n else 0, self._last_event_ns)
        counts["/events"] = len(self.events)
        counts[SCENE_TOPIC] = n_scene
        counts[TRAFFIC_TOPIC] = len(self._traffic)
        topics = dict(columns)
        if self._traffic:
            topics[TRAFFIC_TOPIC] = self._traffic_columns()
        if self.events:
            topics["/events"] = {
                "t": np.array([e["t"] for e in self.events]),
                "kind": np.array([e["kind"] for e in self.events], dtype=object),
                "detail": np.array([e["detail"] for e in self.events] + [None], dtype=object)[:-1],
            }
        return Log(
            path=Path(self.path) if self.path is not None else Path("<not recorded>"),
            run_config=self.run_config if isinstance(self.run_config, dict) else None,
            metadata={},
            topics=topics,
            counts=counts,
            events=list(self.events),
            attachments={},
            truncated=False,
            verified=True,
            duration_s=last_ns / 1e9,
        )
