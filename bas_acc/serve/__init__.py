"""``bas-acc serve``: runs and batches over HTTP, for a team and its CI.

``db`` holds the job records (SQLAlchemy: SQLite in the data folder by default,
PostgreSQL by URL) and the hashed tokens (``tokens``); ``checks`` refuses what a
client may not ask of a server (its paths, past its limits); ``task`` is the
run a pool worker executes; ``jobs`` runs queued jobs on the batch machinery's
worker processes; ``results`` reads a finished run's log as ``inspect`` and
``check`` do; ``app`` is the FastAPI application. Importing this package is
light: fastapi, uvicorn and sqlalchemy load in the modules that need them.
"""

__all__: list[str] = []
