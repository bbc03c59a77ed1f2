"""The reader of JRC OpenACC platoon files: commercial-ACC cars recorded at 10 Hz.

An OpenACC file (European Commission JRC, https://data.jrc.ec.europa.eu/dataset/9702c950-c80f-4d2f-982f-44d06ea0009f)
is a CSV with five metadata rows, a header row and one row per sample:

    Date,2019-07-04
    Vehicle_order,Tesla Model 3,BMW X5,Audi A6
    Number_of_vehicles,3
    ACC,1
    Distance_setting,short
    Time,Speed1,E1,N1,U1,IVS1,Speed2,E2,N2,U2,IVS2,Speed3,E3,N3,U3
    1.5,25.01,...

``Speed{i}`` [m/s] is the speed of car ``i`` (1 is the first of the platoon),
``IVS{i}`` [m] the spacing between car ``i`` and car ``i + 1``; position columns
(``E``/``N``/``U`` or ``Lon``/``Lat``/``Alt``) and any other columns are not read.
An empty cell is a missing value (NaN here); anything else must be a finite
number (``NaN`` or ``inf`` written out is refused). ``Time`` must be given on
every row and grow by at least :data:`MIN_TIME_STEP` (a microsecond) a sample; the
file's times may start anywhere, :attr:`OpenACC.t` starts at 0. Every problem is one
:class:`ConfigError` line naming the file, the line and the column.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from bas_acc.errors import ConfigError

__all__ = ["OpenACC", "read_openacc", "METADATA_ROWS", "MAX_VEHICLES"]

METADATA_ROWS = ("Date", "Vehicle_order", "Number_of_vehicles", "ACC", "Distance_setting")
MAX_VEHICLES = 100  # a platoon file with more cars is a typo in Number_of_vehicles
MAX_SPEED = 100.0  # [m/s] as bas_acc.config.MAX_SPEED
MAX_SPACING = 1.0e4  # [m] beyond any sensor's range
MIN_TIME_STEP = 1.0e-6  # [s] samples closer than this are a unit error, not a 10-Hz recording


@dataclass(frozen=True, eq=False)
class OpenACC:
    """One OpenACC file: its metadata, and per car its speed and spacing (NaN where missing).

    ``t`` [s] starts at 0 (the file's first ``Time`` is ``t_offset``);
    ``speeds[i - 1]`` is ``Speed{i}`` [m/s], ``spacings[i - 1]`` is ``IVS{i}`` [m]
    (car ``i`` to car ``i + 1``, so one fewer than the cars).
    """

    path: Path
    date: str
    vehicle_order: tuple[str, ...]
    n_vehicles: int
    acc: tuple[int, ...]
    distance_setting: tuple[str, ...]
    t: NDArray[np.float64]
    t_offset: float
    speeds: tuple[NDArray[np.float64], ...]
    spacings: tuple[NDArray[np.float64], ...]

    def speed(self, i: int) -> NDArray[np.float64]:
        """``Speed{i}`` [m/s]; a column with no value at all is refused."""
        return self._column(self.speeds, "Speed", i)

    def spacing(self, i: int) -> NDArray[np.float64]:
        """``IVS{i}`` [m], car ``i`` to car ``i + 1``; a column with no value is refused."""
        return self._column(self.spacings, "IVS", i)

    def _column(self, columns: tuple[NDArray[np.float64], ...], name: str, i: int) -> NDArray:
        if not 1 <= i <= len(columns):
            raise ConfigError(
                f"{self.path}: no column {name}{i} (Number_of_vehicles={self.n_vehicles})"
            )
        x = columns[i - 1]
        if not np.isfinite(x).any():
            raise ConfigError(f"{self.path}: column {name}{i} is empty throughout")
        return x


def _cells(row: list[str]) -> list[str]:
    """The cells of a metadata row after its name, trailing empty cells dropped."""
    cells = [c.strip() for c in row[1:]]
    while cells and not cells[-1]:
        cells.pop()
    return cells


def _metadata(
    p: Path, rows: list[list[str]]
) -> tuple[str, tuple[str, ...], int, tuple[int, ...], tuple[str, ...]]:
    for k, (row, name) in enumerate(zip(rows, METADATA_ROWS, strict=True), start=1):
        got = row[0].strip() if row else ""
        if got != name:
            raise ConfigError(
                f"{p}: line {k} must be the OpenACC metadata row {name!r} "
                f"({', '.join(METADATA_ROWS)}, then the header), got {got!r}"
            )
    date = ",".join(_cells(rows[0]))
    order = tuple(_cells(rows[1]))
    number = _cells(rows[2])
    try:
        n = int(number[0]) if len(number) == 1 else 0
    except ValueError:
        n = 0
    if not 1 <= n <= MAX_VEHICLES:
        raise ConfigError(
            f"{p}: line 3: Number_of_vehicles must be one integer in [1, {MAX_VEHICLES}], "
            f"got {','.join(number)!r}"
        )
    acc_cells = _cells(rows[3])
    if not acc_cells or any(c not in ("0", "1") for c in acc_cells):
        raise ConfigError(
            f"{p}: line 4: ACC must be 0 or 1 (per car or once), got {','.join(acc_cells)!r}"
        )
    return date, order, n, tuple(int(c) for c in acc_cells), tuple(_cells(rows[4]))


def _header(p: Path, row: list[str], n: int) -> dict[str, int]:
    names = [c.strip() for c in row]
    seen: dict[str, int] = {}
    for j, name in enumerate(names):
        if name and name in seen:
            raise ConfigError(f"{p}: line 6: header has column {name!r} twice")
        seen[name] = j
    need = ["Time", *(f"Speed{i}" for i in range(1, n + 1)), *(f"IVS{i}" for i in range(1, n))]
    for name in need:
        if name not in seen:
            raise ConfigError(
                f"{p}: line 6: header has no column {name!r} (Number_of_vehicles={n})"
            )
    extra = f"Speed{n + 1}"
    if extra in seen:
        raise ConfigError(f"{p}: line 6: header has column {extra!r}, but Number_of_vehicles={n}")
    return {name: seen[name] for name in need}


def _number(p: Path, line: int, name: str, cell: str, low: float, high: float) -> float:
    text = cell.strip()
    if not text:
        return math.nan
    try:
        x = float(text)
    except ValueError:
        x = math.nan
    if not math.isfinite(x):
        raise ConfigError(
            f"{p}: line {line}: {name} must be a finite number or empty, got {cell!r}"
        )
    if not low <= x <= high:
        raise ConfigError(f"{p}: line {line}: {name} must be in [{low:g}, {high:g}], got {x:g}")
    return x


def read_openacc(path: str | Path) -> OpenACC:
    """Read an OpenACC CSV (see the module docstring); one :class:`ConfigError` line if bad."""
    p = Path(path)
    if not p.is_file():
        what = "not a regular file" if p.exists() else "no such file"
        raise ConfigError(f"{p}: {what} (an OpenACC CSV expected)")
    try:
        rows = list(csv.reader(p.read_text(encoding="utf-8-sig").splitlines()))
    except UnicodeDecodeError:
        raise ConfigError(f"{p}: not a text CSV file (not UTF-8), not an OpenACC file") from None
    except (OSError, csv.Error) as exc:
        raise ConfigError(f"{p}: cannot read it as CSV: {exc}") from None
    if len(rows) < 6:
        raise ConfigError(
            f"{p}: an OpenACC file has five metadata rows, a header row and samples; "
            f"got {len(rows)} lines"
        )
    date, order, n, acc, setting = _metadata(p, rows[:5])
    columns = _header(p, rows[5], n)
    width = len(rows[5])
    time: list[float] = []
    values: dict[str, list[float]] = {name: [] for name in columns if name != "Time"}
    for line, row in enumerate(rows[6:], start=7):
        if not any(c.strip() for c in row):
            continue  # a blank line
        if len(row) > width:
            raise ConfigError(f"{p}: line {line} has {len(row)} cells, the header {width}")
        row = row + [""] * (width - len(row))
        t = _number(p, line, "Time", row[columns["Time"]], -math.inf, math.inf)
        if math.isnan(t):
            raise ConfigError(f"{p}: line {line}: Time is empty; every sample needs its time")
        if time and t <= time[-1]:
            raise ConfigError(f"{p}: line {line}: Time must increase, got {t!r} after {time[-1]!r}")
        if time and t - time[-1] < MIN_TIME_STEP:
            raise ConfigError(
                f"{p}: line {line}: Time must grow by at least {MIN_TIME_STEP:g} s a sample, "
                f"got {t!r} after {time[-1]!r}"
            )
        time.append(t)
        for name, out in values.items():
            high = MAX_SPEED if name.startswith("Speed") else MAX_SPACING
            out.append(_number(p, line, name, row[columns[name]], 0.0, high))
    if len(time) < 2:
        raise ConfigError(f"{p}: an OpenACC file needs at least two samples, got {len(time)}")
    t = np.array(time)
    return OpenACC(
        path=p,
        date=date,
        vehicle_order=order,
        n_vehicles=n,
        acc=acc,
        distance_setting=setting,
        t=np.round(t - t[0], 9),  # the file's own resolution is far coarser than 1 ns
        t_offset=float(t[0]),
        speeds=tuple(np.array(values[f"Speed{i}"]) for i in range(1, n + 1)),
        spacings=tuple(np.array(values[f"IVS{i}"]) for i in range(1, n)),
    )
