"""Many clients at once: every accepted run finishes, once, and none is lost."""

from __future__ import annotations

import time
from concurrent.futures import ThreadPoolExecutor

N_CLIENTS = 8
PER_CLIENT = 4  # 32 submissions


def test_32_submissions_from_8_clients_all_finish_once(server):
    def submit(k: int) -> list[str]:
        with server.client() as c:
            out = []
            for i in range(PER_CLIENT):
                r = c.post("/runs", json={"world": "analytic", "duration": 1.0, "seed": k * 10 + i})
                assert r.status_code == 202, r.text
                out.append(r.json()["id"])
            return out

    with ThreadPoolExecutor(N_CLIENTS) as pool:
        ids = [i for batch in pool.map(submit, range(N_CLIENTS)) for i in batch]
    assert len(ids) == len(set(ids)) == N_CLIENTS * PER_CLIENT
    with server.client() as c:
        deadline = time.monotonic() + 90
        while True:
            jobs = {j["id"]: j for j in c.get("/runs").json()["runs"] if j["id"] in set(ids)}
            if all(j["status"] not in ("queued", "running") for j in jobs.values()):
                break
            assert time.monotonic() < deadline, [j["status"] for j in jobs.values()]
            time.sleep(0.2)
        listed = [j["id"] for j in c.get("/runs").json()["runs"]]
    assert set(ids) <= set(listed) and len(listed) == len(set(listed))
    assert {j["status"] for j in jobs.values()} == {"done"}
    assert {j["attempts"] for j in jobs.values()} == {1}  # each ran once
    assert {j["progress"] for j in jobs.values()} == {1.0}
    for i in ids:
        assert (server.data / "runs" / i / "log.mcap").stat().st_size > 1000
