"""The serve and token commands: light to list, one line for bad options."""

from __future__ import annotations

import subprocess
import sys

import pytest
from serve_helpers import CLI

WEB = ("fastapi", "uvicorn", "sqlalchemy", "starlette")


def test_the_command_line_does_not_load_the_web_server():
    code = ("import sys; from bas_acc.cli.commands import app; "
            f"print(','.join(m for m in {WEB!r} if m in sys.modules))")  # fmt: skip
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["serve", "--port", "70000"], "error: port must be in [0, 65535], got port=70000"),
        (["serve", "--max-duration", "0"], "error: max-duration must be > 0 s, got max_duration=0"),
        (["token", "create", "--name", "x", "--database", "nope"],
         "error: database must be a URL such as sqlite:///x.db, got 'nope'"),
    ],
)  # fmt: skip
def test_bad_options_are_one_line(args, message, tmp_path):
    out = subprocess.run([*CLI, *args, "--data", str(tmp_path / "d")], capture_output=True,
                         text=True, timeout=60)  # fmt: skip
    assert out.returncode == 2
    assert out.stderr.strip() == message
    assert not (tmp_path / "d").exists()  # nothing made


def test_one_server_per_data_folder(server):
    out = subprocess.run([*CLI, "serve", "--data", str(server.data), "--port", "0"],
                         capture_output=True, text=True, timeout=60)  # fmt: skip
    assert out.returncode == 2
    assert out.stderr.strip() == f"error: data '{server.data}' is in use by another bas-acc serve"


def test_a_port_in_use_is_one_line(server, tmp_path):
    args = ["serve", "--data", str(tmp_path / "d"), "--port", str(server.port)]
    out = subprocess.run([*CLI, *args], capture_output=True, text=True, timeout=60)
    assert out.returncode == 2
    assert out.stderr.strip() == (
        f"error: cannot listen on 127.0.0.1:{server.port}: Address already in use"
    )
