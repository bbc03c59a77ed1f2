"""Plugins: registries filled from entry points, and the options a plugin declares.

A registry (one per concept: :data:`bas_acc.controllers.CONTROLLERS`, the worlds)
lists the entry points of its group, bas_acc's own built-ins the same way as any
other package's, as Gymnasium does for environments and pytest for plugins. A
plugin class declares the run options it takes once, as :class:`Option` objects; the
run configuration, the TOML files and the command line take them from there.

A package adds a controller without editing bas_acc::

    [project.entry-points."bas_acc.controllers"]
    linear-cth = "my_acc.cth:LinearCTH"

and ``package.module:Class`` names one directly, for quick experiments.

A plugin runs inside the run's process, so what it does wrong is caught where it is
called (:func:`plugin_call`) and becomes one :class:`PluginError` line naming the
plugin, the call and what happened: an exception, ``sys.exit``, or a value of the
wrong kind. The run then ends with an ``error`` event (see :mod:`bas_acc.cosim.loop`).
"""

from __future__ import annotations

import contextlib
import importlib
import importlib.metadata
import math
import os
import re
import sys
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass
from typing import Any

from bas_acc.errors import BasAccError, ConfigError

__all__ = [
    "Option",
    "PluginError",
    "Registry",
    "check_options",
    "failure",
    "plugin_call",
    "plugin_name",
    "stdout_to_stderr",
]

_NAME = re.compile(r"^[a-z][a-z0-9_]*$")
_REFERENCE = re.compile(r"^[A-Za-z_][\w.]*:[A-Za-z_]\w*$")


@dataclass(frozen=True)
class Option:
    """One run option a plugin takes: its name, type, default, unit and domain.

    ``kind`` is ``float``, ``int``, ``str``, ``bool`` or ``dict`` (a table of options,
    such as the highway world's ``[highway]``). Numbers must be finite, at least
    ``minimum`` (above it if ``exclusive``) and at most ``maximum``; strings one of
    ``choices`` when given.
    ``check`` is an extra validator (for example a gains parser) that raises
    :class:`ConfigError` and may normalize the value.
    """

    name: str
    kind: type
    default: Any
    unit: str = ""
    help: str = ""
    choices: tuple[str, ...] = ()
    minimum: float | None = None
    exclusive: bool = False
    check: Any = None
    maximum: float | None = None

    def __post_init__(self) -> None:
        if not _NAME.match(self.name):
            raise ValueError(f"option names are snake_case identifiers, got {self.name!r}")
        if self.kind not in (float, int, str, bool, dict):
            raise ValueError(
                f"option kind must be float, int, str, bool or dict, got {self.kind!r}"
            )

    def parse(self, value: Any) -> Any:
        """``value`` checked against the type and domain; raises a one-line ConfigError."""
        name = self.name
        if self.kind is bool:
            if not isinstance(value, bool):
                raise ConfigError(f"{name} must be true or false, got {name}={value!r}")
        elif self.kind in (int, float):
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ConfigError(f"{name} must be a number, got {name}={value!r}")
            if self.kind is int and not isinstance(value, int):
                raise ConfigError(f"{name} must be an integer, got {name}={value!r}")
            if not math.isfinite(value):
                raise ConfigError(f"{name} must be a finite number, got {name}={value!r}")
            low = self.minimum
            if low is not None and (value <= low if self.exclusive else value < low):
                op = ">" if self.exclusive else ">="
                raise ConfigError(
                    f"{name} must be {op} {low:g}{self.unit_text}, got {name}={value!r}"
                )
            high = self.maximum
            if high is not None and value > high:
                raise ConfigError(
                    f"{name} must be <= {high:g}{self.unit_text}, got {name}={value!r}"
                )
            value = self.kind(value)
        elif self.kind is dict:
            if not isinstance(value, Mapping):
                raise ConfigError(f"{name} must be a table of options, got {name}={value!r}")
            value = dict(value)
        elif self.kind is str:
            if self.check is None or not isinstance(value, (list, tuple)):
                if not isinstance(value, str) or not value.strip():
                    raise ConfigError(f"{name} must be a non-empty string, got {name}={value!r}")
                value = value.strip()
            if self.choices:
                if value.lower() not in self.choices:
                    allowed = ", ".join(self.choices)
                    raise ConfigError(f"{name} must be one of {allowed}, got {name}={value!r}")
                value = value.lower()
        if self.check is not None:
            value = self.check(value)
        return value

    @property
    def unit_text(self) -> str:
        """`` [unit]`` for messages, or empty."""
        return f" [{self.unit}]" if self.unit else ""

    def describe(self) -> str:
        """One line for help texts: ``gamma (float, default 1) barrier-state gain``."""
        kind = "table" if self.kind is dict else self.kind.__name__
        what = "/".join(self.choices) if self.choices else kind
        default = "" if self.default is None else f", default {self.default}"
        unit = f" [{self.unit}]" if self.unit else ""
        return f"{self.name} ({what}{default}){unit} {self.help}".strip()


def check_options(owner: str, declared: Iterable[Option], given: dict[str, Any]) -> dict[str, Any]:
    """``given`` checked against ``declared``, defaults filled in; unknown names refused."""
    by_name = {o.name: o for o in declared}
    unknown = sorted(set(given) - set(by_name))
    if unknown:
        takes = ", ".join(by_name) or "no options"
        raise ConfigError(f"{owner} takes {takes}, got {unknown[0]}={given[unknown[0]]!r}")
    out: dict[str, Any] = {}
    for name, option in by_name.items():
        value = given.get(name, option.default)
        out[name] = None if value is None else option.parse(value)
    return out


class PluginError(BasAccError, RuntimeError):
    """A plugin raised, called ``sys.exit`` or returned what it must not: the run ends."""


_NAMES: dict[type, tuple[str, str]] = {}  # class -> (what, the name it was loaded by)


def plugin_name(obj: object) -> str:
    """``controller 'mypkg.ctrl:Bad'``: what ``obj`` is and the name it was chosen by.

    A class not loaded through a :class:`Registry` is named by its module and class;
    a wrapper (bas_acc's own, around a plugin) names what it wraps as ``__wrapped__``.
    """
    if not isinstance(obj, type):
        try:
            inner = obj.__dict__.get("__wrapped__")
        except AttributeError:  # no instance dict
            inner = None
        if inner is not None:
            return plugin_name(inner)
    cls = obj if isinstance(obj, type) else type(obj)
    what, name = _NAMES.get(cls, ("plugin", f"{cls.__module__}:{cls.__qualname__}"))
    return f"{what} {name!r}"


def _exception_text(exc: BaseException) -> str:
    if isinstance(exc, SystemExit):
        return f"called sys.exit({exc.code!r})"
    try:  # a plugin's own exception may fail to print itself
        text = str(exc).strip()
    except Exception:  # noqa: BLE001 - still one line naming what was raised
        text = "(its message could not be printed)"
    line = text.splitlines()[0] if text else ""
    return f"raised {type(exc).__name__}" + (f": {line}" if line else "")


def failure(
    obj: object, call: str, exc: BaseException | str, t: float | None = None
) -> PluginError:
    """The :class:`PluginError` of ``obj``'s ``call`` that raised ``exc`` (or did what a text says).

    ``controller 'mypkg.ctrl:Bad' step raised ZeroDivisionError: division by zero at
    t=1.230 s``; ``t`` [s] is the run's time, when it has one.
    """
    what = exc if isinstance(exc, str) else _exception_text(exc)
    at = "" if t is None else f" at t={t:.3f} s"
    return PluginError(f"{plugin_name(obj)} {call} {what}{at}")


def plugin_call(obj: object, call: str, fn: Any, *args: Any, **kwargs: Any) -> Any:
    """``fn(*args, **kwargs)``, a call into plugin ``obj``; what it raises becomes one line.

    A :class:`~bas_acc.errors.BasAccError` (a world's own one-line error) and
    ``KeyboardInterrupt`` (a signal) pass through; any other exception and
    ``SystemExit`` become :func:`failure`.
    """
    try:
        return fn(*args, **kwargs)
    except (BasAccError, KeyboardInterrupt):
        raise
    except (Exception, SystemExit) as exc:  # noqa: BLE001 - a plugin's failure, in one line
        raise failure(obj, call, exc) from None


@contextlib.contextmanager
def stdout_to_stderr(active: bool = True) -> Iterator[None]:
    """Within (if ``active``): plugin output goes to stderr, ``--json``'s stdout stays one object.

    Python's ``sys.stdout`` and file descriptor 1 (a C extension's ``printf``) both
    point at stderr; both are put back on the way out.
    """
    if not active:
        yield
        return
    saved = None
    with contextlib.suppress(OSError, ValueError):
        sys.stdout.flush()
        saved = os.dup(1)
        os.dup2(2, 1)
    try:
        with contextlib.redirect_stdout(sys.stderr):
            yield
    finally:
        with contextlib.suppress(OSError, ValueError):
            sys.stderr.flush()
        if saved is not None:
            os.dup2(saved, 1)
            os.close(saved)


def _load_error(exc: BaseException) -> str:
    """``SyntaxError: invalid syntax (bad.py, line 3)``: why a plugin's module did not import."""
    if isinstance(exc, SystemExit):
        return f"its import called sys.exit({exc.code!r})"
    text = str(exc).strip()
    return f"{type(exc).__name__}: {text.splitlines()[0]}" if text else type(exc).__name__


class Registry:
    """Named plugin classes from the entry-point group ``group`` (``what``: for messages).

    :meth:`load` also takes ``package.module:Class``. The entry points are read
    once, on first use; two packages registering one name is an error naming both.
    A class that lacks a name of ``contract`` is refused when loaded (``hint``
    ends that message: what to implement or subclass).
    """

    def __init__(
        self, group: str, what: str, contract: tuple[str, ...] = (), hint: str = ""
    ) -> None:
        self.group = group
        self.what = what
        self.contract = contract
        self.hint = hint
        self._entries: dict[str, importlib.metadata.EntryPoint] | None = None
        self._loaded: dict[str, type] = {}

    def _read(self) -> dict[str, importlib.metadata.EntryPoint]:
        if self._entries is None:
            entries: dict[str, importlib.metadata.EntryPoint] = {}
            for ep in importlib.metadata.entry_points(group=self.group):
                other = entries.get(ep.name)
                if other is not None and other.value != ep.value:
                    raise ConfigError(
                        f"{self.what} {ep.name!r} is registered twice: {other.value} and {ep.value}"
                    )
                entries[ep.name] = ep
            if not entries:
                raise ConfigError(
                    f"no {self.what}s registered in entry-point group {self.group!r}: "
                    "is bas_acc installed (pip install -e .)?"
                )
            self._entries = entries
        return self._entries

    def names(self) -> tuple[str, ...]:
        """Every registered name, sorted."""
        return tuple(sorted(self._read()))

    def __contains__(self, name: object) -> bool:
        return isinstance(name, str) and (name in self._read() or bool(_REFERENCE.match(name)))

    def load(self, name: str) -> type:
        """The class registered as ``name``, or named by ``package.module:Class``."""
        if name in self._loaded:
            return self._loaded[name]
        entries = self._read()
        if name in entries:
            try:
                cls = entries[name].load()
            except (Exception, SystemExit) as exc:  # noqa: BLE001 - a broken plugin, one line
                raise ConfigError(
                    f"{self.what} {name!r} ({entries[name].value}) cannot be loaded: "
                    f"{_load_error(exc)}"
                ) from None
        elif _REFERENCE.match(name):
            module, _, attr = name.partition(":")
            try:
                cls = getattr(importlib.import_module(module), attr)
            except (ImportError, AttributeError) as exc:
                raise ConfigError(f"{self.what} {name!r} cannot be loaded: {exc}") from None
            except (Exception, SystemExit) as exc:  # noqa: BLE001 - its import raised
                raise ConfigError(
                    f"{self.what} {name!r} cannot be loaded: {_load_error(exc)}"
                ) from None
        else:
            raise ConfigError(
                f"{self.what} must be one of {', '.join(self.names())} or package.module:Class, "
                f"got {self.what}={name!r}"
            )
        self._loaded[name] = self.check(cls, name)
        return cls

    def name_of(self, cls: type) -> str:
        """The name ``cls`` is registered by, else its ``package.module:Class``."""
        reference = f"{cls.__module__}:{cls.__qualname__}"
        for name, ep in self._read().items():
            if ep.value.replace(" ", "") == reference:
                return name
        return reference

    def check(self, cls: object, name: str) -> type:
        """``cls`` if it is a class with every name of the contract, else a one-line ConfigError.

        ``name`` is the name it was chosen by; messages about ``cls`` use it from here on.
        """
        if not isinstance(cls, type):
            raise ConfigError(f"{self.what} {name!r} must name a class, got {cls!r}")
        missing = [attr for attr in self.contract if not hasattr(cls, attr)]
        if missing:
            raise ConfigError(
                f"{self.what} {name!r} ({cls.__module__}:{cls.__qualname__}) is not a "
                f"{self.what}: it lacks {', '.join(missing)}"
                + (f" ({self.hint})" if self.hint else "")
            )
        _NAMES.setdefault(cls, (self.what, name))
        return cls

    def declared(self, cls: type, name: str) -> tuple[Option, ...]:
        """The options class ``cls`` (chosen as ``name``) declares, each checked to be an Option."""
        declared = tuple(getattr(cls, "options", ()))
        for o in declared:
            if not isinstance(o, Option):
                raise ConfigError(
                    f"{self.what} {name!r} declares an option that is not an Option: {o!r}"
                )
        return declared

    def options(self, name: str) -> tuple[Option, ...]:
        """The options the class ``name`` declares (``options`` class attribute)."""
        return self.declared(self.load(name), name)
