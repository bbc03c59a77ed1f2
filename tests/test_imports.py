"""`import bas_acc` and the per-step modules stay light (STYLE rule 2 and 8)."""

import subprocess
import sys

import pytest

HEAVY = ("libsumo", "traci", "highway_env", "gymnasium", "dask", "distributed", "typer",
         "matplotlib", "pyarrow", "numba", "scipy")  # fmt: skip


@pytest.mark.parametrize(
    "module",
    ["bas_acc", "bas_acc.controllers", "bas_acc.cosim.loop", "bas_acc.cosim.analytic",
     "bas_acc.cosim.sumo", "bas_acc.cosim.highway", "bas_acc.disturbances", "bas_acc.config"],
)  # fmt: skip
def test_import_loads_no_heavy_dependency(module):
    code = f"import sys, {module}; print(','.join(m for m in {HEAVY!r} if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""
