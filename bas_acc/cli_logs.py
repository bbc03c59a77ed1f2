"""The log commands of ``bas-acc``: inspect, check, plot, export.

Plain functions with typer annotations, registered on the app in
:mod:`bas_acc.cli` (``app.command("inspect")(inspect_cmd)``). Like every
command, bad input prints one line on stderr and exits 2; ``check`` exits 1
when a log violates the headway. Heavy imports happen inside the commands.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from pathlib import Path
from typing import Annotated, Any

import typer

from bas_acc.cli_common import one_line_errors, print_json
from bas_acc.errors import BasAccError, ConfigError

__all__ = ["inspect_cmd", "check_cmd", "plot_cmd", "export_cmd", "LOG_COMMANDS"]


def _warn(log: Any) -> None:
    for w in log.warnings:
        typer.echo(f"warning: {w}", err=True)


def _check_options(tau: float | None, min_gap: float | None, grace: float) -> None:
    if tau is not None and not tau > 0:
        raise ConfigError(f"tau must be > 0 s, got tau={tau!r}")
    if min_gap is not None and not min_gap >= 0:
        raise ConfigError(f"min_gap must be >= 0 m, got min_gap={min_gap!r}")
    if not grace >= 0:
        raise ConfigError(f"grace must be >= 0 s, got grace={grace!r}")


@one_line_errors
def inspect_cmd(
    path: Annotated[Path, typer.Argument(help="an MCAP log", show_default=False)],
    tau: Annotated[
        float | None, typer.Option(help="judge with this time headway τ [s] (default: the run's)")
    ] = None,
    as_json: Annotated[bool, typer.Option("--json", help="print one JSON object")] = False,
) -> None:
    """Summarize one log: headway, violations, collisions, barrier state, configuration."""
    from bas_acc.analysis import summarize
    from bas_acc.log import read_log

    _check_options(tau, None, 0.0)
    log = read_log(path)
    _warn(log)
    summary = summarize(log, tau_d=tau)
    summary["path"] = str(path)
    summary["warnings"] = list(log.warnings)
    if as_json:
        print_json(summary)
        return
    from rich.console import Console
    from rich.table import Table

    from bas_acc.cli import _summary_table

    _summary_table(summary, f"{path.name} (τ = {summary['tau_d_s']:g} s)")
    console = Console()
    topics = Table(title="topics", show_header=True)
    topics.add_column("topic")
    topics.add_column("messages", justify="right")
    for name, count in sorted(summary["topics"].items()):
        topics.add_row(name, str(count))
    console.print(topics)
    config = summary.get("config") or {}
    if config:
        table = Table(title="configuration", show_header=False)
        table.add_column("key")
        table.add_column("value")
        for key, value in config.items():
            text = value if isinstance(value, str) else json.dumps(value, default=str)
            table.add_row(str(key), text)
        console.print(table)
    else:
        console.print("configuration: — (the log has no run metadata)")


@one_line_errors
def check_cmd(
    paths: Annotated[list[Path], typer.Argument(help="MCAP logs", show_default=False)],
    tau: Annotated[
        float | None, typer.Option(help="time headway τ [s] (default: each run's own)")
    ] = None,
    min_gap: Annotated[
        float | None, typer.Option(help="also count a gap D < MIN_GAP [m] as a violation")
    ] = None,
    grace: Annotated[
        float,
        typer.Option(help="ignore a violation starting at a lead change and shorter than S [s]"),
    ] = 0.0,
    junit: Annotated[
        Path | None, typer.Option(help="write a JUnit XML report, one testcase per log")
    ] = None,
) -> None:
    """Check logs for headway violations: exit 0 none, 1 a violation, 2 bad input."""
    from bas_acc.analysis import BadLog, check_headway, write_junit
    from bas_acc.log import read_log

    _check_options(tau, min_gap, grace)
    results: list[tuple[Any, float]] = []
    code = 0
    for path in paths:
        t0 = time.perf_counter()
        try:
            log = read_log(path)
            _warn(log)
            result: Any = check_headway(log, tau, min_gap=min_gap, grace=grace)
        except BasAccError as exc:
            message = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            typer.echo(f"error: {message}", err=True)
            result = BadLog(str(path), message)
            code = 2
        else:
            typer.echo(result.line())
            if not result.passed and code == 0:
                code = 1
        results.append((result, time.perf_counter() - t0))
    if junit is not None:
        write_junit(results, junit)
    raise typer.Exit(code)


@one_line_errors
def plot_cmd(
    paths: Annotated[list[Path], typer.Argument(help="MCAP logs, overlaid", show_default=False)],
    out: Annotated[Path, typer.Option("-o", "--out", help="picture (.png, .pdf, .svg)")],
    tau: Annotated[
        float | None, typer.Option(help="time headway τ [s] (default: each run's own)")
    ] = None,
) -> None:
    """Plot speeds, gap, h and z, and acceleration of one or more runs."""
    from bas_acc.analysis import plot_logs
    from bas_acc.log import read_log

    _check_options(tau, None, 0.0)
    logs = []
    for path in paths:
        log = read_log(path)
        _warn(log)
        logs.append(log)
    plot_logs(logs, out, tau_d=tau)
    typer.echo(str(out))


@one_line_errors
def export_cmd(
    path: Annotated[Path, typer.Argument(help="an MCAP log", show_default=False)],
    out: Annotated[Path, typer.Option("-o", "--out", help="table file; events go next to it")],
    format: Annotated[
        str | None, typer.Option("--format", help="csv | parquet (default: from OUT's suffix)")
    ] = None,
) -> None:
    """Export a log as a table, one row per control step, plus its events table."""
    from bas_acc.analysis import export_log
    from bas_acc.log import read_log

    log = read_log(path)
    _warn(log)
    table, events = export_log(log, out, format)
    typer.echo(str(table))
    typer.echo(str(events))


LOG_COMMANDS: dict[str, Callable[..., Any]] = {
    "inspect": inspect_cmd,
    "check": check_cmd,
    "plot": plot_cmd,
    "export": export_cmd,
}
