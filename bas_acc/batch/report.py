"""A batch's results summarized per controller and scenario, with two pictures.

Per group: runs, how many finished ``ok``, the violation rate (share of ok runs
that ``check``'s rule fails: a headway violation, a collision or such an event; the
``verdict`` column, or for older tables without it the violation and collision
counts), the distribution of min h (min, 5th
percentile, median), comfort (median max |a|/g, median RMS jerk) and the standards
(smallest min TTC, median TET, largest DRAC, share of ok runs inside the ISO 15622
envelope; rows without those columns, from older batches, give None) and the traffic
(median speed std, braking events per vehicle-km and fuel of every vehicle; None
without ``/traffic``). Pictures:
``min_h_by_controller.png`` (box and strip plot) and ``violation_rate.png`` (bars),
written next to the table.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from bas_acc.errors import ConfigError

__all__ = ["load_results", "batch_report", "summarize_groups", "plot_results"]


def load_results(path: str | Path) -> tuple[list[dict[str, Any]], Path]:
    """Rows of a results table (a batch folder or its ``results.parquet``) and its folder."""
    p = Path(path)
    table = p / "results.parquet" if p.is_dir() else p
    if not table.is_file():
        raise ConfigError(
            f"results must be a batch folder or its results.parquet, got '{p}' "
            "(no results.parquet there)"
        )
    import pyarrow.parquet as pq

    try:
        rows = pq.read_table(table).to_pylist()
    except Exception as exc:  # noqa: BLE001 - pyarrow raises several kinds
        raise ConfigError(f"{table}: not a readable Parquet table: {exc}") from None
    if rows and not {"status", "controller", "scenario"} <= set(rows[0]):
        raise ConfigError(f"{table}: not a batch results table (no status/controller/scenario)")
    return rows, table.parent


def _q(values: list[float], q: float) -> float | None:
    if not values:
        return None
    import numpy as np

    return float(np.quantile(np.asarray(values, dtype=float), q))


def _finite(rows: list[dict[str, Any]], key: str) -> list[float]:
    out = []
    for r in rows:
        v = r.get(key)
        if v is not None and math.isfinite(v):
            out.append(float(v))
    return out


_TRAFFIC_MEDIANS = (
    "traffic_speed_std_mps",
    "traffic_braking_events_per_vehicle_km",
    "traffic_fuel_proxy",
)


def _failed(row: dict[str, Any]) -> bool:
    """Whether a run's row fails: its ``verdict`` (check's rule), else its counts (older rows)."""
    if row.get("verdict") is not None:
        return row["verdict"] == "fail"
    return (row.get("violations_count") or 0) > 0 or bool(row.get("collisions") or 0)


def summarize_groups(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """One summary dict per (controller, scenario), in order of first appearance."""
    groups: dict[tuple[str, str], list[dict[str, Any]]] = {}
    for r in rows:
        groups.setdefault((r["controller"], r["scenario"]), []).append(r)
    out = []
    for (controller, scenario), members in groups.items():
        ok = [r for r in members if r["status"] == "ok"]
        unsafe = [r for r in ok if _failed(r)]
        min_h = _finite(ok, "min_h_m")
        out.append(
            {
                "controller": controller,
                "scenario": scenario,
                "runs": len(members),
                "ok": len(ok),
                "failed": sum(r["status"] == "failed" for r in members),
                "timeout": sum(r["status"] == "timeout" for r in members),
                "violation_rate": len(unsafe) / len(ok) if ok else None,
                "min_h_m": {
                    "min": min(min_h) if min_h else None,
                    "p5": _q(min_h, 0.05),
                    "median": _q(min_h, 0.5),
                },
                "max_abs_accel_g_median": _q(_finite(ok, "max_abs_accel_g"), 0.5),
                "rms_jerk_mps3_median": _q(_finite(ok, "rms_jerk_mps3"), 0.5),
                "min_ttc_s_min": min(ttc) if (ttc := _finite(ok, "min_ttc_s")) else None,
                "tet_s_median": _q(_finite(ok, "tet_s"), 0.5),
                "max_drac_mps2_max": max(dr) if (dr := _finite(ok, "max_drac_mps2")) else None,
                "iso15622_ok_rate": (
                    sum(r.get("iso15622_ok") is True for r in ok) / len(ok) if ok else None
                ),
                # every vehicle of the network (runs whose world reports its traffic)
                **{f"{key}_median": _q(_finite(ok, key), 0.5) for key in _TRAFFIC_MEDIANS},
            }
        )
    return out


def plot_results(
    rows: list[dict[str, Any]], groups: list[dict[str, Any]], folder: Path
) -> list[Path]:
    """Write the two pictures into ``folder``; return their paths."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    controllers = list(dict.fromkeys(g["controller"] for g in groups))
    scenarios = list(dict.fromkeys(g["scenario"] for g in groups))
    width = 0.8 / max(1, len(scenarios))
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    paths = []

    fig, ax = plt.subplots(figsize=(max(5.0, 1.8 * len(controllers)), 4))
    rng = np.random.default_rng(0)  # jitter only
    for j, sc in enumerate(scenarios):
        color = colors[j % len(colors)]
        for i, ctl in enumerate(controllers):
            vals = _finite(
                [r for r in rows if r["status"] == "ok" and r["controller"] == ctl
                 and r["scenario"] == sc], "min_h_m")  # fmt: skip
            if not vals:
                continue
            x = i + (j - (len(scenarios) - 1) / 2) * width
            ax.boxplot(vals, positions=[x], widths=width * 0.8, showfliers=False,
                       medianprops={"color": color})  # fmt: skip
            ax.scatter(x + rng.uniform(-width / 4, width / 4, len(vals)), vals, s=8,
                       alpha=0.6, color=color, label=sc if i == 0 else None)  # fmt: skip
    ax.axhline(0.0, color="red", lw=0.8, ls="--")
    ax.set_xticks(range(len(controllers)), controllers)
    ax.set_ylabel("min h = D − τ·v [m]")
    ax.set_title("min h by controller")
    if scenarios:
        ax.legend(title="scenario", fontsize=8)
    fig.tight_layout()
    paths.append(folder / "min_h_by_controller.png")
    fig.savefig(paths[-1], dpi=120)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(max(5.0, 1.8 * len(controllers)), 4))
    for j, sc in enumerate(scenarios):
        rates = []
        for ctl in controllers:
            g = next((g for g in groups if g["controller"] == ctl and g["scenario"] == sc), None)
            rates.append(100 * (g["violation_rate"] or 0.0) if g else 0.0)
        xs = np.arange(len(controllers)) + (j - (len(scenarios) - 1) / 2) * width
        bars = ax.bar(xs, rates, width=width * 0.9, label=sc, color=colors[j % len(colors)])
        ax.bar_label(bars, labels=[f"{r:.0f}%" for r in rates], fontsize=8)
    ax.set_xticks(range(len(controllers)), controllers)
    ax.set_ylabel("runs with a violation or collision [%]")
    ax.set_ylim(0, 100)
    ax.set_title("violation rate")
    if scenarios:
        ax.legend(title="scenario", fontsize=8)
    fig.tight_layout()
    paths.append(folder / "violation_rate.png")
    fig.savefig(paths[-1], dpi=120)
    plt.close(fig)
    return paths


def batch_report(path: str | Path, *, plots: bool = True) -> dict[str, Any]:
    """Summaries per group of the results at ``path`` (and the pictures) as a JSON-able dict."""
    rows, folder = load_results(path)
    groups = summarize_groups(rows)
    pictures = plot_results(rows, groups, folder) if plots and rows else []
    return {
        "results": str(folder),
        "runs": len(rows),
        "ok": sum(r["status"] == "ok" for r in rows),
        "groups": groups,
        "plots": [str(p) for p in pictures],
    }
