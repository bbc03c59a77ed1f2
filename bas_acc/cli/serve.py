"""``bas-acc serve`` (the HTTP service) and ``bas-acc token create`` (its API tokens).

Registered on the app with ``app.command("serve")(serve_cmd)`` and
``app.add_typer(token_app, name="token")``. fastapi, uvicorn and sqlalchemy are
imported inside the commands, so ``bas-acc --help`` stays light.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import typer

from bas_acc.cli.common import one_line_errors

__all__ = ["serve_cmd", "token_app", "token_create_cmd"]

_DATA_HELP = "the server's data folder: its database (bas_acc.db), job logs, tables, plots"
_DB_HELP = "a SQLAlchemy database URL (default: SQLite in --data), e.g. postgresql://…"

token_app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    help="API tokens of `bas-acc serve`: create one per user or CI.",
)


def _database(data: Path, database: str | None) -> str:
    from bas_acc.errors import ConfigError
    from bas_acc.serve.db import default_url

    if database is not None:
        if "://" not in database:
            raise ConfigError(f"database must be a URL such as sqlite:///x.db, got {database!r}")
        return database
    if data.exists() and not data.is_dir():
        raise ConfigError(f"data must be a folder, got data='{data}' (a file)")
    data.mkdir(parents=True, exist_ok=True)
    return default_url(data)


def _lock(data: Path) -> Any:
    """Hold ``DATA/.serve.lock``: one server per data folder (it requeues what it finds running)."""
    import fcntl

    from bas_acc.errors import ConfigError

    handle = (data / ".serve.lock").open("a+")
    try:
        fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        handle.close()
        raise ConfigError(f"data '{data}' is in use by another bas-acc serve") from None
    return handle


@token_app.command("create")
@one_line_errors
def token_create_cmd(
    name: Annotated[str, typer.Option(help="who the token is for (a person, a CI)")],
    data: Annotated[Path, typer.Option(help=_DATA_HELP)] = Path("bas-acc-data"),
    database: Annotated[str | None, typer.Option(help=_DB_HELP)] = None,
) -> None:
    """Create an API token; it is printed once, as the last line, and stored hashed."""
    from bas_acc.errors import ConfigError

    if not name.strip() or len(name) > 200:
        raise ConfigError(f"name must be 1 to 200 characters, got name={name!r}")
    from bas_acc.serve.db import open_store

    store = open_store(_database(data, database))
    try:
        token_id, secret = store.create_token(name)
    finally:
        store.close()
    typer.echo(f"token {token_id} for {name!r} (shown once; send it as Authorization: Bearer …):")
    typer.echo(secret)


@one_line_errors
def serve_cmd(
    host: Annotated[str, typer.Option(help="address to listen on")] = "127.0.0.1",
    port: Annotated[int, typer.Option(help="TCP port")] = 8000,
    data: Annotated[Path, typer.Option(help=_DATA_HELP)] = Path("bas-acc-data"),
    workers: Annotated[
        int | None, typer.Option(help="worker processes for runs (default: one per CPU)")
    ] = None,
    database: Annotated[str | None, typer.Option(help=_DB_HELP)] = None,
    dask: Annotated[
        str | None, typer.Option(help="run jobs on this Dask scheduler, e.g. tcp://host:8786")
    ] = None,
    max_duration: Annotated[
        float, typer.Option(help="refuse a run longer than this [s simulated]")
    ] = 3600.0,
    max_steps: Annotated[
        int, typer.Option(help="refuse a run of more steps (duration/dt)")
    ] = 1_000_000,
    max_body: Annotated[
        int, typer.Option(help="refuse a request body larger than this [bytes]")
    ] = 1 << 20,
) -> None:
    """Serve runs and batches over HTTP (OpenAPI at /openapi.json); jobs survive a restart."""
    from bas_acc.batch.pool import default_workers
    from bas_acc.config import MAX_WORKERS
    from bas_acc.errors import ConfigError

    if workers is not None and dask is not None:
        raise ConfigError("give --workers or --dask, not both")
    if not 0 <= port <= 65535:
        raise ConfigError(f"port must be in [0, 65535], got port={port}")
    if workers is not None and not 1 <= workers <= MAX_WORKERS:
        raise ConfigError(f"workers must be in [1, {MAX_WORKERS}], got workers={workers}")
    if not max_duration > 0:
        raise ConfigError(f"max-duration must be > 0 s, got max_duration={max_duration:g}")
    if max_steps < 1:
        raise ConfigError(f"max-steps must be >= 1, got max_steps={max_steps}")
    if max_body < 1024:
        raise ConfigError(f"max-body must be at least 1024 bytes, got max_body={max_body}")
    url = _database(data, database)
    data.mkdir(parents=True, exist_ok=True)
    lock = _lock(data)  # held until this process ends, however it ends
    from bas_acc.serve.db import open_store

    open_store(url).close()  # a database that cannot be opened is one line, before serving
    import socket

    import uvicorn

    from bas_acc.interrupt import Interrupted
    from bas_acc.serve.app import Settings, create_app

    settings = Settings(
        data=data.resolve(), database=url, workers=workers or default_workers(),
        max_duration=max_duration, max_steps=max_steps, max_body=max_body, dask=dask,
    )  # fmt: skip
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    sock = socket.socket(family, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        sock.bind((host, port))  # here, so that a port in use is one line before anything runs
    except OSError as exc:
        sock.close()
        raise ConfigError(f"cannot listen on {host}:{port}: {exc.strerror or exc}") from None
    port = sock.getsockname()[1]  # --port 0: the one the system chose
    where = f"Dask at {dask}" if dask else f"{settings.workers} workers"
    typer.echo(f"serving {data} on http://{host}:{port} ({where})", err=True)
    server = uvicorn.Server(
        uvicorn.Config(create_app(settings), log_level="warning", access_log=False)
    )
    try:
        server.run(sockets=[sock])
    except Interrupted:  # uvicorn raises the SIGINT/SIGTERM it stopped on again: done
        typer.echo(f"stopped: {data} keeps the jobs; queued and running ones go on at the "
                   "next start", err=True)  # fmt: skip
    finally:
        sock.close()
        lock.close()
