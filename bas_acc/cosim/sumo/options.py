"""The SUMO world's run options: which config, which vehicles it controls, and by whom.

The world's :class:`~bas_acc.plugins.Option` s (``scenario``, ``sumo_config``, ``ego``,
``penetration``, ``penetration_count``, ``controller_by_vtype``), the bodies of
:meth:`SumoWorld.run_defaults <bas_acc.cosim.sumo.SumoWorld.run_defaults>`,
``resolve_options`` and ``controlled_count``, the controlled vehicles a resolved set of
options names (:func:`controlled_vehicles`) and their controllers
(:func:`vehicle_controllers`). Nothing here starts SUMO.
"""

from __future__ import annotations

import enum
import math
import re
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from bas_acc.cosim.scenarios import (
    load_scenario,
    named_scenario,
    scenario_for_config,
    scenario_run_fields,
)
from bas_acc.cosim.sumo.checks import _Routes, _routes
from bas_acc.errors import ConfigError
from bas_acc.plugins import Option

if TYPE_CHECKING:
    from bas_acc.config import RunConfig

__all__ = [
    "EgoModel",
    "MODEL_VTYPES",
    "SUMO_MODEL_VTYPES",
    "OPTIONS",
    "natural_key",
    "controlled_vehicles",
    "vehicle_controllers",
    "run_defaults",
    "resolve_options",
    "controlled_count",
]

#: SUMO's own car-following models a controller can hand ego to (``simulator_model``), and
#: the ego vType of every bundled scenario that uses each.
MODEL_VTYPES = {"ACC": "ego_acc", "IDM": "ego_idm"}
#: The same for the SUMO world alone: SUMO's CACC too (``ego_cacc``: the platoon scenarios).
SUMO_MODEL_VTYPES = {**MODEL_VTYPES, "CACC": "ego_cacc"}


_LISTED = 40  # ids named in an error line, at most


def natural_key(vid: str) -> tuple[Any, ...]:
    """Sort key putting ``f2`` before ``f10`` (digit runs compared as numbers)."""
    return tuple(int(p) if p.isdigit() else p for p in re.split(r"(\d+)", vid))


def _ids(ids: Sequence[str]) -> str:
    """Vehicle ids for an error line: naturally sorted, at most ``_LISTED`` of them."""
    names = sorted(ids, key=natural_key)
    more = f", ... ({len(names)} in all)" if len(names) > _LISTED else ""
    return ", ".join(names[:_LISTED]) + more or "none"


class EgoModel(enum.StrEnum):
    """Who drives ego: the co-simulation loop (``external``) or SUMO's own model (``sumo``)."""

    EXTERNAL = "external"
    SUMO = "sumo"


_SCENARIO = Option("scenario", str, "paper", help="a bundled scenario (bas-acc scenarios)")
_SUMO_CONFIG = Option("sumo_config", str, None, help="a .sumocfg of your own instead of a scenario")
_EGO = Option(
    "ego", str, None,
    help="the follower's id in the routes (default the scenario's); a list (a,b,c or a TOML "
    "list) controls each; 'all': every vehicle but a scripted lead",
)  # fmt: skip
_PENETRATION = Option(
    "penetration", float, None, minimum=0.0, maximum=1.0,
    help="control this fraction of the scenario's vehicles, chosen by the seed",
)  # fmt: skip
_PENETRATION_COUNT = Option(
    "penetration_count", int, None, minimum=0,
    help="control this many of the scenario's vehicles, chosen by the seed",
)  # fmt: skip
_BY_VTYPE = Option("controller_by_vtype", dict, None,
                   help="a controller per SUMO vType of the controlled vehicles, e.g. "
                        "{ego_acc = 'pidb', human = 'idm'}")  # fmt: skip


#: The options of the SUMO world, in the order ``bas-acc worlds`` lists them.
OPTIONS = (_SCENARIO, _SUMO_CONFIG, _EGO, _PENETRATION, _PENETRATION_COUNT, _BY_VTYPE)


def _sumocfg_of(options: Mapping[str, Any]) -> Path:
    sumo_config = options.get("sumo_config")
    if sumo_config is not None:
        return Path(sumo_config).resolve()
    return load_scenario(options.get("scenario") or "paper").sumocfg.resolve()


def _scripted_lead(options: Mapping[str, Any], path: Path) -> str | None:
    """The scenario's lead if the world drives it (a speed profile), else None."""
    sc = scenario_for_config(path)
    return sc.lead_id if sc is not None and sc.lead_profile else None


def _candidates(options: Mapping[str, Any]) -> tuple[Path, list[str]]:
    """The vehicles a run may control: every one of the routes but a scripted lead."""
    path = _sumocfg_of(options)
    lead = _scripted_lead(options, path)
    ids = sorted((v for v in _routes(str(path)).vtype_of if v != lead), key=natural_key)
    return path, ids


def _penetration_k(options: Mapping[str, Any], n: int) -> int | None:
    """How many vehicles ``penetration``/``penetration_count`` control (None: neither)."""
    p, k = options.get("penetration"), options.get("penetration_count")
    if p is not None:
        return math.floor(p * n + 0.5)
    return k


def controlled_vehicles(options: Mapping[str, Any], seed: int) -> tuple[str, ...] | None:
    """The controlled vehicles of resolved sumo world ``options`` (None: one ego, today's).

    A list of ``ego`` as given; ``penetration`` P (or ``penetration_count`` k): k =
    round(P·N) of the N vehicles the run may control (all but a scripted lead), drawn
    by ``random.Random(seed)``, in natural id order.
    """
    ego = options.get("ego")
    if isinstance(ego, tuple):
        return ego
    _, ids = _candidates(options)
    k = _penetration_k(options, len(ids))
    if k is None:
        return None
    import random

    return tuple(sorted(random.Random(seed).sample(ids, k), key=natural_key))


def _ego_list(value: Any) -> tuple[str, ...] | str | None:
    """``ego`` as one id (str), a list (tuple), or ``"all"``."""
    if value is None:
        return None
    if isinstance(value, (list, tuple)):
        if not value:
            raise ConfigError("ego must name at least one vehicle, got ego=[]")
        if not all(isinstance(v, str) and v.strip() for v in value):
            raise ConfigError(f"ego must be vehicle ids (strings), got ego={list(value)!r}")
        return tuple(v.strip() for v in value)
    if not isinstance(value, str) or not value.strip():
        raise ConfigError(
            f"ego must be a non-empty string (a vehicle id) or a list of them, got ego={value!r}"
        )
    if "," in value:
        parts = [p.strip() for p in value.split(",")]
        if not all(parts):
            raise ConfigError(f"ego list must name a vehicle in every place, got ego={value!r}")
        return tuple(parts)
    return value.strip()


def run_defaults(given: Mapping[str, Any]) -> dict[str, Any]:
    """The scenario's duration, dt, v_d, τ_d and ego (nothing for a ``sumo_config``)."""
    if given.get("sumo_config") is not None:
        return {}
    scenario = named_scenario(given.get("scenario", "paper"))
    ego = given.get("ego")
    if ego is not None and ego == scenario.lead_id:
        raise ConfigError(
            f"ego must be the follower, not the scenario's lead, got ego={ego!r} "
            f"in scenario {scenario.name!r}"
        )
    fields = scenario_run_fields(scenario)
    if given.get("penetration") is not None or given.get("penetration_count") is not None:
        return fields  # the seed chooses the controlled vehicles
    return {**fields, "ego": scenario.ego_id}


def resolve_options(cls: Any, options: dict[str, Any], run: RunConfig) -> dict[str, Any]:
    """A scenario (default ``paper``) or an existing ``.sumocfg``, not both; ego's id(s).

    ``ego`` a list, ``penetration`` or ``penetration_count`` control several
    vehicles (at most one of the three); each id must be a vehicle of the routes,
    listed once, not a scripted lead; ``controller_by_vtype`` maps vTypes of the
    routes to registered controllers.
    """
    raw = dict(options)
    ego = _ego_list(raw.pop("ego", None))
    raw.pop("controller_by_vtype", None)
    for key in ("penetration", "penetration_count"):
        if isinstance(raw.get(key), str):
            raw[key] = _number_text(key, raw[key])
    parsed = {o.name: None if raw.get(o.name) is None else o.parse(raw[o.name])
              for o in cls.options if o.name in raw}  # fmt: skip
    scenario, sumo_config = parsed.get("scenario"), parsed.get("sumo_config")
    if sumo_config is None and scenario is None:
        scenario = "paper"
    if sumo_config is not None:
        if scenario is not None:
            raise ConfigError(
                f"give scenario or sumo_config, not both, got scenario={scenario!r} and "
                f"sumo_config={sumo_config!r}"
            )
        p = Path(sumo_config)
        if p.suffix != ".sumocfg" or not p.is_file():
            raise ConfigError(
                f"sumo_config must be an existing .sumocfg file, got sumo_config='{p}'"
            )
    out: dict[str, Any] = {"scenario": scenario, "sumo_config": sumo_config}
    p, k = parsed.get("penetration"), parsed.get("penetration_count")
    many = [
        f"{n}={v!r}" for n, v in (("penetration", p), ("penetration_count", k)) if v is not None
    ]
    if isinstance(ego, tuple) and many or len(many) > 1:
        given = ([f"ego={list(ego)!r}"] if isinstance(ego, tuple) else []) + many
        raise ConfigError(
            "give one of ego (a list), penetration, penetration_count, got " + " and ".join(given)
        )
    if many:
        ego = None
    by_vtype = options.get("controller_by_vtype")
    if not (many or isinstance(ego, tuple) or ego == "all"):
        if by_vtype:
            raise ConfigError(
                "controller_by_vtype needs several controlled vehicles (ego a list, "
                f"penetration or penetration_count), got ego={ego or 'ego'!r}"
            )
        out["ego"] = ego or "ego"
        return out
    path, ids = _candidates(out)
    routes = _routes(str(path))
    if ego == "all":
        ego = tuple(ids)
    if isinstance(ego, tuple):
        known = routes.vtype_of
        for vid in ego:
            if vid not in known:
                raise ConfigError(
                    f"ego {vid!r} is not a vehicle of {path.name} (vehicles: {_ids(list(known))})"
                )
        twice = sorted({v for v in ego if ego.count(v) > 1}, key=natural_key)
        if twice:
            raise ConfigError(f"ego lists {twice[0]!r} twice, got ego={list(ego)!r}")
        lead = _scripted_lead(out, path)
        if lead in ego:
            raise ConfigError(
                f"ego must be followers, not the scenario's scripted lead, got {lead!r} in "
                f"ego={list(ego)!r}"
            )
        out["ego"] = ego
    elif k is not None and k > len(ids):
        raise ConfigError(
            f"penetration_count must be at most the {len(ids)} vehicles of {path.name} a "
            f"run may control, got penetration_count={k}"
        )
    out["penetration"], out["penetration_count"] = p, k
    if run.disturbances:
        raise ConfigError(
            "disturbances are not yet supported with several controlled vehicles, got "
            f"disturbances={list(run.disturbances)}"
        )
    if by_vtype is not None:
        out["controller_by_vtype"] = _check_by_vtype(cls, by_vtype, routes, path)
    return out


def controlled_count(options: Mapping[str, Any]) -> int | None:
    """The length of an ``ego`` list, or the penetration's count (None: one ego)."""
    ego = options.get("ego")
    if isinstance(ego, tuple):
        return len(ego)
    if options.get("penetration") is None and options.get("penetration_count") is None:
        return None
    return _penetration_k(options, len(_candidates(options)[1]))


def _number_text(name: str, text: str) -> object:
    """A number written as text (``--penetration 0.5``), else the text (refused by the Option)."""
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            continue
    return text


def vehicle_controllers(cfg: RunConfig, vehicles: Sequence[str]) -> list[str]:
    """The controller of each controlled vehicle, by ``controller_by_vtype``, else ``controller``.

    A vehicle whose vType is in the table gets that controller; the others ``controller``
    (one name for all, or a list by position).
    """
    names = cfg.controllers
    by_vtype = cfg.world_option("controller_by_vtype") or {}
    vtype_of = _routes(str(_sumocfg_of(cfg.world_options))).vtype_of
    out = []
    for i, vid in enumerate(vehicles):
        chosen = by_vtype.get(vtype_of.get(vid))
        out.append(chosen or (names[i] if len(names) == len(vehicles) else names[0]))
    return out


def _check_by_vtype(cls: Any, table: Any, routes: _Routes, path: Path) -> dict[str, str]:
    """``controller_by_vtype``: vTypes of the routes → registered controllers SUMO can host."""
    from bas_acc.config import _controller_name
    from bas_acc.controllers import CONTROLLERS

    if isinstance(table, str):  # the command line's form: vtype=controller,vtype=controller
        pairs = [p.partition("=") for p in table.split(",")]
        if not all(k.strip() and eq and v.strip() for k, eq, v in pairs):
            raise ConfigError(
                "controller_by_vtype must be VTYPE=CONTROLLER,... (or a TOML table), "
                f"got controller_by_vtype={table!r}"
            )
        table = {k.strip(): v.strip() for k, _, v in pairs}
    if not isinstance(table, Mapping) or not table:
        raise ConfigError(
            "controller_by_vtype must be a table vType = controller, got "
            f"controller_by_vtype={table!r}"
        )
    out = {}
    for vtype, name in table.items():
        if vtype not in routes.vtypes:
            raise ConfigError(
                f"controller_by_vtype names vType {vtype!r}, not a vType of {path.name} "
                f"(vTypes: {', '.join(sorted(routes.vtypes))})"
            )
        if not isinstance(name, str) or "," in name:
            raise ConfigError(
                f"controller_by_vtype must map each vType to one controller, got {vtype}={name!r}"
            )
        name = _controller_name(name)
        model = getattr(CONTROLLERS.load(name), "simulator_model", "") or ""
        vtype_needed = SUMO_MODEL_VTYPES.get(model)
        if model and (model not in cls.simulator_models or vtype_needed not in routes.vtypes):
            raise ConfigError(
                f"controller_by_vtype {vtype}={name}: SUMO's model {model} needs vType "
                f"{vtype_needed!r} in {path.name}"
            )
        out[vtype] = name
    return out
