"""MkDocs hook: the reference pages, generated from the code at build time so they cannot drift.

``mkdocs.yml`` loads this file under ``hooks:``. :func:`on_files` adds these pages to
the site before the navigation is built (none of them is a file in ``docs/``):

- ``reference/cli.md``: every command, argument and option of the typer app
  (:data:`bas_acc.cli.app`, read through ``typer.main.get_command``), controller
  options included, as ``bas-acc --help`` has them;
- ``reference/configuration.md``: the run's fields (:class:`bas_acc.config.RunConfig`)
  with type, domain and default, then every world's and every controller's
  :class:`~bas_acc.plugins.Option`;
- ``reference/controllers.md``, ``reference/worlds.md``: the registries
  (:data:`bas_acc.controllers.CONTROLLERS`, :data:`bas_acc.cosim.world.WORLDS`);
- ``reference/scenarios.md``: the bundled scenarios
  (:func:`bas_acc.cosim.scenarios.list_scenarios`);
- ``reference/log-topics.md``: the topics table (:data:`bas_acc.log.topics.TOPICS`);
- ``reference/api/*.md``: the Python API, one page per module in :data:`API_MODULES`,
  rendered by mkdocstrings.

The run fields' domains are the one part written here (:data:`RUN_FIELDS`): RunConfig
checks its own fields in code, not through ``Option``; ``tests/test_docs.py`` probes
every bound stated here against RunConfig, and the build fails on a field that is
not described (or described but gone).
"""

from __future__ import annotations

import dataclasses
import html
import inspect
import re
from collections.abc import Iterable
from typing import Any, NamedTuple

#: The public modules whose API pages mkdocstrings renders: (module, what it is).
API_MODULES = (
    ("bas_acc.config", "the run configuration"),
    ("bas_acc.plugins", "registries and the options a plugin declares"),
    ("bas_acc.controllers", "the controllers and their interface"),
    ("bas_acc.cosim.world", "the world interface and registry"),
    ("bas_acc.cosim.run", "one run from a configuration"),
    ("bas_acc.log", "the MCAP recorder and reader"),
    ("bas_acc.log.topics", "the topics table"),
    ("bas_acc.analysis", "metrics on a log"),
    ("bas_acc.testing", "assertions, plugin checkers and the acc_run pytest fixture"),
    ("bas_acc.batch", "batch specs, pools and results"),
    ("bas_acc.disturbances", "seeded disturbance injectors"),
    ("bas_acc.interrupt", "SIGINT/SIGTERM handling"),
    ("bas_acc.errors", "the exceptions"),
)


class Domain(NamedTuple):
    """A run field's domain as the docs state it; numbers: ``(low, high)``, ``low`` open or not.

    ``low``/``high`` are None where there is no bound; ``text`` is the domain in words
    (shown as is), ``unit`` its unit.
    """

    text: str
    unit: str = ""
    low: float | None = None
    low_open: bool = True
    high: float | None = None


def run_fields() -> dict[str, Domain]:
    """The domain of every field of :class:`~bas_acc.config.RunConfig` (probed by the tests)."""
    from bas_acc import config

    seed_max = config.MAX_SEED
    return {
        "world": Domain("a registered world ([Worlds](worlds.md)) or `package.module:Class`"),
        "world_options": Domain(
            "the options the world declares (below), given as flat top-level keys"
        ),
        "controller": Domain(
            "a registered controller ([Controllers](controllers.md)) or `package.module:Class`; "
            "a comma-separated list gives one per controlled vehicle"
        ),
        "controller_options": Domain(
            "the options the controller declares (below), given as flat top-level keys"
        ),
        "v_desired": Domain(
            f"finite, in (0, {config.MAX_SPEED:g}]", "m/s", 0.0, True, config.MAX_SPEED
        ),
        "tau_d": Domain(f"finite, in (0, {config.MAX_TAU_D:g}]", "s", 0.0, True, config.MAX_TAU_D),
        "disturbances": Domain(
            "a list of disturbance specs ([Add a lead profile or a disturbance]"
            "(../how-to/lead-and-disturbances.md)); every `period` at least 2·dt (as the "
            "lead's sinusoid); lead ones only in a world with a scripted lead, none when "
            "the world's own model drives the follower"
        ),
        "duration": Domain(
            f"finite, > 0, at least `dt`, `duration/dt` at most {config.MAX_STEPS:.0e} steps",
            "s",
            0.0,
            True,
            None,
        ),
        "dt": Domain("finite, in (0, 1]", "s", 0.0, True, 1.0),
        "seed": Domain(
            f"an integer in [0, {seed_max}] (SUMO's seed is a C int)", "", 0, False, seed_max
        ),
        "out": Domain(
            "a path of the `.mcap` log (default `logs/<time>-<scenario>-<controller>.mcap`)"
        ),
        "record": Domain("`true` or `false`: write the log"),
        "log_rate": Domain(
            "finite, > 0, at most 1/dt and dividing it (every k-th step is written); "
            "unset: every step",
            "Hz",
        ),
    }


# --- text helpers ---------------------------------------------------------------------------

_ESCAPE = re.compile(r"([\\`*_\[\]|{}])")


def text(value: object) -> str:
    """Free text for a Markdown table cell: HTML and Markdown metacharacters escaped."""
    return _ESCAPE.sub(r"\\\1", html.escape(" ".join(str(value).split()), quote=False))


_RST_CODE = re.compile(r"``(.+?)``")
_RST_ROLE = re.compile(r":[a-z]+:`~?([^`]+)`")


def doc_text(value: object) -> str:
    """Docstring text for a cell: its ````code```` and ``:role:`target``` as inline code."""
    parts = re.split(r"(``.+?``|:[a-z]+:`~?[^`]+`)", " ".join(str(value).split()))
    out = []
    for part in parts:
        m = _RST_CODE.fullmatch(part) or _RST_ROLE.fullmatch(part)
        out.append(code(m.group(1)) if m else text(part))
    return "".join(out)


def value(v: object) -> str:
    """A default as it is written in a run TOML: ``true``, ``[]``, ``K2``."""
    if isinstance(v, bool):
        return code(str(v).lower())
    if isinstance(v, (tuple, list)):
        return code("[" + ", ".join(map(str, v)) + "]")
    return code(v)


def code(value: object) -> str:
    """``value`` as inline code (backticks inside it are doubled around)."""
    s = str(value)
    fence = "``" if "`" in s else "`"
    pad = " " if s.startswith("`") or s.endswith("`") else ""
    return f"{fence}{pad}{s}{pad}{fence}"


def table(header: Iterable[str], rows: Iterable[Iterable[str]]) -> str:
    """A Markdown table; an empty cell shows as a dash."""
    head = list(header)
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    lines += ["| " + " | ".join(c or "—" for c in row) + " |" for row in rows]
    return "\n".join(lines) + "\n"


def first_paragraph(doc: str | None) -> str:
    """A docstring's first paragraph on one line."""
    return " ".join(inspect.cleandoc(doc or "").split("\n\n")[0].split())


def listed(names: Iterable[str]) -> str:
    """``names`` sorted, as inline code, comma-separated."""
    return ", ".join(code(n) for n in sorted(names))


def anchor(name: str) -> str:
    """An HTML id for ``name`` (``bas-acc batch run`` → ``bas-acc-batch-run``)."""
    return re.sub(r"[^a-z0-9]+", "-", name.lower()).strip("-")


def number(x: float) -> str:
    """A bound as text (``1e+06`` for big ones)."""
    return f"{x:g}"


def option_domain(o: Any) -> str:
    """An :class:`~bas_acc.plugins.Option`'s domain in words, from its fields."""
    parts = []
    if o.kind is bool:
        parts.append("`true` or `false`")
    elif o.kind is dict:
        parts.append("a table")
    elif o.kind in (int, float):
        low, high = o.minimum, o.maximum
        kind = "an integer" if o.kind is int else "finite"
        if low is not None and high is not None:
            parts.append(f"{kind}, in {'(' if o.exclusive else '['}{number(low)}, {number(high)}]")
        elif low is not None:
            parts.append(f"{kind}, {'>' if o.exclusive else '≥'} {number(low)}")
        elif high is not None:
            parts.append(f"{kind}, ≤ {number(high)}")
        else:
            parts.append(kind)
    elif o.kind is str:
        if o.choices:
            parts.append("one of " + ", ".join(code(c) for c in o.choices))
        else:
            parts.append("a non-empty string")
    if o.check is not None:
        checked = first_paragraph(getattr(o.check, "__doc__", ""))
        name = f"{o.check.__module__}.{o.check.__qualname__}"
        parts.append(f"checked by {code(name)}" + (f": {doc_text(checked)}" if checked else ""))
    return "; ".join(parts)


def option_rows(options: Iterable[Any], owners: dict[str, tuple[str, ...]] | None = None) -> list:
    """Table rows of ``Option``s: name, type, default, unit, domain, help (and who declares it)."""
    rows = []
    for o in options:
        kind = "table" if o.kind is dict else o.kind.__name__
        default = "—" if o.default is None else value(o.default)
        row = [code(o.name), kind, default, text(o.unit), option_domain(o), text(o.help)]
        if owners is not None:
            row.append(", ".join(code(n) for n in owners.get(o.name, ())))
        rows.append(row)
    return rows


# --- pages ----------------------------------------------------------------------------------


def _commands(cmd: Any, path: str) -> Iterable[tuple[str, Any]]:
    """``(path, command)`` of ``cmd`` and every subcommand, depth first (groups included)."""
    yield path, cmd
    if hasattr(cmd, "list_commands"):
        for name in cmd.list_commands(None):
            yield from _commands(cmd.get_command(None, name), f"{path} {name}")


def _param_type(p: Any) -> str:
    try:
        shown = p.display_type(None)
    except Exception:  # a parameter type typer cannot show: its annotation
        shown = str(getattr(p.type_descriptor, "annotation", ""))
    return shown.strip("<>")


def _param_default(p: Any) -> str:
    default = p.default
    if default is None or (getattr(p, "is_flag", False) and default is False):
        return ""
    if isinstance(default, (list, tuple)):
        default = ",".join(map(str, default))
    return value(default)


def cli_page() -> str:
    """Every command of ``bas-acc`` with its arguments and options."""
    import typer.main

    from bas_acc.cli import app

    root = typer.main.get_command(app)
    out = [
        "# Command line\n",
        "Generated from the typer application `bas_acc.cli.app` when the site is built: "
        "every command, argument and option `bas-acc --help` shows, the options of every "
        "registered controller included (a plugin's controller adds its own). Bad input "
        "is one `error:` line and exit code 2, before anything runs.\n",
    ]
    for path, cmd in _commands(root, "bas-acc"):
        if path == "bas-acc":
            out.append(text(cmd.help or "") + "\n")
            continue
        out.append(f"## `{path}` {{#{anchor(path)}}}\n")
        out.append(text(inspect.cleandoc(cmd.help or "")) + "\n")
        if hasattr(cmd, "list_commands"):
            subs = ", ".join(
                f"[`{path} {n}`](#{anchor(f'{path} {n}')})" for n in cmd.list_commands(None)
            )
            out.append(f"Subcommands: {subs}.\n")
        args = [p for p in cmd.params if p.param_type_name == "argument"]
        opts = [p for p in cmd.params if p.param_type_name == "option" and not p.hidden]
        if args:
            rows = [
                [code(p.name.upper()), _param_type(p), "yes" if p.required else "no",
                 "yes" if p.multiple or p.nargs == -1 else "no", text(p.help or "")]
                for p in args
            ]  # fmt: skip
            out.append(table(["argument", "type", "required", "several", "what"], rows))
        if opts:
            rows = []
            for p in opts:
                names = ", ".join(code(o) for o in (*p.opts, *p.secondary_opts))
                rows.append([
                    names, _param_type(p), _param_default(p),
                    "yes" if p.required else "", "yes" if p.multiple else "", text(p.help or ""),
                ])  # fmt: skip
            out.append(table(["option", "type", "default", "required", "repeatable", "what"], rows))
    return "\n".join(out)


def configuration_page() -> str:
    """The run's fields, then the worlds' and the controllers' options."""
    from bas_acc.config import RunConfig
    from bas_acc.controllers import declared_options
    from bas_acc.cosim.world import declared_world_options

    described = run_fields()
    fields = dataclasses.fields(RunConfig)
    names = [f.name for f in fields]
    missing = sorted(set(names) - set(described))
    stale = sorted(set(described) - set(names))
    if missing or stale:
        raise RuntimeError(
            f"docs/hooks/reference.py: RunConfig fields without a domain {missing}, "
            f"domains of fields RunConfig lacks {stale}"
        )
    rows = []
    for f in fields:
        if f.default is not dataclasses.MISSING:
            default = f.default
        elif f.default_factory is not dataclasses.MISSING:
            default = f.default_factory()
        else:
            default = None
        d = described[f.name]
        shown = "—" if default is None or default == {} else value(default)
        rows.append([code(f.name), code(f.type), shown, text(d.unit), d.text])
    worlds = declared_world_options()
    controllers = declared_options()
    return "\n".join(
        [
            "# Run configuration\n",
            "Generated from the code when the site is built. Every run (`bas-acc run`, each "
            "run of a batch, each point of `robustness`) is one `bas_acc.config.RunConfig`, "
            "checked in one place before anything starts. Files (`--config RUN.toml`), the "
            "command line, batch specs and the log's `config` metadata use the same keys, "
            "flat (`snake_case` or `kebab-case`): the run's fields, the chosen world's "
            "options and the chosen controller's options. An option given where it does not "
            "apply is refused, except a controller option the chosen controller does not "
            "take, which is named in a `warning:` line and left out, so the logged "
            "`config` is exactly what ran.\n",
            "## Fields of every run {#run-fields}\n",
            "`world_options` and `controller_options` are not keys of their own in a file: "
            "their entries are top-level keys.\n",
            table(["field", "type", "default", "unit", "domain"], rows),
            "The defaults above are `RunConfig`'s; `bas-acc run` resolves a run with "
            "`bas_acc.config.resolve_run_config`, which starts from the world's defaults (a "
            "scenario's `duration`, `dt`, `v_desired`, `tau_d`). On the command line `tau_d` "
            "is `--tau` and `disturbances` is `--disturbance` (repeatable).\n",
            "## World options {#world-options}\n",
            "Each world declares the options it takes (`bas_acc.plugins.Option`); an option "
            "of another world is refused. *worlds* says which registered worlds declare it.\n",
            table(
                ["option", "type", "default", "unit", "domain", "what", "worlds"],
                option_rows(
                    [o for o, _ in worlds.values()], {k: w for k, (_, w) in worlds.items()}
                ),
            ),
            "## Controller options {#controller-options}\n",
            "Each controller declares the options it takes; every controller also gets the "
            "run's `v_desired` and `tau_d`. On the command line each is `--NAME` "
            "(`--no-NAME` for a false boolean).\n",
            table(
                ["option", "type", "default", "unit", "domain", "what", "controllers"],
                option_rows(
                    [o for o, _ in controllers.values()],
                    {k: c for k, (_, c) in controllers.items()},
                ),
            ),
        ]
    )


def controllers_page() -> str:
    """Every registered controller: class, what it is, SUMO model, options."""
    from bas_acc.controllers import CONTROLLERS

    out = [
        "# Controllers\n",
        "Generated from the registry `bas_acc.controllers.CONTROLLERS` (the entry-point "
        "group `bas_acc.controllers`, built-ins included) when the site is built; "
        "`bas-acc controllers` lists the same. See [Add a controller]"
        "(../how-to/add-controller.md) to register your own.\n",
    ]
    for name in CONTROLLERS.names():
        cls = CONTROLLERS.load(name)
        out.append(f"## `{name}` {{#{anchor(name)}}}\n")
        out.append(f"Class {code(f'{cls.__module__}:{cls.__qualname__}')}.\n")
        out.append(doc_text(first_paragraph(cls.__doc__)) + "\n")
        model = getattr(cls, "simulator_model", "") or ""
        if model:
            out.append(
                f'SUMO\'s own `carFollowModel="{model}"` drives the vehicle; the loop only '
                "observes and logs it.\n"
            )
        options = CONTROLLERS.options(name)
        if options:
            out.append(table(["option", "type", "default", "unit", "domain", "what"],
                             option_rows(options)))  # fmt: skip
        else:
            out.append("No options of its own.\n")
    return "\n".join(out)


def worlds_page() -> str:
    """Every registered world: class, what it is, options, models it hosts."""
    from bas_acc.cosim.world import WORLDS, world_class

    out = [
        "# Worlds\n",
        "Generated from the registry `bas_acc.cosim.world.WORLDS` (the entry-point group "
        "`bas_acc.worlds`, built-ins included) when the site is built. See [Add a world]"
        "(../how-to/add-world.md) to register your own.\n",
    ]
    for name in WORLDS.names():
        cls = world_class(name)
        out.append(f"## `{name}` {{#{anchor(name)}}}\n")
        out.append(f"Class {code(f'{cls.__module__}:{cls.__qualname__}')}.\n")
        out.append(doc_text(first_paragraph(cls.__doc__)) + "\n")
        models = sorted(cls.simulator_models)
        facts = [
            "hosts SUMO's models " + ", ".join(code(m) for m in models)
            if models
            else "hosts no simulator model",
            "has a scripted lead (`lead:` disturbances apply)"
            if cls.scripted_lead
            else "has no scripted lead",
        ]
        out.append("It " + "; ".join(facts) + ".\n")
        if cls.options:
            out.append(table(["option", "type", "default", "unit", "domain", "what"],
                             option_rows(cls.options)))  # fmt: skip
        else:
            out.append("No options of its own.\n")
    return "\n".join(out)


def scenarios_page() -> str:
    """The bundled scenarios and their settings."""
    from bas_acc.cosim.scenarios import list_scenarios

    rows = []
    for s in list_scenarios():
        initial = s.initial
        start = (
            "—" if initial is None else f"{initial.v_lead:g}, {initial.v_ego:g}, {initial.gap:g}"
        )
        rows.append([
            code(s.name), text(s.description), f"{s.duration:g}", f"{s.dt:g}",
            f"{s.v_desired:g}", f"{s.tau_d:g}", code(s.ego_id), start,
        ])  # fmt: skip
    return "\n".join(
        [
            "# Scenarios\n",
            "Generated from `bas_acc.cosim.scenarios.list_scenarios()` when the site is built; "
            "`bas-acc scenarios` lists the same. Each is a folder of the repository's top-level "
            "`sumo_configs/` (installed as `bas_acc.sumo_configs`, found by "
            "`bas_acc.cosim.scenarios.scenario_dir(name)`) with its `.sumocfg`, network, "
            "routes, `scenario.toml`, the plain-XML sources and the script that generated the "
            "network. The settings below are the run's defaults when the scenario is chosen "
            "(`--scenario NAME`; in the analytic world the scenario's initial state and "
            "scripted lead).\n",
            table(
                [
                    "scenario",
                    "what",
                    "duration [s]",
                    "dt [s]",
                    "v_desired [m/s]",
                    "tau_d [s]",
                    "ego",
                    "analytic start V_LEAD, V_EGO, GAP",
                ],
                rows,
            ),  # fmt: skip
        ]
    )


def topics_page() -> str:
    """Every topic of the topics table with its fields, then the events and metadata."""
    from bas_acc.log import topics as t

    out = [
        "# Log topics\n",
        "Generated from the topics table `bas_acc.log.topics.TOPICS` when the site is built: "
        "the recorder writes exactly these fields and the reader reads them. SI units; `t` "
        "is the simulation time [s], the MCAP log time the same instant in nanoseconds. "
        "The per-step topics are protobuf (proto2; field number = the field's position "
        "below; the schema, a `FileDescriptorSet`, is in the file), the others JSON with "
        "a JSON Schema. A nullable field is null where the value is absent. See "
        "[Log format](log-format.md) for the file around them.\n",
        table(
            ["topic", "schema", "encoding", "written", "what"],
            [
                [
                    f"[{code(topic.name)}](#{anchor(topic.name)})",
                    code(topic.schema_name),
                    topic.encoding,
                    (
                        "every step"
                        if topic.only_if is None
                        else f"every step while `{topic.only_if}` is set"
                    )
                    if topic.per_step
                    else "on its own",
                    text(topic.description),
                ]
                for topic in t.TOPICS.values()
            ],  # fmt: skip
        ),
    ]
    for topic in t.TOPICS.values():
        out.append(f"## `{topic.name}` {{#{anchor(topic.name)}}}\n")
        out.append(
            f"{text(topic.description)}. Schema {code(topic.schema_name)}, {topic.encoding}.\n"
        )
        rows = []
        for f in topic.fields:
            kind = f"array of {f.items}" if f.items else f.type
            source = (f.source or f.name) if topic.per_step else ""
            rows.append([
                code(f.name), kind, text(f.unit), "yes" if f.nullable else "",
                text(f.description), code(source) if source else "",
            ])  # fmt: skip
        out.append(table(["field", "type", "unit", "nullable", "what", "StepRecord field"], rows))
    out += [
        f"## `{t.SCENE_TOPIC}` {{#{anchor(t.SCENE_TOPIC)}}}\n",
        "A `foxglove.SceneUpdate` (protobuf, Foxglove's own schema) at 10 Hz in frame "
        "`road`: the vehicles as boxes and the safe zone τ_d·v in front of each follower, "
        "green turning red as h falls.\n",
        "## Several vehicles {#namespaces}\n",
        "A run of several controlled vehicles (a platoon, a list of SUMO egos) writes each "
        "vehicle's per-step topics under its own namespace, `/<vehicle>/ego/state`, "
        "`/<vehicle>/acc/gap`, …, and no top-level ones.\n",
        "## Event kinds and end reasons {#event-kinds}\n",
        f"`kind` of an `/events` message is one of {listed(t.EVENT_KINDS)}. "
        f"The `end` event's `detail.reason` says why the run ended: a run that ended for "
        f"{listed(t.JUDGEABLE_END_REASONS)} ran as configured and "
        f"can be judged; one that ended for "
        f"{listed(t.UNJUDGEABLE_END_REASONS)} cannot "
        "([What check certifies](../explanation/check.md)).\n",
        "## Metadata and attachments {#metadata}\n",
        f"The first record after the header is the metadata record {code(t.RUN_METADATA)}: "
        "`config`, the resolved configuration as JSON (the keys of "
        "[Run configuration](configuration.md)); `versions`, Python's and the packages' "
        "versions as JSON; `platform`. The scenario files and a replayed lead's file are "
        "attachments.\n",
        f"`{t.TRAFFIC_TOPIC}` is written at {t.TRAFFIC_HZ:g} Hz from t = 0 by worlds that "
        "report their traffic.\n",
    ]
    return "\n".join(out)


def api_page(module: str, what: str) -> str:
    """The mkdocstrings page of one module.

    ``bas_acc.cosim`` has no ``__init__.py`` (a namespace package), which griffe does not
    enter from ``bas_acc``: its modules are found as ``cosim.*`` on the search path
    ``bas_acc`` (``mkdocs.yml``), and shown under their full name.
    """
    found = module.removeprefix("bas_acc.") if module.startswith("bas_acc.cosim.") else module
    return f"# `{module}`\n\n{what[0].upper()}{what[1:]}.\n\n::: {found}\n"


def api_index() -> str:
    """The list of API pages."""
    rows = [[f"[{code(m)}]({m}.md)", text(what)] for m, what in API_MODULES]
    return "\n".join(
        [
            "# Python API\n",
            "Rendered by mkdocstrings from the docstrings when the site is built.\n",
            table(["module", "what"], rows),
        ]
    )


def generate() -> dict[str, str]:
    """Every generated page: path under ``docs/`` → Markdown."""
    pages = {
        "reference/cli.md": cli_page(),
        "reference/configuration.md": configuration_page(),
        "reference/controllers.md": controllers_page(),
        "reference/worlds.md": worlds_page(),
        "reference/scenarios.md": scenarios_page(),
        "reference/log-topics.md": topics_page(),
        "reference/api/index.md": api_index(),
    }
    for module, what in API_MODULES:
        pages[f"reference/api/{module}.md"] = api_page(module, what)
    return pages


# --- the hook -------------------------------------------------------------------------------


def on_files(files: Any, config: Any) -> Any:
    """Add the generated pages to the site (mkdocs ``on_files`` event)."""
    from mkdocs.structure.files import File

    for path, content in generate().items():
        if files.get_file_from_path(path) is not None:
            raise RuntimeError(f"docs/{path} is generated: remove the file of that name")
        files.append(File.generated(config, path, content=content))
    return files
