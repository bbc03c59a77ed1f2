"""What every test directory shares: ``cli``, the one way a test runs ``bas-acc``."""

from __future__ import annotations

import os
import subprocess
import sys
from collections.abc import Mapping
from typing import Any

import pytest
from click.testing import CliRunner, Result


class _ConsoleScript:
    """What the ``bas-acc`` console script runs (``run_app`` around the typer app), for CliRunner.

    CliRunner calls ``main(args, prog_name)`` of what it invokes; here that is the script's
    own error handling, so a usage error reads as it does in a terminal (one line, exit 2).
    """

    name = "bas-acc"

    def main(self, args: Any = (), prog_name: str | None = None, **extra: Any) -> None:
        from bas_acc.cli.commands import app
        from bas_acc.cli.common import run_app

        run_app(app, list(args), prog_name or self.name)


class Cli:
    """``cli("run", "--world", "analytic")``: ``bas-acc`` in this process, its output captured.

    Returns click's :class:`~click.testing.Result` (``exit_code``, ``stdout``, ``stderr``,
    ``output``); an exception that escapes the command is raised unless
    ``catch_exceptions``. ``cli.process(...)`` runs ``python -m bas_acc.cli`` as a real
    process instead (signals, file descriptors, the interpreter's exit), returning the
    :class:`subprocess.CompletedProcess` with text output.
    """

    def __init__(self) -> None:
        self._runner = CliRunner()
        self._script = _ConsoleScript()

    def __call__(
        self,
        *args: Any,
        env: Mapping[str, str | None] | None = None,
        input: str | None = None,
        catch_exceptions: bool = False,
    ) -> Result:
        return self._runner.invoke(
            self._script,  # type: ignore[arg-type]
            [str(a) for a in args],
            env=env,
            input=input,
            catch_exceptions=catch_exceptions,
        )

    def process(
        self,
        *args: Any,
        cwd: Any = None,
        env: Mapping[str, str] | None = None,
        timeout: float = 120,
    ) -> subprocess.CompletedProcess[str]:
        return subprocess.run(
            [sys.executable, "-m", "bas_acc.cli", *map(str, args)],
            cwd=cwd,
            env=None if env is None else {**os.environ, **env},
            capture_output=True,
            text=True,
            timeout=timeout,
        )


@pytest.fixture(scope="session")
def cli() -> Cli:
    """Run ``bas-acc`` as the console script does: ``cli("check", path)``, ``cli.process(...)``."""
    return Cli()
