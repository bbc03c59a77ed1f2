"""What every ``bas-acc`` command shares: one-line errors with exit 2, and ``--json`` output."""

from __future__ import annotations

import functools
import json
import sys
from collections.abc import Callable
from typing import Any

import typer

from bas_acc.errors import BasAccError

__all__ = ["one_line_errors", "print_json", "run_app"]


def one_line_errors(
    fn: Callable[..., Any], *, interrupted: str = "interrupted"
) -> Callable[..., Any]:
    """Turn a :class:`BasAccError` into one line on stderr and exit 2; Ctrl-C into exit 130."""

    @functools.wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            return fn(*args, **kwargs)
        except BasAccError as exc:
            text = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            typer.echo(f"error: {text}", err=True)
            raise typer.Exit(2) from None
        except KeyboardInterrupt:
            typer.echo(f"error: {interrupted}", err=True)
            raise typer.Exit(130) from None

    return wrapper


def print_json(obj: Any) -> None:
    """Print one strict-JSON object on stdout (nothing else goes there)."""
    sys.stdout.write(json.dumps(obj, allow_nan=False) + "\n")


def run_app(app: typer.Typer) -> None:
    """Run ``app``; a usage error (unknown option, a mistyped value) is one line, exit 2."""
    from typer.exceptions import TyperException

    try:
        code = app(standalone_mode=False)  # click returns typer.Exit's code in this mode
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
