"""The package as a user installs it: the sdist and the wheel built from it (``python -m build``),
the wheel installed into a fresh virtual environment outside the checkout, and guide-sim run
from another directory, also as the workers of a Dask study.

The fresh environment gets the wheel only; it reaches the test environment's dependencies
through a ``.pth`` line naming their site-packages (a path line: the ``.pth`` files there, the
editable install's finder among them, are not run), so nothing is downloaded and guide_sim
and planner can only come from the wheel (checked).
"""

from __future__ import annotations

import json
import os
import shutil
import site
import subprocess
import sys
import tarfile
import zipfile
from pathlib import Path

import mujoco
import pytest

from guide_sim import cli
from guide_sim.common.provenance import package_version, source_hash
from guide_sim.scene import BUILTIN_SCENES, load_scene
from guide_sim.sim import names
from guide_sim.summary.results import WALL_CLOCK_FIELDS
from guide_sim.trial.guides import load_plugin
from guide_sim.trial.loop import run_trial

REPO = Path(__file__).resolve().parents[1]
EXAMPLE = "guide_sim.examples.next_turn:NextTurnGuide"
NOT_COPIED = shutil.ignore_patterns(".git", ".venv", "runs", "build", "dist", "*.egg-info",
                                    "__pycache__", ".*_cache", "*.rrd")
"""What the build's copy of the checkout leaves out (local state, never part of a release)."""

CLUSTER = """
import json, logging, sys
from distributed import Client, LocalCluster

def where():
    import guide_sim, planner
    return [guide_sim.__file__, planner.__file__]

if __name__ == "__main__":
    cluster = LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                           dashboard_address=":0", silence_logs=logging.ERROR)
    with Client(cluster) as client:
        files = sorted({f for fs in client.run(where).values() for f in fs})
    print(json.dumps({"address": cluster.scheduler_address, "files": files}), flush=True)
    sys.stdin.read()  # until the test closes stdin
    cluster.close()
"""
"""A LocalCluster of one worker process in the fresh environment: its address and where its
worker imported guide_sim and planner from."""


@pytest.fixture(scope="module")
def dist(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """The sdist and the wheel built from that sdist, from a copy of the checkout (the build
    writes its egg-info beside the sources; the checkout stays untouched)."""
    pytest.importorskip("build", reason="the test extra (make test) is not installed")
    tmp = tmp_path_factory.mktemp("dist")
    src, out = tmp / "src", tmp / "out"
    shutil.copytree(REPO, src, ignore=NOT_COPIED)
    subprocess.run([sys.executable, "-m", "build", "--no-isolation", "--outdir", str(out),
                    str(src)], check=True, capture_output=True, env=_clean_env())
    (sdist,), (wheel,) = out.glob("*.tar.gz"), out.glob("*.whl")
    return {"sdist": sdist, "wheel": wheel}


@pytest.fixture(scope="module")
def venv(dist: dict[str, Path], tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A fresh virtual environment with the wheel installed; its python."""
    root = tmp_path_factory.mktemp("venv") / "v"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(root)], check=True)
    python = root / "bin" / "python"
    subprocess.run([sys.executable, "-m", "pip", "--python", str(python), "install", "--quiet",
                    "--no-deps", "--no-index", str(dist["wheel"])], check=True,
                   capture_output=True, env=_clean_env())
    purelib = subprocess.run([str(python), "-c", "import sysconfig; "
                              "print(sysconfig.get_path('purelib'))"], check=True,
                             capture_output=True, text=True).stdout.strip()
    (Path(purelib) / "_test_dependencies.pth").write_text("\n".join(site.getsitepackages()))
    return python


def _clean_env() -> dict[str, str]:
    """The environment without anything that would put the checkout on sys.path."""
    return {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}


def _guide_sim(venv: Path, cwd: Path, *args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([str(venv.parent / "guide-sim"), *args], cwd=cwd, env=_clean_env(),
                          capture_output=True, text=True, timeout=300)


def _without_wall_clock(summary: dict) -> dict:
    return {k: v for k, v in summary.items() if k not in WALL_CLOCK_FIELDS}


@pytest.mark.processes
def test_sdist_and_wheel_carry_the_package_data_licence_and_metadata(
        dist: dict[str, Path]) -> None:
    wheel = zipfile.ZipFile(dist["wheel"]).namelist()
    data = {f"guide_sim/data/models/{m}.xml" for m in ("robot", "human")}
    data |= {f"guide_sim/data/scenes/{s}.toml" for s in BUILTIN_SCENES}
    assert data | {"guide_sim/examples/next_turn.py", "guide_sim/py.typed"} <= set(wheel)
    assert not any(n.startswith(("tests/", "docs/", "examples/")) for n in wheel)
    info = next(n for n in wheel if n.endswith(".dist-info/METADATA"))
    metadata = zipfile.ZipFile(dist["wheel"]).read(info).decode()
    assert "License-Expression: Apache-2.0" in metadata
    assert f"Version: {package_version()}" in metadata and "Requires-Python: >=3.11" in metadata
    assert any(n.endswith(".dist-info/licenses/LICENSE") for n in wheel)
    with tarfile.open(dist["sdist"]) as tar:
        sdist = {n.partition("/")[2] for n in tar.getnames()}
    assert {"LICENSE", "pyproject.toml", "README.md", "examples/next_turn.py"} | data <= sdist
    tracked = subprocess.run(["git", "ls-files"], cwd=REPO, capture_output=True, text=True)
    if tracked.returncode == 0:  # a clone: every tracked file but the dot-files is released
        files = {f for f in tracked.stdout.splitlines() if not f.startswith(".")
                 and (REPO / f).is_file()}
        assert not files - sdist, f"tracked files missing from the sdist: {files - sdist}"


@pytest.mark.processes
@pytest.mark.physics
def test_the_wheel_runs_trials_and_exports_from_another_directory(
        venv: Path, tmp_path: Path) -> None:
    where = subprocess.run([str(venv), "-c", "import guide_sim, planner; "
                            "print(guide_sim.__file__); print(planner.__file__)"],
                           cwd=tmp_path, env=_clean_env(), capture_output=True, text=True,
                           check=True).stdout.split()
    site_packages = venv.parent.parent / "lib"
    assert all(Path(f).is_relative_to(site_packages) for f in where), where

    version = _guide_sim(venv, tmp_path, "--version")
    assert (version.returncode, version.stdout.strip()) == (0, f"guide-sim {package_version()}")

    kinematic = _guide_sim(venv, tmp_path, "run", "scene1", "--kinematic", "--summary", "k.json")
    assert kinematic.returncode == 0, kinematic.stderr
    installed = json.loads((tmp_path / "k.json").read_text())
    here = run_trial(load_scene("scene1"), "mcts", 0, kinematic=True).summary.to_dict()
    assert _without_wall_clock(installed) == _without_wall_clock(here)  # same code, same result
    assert installed["source_hash"] == source_hash()

    physics = _guide_sim(venv, tmp_path, "run", "scene1", "--planner", "apf", "--summary",
                         "p.json")
    assert physics.returncode == 0, physics.stderr
    summary = json.loads((tmp_path / "p.json").read_text())
    assert summary["kinematic"] is False and summary["sim_time"] > 1.0

    export = _guide_sim(venv, tmp_path, "export-mjcf", "scene1", "-o", "scene1.xml")
    assert export.returncode == 0, export.stderr
    model = mujoco.MjModel.from_xml_path(str(tmp_path / "scene1.xml"))
    bodies = {model.body(i).name for i in range(model.nbody)}
    assert {names.BASE_BODY, names.TORSO_BODY, names.VISITOR_PREFIX + names.VISITOR_ROOT_BODY,
            } <= bodies  # the shipped robot and visitor models, attached

    plugin = _guide_sim(venv, tmp_path, "run", "scene1", "--kinematic", "--planner", EXAMPLE)
    assert plugin.returncode == 0 and EXAMPLE in plugin.stdout, plugin.stderr

    missing = _guide_sim(venv, tmp_path, "run", "scene9", "--kinematic")
    err = missing.stderr.strip().splitlines()
    assert missing.returncode == 2 and len(err) == 1, missing.stderr
    assert f"built-in scenes: {', '.join(BUILTIN_SCENES)})" in err[0]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["k.json", "p.json", "scene1.xml"]


@pytest.mark.processes
@pytest.mark.physics
def test_a_dask_study_runs_on_workers_that_have_only_the_wheel(
        venv: Path, tmp_path: Path) -> None:
    pytest.importorskip("distributed", reason="the dask extra (make test) is not installed")
    cluster = subprocess.Popen([str(venv), "-c", CLUSTER], cwd=tmp_path, env=_clean_env(),
                               stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        started = json.loads(cluster.stdout.readline())
        assert all(Path(f).is_relative_to(venv.parent.parent) for f in started["files"])
        out = tmp_path / "study"
        planners = ("mcts", EXAMPLE)
        argv = ["experiment", "--scenes", "scene1", "--planners", ",".join(planners),
                "--trials", "1", "--kinematic", "--out", str(out), "--executor", "dask",
                "--address", started["address"]]
        assert cli.main(argv) == 0  # the parent refuses summaries from other source code
    finally:
        cluster.communicate("", timeout=60)
    rows = [json.loads(line) for line in (out / "trials.jsonl").read_text().splitlines()]
    assert sorted(r["planner"] for r in rows) == sorted(planners)
    scene = load_scene("scene1")
    for r in rows:
        here = run_trial(scene, r["planner"], r["seed"], kinematic=True).summary.to_dict()
        assert _without_wall_clock(r) == _without_wall_clock(here)


def test_the_old_example_name_still_works_from_the_repository_root(
        monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(REPO)
    monkeypatch.syspath_prepend(str(REPO))
    old = "examples.next_turn:NextTurnGuide"
    assert load_plugin(old).name == old  # accepted by the plug-in checks
    import importlib

    from guide_sim.examples.next_turn import NextTurnGuide

    assert importlib.import_module("examples.next_turn").NextTurnGuide is NextTurnGuide
