"""`guide-sim predict SCENE`: the human motion prediction model alone."""

from __future__ import annotations

import argparse
import json

import numpy as np

from guide_sim.analysis.prediction_query import MAX_SAMPLES, MAX_STEPS, PredictQuery, run_predict
from guide_sim.cli.arguments import coordinate, int_in, seed
from guide_sim.common.errors import GuideSimError
from guide_sim.common.files import check_outputs
from guide_sim.scene import load_scene, resolve_scene_path

PLOT_SUFFIX = ".png"
"""--plot writes a PNG (guide_sim.plots.hall.save_figure); another extension is refused."""


def _xy(parser: argparse.ArgumentParser, flag: str) -> None:
    parser.add_argument(flag, nargs=2, type=coordinate, metavar=("X", "Y"), default=None)


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("predict", help="the human motion prediction model alone")
    p.add_argument("scene")
    _xy(p, "--human")
    _xy(p, "--previous")
    _xy(p, "--robot")
    p.add_argument("--behavior", default="leading", help="none, leading or pointing")
    p.add_argument("--steps", type=int_in(1, MAX_STEPS), default=1)
    p.add_argument("--samples", type=int_in(1, MAX_SAMPLES), default=None, help="K (default 64)")
    p.add_argument("--seed", type=seed, default=0)
    p.add_argument("--json", action="store_true")
    p.add_argument("--plot", default=None, metavar="F.png")
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    check_outputs({"--plot": args.plot}, inputs={"SCENE": str(resolve_scene_path(args.scene))})
    if args.plot and not args.plot.lower().endswith(PLOT_SUFFIX):
        raise GuideSimError(f"{args.plot}: --plot: writes a PNG image; the name must end in "
                            f"{PLOT_SUFFIX}")
    scene = load_scene(args.scene)
    q = PredictQuery(
        human=tuple(args.human) if args.human else None,
        previous=tuple(args.previous) if args.previous else None,
        robot=tuple(args.robot) if args.robot else None,
        behavior=args.behavior, steps=args.steps, samples=args.samples, seed=args.seed,
    )
    record, predictions = run_predict(scene, q)
    if args.plot:
        from guide_sim.plots.prediction import plot_prediction

        plot_prediction(
            args.plot, scene, human_xy=record["human"], robot_xy=record["robot"],
            behavior=args.behavior,
            steps=[(p.next_xy, p.next_probabilities) for p in predictions],
            samples_xy=np.array([record["human"]] + record["path"]),
            goal_probabilities=record["goal_probabilities"],
        )
    if args.json:
        print(json.dumps(record, allow_nan=False))
    else:
        probs = " ".join(f"{k}={v:.3f}" for k, v in record["goal_probabilities"].items())
        mx, my = record["next_position"]["mean"]
        print(f"p(goal): {probs}  next position mean: ({mx:.2f}, {my:.2f})")
    return 0


if __name__ == "__main__":  # python -m guide_sim.cli.predict ARGS is guide-sim predict ARGS
    from guide_sim.cli import run_as_script

    run_as_script("predict")
