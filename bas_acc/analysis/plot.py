"""One picture of one or more runs: speeds, gap, safety margin and barrier state, control.

Four panels share the time axis: the speeds (lead, follower, desired ``v_d``),
the gap ``D`` with the safe distance ``τ·v_f``, the margin ``h = D − τ·v_f``
with the barrier state ``z`` on a twin axis, and the commanded and actual
acceleration in g. Violation intervals (``h ≤ 0``) are shaded in the run's
colour; each run has one colour, named by its file in the legend. matplotlib
is imported inside :func:`plot_logs` and draws without a display (Agg).

A log of many vehicles (``/f1/ego/state``, …) gets :func:`string_figure`
instead, one column per log: the speed along the string, each vehicle's h, and
per position the least h and the peak speed deviation; ``vehicle=`` draws one
vehicle of each log the single-follower way (:func:`single_figure`).
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from bas_acc.analysis.headway import DEFAULT_TAU_D
from bas_acc.analysis.judgeable import config_number, run_tau
from bas_acc.errors import ConfigError, LogError
from bas_acc.outputs import output_file, write_atomic

__all__ = ["plot_logs", "single_figure", "string_figure", "position_colors", "check_plot_path", "G"]

G = 9.81  # [m/s²]
_COLORS = ("tab:blue", "tab:red", "tab:green", "tab:purple", "tab:orange", "tab:brown")


def _series(log: Any, topic: str, field: str) -> tuple[np.ndarray, np.ndarray] | None:
    data = log.topics.get(topic)
    if not data or field not in data or len(data.get("t", ())) == 0:
        return None
    return np.asarray(data["t"], dtype=float), np.asarray(data[field], dtype=float)


def check_plot_path(out: str | Path, inputs: Iterable[str | os.PathLike[str]] = ()) -> str:
    """Check the picture path ``out`` (suffix, writable, none of ``inputs``); return its format."""
    out = Path(out)
    fmt = out.suffix.lstrip(".").lower()
    if fmt not in ("png", "pdf", "svg"):
        raise ConfigError(f"out must end in .png, .pdf or .svg, got out='{out}'")
    output_file(out, "out", inputs=inputs)
    return fmt


def plot_logs(
    logs: Sequence[Any],
    out: str | Path,
    *,
    tau_d: float | None = None,
    dpi: int = 120,
    vehicle: str | None = None,
) -> Path:
    """Draw ``logs`` (:class:`bas_acc.log.Log`) into ``out`` (.png, .pdf or .svg); return it.

    ``tau_d`` [s] sets the safe distance and the margin; default: each run's own τ_d.
    Single-follower logs are overlaid in one figure; logs of many vehicles are drawn
    side by side, one column each (:func:`string_figure`); ``vehicle`` overlays that
    vehicle of each log the single-follower way. Mixing both kinds without
    ``vehicle`` is refused (:class:`ConfigError`).
    """
    from bas_acc.analysis.vehicles import one_vehicle, view_vehicles

    out = Path(out)
    if not logs:
        raise ConfigError("plot needs at least one log")
    fmt = check_plot_path(out, [log.path for log in logs])
    names = [Path(str(log.path)).name for log in logs]
    vehicles = [view_vehicles(log) for log in logs]
    if vehicle is not None:
        logs = [one_vehicle(log, vehicle, v) for log, v in zip(logs, vehicles, strict=True)]
        fig = single_figure(logs, [f"{n} ({vehicle})" for n in names], tau_d)
    elif all(vehicles):
        fig = string_figure(logs, vehicles, tau_d)
    elif any(vehicles):
        platoon = names[next(i for i, v in enumerate(vehicles) if v)]
        single = names[next(i for i, v in enumerate(vehicles) if not v)]
        raise ConfigError(
            f"plot draws single-follower logs overlaid or platoon logs side by side, not "
            f"both: {platoon} is a platoon log, {single} is not (pick one vehicle with --vehicle)"
        )
    else:
        fig = single_figure(logs, names, tau_d)
    write_atomic(out, lambda target: fig.savefig(target, format=fmt, dpi=dpi))
    return out


def single_figure(logs: Sequence[Any], names: Sequence[str], tau_d: float | None) -> Any:
    """The four panels of single-follower ``logs`` overlaid, one colour per run (``names``)."""
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D

    from bas_acc.analysis.headway import check_headway

    fig = Figure(figsize=(11, 10), layout="constrained")
    ax_v, ax_d, ax_h, ax_a = fig.subplots(4, 1, sharex=True)
    ax_z = ax_h.twinx()
    run_handles = []
    for i, log in enumerate(logs):
        color = _COLORS[i % len(_COLORS)]
        config = log.run_config if isinstance(log.run_config, dict) else {}
        tau = float(tau_d) if tau_d is not None else run_tau(log, DEFAULT_TAU_D)
        ego_v = _series(log, "/ego/state", "v")
        if ego_v is None:
            raise LogError(f"{names[i]} has no /ego/state messages")
        t_e, v_f = ego_v
        lead_v = _series(log, "/lead/state", "v")
        if lead_v is not None:
            ax_v.plot(*lead_v, color=color, ls="--", lw=1.2)
        ax_v.plot(t_e, v_f, color=color, lw=1.5)
        v_desired = config_number(config, "v_desired")
        if v_desired is not None:
            ax_v.axhline(v_desired, color=color, ls=":", lw=1.0)
        gap = _series(log, "/acc/gap", "D")
        if gap is not None:
            t_g, D = gap
            v_at = np.interp(t_g, t_e, v_f)
            ax_d.plot(t_g, D, color=color, lw=1.5)
            ax_d.plot(t_g, tau * v_at, color=color, ls="--", lw=1.2)
            ax_h.plot(t_g, D - tau * v_at, color=color, lw=1.5)
            hits = [float(e["t"]) for e in log.events if e.get("kind") == "collision"]
            if hits:
                ax_d.plot(hits, np.interp(hits, t_g, D), "x", color=color, ms=10, mew=2)
        z = _series(log, "/acc/bas", "z")
        if z is not None and np.isfinite(z[1]).any():
            ax_z.plot(*z, color=color, ls=":", lw=1.2)
        a_cmd = _series(log, "/acc/control", "a_cmd")
        if a_cmd is not None:
            ax_a.plot(a_cmd[0], a_cmd[1] / G, color=color, ls="--", lw=1.0)
        a = _series(log, "/ego/state", "a")
        if a is not None:
            ax_a.plot(a[0], a[1] / G, color=color, lw=1.5)
        if gap is not None and "/ego/state" in log.topics:
            for v in check_headway(log, tau).violations:
                for ax in (ax_v, ax_d, ax_h, ax_a):
                    ax.axvspan(v.start_s, v.end_s, color=color, alpha=0.15, lw=0)
        run_handles.append(Line2D([], [], color=color, lw=2, label=names[i]))

    ax_h.axhline(0.0, color="black", lw=0.8)
    ax_v.set_ylabel("speed [m/s]")
    ax_d.set_ylabel("gap [m]")
    ax_h.set_ylabel("h = D − τ·v_f [m]")
    ax_z.set_ylabel("barrier state z [1/m]")
    ax_a.set_ylabel("acceleration [g]")
    ax_a.set_xlabel("time [s]")

    def styles(*pairs: tuple[str, str]) -> list[Line2D]:
        return [Line2D([], [], color="0.3", ls=ls, label=label) for ls, label in pairs]

    ax_v.legend(
        handles=styles(("--", "lead v_l"), ("-", "follower v_f"), (":", "desired v_d")),
        loc="lower right",
        fontsize="small",
    )
    ax_d.legend(
        handles=styles(("-", "gap D"), ("--", "safe distance τ·v_f"))
        + [Line2D([], [], color="0.3", ls="", marker="x", mew=2, label="collision")],
        loc="upper right",
        fontsize="small",
    )
    ax_h.legend(
        handles=styles(("-", "h (left)"), (":", "z (right)"))
        + [Line2D([], [], color="0.3", alpha=0.3, lw=8, label="h ≤ 0")],
        loc="upper right",
        fontsize="small",
    )
    ax_a.legend(
        handles=styles(("--", "commanded a_cmd"), ("-", "follower a")),
        loc="lower right",
        fontsize="small",
    )
    for ax in (ax_v, ax_d, ax_h, ax_a):
        ax.grid(True, alpha=0.3)
    fig.legend(handles=run_handles, loc="outside upper center", ncols=min(len(logs), 3))
    return fig


def position_colors(n: int) -> list[tuple[float, float, float, float]]:
    """One colour per string position 1 … n (viridis, dark at the front; the lead is black)."""
    from matplotlib import colormaps

    cmap = colormaps["viridis"]
    return [cmap(0.9 * i / max(n - 1, 1)) for i in range(n)]


def _run_label(log: Any) -> str:
    """``file.mcap: pidb K2`` (the controller and gains of the run, when it says)."""
    config = log.run_config if isinstance(log.run_config, dict) else {}
    what = " ".join(str(config[k]) for k in ("controller", "gains") if config.get(k))
    name = Path(str(log.path)).name
    return f"{name}: {what}" if what else name


def _margin(view: Any, tau: float) -> tuple[np.ndarray, np.ndarray] | None:
    """``(t, h)`` with ``h = D − τ·v_f`` at the gap's times, or None without a gap."""
    gap = _series(view, "/acc/gap", "D")
    ego = _series(view, "/ego/state", "v")
    if gap is None or ego is None:
        return None
    t_g, D = gap
    return t_g, D - tau * np.interp(t_g, *ego)


def _peak_deviation(v: np.ndarray) -> float:
    """``max |v − v̄|`` [m/s] over the finite samples (NaN without any)."""
    v = v[np.isfinite(v)]
    return float(np.max(np.abs(v - v.mean()))) if v.size else float("nan")


def string_figure(
    logs: Sequence[Any], vehicles: Sequence[Sequence[str]], tau_d: float | None
) -> Any:
    """Logs of many vehicles side by side: the speed along the string and each margin h.

    One column per log: every vehicle's speed against time coloured by its position
    (the first vehicle's lead in black, dashed); ``h = D − τ·v_f`` of every vehicle
    against time (× at a collision); then per position the least h and the peak
    speed deviation ``max |v − v̄|`` (position 0: the lead), whose growth along the
    string is string instability (the last over the lead is ``amplification_peak``).
    The speed and h axes are shared across the columns.
    """
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import BoundaryNorm, ListedColormap
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D

    from bas_acc.analysis.vehicles import vehicle_log

    fig = Figure(figsize=(7.5 * len(logs) + 1.5, 11), layout="constrained")
    cols = fig.subfigures(1, len(logs), squeeze=False)[0]
    axes_v, axes_h = [], []
    for log, names, sub in zip(logs, vehicles, cols, strict=True):
        tau = float(tau_d) if tau_d is not None else run_tau(log, DEFAULT_TAU_D)
        views = [vehicle_log(log, name) for name in names]
        colors = position_colors(len(names))
        ax_v, ax_h, ax_min, ax_dev = sub.subplot_mosaic(
            [["v", "v"], ["h", "h"], ["min", "dev"]], height_ratios=[2.0, 1.5, 1.2]
        ).values()
        ax_h.sharex(ax_v)
        axes_v.append(ax_v)
        axes_h.append(ax_h)
        lead = _series(views[0], "/lead/state", "v")
        deviations = [_peak_deviation(lead[1]) if lead is not None else float("nan")]
        if lead is not None:
            ax_v.plot(*lead, color="black", ls="--", lw=1.4, zorder=3)
        min_h = []
        for name, view, color in zip(names, views, colors, strict=True):
            t, v = _series(view, "/ego/state", "v")  # type: ignore[misc]
            ax_v.plot(t, v, color=color, lw=1.2)
            deviations.append(_peak_deviation(v))
            margin = _margin(view, tau)
            known = margin is not None and np.isfinite(margin[1]).any()
            min_h.append(float(np.nanmin(margin[1])) if known else np.nan)  # type: ignore[index]
            if margin is None:
                continue
            ax_h.plot(*margin, color=color, lw=1.2)
            hits = [
                float(e["t"]) for e in log.events
                if e.get("kind") == "collision" and (e.get("detail") or {}).get("vehicle") == name
            ]  # fmt: skip
            if hits:
                ax_h.plot(hits, np.interp(hits, *margin), "x", color="red", ms=10, mew=2)
        positions = np.arange(1, len(names) + 1)
        ax_min.axhline(0.0, color="black", lw=0.8)
        ax_min.plot(positions, min_h, color="0.6", lw=0.8, zorder=1)
        ax_min.scatter(positions, min_h, c=colors, s=30, zorder=2)
        ax_dev.plot(np.arange(len(deviations)), deviations, color="0.6", lw=0.8, zorder=1)
        ax_dev.scatter(np.arange(len(deviations)), deviations, c=["black", *colors], s=30,
                       zorder=2)  # fmt: skip
        gain = deviations[-1] / deviations[0] if deviations[0] > 0 else float("nan")
        ax_h.axhline(0.0, color="black", lw=0.8)
        sub.suptitle(_run_label(log), fontsize="medium")
        ax_v.set_ylabel("speed [m/s]")
        ax_v.set_title("speed along the string", fontsize="small")
        ax_h.set_ylabel(f"h = D − τ·v_f [m] (τ = {tau:g} s)")
        ax_h.set_xlabel("time [s]")
        ax_min.set_xlabel("position in the string")
        ax_min.set_ylabel("min h [m]")
        ax_dev.set_xlabel("position (0: lead)")
        ax_dev.set_ylabel("peak |v − v̄| [m/s]")
        ax_dev.set_title(
            "last / lead = " + ("—" if not np.isfinite(gain) else f"{gain:.3g}"), fontsize="small"
        )
        lead_id = (views[0].topics.get("/lead/state") or {}).get("id")
        lead_name = str(lead_id[0]) if lead_id is not None and len(lead_id) else "lead"
        ax_v.legend(
            handles=[Line2D([], [], color="black", ls="--", label=f"lead ({lead_name})")],
            loc="lower right",
            fontsize="small",
        )
        for ax in (ax_v, ax_h, ax_min, ax_dev):
            ax.grid(True, alpha=0.3)
        if len(names) <= 12:
            ax_min.set_xticks(positions, names, rotation=45 if len(names) > 8 else 0)
        norm = BoundaryNorm(np.arange(0.5, len(names) + 1.5), len(names))
        bar = sub.colorbar(
            ScalarMappable(norm=norm, cmap=ListedColormap(colors)), ax=[ax_v, ax_h],
            label="position (1: behind the lead)", aspect=40,
        )  # fmt: skip
        if len(names) <= 12:
            bar.set_ticks(positions, labels=names)
        else:  # whole positions only, about eight of them
            bar.set_ticks(np.unique(np.linspace(1, len(names), 8).round()))
    for axes in (axes_v, axes_h):
        low = min(ax.get_ylim()[0] for ax in axes)
        high = max(ax.get_ylim()[1] for ax in axes)
        for ax in axes:
            ax.set_ylim(low, high)
    return fig
