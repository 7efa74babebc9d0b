"""The `guide-sim` command: argument parsing and printing; the work lives in the library."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable, Sequence

from guide_sim.errors import GuideSimError


def _xy(parser: argparse.ArgumentParser, flag: str) -> None:
    parser.add_argument(flag, nargs=2, type=float, metavar=("X", "Y"), default=None)


def cmd_predict(args: argparse.Namespace) -> int:
    from guide_sim.predict import PredictQuery, run_predict
    from guide_sim.scene import load_scene

    scene = load_scene(args.scene)
    q = PredictQuery(
        human=tuple(args.human) if args.human else None,
        previous=tuple(args.previous) if args.previous else None,
        robot=tuple(args.robot) if args.robot else None,
        behavior=args.behavior, steps=args.steps, samples=args.samples, seed=args.seed,
    )
    record, predictions = run_predict(scene, q)
    if args.plot:
        from guide_sim.plots import plot_prediction

        _check_writable(args.plot, "--plot")
        import numpy as np

        plot_prediction(
            args.plot, scene, human_xy=record["human"], robot_xy=record["robot"],
            behavior=args.behavior,
            steps=[(p.next_xy, p.next_probabilities) for p in predictions],
            samples_xy=np.array([record["human"]] + record["path"]),
            goal_probabilities=record["goal_probabilities"],
        )
    if args.json:
        print(json.dumps(record))
    else:
        probs = " ".join(f"{k}={v:.3f}" for k, v in record["goal_probabilities"].items())
        mx, my = record["next_position"]["mean"]
        print(f"p(goal): {probs}  next position mean: ({mx:.2f}, {my:.2f})")
    return 0


def _check_writable(path: str, flag: str) -> None:
    """Refuse an output path whose directory does not exist or is not writable."""
    import os
    from pathlib import Path

    parent = Path(path).resolve().parent
    if not parent.is_dir():
        raise GuideSimError(f"{path}: {flag}: directory {parent} does not exist")
    if not os.access(parent, os.W_OK):
        raise GuideSimError(f"{path}: {flag}: directory {parent} is not writable")


def cmd_bench(args: argparse.Namespace) -> int:
    from guide_sim.bench import run

    figures = run(args.only)
    if args.json:
        print(json.dumps(figures))
    else:
        for group, values in figures.items():
            print(f"[{group}]")
            for k, v in values.items():
                print(f"  {k}: {v}")
    return 0


def cmd_run(args: argparse.Namespace) -> int:
    from guide_sim.scene import load_scene
    from guide_sim.trial import run_trial_command

    scene = load_scene(args.scene)
    result = run_trial_command(scene, args.planner, args.seed, visitor=args.visitor,
                               kinematic=args.kinematic, record=args.record,
                               summary_path=args.summary)
    print(result.summary.one_line())
    return 0


def cmd_gesture(args: argparse.Namespace) -> int:
    from guide_sim.gestures import run_gesture
    from guide_sim.scene import load_scene

    scene = load_scene(args.scene)
    target: str | tuple[float, ...]
    if len(args.target) == 1:
        target = args.target[0]
        names = [b.name for b in scene.boards]
        if target not in names:
            raise GuideSimError(f"{scene.path}: --target: unknown board {target!r} "
                                f"(boards: {', '.join(names)}; or give X Y Z)")
    elif len(args.target) == 3:
        try:
            target = tuple(float(v) for v in args.target)
        except ValueError:
            raise GuideSimError(f"--target: expected BOARD or X Y Z, got {args.target}") from None
    else:
        raise GuideSimError(f"--target: expected BOARD or X Y Z, got {args.target}")
    if args.record:
        _check_writable(args.record, "--record")
    out = run_gesture(scene, target, record_path=args.record)
    if args.json:
        print(json.dumps(out))
    else:
        settle = "not settled" if out["settle_time"] is None else f"{out['settle_time']:.2f} s"
        print(f"{out['arm']} arm: pointing error {out['pointing_error_deg']:.2f} deg, "
              f"settled {settle}, joint-limit margin {out['joint_limit_margin_deg']:.1f} deg")
    return 0


def cmd_export_mjcf(args: argparse.Namespace) -> int:
    from guide_sim.scene import load_scene
    from guide_sim.world import export_mjcf

    scene = load_scene(args.scene)
    _check_writable(args.output, "-o")
    print(export_mjcf(scene, args.output))
    return 0


def _csv(text: str) -> list[str]:
    return [t for t in (x.strip() for x in text.split(",")) if t]


def cmd_experiment(args: argparse.Namespace) -> int:
    from guide_sim.experiment import ExperimentConfig, run_experiment

    config = ExperimentConfig(
        scenes=tuple(_csv(args.scenes)), planners=tuple(_csv(args.planners)),
        trials=args.trials, workers=args.workers, visitor=args.visitor, out=args.out,
        kinematic=args.kinematic, progress=not args.no_progress,
    )
    run_experiment(config)
    return 0


def cmd_report(args: argparse.Namespace) -> int:
    from guide_sim.report import write_report

    for path in write_report(args.dir):
        print(path)
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="guide-sim", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("run", help="one closed-loop guided trial")
    p.add_argument("scene")
    p.add_argument("--planner", default="mcts", help="mcts, mcts-leading or apf")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--visitor", default="model", help="model or mismatched")
    p.add_argument("--kinematic", action="store_true", help="no physics (planner level)")
    p.add_argument("--record", default=None, metavar="F.rrd")
    p.add_argument("--summary", default=None, metavar="F.json")
    p.set_defaults(func=cmd_run)

    p = sub.add_parser("gesture", help="point at a board or a point in physics")
    p.add_argument("scene")
    p.add_argument("--target", nargs="+", required=True, metavar="BOARD|X Y Z")
    p.add_argument("--json", action="store_true")
    p.add_argument("--record", default=None, metavar="F.rrd")
    p.set_defaults(func=cmd_gesture)

    p = sub.add_parser("export-mjcf", help="a self-contained MJCF of the scene")
    p.add_argument("scene")
    p.add_argument("-o", "--output", required=True, metavar="FILE.xml")
    p.set_defaults(func=cmd_export_mjcf)

    p = sub.add_parser("predict", help="the human motion prediction model alone")
    p.add_argument("scene")
    _xy(p, "--human")
    _xy(p, "--previous")
    _xy(p, "--robot")
    p.add_argument("--behavior", default="leading", help="none, leading or pointing")
    p.add_argument("--steps", type=int, default=1)
    p.add_argument("--samples", type=int, default=None, help="K (default 64)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--json", action="store_true")
    p.add_argument("--plot", default=None, metavar="F.png")
    p.set_defaults(func=cmd_predict)

    p = sub.add_parser("experiment", help="the paper's study: scenes x trials x planners")
    p.add_argument("--scenes", default="scene1,scene2,scene3")
    p.add_argument("--planners", default="mcts,apf")
    p.add_argument("--trials", type=int, default=50)
    p.add_argument("--workers", type=int, default=None, help="default: number of cores")
    p.add_argument("--visitor", default="model", help="model or mismatched")
    p.add_argument("--out", default="runs/study")
    p.add_argument("--kinematic", action="store_true", help="planner-level trials, no physics")
    p.add_argument("--no-progress", action="store_true")
    p.set_defaults(func=cmd_experiment)

    p = sub.add_parser("report", help="regenerate tables and figures from DIR/trials.jsonl")
    p.add_argument("dir")
    p.set_defaults(func=cmd_report)

    p = sub.add_parser("bench", help="performance figures (DESIGN section 7)")
    p.add_argument("--only", default=None,
                   help="one group: prediction, planner, world, loop, study")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_bench)
    return parser



def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    func: Callable[[argparse.Namespace], int] = args.func
    try:
        return func(args)
    except GuideSimError as e:
        print(f"guide-sim: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("guide-sim: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
