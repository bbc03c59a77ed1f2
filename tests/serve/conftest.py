"""The real server: ``python -m bas_acc.cli serve`` as a subprocess on 127.0.0.1, a free port."""

from __future__ import annotations

import os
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


def create_token(data: Path, name: str) -> str:
    out = subprocess.run([*CLI, "token", "create", "--data", str(data), "--name", name],
                         capture_output=True, text=True, check=True, timeout=60)  # fmt: skip
    return out.stdout.strip().splitlines()[-1]


@dataclass
class Server:
    data: Path
    args: tuple[str, ...] = ()
    port: int = 0
    proc: subprocess.Popen | None = None
    tokens: dict[str, str] = field(default_factory=dict)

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


@pytest.fixture(scope="session")
def server(tmp_path_factory: pytest.TempPathFactory):
    """One server for the API tests: two workers, tokens for alice and bob."""
    data = tmp_path_factory.mktemp("serve-data")
    srv = Server(data, ("--workers", "2", "--max-body", "4096"))
    srv.tokens = {"alice": create_token(data, "alice")}  # by the command line
    from bas_acc.serve.db import Store, default_url

    store = Store(default_url(data))  # the same database, in this process
    srv.tokens["bob"] = store.create_token("bob")[1]
    store.close()
    srv.start()
    yield srv
    code = srv.stop()
    assert code == 0, code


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
