"""Leads replayed from recordings: a logged run's lead (MCAP), a car of an OpenACC platoon.

Both are :class:`~bas_acc.lead.scripted.Recorded` profiles (the run's log attaches the
file): the speed is linear between recorded samples, so the analytic world's lead
covers exactly the trapezoid distance of the samples, and a run may last at most the
recorded span (:meth:`Replay.check_duration`; a replayed lead is never extrapolated).
A replay also supplies the run's defaults (:meth:`Replay.run_defaults`): its span as
the duration, and the recorded follower's speed and gap at the first sample as the
initial state, so the replayed situation is the recorded one unless the user says
otherwise. An ``initial`` given with a replay starts the lead at its first recorded
speed exactly; one whose V_LEAD differs is refused, and the message prints that speed
in full (``number_text``: it parses back to the same float), ready to paste.

``mcap(path=RUN.mcap)``: the ``/lead/state`` trajectory of a run of any world, read
with :func:`bas_acc.log.read_log`. Time 0 is the first step with a lead; the replay
follows that one vehicle while it stays directly ahead at every step: it ends at the
first lead change (a ``lead_changed`` event: a cut-in, the lead leaving the lane) or
the first step without a lead (a gap), because a speed profile cannot carry the jump
in gap a new lead brings. The acceleration is the logged one (what the logged run's
controller observed), the slope of the speed where it was logged as null. The run's
``v_desired`` and ``tau_d`` default to the logged run's. A log that cannot be read
whole (damaged, cut short by a killed writer), a log without a lead, or a null speed
in the replayed stretch is refused.

``openacc(path=FILE.csv, vehicle=I)``: ``Speed{I}`` of an OpenACC file
(:mod:`bas_acc.datasets.openacc`). Time 0 is the car's first recorded speed; missing
cells between recorded ones are linearly interpolated (the profile is piecewise
linear between the recorded samples), at most :data:`MAX_INTERP_GAP` at a time;
missing cells before the first and after the last recorded speed are left out. The
initial state defaults to car ``I + 1``'s speed and ``IVS{I}`` at time 0 where the
file has them.
"""

from __future__ import annotations

import bisect
import functools
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from bas_acc.errors import ConfigError, LogError
from bas_acc.lead.scripted import MAX_SPEED, Recorded, number_text

__all__ = ["Replay", "McapReplay", "OpenACCLead", "replay_mcap", "replay_openacc",
           "MAX_INTERP_GAP"]  # fmt: skip

MAX_INTERP_GAP = 2.0  # [s] longest run of missing OpenACC speeds interpolated across
_T_SLACK = 1e-6  # [s] float slack when comparing a duration with the span
_T_MATCH = 1e-9  # [s] float slack when matching a time with a sample (logs are in ns)


@dataclass(frozen=True)
class Replay(Recorded):
    """A recorded lead: speed linear between samples, the recorded acceleration if any.

    ``accels`` [m/s²] holds from each sample to the next (empty: the speed's slope);
    ``follower`` is the recorded follower's ``(v_f, D)`` at time 0 [m/s, m] (None:
    not recorded); ``defaults`` further run fields from the recording; ``source``
    says where the replayed span ends, for messages.
    """

    accels: tuple[float, ...] = ()
    follower: tuple[float, float] | None = None
    defaults: tuple[tuple[str, float], ...] = ()
    source: str = ""

    @property
    def span(self) -> float:
        """The replayed time [s]: the last sample's time."""
        return self.times[-1]

    def speed_accel(self, t: float) -> tuple[float, float]:
        """Linear speed between samples; the recorded acceleration of the sample before ``t``."""
        v, a = super().speed_accel(t)
        if self.accels and t <= self.times[-1] + _T_SLACK:
            i = max(bisect.bisect_right(self.times, t + _T_MATCH) - 1, 0)
            a = self.accels[i]
        return v, a

    def run_defaults(self) -> dict[str, object]:
        """The span as ``duration``, the recorded follower as ``initial``, and ``defaults``."""
        out: dict[str, object] = {"duration": self.span}
        if self.follower is not None:
            out["initial"] = (self.speeds[0], *self.follower)
        out.update(self.defaults)
        return out

    def check_duration(self, duration: float) -> None:
        """A run may not outlast the recording: the lead is never extrapolated."""
        if duration > self.span + _T_SLACK:
            raise ConfigError(
                f"duration must be at most {number_text(self.span)} s, the span of lead "
                f"{self.spec} ({self.source}), got duration={number_text(duration)}"
            )


@dataclass(frozen=True)
class McapReplay(Replay):
    """The lead of a logged run (``mcap(path=RUN.mcap)``)."""

    @property
    def spec(self) -> str:  # type: ignore[override]  # noqa: D102
        return f"mcap(path={self.path})"


@dataclass(frozen=True)
class OpenACCLead(Replay):
    """A car of an OpenACC platoon file (``openacc(path=FILE.csv, vehicle=I)``)."""

    vehicle: int = 1

    @property
    def spec(self) -> str:  # type: ignore[override]  # noqa: D102
        return f"openacc(path={self.path}, vehicle={self.vehicle})"


def _file_key(kind: str, path: str | Path, suffix: str) -> tuple[Path, int, int]:
    """``path`` checked to be a file, and its identity for the cache: (path, mtime, size)."""
    p = Path(path)
    if not p.is_file():
        raise ConfigError(f"lead {kind} path must be an existing {suffix} file, got path='{p}'")
    st = p.stat()
    return p, st.st_mtime_ns, st.st_size


def replay_mcap(path: str | Path) -> McapReplay:
    """The lead of the run logged at ``path`` (see the module docstring)."""
    return _replay_mcap(*_file_key("mcap", path, "MCAP"))


def _at(t: np.ndarray, when: float) -> int | None:
    """The index of the sample of ``t`` at ``when``, or None."""
    k = int(np.searchsorted(t, when - _T_MATCH))
    return k if k < len(t) and abs(float(t[k]) - when) <= _T_MATCH else None


def _config_value(config: Any, key: str) -> float | None:
    value = config.get(key) if isinstance(config, dict) else None
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        return None
    return float(value) if value > 0 else None


@functools.lru_cache(maxsize=8)
def _replay_mcap(p: Path, _mtime_ns: int, _size: int) -> McapReplay:
    """Read once per file version: a run parses its lead several times (config, world, log)."""
    from bas_acc.log import read_log

    name = p.name
    try:
        log = read_log(p)
    except LogError as exc:
        raise ConfigError(f"lead mcap: {exc}") from None
    if log.truncated:
        raise ConfigError(
            f"lead mcap: {name} is truncated (its writer was killed; {log.truncation}); "
            "replay a complete log"
        )
    lead = log.topics.get("/lead/state")
    ego = log.topics.get("/ego/state")
    gap = log.topics.get("/acc/gap")
    if lead is None:
        raise ConfigError(f"lead mcap: {name} has no /lead/state messages: no lead to replay")
    if ego is None or gap is None:
        missing = "/ego/state" if ego is None else "/acc/gap"
        raise ConfigError(f"lead mcap: {name} has no {missing} messages (a bas_acc run log has)")
    t_lead, ids = lead["t"], lead["id"]
    t0 = float(t_lead[0])
    # the steps of the log: the ego's; the lead is replayed while present at consecutive steps
    t_ego = ego["t"]
    steps = np.searchsorted(t_ego, t_lead - _T_MATCH)
    inside = steps < len(t_ego)
    matched = np.zeros(len(t_lead), dtype=bool)
    matched[inside] = np.abs(t_ego[steps[inside]] - t_lead[inside]) <= _T_MATCH
    if not matched.all():
        k = int(np.argmin(matched))
        raise ConfigError(
            f"lead mcap: {name}: /lead/state at t={t_lead[k]:.3f} s has no /ego/state step"
        )
    n = len(t_lead)
    same = ids[1:] == ids[0]
    consecutive = np.diff(steps) == 1
    breaks = np.flatnonzero(~(same & consecutive))
    end = int(breaks[0]) + 1 if breaks.size else n  # samples [0, end) are replayed
    lead_id = str(ids[0])
    if end < n and not consecutive[end - 1]:
        source = (
            f"no lead from t={t_ego[steps[end - 1] + 1]:.3f} s to t={t_lead[end]:.3f} s; "
            f"the replay follows {lead_id!r} to t={t_lead[end - 1]:.3f} s"
        )
    elif end < n:
        source = f"the lead changes from {lead_id!r} to {str(ids[end])!r} at t={t_lead[end]:.3f} s"
    elif steps[-1] < len(t_ego) - 1:
        source = f"no lead after t={t_lead[-1]:.3f} s"
    else:
        source = f"{lead_id!r} ahead to the end of the log"
    if end < 2:
        raise ConfigError(
            f"lead mcap: {name}: the first lead {lead_id!r} is logged for one step only ({source})"
        )
    v = lead["v"][:end]
    bad = ~(np.isfinite(v) & (v >= 0.0) & (v <= MAX_SPEED))
    if bad.any():
        k = int(np.argmax(bad))
        got = "null" if not np.isfinite(v[k]) else f"{v[k]:g} m/s"
        raise ConfigError(
            f"lead mcap: {name}: /lead/state v must be a speed in [0, {MAX_SPEED:g}] m/s at every "
            f"replayed step, got {got} at t={t_lead[k]:.3f} s"
        )
    times = t_lead[:end] - t0
    a = np.array(lead["a"][:end], dtype=float)
    slope = np.append(np.diff(v) / np.diff(times), 0.0)
    a = np.where(np.isfinite(a), a, slope)
    k_ego, k_gap = _at(t_ego, t0), _at(gap["t"], t0)
    v_f = float(ego["v"][k_ego]) if k_ego is not None else math.nan
    D = float(gap["D"][k_gap]) if k_gap is not None else math.nan
    if not (math.isfinite(v_f) and 0.0 <= v_f <= MAX_SPEED and math.isfinite(D) and D > 0.0):
        raise ConfigError(
            f"lead mcap: {name}: the follower's speed and gap at t={t0:.3f} s (the first lead "
            f"step) must be finite, the gap > 0, got v={v_f!r}, D={D!r}"
        )
    defaults = tuple(
        (key, value)
        for key in ("v_desired", "tau_d")
        if (value := _config_value(log.run_config, key)) is not None
    )
    if t0 > 0:
        source += f", from t={t0:.3f} s of the log"
    return McapReplay(
        times=tuple(times.tolist()),
        speeds=tuple(v.tolist()),
        path=p,
        accels=tuple(a.tolist()),
        follower=(v_f, D),
        defaults=defaults,
        source=f"{name}: {source}",
    )


def replay_openacc(path: str | Path, vehicle: str | int = 1) -> OpenACCLead:
    """Car ``vehicle`` of the OpenACC file at ``path`` (see the module docstring)."""
    text = str(vehicle).strip()
    if isinstance(vehicle, bool) or not text.isdigit() or int(text) < 1:
        raise ConfigError(
            f"lead openacc vehicle must be an integer >= 1 (a car of the platoon), "
            f"got vehicle={text!r}"
        )
    return _replay_openacc(*_file_key("openacc", path, "CSV"), int(text))


@functools.lru_cache(maxsize=8)
def _replay_openacc(p: Path, _mtime_ns: int, _size: int, vehicle: int) -> OpenACCLead:
    from bas_acc.datasets.openacc import read_openacc

    data = read_openacc(p)
    n = data.n_vehicles
    if vehicle > n:
        raise ConfigError(
            f"lead openacc vehicle must be an integer in [1, {n}] (Number_of_vehicles of "
            f"{p.name}), got vehicle={vehicle}"
        )
    v = data.speed(vehicle)
    ok = np.flatnonzero(np.isfinite(v))
    t = data.t[ok]
    if ok.size < 2:
        raise ConfigError(f"{p}: Speed{vehicle} has one value only; a lead needs two")
    holes = np.diff(t)
    k = int(np.argmax(holes))
    step = float(np.median(np.diff(data.t)))
    if holes[k] > MAX_INTERP_GAP + step + _T_SLACK:
        start = data.t[ok[k]] + data.t_offset
        raise ConfigError(
            f"{p}: Speed{vehicle} is missing for {holes[k] - step:.2f} s after Time={start:g}; "
            f"a lead is interpolated across at most {MAX_INTERP_GAP:g} s"
        )
    first = ok[0]
    follower = None
    if vehicle < n:
        v_f, D = data.speeds[vehicle][first], data.spacings[vehicle - 1][first]
        if math.isfinite(v_f) and math.isfinite(D) and D > 0:
            follower = (float(v_f), float(D))
    t_start = data.t[first] + data.t_offset
    return OpenACCLead(
        times=tuple((t - t[0]).tolist()),
        speeds=tuple(v[ok].tolist()),
        path=p,
        follower=follower,
        source=f"Speed{vehicle} of {p.name} from Time={t_start:g} to {t[-1] + data.t_offset:g}",
        vehicle=vehicle,
    )
