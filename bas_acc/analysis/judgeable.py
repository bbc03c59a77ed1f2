"""Whether a log can be judged at all: the whole run seen, and every h it had.

``bas-acc check`` certifies only what it saw. A log is *judgeable* when the
file is complete (not truncated; a corrupt file never gets this far, the
reader refuses it) and carries a data-section CRC that matched (the ``run``
metadata has no CRC of its own), its ``run`` metadata gives the configured ``duration``
and ``dt``, its ``end`` event says the run ended for a stated reason (the
duration, within one step, or a collision, an arrival, a diverged barrier
state) at its last step, its steps start at 0 and have no holes, and every
step with a gap message has a finite ``h = D − τ·v_f`` computed from an
``/ego/state`` speed at the same instant. :func:`unjudgeable_reasons` lists
what is missing, one short phrase each; an empty list means judgeable.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from bas_acc.errors import ConfigError, LogError
from bas_acc.log.topics import (
    EVENT_KINDS,
    JUDGEABLE_END_REASONS,
    UNJUDGEABLE_END_REASONS,
    WORLD_END_REASONS,
)

__all__ = [
    "DEFAULT_TAU_D",
    "VERDICTS",
    "EXIT_CODES",
    "verdict_of",
    "TAU_MAX",
    "COLLISION_GAP",
    "LoggedViolation",
    "logged_violations",
    "logged_period",
    "median_step",
    "decimation_note",
    "evidence_reasons",
    "trailing_reasons",
    "check_tau",
    "run_tau",
    "config_number",
    "unjudgeable_reasons",
    "logged_every",
]

DEFAULT_TAU_D = 1.8  # [s] when neither the caller nor the log's configuration gives τ_d
VERDICTS = ("pass", "fail", "unjudged")
EXIT_CODES = {"pass": 0, "fail": 1, "unjudged": 2}  # of `bas-acc check`; 2 also for a bad log
TAU_MAX = 100.0  # [s] largest time headway judged: beyond it τ·v is no headway (and can overflow)
_EPS = 1e-6  # [s] float slack when comparing times
#: [m] the largest gap at the step of a collision the follower caused (bumpers touch at 0)
COLLISION_GAP = 0.5
_X_TOL = 1e-6  # [m] slack of lead x − ego x against D, plus 1e-9 of |x| (float rounding)
_H_TOL = 1e-9  # [m] slack of h ≤ 0 at a violation event's logged steps


def verdict_of(failed: bool, unjudged: tuple[str, ...]) -> str:
    """``fail`` if ``failed``, else ``unjudged`` if ``unjudged`` gives a reason, else ``pass``."""
    if failed:
        return "fail"
    return "unjudged" if unjudged else "pass"


def config_number(config: dict[str, Any] | None, key: str) -> float | None:
    """``config[key]`` as a float if it is a finite real number (not a bool), else None."""
    if not isinstance(config, dict):
        return None
    value = config.get(key)
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return None
    value = float(value)
    return value if math.isfinite(value) else None


def logged_every(config: dict[str, Any] | None) -> int:
    """Every how many steps a log holds (``log_decimation.every_steps``; 1: every step)."""
    dec = config.get("log_decimation") if isinstance(config, dict) else None
    k = dec.get("every_steps") if isinstance(dec, dict) else None
    return k if isinstance(k, int) and not isinstance(k, bool) and k >= 1 else 1


def decimation_note(log: Any) -> str | None:
    """The warning a decimated log (``--log-rate``) carries; None for a full-rate log."""
    k = logged_every(log.run_config)
    if k == 1:
        return None
    rate = (log.run_config.get("log_decimation") or {}).get("rate_hz")
    hz = f"{rate:g} Hz" if _real(rate) is not None else "rate unknown"
    return (
        f"{log.path.name}: decimated log: per-step topics every {k}th step ({hz}); "
        "metrics recomputed from it are at that rate (the run's own summary used every step; "
        "the verdict also counts its events, written at every step)"
    )


def logged_period(dt: float, every: int, t: NDArray[np.float64]) -> float:
    """The period [s] of a log's steps ``t``: ``dt``, or ``dt·every`` when decimated.

    ``dt`` also for a decimated log whose median step is ``dt`` (every step is there:
    the run's own columns of a decimated run). ``every``: :func:`logged_every`.
    """
    median = median_step(t, every)
    if every > 1 and median is not None and abs(median - dt) <= _EPS * (1.0 + dt):
        return dt
    return dt * every


def median_step(t: NDArray[np.float64], every: int) -> float | None:
    """The median step [s] of ``t`` (a decimated log's last one left out); None: no step."""
    steps = np.diff(t)
    if every > 1 and steps.size > 1:
        steps = steps[:-1]  # the last step before the end is written whenever it falls
    return float(np.median(steps)) if steps.size else None


def check_tau(tau: Any, name: str = "tau") -> float:
    """``tau`` [s] as a float if it is a finite number in (0, TAU_MAX], else a ConfigError."""
    ok = isinstance(tau, (int, float)) and not isinstance(tau, bool)
    if not (ok and math.isfinite(tau) and 0 < tau <= TAU_MAX):
        raise ConfigError(f"{name} must be > 0 and <= {TAU_MAX:g} s, got {name}={tau!r}")
    return float(tau)


def run_tau(log: Any, default: float) -> float:
    """The run's configured τ_d [s]; ``default`` without one; :class:`LogError` if it is bad."""
    config = log.run_config
    if not isinstance(config, dict) or "tau_d" not in config:
        return default
    try:
        return check_tau(config["tau_d"], "tau_d")
    except ConfigError:
        raise LogError(
            f"{log.path.name}: the run configuration has tau_d={config['tau_d']!r}, not a time "
            f"headway in (0, {TAU_MAX:g}] s; pass --tau"
        ) from None


def _at(t: NDArray[np.float64]) -> str:
    return f"t={float(t):.3f} s"


def _steps(n: int) -> str:
    return f"{n} step" if n == 1 else f"{n} steps"


def unjudgeable_reasons(
    log: Any,
    t: NDArray[np.float64],
    D: NDArray[np.float64],
    v: NDArray[np.float64],
    h: NDArray[np.float64],
    v_measured: NDArray[np.bool_],
) -> list[str]:
    """Why ``log`` cannot be certified (empty if it can), given its gap steps.

    ``t``, ``D``, ``v`` and ``h`` are per ``/acc/gap`` message, ``v_measured``
    whether an ``/ego/state`` message has that message's time.
    """
    reasons: list[str] = []
    config = log.run_config
    duration = config_number(config, "duration")
    dt = config_number(config, "dt")
    if duration is not None and duration <= 0:
        duration = None
    if dt is not None and dt <= 0:
        dt = None
    ego_t = np.asarray(log.topic("/ego/state")["t"], dtype=float)
    last = float(ego_t[-1])
    of = f" of {duration:g} s" if duration is not None else ""
    ends = [e for e in log.events if e.get("kind") == "end"]
    if log.truncated:
        after = " (no end event)" if not ends else " (cut after its end event)"
        reasons.append(f"truncated at t={log.duration_s:.3f} s{of}{after}")
    if not log.truncated and not getattr(log, "verified", False):
        reasons.append("no data-section CRC: its metadata and records cannot be verified")
    if config is None:
        reasons.append("no run configuration (a log not written by bas_acc?): duration unknown")
    elif duration is None or dt is None:
        reasons.append("the run configuration has no valid duration and dt")
    if not ends and not log.truncated:
        reasons.append(f"no end event: the steps stop at t={last:.3f} s{of}")
    if len(ends) > 1:
        reasons.append(f"{len(ends)} end events")
    if ends:
        world = config.get("world") if isinstance(config, dict) else None
        reasons += _end_reasons(ends[-1], last, duration, dt, of, world)
    reasons += _event_kind_reasons(log.events)
    if dt is not None:
        tol = dt + _EPS
        if ego_t[0] > tol:
            reasons.append(f"/ego/state starts at {_at(ego_t[0])}, not at 0")
        every = logged_every(config)
        period = logged_period(dt, every, ego_t)
        median = median_step(ego_t, every)
        if median is not None and abs(median - period) > _EPS * (1.0 + period):
            logged = f"dt={dt:g} s" + (f" nor every {every} steps" if every > 1 else "")
            reasons.append(
                f"/ego/state steps are {median:.6g} s apart (median), not the configured {logged}"
            )
        holes = np.flatnonzero(np.diff(ego_t) > 1.5 * period + _EPS)
        if holes.size:
            k = int(holes[0])
            reasons.append(
                f"/ego/state skips from {_at(ego_t[k])} to {_at(ego_t[k + 1])} "
                f"({holes.size} holes, logged every {period:g} s)"
            )
    if dt is not None and ego_t.size > 1:
        steps = np.diff(ego_t)
        close = steps < dt - _EPS * (1.0 + dt)
        if close.any():
            k = int(np.argmax(close))
            reasons.append(
                f"/ego/state steps are {steps[k]:.6g} s apart at {_at(ego_t[k])} (median "
                f"{float(np.median(steps)):.6g} s), closer than the configured dt={dt:g} s"
            )
    backwards = v_measured & (v < 0.0)
    if backwards.any():
        k = int(np.argmax(backwards))
        reasons.append(
            f"negative follower speed at {_steps(int(backwards.sum()))} with a gap message "
            f"(first at {_at(t[k])}: v={_num(v[k])} m/s): h = D - tau*v would be inflated"
        )
    missing = ~v_measured
    if missing.any():
        k = int(np.argmax(missing))
        reasons.append(
            f"no /ego/state speed at {_steps(int(missing.sum()))} with a gap message "
            f"(first at {_at(t[k])})"
        )
    bad = v_measured & ~np.isfinite(h)
    if bad.any():
        k = int(np.argmax(bad))
        reasons.append(
            f"h not finite at {_steps(int(bad.sum()))} with a gap message (first at {_at(t[k])}: "
            f"D={_num(D[k])} m, v={_num(v[k])} m/s)"
        )
    lead = log.topics.get("/lead/state")
    if lead is not None and len(lead["t"]):
        lead_ns = np.rint(np.asarray(lead["t"], dtype=float) * 1e9).astype(np.int64)
        gap_ns = np.rint(t * 1e9).astype(np.int64)
        alone = ~np.isin(lead_ns, gap_ns)
        if alone.any():
            k = int(np.argmax(alone))
            reasons.append(
                f"a lead but no /acc/gap message at {_steps(int(alone.sum()))} "
                f"(first at {_at(lead['t'][k])})"
            )
    return reasons


def _event_kind_reasons(events: list[dict[str, Any]]) -> list[str]:
    """An ``error`` event (the run failed, whatever its end says), or a kind never written."""
    out = []
    errors = [e for e in events if e.get("kind") == "error"]
    if errors:
        detail = errors[0].get("detail")
        message = detail.get("message") if isinstance(detail, dict) else None
        said = f": {message}" if isinstance(message, str) else ""
        out.append(f"an error event at t={float(errors[0]['t']):.3f} s{said}")
    foreign = [e for e in events if e.get("kind") not in EVENT_KINDS]
    if foreign:
        out.append(
            f"{len(foreign)} event{'s' if len(foreign) > 1 else ''} of a kind bas_acc does not "
            f"write (first: {foreign[0].get('kind')!r} at t={float(foreign[0]['t']):.3f} s)"
        )
    return out


def _end_reasons(
    end: dict[str, Any],
    last: float,
    duration: float | None,
    dt: float | None,
    of: str,
    world: Any = None,
) -> list[str]:
    """Why the ``end`` event disagrees with the run: its reason, time, and ``world``'s reasons.

    A built-in world (:data:`~bas_acc.log.topics.WORLD_END_REASONS`) writes only its own
    reasons beyond duration, collision and a diverged barrier state (a plugin world: any).
    """
    detail = end.get("detail")
    reason = detail.get("reason") if isinstance(detail, dict) else None
    t_end = float(end["t"])
    if not isinstance(reason, str):
        return ["the end event gives no reason"]
    if reason in UNJUDGEABLE_END_REASONS:
        return [f"the run ended early ({reason}) at t={t_end:.3f} s{of}"]
    if reason not in JUDGEABLE_END_REASONS:
        return [f"end reason {reason!r} is not one bas_acc writes"]
    out = []
    possible = WORLD_END_REASONS.get(world) if isinstance(world, str) else None
    always = {"duration", "collision", "barrier_state_diverged"}
    if possible is not None and reason not in always | possible:
        out.append(f"end reason {reason!r} is not one the {world} world writes")
    if duration is None or dt is None:
        return out
    tol = dt + _EPS
    if abs(t_end - last) > tol:
        out.append(f"the end event is at t={t_end:.3f} s, the steps end at t={last:.3f} s")
    if reason == "duration" and abs(last - duration) > tol:
        out.append(f"ended by duration at t={last:.3f} s, not at its configured {duration:g} s")
    elif reason != "duration" and last > duration + tol:
        out.append(f"ran to t={last:.3f} s, past its configured {duration:g} s")
    return out


def _num(x: float) -> str:
    if not math.isfinite(x):
        return "null" if math.isnan(x) else str(x)
    return f"{x:.3f}" if abs(x) < 1e9 else f"{x:.6g}"


@dataclass(frozen=True)
class LoggedViolation:
    """A violation as the run's own ``violation`` events give it (the run's τ_d, every step).

    ``start_s``/``end_s`` [s] are its start event and its ``end`` (the first safe step)
    or ``open`` event (the last step, ``open`` true); ``h_m``, ``D_m``, ``v_mps`` are the
    start event's values (None where it gives none).
    """

    start_s: float
    end_s: float
    open: bool
    h_m: float | None = None
    D_m: float | None = None
    v_mps: float | None = None


def _real(x: Any) -> float | None:
    if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x):
        return None
    return float(x)


def _detail(event: dict[str, Any]) -> dict[str, Any]:
    detail = event.get("detail")
    return detail if isinstance(detail, dict) else {}


def logged_violations(events: list[dict[str, Any]], last_s: float) -> list[LoggedViolation]:
    """The violations the ``violation`` events of ``events`` give, in time order.

    A ``start`` event opens one, the next ``end`` or ``open`` event closes it; an ``end``
    or ``open`` without a start begins ``duration`` before it (not before 0; at it
    without one); a violation event of another state is a start. One still open at the
    end of the log lasts to ``last_s`` [s] (the last step).
    """
    out: list[LoggedViolation] = []
    start: dict[str, Any] | None = None

    def opened(e: dict[str, Any], end_s: float, is_open: bool) -> LoggedViolation:
        d = _detail(e)
        return LoggedViolation(
            float(e["t"]), end_s, is_open, _real(d.get("h")), _real(d.get("D")), _real(d.get("v"))
        )

    for e in sorted((e for e in events if e.get("kind") == "violation"), key=lambda e: e["t"]):
        t, state = float(e["t"]), _detail(e).get("state")
        if state in ("end", "open"):
            if start is not None:
                out.append(opened(start, t, state == "open"))
            else:
                duration = _real(_detail(e).get("duration"))
                begin = max(0.0, t - duration) if duration is not None and duration >= 0 else t
                out.append(LoggedViolation(begin, t, state == "open"))
            start = None
            continue
        if start is not None:  # a second start: the first ended here
            out.append(opened(start, t, False))
        start = e
    if start is not None:
        out.append(opened(start, max(last_s, float(start["t"])), True))
    return out


def trailing_reasons(log: Any, last: float) -> list[str]:
    """Why a log whose messages run past its last step ``last`` [s] cannot be judged.

    Every topic of a run ends by its last step (``/scene`` and ``/traffic`` are sampled
    from the steps, the ``end`` event is at the last one), so a message later than that
    (``log.duration_s``, the last log time of any message) is not the run's.
    """
    if log.duration_s <= last + _EPS:
        return []
    return [f"the log runs to t={log.duration_s:.3f} s, past its last step at t={last:.3f} s"]


def evidence_reasons(
    log: Any,
    t: NDArray[np.float64],
    D: NDArray[np.float64],
    v: NDArray[np.float64],
    v_measured: NDArray[np.bool_],
    h_run: NDArray[np.float64],
    tau_run: float,
    logged: list[LoggedViolation],
) -> list[str]:
    """Where the log's evidence disagrees with itself (empty: nowhere); see the module docstring.

    ``t``, ``D``, ``v``, ``v_measured`` are per ``/acc/gap`` message as for
    :func:`unjudgeable_reasons`, ``h_run`` is ``D − tau_run·v`` with the run's τ_d
    (the τ its violation events were written with), ``logged`` its
    :func:`logged_violations`.
    """
    reasons: list[str] = []
    config = log.run_config if isinstance(log.run_config, dict) else {}
    ego = log.topic("/ego/state")
    ego_t = np.asarray(ego["t"], dtype=float)
    last = float(ego_t[-1])
    dt = config_number(config, "dt")
    every = logged_every(config)
    steps = np.diff(ego_t)
    if dt is not None and dt > 0:
        period = logged_period(dt, every, ego_t)
    else:
        period = float(np.max(steps)) if steps.size else 0.0
    reasons += trailing_reasons(log, last)
    late = [e for e in log.events if e.get("kind") != "end" and float(e["t"]) > last + _EPS]
    if late:
        first = min(late, key=lambda e: e["t"])
        reasons.append(
            f"{len(late)} event{'s' if len(late) > 1 else ''} after the last step at "
            f"t={last:.3f} s (first: {first.get('kind')} at t={float(first['t']):.3f} s)"
        )
    reasons += _position_reasons(log, t, D, ego)
    reasons += _collision_reasons(log, t, D, v, ego_t, period, config)
    for lv in logged:
        lo = lv.start_s - _EPS
        hi = lv.end_s + _EPS if lv.open else lv.end_s - _EPS
        inside = (t >= lo) & (t <= hi) & v_measured & np.isfinite(h_run)
        span = f"violation event at t={lv.start_s:.3f} s"
        if inside.any():
            safe = inside & (h_run > _H_TOL)
            if safe.any():
                k = int(np.argmax(safe))
                reasons.append(
                    f"{span}, but h={_num(h_run[k])} m > 0 at {_at(t[k])} inside it "
                    f"(tau={tau_run:g} s, {_steps(int(safe.sum()))})"
                )
        elif (every == 1 or period == dt) and lv.end_s > lv.start_s - _EPS:
            reasons.append(f"{span}, but no /acc/gap message from it to t={lv.end_s:.3f} s")
    return reasons


def _position_reasons(
    log: Any, t: NDArray[np.float64], D: NDArray[np.float64], ego: dict[str, Any]
) -> list[str]:
    """Lead x − ego x against D where all three are logged at one instant."""
    lead = log.topics.get("/lead/state") or {}
    if "x" not in ego or "x" not in lead or not len(lead.get("t", ())):
        return []
    ns_gap, ns_ego, ns_lead = (
        np.rint(np.asarray(x, dtype=float) * 1e9).astype(np.int64) for x in (t, ego["t"], lead["t"])
    )
    common, i_gap, i_lead = np.intersect1d(ns_gap, ns_lead, return_indices=True)
    common, j, i_ego = np.intersect1d(common, ns_ego, return_indices=True)
    i_gap, i_lead = i_gap[j], i_lead[j]
    x_ego = np.asarray(ego["x"], dtype=float)[i_ego]
    x_lead = np.asarray(lead["x"], dtype=float)[i_lead]
    gap = D[i_gap]
    with np.errstate(over="ignore", invalid="ignore"):
        diff = np.abs(x_lead - x_ego - gap)
        tol = _X_TOL + 1e-9 * np.maximum(np.abs(x_lead), np.abs(x_ego))
    known = np.isfinite(x_ego) & np.isfinite(x_lead) & np.isfinite(gap)
    bad = known & ~(diff <= tol)
    if not bad.any():
        return []
    k = int(np.argmax(bad))
    return [
        f"lead x - ego x is not the gap D at {_steps(int(bad.sum()))} (first at "
        f"{_at(t[i_gap[k]])}: x_lead - x_ego = {_num(x_lead[k] - x_ego[k])} m, "
        f"D = {_num(gap[k])} m)"
    ]


def _collision_reasons(
    log: Any,
    t: NDArray[np.float64],
    D: NDArray[np.float64],
    v: NDArray[np.float64],
    ego_t: NDArray[np.float64],
    period: float,
    config: dict[str, Any],
) -> list[str]:
    """Every collision has a step near it; one the follower caused, a small gap before it."""
    lead = log.topics.get("/lead/state") or {}
    lead_ns = np.rint(np.asarray(lead.get("t", ()), dtype=float) * 1e9).astype(np.int64)
    ids = lead.get("id")
    out = []
    for e in log.events:
        if e.get("kind") != "collision":
            continue
        tc = float(e["t"])
        what = f"collision at t={tc:.3f} s"
        if not np.any(np.abs(ego_t - tc) <= period + _EPS):
            out.append(f"{what}, but no /ego/state step within {period:g} s of it")
            continue
        d = _detail(e)
        me = d.get("vehicle") or config.get("ego") or "ego"
        if d.get("collider") != me:
            continue  # the follower was hit, or two others collided: nothing to compare
        victim = d.get("victim")
        before = np.flatnonzero((t >= tc - period - _EPS) & (t <= tc + _EPS))
        if not before.size:
            out.append(
                f"{what} ({me} hit {victim}), but no /acc/gap message within {period:g} s before it"
            )
            continue
        k = int(before[-1])
        if ids is not None:  # compare only with the lead it hit
            at = np.flatnonzero(lead_ns == round(float(t[k]) * 1e9))
            if not at.size or ids[int(at[0])] != victim:
                continue
        allowed = COLLISION_GAP + max(0.0, float(v[k])) * max(0.0, tc - float(t[k]))
        if not (D[k] <= allowed):
            out.append(
                f"{what} ({me} hit {victim}), but the gap is D={_num(D[k])} m at {_at(t[k])}"
            )
    return out
