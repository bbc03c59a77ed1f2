"""Fixtures of tests/serve: a PostgreSQL cluster, and one real server per database."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
from serve_helpers import BACKENDS, Postgres, Server, _pg_bin, create_token, database_args


@pytest.fixture(scope="session")
def postgres():
    if _pg_bin() is None:
        pytest.skip("needs Debian's postgresql (apt-get install postgresql)")
    import tempfile

    root = Path(tempfile.mkdtemp(prefix="bas-acc-pg-"))  # pytest's folders are root's only
    pg = Postgres(root)
    yield pg
    pg.stop()
    shutil.rmtree(root, ignore_errors=True)


@pytest.fixture(scope="session", params=BACKENDS)
def server(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory):
    """One server per database for the API tests: two workers, tokens for alice and bob."""
    data = tmp_path_factory.mktemp(f"serve-{request.param}")
    db = database_args(request.param, request)
    srv = Server(data, ("--workers", "2", "--max-body", "4096", *db))
    srv.backend = request.param
    srv.tokens = {"alice": create_token(data, "alice", db)}  # by the command line
    from bas_acc.serve.db import Store, default_url

    srv.database = db[1] if db else default_url(data)
    store = Store(srv.database)  # the same database, in this process
    srv.tokens["bob"] = store.create_token("bob")[1]
    store.close()
    srv.start()
    yield srv
    code = srv.stop()
    assert code == 0, code
