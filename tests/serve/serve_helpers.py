"""The real server: ``python -m bas_acc.cli serve`` as a subprocess on 127.0.0.1, a free port.

Helpers of tests/serve (imported by name; conftest.py holds only the fixtures).
"""

from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import httpx
import pytest

CLI = [sys.executable, "-m", "bas_acc.cli"]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def create_token(data: Path, name: str, db: tuple[str, ...] = ()) -> str:
    out = subprocess.run([*CLI, "token", "create", "--data", str(data), "--name", name, *db],
                         capture_output=True, text=True, check=True, timeout=60)  # fmt: skip
    return out.stdout.strip().splitlines()[-1]


@dataclass
class Server:
    data: Path
    args: tuple[str, ...] = ()
    port: int = 0
    proc: subprocess.Popen | None = None
    tokens: dict[str, str] = field(default_factory=dict)
    backend: str = "sqlite"
    database: str = ""  # the SQLAlchemy URL of its records

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.port}"

    def start(self, timeout: float = 60.0) -> Server:
        self.port = free_port()
        cmd = [*CLI, "serve", "--data", str(self.data), "--port", str(self.port), *self.args]
        self.proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stderr=subprocess.PIPE)
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                raise AssertionError(f"server exited {self.proc.returncode}: "
                                     f"{self.proc.stderr.read().decode()}")  # fmt: skip
            try:
                if httpx.get(self.url + "/health", timeout=1.0).status_code == 200:
                    return self
            except httpx.TransportError:
                pass
            time.sleep(0.1)
        raise AssertionError("server did not answer /health")

    def client(self, who: str | None = "alice") -> httpx.Client:
        headers = {"Authorization": f"Bearer {self.tokens[who]}"} if who else {}
        return httpx.Client(base_url=self.url, headers=headers, timeout=30.0)

    def kill(self) -> None:
        """SIGKILL: no shutdown code runs."""
        assert self.proc is not None
        self.proc.send_signal(signal.SIGKILL)
        self.proc.wait(10)

    def stop(self) -> int:
        assert self.proc is not None
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(20)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(5)
        self.proc.stderr.close()
        return self.proc.returncode


def wait_for(client: httpx.Client, path: str, statuses=("done", "failed", "cancelled"),
             timeout: float = 60.0) -> dict:  # fmt: skip
    deadline = time.monotonic() + timeout
    while True:
        job = client.get(path).json()
        if job["status"] in statuses:
            return job
        if time.monotonic() > deadline:
            raise AssertionError(f"{path} still {job['status']} after {timeout} s: {job}")
        time.sleep(0.1)


def _pg_bin() -> Path | None:
    found = shutil.which("initdb")
    if found:
        return Path(found).parent
    versions = sorted(Path("/usr/lib/postgresql").glob("*/bin/initdb"))
    return versions[-1].parent if versions else None


class Postgres:
    """A PostgreSQL cluster of the tests' own (Debian's postgresql), on a free port."""

    def __init__(self, root: Path) -> None:
        self.bin = _pg_bin()
        self.root, self.port = root, free_port()
        self.count = 0
        as_root = os.geteuid() == 0
        self.prefix = ["runuser", "-u", "postgres", "--"] if as_root else []
        if as_root:
            shutil.chown(root, "postgres")
        self._pg("initdb", "-D", str(root / "db"), "-U", "bas", "--auth=trust", "-E", "UTF8")
        opts = f"-k {root} -p {self.port} -c listen_addresses=127.0.0.1 -c fsync=off"
        self._pg("pg_ctl", "-D", str(root / "db"), "-o", opts, "-l", str(root / "log"), "-w",
                 "start")  # fmt: skip

    def _pg(self, tool: str, *args: str) -> None:
        subprocess.run([*self.prefix, str(self.bin / tool), *args], check=True,
                       capture_output=True, timeout=120)  # fmt: skip

    def new_database(self) -> str:
        """A new empty database; its SQLAlchemy URL."""
        import psycopg

        self.count += 1
        name = f"serve{self.count}"
        with psycopg.connect(f"host=127.0.0.1 port={self.port} user=bas dbname=postgres",
                             autocommit=True) as conn:  # fmt: skip
            conn.execute(f"CREATE DATABASE {name}")
        return f"postgresql+psycopg://bas@127.0.0.1:{self.port}/{name}"

    def stop(self) -> None:
        self._pg("pg_ctl", "-D", str(self.root / "db"), "-m", "immediate", "stop")


BACKENDS = ["sqlite", "postgresql"]


def database_args(backend: str, request: pytest.FixtureRequest) -> tuple[str, ...]:
    """``--database URL`` for PostgreSQL (a new database), nothing for SQLite in --data."""
    if backend == "sqlite":
        return ()
    return ("--database", request.getfixturevalue("postgres").new_database())


def worker_pids_of(pid: int) -> list[int]:
    """The batch workers started by process ``pid`` (their parent is it)."""
    out = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text()
            cmd = (entry / "cmdline").read_bytes()
        except OSError:
            continue
        ppid = int(stat.rsplit(")", 1)[1].split()[1])
        if ppid == pid and b"bas_acc.batch.worker" in cmd:
            out.append(int(entry.name))
    return out


def alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    stat = Path(f"/proc/{pid}/stat").read_text()
    return stat.rsplit(")", 1)[1].split()[0] != "Z"
