"""What a SCENE argument names: ``generated:SEED``, ``generated:A-B``, a built-in, a file.

``generated:SEED`` is the hall guide_sim.scene.halls draws from that seed (with the
``halls.*`` knobs of the configuration), wherever a scene is accepted; ``generated:A-B`` names
the halls of seeds A to B (both included), where a command takes several scenes (`experiment
--scenes`). Anything else is a built-in name or a path (guide_sim.scene.builtin). A name that
begins with ``generated:`` is never read as a file.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

from guide_sim.common.errors import GuideSimError
from guide_sim.scene import loader
from guide_sim.scene.hall_params import HallParams
from guide_sim.scene.model import Scene

GENERATED = "generated:"
MAX_HALLS = 10_000
"""A range names at most this many halls (a typo rather than a benchmark)."""
MAX_SEED = 2**32 - 1
_SEEDS = re.compile(r"(\d+)(?:-(\d+))?")


@dataclass(frozen=True)
class SceneSource:
    """A scene with the bytes of its file (a generated hall's text), as a study copies it."""

    spec: str
    scene: Scene
    data: bytes | None
    """The file's bytes for a generated hall; None for a file (read it at ``scene.path``)."""


def is_generated(spec: str | Path) -> bool:
    return isinstance(spec, str) and spec.startswith(GENERATED)


def generated_seeds(spec: str, where: str | None = None) -> range:
    """The seeds ``generated:SEED`` or ``generated:A-B`` names; GuideSimError (one line,
    beginning with ``where``, default the spec) for anything else."""
    text = spec[len(GENERATED):]
    spec = where or spec
    m = _SEEDS.fullmatch(text)
    if m is None:
        raise GuideSimError(f"{spec}: expected generated:SEED or generated:A-B with whole "
                            f"numbers 0 to {MAX_SEED}, got {text!r}")
    a = int(m.group(1))
    b = int(m.group(2)) if m.group(2) is not None else a
    if max(a, b) > MAX_SEED:
        raise GuideSimError(f"{spec}: seeds are at most {MAX_SEED}")
    if b < a:
        raise GuideSimError(f"{spec}: the range ends ({b}) before it starts ({a})")
    if b - a + 1 > MAX_HALLS:
        raise GuideSimError(f"{spec}: {b - a + 1:,} halls; a range names at most "
                            f"{MAX_HALLS:,}")
    return range(a, b + 1)


def scene_sources(spec: str | Path, halls: HallParams | None = None) -> list[SceneSource]:
    """Every scene ``spec`` names (many for ``generated:A-B``), loaded and checked."""
    if not is_generated(spec):
        return [SceneSource(str(spec), loader.load_scene(spec), None)]
    from guide_sim.scene.halls import generate

    out = []
    for seed in generated_seeds(str(spec)):
        hall = generate(seed, halls)
        out.append(SceneSource(f"{GENERATED}{seed}", hall.scene, hall.text.encode()))
    return out


def load_scene(spec: str | Path, halls: HallParams | None = None) -> Scene:
    """The scene ``spec`` names: ``generated:SEED`` (drawn with ``halls``, default knobs if
    None), a built-in name or a path to a TOML file; SceneError / GuideSimError (one line)
    when it cannot be used. A range names several halls and is refused here."""
    if is_generated(spec):
        seeds = generated_seeds(str(spec))
        if len(seeds) != 1:
            raise GuideSimError(f"{spec}: names {len(seeds)} halls; give one seed "
                                "(generated:SEED) here (`experiment --scenes` takes a range)")
    return scene_sources(spec, halls)[0].scene
