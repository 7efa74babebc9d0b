"""One registry class for every name a user or a record may give: guides, visitors, behaviors,
execution kinds and their executors, the command line's subcommands.

A :class:`Registry` maps names to entries in registration order. Its built-ins are listed in
one file per registry (``entries=`` at its construction, one line each, like Gymnasium's file
of ``register(...)`` calls); nothing registers itself by being imported. ``register`` adds
one more at run time (a plug-in, a test); an unknown name is refused with one line listing
the choices; a registry that accepts entry points also takes ``package.module:Class`` names,
resolved by its loader (default: imported from Python's path).
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Iterator, Mapping
from typing import Generic, TypeVar

T = TypeVar("T")

ENTRY_POINT_FORM = "package.module:Class"


def is_entry_point(name: str) -> bool:
    """Whether ``name`` is an entry point (``package.module:Class``) rather than a name."""
    return ":" in name


def import_entry_point(name: str) -> object:
    """The object ``package.module:Attribute`` names, imported from Python's path."""
    module, _, attr = name.partition(":")
    return getattr(importlib.import_module(module), attr)


class Registry(Generic[T]):
    """Names -> entries, in registration order.

    Args:
        what: What an entry is, as the refusal names it ("guide", "visitor").
        entries: The built-ins, in the order listings and reports show them.
        error: The exception a refusal raises (the trial layer: ``GuideSimError``).
        entry_points: Resolve ``package.module:Class`` names with this loader (None: such
            names are refused like any unknown one).
        entry_text: How the refusal names the entry points it would take.
    """

    def __init__(self, what: str, entries: Mapping[str, T] | None = None, *,
                 error: type[Exception] = ValueError,
                 entry_points: Callable[[str], T] | None = None,
                 entry_text: str = ENTRY_POINT_FORM) -> None:
        self.what, self.error, self._load = what, error, entry_points
        self.entry_text = entry_text
        self._entries: dict[str, T] = {}
        self._builtin: frozenset[str] = frozenset()
        for name, entry in (entries or {}).items():
            self.register(name, entry)
        self._builtin = frozenset(self._entries)

    def register(self, name: str, entry: T) -> T:
        """Add ``entry`` under ``name`` (refused if another entry holds the name)."""
        if not name or is_entry_point(name):
            raise ValueError(f"{self.what} name {name!r}: a non-empty name without ':'")
        if name in self._entries and self._entries[name] is not entry \
                and self._entries[name] != entry:
            raise ValueError(f"{self.what} {name!r} is already registered")
        self._entries[name] = entry
        return entry

    def unregister(self, name: str) -> None:
        """Remove an entry registered at run time (the built-ins stay)."""
        if name in self._builtin:
            raise ValueError(f"{self.what} {name!r} is built in")
        self._entries.pop(name, None)

    def names(self) -> tuple[str, ...]:
        """Every registered name, in registration order."""
        return tuple(self._entries)

    def builtin(self) -> tuple[str, ...]:
        """The built-in names, in their listed order."""
        return tuple(n for n in self._entries if n in self._builtin)

    def values(self) -> tuple[T, ...]:
        return tuple(self._entries.values())

    def __contains__(self, name: object) -> bool:
        return name in self._entries

    def __iter__(self) -> Iterator[str]:
        return iter(self._entries)

    def __len__(self) -> int:
        return len(self._entries)

    def refusal(self, name: str, flag: str | None = None) -> str:
        """The one line refusing ``name``: what, the name, the choices."""
        where = f"{flag}: " if flag else f"{self.what} "
        more = f", or {self.entry_text}" if self._load is not None else ""
        return f"{where}unknown {name!r} (choose {', '.join(self._entries)}{more})"

    def check(self, name: str, flag: str | None = None) -> str:
        """``name`` if it is registered (or a loadable entry point), else the refusal."""
        if self._load is not None and is_entry_point(name):
            self._load(name)
        elif name not in self._entries:
            raise self.error(self.refusal(name, flag))
        return name

    def get(self, name: str, default: T) -> T:
        """The entry of ``name``, or ``default`` when none is registered."""
        return self._entries.get(name, default)

    def __getitem__(self, name: str) -> T:
        if self._load is not None and is_entry_point(name):
            return self._load(name)
        try:
            return self._entries[name]
        except KeyError:
            raise self.error(self.refusal(name)) from None
