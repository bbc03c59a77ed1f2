"""A log as tables: one row per control step, and the events on their own.

Columns are named after the Foxglove message path of the field,
``/topic.field`` (``/ego/state.v``, ``/acc/gap.h``), so the same name finds
the series in Foxglove and in the table. Rows are the ``/ego/state`` times
(one per control step); a topic without a message at a step (``/lead/state``
and ``/acc/gap`` while no vehicle is ahead) leaves the cell empty (null).

A log of many vehicles (``/f1/ego/state``, …) is one long ("tidy") table: a
column ``vehicle`` after ``t``, then the same columns as a single-follower
table, named by the path inside the vehicle's namespace (``/ego/state.v`` of the
row with ``vehicle = f3`` is Foxglove's ``/f3/ego/state.v``). Each vehicle's
rows are its own steps, in string order, exactly the table of that vehicle
alone (``export --vehicle f3``); so one script reads both layouts, and pandas
gets a speed matrix with ``df.pivot(index="t", columns="vehicle",
values="/ego/state.v")``. Its events table has a ``vehicle`` column too
(empty for the run's own events, as ``end``). A long table keeps one column per
field whatever the number of vehicles (a wide one would have N × 25) and holds
vehicles whose steps differ (SUMO vehicles that enter or leave).
pyarrow is imported only when a table is written. Every file is checked
before anything is written (:func:`bas_acc.outputs.output_file`: never an
input, never a folder; ``out`` a regular file or a new path; the events and
traffic tables, which the user did not name, never over an existing file) and
written under a temporary name in the same folder, then renamed: a write that
fails halfway (a full disk) leaves no file that looks complete.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterable
from enum import StrEnum
from pathlib import Path
from typing import Any

import numpy as np

from bas_acc.errors import ConfigError
from bas_acc.log.topics import TRAFFIC_TOPIC
from bas_acc.outputs import output_file, write_atomic

__all__ = [
    "ExportFormat",
    "STEP_TOPIC",
    "step_table",
    "events_table",
    "events_path",
    "export_paths",
    "export_log",
    "vehicles_table",
]

STEP_TOPIC = "/ego/state"  # written at every control step: its times are the rows


class ExportFormat(StrEnum):
    """File formats of :func:`export_log`."""

    CSV = "csv"
    PARQUET = "parquet"


def step_table(log: Any) -> dict[str, np.ndarray]:
    """Columns ``t`` then ``/topic.field`` of every JSON topic, aligned on the control steps.

    A topic's message is placed on the step with the same log time (to the
    nanosecond); numeric cells without a message are NaN, text and boolean
    cells None (all are null once written).
    """
    base = log.topic(STEP_TOPIC)
    t = np.asarray(base["t"], dtype=float)
    ns = np.rint(t * 1e9).astype(np.int64)
    columns: dict[str, np.ndarray] = {"t": t}
    for name in sorted(log.topics, key=lambda n: (n != STEP_TOPIC, n)):
        fields = log.topics[name]
        if name in ("/events", TRAFFIC_TOPIC) or "t" not in fields:
            continue
        tn = np.rint(np.asarray(fields["t"], dtype=float) * 1e9).astype(np.int64)
        row = np.searchsorted(ns, tn)
        ok = (row < ns.size) & (ns[np.minimum(row, ns.size - 1)] == tn)
        for key, values in fields.items():
            if key == "t":
                continue
            values = np.asarray(values)
            if values.dtype.kind == "b":  # nullable booleans: True, False or None
                col = np.full(ns.size, None, dtype=object)
                col[row[ok]] = values[ok].tolist()
            elif values.dtype.kind in "fiu":
                col = np.full(ns.size, np.nan)
                col[row[ok]] = values[ok].astype(float)
            else:
                col = np.full(ns.size, None, dtype=object)
                col[row[ok]] = values[ok]
            columns[f"{name}.{key}"] = col
    return columns


def vehicles_table(log: Any, vehicles: list[str]) -> dict[str, np.ndarray]:
    """The long table of a log of many ``vehicles``: ``t``, ``vehicle``, then each field.

    The rows of each vehicle are :func:`step_table` of its part of the log
    (:func:`bas_acc.analysis.vehicles.vehicle_log`), in the order of ``vehicles``;
    a column one vehicle lacks is null in its rows.
    """
    from bas_acc.analysis.vehicles import vehicle_log

    parts = [step_table(vehicle_log(log, name)) for name in vehicles]
    names: list[str] = []
    for part in parts:
        names += [n for n in part if n not in names]
    columns: dict[str, np.ndarray] = {
        "t": np.concatenate([p["t"] for p in parts]),
        "vehicle": np.concatenate(
            [
                np.full(p["t"].size, name, dtype=object)
                for name, p in zip(vehicles, parts, strict=True)
            ]
        ),
    }
    for name in names[1:]:  # names[0] is t
        cols = []
        for part in parts:
            col = part.get(name)
            if col is None:
                kind = next(p[name] for p in parts if name in p).dtype
                col = np.full(part["t"].size, np.nan if kind.kind == "f" else None, dtype=kind)
            cols.append(col)
        columns[name] = np.concatenate(cols)
    return columns


def events_table(log: Any, *, vehicle_column: bool = False) -> dict[str, np.ndarray]:
    """Columns ``t``, ``kind`` and ``detail`` (a JSON string) of the log's events.

    With ``vehicle_column``, also ``vehicle``: the event's ``detail.vehicle`` (None
    for an event of the whole run).
    """
    events = list(log.events)
    details = [json.dumps(e.get("detail") or {}, sort_keys=True, default=str) for e in events]
    out = {
        "t": np.array([float(e["t"]) for e in events], dtype=float),
        "kind": np.array([str(e["kind"]) for e in events], dtype=object),
    }
    if vehicle_column:

        def vehicle_of(e: dict[str, Any]) -> str | None:
            d = e.get("detail")
            v = d.get("vehicle") if isinstance(d, dict) else None
            return None if v is None else str(v)

        out["vehicle"] = np.array([vehicle_of(e) for e in events], dtype=object)
    out["detail"] = np.array(details, dtype=object)
    return out


def traffic_table(log: Any) -> dict[str, np.ndarray] | None:
    """``/traffic`` as a long table: ``t``, ``id``, ``v``, one row per vehicle and sample.

    Not part of the step table: it is sampled at 10 Hz, not every step, and its
    vehicles come and go. None for a log without ``/traffic`` messages.
    """
    fields = log.topics.get(TRAFFIC_TOPIC)
    if not fields or len(fields.get("t", ())) == 0:
        return None
    t, ids, v = fields["t"], fields["ids"], fields["v"]
    counts = [len(row) for row in ids]
    return {
        "t": np.repeat(np.asarray(t, dtype=float), counts),
        "id": np.array([i for row in ids for i in row], dtype=object),
        "v": np.array([x for row in v for x in row], dtype=float),
    }


def events_path(out: str | Path, fmt: ExportFormat | str, table: str = "events") -> Path:
    """Where the events (or another ``table``) of an export to ``out`` go: ``run.events.csv``."""
    fmt = ExportFormat(fmt)
    out = Path(out)
    stem = out.name[: -len(out.suffix)] if out.suffix else out.name
    return out.with_name(f"{stem}.{table}.{fmt.value}")


def export_paths(
    out: str | Path,
    fmt: ExportFormat | str | None = None,
    *,
    inputs: Iterable[str | os.PathLike[str]] = (),
) -> tuple[ExportFormat, Path, Path]:
    """The format, table path and events path of an export to ``out``, all checked.

    ``fmt`` defaults to the suffix of ``out``. Raises :class:`ConfigError` for an
    unknown format; when either file is a folder, lies under a file, cannot be
    created or is one of ``inputs``; when ``out`` exists and is not a regular
    file (a device, a FIFO: the events would go beside it); and when the events
    file, which the user did not name, exists (it is never written over).
    """
    out = Path(out)
    if fmt is None:
        fmt = out.suffix.lstrip(".").lower()
    try:
        fmt = ExportFormat(fmt)
    except ValueError:
        raise ConfigError(f"format must be csv or parquet, got format={str(fmt)!r}") from None
    sources = list(inputs)
    output_file(out, "out", inputs=sources, through=False, why=_BESIDE_OUT)
    ev_out = events_path(out, fmt)
    output_file(ev_out, "events output", inputs=sources, named=False, why=_BESIDE)
    return fmt, out, ev_out


_BESIDE_OUT = " (export writes its events table beside it)"
_BESIDE = " (export writes it beside out)"


def export_log(
    log: Any,
    out: str | Path,
    fmt: ExportFormat | str | None = None,
    *,
    vehicle: str | None = None,
) -> tuple[Path, ...]:
    """Write the step table to ``out`` and the events next to it; return the paths written.

    A log with ``/traffic`` also gets :func:`traffic_table` beside them
    (``run.traffic.csv``), its path third.

    ``fmt`` defaults to the suffix of ``out`` (``.csv`` or ``.parquet``). Neither
    file may be the log itself. A log of many vehicles is the long table of
    :func:`vehicles_table`; ``vehicle`` exports that one vehicle as a
    single-follower table (and the events that carry no vehicle or it).
    """
    from bas_acc.analysis.vehicles import one_vehicle, view_vehicles

    fmt, out, ev_out = export_paths(out, fmt, inputs=[log.path])
    vehicles = view_vehicles(log)
    if vehicle is not None:
        log = one_vehicle(log, vehicle, vehicles)
        vehicles = []
    if vehicles:
        steps = vehicles_table(log, vehicles)
        events = events_table(log, vehicle_column=True)
    else:
        steps = step_table(log)
        events = events_table(log)
    traffic = traffic_table(log)
    tr_out = events_path(out, fmt, "traffic")
    if traffic is not None:  # checked before anything is written
        output_file(tr_out, "traffic output", inputs=[log.path], named=False, why=_BESIDE)
    _write(steps, out, fmt)
    _write(events, ev_out, fmt)
    if traffic is None:
        return out, ev_out
    _write(traffic, tr_out, fmt)
    return out, ev_out, tr_out


def _cells(arr: np.ndarray) -> Any:
    """An object column as an Arrow array: bool, string, or JSON text for anything else."""
    import pyarrow as pa

    cells = arr.tolist()
    known = [c for c in cells if c is not None]
    if known and all(isinstance(c, bool) for c in known):
        return pa.array(cells, type=pa.bool_())
    if not all(isinstance(c, str) for c in known):
        cells = [
            c if c is None or isinstance(c, str) else json.dumps(c, sort_keys=True, default=str)
            for c in cells
        ]
    return pa.array(cells, type=pa.string())


def _write(columns: dict[str, np.ndarray], path: Path, fmt: ExportFormat) -> None:
    import pyarrow as pa

    arrays = {}
    for name, arr in columns.items():
        if arr.dtype.kind == "f":
            arrays[name] = pa.array(arr, mask=np.isnan(arr))
        elif arr.dtype == object:
            arrays[name] = _cells(arr)
        else:
            arrays[name] = pa.array(arr)
    table = pa.table(arrays)
    errors = (OSError, pa.ArrowException)
    if fmt is ExportFormat.CSV:
        import pyarrow.csv as pacsv

        write_atomic(path, lambda target: pacsv.write_csv(table, target), "out", errors)
    else:
        import pyarrow.parquet as pq

        write_atomic(path, lambda target: pq.write_table(table, target), "out", errors)
