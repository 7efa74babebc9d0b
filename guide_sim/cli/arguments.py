"""Argument types for the command line: numbers are finite and in range where they enter.

Used as argparse ``type=``: a bad value is one line, ``guide-sim: error: CMD: argument FLAG:
PROBLEM``, exit status 2 (docs/input-validation.md lists every bound).
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable

from guide_sim.plugins.plugin_guide import DEFAULT_TIMEOUT_S, MAX_TIMEOUT_S, MIN_TIMEOUT_S

MAX_SEED = 2**63 - 1
"""Seeds are integers in [0, 2^63 - 1] (numpy's SeedSequence takes non-negative integers)."""
MAX_COORDINATE = 1e4
"""A point given on the command line lies within 10 km of the origin [m]."""


def seed(text: str) -> int:
    """A trial or sampler seed: an integer in [0, MAX_SEED]."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer seed, got {text!r}") from None
    if not 0 <= value <= MAX_SEED:
        raise argparse.ArgumentTypeError(f"a seed is an integer in [0, 2^63 - 1], got {text}")
    return value


def coordinate(text: str) -> float:
    """A finite coordinate [m] within MAX_COORDINATE of the origin."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be a finite number, got {text!r}")
    if abs(value) > MAX_COORDINATE:
        raise argparse.ArgumentTypeError(f"must be within {MAX_COORDINATE:g} m of the origin, "
                                         f"got {text}")
    return value


def int_in(low: int, high: int) -> Callable[[str], int]:
    """An integer in [low, high]."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
        if not low <= value <= high:
            raise argparse.ArgumentTypeError(f"must be in [{low:,}, {high:,}], got {text}")
        return value

    parse.__name__ = f"int in [{low}, {high}]"
    return parse


def seconds_in(low: float, high: float) -> Callable[[str], float]:
    """A finite number of seconds in [low, high]."""

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a number of seconds, got {text!r}"
                                             ) from None
        if not (math.isfinite(value) and low <= value <= high):
            raise argparse.ArgumentTypeError(f"must be a number of seconds in [{low:g}, "
                                             f"{high:g}], got {text}")
        return value

    parse.__name__ = f"seconds in [{low}, {high}]"
    return parse


def add_plugin_timeout(p: argparse.ArgumentParser) -> None:
    """--plugin-timeout S: the wall-clock limit of each call into a plug-in guide."""
    p.add_argument("--plugin-timeout", type=seconds_in(MIN_TIMEOUT_S, MAX_TIMEOUT_S),
                   default=DEFAULT_TIMEOUT_S, metavar="S",
                   help="wall-clock limit [s] of each call into a plug-in guide: its import, "
                        "its construction, each command() (default %(default)g)")
