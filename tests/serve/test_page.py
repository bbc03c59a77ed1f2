"""The web page at /: sign in once, then the jobs, a run's summary, verdict and plot.

The browser test needs Debian's ``chromium`` (headless); it says so when it skips.
"""

from __future__ import annotations

import re
import shutil
import subprocess

import httpx
import pytest
from serve_helpers import wait_for


def test_sign_in_by_form_or_query_then_the_cookie(server):
    token = server.tokens["alice"]
    with httpx.Client(base_url=server.url, timeout=30.0) as c:
        first = c.get("/")
        assert first.status_code == 200 and 'action="/login"' in first.text
        bad = c.post("/login", data={"token": token + "x"})
        assert bad.status_code == 401 and "That token is not valid." in bad.text
        assert c.get("/", params={"token": "nope"}).status_code == 401
        assert c.get("/runs").status_code == 401  # no cookie yet
        ok = c.post("/login", data={"token": token})
        assert ok.status_code == 303 and ok.headers["location"] == "/"
        cookie = ok.headers["set-cookie"]
        assert "HttpOnly" in cookie and "SameSite=strict" in cookie
        assert c.get("/runs").status_code == 200  # the session cookie is a token
        assert "bas_acc jobs" in c.get("/").text
        c.get("/logout")
        assert c.get("/runs").status_code == 401
    with httpx.Client(base_url=server.url, timeout=30.0) as c:
        r = c.get("/", params={"token": token})
        assert r.status_code == 303 and c.get("/runs").status_code == 200


@pytest.mark.skipif(shutil.which("chromium") is None,
                    reason="needs Debian's chromium (apt-get install chromium)")  # fmt: skip
def test_the_page_in_a_real_browser_shows_a_runs_results(server, tmp_path):
    if server.backend != "sqlite":
        pytest.skip("the page reads the same routes whatever the database: once is enough")
    with server.client() as c:
        run_id = c.post("/runs", json={"world": "analytic", "duration": 2.0}).json()["id"]
        assert wait_for(c, f"/runs/{run_id}")["status"] == "done"
    url = f"{server.url}/?token={server.tokens['alice']}#run={run_id}"
    out = subprocess.run(
        ["chromium", "--headless", "--no-sandbox", "--disable-gpu", f"--user-data-dir={tmp_path}",
         "--virtual-time-budget=2000", "--dump-dom", url],
        capture_output=True, text=True, timeout=90,
    )  # fmt: skip
    dom = out.stdout
    assert f'<tr data-id="{run_id}"><td>{run_id}</td><td><span class="done">done' in dom, dom
    assert "verdict: <b>pass</b>" in dom
    width = re.search(rf'<img id="plot" alt="plot of run {run_id}"[^>]*data-width="(\d+)"', dom)
    assert width and int(width.group(1)) > 300, dom  # the PNG loaded
