"""Memoising what is built once per layout (fields, compiled-model arrays) for as long as the
layout lives: a study's worker runs many trials on one scene."""

from __future__ import annotations

import weakref
from collections.abc import Callable, Hashable
from typing import Any, TypeVar

T = TypeVar("T")

_CACHE: dict[tuple[int, Hashable], Any] = {}
_WATCHED: set[int] = set()
"""The layouts (ids) whose collection forgets their entries."""


def per_layout(layout: object, key: Hashable, build: Callable[[], T]) -> T:
    """``build()`` once per (layout object, key); forgotten when the layout is collected.

    ``key`` must capture every other input of ``build`` (e.g. frozen parameter dataclasses).
    """
    k = (id(layout), key)
    if k not in _CACHE:
        if id(layout) not in _WATCHED:  # once per layout, also when a build nests another
            _WATCHED.add(id(layout))
            weakref.finalize(layout, _forget, id(layout))
        _CACHE[k] = build()
    return _CACHE[k]


def _forget(layout_id: int) -> None:
    # pop, not del: dropping a cached value can collect another object whose finalizer
    # forgets the same layout's entries while this loop runs (a traceback at exit)
    _WATCHED.discard(layout_id)
    for k in [k for k in _CACHE if k[0] == layout_id]:
        _CACHE.pop(k, None)
