"""The trial summary's one declaration: docs/summary.md, the schema and the report's columns
come from it, and every key of a real summary (physics and kinematic, every visitor) is
declared and documented; a trial stopped before its first sample still writes valid JSON that
the schema accepts, and a study of such trials finishes."""

from __future__ import annotations

import dataclasses
import importlib.util
import json
import math
import types
import typing
from concurrent.futures import Future
from pathlib import Path

import numpy as np
import pytest

from guide_sim import cli
from guide_sim.scene import Scene
from guide_sim.study import runner
from guide_sim.study.records import CONTACT_METRICS, COST_METRICS, SOCIAL_METRICS, TrialRecord
from guide_sim.study.schema import OPTIONAL, REQUIRED, check_summary
from guide_sim.study.store import TRIALS_FILE, read_trials
from guide_sim.study.worker import run_task
from guide_sim.summary.fields import (
    AnyObject,
    Boolean,
    Integer,
    Mapping,
    Name,
    Number,
    Table,
    Text,
)
from guide_sim.summary.results import SUMMARY_FIELDS, WALL_CLOCK_FIELDS, TrialMetrics, TrialSummary
from guide_sim.summary.text import EXAMPLE, report_columns, summary_markdown
from guide_sim.trial import loop
from guide_sim.trial.loop import run_trial
from guide_sim.trial.visitors import NEEDS_NAVGROUND, VISITORS

DOC = Path(__file__).resolve().parents[1] / "docs" / "summary.md"
SPECS = {f.name: f for f in SUMMARY_FIELDS}
SHORT = 4.0  # s of simulated time per trial: long enough for a visitor step to come due


def _short(scene: Scene) -> Scene:
    return dataclasses.replace(scene, task=dataclasses.replace(scene.task, time_limit=SHORT))


def _strict(text: str) -> dict:
    """Parse JSON as the standard says: NaN and Infinity are not JSON."""
    def refuse(name: str) -> None:
        raise ValueError(f"not JSON: {name}")
    return json.loads(text, parse_constant=refuse)


@pytest.fixture(scope="module")
def real_summaries(scene1: Scene, tmp_path_factory: pytest.TempPathFactory) -> list[dict]:
    """Summaries of real trials: mcts for every visitor (sfm where navground is installed),
    kinematic and physics, an apf trial, and a whole kinematic trial through the CLI."""
    scene = _short(scene1)
    visitors = [v for v in VISITORS
                if v not in NEEDS_NAVGROUND or importlib.util.find_spec("navground")]
    out = [_strict(run_trial(scene, "mcts", 1, visitor=v, kinematic=k).summary.to_json())
           for v in visitors for k in (True, False)]
    out.append(_strict(run_trial(scene, "apf", 1, kinematic=False).summary.to_json()))
    path = tmp_path_factory.mktemp("summary") / "s.json"
    assert cli.main(["run", "scene1", "--kinematic", "--summary", str(path)]) == 0
    out.append(_strict(path.read_text()))
    return out


def test_docs_summary_md_is_generated_from_the_declarations() -> None:
    assert DOC.read_text(encoding="utf-8") == summary_markdown(), (
        "docs/summary.md is stale: run `python -m guide_sim.summary.text > "
        "docs/summary.md`")


def _doc_row(doc: str, name: str) -> str:
    rows = [line for line in doc.splitlines() if line.startswith(f"| `{name}` |")]
    assert len(rows) == 1, f"docs/summary.md has {len(rows)} rows for {name!r}"
    return rows[0]


@pytest.mark.physics
def test_every_key_of_a_real_summary_is_declared_checked_and_documented(
        real_summaries: list[dict]) -> None:
    doc = DOC.read_text(encoding="utf-8")
    seen = {(s["visitor"], s["kinematic"]) for s in real_summaries}
    assert {(v, k) for v, k in seen} >= {("model", True), ("model", False)}
    for s in real_summaries:
        assert set(s) == set(SPECS), (set(s) ^ set(SPECS))
        assert check_summary(s) is None, check_summary(s)
        for key, value in s.items():
            row = _doc_row(doc, key)
            parts = SPECS[key].parts
            if parts and isinstance(value, dict):
                # every required part, and no part undeclared (the bystander contacts only
                # appear in a hall with bystanders)
                assert {p.key for p in parts if p.required} <= set(value) <= \
                    {p.key for p in parts}, key
                assert all(f"`{p.key}`" in row for p in parts), key
    physics = [s for s in real_summaries if not s["kinematic"]]
    kinematic = [s for s in real_summaries if s["kinematic"]]
    # what the docs say about these two: contacts counted in both, tracking only in physics
    assert all(isinstance(s["collisions"], dict) for s in real_summaries)
    assert all(s["visitor_tracking_m"] is not None for s in physics)
    assert all(s["visitor_tracking_m"] is None for s in kinematic)
    assert any(s["mcts_iterations"] is None for s in real_summaries if s["planner"] == "apf")


@pytest.mark.physics
def test_the_documented_example_has_the_keys_of_a_real_summary(
        real_summaries: list[dict]) -> None:
    real = next(s for s in real_summaries if s["kinematic"] and s["planner"] == "mcts")
    assert set(EXAMPLE) | {"config"} == set(real)
    for key, value in EXAMPLE.items():
        if isinstance(value, dict) and SPECS[key].parts:
            assert set(value) == set(real[key]), key
    assert check_summary(EXAMPLE | {"config": real["config"]}) is None


def _base(hint: typing.Any) -> tuple[type, bool]:
    """(the type without None, whether None is allowed) of an annotation."""
    args = typing.get_args(hint)
    if isinstance(hint, types.UnionType) or typing.get_origin(hint) is typing.Union:
        rest = [a for a in args if a is not type(None)]
        return typing.get_origin(rest[0]) or rest[0], len(rest) < len(args)
    return typing.get_origin(hint) or hint, False


KINDS = {bool: (Boolean,), int: (Integer,), float: (Number,), str: (Text, Name),
         dict: (Mapping, AnyObject)}


def test_declarations_agree_with_the_python_types() -> None:
    hints = typing.get_type_hints(TrialSummary)
    for f in dataclasses.fields(TrialSummary):
        base, optional = _base(hints[f.name])
        spec = SPECS[f.name]
        assert isinstance(spec.value, KINDS[base]), (f.name, base, spec.value)
        if optional:  # what the writer may write as null, the schema accepts
            assert spec.nullable, f.name
    assert {f.name for f in dataclasses.fields(TrialMetrics)} < set(SPECS)
    assert set(WALL_CLOCK_FIELDS) == {"wall_time", "plan_latency_ms"}


@pytest.mark.physics
def test_the_schema_is_the_declarations(real_summaries: list[dict]) -> None:
    assert set(REQUIRED) | set(OPTIONAL) == set(SPECS) and not set(REQUIRED) & set(OPTIONAL)
    line = real_summaries[0]
    for name, spec in SPECS.items():
        with_null = check_summary(line | {name: None})
        assert (with_null is None) == spec.nullable, (name, with_null)
        if isinstance(spec.value, Number):
            assert check_summary(line | {name: math.nan}) == f"{name}: nan is not finite"
        without = check_summary({k: v for k, v in line.items() if k != name})
        assert (without is None) == (not spec.required), (name, without)
    # a line of the first studies: only the keys of then, kinematic contacts null
    old = {k: v for k, v in line.items() if k in REQUIRED} | {"collisions": None}
    assert check_summary(old) is None
    assert check_summary(line | {"visitor_tracking_m": {"mean": 0.1}}) == (
        "visitor_tracking_m: missing 'p90'")
    assert check_summary(line | {"path_length": {"visitor": -1.0, "robot": 0.0}}) == (
        "path_length: visitor: -1.0 is not in [0, inf]")


def test_report_columns_are_declared_fields_labelled_with_their_units() -> None:
    for table in Table:
        for key, label in report_columns(table).items():
            name, _, part = key.partition(".")
            spec = SPECS[name]
            assert not part or part in {p.key for p in spec.parts}, key
            assert label.endswith(f" [{spec.unit}]") == bool(spec.unit), (key, label)
            assert "{" not in label, label  # configuration defaults filled in
    assert report_columns(Table.SOCIAL)["social_space_ratio"] == "social-space ratio (d < 3.6 m)"


@pytest.mark.physics
def test_the_report_reads_typed_records_and_uses_the_declared_labels(
        real_summaries: list[dict], tmp_path: Path) -> None:
    kinematic = [s for s in real_summaries if s["kinematic"] and s["scene"] == "scene1"]
    (tmp_path / TRIALS_FILE).write_text("".join(json.dumps(s) + "\n" for s in kinematic))
    assert cli.main(["report", str(tmp_path)]) == 0
    md = (tmp_path / "tables.md").read_text()
    for label in (*SOCIAL_METRICS.values(), *CONTACT_METRICS.values(), *COST_METRICS.values()):
        assert f" {label} |" in md, label
    record = TrialRecord.from_summary(kinematic[0])
    assert record.value("robot_jerk.max") == kinematic[0]["robot_jerk"]["max"]
    assert record.value("success") == float(kinematic[0]["success"])
    with pytest.raises(dataclasses.FrozenInstanceError):
        record.seed = 3  # type: ignore[misc]


def _diverging_plant(make_plant: typing.Callable) -> typing.Callable:
    """make_plant whose MuJoCo state is NaN before the first control period."""
    def make(scene: Scene, config: typing.Any, *, kinematic: bool) -> typing.Any:
        plant = make_plant(scene, config, kinematic=kinematic)
        plant.data.qvel[:] = np.nan
        return plant
    return make


@pytest.mark.filterwarnings("ignore:invalid value encountered in cast")
@pytest.mark.physics
def test_a_trial_that_diverges_in_its_first_control_period_writes_valid_json(
        scene1: Scene, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(loop, "make_plant", _diverging_plant(loop.make_plant))
    result = run_trial(_short(scene1), "mcts", 0)
    s = result.summary
    assert len(result.trajectory.t) == 0, "it stopped before its first sample"
    assert not s.valid and "physics diverged" in s.invalid_reason
    d = _strict(s.to_json())
    assert d["min_distance"] is None and d["mean_distance"] is None
    assert d["duration"] == 0.0 and d["success"] is False and d["arrival_time"] is None
    assert check_summary(d) is None
    assert "INVALID" in s.one_line() and "min_dist=-" in s.one_line()
    with pytest.raises(ValueError, match="JSON compliant"):
        dataclasses.replace(s, duration=math.nan).to_json()


class InlineExecutor:
    """Runs each task in this process when submitted (so that the test's patches apply)."""

    slots = 1

    def submit(self, task: typing.Any) -> Future:
        fut: Future = Future()
        try:
            fut.set_result(run_task(task))
        except Exception as e:
            fut.set_exception(e)
        return fut

    def wait(self, pending: typing.Iterable[Future], timeout: float) -> set[Future]:
        return {f for f in pending if f.done()}

    def is_crash(self, error: BaseException) -> bool:
        return False

    def stop(self) -> None:
        pass

    def close(self) -> None:
        pass


@pytest.mark.filterwarnings("ignore:invalid value encountered in cast")
@pytest.mark.processes
def test_a_study_whose_trials_diverge_at_once_records_them_and_finishes(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture) -> None:
    """Before, the NaN distance of such a trial failed the study's own schema: exit 1, 0
    trials recorded (issue: `experiment --set world.timestep=10`)."""
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(loop, "make_plant", _diverging_plant(loop.make_plant))
    monkeypatch.setattr(runner, "make_executor", lambda *args: InlineExecutor())
    out = tmp_path / "s"
    argv = ["experiment", "--scenes", "scene1", "--planners", "apf,mcts", "--trials", "2",
            "--workers", "1", "--out", str(out), "--no-progress"]
    assert cli.main(argv) == 0
    rows = read_trials(out / TRIALS_FILE)
    assert len(rows) == 4 and all(r["valid"] is False for r in rows)
    assert all(r["min_distance"] is None for r in rows)
    md = (out / "tables.md").read_text()
    assert "## Invalid trials (4, excluded from the tables)" in md
    assert "(0 valid trials; 4 invalid trials excluded)" in md
    assert cli.main(argv) == 0, "resuming into the file is accepted (its lines pass the schema)"
    assert len(read_trials(out / TRIALS_FILE)) == 4
    capsys.readouterr()
