"""`guide-sim calibrate DIR`: rank the cells of a calibration study of the independent visitor
against the paper's real-world APF rows (guide_sim.study.calibration; docs/visitors.md);
`guide-sim calibrate --fit DIR`: fit the follower population end to end into DIR
(guide_sim.study.calibration_fit)."""

from __future__ import annotations

import argparse
import json
import os
import shlex
import sys
from pathlib import Path

from guide_sim.common.errors import GuideSimError
from guide_sim.study.calibration import calibrate_study, fits_json, fits_markdown
from guide_sim.study.calibration_fit import FitPlan
from guide_sim.study.calibration_inputs import MIN_TRIALS


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("calibrate", help="score a sweep of the independent visitor's "
                       "parameters (APF physics trials) against the paper's real-world APF row")
    p.add_argument("dir", help="a study directory written by guide-sim experiment")
    p.add_argument("--top", type=int, default=None, metavar="N",
                   help="print only the N best configurations")
    p.add_argument("--json", action="store_true", help="print the ranking as JSON")
    p.add_argument("--min-trials", type=int, default=MIN_TRIALS, metavar="N",
                   help="refuse a cell with fewer valid trials in a hall (default %(default)s)")
    p.add_argument("--skip-damaged", action="store_true",
                   help="score what is left of a study with damaged lines (named on stderr)")
    p.add_argument("--allow-other-code", action="store_true",
                   help="score trials another version of guide-sim ran")
    f = p.add_argument_group("fit (--fit: run the trials and fit into DIR)")
    f.add_argument("--fit", action="store_true",
                   help="fit the follower population to the paper's real-world APF row, "
                   "running its trials into DIR (resumes a fit stopped there)")
    f.add_argument("--seeds", type=int, default=FitPlan.seeds, metavar="N",
                   help="paired seeds per point and scene (default %(default)s)")
    f.add_argument("--design", type=int, default=FitPlan.design, metavar="N",
                   help="Sobol points of the design (default %(default)s)")
    f.add_argument("--rounds", type=int, default=FitPlan.rounds, metavar="N",
                   help="rounds of surrogate proposals (default %(default)s)")
    f.add_argument("--batch", type=int, default=FitPlan.batch, metavar="N",
                   help="points per round (default %(default)s)")
    f.add_argument("--check-seeds", type=int, default=FitPlan.check_seeds, metavar="N",
                   help="fresh seeds for the fit's row and the held-out scenes "
                   "(default %(default)s)")
    f.add_argument("--workers", type=int, default=FitPlan.workers, metavar="N",
                   help="worker processes (default %(default)s)")
    f.add_argument("--fit-seed", type=int, default=FitPlan.seed, metavar="N",
                   help="seed of the design and the surrogate's searches (default %(default)s)")
    f.add_argument("--save", metavar="FILE.json", default=None,
                   help="write the fitted values, their provenance and fingerprint there "
                   "(guide_sim/data/follower_fit.json holds the defaults)")
    f.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=main)


def _fit(args: argparse.Namespace) -> int:
    from guide_sim.study.calibration_fit import FIGURE_FILE, FIT_FILE, Fit
    from guide_sim.study.calibration_record import write_record

    plan = FitPlan(seeds=args.seeds, design=args.design, rounds=args.rounds, batch=args.batch,
                   check_seeds=args.check_seeds, workers=args.workers, seed=args.fit_seed)
    if args.save is not None:
        save = Path(args.save)
        parent = save.resolve().parent
        if save.is_dir() or not parent.is_dir() or not os.access(parent, os.W_OK):
            raise GuideSimError(f"--save {args.save}: not a file in a writable directory")
    fit = Fit(args.dir, plan, progress=not args.no_progress,
              log=lambda text: print(f"guide-sim: calibrate: {text}", file=sys.stderr))
    try:
        result = fit.run()
    finally:
        fit.close()
    command = shlex.join(["guide-sim", *sys.argv[1:]])
    if args.save is not None:
        write_record(args.save, result["values"], data=str(args.dir), command=command,
                     result=result)
    print(_fit_text(result))
    print(f"\nwritten: {Path(args.dir) / FIT_FILE}, {Path(args.dir) / FIGURE_FILE}"
          + (f", {args.save}" if args.save else ""))
    return 0


def _fit_text(result: dict) -> str:
    """The fitted values, the fit's row and the folds against the paper, as text."""
    lines = ["fitted: " + " ".join(f"--set {k}={v:g}" for k, v in result["values"].items()),
             f"objective on fresh seeds: {result['objective']:.3f} (predicted "
             f"{result['predicted_objective']:.3f}); {result['trials_run']} trials run in "
             f"{result['wall_time_s'] / 60:.1f} min",
             "| scene | success | ambiguity | t_dp | paper | n |", "|---|---|---|---|---|---|"]
    for scene, r in result["row"].items():
        m, pp = r["mean"], r["paper"]
        lines.append(f"| {scene} | {m['success']:.3f} | {m['ambiguity_ratio']:.3f} | "
                     f"{m['discomfort_personal_ratio']:.3f} | {pp['success']:g} / "
                     f"{pp['ambiguity_ratio']:g} / {pp['discomfort_personal_ratio']:g} | "
                     f"{r['n']} |")
    for f in result["folds"]:
        e = f["error"]
        lines.append(f"left out {f['held_out']}: error success {e['success']:+.3f}, "
                     f"ambiguity {e['ambiguity_ratio']:+.3f}, t_dp "
                     f"{e['discomfort_personal_ratio']:+.3f}")
    return "\n".join(lines)


def main(args: argparse.Namespace) -> int:
    if args.fit:
        return _fit(args)
    if args.top is not None and args.top < 1:
        raise GuideSimError(f"--top: expected a positive count, got {args.top}")
    if not 1 <= args.min_trials <= 100_000:
        raise GuideSimError(f"--min-trials: expected a count in [1, 100,000], got "
                            f"{args.min_trials}")
    fits, notes = calibrate_study(args.dir, min_trials=args.min_trials,
                                  skip_damaged=args.skip_damaged,
                                  allow_other_code=args.allow_other_code)
    for note in notes:
        print(f"guide-sim: calibrate: {note}", file=sys.stderr)
    if args.json:
        print(json.dumps(fits_json(fits[:args.top] if args.top else fits), indent=2,
                         sort_keys=True, allow_nan=False))
        return 0
    print(fits_markdown(fits, args.top))
    best = fits[0]
    verdict = "within tolerance in every scene" if best.within else "outside tolerance"
    print(f"\nbest: score {best.score:.2f} ({verdict}): {best.set_flags() or '(one cell)'}")
    return 0


if __name__ == "__main__":  # python -m guide_sim.cli.calibrate ARGS is guide-sim calibrate ARGS
    from guide_sim.cli import run_as_script

    run_as_script("calibrate")
