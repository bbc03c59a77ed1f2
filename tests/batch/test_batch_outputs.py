"""Whose folder `-o` is: a batch writes only into a new, empty or marked folder; --resume rules.

Every refusal is one line, exit 2, before anything is written: the files that
were there are byte for byte what they were, and nothing was added.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest
from batch_helpers import table_rows

from bas_acc.batch import parse_batch_spec, run_batch

SPEC = """\
[base]
world = "analytic"
duration = 1.0
[axes]
seed = [0, 1]
"""


def _snapshot(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in folder.rglob("*") if p.is_file()}


@pytest.fixture(scope="module")
def done(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A finished 2-run batch folder."""
    out = tmp_path_factory.mktemp("done") / "b"
    assert run_batch(parse_batch_spec(SPEC, name="grid"), out, workers=2).ok == 2
    return out


def _copy(done: Path, tmp_path: Path) -> Path:
    out = tmp_path / "b"
    shutil.copytree(done, out)
    return out


def test_a_new_batch_folder_has_its_marker_and_the_spec(done):
    marker = json.loads((done / "batch.json").read_text())
    assert marker["bas_acc_batch"] == 1 and marker["name"] == "grid"
    assert marker["specs"] == ["spec.toml"] and (done / "spec.toml").read_text() == SPEC
    assert len(table_rows(done)) == 2


@pytest.mark.parametrize(
    ("files", "shown"),
    [
        ({"results.csv": "my,own\n1,2\n"}, "results.csv"),
        ({"spec.toml": "x = 1\n", "results.csv": "a\n"}, "results.csv, spec.toml"),
        ({"batch.json": '{"mine": true}\n'}, "batch.json"),  # not our marker
        ({"notes.txt": "keep\n", "results/x.json": "{}"}, "notes.txt, results"),
    ],
)
def test_a_folder_with_someone_elses_files_is_refused_untouched(cli, tmp_path, files, shown):
    out = tmp_path / "user"
    for name, text in files.items():
        (out / name).parent.mkdir(parents=True, exist_ok=True)
        (out / name).write_text(text)
    before = _snapshot(out)
    names = sorted(p.name for p in out.iterdir())
    spec = tmp_path / "s.toml"
    spec.write_text(SPEC)
    for extra in ((), ("--resume",)):
        res = cli("batch", spec, "--workers", "1", "-o", out, *extra)
        assert res.exit_code == 2, res.output
        assert res.stderr == (
            f"error: -o must be a new or empty folder or a batch folder, got -o='{out}' "
            f"(it holds {shown}, and no batch.json); refusing to write there\n"
        )
        assert _snapshot(out) == before and sorted(p.name for p in out.iterdir()) == names


@pytest.mark.parametrize(
    ("make", "out", "message"),
    [
        (lambda t: (t / "F").write_text("f"), "F/x",
         "error: -o must be a path in a folder, got -o='{t}/F/x' ('{t}/F' is a file)"),
        (lambda t: (t / "F").write_text("f"), "F", "error: -o must be a folder, got -o='{t}/F' "
                                                   "(a file)"),
    ],
)  # fmt: skip
def test_an_unusable_out_is_one_line(cli, tmp_path, make, out, message):
    make(tmp_path)
    spec = tmp_path / "s.toml"
    spec.write_text(SPEC)
    res = cli("batch", spec, "--workers", "1", "-o", tmp_path / out)
    assert res.exit_code == 2 and res.stderr == message.format(t=tmp_path) + "\n"
    assert (tmp_path / "F").read_text() == "f"


def test_a_batch_folder_needs_resume(cli, done, tmp_path):
    out = _copy(done, tmp_path)
    before = _snapshot(out)
    spec = tmp_path / "grid.toml"
    spec.write_text(SPEC)
    res = cli("batch", spec, "--workers", "1", "-o", out)
    assert res.exit_code == 2
    assert res.stderr == (
        f"error: -o '{out}' already holds a batch (2 finished runs); pass --resume to continue "
        "it, or choose another -o\n"
    )
    assert _snapshot(out) == before


@pytest.mark.parametrize(
    ("change", "words"),
    [
        (("duration = 1.0", "duration = 2.0"),
         ["changes base.duration (1.0 -> 2.0)", "leaves out 2 of the 2 runs", "adds 2"]),
        (("seed = [0, 1]", "seed = [1, 2]"),
         ["changes axes.seed ([0, 1] -> [1, 2])", "leaves out 1 of the 2 runs",
          "(first: run 1 (seed=0))", "adds 1"]),
        (("seed = [0, 1]", "seed = [0, 1]\ncontroller = ['pid']"),
         ["changes axes.controller (added: ['pid'])", "leaves out 2 of the 2 runs"]),
    ],
)  # fmt: skip
def test_resume_with_a_spec_that_drops_runs_is_refused_and_nothing_changes(
    cli, done, tmp_path, change, words
):
    out = _copy(done, tmp_path)
    before = _snapshot(out)
    spec = tmp_path / "grid.toml"
    spec.write_text(SPEC.replace(*change))
    res = cli("batch", spec, "--workers", "1", "-o", out, "--resume")
    assert res.exit_code == 2 and res.stderr.count("\n") == 1
    assert res.stderr.startswith(
        "error: --resume needs the batch's spec or one that only adds runs to it; this spec "
    )
    for w in [*words, f"runs of '{out}/spec.toml'", "use a new -o for this spec"]:
        assert w in res.stderr
    assert _snapshot(out) == before  # spec.toml, rows, logs and table as they were


def test_resume_with_an_extended_spec_keeps_the_first_spec_and_every_row(done, tmp_path):
    out = _copy(done, tmp_path)
    rows = {p.name: p.read_bytes() for p in (out / "results").iterdir()}
    extended = SPEC.replace("seed = [0, 1]", "seed = [0, 1, 2]")
    summary = run_batch(parse_batch_spec(extended, name="grid"), out, workers=1, resume=True)
    assert (summary.skipped, summary.ran, summary.ok) == (2, 1, 3)
    assert (out / "spec.toml").read_text() == SPEC  # never rewritten
    assert (out / "spec.2.toml").read_text() == extended
    assert json.loads((out / "batch.json").read_text())["specs"] == ["spec.toml", "spec.2.toml"]
    assert all((out / "results" / n).read_bytes() == b for n, b in rows.items())
    assert [r["seed"] for r in table_rows(out)] == [0, 1, 2]
    # the same runs written differently: nothing to store, nothing to run
    again = run_batch(parse_batch_spec("# same runs\n" + extended), out, workers=1, resume=True)
    assert again.ran == 0 and again.ok == 3 and not (out / "spec.3.toml").exists()


def test_an_empty_folder_or_one_holding_only_our_lock_becomes_a_batch_folder(tmp_path):
    out = tmp_path / "empty"
    out.mkdir()
    (out / ".lock").touch()  # left by an attempt killed before its marker
    summary = run_batch(parse_batch_spec(SPEC), out, workers=1)
    assert summary.ok == 2 and (out / "batch.json").is_file()
