"""The docs site: a real `mkdocs build --strict`, offline, and its generated reference complete.

The build runs mkdocs's own command line in a subprocess whose sockets refuse every
network connection, into a temporary folder. The reference pages are generated from the
code by docs/hooks/reference.py; here they are checked against the code's own lists (the
controller registry, the typer app's `run` command, the topics table), read independently
of the hook, in the HTML mkdocs wrote.
"""

from __future__ import annotations

import dataclasses
import html
import importlib.util
import math
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
import typer.main

from bas_acc.cli import app
from bas_acc.config import RunConfig
from bas_acc.controllers import CONTROLLERS
from bas_acc.cosim.world import WORLDS, declared_world_options
from bas_acc.errors import ConfigError
from bas_acc.log.topics import TOPICS

ROOT = Path(__file__).resolve().parents[1]
REFUSED = "test_docs: network connection refused"

# every internet socket refused (and each attempt reported), then mkdocs's command line
OFFLINE = f"""
import socket, sys

def refuse(*args, **kwargs):
    print({REFUSED!r}, args[:2], file=sys.stderr)
    raise OSError("network access refused by tests/test_docs.py")

connect = socket.socket.connect

def guarded(self, address):
    if self.family in (socket.AF_INET, socket.AF_INET6):
        refuse(address)
    return connect(self, address)

socket.socket.connect = guarded
socket.create_connection = refuse
socket.getaddrinfo = refuse
"""
OFFLINE_MKDOCS = (
    OFFLINE
    + """
from mkdocs.__main__ import cli
cli.main(args=sys.argv[1:], prog_name="mkdocs")
"""
)


@pytest.fixture(scope="module")
def site(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("site")
    p = subprocess.run(
        [sys.executable, "-c", OFFLINE_MKDOCS, "build", "--strict", "--config-file",
         str(ROOT / "mkdocs.yml"), "--site-dir", str(out)],
        cwd=ROOT, capture_output=True, text=True, timeout=300,
        env={**os.environ, "NO_MKDOCS_2_WARNING": "1"},
    )  # fmt: skip
    assert p.returncode == 0, p.stderr[-4000:]
    assert REFUSED not in p.stderr, p.stderr[-4000:]
    return out


def test_the_offline_guard_refuses_a_connection():
    fetch = "import urllib.request; urllib.request.urlopen('http://example.com', timeout=5)"
    p = subprocess.run([sys.executable, "-c", OFFLINE + fetch], capture_output=True, text=True,
                       timeout=60)  # fmt: skip
    assert p.returncode != 0
    assert REFUSED in p.stderr and "network access refused by tests/test_docs.py" in p.stderr


def page(site: Path, path: str) -> str:
    return (site / path / "index.html").read_text()


def sections(doc: str) -> dict[str, str]:
    """The HTML of each ``<h2 id=...>`` section, up to the next ``<h2``."""
    parts = re.split(r'(?=<h2 id=")', doc)
    return {re.match(r'<h2 id="([^"]+)"', s).group(1): s for s in parts if s.startswith("<h2 id=")}


def codes(doc: str) -> set[str]:
    """Every inline code's text."""
    return {html.unescape(c) for c in re.findall(r"<code>([^<]*)</code>", doc)}


def test_the_site_builds_strict_offline_without_web_fonts(site):
    home = page(site, "")
    assert "<h1" in home
    for text in (home, page(site, "reference/cli")):
        assert "fonts.googleapis" not in text and "fonts.gstatic" not in text
    assert not list(site.rglob("*.py")), "the scripts in docs/ are not part of the site"


def test_every_registered_controller_is_listed_with_its_options(site):
    found = sections(page(site, "reference/controllers"))
    names = CONTROLLERS.names()
    assert len(names) >= 8
    for name in names:
        section = next((s for s in found.values() if f"<code>{name}</code>" in s[:300]), None)
        assert section is not None, f"controller {name} missing from reference/controllers"
        for option in CONTROLLERS.options(name):
            assert option.name in codes(section), (name, option.name)


def test_every_registered_world_is_listed_with_its_options(site):
    found = sections(page(site, "reference/worlds"))
    for name in WORLDS.names():
        assert name in found, f"world {name} missing from reference/worlds"
        for option in WORLDS.options(name):
            assert option.name in codes(found[name]), (name, option.name)


def _commands(cmd, path):
    yield path, cmd
    if hasattr(cmd, "list_commands"):
        for name in cmd.list_commands(None):
            yield from _commands(cmd.get_command(None, name), f"{path} {name}")


def test_every_run_option_and_every_command_is_listed(site):
    root = typer.main.get_command(app)
    found = sections(page(site, "reference/cli"))
    run = root.get_command(None, "run")
    flags = {flag for p in run.params for flag in (*p.opts, *p.secondary_opts)}
    assert {"--world", "--controller", "--gains", "--no-record", "--live"} <= flags
    listed = codes(found["bas-acc-run"])
    assert sorted(flags - listed) == []
    for path, cmd in _commands(root, "bas-acc"):
        if path == "bas-acc":
            continue
        key = path.replace(" ", "-")
        assert key in found, f"command {path} missing from reference/cli"
        for p in cmd.params:
            if p.param_type_name == "option":
                assert set(p.opts) <= codes(found[key]), (path, p.opts)


def test_every_topic_and_field_is_listed(site):
    doc = page(site, "reference/log-topics")
    found = sections(doc)
    assert {"/ego/state", "/acc/gap", "/events", "/traffic"} <= set(TOPICS)
    for name, topic in TOPICS.items():
        section = next((s for s in found.values() if f"<code>{name}</code>" in s[:300]), None)
        assert section is not None, f"topic {name} missing from reference/log-topics"
        assert {f.name for f in topic.fields} <= codes(section), name
        assert topic.schema_name in codes(section)


def test_every_run_field_and_option_is_in_the_configuration_page(site):
    listed = codes(page(site, "reference/configuration"))
    assert {f.name for f in dataclasses.fields(RunConfig)} <= listed
    assert set(declared_world_options()) <= listed
    assert {o.name for n in CONTROLLERS.names() for o in CONTROLLERS.options(n)} <= listed


def test_the_api_pages_document_the_main_classes(site):
    config = sections(page(site, "reference/api/bas_acc.config"))
    assert {"bas_acc.config.RunConfig", "bas_acc.config.resolve_run_config"} <= set(config)
    world = page(site, "reference/api/bas_acc.cosim.world")
    assert "BaseWorld" in world and "from_config" in world
    testing = sections(page(site, "reference/api/bas_acc.testing"))
    checks = ("assert_no_headway_violation", "check_controller", "check_world")
    assert {f"bas_acc.testing.{name}" for name in checks} <= set(testing)


def test_the_home_page_has_the_readme_quick_start_verbatim():
    readme = (ROOT / "README.md").read_text()
    home = (ROOT / "docs" / "index.md").read_text()
    blocks = re.findall(r"```sh\n(python3 -m venv[^\n]*)\n```", readme)
    assert len(blocks) >= 2
    for block in blocks[:2]:
        assert f"```sh\n{block}\n```" in home


def _hook():
    spec = importlib.util.spec_from_file_location(
        "docs_reference", ROOT / "docs/hooks/reference.py"
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _accepts(field: str, value: object) -> bool:
    """Whether RunConfig takes ``field=value``; a refusal must name that field."""
    try:  # a start safe at any tau_d: 10 m/s ahead, 1 m/s, 1 km behind
        RunConfig(world="analytic", world_options={"initial": "10,1,1000"}, **{field: value})
    except ConfigError as exc:
        assert str(exc).startswith(f"{field} "), str(exc)
        return False
    return True


def test_the_run_field_domains_the_docs_state_are_the_ones_runconfig_checks():
    domains = _hook().run_fields()
    assert set(domains) == {f.name for f in dataclasses.fields(RunConfig)}
    probed = 0
    for field, d in domains.items():
        integer = field == "seed"
        if d.low is not None:
            below = d.low - 1 if integer else math.nextafter(d.low, -math.inf)
            assert not _accepts(field, below), (field, below)
            assert _accepts(field, d.low) is not d.low_open, (field, d.low)
            probed += 1
        if d.high is not None:
            above = d.high + 1 if integer else math.nextafter(d.high, math.inf) * (1 + 1e-9)
            assert _accepts(field, d.high), (field, d.high)
            assert not _accepts(field, above), (field, above)
            probed += 1
    assert probed >= 8
