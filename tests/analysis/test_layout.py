"""The Foxglove layout: four Plot panels on logged fields, a 3D panel on /scene."""

from __future__ import annotations

import json
import re
from pathlib import Path

import bas_acc
from bas_acc.log import TOPICS, read_log

LAYOUT = Path(bas_acc.__file__).parent / "foxglove_layout.json"


def leaves(node):
    if isinstance(node, str):
        return [node]
    return leaves(node["first"]) + leaves(node["second"])


def test_layout_panels_and_paths(pidb_log):
    layout = json.loads(LAYOUT.read_text())
    configs = layout["configById"]
    assert sorted(leaves(layout["layout"])) == sorted(configs)
    plots = {k: v for k, v in configs.items() if k.startswith("Plot!")}
    assert len(plots) == 4
    scripts = "".join(n["sourceCode"] for n in layout["userNodes"].values())
    log = read_log(pidb_log)
    paths = [p["value"] for cfg in plots.values() for p in cfg["paths"]]
    for path in paths:
        topic, _, fieldname = path.rpartition(".")
        if topic.startswith("/foxglove_script/"):  # computed by the layout's user script
            assert f'output = "{topic}"' in scripts and fieldname in scripts
            continue
        assert fieldname in {f.name for f in TOPICS[topic].fields}, path
        assert log.counts[topic] > 0, path
    for wanted in (
        "/ego/state.v",
        "/lead/state.v",
        "/acc/gap.D",
        "/acc/gap.h",
        "/acc/bas.z",
        "/acc/control.a_cmd",
    ):
        assert wanted in paths
    (three_d,) = [v for k, v in configs.items() if k.startswith("3D!")]
    assert three_d["topics"]["/scene"]["visible"] is True
    assert log.counts["/scene"] > 0
    assert re.search(r'inputs = \["/acc/gap"\]', scripts)
