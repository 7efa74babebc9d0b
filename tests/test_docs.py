"""The documentation: self-contained in the repository, the scene format page complete, and
the architecture page the map of the real modules and layers."""

from __future__ import annotations

import importlib
import re
import tomllib
from pathlib import Path

import pytest

from guide_sim.common.errors import SceneError
from guide_sim.scene import load_scene
from guide_sim.scene.loader import (
    AVOID_KEYS,
    BOARD_KEYS,
    HALL_KEYS,
    OBSTACLE_KEYS,
    TASK_KEYS,
    TOP_KEYS,
)

ROOT = Path(__file__).resolve().parents[1]
SCENE_FORMAT = ROOT / "docs" / "scene-format.md"
ARCHITECTURE = ROOT / "docs" / "architecture.md"
PACKAGES = ("guide_sim", "planner")

# Spelled in pieces so that this file does not contain what it looks for.
OUTSIDE_REFERENCES = ("../" + "shared", "DESIGN" + " section", "DESIGN" + ".md")
CHECKED = ("README.md", "pyproject.toml", "Makefile", "BENCHMARKS.md", "docs", "guide_sim",
           "planner", "tests", "examples")
TEXT_SUFFIXES = {".md", ".py", ".toml", ".txt", ".xml", ".json", ".jsonl", ".cfg", ".ini", ""}


def _text_files() -> list[Path]:
    files = []
    for name in CHECKED:
        p = ROOT / name
        candidates = [p] if p.is_file() else sorted(p.rglob("*"))
        files += [f for f in candidates if f.is_file() and "__pycache__" not in f.parts
                  and f.suffix in TEXT_SUFFIXES]
    return files


def test_no_file_refers_outside_the_repository():
    files = _text_files()
    names = {f.relative_to(ROOT).as_posix() for f in files}
    assert {"README.md", "pyproject.toml", "docs/scene-format.md",
            "guide_sim/scene/loader.py", "tests/test_docs.py"} <= names
    offending = [f"{f.relative_to(ROOT)}: {ref!r}" for f in files
                 for ref in OUTSIDE_REFERENCES
                 if ref in f.read_text(encoding="utf-8", errors="replace")]
    assert not offending, "users only have the repository:\n" + "\n".join(offending)


# A small valid scene with every table and every shape, one block per table.
SCENE_BLOCKS = [
    ("", 'name = "docs_check"\ndescription = "every table and shape"\n'),
    ("[hall]", "size = [6.0, 4.0]\n"),
    ("[[obstacles]]", 'shape = "box"\ncenter = [3.0, 3.5]\nsize = [0.4, 0.4]\nyaw = 0.1\n'
                      "height = 1.0\n"),
    ("[[obstacles]]", 'shape = "cylinder"\ncenter = [5.0, 3.5]\nradius = 0.2\nheight = 1.0\n'),
    ("[[boards]]", 'name = "A"\nposition = [0.1, 2.0]\nview_point = [1.0, 2.0]\n'),
    ("[[boards]]", 'name = "B"\nposition = [5.9, 2.0]\nview_point = [5.0, 2.0]\n'),
    ("[[avoid]]", 'label = "wet"\nshape = "polygon"\npoints = [[2.0, 0.5], [3.0, 0.5], '
                  "[3.0, 1.5]]\n"),
    ("[[avoid]]", 'shape = "box"\ncenter = [4.0, 1.0]\nsize = [0.5, 0.5]\nyaw = 0.0\n'),
    ("[task]", 'destination = "B"\nhuman_start = [1.0, 1.0]\nrobot_start = [1.5, 2.5]\n'
               "human_heading = 0.0\nrobot_heading = 0.0\ntime_limit = 60.0\n"
               "arrival_radius = 0.8\n"),
]
EXPECTED = [("", TOP_KEYS), ("hall", HALL_KEYS), ("obstacles[0]", OBSTACLE_KEYS["box"]),
            ("obstacles[1]", OBSTACLE_KEYS["cylinder"]), ("boards[0]", BOARD_KEYS),
            ("boards[1]", BOARD_KEYS), ("avoid[0]", AVOID_KEYS["polygon"]),
            ("avoid[1]", AVOID_KEYS["box"]), ("task", TASK_KEYS)]


def _scene_text(extra_in: int | None = None) -> str:
    parts = []
    for i, (header, body) in enumerate(SCENE_BLOCKS):
        extra = "zz_unknown = 1\n" if i == extra_in else ""
        parts.append((header + "\n" if header else "") + extra + body)
    return "\n".join(parts)


@pytest.mark.parametrize("block", range(len(SCENE_BLOCKS)))
def test_loader_key_constants_are_what_it_accepts(tmp_path, block):
    """The module constants are the keys the loader allows, table by table and shape by shape
    (read back from the refusal of an unknown key, which lists the allowed ones)."""
    good = tmp_path / "good.toml"
    good.write_text(_scene_text())
    load_scene(good)
    bad = tmp_path / "bad.toml"
    bad.write_text(_scene_text(extra_in=block))
    with pytest.raises(SceneError) as err:
        load_scene(bad)
    prefix, allowed = EXPECTED[block]
    assert err.value.key == (f"{prefix}.zz_unknown" if prefix else "zz_unknown")
    listed = re.fullmatch(r"unknown key \(allowed: (.*)\)", err.value.problem)
    assert listed is not None, err.value.problem
    assert set(listed.group(1).split(", ")) == set(allowed)


def test_every_scene_key_is_documented():
    text = SCENE_FORMAT.read_text(encoding="utf-8")
    keys = set(TOP_KEYS) | HALL_KEYS | BOARD_KEYS | TASK_KEYS
    for by_shape in (OBSTACLE_KEYS, AVOID_KEYS):
        for allowed in by_shape.values():
            keys |= allowed
    missing = sorted(k for k in keys if f"`{k}`" not in text)
    assert not missing, f"keys the loader accepts but docs/scene-format.md does not name: {missing}"
    shapes = sorted({*OBSTACLE_KEYS, *AVOID_KEYS})
    assert all(f'`"{s}"`' in text for s in shapes), shapes
    for table in ("[hall]", "[[obstacles]]", "[[boards]]", "[[avoid]]", "[task]"):
        assert f"`{table}`" in text, table


def test_annotated_example_is_the_shipped_scene1(tmp_path):
    """The commented example in docs/scene-format.md loads to the same scene as the built-in
    scene1."""
    text = SCENE_FORMAT.read_text(encoding="utf-8")
    blocks = re.findall(r"```toml\n(.*?)```", text, flags=re.S)
    assert len(blocks) == 1
    example = tmp_path / "example.toml"
    example.write_text(blocks[0])
    got, want = load_scene(example), load_scene("scene1")
    for field in ("name", "description", "hall_size", "obstacles", "boards", "avoid", "task"):
        assert getattr(got, field) == getattr(want, field), field


# --- docs/architecture.md against the code --------------------------------------------------

def _real_modules() -> dict[str, Path]:
    """Every module and package of guide_sim/ and planner/ (dotted name -> file)."""
    out = {}
    for pkg in PACKAGES:
        for f in sorted((ROOT / pkg).rglob("*.py")):
            if "__pycache__" in f.parts:
                continue
            parts = f.relative_to(ROOT).with_suffix("").parts
            out[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = f
    return out


def _section(text: str, title: str) -> str:
    """The body of the ``## title`` section."""
    parts = re.split(rf"^## {re.escape(title)}\n", text, flags=re.M)
    assert len(parts) == 2, f"docs/architecture.md: no single '## {title}' section"
    return re.split(r"^## ", parts[1], flags=re.M)[0]


def _module_rows() -> list[tuple[str, str | None, str]]:
    """(module, the ``### `package` `` heading it is under, its description) per table row of
    the Modules section."""
    rows, heading = [], None
    for line in _section(ARCHITECTURE.read_text(encoding="utf-8"), "Modules").splitlines():
        if m := re.fullmatch(r"### `([\w.]+)`", line):
            heading = m.group(1)
        elif m := re.fullmatch(r"\| `([\w.]+)` \| (.*) \|", line):
            rows.append((m.group(1), heading, m.group(2)))
    return rows


def _layers_contract() -> list[set[str]]:
    """The entries of pyproject.toml's ``layers`` contract, top first, each as its packages."""
    config = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    layers = [c for c in config["tool"]["importlinter"]["contracts"] if c["type"] == "layers"]
    assert len(layers) == 1
    return [set(re.split(r"\s*[|:]\s*", entry.strip())) for entry in layers[0]["layers"]]


def _resolve(dotted: str) -> object:
    """The module, or the attribute of the longest module prefix, that a dotted name names."""
    parts = dotted.split(".")
    for i in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:i]))
        except ModuleNotFoundError:
            continue
        for attr in parts[i:]:
            obj = getattr(obj, attr)  # AttributeError: the page names what is not there
        return obj
    raise ModuleNotFoundError(dotted)


def test_architecture_names_every_module_and_no_other():
    real = set(_real_modules())
    rows = [m for m, _, _ in _module_rows()]
    listed = set(rows)
    assert len(real) > 90 and "guide_sim.sim.plants.mujoco_plant" in real
    twice = sorted({m for m in rows if rows.count(m) > 1})
    missing, gone = sorted(real - listed), sorted(listed - real)
    assert not missing, f"modules without a row in docs/architecture.md's Modules: {missing}"
    assert not gone, f"docs/architecture.md lists modules that do not exist: {gone}"
    assert not twice, f"docs/architecture.md lists modules twice: {twice}"


def test_architecture_lists_each_module_under_its_package():
    """A module's row is under the heading of the nearest package that has a heading."""
    rows = _module_rows()
    headings = {h for _, h, _ in rows}
    assert None not in headings, "a module row before the first package heading"
    real = set(_real_modules())
    assert headings <= real, f"headings that are no package: {sorted(headings - real)}"
    wrong = []
    for module, heading, _ in rows:
        nearest = max((h for h in headings if module == h or module.startswith(h + ".")),
                      key=len, default=None)
        if nearest != heading:
            wrong.append(f"{module} under {heading}, belongs under {nearest}")
    assert not wrong, "docs/architecture.md:\n" + "\n".join(wrong)


def test_architecture_layer_table_is_the_layers_contract():
    table = []
    for line in _section(ARCHITECTURE.read_text(encoding="utf-8"), "Layers").splitlines():
        if line.startswith("| `"):
            table.append(set(re.findall(r"`([\w.]+)`", line.split(" | ")[0])))
    contract = _layers_contract()
    assert table == contract, ("docs/architecture.md's layer table (top first) is not the "
                               f"layers contract of pyproject.toml:\n{table}\n{contract}")
    # every subpackage of guide_sim is in a layer (the contract constrains it) and has a
    # heading of its own under Modules
    real = _real_modules()
    subpackages = {m for m, f in real.items() if f.name == "__init__.py" and m.count(".") == 1
                   and m.startswith("guide_sim.")}
    layered = set().union(*contract)
    assert subpackages == layered, f"not in a layer: {sorted(subpackages - layered)}"
    headings = {h for _, h, _ in _module_rows()}
    assert layered <= headings, f"layers without a Modules heading: {sorted(layered - headings)}"


CODE_NAME = re.compile(r"^(?:[A-Z]\w*|\w*_\w*)$")
"""A backticked word that names code: CamelCase or UPPER_CASE, or snake_case with a ``_``
(plain words such as `run` or `gesture` are subcommands and the like)."""


def test_architecture_code_names_exist():
    """Every dotted guide_sim / planner name and path the page mentions exists; every code name
    in a module's row is an attribute of that module; every "`NAME` of `path.py`" is in it."""
    text = ARCHITECTURE.read_text(encoding="utf-8")
    missing, modules = [], _real_modules()
    for dotted in sorted(set(re.findall(r"`((?:guide_sim|planner)(?:\.\w+)+)`", text))):
        if dotted in modules:
            continue  # a module (guide_sim.__main__ is not to be imported)
        try:
            _resolve(dotted)
        except (ModuleNotFoundError, AttributeError):
            missing.append(dotted)
    paths = set(re.findall(r"`((?:guide_sim|planner)/[\w/]*?(?:\.py|/))`", text))
    missing += sorted(p for p in paths
                      if not (ROOT / p).exists() and not re.search(r"[A-Z]{3,}", p))  # NAME.py
    assert paths, "the page names no file"
    for module, _, description in _module_rows():
        for name in re.findall(r"`([^`]+)`", description):
            if CODE_NAME.match(name) and not hasattr(importlib.import_module(module), name):
                missing.append(f"{module}.{name}")
    where = re.findall(r"`([\w.]+)`(?: \w+)? (?:of|in) `((?:guide_sim|planner)/[\w/]+\.py)`"
                       r"|`([\w.]+)` \(`((?:guide_sim|planner)/[\w/]+\.py)`\)", text)
    assert len(where) >= 8
    for a, pa, b, pb in where:
        name, path = (a, pa) if a else (b, pb)
        module = Path(path).with_suffix("").as_posix().replace("/", ".").removesuffix(
            ".__init__")
        try:
            _resolve(f"{module}.{name}")
        except (ModuleNotFoundError, AttributeError):
            missing.append(f"{name} of {path}")
    assert not missing, f"docs/architecture.md names what does not exist: {missing}"


MAX_MODULE_LINES = 450
"""One concept per module: no library module grows past this many lines."""


def test_no_library_module_is_over_the_size_limit():
    sizes = {str(p.relative_to(ROOT)): len(p.read_text().splitlines())
             for package in ("guide_sim", "planner") for p in (ROOT / package).rglob("*.py")}
    assert not {p: n for p, n in sizes.items() if n > MAX_MODULE_LINES}
