"""``bas-acc batch``: run a batch spec, and ``bas-acc batch report`` to summarize its results.

A typer sub-app whose default command is ``run``, so both literal forms work::

    bas-acc batch SPEC.toml [--workers N | --scheduler ADDRESS] [--resume] [-o DIR]
    bas-acc batch report RESULTS [--json] [--no-plots]

(``bas-acc batch run SPEC.toml`` is the same as the first.) Register it with
``app.add_typer(batch_app, name="batch")``. Bad input prints one line on stderr
and exits 2; ``--json`` prints exactly one JSON object on stdout. SIGINT or
SIGTERM stops the workers' runs cleanly, keeps every finished row, writes the
table and exits 130 or 143 (``--resume`` then runs the rest).
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Annotated, Any

import click
import typer
from typer.core import TyperGroup

from bas_acc.cli.common import one_line_errors, print_json
from bas_acc.interrupt import Interrupted, signals_deferred
from bas_acc.plugins import stdout_to_stderr
from bas_acc.progress import LazyProgress, LazyStatus

__all__ = ["batch_app", "batch_run_cmd", "batch_report_cmd", "main"]


class _DefaultRunGroup(TyperGroup):
    """A group that treats ``batch SPEC.toml ...`` as ``batch run SPEC.toml ...``."""

    def parse_args(self, ctx: click.Context, args: list[str]) -> list[str]:
        if args and args[0] not in self.commands and args[0] not in ("--help",):
            args = ["run", *args]
        return super().parse_args(ctx, args)


batch_app = typer.Typer(
    cls=_DefaultRunGroup,
    add_completion=False,
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    help="Run a batch spec (grid or samples) on a process pool or a Dask cluster; report on it.\n\n"
    "bas-acc batch SPEC.toml [--workers N | --scheduler ADDRESS] [--resume] [-o DIR]"
    " (the same as `batch run SPEC.toml ...`)\n\n"
    "bas-acc batch report RESULTS [--json]",
)


def _one_line(fn: Callable[..., Any]) -> Callable[..., Any]:
    """One line on stderr and exit 2 for bad input; 130/143 on SIGINT/SIGTERM (rows are kept)."""
    return one_line_errors(fn, note="finished runs are kept; --resume goes on")


@batch_app.command("run")
@_one_line
def batch_run_cmd(
    spec: Annotated[Path, typer.Argument(help="the batch spec (.toml)", show_default=False)],
    workers: Annotated[
        int | None, typer.Option(help="local worker processes (default: one per CPU)")
    ] = None,
    scheduler: Annotated[
        str | None, typer.Option(help="a Dask scheduler address, e.g. tcp://host:8786")
    ] = None,
    resume: Annotated[
        bool, typer.Option(help="continue DIR: run only what has no result yet")
    ] = False,
    retry_failed: Annotated[
        bool, typer.Option(help="with --resume, also rerun failed and timed-out runs")
    ] = False,
    out: Annotated[
        Path | None, typer.Option("-o", "--out", help="batch folder (default: logs/batch-NAME)")
    ] = None,
    dry_run: Annotated[
        bool, typer.Option(help="check and expand the spec, print the run count, run nothing")
    ] = False,
    as_json: Annotated[bool, typer.Option("--json", help="print one JSON summary object")] = False,
) -> None:
    """Run every run of a batch spec; one row per run in DIR/results.parquet and .csv."""
    from bas_acc.batch import load_batch_spec, run_batch
    from bas_acc.errors import ConfigError

    if workers is not None and scheduler is not None:
        raise ConfigError("give --workers or --scheduler, not both")
    if retry_failed and not resume:
        raise ConfigError("--retry-failed needs --resume")
    # every run is resolved and checked first: about 0.3 ms a run (a minute per 200 000)
    # a plugin's output (its import) goes to stderr: --json's stdout is one object
    with LazyStatus(f"checking the runs of {spec.name}"), stdout_to_stderr(as_json):
        plan = load_batch_spec(spec)
    for warning in plan.warnings:
        typer.echo(f"warning: {spec}: {warning}", err=True)
    if dry_run:
        summary = {"spec": str(spec), "name": plan.name, "runs": len(plan.runs),
                   "merged": plan.merged, "axes": list(plan.axes)}  # fmt: skip
        if as_json:
            print_json(summary)
        else:
            typer.echo(f"{spec}: {len(plan.runs)} runs over {', '.join(plan.axes) or 'no axes'}")
        return
    bar = LazyProgress(plan.name, unit="runs", after_s=0.0)
    try:
        # the pool stops its workers cleanly on a signal
        with stdout_to_stderr(as_json), signals_deferred() as stop:
            result = run_batch(
                plan, out, workers=workers, scheduler=scheduler, resume=resume,
                retry_failed=retry_failed,
                on_progress=lambda done, failed, total: bar.update(done, total, failed),
            )  # fmt: skip
    finally:
        bar.close()
    if as_json:
        print_json(result.to_dict())
    else:
        typer.echo(
            f"{result.runs} runs ({result.ran} run now, {result.skipped} already done): "
            f"{result.ok} ok, {result.failed} failed, {result.timeout} timed out"
            + (f", {result.missing} missing" if result.missing else "")
            + f" in {result.wall_s:.1f} s"
        )
        typer.echo(str(result.table))
    if stop.signum is not None:  # it came after the last run had finished
        raise Interrupted(stop.signum, f"after all {result.runs} runs")


@batch_app.command("report")
@_one_line
def batch_report_cmd(
    results: Annotated[
        Path, typer.Argument(help="a batch folder or its results.parquet", show_default=False)
    ],
    plots: Annotated[bool, typer.Option(help="write the PNG pictures next to the table")] = True,
    as_json: Annotated[bool, typer.Option("--json", help="print one JSON object")] = False,
) -> None:
    """Summarize a batch per controller and scenario: violation rate, min h, comfort."""
    from bas_acc.batch import batch_report

    report = batch_report(results, plots=plots)
    if as_json:
        print_json(report)
        return
    from rich import box
    from rich.console import Console
    from rich.table import Table

    def f(x: Any, nd: int = 3) -> str:
        return "—" if x is None else f"{x:.{nd}f}"

    headers = ("controller", "scenario", "runs", "ok", "viol.", "min h", "p5 h", "med. h",
               "|a|/g", "jerk", "min TTC", "TET", "ISO ok")  # fmt: skip
    rows = []
    for g in report["groups"]:
        rate = g["violation_rate"]
        iso = g.get("iso15622_ok_rate")
        h = g["min_h_m"]
        rows.append((
            g["controller"], g["scenario"], str(g["runs"]), str(g["ok"]),
            "—" if rate is None else f"{100 * rate:.0f}%",
            f(h["min"], 2), f(h["p5"], 2), f(h["median"], 2),
            f(g["max_abs_accel_g_median"]), f(g["rms_jerk_mps3_median"], 2),
            f(g.get("min_ttc_s_min"), 2), f(g.get("tet_s_median"), 2),
            "—" if iso is None else f"{100 * iso:.0f}%",
        ))  # fmt: skip
    table = Table(
        title=f"{report['results']}: {report['runs']} runs, {report['ok']} ok",
        caption="viol.: share of ok runs with a violation or a collision; "
        "h = D − τ·v \\[m]; |a|/g and RMS jerk \\[m/s³] are medians; min TTC \\[s] the "
        "smallest, TET \\[s] the median; ISO ok: share of ok runs inside the ISO 15622 envelope",
        box=box.SIMPLE_HEAD,
    )
    for i, name in enumerate(headers):
        width = max(len(name), *(len(r[i]) for r in rows)) if rows else len(name)
        table.add_column(name, justify="left" if i < 2 else "right", min_width=width)
    for r in rows:
        table.add_row(*r)
    console = Console()
    console.width = max(console.width, 2 + sum(c.min_width or 0 for c in table.columns)
                        + 3 * len(headers))  # fmt: skip
    console.print(table)
    for p in report["plots"]:
        console.print(p)


def main() -> None:
    """``python -m bas_acc.cli.batch`` (before ``batch`` is registered on ``bas-acc``)."""
    batch_app()


if __name__ == "__main__":
    main()
