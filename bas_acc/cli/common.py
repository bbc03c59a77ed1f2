"""What every ``bas-acc`` command shares: one-line errors, exit codes, signals, ``--json`` output.

Exit codes: 2 for bad input or an unwritable output (one ``error:`` line on
stderr, never a traceback), 130 for SIGINT and 143 for SIGTERM (one line, after
the work was stopped at a safe point and cleaned up; see :mod:`bas_acc.interrupt`).
"""

from __future__ import annotations

import functools
import json
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import typer

from bas_acc.errors import BasAccError, LogError
from bas_acc.interrupt import Interrupted, Stop, signal_name, signals_raise

__all__ = [
    "one_line_errors",
    "untrusted",
    "print_json",
    "run_app",
    "os_error_line",
    "run_inputs",
    "run_output",
    "raise_if_stopped",
]


def os_error_line(exc: OSError) -> str:
    """``'/x/results.csv': No space left on device``: the file(s) and the reason."""
    reason = exc.strerror or str(exc) or type(exc).__name__
    names = [f"'{n}'" for n in (exc.filename, exc.filename2) if n is not None]
    return f"{' -> '.join(names)}: {reason}" if names else reason


def untrusted(fn: Callable[..., Any]) -> Callable[..., Any]:
    """Turn an unexpected exception into a one-line :class:`LogError` (exit 2, no traceback).

    For commands that read a file given by the user (a log, a recording): untrusted input.
    """

    @functools.wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            return fn(*args, **kwargs)
        except (BasAccError, KeyboardInterrupt, typer.Exit):
            raise
        except Exception as exc:  # noqa: BLE001 - a log is untrusted input
            raise LogError(_unexpected(exc)) from exc

    return wrapper


def _unexpected(exc: BaseException) -> str:
    text = str(exc).splitlines()[0] if str(exc) else ""
    return (
        f"unexpected {type(exc).__name__} ({text}); please report it"
        if text
        else (f"unexpected {type(exc).__name__}; please report it")
    )


def one_line_errors(fn: Callable[..., Any], *, note: str = "") -> Callable[..., Any]:
    """Run a command with one-line errors: exit 2 for bad input, 130/143 for SIGINT/SIGTERM.

    A :class:`BasAccError` is its message's first line; an ``OSError`` (a file
    that cannot be written, a full disk) names the file and the reason. Inside,
    SIGINT and SIGTERM raise :class:`~bas_acc.interrupt.Interrupted` (code that
    must not be cut mid-way runs under :func:`~bas_acc.interrupt.signals_deferred`);
    the line says which signal, then ``note``: ``error: interrupted by SIGTERM (note)``.
    """

    @functools.wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            with signals_raise():
                return fn(*args, **kwargs)
        except BasAccError as exc:
            text = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            typer.echo(f"error: {text}", err=True)
            raise typer.Exit(2) from None
        except OSError as exc:  # the safety net: whatever was not checked before
            typer.echo(f"error: {os_error_line(exc)}", err=True)
            raise typer.Exit(2) from None
        except KeyboardInterrupt as exc:
            _interrupted(exc, note)
        except Exception as exc:  # a signal that some code wrapped (Python's __set_name__ does)
            cause = None if isinstance(exc, typer.Exit) else _wrapped_interrupt(exc)
            if cause is None:
                raise
            _interrupted(cause, note)

    return wrapper


def _interrupted(exc: KeyboardInterrupt, note: str) -> None:
    signum = exc.signum if isinstance(exc, Interrupted) else 2
    detail = exc.detail if isinstance(exc, Interrupted) else ""
    text = f"interrupted by {signal_name(signum)}" + (f" {detail}" if detail else "")
    typer.echo(f"error: {text}" + (f" ({note})" if note else ""), err=True)
    raise typer.Exit(128 + signum) from None


def _wrapped_interrupt(exc: BaseException) -> Interrupted | None:
    """The :class:`Interrupted` in ``exc``'s chain of causes and contexts, if any."""
    seen: set[int] = set()
    e: BaseException | None = exc
    while e is not None and id(e) not in seen:
        if isinstance(e, Interrupted):
            return e
        seen.add(id(e))
        e = e.__cause__ if e.__cause__ is not None or e.__suppress_context__ else e.__context__
    return None


def print_json(obj: Any) -> None:
    """Print one strict-JSON object on stdout (nothing else goes there)."""
    sys.stdout.write(json.dumps(obj, allow_nan=False) + "\n")


def run_app(app: typer.Typer, args: list[str] | None = None, prog_name: str | None = None) -> None:
    """Run ``app``; a usage error (unknown option, a mistyped value) is one line, exit 2.

    ``args`` and ``prog_name`` default to the process's (``sys.argv``), as a console script's.
    """
    from typer.exceptions import TyperException

    try:
        # click returns typer.Exit's code in this mode
        code = app(args=args, prog_name=prog_name, standalone_mode=False)
    except typer.Exit as exc:
        raise SystemExit(exc.exit_code) from None
    except typer.Abort:
        typer.echo("error: interrupted", err=True)
        raise SystemExit(130) from None
    except TyperException as exc:  # click's UsageError, BadParameter, NoSuchOption, ...
        if type(exc).__name__ == "NoArgsIsHelpError":
            exc.show()  # type: ignore[attr-defined]
        else:
            ctx = getattr(exc, "ctx", None)
            hint = f" (see '{ctx.command_path} --help')" if ctx is not None else ""
            typer.echo(f"error: {exc.format_message()}{hint}", err=True)  # type: ignore[attr-defined]
        raise SystemExit(getattr(exc, "exit_code", 2)) from None
    raise SystemExit(code if isinstance(code, int) else 0)


def run_inputs(cfg: Any, config: Path | None) -> list[Path]:
    """The files a run reads: its TOML, the SUMO config and what it names, a lead's file."""
    from bas_acc.errors import ConfigError

    files = [config] if config is not None else []
    try:
        if cfg.sumo_config:
            from bas_acc.cosim.scenarios import sumocfg_inputs

            files += [Path(cfg.sumo_config), *sumocfg_inputs(Path(cfg.sumo_config))]
        elif cfg.world != "analytic" and cfg.scenario:
            from bas_acc.cosim.scenarios import load_scenario

            files += list(load_scenario(cfg.scenario).files)
        if cfg.lead:
            from bas_acc.lead.parse import parse_lead_profile
            from bas_acc.lead.scripted import Recorded

            lead = parse_lead_profile(cfg.lead)
            if isinstance(lead, Recorded):  # a cycle CSV, a replayed log or OpenACC file
                files.append(Path(lead.path))
    except (ConfigError, OSError, TypeError, ValueError):  # the run reports bad input itself
        pass
    return files


def run_output(cfg: Any, config: Path | None = None) -> Path | None:
    """The log path of ``bas-acc run``, checked before anything starts (None: not recorded).

    ``cfg.out``, else ``logs/<time>-<scenario>-<controller>.mcap``; refused with
    one line if it cannot be written or is one of the run's input files.
    """
    from bas_acc.cosim.run import default_log_path
    from bas_acc.log.recorder import check_log_path

    if not getattr(cfg, "record", True):
        return None
    path = Path(cfg.out) if cfg.out else default_log_path(cfg)
    return check_log_path(path, inputs=run_inputs(cfg, config))


def raise_if_stopped(stop: Stop, outcome: Any) -> None:
    """After ``bas-acc run`` printed its summary: exit 130/143 if a signal stopped it."""
    if stop.signum is None:
        return
    exc = Interrupted(stop.signum)
    result = outcome.result
    where = f"at t={result.t_end:.2f} s" if result.reason == "interrupted" else "after the run"
    exc.detail = f"{where}; the log is complete: {outcome.path}" if outcome.path else where
    raise exc
