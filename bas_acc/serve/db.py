"""The server's records: tokens and jobs, in SQLite by default or any SQLAlchemy URL.

A job is a run or a batch, owned by the token that submitted it; its state
(``queued``, ``running``, ``done``, ``failed``, ``cancelled``) lives here, so a
server that is killed and started again on the same database finds every job
it accepted. State changes are conditional updates (``UPDATE … WHERE status =
'queued'``), so two server processes on one PostgreSQL database never run a job
twice.
"""

from __future__ import annotations

import datetime as _dt
import json
import secrets
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from sqlalchemy import (
    DateTime,
    Float,
    ForeignKey,
    Integer,
    String,
    Text,
    create_engine,
    event,
    select,
    update,
)
from sqlalchemy.orm import DeclarativeBase, Mapped, Session, mapped_column, sessionmaker

from bas_acc.serve.tokens import new_secret, same_hash, token_hash

__all__ = ["STATUSES", "FINISHED", "JobRecord", "Store", "default_url", "open_store"]

STATUSES = ("queued", "running", "done", "failed", "cancelled")
FINISHED = ("done", "failed", "cancelled")
DB_NAME = "bas_acc.db"


def _now() -> _dt.datetime:
    return _dt.datetime.now(_dt.UTC).replace(tzinfo=None)


class _Base(DeclarativeBase):
    pass


class _Token(_Base):
    __tablename__ = "tokens"

    id: Mapped[int] = mapped_column(Integer, primary_key=True, autoincrement=True)
    name: Mapped[str] = mapped_column(String(200))
    hash: Mapped[str] = mapped_column(String(64), unique=True, index=True)
    created_at: Mapped[_dt.datetime] = mapped_column(DateTime, default=_now)


class _Job(_Base):
    __tablename__ = "jobs"

    id: Mapped[str] = mapped_column(String(32), primary_key=True)
    kind: Mapped[str] = mapped_column(String(10))  # run | batch
    owner: Mapped[int] = mapped_column(ForeignKey("tokens.id"), index=True)
    status: Mapped[str] = mapped_column(String(10), index=True, default="queued")
    progress: Mapped[float] = mapped_column(Float, default=0.0)
    reason: Mapped[str | None] = mapped_column(Text, nullable=True)
    spec: Mapped[str] = mapped_column(Text)  # a run's keys as JSON, a batch's TOML
    counts: Mapped[str | None] = mapped_column(Text, nullable=True)  # a batch's, as JSON
    attempts: Mapped[int] = mapped_column(Integer, default=0)
    created_at: Mapped[_dt.datetime] = mapped_column(DateTime, default=_now, index=True)
    started_at: Mapped[_dt.datetime | None] = mapped_column(DateTime, nullable=True)
    finished_at: Mapped[_dt.datetime | None] = mapped_column(DateTime, nullable=True)


@dataclass(frozen=True)
class JobRecord:
    """A job as read from the database (detached from any session)."""

    id: str
    kind: str
    owner: int
    status: str
    progress: float
    reason: str | None
    spec: str
    counts: dict[str, Any] | None
    attempts: int
    created_at: _dt.datetime
    started_at: _dt.datetime | None
    finished_at: _dt.datetime | None

    @classmethod
    def of(cls, row: _Job) -> JobRecord:
        """The record of an ORM row."""
        return cls(
            id=row.id, kind=row.kind, owner=row.owner, status=row.status,
            progress=row.progress, reason=row.reason, spec=row.spec,
            counts=None if row.counts is None else json.loads(row.counts),
            attempts=row.attempts, created_at=row.created_at, started_at=row.started_at,
            finished_at=row.finished_at,
        )  # fmt: skip


def default_url(data: str | Path) -> str:
    """``sqlite:///DIR/bas_acc.db``: the database of a data folder."""
    return f"sqlite:///{Path(data).resolve() / DB_NAME}"


def _driver_url(url: str) -> str:
    """``postgresql://`` as ``postgresql+psycopg://`` (the driver bas_acc's extra installs)."""
    return (
        "postgresql+psycopg://" + url[len("postgresql://") :]
        if url.startswith("postgresql://")
        else url
    )


def open_store(url: str) -> Store:
    """The store at ``url``, its tables made; one :class:`ConfigError` line if it cannot open."""
    from sqlalchemy.engine import make_url
    from sqlalchemy.exc import ArgumentError, SQLAlchemyError

    from bas_acc.errors import ConfigError

    try:
        shown = make_url(_driver_url(url)).render_as_string(hide_password=True)
    except ArgumentError:
        raise ConfigError(f"database must be a SQLAlchemy URL, got {url!r}") from None
    try:
        return Store(url)
    except (SQLAlchemyError, ModuleNotFoundError) as exc:
        text = " ".join(str(exc).split())[:300]
        raise ConfigError(f"cannot open the database {shown}: {text}") from None


class Store:
    """The tokens and jobs of one database (``url``: any SQLAlchemy URL)."""

    def __init__(self, url: str) -> None:
        url = _driver_url(url)
        self.url = url
        sqlite = url.startswith("sqlite")
        args = {"check_same_thread": False, "timeout": 30} if sqlite else {}
        self.engine = create_engine(url, connect_args=args, pool_pre_ping=not sqlite)
        if sqlite:
            event.listen(self.engine, "connect", _sqlite_pragmas)
        self._session = sessionmaker(self.engine, expire_on_commit=False)
        _Base.metadata.create_all(self.engine)

    @contextmanager
    def session(self) -> Iterator[Session]:
        """A session committed on success, rolled back on an exception."""
        with self._session.begin() as s:
            yield s

    def close(self) -> None:
        """Release the connections."""
        self.engine.dispose()

    # -- tokens --------------------------------------------------------------------------

    def create_token(self, name: str) -> tuple[int, str]:
        """A new token for ``name``: its id and the secret (shown once, stored hashed)."""
        secret = new_secret()
        with self.session() as s:
            row = _Token(name=name, hash=token_hash(secret))
            s.add(row)
            s.flush()
            return row.id, secret

    def token_owner(self, secret: str) -> int | None:
        """The id of the token whose secret this is, else None."""
        digest = token_hash(secret)
        with self.session() as s:
            row = s.scalars(select(_Token).where(_Token.hash == digest)).first()
            if row is None or not same_hash(row.hash, digest):
                return None
            return row.id

    # -- jobs ----------------------------------------------------------------------------

    def add_job(self, kind: str, owner: int, spec: str) -> str:
        """Queue a new job; its id (16 hex digits)."""
        job_id = secrets.token_hex(8)
        with self.session() as s:
            s.add(_Job(id=job_id, kind=kind, owner=owner, spec=spec, status="queued"))
        return job_id

    def job(self, job_id: str, owner: int | None = None) -> JobRecord | None:
        """The job ``job_id`` (of ``owner`` when given), else None."""
        with self.session() as s:
            row = s.get(_Job, job_id)
            if row is None or (owner is not None and row.owner != owner):
                return None
            return JobRecord.of(row)

    def jobs(
        self, owner: int | None = None, kind: str | None = None, status: str | None = None
    ) -> list[JobRecord]:
        """Jobs, oldest first, of ``owner``/``kind``/``status`` when given."""
        q = select(_Job).order_by(_Job.created_at, _Job.id)
        if owner is not None:
            q = q.where(_Job.owner == owner)
        if kind is not None:
            q = q.where(_Job.kind == kind)
        if status is not None:
            q = q.where(_Job.status == status)
        with self.session() as s:
            return [JobRecord.of(r) for r in s.scalars(q)]

    def _move(self, job_id: str, frm: tuple[str, ...], **values: Any) -> bool:
        """Set ``values`` on the job if its status is one of ``frm``; whether it was."""
        with self.session() as s:
            res = s.execute(
                update(_Job).where(_Job.id == job_id, _Job.status.in_(frm)).values(**values)
            )
            return res.rowcount == 1  # type: ignore[attr-defined]

    def claim(self, job_id: str) -> bool:
        """``queued`` → ``running``; False if someone else took or cancelled it."""
        return self._move(
            job_id, ("queued",), status="running", started_at=_now(), attempts=_Job.attempts + 1
        )

    def progress(self, job_id: str, progress: float, counts: dict[str, Any] | None = None) -> None:
        """Record a running job's progress (0–1) and, for a batch, its counts."""
        values: dict[str, Any] = {"progress": max(0.0, min(1.0, progress))}
        if counts is not None:
            values["counts"] = json.dumps(counts)
        self._move(job_id, ("running",), **values)

    def finish(self, job_id: str, status: str, reason: str | None = None) -> bool:
        """``running`` → ``done``/``failed``/``cancelled``."""
        values: dict[str, Any] = {"status": status, "reason": reason, "finished_at": _now()}
        if status == "done":
            values["progress"] = 1.0
        return self._move(job_id, ("running",), **values)

    def cancel(self, job_id: str) -> str | None:
        """Cancel a queued job at once; a running one is for the runner to stop.

        Returns the status it had (``queued``, ``running``, or a finished one: unchanged).
        """
        if self._move(job_id, ("queued",), status="cancelled", finished_at=_now(),
                      reason="cancelled before it started"):  # fmt: skip
            return "queued"
        job = self.job(job_id)
        return None if job is None else job.status

    def requeue(self, job_id: str) -> bool:
        """``running`` → ``queued``: it starts again from the beginning."""
        return self._move(job_id, ("running",), status="queued", progress=0.0, started_at=None)

    def requeue_unfinished(self) -> list[str]:
        """On start: every ``running`` job (its server died) goes back to ``queued``."""
        running = [j.id for j in self.jobs(status="running")]
        return [job_id for job_id in running if self.requeue(job_id)]


def _sqlite_pragmas(dbapi_connection: Any, _record: Any) -> None:
    """WAL: readers never wait for the runner's writes; a crash loses no committed job."""
    cur = dbapi_connection.cursor()
    cur.execute("PRAGMA journal_mode=WAL")
    cur.execute("PRAGMA synchronous=NORMAL")
    cur.execute("PRAGMA foreign_keys=ON")
    cur.close()
