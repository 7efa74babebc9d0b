"""`guide-sim compare`: two studies paired by seed, what moved and by how much."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from guide_sim import cli
from guide_sim.common.errors import GuideSimError
from guide_sim.study.compare import compare_studies, format_markdown

RESULTS = Path(__file__).resolve().parents[1] / "docs" / "results" / "trials.jsonl"


def _rows(scene: str, planner: str, n: int) -> list[dict]:
    out = []
    for line in RESULTS.read_text().splitlines():
        d = json.loads(line)
        if (d["scene"], d["planner"], d["visitor"]) == (scene, planner, "model") \
                and d["seed"] < n:
            out.append(d)
    assert len(out) == n
    return out


def _study(path: Path, rows: list[dict]) -> Path:
    path.mkdir()
    (path / "trials.jsonl").write_text("".join(json.dumps(d) + "\n" for d in rows))
    return path


def test_same_trials_move_nothing(tmp_path):
    rows = _rows("scene1", "apf", 6)
    groups = compare_studies(_study(tmp_path / "a", rows), _study(tmp_path / "b", rows))
    pooled = [g for g in groups if g.scene is None]
    assert [(g.planner, g.n, g.moved) for g in pooled] == [("apf", 6, 0)]
    assert pooled[0].diffs["ambiguity_ratio"] == (0.0, 0.0, 0.0)


def test_a_moved_trial_is_counted_with_its_difference(tmp_path):
    before = _rows("scene2", "mcts", 5)
    after = [dict(d) for d in before]
    after[2] = dict(after[2], ambiguity_ratio=after[2]["ambiguity_ratio"] + 0.5,
                    config_digest="another-version")  # the digest does not unpair trials
    groups = compare_studies(_study(tmp_path / "a", before), _study(tmp_path / "b", after))
    scene = next(g for g in groups if g.scene == "scene2")
    assert (scene.n, scene.moved) == (5, 1)
    mean, low, high = scene.diffs["ambiguity_ratio"]
    assert mean == pytest.approx(0.1) and low >= 0.0 and mean < high <= 0.5
    assert "| model | physics | mcts | scene2 | 5 | 1 |" in format_markdown(groups)


def test_trials_that_do_not_pair_are_refused(tmp_path):
    a = _study(tmp_path / "a", _rows("scene1", "apf", 3))
    b = _study(tmp_path / "b", _rows("scene3", "apf", 3))
    with pytest.raises(GuideSimError, match="no trial of one study pairs up"):
        compare_studies(a, b)


def test_command_line(tmp_path, capsys):
    rows = _rows("scene1", "mcts", 3)
    a, b = _study(tmp_path / "a", rows), _study(tmp_path / "b", rows)
    assert cli.main(["compare", str(a), str(b), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert {(g["scene"], g["pairs"], g["moved"]) for g in out} == {(None, 3, 0),
                                                                  ("scene1", 3, 0)}
    assert cli.main(["compare", str(a), str(tmp_path / "nowhere")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "nowhere" in err and "trials.jsonl" in err
