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


def _type_checking(node):
    test = node.test
    return getattr(test, "id", getattr(test, "attr", None)) == "TYPE_CHECKING"


def _module_imports():
    """Each bas_acc module and the bas_acc modules it imports anywhere in it (inside functions
    too: a lazy import hides a circle, it does not remove it), but under ``if TYPE_CHECKING``."""
    import ast
    from pathlib import Path

    root = Path(__file__).resolve().parents[1] / "bas_acc"
    mods = {}
    for p in root.rglob("*.py"):
        name = ".".join(p.relative_to(root.parent).with_suffix("").parts)
        mods[name.removesuffix(".__init__")] = p
    graph = {m: set() for m in mods}
    for m, p in mods.items():
        tree = ast.parse(p.read_text())
        typing_only = {
            id(n)
            for node in ast.walk(tree)
            if isinstance(node, ast.If) and _type_checking(node)
            for sub in node.body
            for n in ast.walk(sub)
        }
        for node in ast.walk(tree):
            if id(node) in typing_only:
                continue
            if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("bas_acc"):
                graph[m] |= {t for t in (node.module,) if t in mods}
                graph[m] |= {f"{node.module}.{a.name}" for a in node.names} & mods.keys()
            elif isinstance(node, ast.Import):
                graph[m] |= {a.name for a in node.names} & mods.keys()
    return graph


def test_no_import_circle():
    graph = _module_imports()
    assert "bas_acc.cli.commands" in graph and graph["bas_acc.cli.commands"]  # it saw the edges
    done: set[str] = set()

    def visit(m, path):
        if m in path:
            raise AssertionError("import circle: " + " -> ".join([*path[path.index(m) :], m]))
        if m in done:
            return
        for t in sorted(graph[m]):
            visit(t, [*path, m])
        done.add(m)

    for m in sorted(graph):
        visit(m, [])
