"""Fixtures for the controller tests: a session cache of closed-loop runs."""

from __future__ import annotations

import pytest
from acc_plant import Trace, run_closed_loop


@pytest.fixture(scope="session")
def closed_loop():
    """Cache of closed-loop runs keyed by a label, so each scenario runs once per session."""
    cache: dict[str, Trace] = {}

    def get(label: str, make, **kwargs) -> Trace:  # noqa: ANN001
        if label not in cache:
            cache[label] = run_closed_loop(make(), **kwargs)
        return cache[label]

    return get
