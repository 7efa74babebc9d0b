"""The trials of a fit: APF physics trials of the independent visitor in the paper's halls, at
the points the optimiser asks for, on paired seeds (common random numbers: seed i draws the
same person, start and crowd at every point), kept in a study directory (DIR/trials.jsonl,
DIR/trajectories: ``guide-sim report DIR`` reads it) and run on one executor for the whole
fit.

A point is one configuration (its digest), so a fit that is stopped and run again resumes: a
trial already in DIR is read, not run. A directory that holds trials of another kind (another
guide or visitor, kinematic, another hall) or of other code is refused with one line before
anything is written.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Mapping, Sequence
from pathlib import Path

from guide_sim.common.errors import GuideSimError
from guide_sim.common.files import atomic_write_bytes
from guide_sim.common.package_data import SCENES_DIR
from guide_sim.common.provenance import bytes_sha256, package_version, source_hash
from guide_sim.study.calibration_inputs import PLANNER
from guide_sim.study.calibration_space import config_of
from guide_sim.study.dispatch import recover_trajectories, run_tasks
from guide_sim.study.executors import Executor, make_executor
from guide_sim.study.records import TrialRecord
from guide_sim.study.runner import _exclusive
from guide_sim.study.store import (
    SCENE_DIR,
    TRAJECTORY_DIR,
    TRIALS_FILE,
    check_study_layout,
    repair_tail,
    scan_trials,
    trajectory_name,
)
from guide_sim.study.worker import TrialTask

VISITOR = "sfm"
"""The visitor the fit runs (``follower`` is the same)."""


def code_label(version: str | None, source: str | None) -> str:
    return f"guide-sim {version}, source {source}"


class TrialBank:
    """The fit's trials in ``out`` and the executor that runs more.

    Args:
        out: The fit's directory.
        scenes: Paper scene names.
        workers: Worker processes.
        progress: A progress bar on stderr.
    """

    def __init__(self, out: Path, scenes: Sequence[str], workers: int,
                 progress: bool = False) -> None:
        self.out, self.workers, self.progress = Path(out), workers, progress
        self.scenes = {s: (SCENES_DIR / f"{s}.toml").read_bytes() for s in scenes}
        self.trials_run = 0
        self._executor: Executor | None = None
        check_study_layout(self.out, self.scenes)
        self._rows: dict[tuple[str, str, int], TrialRecord] = {}
        self._load(check=True)

    def _load(self, check: bool = False) -> None:
        path = self.out / TRIALS_FILE
        if not path.exists():
            return
        scan = scan_trials(path)
        bad = [p for p in scan.skipped if not p.reason.startswith("truncated")]
        if bad:
            raise GuideSimError(f"{path}: {bad[0]}; a fit reads whole lines only (repair or "
                                "remove it, or use another directory)")
        here = code_label(package_version(), source_hash())
        hashes = {bytes_sha256(b): s for s, b in self.scenes.items()}
        records = [TrialRecord.from_summary(d) for d in scan.rows]
        if check:
            codes = Counter(code_label(r.code_version, r.source_hash) for r in records)
            other = [c for c in codes if c != here]
            if other:
                raise GuideSimError(
                    f"{path}: {sum(codes[c] for c in other)} of its trials came from other code "
                    f"({other[0]}) than this guide-sim ({here}): a fit is of one code; use "
                    "another directory")
            kinds = Counter(f"{r.planner} with the {r.visitor} visitor"
                            + (", kinematic" if r.kinematic else "") for r in records
                            if r.planner != PLANNER or r.visitor != VISITOR or r.kinematic)
            if kinds:
                (kind, n), = kinds.most_common(1)
                raise GuideSimError(
                    f"{path}: {n} of its trials are not the fit's ({kind}; a fit runs physics "
                    f"{PLANNER} trials of the {VISITOR} visitor only): use another directory")
            halls = [r.scene for r in records if hashes.get(r.scene_hash or "") != r.scene]
            if halls:
                raise GuideSimError(
                    f"{path}: {len(halls)} of its trials ran a hall that is not the paper's "
                    f"{halls[0]} (known by its content): use another directory")
        for r in records:
            if r.config_digest is not None:
                self._rows[(r.config_digest, r.scene, r.seed)] = r

    def rows(self, values: Mapping[str, float], scene: str, seeds: Sequence[int]
             ) -> list[TrialRecord]:
        """The valid trials of a point in a scene, of the given seeds that have run."""
        digest = config_of(values).digest()
        got = [self._rows.get((digest, scene, s)) for s in seeds]
        return [r for r in got if r is not None and r.valid]

    def run(self, points: Sequence[Mapping[str, float]], scenes: Sequence[str],
            seeds: Sequence[int]) -> None:
        """Run every trial of ``points`` x ``scenes`` x ``seeds`` not yet in the directory."""
        tasks = []
        for seed in seeds:
            for values in points:
                config = config_of(values)
                digest = config.digest()
                for scene in scenes:
                    if (digest, scene, seed) in self._rows:
                        continue
                    data = self.scenes[scene]
                    tasks.append(TrialTask(
                        scene, data, str(SCENES_DIR / f"{scene}.toml"), bytes_sha256(data),
                        PLANNER, seed, VISITOR, False, config, digest,
                        trajectory_name(scene, PLANNER, seed, VISITOR, False, digest)))
        if not tasks:
            return
        (self.out / TRAJECTORY_DIR).mkdir(parents=True, exist_ok=True)
        (self.out / SCENE_DIR).mkdir(exist_ok=True)
        for name, data in self.scenes.items():
            copy = self.out / SCENE_DIR / f"{name}.toml"
            if not copy.exists():
                atomic_write_bytes(copy, data)
        # run_tasks closes its executor: one per batch (its workers start in a second or two)
        self._executor = make_executor("local", min(self.workers, len(tasks)), None)
        with _exclusive(self.out):
            trials_file = self.out / TRIALS_FILE
            repair_tail(trials_file)
            if trials_file.exists():
                recover_trajectories(self.out / TRAJECTORY_DIR, scan_trials(trials_file).rows)
            run_tasks(tasks, self.out, len(tasks), self._executor, progress=self.progress,
                      allow_mixed=True)
        self._executor = None
        self.trials_run += len(tasks)
        self._load()

    def close(self) -> None:
        if self._executor is not None:
            self._executor.close()
            self._executor = None
