"""The built-in scenes: the scene files shipped in the package, and what a SCENE names.

A SCENE argument is a built-in name (``scene1``: the file guide_sim/data/scenes/scene1.toml,
read through guide_sim.common.package_data, so it resolves from any directory), a path to a
TOML file (docs/scene-format.md) or a generated hall (``generated:SEED``,
guide_sim.scene.names), which no file holds.
"""

from __future__ import annotations

from pathlib import Path

from guide_sim.common.package_data import SCENES_DIR

BUILTIN_SCENES = ("scene1", "scene2", "scene3")
"""The paper's three simulated halls (section IV-A), in the order of its tables."""


def builtin_scene_names() -> list[str]:
    """The names of the scene files shipped in the package, sorted."""
    return sorted(p.stem for p in SCENES_DIR.glob("*.toml"))


def resolve_scene_path(name_or_path: str | Path) -> Path:
    """A built-in scene name (``scene1``) or a path to a TOML file (``generated:SEED`` as it
    is: the name of no file)."""
    p = Path(name_or_path)
    if str(name_or_path).startswith("generated:"):
        return p
    if p.suffix == "" and not p.exists():
        return SCENES_DIR / f"{p.name}.toml"
    return p

