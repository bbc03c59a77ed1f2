"""bas_acc.cli.logs: the five commands as plain typer functions, light to import."""

from __future__ import annotations

import subprocess
import sys

import typer
from typer.testing import CliRunner

from bas_acc.cli.logs import (
    LOG_COMMANDS,
    check_cmd,
    export_cmd,
    inspect_cmd,
    layout_cmd,
    plot_cmd,
)


def test_commands_register_on_any_typer_app():
    assert LOG_COMMANDS == {
        "inspect": inspect_cmd,
        "check": check_cmd,
        "plot": plot_cmd,
        "export": export_cmd,
        "layout": layout_cmd,
    }
    app = typer.Typer()
    for name, fn in LOG_COMMANDS.items():
        app.command(name)(fn)
    runner = CliRunner()
    for name, words in {
        "inspect": "--json",
        "check": "--junit",
        "plot": "--out",
        "export": "--format",
        "layout": "--out",
    }.items():
        res = runner.invoke(app, [name, "--help"])
        assert res.exit_code == 0, res.output
        assert words in res.stdout


def test_missing_argument_is_a_usage_error_exit_2(cli):
    for args in (["check"], ["plot", "x.mcap"]):  # no log; no -o
        res = cli(*args)
        assert res.exit_code == 2 and res.stdout == "", res.output
        assert res.stderr.startswith("error: Missing ") and res.stderr.count("\n") == 1
        assert res.stderr.endswith(f"(see 'bas-acc {args[0]} --help')\n"), res.stderr


def test_import_is_light():
    code = (
        "import sys, bas_acc.cli.logs; "
        "print(sorted(m for m in ('matplotlib', 'pyarrow', 'junitparser', 'mcap', 'rich')"
        " if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
