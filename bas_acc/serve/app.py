"""The FastAPI application of ``bas-acc serve``: jobs as resources, results as sub-resources.

Every route but ``/health`` needs ``Authorization: Bearer TOKEN``; a token sees
only its own jobs (another's id is 404, as one that does not exist). A run is
posted as JSON (the flat keys of a run TOML), a batch as its TOML spec
(``Content-Type: application/toml``); both are checked completely before
anything is queued, and bad input is 422 with the one-line message the command
line prints. The OpenAPI description is at ``/openapi.json``.
"""

from __future__ import annotations

import json
import re
import threading
from collections.abc import AsyncIterator, Awaitable, Callable
from contextlib import asynccontextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from fastapi import Depends, FastAPI, HTTPException, Request
from fastapi.responses import FileResponse, HTMLResponse, RedirectResponse
from starlette.concurrency import run_in_threadpool
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from bas_acc.errors import BasAccError
from bas_acc.serve import results
from bas_acc.serve.checks import Limits, check_batch_text, resolve_client_run
from bas_acc.serve.db import JobRecord, Store
from bas_acc.serve.jobs import Runner
from bas_acc.serve.page import COOKIE, JOBS_PAGE, LOGIN_PAGE
from bas_acc.serve.task import LOG_NAME

__all__ = ["Settings", "create_app"]

_ID = re.compile(r"^[0-9a-f]{16}$")
_PLOT_LOCK = threading.Lock()  # matplotlib draws one figure at a time


@dataclass(frozen=True)
class Settings:
    """What ``bas-acc serve`` was started with."""

    data: Path
    database: str
    workers: int = 1
    max_duration: float = 3600.0
    max_steps: int = 1_000_000
    max_body: int = 1 << 20  # [bytes]
    dask: str | None = None  # a Dask scheduler address: jobs run on that cluster


class _BodyLimit:
    """Refuse a request body larger than ``limit`` bytes with 413, declared or streamed."""

    def __init__(self, app: ASGIApp, limit: int) -> None:
        self.app, self.limit = app, limit

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        declared = dict(scope.get("headers") or []).get(b"content-length")
        if declared is not None and declared.isdigit() and int(declared) > self.limit:
            await self._refuse(send)
            return
        seen = 0

        async def counted() -> Message:
            nonlocal seen
            message = await receive()
            if message["type"] == "http.request":
                seen += len(message.get("body", b""))
                if seen > self.limit:
                    raise _TooLarge
            return message

        try:
            await self.app(scope, counted, send)
        except _TooLarge:
            await self._refuse(send)

    async def _refuse(self, send: Send) -> None:
        body = json.dumps({"detail": f"request body must be at most {self.limit} bytes"}).encode()
        await send({"type": "http.response.start", "status": 413,
                    "headers": [(b"content-type", b"application/json"),
                                (b"content-length", str(len(body)).encode())]})  # fmt: skip
        await send({"type": "http.response.body", "body": body})


class _TooLarge(Exception):
    pass


def _iso(t: Any) -> str | None:
    return None if t is None else t.isoformat(timespec="seconds") + "Z"


def _job_json(job: JobRecord) -> dict[str, Any]:
    out: dict[str, Any] = {
        "id": job.id,
        "kind": job.kind,
        "status": job.status,
        "progress": round(job.progress, 6),
        "reason": job.reason,
        "attempts": job.attempts,
        "created_at": _iso(job.created_at),
        "started_at": _iso(job.started_at),
        "finished_at": _iso(job.finished_at),
    }
    if job.kind == "batch":
        out["counts"] = job.counts
    return out


def _unprocessable(exc: BaseException) -> HTTPException:
    text = str(exc).strip().splitlines()
    return HTTPException(422, text[0] if text else type(exc).__name__)


def create_app(settings: Settings) -> FastAPI:
    """The application; its lifespan opens the database and runs the job runner."""
    limits = Limits(max_duration=settings.max_duration, max_steps=settings.max_steps)
    state: dict[str, Any] = {}

    @asynccontextmanager
    async def lifespan(_app: FastAPI) -> AsyncIterator[None]:
        store = Store(settings.database)
        runner = Runner(
            store, settings.data, workers=settings.workers, limits=limits, dask=settings.dask
        ).start()
        state.update(store=store, runner=runner)
        try:
            yield
        finally:
            await run_in_threadpool(runner.stop)
            store.close()

    app = FastAPI(
        title="bas_acc",
        summary="Adaptive cruise control co-simulation runs and batches as jobs",
        lifespan=lifespan,
    )

    def store() -> Store:
        return state["store"]

    def owner(request: Request) -> int:
        scheme, _, secret = request.headers.get("authorization", "").partition(" ")
        who = store().token_owner(secret.strip()) if scheme.lower() == "bearer" else None
        if who is None and "authorization" not in request.headers and COOKIE in request.cookies:
            who = store().token_owner(request.cookies[COOKIE])  # the web page's session
        if who is None:
            raise HTTPException(
                401, "a valid token is needed: Authorization: Bearer TOKEN (bas-acc token create)",
                headers={"WWW-Authenticate": "Bearer"},
            )  # fmt: skip
        return who

    def job_of(kind: str, job_id: str, who: int) -> JobRecord:
        job = store().job(job_id, who) if _ID.match(job_id) else None
        if job is None or job.kind != kind:
            raise HTTPException(404, f"no {kind} {job_id!r}")
        return job

    def done_run(job_id: str, who: int) -> Path:
        job = job_of("run", job_id, who)
        if job.status != "done":
            why = f": {job.reason}" if job.reason else ""
            raise HTTPException(409, f"run {job_id} is {job.status}{why}; its results come once "
                                     "it is done")  # fmt: skip
        return state["runner"].run_folder(job_id)

    async def computed(fn: Callable[[], Awaitable[Any]] | Callable[[], Any]) -> Any:
        try:
            return await run_in_threadpool(fn)
        except BasAccError as exc:
            raise _unprocessable(exc) from None

    @app.get("/health")
    def health() -> dict[str, Any]:
        """Liveness: no token needed."""
        import bas_acc

        return {"status": "ok", "version": bas_acc.__version__}

    # -- the web page --------------------------------------------------------------------

    def login_page(message: str = "", status: int = 200) -> HTMLResponse:
        text = f'<p id="message" class="failed">{message}</p>' if message else ""
        return HTMLResponse(LOGIN_PAGE.replace("__MESSAGE__", text), status_code=status)

    def signed_in(request: Request, secret: str) -> RedirectResponse:
        response = RedirectResponse("/", status_code=303)
        response.set_cookie(COOKIE, secret, httponly=True, samesite="strict",
                            secure=request.url.scheme == "https")  # fmt: skip
        return response

    @app.get("/", response_class=HTMLResponse, include_in_schema=False)
    def page(request: Request, token: str | None = None) -> Any:
        """The jobs of the signed-in token; the sign-in form otherwise."""
        if token is not None:  # /?token=: for scripts and bookmarks, then the cookie
            if store().token_owner(token) is None:
                return login_page("That token is not valid.", 401)
            return signed_in(request, token)
        secret = request.cookies.get(COOKIE)
        if secret is None or store().token_owner(secret) is None:
            return login_page()
        return HTMLResponse(JOBS_PAGE)

    @app.post("/login", include_in_schema=False)
    async def login(request: Request) -> Any:
        """The sign-in form: a valid token becomes the session cookie."""
        from urllib.parse import parse_qs

        form = parse_qs((await request.body()).decode(errors="replace"))
        secret = (form.get("token") or [""])[0].strip()
        if not secret or store().token_owner(secret) is None:
            return login_page("That token is not valid.", 401)
        return signed_in(request, secret)

    @app.get("/logout", include_in_schema=False)
    def logout() -> RedirectResponse:
        """Forget the session cookie."""
        response = RedirectResponse("/", status_code=303)
        response.delete_cookie(COOKIE)
        return response

    # -- runs ----------------------------------------------------------------------------

    @app.post(
        "/runs",
        status_code=202,
        openapi_extra={"requestBody": {"required": True, "content": {"application/json": {
            "schema": {"type": "object", "description": "the flat keys of a run TOML"}}}}},
    )  # fmt: skip
    async def submit_run(request: Request, who: int = Depends(owner)) -> dict[str, Any]:
        """Queue one run; 422 names the field of a bad configuration."""
        kind = request.headers.get("content-type", "application/json").split(";")[0].strip()
        if kind not in ("application/json", ""):
            raise HTTPException(415, f"POST /runs takes JSON (application/json), got {kind!r}")
        body = await request.body()
        try:
            keys = json.loads(body)
        except ValueError as exc:
            raise HTTPException(400, f"the body is not valid JSON: {exc}") from None
        if not isinstance(keys, dict):
            raise HTTPException(
                422, f"a run is a JSON object of run keys, got a {type(keys).__name__}"
            )
        _, warned = await computed(lambda: resolve_client_run(keys, limits))
        job_id = await run_in_threadpool(store().add_job, "run", who, json.dumps(keys))
        return {"id": job_id, "status": "queued", "warnings": warned}

    @app.get("/runs")
    def list_runs(who: int = Depends(owner)) -> dict[str, Any]:
        """The runs of the token, oldest first."""
        return {"runs": [_job_json(j) for j in store().jobs(who, kind="run")]}

    @app.get("/runs/{job_id}")
    def get_run(job_id: str, who: int = Depends(owner)) -> dict[str, Any]:
        """A run's status (queued, running, done, failed, cancelled), progress and reason."""
        return _job_json(job_of("run", job_id, who))

    @app.delete("/runs/{job_id}", status_code=202)
    def cancel_run(job_id: str, who: int = Depends(owner)) -> dict[str, Any]:
        """Cancel a queued run, or stop a running one after its current step."""
        job = job_of("run", job_id, who)
        was = store().cancel(job.id)
        if was == "running":
            state["runner"].cancel(job.id)
        elif was != "queued":
            raise HTTPException(409, f"run {job_id} is already {was}")
        return _job_json(job_of("run", job_id, who))

    @app.get("/runs/{job_id}/summary")
    async def run_summary(job_id: str, who: int = Depends(owner)) -> dict[str, Any]:
        """The object of ``bas-acc inspect --json`` of the run's log."""
        folder = await run_in_threadpool(done_run, job_id, who)
        return await computed(lambda: results.summary(folder))

    @app.get("/runs/{job_id}/check", response_model=None)
    async def run_check(job_id: str, junit: bool = False, who: int = Depends(owner)) -> Any:
        """The verdict of ``bas-acc check`` of the run's log; ``?junit=1``: its JUnit XML."""
        folder = await run_in_threadpool(done_run, job_id, who)
        if junit:
            path = await computed(lambda: results.check_junit(folder))
            return FileResponse(path, media_type="application/xml")
        return await computed(lambda: results.check(folder))

    @app.get("/runs/{job_id}/log", response_class=FileResponse)
    def run_log(job_id: str, who: int = Depends(owner)) -> FileResponse:
        """The run's MCAP log (HTTP range requests work)."""
        folder = done_run(job_id, who)
        return FileResponse(
            folder / LOG_NAME, media_type="application/octet-stream", filename=f"{job_id}.mcap"
        )

    @app.get("/runs/{job_id}/plot", response_class=FileResponse)
    async def run_plot(job_id: str, who: int = Depends(owner)) -> FileResponse:
        """The picture of ``bas-acc plot`` of the run's log (PNG)."""
        folder = await run_in_threadpool(done_run, job_id, who)

        def draw() -> Path:
            with _PLOT_LOCK:
                return results.plot(folder)

        return FileResponse(await computed(draw), media_type="image/png")

    # -- batches -------------------------------------------------------------------------

    @app.post(
        "/batches",
        status_code=202,
        openapi_extra={"requestBody": {"required": True, "content": {"application/toml": {
            "schema": {"type": "string", "description": "a batch spec (bas-acc batch)"}}}}},
    )  # fmt: skip
    async def submit_batch(request: Request, who: int = Depends(owner)) -> dict[str, Any]:
        """Queue a batch spec; every run is checked first (422 names the run and the field)."""
        kind = request.headers.get("content-type", "").split(";")[0].strip()
        if kind not in ("application/toml", "text/toml"):
            raise HTTPException(
                415, f"POST /batches takes a TOML spec (application/toml), got {kind!r}"
            )
        try:
            text = (await request.body()).decode()
        except UnicodeDecodeError:
            raise HTTPException(400, "the body is not UTF-8 text") from None
        spec = await computed(lambda: check_batch_text(text, limits))
        job_id = await run_in_threadpool(store().add_job, "batch", who, text)
        return {"id": job_id, "status": "queued", "runs": len(spec.runs),
                "warnings": list(spec.warnings)}  # fmt: skip

    @app.get("/batches")
    def list_batches(who: int = Depends(owner)) -> dict[str, Any]:
        """The batches of the token, oldest first."""
        return {"batches": [_job_json(j) for j in store().jobs(who, kind="batch")]}

    @app.get("/batches/{job_id}")
    def get_batch(job_id: str, who: int = Depends(owner)) -> dict[str, Any]:
        """A batch's status, progress and counts."""
        return _job_json(job_of("batch", job_id, who))

    @app.delete("/batches/{job_id}", status_code=202)
    def cancel_batch(job_id: str, who: int = Depends(owner)) -> dict[str, Any]:
        """Cancel a queued batch (a running one cannot be stopped yet: 409)."""
        job = job_of("batch", job_id, who)
        was = store().cancel(job.id)
        if was != "queued":
            more = " (a running batch cannot be stopped yet)" if was == "running" else ""
            raise HTTPException(409, f"batch {job_id} is already {was}{more}")
        return _job_json(job_of("batch", job_id, who))

    @app.get("/batches/{job_id}/table", response_class=FileResponse)
    def batch_table(job_id: str, format: str = "csv", who: int = Depends(owner)) -> FileResponse:
        """The batch's results table (``format=csv`` or ``parquet``), once it is done."""
        if format not in ("csv", "parquet"):
            raise HTTPException(422, f"format must be csv or parquet, got format={format!r}")
        job = job_of("batch", job_id, who)
        if job.status != "done":
            raise HTTPException(409, f"batch {job_id} is {job.status}; its table comes once "
                                     "it is done")  # fmt: skip
        path = state["runner"].batch_folder(job_id) / f"results.{format}"
        media = "text/csv" if format == "csv" else "application/vnd.apache.parquet"
        return FileResponse(path, media_type=media, filename=f"{job_id}.{format}")

    # -- what there is -------------------------------------------------------------------

    @app.get("/scenarios")
    def scenarios(_who: int = Depends(owner)) -> dict[str, Any]:
        """The bundled scenarios (as ``bas-acc scenarios --json``)."""
        from bas_acc.cosim.scenarios import list_scenarios

        items = list_scenarios()
        return {"scenarios": [{"name": s.name, "description": s.description} for s in items]}

    @app.get("/controllers")
    def controllers(_who: int = Depends(owner)) -> dict[str, Any]:
        """The registered controllers and their options."""
        from bas_acc.controllers import describe_controllers

        return {"controllers": describe_controllers()}  # as `bas-acc controllers --json`

    app.add_middleware(_BodyLimit, limit=settings.max_body)  # type: ignore[arg-type]
    return app
