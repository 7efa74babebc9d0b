"""Which code produced a result: the package version and a hash of the source that ran.

Every trial summary records ``code_version`` (the installed package's version),
``source_hash`` (:func:`source_hash`: the Python source of ``guide_sim`` and ``planner`` and the
robot and visitor models, as loaded by this process), ``config_digest`` (the trial
configuration's hash) and ``scene_hash`` (:func:`file_sha256` of the scene file, so
``sha256sum scene.toml`` checks it). A study refuses to resume into a directory whose trials
came from other code (docs/study.md).
"""

from __future__ import annotations

import hashlib
import importlib.metadata
import importlib.util
from functools import cache
from pathlib import Path

from guide_sim.common.package_data import MODELS_DIR

DIST_NAME = "guide-sim"
HASH_CHARS = 16
"""Hex characters kept of each sha256 (64 bits: collisions are not a concern at study scale)."""

_GUIDE_SIM_DIR = Path(__file__).resolve().parents[1]


def package_version() -> str:
    """The installed guide-sim version ("unknown" when run from a checkout not installed)."""
    try:
        return importlib.metadata.version(DIST_NAME)
    except importlib.metadata.PackageNotFoundError:
        return "unknown"


def _planner_dir() -> Path | None:
    spec = importlib.util.find_spec("planner")
    if spec is None or not spec.submodule_search_locations:
        return None
    return Path(next(iter(spec.submodule_search_locations))).resolve()


def source_files() -> list[tuple[str, Path]]:
    """(name, path) of every file the source hash covers, sorted by name: the ``*.py`` of
    guide_sim and planner, the models shipped in guide_sim/data/models (robot.xml,
    human.xml) and the follower's fitted values (guide_sim/data/follower_fit.json: the
    defaults they set are behaviour), named by their path in the package (the same from a
    wheel or a clone)."""
    roots = [("guide_sim", _GUIDE_SIM_DIR, "*.py"), ("planner", _planner_dir(), "*.py"),
             ("guide_sim/data/models", MODELS_DIR, "*"),
             ("guide_sim/data", MODELS_DIR.parent, "follower_fit.json")]
    files: list[tuple[str, Path]] = []
    for name, root, pattern in roots:
        if root is None or not root.is_dir():
            continue
        for p in root.rglob(pattern):
            if p.is_file() and "__pycache__" not in p.parts:
                files.append((f"{name}/{p.relative_to(root).as_posix()}", p))
    return sorted(files)


@cache
def source_hash() -> str:
    """sha256 over the names and bytes of :func:`source_files` (computed once per process)."""
    h = hashlib.sha256()
    for name, path in source_files():
        h.update(name.encode() + b"\0")
        h.update(path.read_bytes() + b"\0")
    return h.hexdigest()[:HASH_CHARS]


def file_sha256(path: str | Path) -> str | None:
    """The sha256 of a file's bytes (first HASH_CHARS hex digits); None if it cannot be read."""
    try:
        data = Path(path).read_bytes()
    except OSError:
        return None
    return bytes_sha256(data)


def bytes_sha256(data: bytes) -> str:
    """The sha256 of bytes (first HASH_CHARS hex digits), as :func:`file_sha256`."""
    return hashlib.sha256(data).hexdigest()[:HASH_CHARS]
