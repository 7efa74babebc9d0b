"""Guide plug-ins behind a checked boundary: a plug-in's code runs in a process of its own.

A plug-in (``--planner package.module:Class``, docs/guides.md) is someone else's code. Its
import, construction and every ``command()`` run in a child process forked for it (a *host*),
never in guide-sim's own process, so that whatever it does ends as one line naming it and
what went wrong (a :class:`PluginError`, exit status 2), never as a traceback, a silent exit
or a hang:

- an exception (``SystemExit`` and ``KeyboardInterrupt`` included) is reported with its type
  and message;
- a host that ends (``os._exit``, a signal, a crash in C code) is reported with its exit
  status;
- a call that takes longer than the plug-in time limit (:func:`plugin_time_limit`, the CLI's
  ``--plugin-timeout``) kills the host;
- the Command it returns crosses back as plain data (no object of the plug-in's making is
  ever unpickled here) and is checked field by field (:mod:`guide_sim.plugins.commands`).

The host (guide_sim.common.host) is a process tree of its own: the plug-in runs in a PID
namespace where guide-sim's processes do not exist (a plug-in cannot signal guide-sim), and
nothing it starts outlives the host: when the host ends, Linux kills every process left in
its namespace. The host dies with the process that started it, ends when that process closes
its pipe, and ignores SIGINT, SIGTERM and SIGHUP: those are for guide-sim, which stops the
host itself.
"""

from __future__ import annotations

import contextlib
import contextvars
import inspect
import math
import os
import sys
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import Any

from guide_sim.common.errors import GuideSimError
from guide_sim.common.host import Host

PLUGIN_FORM = "package.module:Class"
DEFAULT_TIMEOUT_S = 30.0
"""The default plug-in time limit [s] per call (import, construction, each command())."""
MIN_TIMEOUT_S = 0.01
MAX_TIMEOUT_S = 3600.0
"""Bounds of ``--plugin-timeout`` [s]: one decision period at most an hour of wall clock."""

_time_limit: contextvars.ContextVar[float] = contextvars.ContextVar(
    "plugin_time_limit", default=DEFAULT_TIMEOUT_S)


class PluginError(GuideSimError):
    """A plug-in failed: could not be loaded, raised, ended its process, took too long, or
    returned something that is not a valid Command. The message names it and says what."""


@contextlib.contextmanager
def plugin_time_limit(seconds: float) -> Iterator[None]:
    """Within the block, each call into a plug-in may take at most ``seconds`` of wall clock.

    The limit is not part of the trial's configuration: it bounds waiting, not the trial (a
    trial whose plug-in answers in time is the same whatever the limit)."""
    check_time_limit(seconds)
    token = _time_limit.set(float(seconds))
    try:
        yield
    finally:
        _time_limit.reset(token)


def check_time_limit(seconds: float, flag: str = "--plugin-timeout") -> float:
    """Refuse a time limit that is not a number of seconds in [MIN_TIMEOUT_S, MAX_TIMEOUT_S]."""
    if (isinstance(seconds, bool) or not isinstance(seconds, int | float)
            or not math.isfinite(seconds) or not MIN_TIMEOUT_S <= seconds <= MAX_TIMEOUT_S):
        raise GuideSimError(f"{flag}: must be a number of seconds in [{MIN_TIMEOUT_S:g}, "
                            f"{MAX_TIMEOUT_S:g}], got {seconds!r}")
    return float(seconds)


def current_time_limit() -> float:
    return _time_limit.get()


def _describe_exception(e: BaseException) -> str:
    if isinstance(e, SystemExit):
        return f"called sys.exit({e.code!r})"
    text = " ".join(str(e).split())
    if len(text) > 300:
        text = text[:300] + "..."
    return f"raised {type(e).__name__}" + (f": {text}" if text else "")


# --- loading: the import and the protocol, checked in a host ---------------------------------


@dataclass(frozen=True)
class PluginInfo:
    """A plug-in that imports and implements the protocol (checked in a host).

    Attributes:
        name: ``package.module:Class``.
        source: The module's file (an input of the command: no output may overwrite it).
    """

    name: str
    source: str | None


def _split(name: str, flag: str) -> tuple[str, str]:
    module_name, _, class_name = name.partition(":")
    if not (all(p.isidentifier() for p in module_name.split(".")) and class_name.isidentifier()):
        raise GuideSimError(f"{flag}: {name!r}: a plug-in is named {PLUGIN_FORM}")
    return module_name, class_name


def _import_class(name: str) -> tuple[Any, str | None]:
    """(the class, its module's file) or a problem (str) — in the host."""
    import importlib

    module_name, class_name = _split(name, "--planner")
    try:
        module = importlib.import_module(module_name)
    except BaseException as e:  # its own import errors are input
        why = _describe_exception(e).removeprefix("raised ")
        return f"cannot import {module_name} ({why})", None
    source = getattr(module, "__file__", None)
    cls = getattr(module, class_name, None)
    if cls is None:
        return f"module {module_name} has no {class_name}{_shadow_hint(module_name, source)}", \
            source
    if not inspect.isclass(cls):
        return f"{class_name} is not a class", source
    missing = _protocol_gaps(cls)
    if missing:
        return f"not a Guide: {'; '.join(missing)} (docs/guides.md)", source
    return cls, source


def _checked_import(name: str) -> tuple[Any, str | None]:
    """:func:`_import_class`, with whatever the plug-in's class does while it is looked at
    (a module ``__getattr__``, a metaclass) reported as a problem."""
    try:
        return _import_class(name)
    except BaseException as e:
        return f"checking it {_describe_exception(e)}", None


def _shadow_hint(module_name: str, source: str | None) -> str:
    """Say so when a file in the current directory is hidden by a module of the same name
    found first (guide-sim's own ``planner``, the standard library's ``test``)."""
    top = module_name.split(".")[0]
    here = Path.cwd()
    mine = [p for p in (here / f"{top}.py", here / top) if p.exists()]
    if not mine or source is None or Path(source).resolve().is_relative_to(here.resolve()):
        return ""
    return (f" ({module_name} is {source}, which hides {mine[0].name} in the current "
            "directory: rename your module)")


def _protocol_gaps(cls: type) -> list[str]:
    """What ``cls`` lacks of the Guide protocol and the plug-in constructor."""
    gaps = []
    command = inspect.getattr_static(cls, "command", None)
    if not callable(command) or isinstance(command, staticmethod | classmethod):
        gaps.append("no method command(obs) -> Command")
    elif not _accepts(command, 2):
        gaps.append("command must take one argument, the Observation")
    annotated = any("name" in getattr(k, "__annotations__", {}) for k in cls.__mro__)
    name = getattr(cls, "name", None)
    if name is not None and not isinstance(name, str) and not isinstance(name, property):
        gaps.append(f"name is a {type(name).__name__}, not a str")
    elif name is None and not annotated:
        gaps.append("no attribute name (a str)")
    from_scene = inspect.getattr_static(cls, "from_scene", None)
    if from_scene is not None:
        if not isinstance(from_scene, classmethod | staticmethod):
            gaps.append("from_scene must be a classmethod from_scene(scene, config)")
        elif not _accepts(cls.from_scene, 2):  # type: ignore[attr-defined]
            gaps.append("from_scene must take (scene, config)")
    elif not _accepts(cls, 1):
        gaps.append("the constructor must take the layout: Class(layout)")
    return gaps


def _accepts(fn: Callable, n: int) -> bool:
    """Whether ``fn`` can be called with ``n`` positional arguments."""
    try:
        inspect.signature(fn).bind(*([None] * n))
    except TypeError:
        return False
    except ValueError:  # no signature (a builtin): assume it can
        return True
    return True


def _search_cwd() -> None:
    """Plug-ins are imported from Python's path or the current directory, as `python -m`
    would (worker processes get the same path)."""
    cwd = os.getcwd()
    if cwd not in sys.path:
        sys.path.append(cwd)


@cache
def load_plugin(name: str, flag: str = "--planner") -> PluginInfo:
    """Check, in a host, that ``name`` imports and implements the Guide protocol; refuse it
    with one line naming it and what is wrong. Cached per process."""
    _split(name, flag)
    _search_cwd()

    def serve(recv: Callable[[], Any], send: Callable[[Any], None]) -> None:
        found, source = _checked_import(name)
        send(("error", found, source) if isinstance(found, str) else ("ok", None, source))

    what = f"{flag}: {name!r}"
    host = Host(serve, what, PluginError)
    try:
        status, problem, source = host.ask(None, current_time_limit(), "importing it")
    finally:
        host.close()
    if status != "ok":
        raise PluginError(f"{what}: {problem}")
    return PluginInfo(name, source)


# --- a plug-in guide for one trial -----------------------------------------------------------


def _build(cls: Any, scene: Any, config: Any) -> Any:
    factory = getattr(cls, "from_scene", None)
    return factory(scene, config) if factory is not None else cls(scene.layout)


class PluginGuide:
    """The plug-in ``name`` built for one trial in a host of its own; :meth:`command`
    returns its Commands checked (guide_sim.plugins.commands). Call :meth:`close` when the trial
    is over (the trial loop does; the host also ends when this object is collected).

    Args:
        behaviors: The trial's behavior records: a Command must choose one of them.
        speed_limit: The robot's base speed limit [m/s].
    """

    def __init__(self, name: str, scene: Any, config: Any, behaviors: tuple[Any, ...],
                 speed_limit: float) -> None:
        from guide_sim.plugins.commands import plain_command

        _split(name, "--planner")
        _search_cwd()
        self.plugin = name
        self._what = f"plug-in {name!r}"
        self._limit = current_time_limit()
        self._behaviors, self._speed_limit = behaviors, speed_limit

        def serve(recv: Callable[[], Any], send: Callable[[Any], None]) -> None:
            found, _ = _checked_import(name)
            if isinstance(found, str):
                send(("error", found))
                return
            try:
                guide = _build(found, scene, config)
            except BaseException as e:
                builder = "from_scene" if hasattr(found, "from_scene") else "its constructor"
                send(("error", f"{builder} {_describe_exception(e)}"))
                return
            try:
                guide_name = getattr(guide, "name", None)
            except BaseException as e:
                send(("error", f"its attribute name {_describe_exception(e)}"))
                return
            if not isinstance(guide_name, str):
                send(("error", "not a Guide: the built guide has no attribute name (a str)"))
                return
            send(("ok", guide_name))
            while (obs := recv()) is not None:
                try:
                    plain = plain_command(guide.command(obs))
                except BaseException as e:
                    send(("error", _describe_exception(e)))
                    return
                send(("ok", plain))

        self._host = Host(serve, self._what, PluginError)
        status, payload = self._host.ask(None, self._limit, "building it")
        if status != "ok":
            self.close()
            raise PluginError(f"{self._what}: {payload}")
        self.name: str = payload

    def command(self, obs: Any) -> Any:
        """The plug-in's Command for ``obs``, checked; PluginError naming what went wrong."""
        from guide_sim.plugins.commands import CommandError, checked_command

        call = f"command() at t = {obs.time:.2f} s"
        status, payload = self._host.ask(obs, self._limit, call)
        if status != "ok":
            self.close()
            raise PluginError(f"{self._what}: {call} {payload}")
        try:
            return checked_command(payload, self._behaviors, self._speed_limit)
        except CommandError as e:
            self.close()
            raise PluginError(f"{self._what}: {call}: {e}") from None

    def close(self) -> None:
        """End the plug-in's process."""
        self._host.close()
