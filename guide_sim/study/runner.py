"""The paper's study as a resumable batch: cells x scenes x planners x trials on an executor.

Layout of an output directory DIR:

- ``DIR/trials.jsonl``: one TrialSummary.to_json() per line, appended by the parent process as
  trials finish (one write + flush + fsync per line, so a kill never leaves a half line).
- ``DIR/trajectories/<scene>__<planner>__<seed>[__<tag>]__<config digest>.npz``: each trial's
  trajectory. The parent writes it under a temporary name, appends the trial's line, then
  moves the file into place: no trajectory exists that trials.jsonl does not record (a
  temporary file left by a kill is moved into place by the next run if its line was
  recorded, else removed). ``tag``
  names the (visitor, kinematic) setting when it is not the default (see
  :func:`~guide_sim.study.store.setting_tag`), the digest the configuration (the sweep cell).
- ``DIR/scenes/<name>.toml``: a copy of each scene file the trials ran on.
- ``DIR/tables.md`` and figures: written by :func:`guide_sim.study.report.write_report`.

Trial i uses seed i for every cell, scene and planner, so planners and parameter values are
compared on paired trials. A trial's identity is (scene, planner, seed, visitor, kinematic,
config digest); a rerun skips those already in trials.jsonl, so an interrupted run resumes
where it stopped. A directory whose trials came from other code or another configuration is
refused unless ``allow_mixed`` (the report then lists the versions it mixes).
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import stat
import sys
from collections import Counter
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from guide_sim.common.errors import GuideSimError
from guide_sim.common.files import atomic_write_bytes, read_regular
from guide_sim.common.provenance import bytes_sha256, package_version, source_hash
from guide_sim.config.trial_config import DEFAULT_CONFIG, TrialConfig
from guide_sim.plugins.plugin_guide import DEFAULT_TIMEOUT_S, check_time_limit, plugin_time_limit
from guide_sim.scene import BUILTIN_SCENES, Scene, scene_sources
from guide_sim.scene.loader import MAX_FILE_BYTES
from guide_sim.study.dispatch import (
    WorkerCrashError,
    recover_trajectories,
    run_tasks,
)
from guide_sim.study.executors import (
    EXECUTORS,
    Executor,
    check_dask_address,
    dask_available,
    make_executor,
)
from guide_sim.study.schedule import longest_first
from guide_sim.study.schema import NAME
from guide_sim.study.signals import InterruptOnStop
from guide_sim.study.store import (
    LOCK_FILE,
    SCENE_DIR,
    TABLES_FILE,
    TRAJECTORY_DIR,
    TRIALS_FILE,
    TrialKey,
    check_study_layout,
    not_drawn_warning,
    repair_tail,
    scan_trials,
    summary_key,
    trajectory_name,
)
from guide_sim.study.sweep import Cell, grid, parse_sets
from guide_sim.study.worker import TrialTask
from guide_sim.trial.group import group_starts
from guide_sim.trial.guides import check_guide, plugin_sources
from guide_sim.trial.visitors import check_visitor
from guide_sim.visitors.bystanders import check_bystanders

__all__ = ["LOCK_FILE", "ExperimentConfig", "StudyPlan", "WorkerCrashError", "plan_tasks",
           "run_experiment", "validate"]

STUDY_SCENES = BUILTIN_SCENES
"""The paper's three simulated scenes (section IV-A)."""
STUDY_PLANNERS = ("mcts", "apf")
"""The paper's comparison: our approach (MCTS multi-behavior guide) against APF."""
STUDY_TRIALS = 50
"""Trials per scene and method in the paper ("We ran 50 independent trials for each scene")."""
MAX_TRIALS = 100_000
"""--trials above this is refused (seeds per cell; a typo rather than a study)."""
MAX_TASKS = 1_000_000
"""A study of more trials than this in all (cells x scenes x planners x trials) is refused."""
MAX_WORKERS = 512


@dataclass(frozen=True)
class ExperimentConfig:
    """What to run, where, and where to write it (the `guide-sim experiment` options).

    Attributes:
        scenes: built-in scene names, TOML paths or generated halls (``generated:SEED``,
            ``generated:A-B``: every seed from A to B).
        planners: names from the guide registry (guide_sim.trial.guides).
        trials: trials per (cell, scene, planner); trial i uses seed i.
        workers: worker processes; None = os.cpu_count() (local executor and Dask
            LocalCluster; a Dask scheduler's cluster has its own).
        visitor: a name from the visitor registry (guide_sim.trial.visitors).
        out: output directory.
        kinematic: planner-level trials without physics.
        progress: show a tqdm progress bar (with ETA) on stderr.
        sets: ``KEY=V1,V2,...`` sweeps over configuration keys (docs/configuration.md).
        base: the configuration the sweep's values are applied to.
        executor: "local" (a process pool) or "dask".
        address: the Dask scheduler (``tcp://host:8786``); None starts a LocalCluster.
        allow_mixed: add to a directory whose trials came from other code or configuration.
        plugin_timeout: the wall-clock limit [s] of each call into a plug-in guide.
    """

    scenes: tuple[str, ...] = STUDY_SCENES
    planners: tuple[str, ...] = STUDY_PLANNERS
    trials: int = STUDY_TRIALS
    workers: int | None = None
    visitor: str = "model"
    out: str = "runs/study"
    kinematic: bool = False
    progress: bool = True
    sets: tuple[str, ...] = ()
    base: TrialConfig = DEFAULT_CONFIG
    executor: str = "local"
    address: str | None = None
    allow_mixed: bool = False
    plugin_timeout: float = DEFAULT_TIMEOUT_S


@dataclass(frozen=True)
class StudyScene:
    """A scene of the study with the file bytes its trials run on."""

    spec: str
    scene: Scene
    data: bytes
    hash: str


@dataclass(frozen=True)
class StudyPlan:
    """Validated inputs: the scenes by name, the grid's cells, the trials already done."""

    scenes: dict[str, StudyScene]
    cells: list[Cell]
    done: set[TrialKey]


def _check_int(value: Any, flag: str, low: int, high: int) -> None:
    if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
        raise GuideSimError(f"{flag}: must be an integer in [{low}, {high}], got {value!r}")


def _load_scenes(config: ExperimentConfig, cells: list[Cell]) -> dict[str, StudyScene]:
    halls = {c.config.halls for c in cells}  # the knobs of generated:SEED scenes
    if len(halls) > 1:
        raise GuideSimError("--set halls.*: one value per study (the generated halls are its "
                            "scenes, not a sweep's cells)")
    scenes: dict[str, StudyScene] = {}
    for given in config.scenes:
        # SceneError (a GuideSimError) names the file and problem; generated:A-B is many
        for source in scene_sources(given, next(iter(halls))):
            spec, scene = source.spec, source.scene
            if not NAME.match(scene.name) or set(scene.name) == {"."}:
                raise GuideSimError(f"{scene.path}: name: {scene.name!r} is not usable as a "
                                    "file name (letters, digits, '_', '-', '.'; not dots only)")
            if scene.name in scenes:
                raise GuideSimError(f"--scenes: {spec!r} and {scenes[scene.name].spec!r} are "
                                    f"both named {scene.name!r}")
            data = source.data if source.data is not None else read_regular(
                scene.path, "scene file", MAX_FILE_BYTES)
            scenes[scene.name] = StudyScene(spec, scene, data, bytes_sha256(data))
    return scenes


def _code_label(row: dict[str, Any]) -> str:
    version, source = row.get("code_version"), row.get("source_hash")
    if version is None and source is None:
        return "code unrecorded"
    return f"guide-sim {version}, source {source}"


def check_provenance(rows: list[dict[str, Any]], digests: set[str], where: Path) -> None:
    """Refuse trials from other code or another configuration than this run's (one line)."""
    here = {"code_version": package_version(), "source_hash": source_hash()}
    other = Counter(_code_label(r) for r in rows
                    if (r.get("code_version"), r.get("source_hash")) != tuple(here.values()))
    if other:
        label, _ = other.most_common(1)[0]
        more = f" and {len(other) - 1} other versions" if len(other) > 1 else ""
        raise GuideSimError(
            f"{where}: {sum(other.values())} of its {len(rows)} trials came from other code "
            f"({label}{more}) than this run ({_code_label(here)}); use another --out, or "
            "--allow-mixed to add to them")
    configs = Counter(str(r.get("config_digest") or "unrecorded") for r in rows
                      if r.get("config_digest") not in digests)
    if configs:
        label, _ = configs.most_common(1)[0]
        more = f" and {len(configs) - 1} others" if len(configs) > 1 else ""
        raise GuideSimError(
            f"{where}: {sum(configs.values())} of its {len(rows)} trials came from another "
            f"configuration (config {label}{more}; this run's: {', '.join(sorted(digests))}); "
            "use another --out, or --allow-mixed to add to them")


def _read_rows(config: ExperimentConfig, cells: list[Cell], trials_file: Path
               ) -> list[dict[str, Any]]:
    """The trials in trials.jsonl, after refusing a file with damaged lines (a truncated last
    line excepted: it is cut off before appending) or mixed provenance."""
    if not trials_file.exists() and not trials_file.is_symlink():
        return []
    scan = scan_trials(trials_file)
    for problem in scan.skipped:
        if not problem.reason.startswith("truncated"):  # only a last line can be
            raise GuideSimError(f"{trials_file}: {problem}; fix or remove that line "
                                f"(`guide-sim report` lists every such line)")
    if not config.allow_mixed:
        check_provenance(scan.rows, {c.digest for c in cells}, trials_file)
    return scan.rows


def validate(config: ExperimentConfig) -> StudyPlan:
    """Check every input before anything is written; refuse with one line (GuideSimError)."""
    if not str(config.out).strip():
        raise GuideSimError("--out: empty path")
    if not config.scenes:
        raise GuideSimError("--scenes: no scene given")
    if not config.planners:
        raise GuideSimError("--planners: no planner given")
    for p in config.planners:
        check_guide(p, "--planners")
    if len(set(config.planners)) != len(config.planners):
        raise GuideSimError(f"--planners: repeated name in {','.join(config.planners)}")
    check_visitor(config.visitor)
    _check_int(config.trials, "--trials", 1, MAX_TRIALS)
    if config.workers is not None:
        _check_int(config.workers, "--workers", 1, MAX_WORKERS)
    EXECUTORS.check(config.executor, "--executor")
    if config.address is not None and config.executor != "dask":
        raise GuideSimError("--address: only with --executor dask")
    if config.address is not None and not config.address.strip():
        raise GuideSimError("--address: empty address")
    if config.executor == "dask" and not dask_available():
        raise GuideSimError("--executor dask: Dask is not installed "
                            "(pip install 'guide-sim[dask]')")
    if config.address is not None:
        check_dask_address(config.address)
    check_time_limit(config.plugin_timeout)
    cells = grid(config.base, parse_sets(config.sets))
    total = len(cells) * len(config.scenes) * len(config.planners) * config.trials
    if total > MAX_TASKS:
        raise GuideSimError(f"--trials: {total} trials in all, more than the limit of "
                            f"{MAX_TASKS}")
    scenes = _load_scenes(config, cells)
    total = len(cells) * len(scenes) * len(config.planners) * config.trials
    if total > MAX_TASKS:
        raise GuideSimError(f"--scenes: {total} trials in all with {len(scenes)} scenes, more "
                            f"than the limit of {MAX_TASKS}")
    for s in scenes.values():  # a crowd that does not fit the hall, before anything runs
        for cell in cells:
            check_bystanders(s.scene.with_hall(cell.config.world.hall), cell.config.bystanders)
            group_starts(s.scene, cell.config)  # a group that does not fit at the start
    out = Path(config.out)
    if out.exists() and not out.is_dir():
        raise GuideSimError(f"{out}: --out: exists and is not a directory")
    check_study_layout(out, scenes)
    for name, s in scenes.items():
        copy = out / SCENE_DIR / f"{name}.toml"
        if copy.exists() and read_regular(copy, "the study's copy of the scene",
                                          MAX_FILE_BYTES) != s.data:
            raise GuideSimError(
                f"{s.scene.path}: differs from {copy}, the scene these trials were run with "
                f"(use another --out)")
    _check_inputs(out, [str(s.scene.path) for s in scenes.values()]
                  + plugin_sources(config.planners))
    parent = out.resolve()
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir() or not os.access(parent, os.W_OK | os.X_OK):
        raise GuideSimError(f"{out}: --out: directory {parent} is not writable")
    for part, mode in ((out / SCENE_DIR, os.W_OK | os.X_OK), (out / TRAJECTORY_DIR,
                       os.W_OK | os.X_OK), (out / TRIALS_FILE, os.W_OK)):
        if part.exists() and not os.access(part, mode):
            raise GuideSimError(f"{part}: --out: not writable (the study writes there)")
    done = {summary_key(r) for r in _read_rows(config, cells, out / TRIALS_FILE)}
    return StudyPlan(scenes, cells, done)


def _check_inputs(out: Path, inputs: list[str]) -> None:
    """Refuse an input of the study (a scene file, a plug-in's module) that is one of the
    files the study writes: trials.jsonl, the lock, tables.md, a figure, a trajectory."""
    root = out.resolve()
    for src in inputs:
        p = Path(src).resolve()
        written = (p.parent == root and (p.name in (TRIALS_FILE, LOCK_FILE, TABLES_FILE)
                                         or p.suffix == ".png")) or (
            p.parent == root / TRAJECTORY_DIR)
        if written:
            raise GuideSimError(f"{src}: an input of the study is a file it writes in {out}; "
                                "it would be overwritten (use another --out)")


def plan_tasks(config: ExperimentConfig, plan: StudyPlan) -> list[TrialTask]:
    """The trials still to run, the longest first (guide_sim.study.schedule); trials of one
    kind (scene, guide, setting, cell) seed by seed."""
    tasks = []
    for seed in range(config.trials):
        for cell in plan.cells:
            digest = cell.digest
            for name, s in plan.scenes.items():
                for planner in config.planners:
                    t = TrialTask(name, s.data, str(s.scene.path), s.hash, planner, seed,
                                  config.visitor, config.kinematic, cell.config, digest,
                                  trajectory_name(name, planner, seed, config.visitor,
                                                  config.kinematic, digest),
                                  config.plugin_timeout)
                    if t.key not in plan.done:
                        tasks.append(t)
    return longest_first(tasks, {name: s.scene for name, s in plan.scenes.items()})


@contextlib.contextmanager
def _exclusive(out: Path) -> Iterator[None]:
    """Refuse a second experiment writing into the same directory at the same time. The lock
    is opened without blocking and must be a regular file (a FIFO would block the open)."""
    lock = out / LOCK_FILE
    try:
        fd = os.open(lock, os.O_WRONLY | os.O_CREAT | os.O_NONBLOCK | os.O_CLOEXEC, 0o644)
    except OSError as e:
        raise GuideSimError(f"{lock}: cannot open the study's lock: {e.strerror}") from None
    try:
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            raise GuideSimError(f"{lock}: the study's lock is not a regular file")
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise GuideSimError(f"{out}: another experiment is writing this directory") from None
        yield
    finally:
        os.close(fd)


def run_experiment(config: ExperimentConfig) -> Path:
    """Run the trials of a study not yet in DIR/trials.jsonl, then write the report; return DIR.

    Raises GuideSimError on bad input (before anything is written) and WorkerCrashError when a
    worker process dies (the finished trials stay in trials.jsonl; rerun to resume). Ctrl-C,
    SIGTERM and SIGHUP stop the trials, the workers and re-raise as KeyboardInterrupt.
    """
    from guide_sim.study.report import report_study

    with InterruptOnStop(), plugin_time_limit(config.plugin_timeout):
        plan = validate(config)
        tasks = plan_tasks(config, plan)
        executor = _executor(config, len(tasks)) if tasks else None
        try:
            out = Path(config.out)
            trials_file = out / TRIALS_FILE
            (out / TRAJECTORY_DIR).mkdir(parents=True, exist_ok=True)
            (out / SCENE_DIR).mkdir(exist_ok=True)
            with _exclusive(out):
                for name, s in plan.scenes.items():
                    copy = out / SCENE_DIR / f"{name}.toml"
                    if not copy.exists():
                        atomic_write_bytes(copy, s.data)
                repair_tail(trials_file)
                rows = _read_rows(config, plan.cells, trials_file)
                recover_trajectories(out / TRAJECTORY_DIR, rows)
                plan = StudyPlan(plan.scenes, plan.cells, {summary_key(r) for r in rows})
                tasks = plan_tasks(config, plan)
                total = config.trials * len(plan.cells) * len(plan.scenes) * len(config.planners)
                if tasks and executor is not None:
                    run_tasks(tasks, out, total, executor, progress=config.progress,
                              allow_mixed=config.allow_mixed)
                warning = not_drawn_warning(out, report_study(out).not_drawn)
                if warning:
                    print(warning, file=sys.stderr)
        finally:
            if executor is not None:
                executor.close()
    return Path(config.out)


def _executor(config: ExperimentConfig, n_tasks: int) -> Executor:
    workers = min(config.workers or os.cpu_count() or 1, n_tasks)
    return make_executor(config.executor, workers, config.address)
