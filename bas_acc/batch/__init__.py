"""Batches: a spec of many runs, run on a local process pool or a Dask cluster, into one table.

``load_batch_spec`` expands and checks a spec; ``run_batch`` runs it into a
folder (``runs/<id>.mcap``, ``results/<id>.json``, ``results.parquet``/``.csv``);
``batch_report`` summarizes a results table per controller and scenario.
Nothing here imports dask, pyarrow or matplotlib until it is used.
"""

from bas_acc.batch.report import batch_report, load_results
from bas_acc.batch.runner import BatchSummary, run_batch
from bas_acc.batch.spec import BatchSpec, PlannedRun, load_batch_spec, parse_batch_spec, run_id

__all__ = [
    # the spec
    "load_batch_spec",
    "parse_batch_spec",
    "BatchSpec",
    "PlannedRun",
    "run_id",
    # running
    "run_batch",
    "BatchSummary",
    # reporting
    "batch_report",
    "load_results",
]
