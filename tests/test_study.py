"""The study command: resumable batches, crash safety, and tables checked against a recount."""

from __future__ import annotations

import contextlib
import dataclasses
import importlib.util
import json
import os
import random
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from guide_sim import cli
from guide_sim.common.errors import GuideSimError
from guide_sim.common.provenance import bytes_sha256
from guide_sim.config.trial_config import DEFAULT_CONFIG
from guide_sim.scene import SCENES_DIR, Scene, load_scene
from guide_sim.study.paper_results import PAPER_REAL_WORLD, PAPER_SIMULATION
from guide_sim.study.report import write_report
from guide_sim.study.runner import ExperimentConfig, plan_tasks, run_experiment, validate
from guide_sim.study.statistics import BOOTSTRAP_RESAMPLES, bootstrap_mean_ci, wilson_interval
from guide_sim.study.store import (
    TRIALS_FILE,
    read_trials,
    row_trajectory_name,
    summary_key,
    trajectory_name,
)
from guide_sim.study.worker import TrialTask, run_task
from guide_sim.summary.results import WALL_CLOCK_FIELDS, Trajectory
from guide_sim.trial.loop import run_trial
from tests.hostile import (
    GOOD,
    STARTED,
    alive,
    assert_refused,
    children_of,
    gone,
    guarded,
    listing,
    one_line,
    popen_cli,
    run_cli,
    scene_workdir,
)

REPO = Path(__file__).resolve().parent.parent
RATIOS = ("ambiguity_ratio", "discomfort_intimate_ratio", "discomfort_personal_ratio")


def _task(scene: str, seed: int, planner: str = "apf") -> TrialTask:
    path = SCENES_DIR / f"{scene}.toml"
    data = path.read_bytes()
    return TrialTask(scene, data, str(path), bytes_sha256(data), planner, seed, "model", True,
                     DEFAULT_CONFIG, DEFAULT_CONFIG.digest(), f"{scene}.npz")


def _experiment_argv(out: Path, scenes: str, planners: str, trials: int) -> list[str]:
    return ["experiment", "--scenes", scenes, "--planners", planners, "--trials", str(trials),
            "--workers", "2", "--out", str(out), "--kinematic", "--no-progress"]


@pytest.fixture(scope="module")
def study(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A 2 scenes x 2 trials x (mcts, apf) kinematic study through the CLI."""
    out = tmp_path_factory.mktemp("study") / "s"
    assert cli.main(_experiment_argv(out, "scene1,scene2", "mcts,apf", 2)) == 0
    return out


def _lines(path: Path) -> list[dict]:
    return [json.loads(x) for x in path.read_text().splitlines()]


@pytest.mark.processes
def test_study_writes_trials_tables_figures_and_trajectories(study: Path) -> None:
    rows = _lines(study / TRIALS_FILE)
    assert len(rows) == 8
    assert {(r["scene"], r["planner"], r["seed"]) for r in rows} == {
        (s, p, k) for s in ("scene1", "scene2") for p in ("mcts", "apf") for k in (0, 1)}
    assert all(r["visitor"] == "model" and r["kinematic"] for r in rows)
    for r in rows:
        f = study / "trajectories" / row_trajectory_name(r)
        assert f.name == trajectory_name(r["scene"], r["planner"], r["seed"], "model", True,
                                         DEFAULT_CONFIG.digest())
        tr = Trajectory.load(str(f))
        assert tr.t[-1] == pytest.approx(r["sim_time"])  # the file is this trial's trajectory
        assert sum(r["behavior_time"].values()) == pytest.approx(r["duration"])
    assert "### Table I" in (study / "tables.md").read_text()
    for name in ("metrics_kinematic.png", "scene1_trajectories_kinematic.png",
                 "scene2_trajectories_kinematic.png"):
        assert (study / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.processes
def test_rerun_redoes_nothing(study: Path) -> None:
    before = (study / TRIALS_FILE).read_bytes()
    npz = {p: p.stat().st_mtime_ns for p in (study / "trajectories").iterdir()}
    t0 = time.perf_counter()
    assert cli.main(_experiment_argv(study, "scene1,scene2", "mcts,apf", 2)) == 0
    elapsed = time.perf_counter() - t0
    assert (study / TRIALS_FILE).read_bytes() == before
    assert {p: p.stat().st_mtime_ns for p in (study / "trajectories").iterdir()} == npz
    assert elapsed < 20.0  # the report only; four MCTS trials alone take longer


def _table_rows(md: str, heading: str) -> list[list[str]]:
    """The body rows of the first markdown table after a heading starting with `heading`."""
    lines = md.splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith(heading))
    rows, in_table = [], False
    for line in lines[start + 1:]:
        if line.startswith("|"):
            in_table = True
            cells = [c.strip() for c in line.strip("|").split("|")]
            if not set(cells[0]) <= {"-"}:
                rows.append(cells)
        elif in_table:
            break
    return rows[1:]  # drop the header row


def _interval(text: str) -> tuple[float, float]:
    lo, hi = text.strip("[]").split(",")
    return float(lo), float(hi)


def _wilson_by_roots(k: int, n: int) -> tuple[float, float]:
    """Wilson bounds as the roots p of (k/n - p)^2 = z^2 p (1 - p) / n (independent form)."""
    from statistics import NormalDist

    z2 = NormalDist().inv_cdf(0.975) ** 2
    ph = k / n
    roots = np.roots([1 + z2 / n, -(2 * ph + z2 / n), ph * ph]).real
    return float(max(0.0, roots.min())), float(min(1.0, roots.max()))


@pytest.mark.processes
def test_report_numbers_equal_an_independent_recount(study: Path) -> None:
    rows = _lines(study / TRIALS_FILE)
    md = (study / "tables.md").read_text()
    cell = {}
    for r in rows:
        cell.setdefault((r["scene"], r["planner"]), []).append(r)

    t1 = _table_rows(md, "### Table I")
    assert len(t1) == 4
    for scene, planner, n, ratio, rate, ci, paper, real in t1:
        trials = cell[(scene, planner)]
        k = sum(r["success"] for r in trials)
        assert int(n) == len(trials) and ratio == f"{k}/{len(trials)}"
        assert float(rate) == pytest.approx(k / len(trials), abs=5e-4)
        assert _interval(ci) == pytest.approx(_wilson_by_roots(k, len(trials)), abs=5e-4)
        assert float(paper) == PAPER_SIMULATION["success"][planner][scene]
        assert float(real) == PAPER_REAL_WORLD["success"][planner][scene]

    for scene, planner, n, mean, ci, paper, real in _table_rows(md, "### Table II"):
        x = [r["ambiguity_ratio"] for r in cell[(scene, planner)]]
        assert int(n) == len(x)
        assert float(mean) == pytest.approx(np.mean(x), abs=5e-5)
        lo, hi = _interval(ci)
        assert min(x) - 5e-5 <= lo <= float(mean) <= hi <= max(x) + 5e-5
        assert float(paper) == PAPER_SIMULATION["ambiguity_ratio"][planner][scene]
        assert float(real) == PAPER_REAL_WORLD["ambiguity_ratio"][planner][scene]

    for scene, planner, _n, di, di_ci, _, _, dp, dp_ci, _, real_dp in _table_rows(
            md, "### Table III"):
        assert float(real_dp) == PAPER_REAL_WORLD["discomfort_personal_ratio"][planner][scene]
        trials = cell[(scene, planner)]
        for text, ci, key in ((di, di_ci, RATIOS[1]), (dp, dp_ci, RATIOS[2])):
            x = [r[key] for r in trials]
            assert float(text) == pytest.approx(np.mean(x), abs=5e-5)
            lo, hi = _interval(ci)
            assert min(x) - 5e-5 <= lo <= hi <= max(x) + 5e-5

    diffs = _table_rows(md, "### Paired differences")
    assert len(diffs) == 2 * 4  # two scenes x four metrics
    for scene, comparison, metric, pairs, mean, _ in diffs:
        assert comparison == "mcts - apf"
        a = {r["seed"]: r for r in cell[(scene, "mcts")]}
        b = {r["seed"]: r for r in cell[(scene, "apf")]}
        d = [float(a[s][metric]) - float(b[s][metric]) for s in sorted(a)]
        assert int(pairs) == len(d)
        assert float(mean) == pytest.approx(np.mean(d), abs=5e-5)

    for scene, planner, _n, arrival, *_ in _table_rows(md, "### Arrival time"):
        ok = [r["arrival_time"] for r in cell[(scene, planner)] if r["success"]]
        assert float(arrival) == pytest.approx(np.mean(ok), abs=0.05)


@pytest.mark.processes
def test_report_is_independent_of_line_order(study: Path, tmp_path: Path) -> None:
    copy = tmp_path / study.name
    copy.mkdir()
    lines = (study / TRIALS_FILE).read_text().splitlines()
    random.Random(0).shuffle(lines)
    (copy / TRIALS_FILE).write_text("\n".join(lines) + "\n")
    write_report(copy)
    assert (copy / "tables.md").read_text() == (study / "tables.md").read_text()


def test_wilson_interval_known_values() -> None:
    # Hand computation with z = 1.959964: 0/50 -> upper z^2 / (n + z^2); 50/50 -> lower
    # n / (n + z^2); 25/50 -> 0.5 -/+ z sqrt(n/4 + z^2/4) / (n + z^2).
    assert wilson_interval(0, 50) == pytest.approx((0.0, 0.071348), abs=1e-5)
    assert wilson_interval(50, 50) == pytest.approx((0.928652, 1.0), abs=1e-5)
    assert wilson_interval(25, 50) == pytest.approx((0.366445, 0.633555), abs=1e-5)
    with pytest.raises(ValueError):
        wilson_interval(3, 2)


def test_bootstrap_interval_is_reproducible_and_close_to_the_normal_interval() -> None:
    x = np.random.default_rng(1).normal(0.3, 0.1, size=400)
    lo, hi = bootstrap_mean_ci(x)
    assert (lo, hi) == bootstrap_mean_ci(x)
    half = 1.96 * x.std(ddof=1) / np.sqrt(x.size)
    assert lo == pytest.approx(x.mean() - half, abs=0.15 * half)
    assert hi == pytest.approx(x.mean() + half, abs=0.15 * half)
    assert bootstrap_mean_ci([0.25] * 7) == (0.25, 0.25)
    assert BOOTSTRAP_RESAMPLES >= 1000


def test_read_trials_ignores_a_trailing_partial_line_and_refuses_damage(tmp_path: Path) -> None:
    f = tmp_path / TRIALS_FILE
    f.write_text('{"a": 1}\n{"a": 2}\n{"a": 3, "b"')
    assert read_trials(f) == [{"a": 1}, {"a": 2}]
    f.write_text('{"a": 1}\n{"a": \n{"a": 3}\n')
    with pytest.raises(GuideSimError, match="line 2"):
        read_trials(f)


# Trials per scene of the studies below that are stopped after a few trials and then resumed
# to the end (each stop comes 3 lines after the study started, of 2 x 10).
RESUMED_TRIALS = 10


def _run_cli(out: Path, trials: int) -> subprocess.Popen:
    argv = [sys.executable, "-m", "guide_sim",
            *_experiment_argv(out, "scene1,scene2", "apf", trials)]
    proc = subprocess.Popen(argv, cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, start_new_session=True)
    STARTED.append(proc)
    return proc


def _wait_for_lines(out: Path, n: int, proc: subprocess.Popen, timeout: float = 60.0) -> int:
    f = out / TRIALS_FILE
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        have = f.read_bytes().count(b"\n") if f.exists() else 0
        if have >= n:
            return have
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.02)
    raise AssertionError(f"fewer than {n} trials after {timeout} s")


def _assert_each_once(out: Path, expected: set[tuple[str, str, int]]) -> list[dict]:
    rows = read_trials(out / TRIALS_FILE)
    keys = [(r["scene"], r["planner"], r["seed"]) for r in rows]
    assert len(keys) == len(set(keys)), "a trial was recorded twice"
    assert set(keys) <= expected
    return rows


@pytest.mark.processes
@pytest.mark.physics
def test_interrupt_and_kill_lose_nothing_and_duplicate_nothing(
        tmp_path: Path, scenes: dict[str, Scene]) -> None:
    out, trials = tmp_path / "study", RESUMED_TRIALS
    expected = {(s, "apf", k) for s in ("scene1", "scene2") for k in range(trials)}

    proc = _run_cli(out, trials)  # Ctrl-C (SIGINT to the process group)
    _wait_for_lines(out, 3, proc)
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 130, err
    assert err.strip().splitlines()[-1] == "guide-sim: interrupted"
    after_int = _assert_each_once(out, expected)
    assert 3 <= len(after_int) < len(expected)

    proc = _run_cli(out, trials)  # kill -9 of parent and workers
    _wait_for_lines(out, len(after_int) + 3, proc)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.communicate(timeout=30)
    after_kill = _assert_each_once(out, expected)
    assert len(after_int) < len(after_kill) < len(expected)
    assert {summary_key(r) for r in after_int} <= {summary_key(r) for r in after_kill}

    proc = _run_cli(out, trials)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 0, err
    rows = _assert_each_once(out, expected)
    assert {(r["scene"], r["planner"], r["seed"]) for r in rows} == expected
    traj = out / "trajectories"
    assert sorted(p.name for p in traj.iterdir()) == sorted(
        trajectory_name(s, p, k, "model", True, DEFAULT_CONFIG.digest()) for s, p, k in expected)
    for r in random.Random(0).sample(rows, 3):  # a resumed trial equals a fresh one
        fresh = run_trial(scenes[r["scene"]], "apf", r["seed"], kinematic=True).summary
        want = {k: v for k, v in fresh.to_dict().items() if k not in WALL_CLOCK_FIELDS}
        assert {k: v for k, v in r.items() if k not in WALL_CLOCK_FIELDS} == want


@pytest.mark.processes
def test_a_killed_worker_keeps_finished_trials_and_names_the_lost_ones(tmp_path: Path) -> None:
    out, trials = tmp_path / "study", RESUMED_TRIALS
    expected = {(s, "apf", k) for s in ("scene1", "scene2") for k in range(trials)}
    proc = _run_cli(out, trials)
    _wait_for_lines(out, 3, proc)
    # forkserver: the parent's child is the fork server, whose children are the workers;
    # with spawn the workers are the parent's children (besides the resource tracker).
    grandchildren = [g for c in children_of(proc.pid) for g in children_of(c)]
    victim = (grandchildren or children_of(proc.pid))[0]
    os.kill(victim, signal.SIGKILL)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 2, err
    assert len(err.strip().splitlines()) == 1
    assert "worker process died" in err and "rerun" in err
    kept = _assert_each_once(out, expected)
    assert len(kept) >= 3
    proc = _run_cli(out, trials)
    assert proc.wait(timeout=120) == 0
    assert len(_assert_each_once(out, expected)) == len(expected)


def test_memory_stays_flat_over_a_long_run(tmp_path: Path) -> None:
    def rss_kb() -> int:
        status = Path("/proc/self/status").read_text()
        return int(next(x for x in status.splitlines() if x.startswith("VmRSS:")).split()[1])

    rss = {}
    for i in range(1, 101):
        scene = ("scene1", "scene2", "scene3")[i % 3]
        line, traj = run_task(_task(scene, i))
        assert json.loads(line)["seed"] == i and len(traj.t)
        if i in (10, 100):
            rss[i] = rss_kb()
    assert rss[100] <= 1.10 * rss[10], rss


@pytest.mark.parametrize("override, message", [
    ({"--planners": "apf,nope"}, "--planners: unknown 'nope'"),
    ({"--trials": "0"}, "--trials"),
    ({"--workers": "0"}, "--workers"),
    ({"--visitor": "nobody"}, "--visitor"),
    ({"--scenes": "scene1,no_such_scene"}, "no such scene file"),
])
def test_bad_input_exits_2_with_one_line_and_writes_nothing(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], override: dict[str, str],
        message: str) -> None:
    out = tmp_path / "out"
    options = {"--scenes": "scene1", "--planners": "apf", "--trials": "1", "--workers": "1",
               "--out": str(out)} | override
    argv = ["experiment", *(x for kv in options.items() for x in kv), "--kinematic",
            "--no-progress"]
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and message in err
    assert not out.exists()


def test_report_of_a_directory_without_trials_exits_2(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["report", str(tmp_path)]) == 2
    assert len(capsys.readouterr().err.strip().splitlines()) == 1


@pytest.mark.processes
@pytest.mark.physics
def test_an_edited_scene_is_refused_on_resume(study: Path, tmp_path: Path) -> None:
    out = tmp_path / "s"
    shutil.copytree(study, out)
    copy = out / "scenes" / "scene1.toml"
    copy.write_text(copy.read_text().replace("time_limit", "# edited\ntime_limit", 1))
    before = (out / TRIALS_FILE).read_bytes()
    config = ExperimentConfig(scenes=("scene1",), planners=("apf",), trials=3, workers=1,
                              out=str(out), kinematic=True, progress=False)
    with pytest.raises(GuideSimError, match="differs"):
        run_experiment(config)
    assert (out / TRIALS_FILE).read_bytes() == before


# --- sweeps ---------------------------------------------------------------------------------


def test_set_values_are_parsed_by_the_fields_type() -> None:
    from guide_sim.study.sweep import apply, grid, parse_set, parse_sets

    assert parse_set("planner.iterations=30,100").values == (30, 100)
    f = parse_set("behaviors.pointing.legibility_gain=2,4.5")
    assert f.values == (2.0, 4.5) and all(isinstance(v, float) for v in f.values)
    assert parse_set("behaviors.leading.kind=drive,drive-then-gesture").values == (
        "drive", "drive-then-gesture")
    assert parse_set("prediction.motion.speeds=[0,0.6,1.2],[0, 0.8, 1.6]").values == (
        (0.0, 0.6, 1.2), (0.0, 0.8, 1.6))
    cells = grid(DEFAULT_CONFIG, parse_sets(["planner.iterations=30,100",
                                              "behaviors.pointing.legibility_gain=2,8"]))
    assert [c.assignment for c in cells] == [
        (("planner.iterations", 30), ("behaviors.pointing.legibility_gain", 2.0)),
        (("planner.iterations", 30), ("behaviors.pointing.legibility_gain", 8.0)),
        (("planner.iterations", 100), ("behaviors.pointing.legibility_gain", 2.0)),
        (("planner.iterations", 100), ("behaviors.pointing.legibility_gain", 8.0))]
    c = cells[1].config
    assert c.planner.iterations == 30 and c.behaviors.pointing.legibility_gain == 8.0
    assert c.behaviors.leading == DEFAULT_CONFIG.behaviors.leading  # nothing else changed
    assert len({cell.digest for cell in cells}) == 4
    assert apply(DEFAULT_CONFIG, ()) == DEFAULT_CONFIG


@pytest.mark.parametrize("text, message", [
    ("planner.nope=1", "--set planner.nope: unknown configuration key"),
    ("iterations=1", "did you mean planner.iterations"),
    ("planner.iterations=3.5", "--set planner.iterations=3.5: expected an integer"),
    ("planner.iterations=0", "--set planner.iterations=0: accepted: an integer in [1, 100000]"),
    ("behaviors.pointing.legibility_gain=abc", "legibility_gain=abc: expected a number"),
    ("behaviors.pointing.legibility_gain=nan", "accepted: a number in (1, 100]"),
    ("behaviors.pointing.legibility_gain=-2", "legibility_gain=-2: accepted: a number in (1,"),
    ("execution.control_dt=0", "--set execution.control_dt=0: accepted: a number in [0.001,"),
    ("prediction.motion.gamma=1.5", "accepted: a number in (0, 1]"),
    ("behaviors.leading.kind=yes", "accepted: one of drive, drive-then-beckon, drive-then-gesture"),
    ("behaviors.leading.gestures=true", "did you mean behaviors.leading.kind"),
    ("prediction.motion.speeds=[0,1]", "expected 3 numbers"),
    ("prediction.motion.speeds=0.6", "expected a list"),
    ("behaviors.leading.name=x", "a name (not set by --set)"),
    ("planner.iterations=30,30", "repeated value"),
    ("planner.iterations=", "empty value"),
    ("planner.iterations=30,,100", "empty value"),
    ("planner.iterations", "expected KEY=V1,V2"),
])
@pytest.mark.processes
def test_bad_set_exits_2_with_one_line_naming_the_key_and_runs_nothing(
        study: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str], text: str,
        message: str) -> None:
    out = tmp_path / "s"
    shutil.copytree(study, out)
    before = (out / TRIALS_FILE).read_bytes()
    argv = _experiment_argv(out, "scene1", "apf", 3) + ["--set", text]
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and message in err, err
    assert (out / TRIALS_FILE).read_bytes() == before


def test_the_same_key_twice_is_refused(tmp_path: Path, capsys) -> None:
    argv = _experiment_argv(tmp_path / "s", "scene1", "apf", 1) + [
        "--set", "planner.iterations=5", "--set", "planner.iterations=10"]
    assert cli.main(argv) == 2
    assert "given more than once" in capsys.readouterr().err
    assert not (tmp_path / "s").exists()


@pytest.mark.processes
def test_sweep_runs_every_cell_on_the_same_seeds_and_reports_each_factor(tmp_path: Path) -> None:
    out = tmp_path / "sweep"
    argv = _experiment_argv(out, "scene1", "mcts", 2) + [
        "--set", "planner.iterations=5,10", "--set", "behaviors.pointing.legibility_gain=2,8"]
    assert cli.main(argv) == 0
    rows = _lines(out / TRIALS_FILE)
    assert len(rows) == 8
    cells: dict[tuple, list[dict]] = {}
    for r in rows:
        cfg = r["config"]
        cells.setdefault((cfg["planner"]["iterations"],
                          cfg["behaviors"]["pointing"]["legibility_gain"]), []).append(r)
    assert set(cells) == {(5, 2.0), (5, 8.0), (10, 2.0), (10, 8.0)}
    assert all(sorted(r["seed"] for r in rs) == [0, 1] for rs in cells.values())
    assert len({r["config_digest"] for r in rows}) == 4
    assert {r["mcts_iterations"] for r in cells[(5, 2.0)]} == {5.0}
    for r in rows:  # one trajectory per cell and seed
        assert (out / "trajectories" / row_trajectory_name(r)).exists()
    md = (out / "tables.md").read_text()
    for factor, index in (("planner.iterations", 0), ("behaviors.pointing.legibility_gain", 1)):
        table = _table_rows(md, f"#### Factor `{factor}`")
        assert len(table) == 2
        for scene, planner, value, n, success, ambiguity, *_ in table:
            pooled = [r for key, rs in cells.items() if key[index] == float(value) for r in rs]
            assert (scene, planner, int(n)) == ("scene1", "mcts", len(pooled)) == (
                "scene1", "mcts", 4)
            assert float(success.split()[0]) == pytest.approx(
                np.mean([r["success"] for r in pooled]), abs=1e-3)
            assert float(ambiguity.split()[0]) == pytest.approx(
                np.mean([r["ambiguity_ratio"] for r in pooled]), rel=1e-3, abs=1e-6)
        png = out / f"sweep_{factor}_kinematic.png"
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert md.count("## Setting: visitor = model, kinematic") == 5  # the sweep + 4 cells
    before = (out / TRIALS_FILE).read_bytes()
    assert cli.main(argv) == 0  # nothing to redo
    assert (out / TRIALS_FILE).read_bytes() == before
    wider = _experiment_argv(out, "scene1", "mcts", 2) + [
        "--set", "planner.iterations=5,10,20", "--set", "behaviors.pointing.legibility_gain=2,8"]
    assert cli.main(wider) == 0  # the new value's cells only
    rows = _lines(out / TRIALS_FILE)
    assert len(rows) == 12
    assert sum(r["config"]["planner"]["iterations"] == 20 for r in rows) == 4


def test_configuration_doc_is_what_list_keys_prints(capsys: pytest.CaptureFixture[str]) -> None:
    """docs/configuration.md compared whole (rows' meanings and the prose too), as summary.md."""
    assert cli.main(["experiment", "--list-keys", "--markdown"]) == 0
    printed = capsys.readouterr().out
    doc = (REPO / "docs" / "configuration.md").read_text(encoding="utf-8")
    stale = sorted(set(doc.splitlines()) ^ set(printed.splitlines()))
    assert doc == printed, (
        f"docs/configuration.md is stale ({len(stale)} lines differ, e.g. {stale[:2]}): "
        "regenerate it with `guide-sim experiment --list-keys --markdown > "
        "docs/configuration.md` (or `make docs`)")


# --- provenance -------------------------------------------------------------------------------


def _rewrite(path: Path, edit) -> None:
    lines = [json.loads(x) for x in path.read_text().splitlines()]
    path.write_text("".join(json.dumps(edit(i, d)) + "\n" for i, d in enumerate(lines)))


@pytest.mark.processes
def test_resuming_trials_of_other_code_is_refused_unless_allow_mixed(
        study: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "s"
    shutil.copytree(study, out)
    _rewrite(out / TRIALS_FILE,
             lambda i, d: d | ({"source_hash": "0123456789abcdef"} if i % 2 else {}))
    before = (out / TRIALS_FILE).read_bytes()
    argv = _experiment_argv(out, "scene1,scene2", "mcts,apf", 2)
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1
    assert "4 of its 8 trials came from other code" in err and "0123456789abcdef" in err
    assert "--allow-mixed" in err
    assert (out / TRIALS_FILE).read_bytes() == before
    assert cli.main([*argv, "--allow-mixed"]) == 0
    assert (out / TRIALS_FILE).read_bytes() == before  # the same trials: nothing to run
    md = (out / "tables.md").read_text()
    assert "**These trials mix 2 code versions**" in md
    assert "| 0.1.0 | 0123456789abcdef | 4 |" in md or "0123456789abcdef | 4 |" in md


@pytest.mark.processes
def test_resuming_with_another_configuration_is_refused(
        study: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "s"
    shutil.copytree(study, out)
    before = (out / TRIALS_FILE).read_bytes()
    argv = _experiment_argv(out, "scene1", "apf", 2) + ["--set", "apf.k_att=1.0"]
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "another configuration" in err
    assert (out / TRIALS_FILE).read_bytes() == before
    assert cli.main([*argv, "--allow-mixed"]) == 0
    rows = _lines(out / TRIALS_FILE)
    assert len(rows) == 10 and sum(r["config"]["apf"]["k_att"] == 1.0 for r in rows) == 2


@pytest.mark.processes
def test_a_worker_running_other_code_is_refused(monkeypatch, tmp_path: Path,
                                                capsys: pytest.CaptureFixture[str]) -> None:
    from guide_sim.study import dispatch

    monkeypatch.setattr(dispatch, "source_hash", lambda: "fedcba9876543210")
    out = tmp_path / "s"
    assert cli.main(_experiment_argv(out, "scene1", "apf", 2)) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "a worker runs other code" in err
    assert not (out / TRIALS_FILE).read_text()
    assert not list((out / "trajectories").iterdir())


# --- the report's checks -------------------------------------------------------------------


@pytest.mark.processes
def test_report_skips_and_names_invalid_lines_and_counts_invalid_trials(
        study: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "s"
    shutil.copytree(study, out)
    lines = (out / TRIALS_FILE).read_text().splitlines()
    rows = [json.loads(x) for x in lines]
    bad_ratio = json.dumps(rows[0] | {"ambiguity_ratio": 5.0})
    nan = json.dumps(rows[1] | {"min_distance": float("nan")})  # written as NaN
    unstable = json.dumps(rows[2] | {"valid": False, "invalid_reason": "simulation unstable"})
    text = "\n".join([bad_ratio, nan, unstable, *lines[3:6], "not json at all", *lines[6:],
                      lines[0][: len(lines[0]) // 2]])
    (out / TRIALS_FILE).write_text(text)  # the last line truncated
    assert cli.main(["report", str(out)]) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert any("skipped 4 invalid lines" in x for x in err), err
    md = (out / "tables.md").read_text()
    assert "line 1: ambiguity_ratio: 5.0 is not in [0, 1]" in md
    assert "line 2: min_distance: nan is not finite" in md
    assert "line 7: not JSON" in md
    assert "line 10: truncated" in md
    assert "## Invalid trials (1, excluded from the tables)" in md
    assert "simulation unstable" in md
    n = sum(int(row[2]) for row in _table_rows(md, "### Table I"))
    assert n == 8 - 3  # two bad lines and one invalid trial left out
    # an experiment refuses to append to such a file, and leaves it as it was
    before = (out / TRIALS_FILE).read_bytes()
    assert cli.main(_experiment_argv(out, "scene1,scene2", "mcts,apf", 2)) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "line 1: ambiguity_ratio" in err
    assert (out / TRIALS_FILE).read_bytes() == before


def test_report_without_a_single_valid_trial_exits_2(tmp_path: Path, capsys) -> None:
    (tmp_path / TRIALS_FILE).write_text('{"scene": "scene1"}\n[1, 2]\n')
    assert cli.main(["report", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "no valid trials" in err
    assert not (tmp_path / "tables.md").exists()
    (tmp_path / "file").write_text("x")
    assert cli.main(["report", str(tmp_path / "file")]) == 2
    assert "not a directory" in capsys.readouterr().err
    assert cli.main(["report", ""]) == 2


def test_empty_out_is_refused(tmp_path: Path, capsys, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    argv = ["experiment", "--scenes", "scene1", "--planners", "apf", "--trials", "1",
            "--workers", "1", "--out", "", "--kinematic", "--no-progress"]
    assert cli.main(argv) == 2
    assert "--out: empty path" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("option, message", [
    (["--executor", "ray"], "--executor: unknown 'ray'"),
    (["--address", "tcp://127.0.0.1:1"], "--address: only with --executor dask"),
    (["--trials", "1000000000"], "--trials: must be an integer in [1, 100000]"),
    (["--workers", "100000"], "--workers: must be an integer in [1, 512]"),
])
def test_bad_executor_options_exit_2(tmp_path: Path, capsys, option, message) -> None:
    out = tmp_path / "s"
    assert cli.main(_experiment_argv(out, "scene1", "apf", 1) + option) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and message in err, err
    assert not out.exists()


# --- signals and orphans ---------------------------------------------------------------------


def _workers_of(proc: subprocess.Popen) -> list[int]:
    grandchildren = [g for c in children_of(proc.pid) for g in children_of(c)]
    return grandchildren or children_of(proc.pid)


def _no_unrecorded_trajectories(out: Path) -> None:
    recorded = {row_trajectory_name(r) for r in read_trials(out / TRIALS_FILE)}
    final = {p.name for p in (out / "trajectories").iterdir() if not p.name.startswith(".")}
    assert final <= recorded, final - recorded


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGHUP])
@pytest.mark.processes
def test_sigterm_and_sighup_stop_cleanly_like_ctrl_c(tmp_path: Path, sig: int) -> None:
    out, trials = tmp_path / "study", 25
    proc = _run_cli(out, trials)
    _wait_for_lines(out, 3, proc)
    workers = _workers_of(proc)
    assert workers
    os.kill(proc.pid, sig)  # the parent only, as a service manager or a closed terminal does
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 130, err
    assert err.strip().splitlines()[-1] == "guide-sim: interrupted"
    deadline = time.monotonic() + 10
    while any(alive(w) for w in workers) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not any(alive(w) for w in workers)
    hidden = [p for p in out.rglob(".*") if p.name != ".experiment.lock"]
    assert not hidden, hidden  # no temporary files left
    _assert_each_once(out, {(s, "apf", k) for s in ("scene1", "scene2") for k in range(trials)})
    _no_unrecorded_trajectories(out)


@pytest.mark.processes
def test_workers_die_with_a_killed_parent(tmp_path: Path) -> None:
    out, trials = tmp_path / "study", RESUMED_TRIALS
    expected = {(s, "apf", k) for s in ("scene1", "scene2") for k in range(trials)}
    proc = _run_cli(out, trials)
    _wait_for_lines(out, 3, proc)
    workers = _workers_of(proc)
    assert workers
    os.kill(proc.pid, signal.SIGKILL)  # the parent only: nobody stops the workers
    proc.communicate(timeout=30)
    deadline = time.monotonic() + 10
    while any(alive(w) for w in workers) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not any(alive(w) for w in workers)
    n = len(_assert_each_once(out, expected))
    time.sleep(1.0)  # a surviving worker would still be writing
    assert len(_assert_each_once(out, expected)) == n
    _no_unrecorded_trajectories(out)
    proc = _run_cli(out, trials)
    assert proc.wait(timeout=120) == 0
    assert len(_assert_each_once(out, expected)) == len(expected)
    _no_unrecorded_trajectories(out)


# --- the Dask executor ------------------------------------------------------------------------


@pytest.fixture(scope="module")
def dask_scheduler() -> str:
    """A LocalCluster of two single-threaded worker processes; its scheduler's address."""
    import logging

    distributed = pytest.importorskip("distributed", reason="the dask extra (make test) is "
                                      "not installed")
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                       dashboard_address=":0", silence_logs=logging.ERROR)
    yield cluster.scheduler_address
    cluster.close()


def _strip(rows: list[dict]) -> dict[tuple, dict]:
    return {summary_key(r): {k: v for k, v in r.items() if k not in WALL_CLOCK_FIELDS}
            for r in rows}


@pytest.mark.processes
def test_dask_executor_gives_the_local_results_bit_for_bit(
        dask_scheduler: str, tmp_path: Path) -> None:
    sweep = ["--set", "planner.iterations=20"]
    local, dask = tmp_path / "local", tmp_path / "dask"
    assert cli.main(_experiment_argv(local, "scene1,scene2", "mcts,apf", 2) + sweep) == 0
    assert cli.main(_experiment_argv(dask, "scene1,scene2", "mcts,apf", 2) + sweep
                    + ["--executor", "dask", "--address", dask_scheduler]) == 0
    a, b = _strip(_lines(local / TRIALS_FILE)), _strip(_lines(dask / TRIALS_FILE))
    assert len(a) == 8 and a == b
    names = sorted(p.name for p in (local / "trajectories").iterdir())
    assert names == sorted(p.name for p in (dask / "trajectories").iterdir())
    for name in names:
        x = Trajectory.load(str(local / "trajectories" / name))
        y = Trajectory.load(str(dask / "trajectories" / name))
        assert np.array_equal(x.t, y.t) and np.array_equal(x.visitor_xy, y.visitor_xy)
        assert np.array_equal(x.robot_xy, y.robot_xy) and x.behavior == y.behavior


@pytest.mark.processes
def test_dask_study_resumes_after_a_kill_with_each_trial_once(
        dask_scheduler: str, tmp_path: Path) -> None:
    out, trials = tmp_path / "study", 15
    expected = {(s, "apf", k) for s in ("scene1", "scene2") for k in range(trials)}
    argv = [sys.executable, "-m", "guide_sim",
            *_experiment_argv(out, "scene1,scene2", "apf", trials),
            "--executor", "dask", "--address", dask_scheduler]
    proc = subprocess.Popen(argv, cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, start_new_session=True)
    _wait_for_lines(out, 3, proc)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.communicate(timeout=30)
    kept = _assert_each_once(out, expected)
    assert 3 <= len(kept) < len(expected)
    _no_unrecorded_trajectories(out)
    assert cli.main(_experiment_argv(out, "scene1,scene2", "apf", trials)
                    + ["--executor", "dask", "--address", dask_scheduler]) == 0
    rows = _assert_each_once(out, expected)
    assert {(r["scene"], r["planner"], r["seed"]) for r in rows} == expected
    assert sorted(p.name for p in (out / "trajectories").iterdir()) == sorted(
        row_trajectory_name(r) for r in rows)


def test_dask_executor_without_dask_or_a_scheduler_exits_2(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch) -> None:
    from guide_sim.study import executors

    out = tmp_path / "s"
    monkeypatch.setattr(executors, "CONNECT_TIMEOUT_S", 1.0)
    argv = _experiment_argv(out, "scene1", "apf", 1) + ["--executor", "dask", "--address",
                                                         "tcp://127.0.0.1:9"]
    if importlib.util.find_spec("distributed"):  # the dask extra is installed
        assert cli.main(argv) == 2
        err = capsys.readouterr().err
        assert len(err.strip().splitlines()) == 1 and "cannot reach a Dask scheduler" in err, err
        assert not out.exists()
    monkeypatch.setitem(sys.modules, "distributed", None)  # as if not installed
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "Dask is not installed" in err, err
    assert not out.exists()


@pytest.mark.processes
@pytest.mark.physics
def test_dask_executor_without_an_address_runs_on_its_own_local_cluster(tmp_path: Path) -> None:
    pytest.importorskip("distributed", reason="the dask extra (make test) is not installed")
    out = tmp_path / "s"
    argv = _experiment_argv(out, "scene1", "apf", 2) + ["--executor", "dask"]
    argv[argv.index("--workers") + 1] = "1"
    assert cli.main(argv) == 0
    rows = _lines(out / TRIALS_FILE)
    assert sorted(r["seed"] for r in rows) == [0, 1]
    fresh = run_trial(load_scene("scene1"), "apf", 1, kinematic=True).summary.to_dict()
    assert _strip([r for r in rows if r["seed"] == 1]) == _strip([fresh])


def test_each_mcts_variant_is_paired_against_mcts_as_well_as_apf():
    from guide_sim.study.records import PAPER_METRICS, REPORTED, TrialRecord
    from guide_sim.study.statistics import group_tables

    def record(planner: str, seed: int, ambiguity: float) -> TrialRecord:
        metrics = {m: 0.0 for m in REPORTED} | {"success": 1.0, "ambiguity_ratio": ambiguity}
        return TrialRecord(
            scene="scene1", planner=planner, seed=seed, visitor="model", kinematic=False,
            config_digest=None, success=True, arrival_time=10.0, duration=10.0, decisions=5,
            time_capped_decisions=0, behavior_time={"leading": 10.0}, metrics=metrics,
            valid=True, invalid_reason=None, code_version=None, source_hash=None,
            scene_hash=None, config=None, trajectory_file="t.npz")

    amb = {"mcts": (0.1, 0.2), "mcts-beckoning": (0.0, 0.1), "apf": (0.3, 0.3)}
    rows = [record(p, s, a[s]) for p, a in amb.items() for s in (0, 1)]
    pairs = {(d.planner, d.baseline, d.metric): d for d in group_tables(rows).diffs}
    assert {(p, b) for p, b, _ in pairs} == {("mcts", "apf"), ("mcts-beckoning", "apf"),
                                            ("mcts-beckoning", "mcts")}
    assert len(pairs) == 3 * len(PAPER_METRICS)
    assert pairs[("mcts-beckoning", "mcts", "ambiguity_ratio")].diff.value == pytest.approx(-0.1)
    assert pairs[("mcts-beckoning", "apf", "ambiguity_ratio")].diff.value == pytest.approx(-0.25)


# --- hostile: damaged study directories, a report over damaged files --------------------------

SHORT = GOOD.replace("time_limit = 90.0", "time_limit = 3.0")


@pytest.fixture
def workdir(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "S.toml").write_text(SHORT)
    return tmp_path


STUDY = ["experiment", "--kinematic", "--scenes", "S.toml", "--planners", "apf", "--trials",
         "2", "--workers", "1", "--out", "o", "--no-progress"]


def _fifo(p: Path) -> None:
    p.parent.mkdir(parents=True, exist_ok=True)
    os.mkfifo(p)


def _zero(p: Path) -> None:
    p.parent.mkdir(parents=True, exist_ok=True)
    p.symlink_to("/dev/zero")


STUDY_DAMAGE = {
    # case -> (damage to DIR=o before the run, what the line says)
    "E16 scenes is a file": (lambda o: (o / "scenes").touch(), "o/scenes"),
    "E17 scene copy is a directory": (
        lambda o: (o / "scenes" / "scene1.toml").mkdir(parents=True), "o/scenes/scene1.toml"),
    "scene copy is a FIFO": (lambda o: _fifo(o / "scenes" / "scene1.toml"), "FIFO"),
    "scene copy is /dev/zero": (lambda o: _zero(o / "scenes" / "scene1.toml"),
                                "character device"),
    "E18 trajectories is a file": (lambda o: (o / "trajectories").touch(), "o/trajectories"),
    "trajectories is a FIFO": (lambda o: _fifo(o / "trajectories"), "FIFO"),
    "a trajectory is a directory": (
        lambda o: (o / "trajectories" / "S__apf__0__kinematic__x.npz").mkdir(parents=True),
        "is a directory"),
    "E25 the lock is a directory": (lambda o: (o / ".experiment.lock").mkdir(parents=True),
                                    ".experiment.lock"),
    "the lock is a FIFO": (lambda o: _fifo(o / ".experiment.lock"), "FIFO"),
    "E20 trials.jsonl is a FIFO": (lambda o: _fifo(o / TRIALS_FILE), "FIFO"),
    "E21 trials.jsonl is /dev/zero": (lambda o: _zero(o / TRIALS_FILE), "character device"),
    "trials.jsonl is a directory": (lambda o: (o / TRIALS_FILE).mkdir(parents=True),
                                    "directory"),
    "E22 bad UTF-8 tail": (lambda o: (o / TRIALS_FILE).write_bytes(b"\xff\xfe{"),
                           "not UTF-8"),
    "bad UTF-8 in a whole line": (lambda o: (o / TRIALS_FILE).write_bytes(b"{\xff}\n"),
                                  "not UTF-8"),
    "UTF-16 file": (lambda o: (o / TRIALS_FILE).write_bytes('{"a": 1}\n'.encode("utf-16")),
                    "line 1"),
    "an overlong line": (lambda o: (o / TRIALS_FILE).write_bytes(b"[" * (2 << 20) + b"\n"),
                         "longer than"),
    "tables.md is a directory": (lambda o: (o / "tables.md").mkdir(parents=True), "tables.md"),
    "a figure is a FIFO": (lambda o: _fifo(o / "metrics_kinematic.png"), "FIFO"),
}


@pytest.mark.parametrize("case", list(STUDY_DAMAGE))
@pytest.mark.hostile
def test_a_damaged_study_directory_is_one_line_before_anything_is_created(workdir, case):
    o = workdir / "o"
    o.mkdir()
    damage, needle = STUDY_DAMAGE[case]
    damage(o)
    before = listing(workdir)
    code, _out, err = guarded(STUDY)
    assert_refused(code, err, needle)
    assert listing(workdir) == before


@pytest.mark.parametrize("part", [TRIALS_FILE, "trajectories", "scenes"])
@pytest.mark.processes
@pytest.mark.hostile
def test_a_part_of_the_study_that_cannot_be_written_is_refused_before_any_trial(workdir, part):
    from tests.hostile import _make_unwritable, _restore

    assert run_cli(STUDY)[0] == 0
    locked = workdir / "o" / part
    before = listing(workdir)
    _make_unwritable(locked)
    try:
        assert_refused(*run_cli([*STUDY[:7], "3", *STUDY[8:]])[::2], part, "not writable")
    finally:
        _restore(locked)
    assert listing(workdir) == before


@pytest.mark.processes
@pytest.mark.hostile
def test_a_truncated_tail_is_still_cut_off_and_the_study_resumes(workdir):
    assert run_cli(STUDY)[0] == 0
    f = workdir / "o" / TRIALS_FILE
    f.write_bytes(f.read_bytes() + b'{"scene": "S", "plan')
    code, _, err = run_cli([*STUDY[:7], "3", *STUDY[8:]])
    assert code == 0, err
    assert [json.loads(x)["seed"] for x in f.read_text().splitlines()] == [0, 1, 2]


@pytest.mark.hostile
def test_an_input_of_the_study_that_it_would_overwrite_is_refused(workdir):
    (workdir / "o").mkdir()
    shutil.copy(workdir / "S.toml", workdir / "o" / TRIALS_FILE)
    before = (workdir / "o" / TRIALS_FILE).read_bytes()
    argv = [*STUDY[:3], f"o/{TRIALS_FILE}", *STUDY[4:]]
    assert_refused(*run_cli(argv)[::2], "would be overwritten")
    assert (workdir / "o" / TRIALS_FILE).read_bytes() == before


@pytest.fixture(scope="module")
def finished(tmp_path_factory) -> Path:
    """A finished kinematic study (2 trials of apf in scene1)."""
    d = tmp_path_factory.mktemp("finished") / "o"
    code, _, err = run_cli(["experiment", "--kinematic", "--scenes", "scene1", "--planners",
                            "apf", "--trials", "2", "--workers", "1", "--out", str(d),
                            "--no-progress"])
    assert code == 0, err
    return d


@pytest.fixture
def study_copy(finished, tmp_path) -> Path:
    o = tmp_path / "o"
    shutil.copytree(finished, o, symlinks=True)
    return o


def _each_npz(o: Path, write) -> None:
    for f in sorted((o / "trajectories").glob("*.npz")):
        f.unlink()
        write(f)


def _savez(**arrays):
    def write(f: Path) -> None:
        with open(f, "wb") as fh:
            np.savez(fh, **arrays)
    return write


NPZ_DAMAGE = {
    "RP10 random bytes": (lambda f: f.write_bytes(os.urandom(3000)), "not a .npz archive"),
    "a truncated archive": (lambda f: f.write_bytes(b"PK\x03\x04" + os.urandom(100)),
                            "not a trajectory file"),
    "RP12 wrong shapes": (_savez(t=np.zeros(3), visitor_xy=np.zeros((4, 2)),
                                 robot_xy=np.zeros((3, 2)), behavior=np.array(["a"] * 3)),
                          "shapes"),
    "RP13 an object array": (_savez(t=np.arange(3.0), visitor_xy=np.zeros((3, 2)),
                                    robot_xy=np.zeros((3, 2)),
                                    behavior=np.array([{}, 1, "c"], dtype=object)),
                             "Object arrays cannot be loaded"),
    "another program's npz": (_savez(x=np.zeros(3)), "holds x"),
    "NaN positions": (_savez(t=np.arange(3.0), visitor_xy=np.full((3, 2), np.nan),
                             robot_xy=np.zeros((3, 2)), behavior=np.array(["a"] * 3)),
                      "not finite"),
    "a FIFO": (lambda f: os.mkfifo(f), "FIFO"),
}


@pytest.mark.parametrize("case", list(NPZ_DAMAGE))
@pytest.mark.processes
@pytest.mark.hostile
def test_report_over_a_damaged_trajectory_is_one_warning_and_no_stale_figure(
        study_copy, case):
    write, needle = NPZ_DAMAGE[case]
    if case == "a FIFO":  # a FIFO in trajectories/ is refused outright, before any write
        _each_npz(study_copy, write)
        before = listing(study_copy)
        assert_refused(*guarded(["report", str(study_copy)])[::2], needle)
        assert listing(study_copy) == before
        return
    _each_npz(study_copy, write)
    code, _out, err = guarded(["report", str(study_copy)])
    lines = err.strip().splitlines()
    assert code == 0 and len(lines) == 1 and "Traceback" not in err, err
    assert lines[0].startswith("guide-sim: warning: ") and needle in lines[0], lines[0]
    assert not (study_copy / "scene1_trajectories_kinematic.png").exists()  # not left stale
    assert (study_copy / "tables.md").exists()


@pytest.mark.parametrize(("case", "damage", "needle"), [
    ("RP14 garbage", lambda p: p.write_text("garbage = = ="), "TOML syntax error"),
    ("RP15 a directory", lambda p: (p.unlink(), p.mkdir()), "not a regular file"),
    ("not UTF-8", lambda p: p.write_bytes(b"\xff" * 10), "not UTF-8"),
    ("too large", lambda p: p.write_bytes(b"#" * (2 << 20)), "at most"),
    ("a FIFO", lambda p: (p.unlink(), os.mkfifo(p)), "not a regular file"),
], ids=lambda x: x if isinstance(x, str) else "")
@pytest.mark.processes
@pytest.mark.hostile
def test_report_over_a_damaged_scene_copy_is_one_warning_and_no_stale_figure(
        study_copy, case, damage, needle):
    damage(study_copy / "scenes" / "scene1.toml")
    code, _out, err = guarded(["report", str(study_copy)])
    lines = err.strip().splitlines()
    assert code == 0 and len(lines) == 1 and needle in lines[0], err
    assert "scenes/scene1.toml" in lines[0]
    assert not (study_copy / "scene1_trajectories_kinematic.png").exists()


@pytest.mark.parametrize(("case", "damage", "needle"), [
    ("RP08 a FIFO", lambda o: (o / TRIALS_FILE).unlink() or os.mkfifo(o / TRIALS_FILE), "FIFO"),
    ("RP09 /dev/zero", lambda o: (o / TRIALS_FILE).unlink()
     or (o / TRIALS_FILE).symlink_to("/dev/zero"), "character device"),
    ("RP16 tables.md a directory", lambda o: (o / "tables.md").unlink()
     or (o / "tables.md").mkdir(), "tables.md"),
    ("a figure a directory", lambda o: (o / "metrics_kinematic.png").unlink()
     or (o / "metrics_kinematic.png").mkdir(), "metrics_kinematic.png"),
], ids=lambda x: x if isinstance(x, str) else "")
@pytest.mark.processes
@pytest.mark.hostile
def test_report_refuses_before_writing_anything(study_copy, case, damage, needle):
    """RP08, RP09, RP16: one line and every file as it was (no figure rewritten first)."""
    damage(study_copy)
    before = {p: (p.stat().st_mtime_ns if p.is_file() else None)
              for p in study_copy.rglob("*") if not p.is_symlink()}
    assert_refused(*guarded(["report", str(study_copy)])[::2], needle)
    after = {p: (p.stat().st_mtime_ns if p.is_file() else None)
             for p in study_copy.rglob("*") if not p.is_symlink()}
    assert after == before


@pytest.mark.processes
@pytest.mark.hostile
def test_report_into_a_read_only_directory_is_one_line(study_copy):
    """D15: a directory the report cannot write (read-only for a user; immutable for root)."""
    from tests.hostile import _make_unwritable, _restore

    before = listing(study_copy)
    _make_unwritable(study_copy)
    try:
        assert_refused(*run_cli(["report", str(study_copy)])[::2], "not writable")
    finally:
        _restore(study_copy)
    assert listing(study_copy) == before


# --- hostile: stopped, killed and Dask studies ------------------------------------------------


@pytest.fixture
def tmpdir_workdir(tmp_path):
    return scene_workdir(tmp_path, SHORT)


def _wait_for_trials(out: Path, n: int, proc: subprocess.Popen, timeout: float = 120) -> None:
    f = out / TRIALS_FILE
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if f.exists() and f.read_bytes().count(b"\n") >= n:
            return
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.05)
    raise AssertionError(f"fewer than {n} trials after {timeout} s")


KILLED_STUDY = ["experiment", "--kinematic", "--scenes", "scene1", "--planners", "mcts,apf",
         "--trials", "12", "--workers", "2", "--out", "o", "--no-progress"]
# The same study of S.toml (scene1 with a 3 s time limit): stopped after 3 of its 24 trials,
# then resumed to the end, with 2 workers and in-flight trials as in KILLED_STUDY.
STOPPED_STUDY = [x if x != "scene1" else "S.toml" for x in KILLED_STUDY]


@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGTERM, signal.SIGINT],
                         ids=["SIGKILL", "SIGTERM", "SIGINT"])
@pytest.mark.processes
@pytest.mark.hostile
def test_a_stopped_or_killed_local_study_leaves_nothing_in_tmpdir(tmpdir_workdir, sig):
    """E50, E55, E57, SG: no pymp-* listener, no scene copy, no worker left, whatever stops
    the study (SIGKILL of the parent alone included); the resumed study completes, and leaves
    nothing either."""
    tmpdir = tmpdir_workdir / "tmp"
    proc = popen_cli(STOPPED_STUDY, tmpdir_workdir, tmpdir=tmpdir)
    _wait_for_trials(tmpdir_workdir / "o", 3, proc)
    workers = children_of(proc.pid)
    assert workers
    os.kill(proc.pid, sig)  # the parent only
    proc.communicate(timeout=60)
    assert gone(workers)
    assert list(tmpdir.iterdir()) == []
    assert (tmpdir_workdir / "o" / TRIALS_FILE).read_bytes().count(b"\n") < 24  # stopped
    proc = popen_cli(STOPPED_STUDY, tmpdir_workdir, tmpdir=tmpdir)
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err
    assert (tmpdir_workdir / "o" / TRIALS_FILE).read_bytes().count(b"\n") == 24
    assert list(tmpdir.iterdir()) == []


@pytest.mark.processes
@pytest.mark.hostile
def test_a_killed_worker_names_its_trial_and_the_others_finish(tmpdir_workdir):
    proc = popen_cli(KILLED_STUDY, tmpdir_workdir, tmpdir=tmpdir_workdir / "tmp")
    _wait_for_trials(tmpdir_workdir / "o", 3, proc)
    victim = children_of(proc.pid)[0]
    os.kill(victim, signal.SIGKILL)
    line = one_line(proc, 2, "a worker process died (killed by SIGKILL)", "rerun")
    assert "1 trials lost (scene" in line
    lines = (tmpdir_workdir / "o" / TRIALS_FILE).read_bytes().count(b"\n")
    assert lines >= 3
    assert list((tmpdir_workdir / "tmp").iterdir()) == []


PLUGIN = """
import os, sys, time
import numpy as np
from planner.behaviors import LEADING
from planner.guide import Command

class Exit:
    name = "exit"
    def __init__(self, layout):
        pass
    def command(self, obs):
        os._exit(0)

class Sleep:
    name = "sleep"
    def __init__(self, layout):
        pass
    def command(self, obs):
        time.sleep(1000)
"""


def _silent_server() -> tuple[socket.socket, int]:
    """A TCP port that accepts connections and never answers (not a Dask scheduler)."""
    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(8)
    held: list[socket.socket] = []

    def accept() -> None:
        with contextlib.suppress(OSError):
            while True:
                held.append(srv.accept()[0])

    threading.Thread(target=accept, daemon=True).start()
    return srv, srv.getsockname()[1]


DASK_STUDY = ["experiment", "--kinematic", "--scenes", "scene1", "--planners", "apf",
              "--trials", "1", "--workers", "1", "--out", "o", "--no-progress", "--executor",
              "dask"]


@pytest.mark.parametrize("address", [
    "not an address", "http://127.0.0.1:80", "inproc://nothing", "tcp://127.0.0.1:99999",
    "tcp://127.0.0.1", "tcp://:8786", "ws://127.0.0.1:8786", "tcp://127.0.0.1:0", " "])
@pytest.mark.hostile
def test_a_malformed_dask_address_is_refused_before_anything(tmpdir_workdir, address, monkeypatch):
    """E02, E09, E10 and variants: refused by its form, before any connection."""
    pytest.importorskip("distributed")
    from tests.hostile import assert_refused, run_cli

    monkeypatch.chdir(tmpdir_workdir)
    assert_refused(*run_cli([*DASK_STUDY, "--address", address])[::2], "--address")
    assert listing(tmpdir_workdir) == {"S.toml", "tmp"}


@pytest.mark.parametrize("address", ["tcp://127.0.0.1:9", "tls://127.0.0.1:8786", "SILENT"])
@pytest.mark.processes
@pytest.mark.hostile
def test_a_bad_dask_address_is_one_line_and_exit_2(tmpdir_workdir, address):
    """E04, E05 and a port where something silent listens: one line, exit 2, no
    Client.__del__ traceback afterwards, nothing written (the process must end on its own
    well within the timeout)."""
    pytest.importorskip("distributed")
    srv = None
    if address == "SILENT":
        srv, port = _silent_server()
        address = f"tcp://127.0.0.1:{port}"
    try:
        proc = popen_cli([*DASK_STUDY, "--address", address], tmpdir_workdir,
                      tmpdir=tmpdir_workdir / "tmp")
        one_line(proc, 2, "--address", timeout=60)
    finally:
        if srv is not None:
            srv.close()
    assert listing(tmpdir_workdir) == {"S.toml", "tmp"}
    assert list((tmpdir_workdir / "tmp").iterdir()) == []


@pytest.mark.processes
@pytest.mark.hostile
def test_a_dask_study_with_a_plugin_leaves_no_scratch_space(tmpdir_workdir):
    """E08, X04, E52: a LocalCluster study with a plug-in from the current directory runs;
    Dask's scratch space (dask-scratch-space/global.lock) is not left in TMPDIR, and a stale
    one of a killed run is removed."""
    pytest.importorskip("distributed")
    tmpdir = tmpdir_workdir / "tmp"
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    stale = tmpdir / f"guide-sim-dask-{dead.pid}-abc"
    (stale / "dask-scratch-space").mkdir(parents=True)
    (stale / "dask-scratch-space" / "global.lock").touch()
    (tmpdir_workdir / "pp.py").write_text(PLUGIN + """
class Stand:
    name = "stand"
    def __init__(self, layout):
        pass
    def command(self, obs):
        return Command(LEADING, np.asarray(obs.robot_xy, float) + 0.5)
""")
    argv = [*DASK_STUDY[:5], "apf,pp:Stand", *DASK_STUDY[6:]]
    argv[argv.index("--scenes") + 1] = str(SCENES_DIR / "scene1.toml")
    proc = popen_cli(argv, tmpdir_workdir, tmpdir=tmpdir)
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err
    rows = (tmpdir_workdir / "o" / TRIALS_FILE).read_text().splitlines()
    assert len(rows) == 2 and any('"planner": "pp:Stand"' in r for r in rows)
    assert list(tmpdir.iterdir()) == []


# --- scheduling: the longest trials first -------------------------------------------------------


def test_trials_go_out_longest_first_and_each_kind_seed_by_seed(tmp_path: Path) -> None:
    from guide_sim.study.schedule import estimated_cost

    scene = load_scene("scene1")
    config = ExperimentConfig(scenes=("scene1", "scene3"), planners=("apf", "mcts-leading",
                                                                      "mcts"),
                              trials=3, out=str(tmp_path / "s"))
    tasks = plan_tasks(config, validate(config))
    assert [(t.planner, t.scene, t.seed) for t in tasks] == [
        (p, s, seed) for p in ("mcts", "mcts-leading", "apf") for seed in range(3)
        for s in ("scene1", "scene3")]
    physics = {t.planner: estimated_cost(t, scene) for t in tasks}
    kinematic = {t.planner: estimated_cost(dataclasses.replace(t, kinematic=True), scene)
                 for t in tasks}
    assert physics["mcts"] > physics["apf"] > kinematic["mcts"] > kinematic["apf"] > 0
    plugin = dataclasses.replace(tasks[0], planner="guide_sim.examples.next_turn:NextTurnGuide")
    assert estimated_cost(plugin, scene) > physics["apf"]  # a plug-in's unknown cost: early
    cheap = dataclasses.replace(tasks[0], config=DEFAULT_CONFIG.with_overrides(
        ["planner.iterations=30"]))
    assert estimated_cost(cheap, scene) < physics["mcts"]
    group = dataclasses.replace(tasks[0], config=DEFAULT_CONFIG.with_overrides(
        ["group.size=5"]))
    assert estimated_cost(group, scene) > physics["mcts"]  # five visitors: longer
    adaptive = dataclasses.replace(tasks[0], planner="mcts-adaptive")
    assert estimated_cost(adaptive, scene) == physics["mcts"]  # the measured share, not a plug-in's


@pytest.mark.parametrize("kinematic", [True, pytest.param(False, marks=pytest.mark.physics)])
def test_the_order_trials_run_in_changes_no_trial(tmp_path: Path, kinematic: bool) -> None:
    """One worker's trials in the planned order and reversed: the same summaries and
    trajectories (a worker keeps nothing from one trial that changes the next)."""
    config = ExperimentConfig(scenes=("scene1", "scene3"), planners=("mcts", "apf"), trials=2,
                              out=str(tmp_path / "s"), kinematic=kinematic)
    tasks = plan_tasks(config, validate(config))

    def run(order: list[TrialTask]) -> dict[tuple, tuple[dict, np.ndarray]]:
        out = {}
        for t in order:
            line, traj = run_task(t)
            summary = {k: v for k, v in json.loads(line).items() if k not in WALL_CLOCK_FIELDS}
            out[t.key] = (summary, traj.robot_xy)
        return out

    forward, backward = run(tasks), run(tasks[::-1])
    assert forward.keys() == backward.keys() and len(forward) == 8
    for key, (summary, robot_xy) in forward.items():
        assert backward[key][0] == summary, key
        assert np.array_equal(backward[key][1], robot_xy), key


def test_mcts_adaptive_is_paired_against_mcts_beckoning_too():
    """What perception and the belief add to the same three behaviors has its own pair."""
    from guide_sim.study.records import PAPER_METRICS, REPORTED, TrialRecord
    from guide_sim.study.statistics import group_tables

    def record(planner: str, seed: int, ambiguity: float) -> TrialRecord:
        metrics = {m: 0.0 for m in REPORTED} | {"success": 1.0, "ambiguity_ratio": ambiguity}
        return TrialRecord(
            scene="scene1", planner=planner, seed=seed, visitor="model", kinematic=False,
            config_digest=None, success=True, arrival_time=10.0, duration=10.0, decisions=5,
            time_capped_decisions=0, behavior_time={"leading": 10.0}, metrics=metrics,
            valid=True, invalid_reason=None, code_version=None, source_hash=None,
            scene_hash=None, config=None, trajectory_file="t.npz")

    amb = {"mcts-beckoning": (0.1, 0.2), "mcts-adaptive": (0.0, 0.05), "apf": (0.3, 0.3)}
    rows = [record(p, s, a[s]) for p, a in amb.items() for s in (0, 1)]
    pairs = {(d.planner, d.baseline, d.metric): d for d in group_tables(rows).diffs}
    assert {(p, b) for p, b, _ in pairs} == {("mcts-beckoning", "apf"), ("mcts-adaptive", "apf"),
                                            ("mcts-adaptive", "mcts-beckoning")}
    assert len(pairs) == 3 * len(PAPER_METRICS)
    d = pairs[("mcts-adaptive", "mcts-beckoning", "ambiguity_ratio")].diff.value
    assert d == pytest.approx(-0.125)
