"""The Foxglove layout of a log: the shipped single-follower layout, or one per vehicle.

``bas_acc/foxglove_layout.json`` is the layout of a single-follower log (and of
``--live``): a 3D panel on ``/scene``, the ``/events`` messages and four Plot
panels. :func:`log_layout` makes the layout of a given log from that file as the
template. For a log of many vehicles (``/f1/ego/state``, …, any vehicle names,
:func:`~bas_acc.analysis.vehicles.view_vehicles`) it keeps the 3D and events
panels and adds two Plot panels of the whole string (every vehicle's speed with
the lead's, coloured by position as ``bas-acc plot`` colours them; every
vehicle's h) and a Tab panel with one tab per vehicle holding the template's four
plots on that vehicle's topics (its own safe-distance user script). Every topic a
layout names has messages in the log: a panel path whose topic has none is left
out (a panel left with no path, and a script whose input has none, too); a
``/foxglove_script/…`` topic is the output of one of the layout's user scripts.

The JSON is Foxglove's layout file (Layouts → "Import from file…"): ``configById``
(panel id ``Type!id`` → its settings), ``layout`` (a react-mosaic tree of panel
ids), ``userNodes`` (user scripts), ``globalVariables``, ``playbackConfig``; a
Tab panel's settings are ``{"activeTabIdx": 0, "tabs": [{"title", "layout"}]}``
and the panels of its tabs are in ``configById`` too. Topic names outside
``[A-Za-z0-9_/-]`` are quoted in message paths as Foxglove quotes them
(``quoteTopicNameIfNeeded`` of ``@foxglove/message-path``).
"""

from __future__ import annotations

import copy
import json
import os
import re
from pathlib import Path
from typing import Any

from bas_acc.analysis.vehicles import vehicle_topic, view_vehicles
from bas_acc.outputs import output_file, write_atomic

__all__ = [
    "LAYOUT_FILE",
    "shipped_layout",
    "log_layout",
    "layout_path",
    "layout_topics",
    "message_path",
    "split_path",
    "write_layout",
]

LAYOUT_FILE = Path(__file__).resolve().parent.parent / "foxglove_layout.json"
SCRIPT_PREFIX = "/foxglove_script/"
_PLAIN_TOPIC = re.compile(r"^[a-zA-Z0-9_/-]+$")
_JSON_STR = r'"(?:[^"\\]|\\.)*"'  # a JSON string literal
_VEHICLE_PLOTS = ("Plot!speeds", "Plot!gap", "Plot!safety", "Plot!control")


def shipped_layout() -> dict[str, Any]:
    """The single-follower layout, ``bas_acc/foxglove_layout.json``."""
    return json.loads(LAYOUT_FILE.read_text(encoding="utf-8"))


def message_path(topic: str, field: str) -> str:
    """Foxglove's message path of ``field`` of ``topic`` (the topic quoted if it must be)."""
    if not _PLAIN_TOPIC.match(topic):
        topic = '"' + re.sub(r'[\\"]', lambda m: "\\" + m.group(0), topic) + '"'
    return f"{topic}.{field}"


def split_path(path: str) -> tuple[str, str]:
    """``(topic, field path)`` of a message path of :func:`message_path`."""
    if path.startswith('"'):
        end, i = None, 1
        while i < len(path):
            if path[i] == "\\":
                i += 2
                continue
            if path[i] == '"':
                end = i
                break
            i += 1
        if end is None:
            raise ValueError(f"unterminated quoted topic in message path {path!r}")
        topic = re.sub(r"\\(.)", r"\1", path[1:end])
        return topic, path[end + 2 :]
    topic, _, field = path.partition(".")
    return topic, field


def _leaves(node: Any) -> list[str]:
    if node is None:
        return []
    if isinstance(node, str):
        return [node]
    return _leaves(node["first"]) + _leaves(node["second"])


def _prune_tree(node: Any, keep: set[str]) -> Any:
    """The mosaic ``node`` without the panels not in ``keep`` (None if none is left)."""
    if node is None or isinstance(node, str):
        return node if node in keep else None
    first, second = _prune_tree(node["first"], keep), _prune_tree(node["second"], keep)
    if first is None or second is None:
        return first if second is None else second
    return {**node, "first": first, "second": second}


def _script_io(source: str) -> tuple[list[str], str | None]:
    """The ``inputs`` and the ``output`` topic a user script declares."""
    inputs = re.search(
        r"export const inputs\s*=\s*(\[\s*(?:" + _JSON_STR + r"\s*,?\s*)*\])", source
    )
    output = re.search(r"export const output\s*=\s*(" + _JSON_STR + ")", source)
    return (json.loads(inputs.group(1)) if inputs else [],
            json.loads(output.group(1)) if output else None)  # fmt: skip


def layout_topics(layout: dict[str, Any]) -> dict[str, set[str]]:
    """The log topics ``layout`` names: ``panels`` (paths, 3D, raw) and ``scripts`` (inputs)."""
    panels: set[str] = set()
    for cfg in layout["configById"].values():
        for p in cfg.get("paths", ()):
            topic, _ = split_path(p["value"])
            if not topic.startswith(SCRIPT_PREFIX):
                panels.add(topic)
        panels.update(cfg.get("topics", {}))
        if "topicPath" in cfg:
            panels.add(split_path(cfg["topicPath"])[0])
    scripts = {t for n in layout["userNodes"].values() for t in _script_io(n["sourceCode"])[0]}
    return {"panels": panels, "scripts": scripts}


def _prune(layout: dict[str, Any], present: set[str]) -> dict[str, Any]:
    """``layout`` without what names a topic not in ``present`` (see the module's note)."""
    nodes, outputs = {}, set()
    for key, node in layout["userNodes"].items():
        inputs, output = _script_io(node["sourceCode"])
        if inputs and all(t in present for t in inputs):
            nodes[key] = node
            if output:
                outputs.add(output)
    have = present | outputs
    configs = {}
    for pid, cfg in layout["configById"].items():
        cfg = copy.deepcopy(cfg)
        if "paths" in cfg:
            cfg["paths"] = [p for p in cfg["paths"] if split_path(p["value"])[0] in have]
            if not cfg["paths"]:
                continue
        if "topics" in cfg:
            cfg["topics"] = {t: v for t, v in cfg["topics"].items() if t in have}
            if not cfg["topics"]:
                continue
        if "topicPath" in cfg and split_path(cfg["topicPath"])[0] not in have:
            continue
        configs[pid] = cfg
    for pid, cfg in list(configs.items()):
        if "tabs" in cfg:
            tabs = []
            for tab in cfg["tabs"]:
                tree = _prune_tree(tab.get("layout"), set(configs))
                if tree is not None:
                    tabs.append({**tab, "layout": tree})
            if tabs:
                cfg["tabs"] = tabs
                cfg["activeTabIdx"] = min(cfg.get("activeTabIdx", 0), len(tabs) - 1)
            else:
                del configs[pid]
    tree = _prune_tree(layout["layout"], set(configs))
    used = set(_leaves(tree))
    for cfg in configs.values():
        for tab in cfg.get("tabs", ()):
            used.update(_leaves(tab["layout"]))
    configs = {k: v for k, v in configs.items() if k in used}
    return {**layout, "configById": configs, "userNodes": nodes, "layout": tree}


def _script_output(topic: str, vehicle: str, i: int) -> str:
    """``/foxglove_script/f3/safe_distance``: the script output of vehicle ``i``.

    Named by position (``vehicle3``) when the vehicle's name is not a plain topic word.
    """
    space = vehicle if _PLAIN_TOPIC.match(vehicle) and "/" not in vehicle else f"vehicle{i}"
    return SCRIPT_PREFIX + space + "/" + topic[len(SCRIPT_PREFIX) :]


def _in_namespace(path: str, vehicle: str, i: int) -> str:
    """A template path moved into ``vehicle``'s namespace (scripts' outputs too)."""
    topic, field = split_path(path)
    if topic.startswith(SCRIPT_PREFIX):
        return message_path(_script_output(topic, vehicle, i), field)
    return message_path(vehicle_topic(vehicle, topic), field)


def _vehicle_script(node: dict[str, Any], vehicle: str, i: int) -> dict[str, Any]:
    """The template user script on ``vehicle``'s topics, writing to its own output."""
    source = node["sourceCode"]
    inputs, output = _script_io(source)
    for topic in inputs:
        source = source.replace(json.dumps(topic), json.dumps(vehicle_topic(vehicle, topic)))
    if output:
        source = source.replace(json.dumps(output), json.dumps(_script_output(output, vehicle, i)))
    return {**node, "name": f"{node['name']} {vehicle}", "sourceCode": source}


def _string_plot(title: str, template: dict[str, Any], paths: list[dict[str, Any]]) -> dict:
    cfg = {k: v for k, v in template.items() if k not in ("paths", "secondaryAxes")}
    # a legend beside the plot, one row per vehicle; none past 12 (legendDisplay's values:
    # floating, top, left; "none" only in newer versions, so showLegend turns it off)
    return {**cfg, "paths": paths, "foxglovePanelTitle": title, "legendDisplay": "left",
            "showLegend": len(paths) <= 13}  # fmt: skip


def _platoon_layout(template: dict[str, Any], vehicles: list[str]) -> dict[str, Any]:
    """The layout of a log of many ``vehicles`` from the single-follower ``template``."""
    from matplotlib.colors import to_hex

    from bas_acc.analysis.plot import position_colors

    configs = template["configById"]
    colors = [to_hex(c) for c in position_colors(len(vehicles))]
    line = {"enabled": True, "timestampMethod": "receiveTime", "showLine": True}
    lead = {**line, "value": message_path(vehicle_topic(vehicles[0], "/lead/state"), "v"),
            "label": "lead", "color": "#000000", "lineStyle": "dashed"}  # fmt: skip
    speeds = [lead] + [
        {**line, "value": message_path(vehicle_topic(n, "/ego/state"), "v"), "label": n, "color": c}
        for n, c in zip(vehicles, colors, strict=True)
    ]
    margins = [
        {**line, "value": message_path(vehicle_topic(n, "/acc/gap"), "h"), "label": n, "color": c}
        for n, c in zip(vehicles, colors, strict=True)
    ]
    out: dict[str, Any] = {
        "3D!scene": configs["3D!scene"],
        "RawMessages!events": configs["RawMessages!events"],
        "Plot!string-speeds": _string_plot(
            "Speed along the string [m/s] (lead dashed)", configs["Plot!speeds"], speeds
        ),
        "Plot!string-h": _string_plot(
            "Safety margin h = D − τ·v_f per vehicle [m]", configs["Plot!safety"], margins
        ),
    }
    nodes: dict[str, Any] = {}
    tabs = []
    grid = template["layout"]["second"]  # the four plots, as the single layout arranges them
    for i, name in enumerate(vehicles, start=1):
        ids = {}
        for pid in _VEHICLE_PLOTS:
            cfg = copy.deepcopy(configs[pid])
            for p in cfg["paths"]:
                p["value"] = _in_namespace(p["value"], name, i)
            cfg["foxglovePanelTitle"] = f"{name}: {cfg['foxglovePanelTitle']}"
            ids[pid] = f"{pid}-{i}"
            out[ids[pid]] = cfg
        tabs.append({"title": name, "layout": _rename(grid, ids)})
        for key, node in template["userNodes"].items():
            nodes[f"{key}-{i}"] = _vehicle_script(node, name, i)
    out["Tab!vehicles"] = {"activeTabIdx": 0, "tabs": tabs}
    tree = {
        "direction": "row",
        "splitPercentage": 38,
        "first": template["layout"]["first"],
        "second": {
            "direction": "column",
            "splitPercentage": 45,
            "first": {
                "direction": "column",
                "splitPercentage": 55,
                "first": "Plot!string-speeds",
                "second": "Plot!string-h",
            },
            "second": "Tab!vehicles",
        },
    }
    return {**template, "configById": out, "userNodes": nodes, "layout": tree}


def _rename(node: Any, ids: dict[str, str]) -> Any:
    if isinstance(node, str):
        return ids.get(node, node)
    return {**node, "first": _rename(node["first"], ids), "second": _rename(node["second"], ids)}


def log_layout(log: Any) -> dict[str, Any]:
    """The Foxglove layout of ``log`` (:class:`bas_acc.log.Log`): only topics it has."""
    present = {topic for topic, count in log.counts.items() if count > 0}
    vehicles = view_vehicles(log)
    template = shipped_layout()
    layout = _platoon_layout(template, vehicles) if vehicles else template
    return _prune(layout, present)


def layout_path(log_path: str | os.PathLike[str]) -> Path:
    """Where ``bas-acc layout`` writes by default: ``run.mcap`` → ``run.layout.json``."""
    p = Path(log_path)
    stem = p.name[: -len(p.suffix)] if p.suffix else p.name
    return p.with_name(f"{stem}.layout.json")


def write_layout(
    layout: dict[str, Any],
    out: str | os.PathLike[str],
    inputs: list[str | os.PathLike[str]] | None = None,
) -> Path:
    """Write ``layout`` as JSON to ``out`` (whole or not at all; never one of ``inputs``)."""
    out = output_file(out, "out", inputs=inputs or [])
    text = json.dumps(layout, indent=2, ensure_ascii=False) + "\n"
    write_atomic(out, lambda target: Path(target).write_text(text, encoding="utf-8"), "out")
    return out
