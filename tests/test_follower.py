"""The independent visitor's parts against the behaviour the literature describes: speed
matching towards a gap (Rio et al. 2014, Jelic et al. 2012), the population it is drawn from
(Weidmann 1993), the pull of boards with dwell times (Serrell 1997, Smith & Smith 2001), and
the calibration's scoring against the paper's real-world APF rows."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from guide_sim import cli
from guide_sim.config.trial_config import DEFAULT_CONFIG, TrialConfig
from guide_sim.study.calibration import TOLERANCE, calibrate, score_rows
from guide_sim.study.paper_results import PAPER_REAL_WORLD
from guide_sim.study.records import TrialRecord, read_study
from guide_sim.trial.loop import run_trial
from guide_sim.visitors.exhibits import ExhibitAttraction
from guide_sim.visitors.following import Pursuit
from guide_sim.visitors.params import ExhibitParams, FollowerParams
from guide_sim.visitors.population import dwell_time, sample_individual
from planner.params import field_range

STOP = 0.45 + 0.35 + 0.25  # personal distance plus both body radii


def _pursuit(**kw) -> Pursuit:
    args = dict(delay=0.75, gap=3.0, free_speed=1.34, stop_distance=STOP, speed_gain=1.0,
                relaxation=0.5, max_speed=2.0)
    return Pursuit(**(args | kw))


def _follow_on_a_line(p: Pursuit, leader_speed, seconds: float, dt: float = 0.02,
                      gap0: float = 2.0) -> tuple[np.ndarray, np.ndarray]:
    """A leader walking along +x at ``leader_speed(t)``; the follower walks the pursuit's
    command. Returns (times, (speed, spacing) per step)."""
    leader, follower = np.array([gap0, 0.0]), np.array([0.0, 0.0])
    out = []
    for k in range(round(seconds / dt)):
        t = k * dt
        p.see(t, leader)
        target, speed = p.command(t, follower, dt)
        d = target - follower
        follower = follower + speed * dt * d / max(float(np.linalg.norm(d)), 1e-9)
        leader = leader + np.array([leader_speed(t) * dt, 0.0])
        out.append((speed, float(leader[0] - follower[0])))
    return np.arange(len(out)) * dt, np.array(out)


def test_speed_matching_settles_at_the_leaders_speed_at_the_spacing_it_allows():
    p = _pursuit()
    _, run = _follow_on_a_line(p, lambda t: 0.8, 30.0)
    speed, spacing = run[-1]
    assert speed == pytest.approx(0.8, abs=0.02)
    # V(d) = v_free (d - d_stop) / (gap - d_stop) equals the leader's speed there.
    assert spacing == pytest.approx(STOP + (3.0 - STOP) * 0.8 / 1.34, abs=0.05)


def test_a_faster_leader_is_matched_at_a_larger_spacing_and_a_stopped_one_ends_at_the_stop():
    slow, fast = _pursuit(), _pursuit()
    _, a = _follow_on_a_line(slow, lambda t: 0.6, 30.0)
    _, b = _follow_on_a_line(fast, lambda t: 1.1, 30.0)
    assert b[-1, 0] == pytest.approx(1.1, abs=0.02) and b[-1, 1] > a[-1, 1] + 0.5
    stopper = _pursuit()
    _, c = _follow_on_a_line(stopper, lambda t: 1.0 if t < 10 else 0.0, 40.0)
    # It stops near its personal distance; reacting a delay late, it overshoots a little
    # (the delay's instability, Fehrenbach et al. 2015; the walker's HL keeps the margin).
    assert c[-1, 0] < 0.02 and STOP - 0.25 < c[-1, 1] <= STOP + 0.01


def test_the_follower_reacts_to_a_change_of_the_leaders_speed_after_its_delay():
    for delay in (0.5, 1.0):
        p = _pursuit(delay=delay, gap=3.0)
        times, run = _follow_on_a_line(p, lambda t: 0.8 if t < 20.0 else 0.4, 30.0)
        settled = run[times < 20.0][-1, 0]
        after = (times >= 20.0) & (np.abs(run[:, 0] - settled) > 0.001)
        lag = times[after][0] - 20.0
        assert delay <= lag <= delay + 0.1, (delay, lag)  # nothing before its delay


def test_the_sampled_population_is_seeded_and_inside_the_cited_ranges():
    follower = FollowerParams(side_offset=0.6, side_offset_sd=0.5)
    exhibits = ExhibitParams()
    draws = [sample_individual(follower, exhibits, seed) for seed in range(2000)]
    assert sample_individual(follower, exhibits, 7) == draws[7]
    assert draws[7] != draws[8]
    for name, record in (("free_speed", follower), ("gap", follower), ("delay", follower),
                         ("side_offset", follower), ("attention", exhibits)):
        rng = field_range(record, name)
        values = np.array([abs(getattr(d, name)) for d in draws])
        assert values.min() >= rng.low and values.max() <= rng.high, name
    speeds = np.array([d.free_speed for d in draws])
    # Weidmann's 1.34 +- 0.26 m/s, kept within 2 sd (symmetric, so the mean stays).
    assert speeds.mean() == pytest.approx(1.34, abs=0.02)
    assert speeds.std() == pytest.approx(0.26 * 0.88, abs=0.02)  # a +-2 sd truncated normal
    sides = np.sign([d.side_offset for d in draws])
    assert abs(sides.mean()) < 0.1, "left and right with equal chance"


def test_a_mean_or_a_set_value_outside_the_cited_range_is_refused_in_one_line(capsys):
    with pytest.raises(Exception, match=r"gap=3.5: accepted: a number in \[1.1, 3\] m"):
        TrialConfig().with_overrides(["visitor.follower.gap=3.5"])
    assert cli.main(["run", "scene1", "--kinematic", "--set",
                     "visitor.follower.delay=0.2"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "visitor.follower.delay" in err[0] and "[0.5, 1] s" in err[0]
    assert cli.main(["run", "scene1", "--kinematic", "--set",
                     "visitor.exhibits.attention=0.8"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "visitor.exhibits.attention" in err[0] and "[0, 0.5]" in err[0]


def test_dwell_times_have_the_median_of_smith_and_smith(scene1):
    rng = np.random.default_rng(3)
    t = np.array([dwell_time(rng, ExhibitParams()) for _ in range(4000)])
    assert np.median(t) == pytest.approx(17.0, rel=0.05)
    assert t.mean() == pytest.approx(27.2, rel=0.1) and t.max() <= 120.0


def _walk_past_board_a(attraction: ExhibitAttraction, start: np.ndarray, seconds: float):
    """A visitor walking east at 1 m/s along y = 9 in scene1 (board A's view point at
    (3, 10.8)) that goes to the board that holds it; its timeline of (t, board, dwelling)."""
    xy, out = start.copy(), []
    for t in range(int(seconds)):
        board = attraction.update(float(t), xy)
        out.append((t, board, attraction.dwelling))
        if board is None:
            xy = xy + [1.0, 0.0]
        elif not attraction.dwelling:
            d = attraction.target_xy - xy
            xy = xy + d * min(1.0, 1.0 / max(float(np.linalg.norm(d)), 1e-9))
    return out


def test_a_board_passed_draws_an_attentive_visitor_who_dwells_then_walks_on(scene1):
    params = ExhibitParams(notice_distance=3.0)
    rng = np.random.default_rng(0)
    drawn = ExhibitAttraction(scene1, params, 1.0, rng)
    line = _walk_past_board_a(drawn, np.array([0.5, 9.0]), 80)
    held = [(t, d) for t, b, d in line if b == 0]
    assert held and not held[0][1], "drawn to A, it first walks there"
    dwell = [t for t, d in held if d]
    assert len(dwell) >= 5, "it stands at the board for its dwell time"
    assert line[-1][1] is None and 0 in drawn.visited, "then it walks on, A visited"
    assert 0 not in {b for t, b, d in line if t > dwell[-1] + 1}, "never drawn by A again"
    idle = ExhibitAttraction(scene1, params, 0.0, np.random.default_rng(0))
    assert all(b is None for _, b, _ in _walk_past_board_a(idle, np.array([0.5, 9.0]), 20))
    assert 0 in idle.considered, "passed, and not drawn"


def test_a_board_behind_a_partition_is_not_passed(scene1):
    # scene1's partition (x = 11.85-12.15, y = 8.4-10.8, 2 m high) hides B from its east.
    attraction = ExhibitAttraction(scene1, ExhibitParams(notice_distance=5.0), 1.0,
                                   np.random.default_rng(0))
    assert 1 not in attraction.passed(np.array([12.9, 10.2]))
    assert 1 in attraction.passed(np.array([9.0, 8.0]))


def _record(template: dict, *, planner="apf", visitor="sfm", kinematic=False, scene="scene1",
            seed=0, side=0.0, success=True, ambiguity=0.0, t_dp=0.0) -> TrialRecord:
    d = json.loads(json.dumps(template))
    d["config"]["visitor"]["follower"]["side_offset"] = side
    d.update(planner=planner, visitor=visitor, kinematic=kinematic, scene=scene, seed=seed,
             success=success, ambiguity_ratio=ambiguity, discomfort_personal_ratio=t_dp,
             social_space_ratio=1.0, config_digest=f"cell{side:g}")
    return TrialRecord.from_summary(d)


@pytest.fixture(scope="module")
def template(scene1) -> dict:
    return run_trial(scene1, "apf", 0, kinematic=True).summary.to_dict()


def test_the_calibration_ranks_the_cell_that_matches_the_papers_apf_rows_first(template):
    paper = {m: PAPER_REAL_WORLD[m]["apf"] for m in TOLERANCE}
    rows = []
    for side, off in ((0.4, 0.0), (0.8, 0.05)):  # the first cell matches the paper exactly
        for scene in ("scene1", "scene2", "scene3"):
            n = 25
            wins = round(paper["success"][scene] * n)
            for seed in range(n):
                rows.append(_record(template, scene=scene, seed=seed, side=side,
                                    success=seed < wins,
                                    ambiguity=paper["ambiguity_ratio"][scene] + off,
                                    t_dp=paper["discomfort_personal_ratio"][scene] + off))
    fits = score_rows(rows)
    assert [f.values for f in fits] == [{"visitor.follower.side_offset": 0.4},
                                        {"visitor.follower.side_offset": 0.8}]
    best, worse = fits
    assert best.score < 0.05 and best.within
    # ambiguity 0.05 / 0.03 and t_dp 0.05 / 0.08 off in every scene; success as good
    expected = math.sqrt(((0.05 / 0.03) ** 2 + (0.05 / 0.08) ** 2 + (best.scenes[1].error(
        "success")) ** 2) * 3 / 9)
    assert worse.score == pytest.approx(expected, rel=1e-6) and not worse.within
    assert best.set_flags() == "--set visitor.follower.side_offset=0.4"


def test_the_calibration_reads_only_apf_physics_trials_of_the_independent_visitor(
        template, tmp_path, capsys):
    rows = [_record(template, side=0.4, ambiguity=0.027, t_dp=0.25),
            _record(template, side=0.8, ambiguity=0.5, t_dp=0.9),
            # never fitted: MCTS rows, other visitors, kinematic trials
            _record(template, planner="mcts", side=0.8, ambiguity=0.027, t_dp=0.25, seed=1),
            _record(template, visitor="model", side=0.8, ambiguity=0.027, t_dp=0.25, seed=2),
            _record(template, kinematic=True, side=0.8, ambiguity=0.027, t_dp=0.25, seed=3)]
    lines = []
    for r in rows:
        d = json.loads(json.dumps(template))
        d.update(planner=r.planner, visitor=r.visitor, kinematic=r.kinematic, seed=r.seed,
                 ambiguity_ratio=r.value("ambiguity_ratio"),
                 discomfort_personal_ratio=r.value("discomfort_personal_ratio"),
                 social_space_ratio=1.0, config_digest=r.config_digest)
        d["config"]["visitor"]["follower"]["side_offset"] = r.config[
            "visitor.follower.side_offset"]
        lines.append(json.dumps(d, sort_keys=True))
    (tmp_path / "trials.jsonl").write_text("\n".join(lines) + "\n")
    fits = calibrate(tmp_path, min_trials=1)
    assert not read_study(tmp_path).skipped
    assert [f.values["visitor.follower.side_offset"] for f in fits] == [0.4, 0.8]
    assert all(s.n == 1 for f in fits for s in f.scenes)
    assert cli.main(["calibrate", str(tmp_path), "--top", "1", "--min-trials", "1"]) == 0
    out = capsys.readouterr().out
    assert "paper, real world, APF" in out and "--set visitor.follower.side_offset=0.4" in out
    empty = tmp_path / "empty"
    empty.mkdir()
    (empty / "trials.jsonl").write_text(lines[2] + "\n")
    assert cli.main(["calibrate", str(empty)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no physics apf trials" in err[0] and "mcts with the sfm" in err[0]


def test_the_config_records_the_population_not_an_individual():
    d = DEFAULT_CONFIG.to_dict()["visitor"]
    assert set(d) == {"personal_distance", "mismatched_legibility_scale", "follower",
                      "exhibits"}
    assert dataclasses.asdict(FollowerParams()) == d["follower"]


# --- hostile calibration studies: calibrate checks what it is given ---------------------------


def _study_lines(template: dict, *, seeds: int = 10, scenes=("scene1",), sides=(0.4, 0.8),
                 **changes) -> list[dict]:
    """A calibration study's lines: physics APF trials of the sfm visitor, one cell per side
    offset, ``seeds`` seeds per cell and scene (the scene's shipped content)."""
    from guide_sim.study.calibration_inputs import paper_halls

    hashes = {v: k for k, v in paper_halls().items()}
    out = []
    for side in sides:
        for scene in scenes:
            for seed in range(seeds):
                d = json.loads(json.dumps(template))
                d["config"]["visitor"]["follower"]["side_offset"] = side
                d.update({"planner": "apf", "visitor": "sfm", "kinematic": False,
                          "scene": scene, "seed": seed, "scene_hash": hashes[scene],
                          "config_digest": f"cell{side:g}", "ambiguity_ratio": 0.03,
                          "discomfort_personal_ratio": 0.2, "social_space_ratio": 1.0}
                         | changes)
                out.append(d)
    return out


def _write(tmp_path, lines: list, raw: bytes = b"") -> str:
    text = "".join(json.dumps(d, sort_keys=True) + "\n" for d in lines)
    (tmp_path / "trials.jsonl").write_bytes(text.encode() + raw)
    return str(tmp_path)


def _refused(capsys, *argv: str) -> str:
    assert cli.main(["calibrate", *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    return err[0]


@pytest.mark.hostile
def test_calibrate_scores_a_whole_study_of_the_papers_halls(template, tmp_path, capsys):
    d = _write(tmp_path, _study_lines(template, scenes=("scene1", "scene2")))
    assert cli.main(["calibrate", d, "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert [sorted(f["scenes"]) for f in out] == [["scene1", "scene2"]] * 2
    assert all(s["n"] == 10 for f in out for s in f["scenes"].values())


@pytest.mark.hostile
@pytest.mark.parametrize(("raw", "reason"), [
    (b"\xff\xfe{\"scene\": 1}\n", "is not UTF-8 text"),
    (b"{" + b" " * (2 << 20) + b"}\n", "longer than 1,048,576 bytes"),
    (b"\0" * (3 << 20), "longer than 1,048,576 bytes"),   # a sparse file's zeros
    (b"{\"scene\": \"scene1\"}\n", "missing"),
    (b"not json\n", "not JSON"),
    (b"{\"scene\": \"scene1\", \"planner\"", "truncated"),
])
def test_calibrate_refuses_a_damaged_study_naming_the_file_and_each_line(
        template, tmp_path, capsys, raw, reason):
    d = _write(tmp_path, _study_lines(template), raw)
    err = _refused(capsys, d)
    assert f"{tmp_path / 'trials.jsonl'}:" in err and "line" in err and reason in err
    assert "--skip-damaged" in err
    # --skip-damaged scores what is left and names what it skipped on stderr
    assert cli.main(["calibrate", d, "--skip-damaged"]) == 0
    captured = capsys.readouterr()
    assert "skipped 1 damaged lines" in captured.err and reason in captured.err
    assert "best: score" in captured.out


@pytest.mark.hostile
@pytest.mark.parametrize("json_out", [False, True])
def test_calibrate_says_every_line_is_damaged_not_that_no_trials_ran(template, tmp_path,
                                                                    capsys, json_out):
    lines = _study_lines(template)
    for x in lines:
        x["discomfort_personal_ratio"] = None
    err = _refused(capsys, _write(tmp_path, lines), *(["--json"] if json_out else []))
    assert "20 of its 20 lines are damaged" in err and "lines 1-20" in err
    assert "discomfort_personal_ratio: expected a number, got None" in err


@pytest.mark.hostile
def test_calibrate_refuses_conflicting_duplicates_and_counts_identical_ones_once(
        template, tmp_path, capsys):
    lines = _study_lines(template)
    conflicting = dict(lines[3], ambiguity_ratio=0.5)
    err = _refused(capsys, _write(tmp_path, [*lines, conflicting]))
    assert "lines 4 and 21" in err and "different results" in err
    same = dict(lines[3], wall_time=123.0)  # only a wall-clock field differs
    assert cli.main(["calibrate", _write(tmp_path, [*lines, same])]) == 0
    assert "1 identical duplicate lines counted once" in capsys.readouterr().err


@pytest.mark.hostile
def test_calibrate_knows_the_papers_halls_by_their_content_not_their_name(template, tmp_path,
                                                                         capsys):
    lines = _study_lines(template)
    for x in lines[:5]:
        x["scene_hash"] = "0123456789abcdef"  # a hall that calls itself scene1
    err = _refused(capsys, _write(tmp_path, lines))
    assert "not the paper's scene1" in err and "0123456789abcdef" in err
    # scene2's content under another name is scored as scene2
    lines = _study_lines(template, scenes=("scene2",))
    for x in lines:
        x["scene"] = "my_copy"
    assert cli.main(["calibrate", _write(tmp_path, lines), "--json"]) == 0
    assert list(json.loads(capsys.readouterr().out)[0]["scenes"]) == ["scene2"]
    # halls that are not the paper's: set aside with a note, refused when nothing is left
    lines = _study_lines(template)
    for x in lines:
        x.update(scene="hall7", scene_hash="fedcba9876543210")
    assert "none of its halls is one of the paper's (hall7 (20)" in _refused(
        capsys, _write(tmp_path, lines))


@pytest.mark.hostile
def test_calibrate_refuses_too_few_trials_per_cell(template, tmp_path, capsys):
    d = _write(tmp_path, _study_lines(template, seeds=9))
    err = _refused(capsys, d)
    assert "has 9 valid trials in scene1, fewer than the minimum of 10" in err
    assert "visitor.follower.side_offset=0.4" in err
    assert cli.main(["calibrate", d, "--min-trials", "9"]) == 0
    capsys.readouterr()
    assert "--min-trials" in _refused(capsys, d, "--min-trials", "0")
    # a cell that never ran a hall the others ran (an interrupted study)
    lines = _study_lines(template, scenes=("scene1", "scene2"))
    lines = [x for x in lines if not (x["scene"] == "scene2" and x["config_digest"] == "cell0.8")]
    assert "has 0 valid trials in scene2" in _refused(capsys, _write(tmp_path, lines))


@pytest.mark.hostile
def test_calibrate_says_what_a_study_without_apf_follower_trials_holds(template, tmp_path,
                                                                      capsys):
    err = _refused(capsys, _write(tmp_path, _study_lines(template, visitor="model")))
    assert "no physics apf trials of the independent visitor" in err
    assert "it holds: apf with the model visitor, physics: 20" in err
    err = _refused(capsys, _write(tmp_path, _study_lines(template, kinematic=True)))
    assert "apf with the sfm visitor, kinematic: 20" in err
    err = _refused(capsys, _write(tmp_path, _study_lines(template, valid=False,
                                                         invalid_reason="unstable")))
    assert "are invalid" in err
    empty = tmp_path / "empty"
    empty.mkdir()
    assert "no trials.jsonl" in _refused(capsys, str(empty))


@pytest.mark.hostile
def test_calibrate_refuses_trials_of_other_code(template, tmp_path, capsys):
    d = _write(tmp_path, _study_lines(template, source_hash="0000000000000000"))
    err = _refused(capsys, d)
    assert "came from other code (guide-sim" in err and "--allow-other-code" in err
    assert cli.main(["calibrate", d, "--allow-other-code"]) == 0
    capsys.readouterr()
    lines = _study_lines(template)
    lines[0]["source_hash"] = "0000000000000000"
    assert "came from 2 versions of the code" in _refused(capsys, _write(tmp_path, lines))
