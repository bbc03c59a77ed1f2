"""Batch fixtures: the example spec run once (``cli``, ``bas-acc`` itself: tests/conftest.py)."""

from __future__ import annotations

from pathlib import Path

import pytest
from batch_helpers import EXAMPLE

from bas_acc.batch import load_batch_spec, run_batch


@pytest.fixture(scope="session")
def example_batch(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The 24-run example batch, run once with 2 workers."""
    out = tmp_path_factory.mktemp("example") / "batch"
    summary = run_batch(load_batch_spec(EXAMPLE), out, workers=2)
    assert summary.ok == 24, summary
    return out
