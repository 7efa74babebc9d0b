"""`guide-sim gesture SCENE --target BOARD|X Y Z`: point at a target in physics."""

from __future__ import annotations

import argparse
import contextlib
import json

from guide_sim.cli.arguments import coordinate
from guide_sim.cli.inputs import command_inputs
from guide_sim.cli.run import add_video_options, video_outputs
from guide_sim.common.errors import GuideSimError
from guide_sim.common.files import check_outputs
from guide_sim.scene import load_scene
from guide_sim.sim.gesture_trial import GestureRunner, resolve_target
from guide_sim.sim.robot_file import check_robot_file
from guide_sim.sim.world import DEFAULT_PARAMS, WorldParams

GESTURE_HOLD = 1.0
"""A gesture video ends with its last frame held this long [s]: the settled pose to look at."""


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("gesture", help="point at a board or a point in physics")
    p.add_argument("scene")
    p.add_argument("--target", nargs="+", required=True, metavar="BOARD|X Y Z")
    p.add_argument("--json", action="store_true")
    p.add_argument("--record", default=None, metavar="F.rrd")
    p.add_argument("--robot", default=None, metavar="FILE.xml",
                   help="another robot model (docs/robot-model.md)")
    add_video_options(p)
    p.set_defaults(func=main)


def _target(scene_path: str, names: list[str], raw: list[str]) -> str | tuple[float, ...]:
    if len(raw) == 1:
        if raw[0] not in names:
            raise GuideSimError(f"{scene_path}: --target: unknown board {raw[0]!r} "
                                f"(boards: {', '.join(names)}; or give X Y Z)")
        return raw[0]
    if len(raw) == 3:
        try:
            return tuple(coordinate(v) for v in raw)
        except argparse.ArgumentTypeError as e:
            raise GuideSimError(f"--target: X Y Z: {e}") from None
    raise GuideSimError(f"--target: expected BOARD or X Y Z, got {' '.join(raw)!r}")


def main(args: argparse.Namespace) -> int:
    world = DEFAULT_PARAMS
    if args.robot is not None:
        world = WorldParams(robot_xml=str(check_robot_file(args.robot).resolve()))
    video_out, stills = video_outputs(args)
    check_outputs({"--record": args.record, **video_out},
                  inputs=command_inputs(args.scene, robot=args.robot))
    scene = load_scene(args.scene)
    target = _target(scene.path, [b.name for b in scene.boards], args.target)
    runner = GestureRunner(scene, world=world)
    model = runner.model
    with contextlib.ExitStack() as stack:
        observers = {}
        if args.video or stills:
            from guide_sim.recording.video import open_video

            film = stack.enter_context(open_video(model, args.video, stills))
            film.caption.behavior = "pointing"
            film.caption.title = f"{scene.name} | gesture at {' '.join(args.target)}"
            observers["step_observer"] = film.observe
        if args.record:
            from guide_sim.recording.writer import Recorder

            recorder = stack.enter_context(Recorder(args.record, model, scene))
            observers["observer"] = recorder.log_state
        out = runner.run(resolve_target(scene, target), **observers)
        if args.record and not out["valid"]:
            recorder.log_invalid(out["duration"], out["invalid_reason"])
        if args.video or stills:
            film.hold(GESTURE_HOLD)
    if args.json:
        print(json.dumps(out, allow_nan=False))
    elif not out["valid"]:
        print(f"{out['arm']} arm: INVALID ({out['invalid_reason']})")
    else:
        settle = "not settled" if out["settle_time"] is None else f"{out['settle_time']:.2f} s"
        print(f"{out['arm']} arm: pointing error {out['pointing_error_deg']:.2f} deg, "
              f"settled {settle}, joint-limit margin {out['joint_limit_margin_deg']:.1f} deg")
    return 0


if __name__ == "__main__":  # python -m guide_sim.cli.single_gesture ARGS is guide-sim gesture ARGS
    from guide_sim.cli import run_as_script

    run_as_script("gesture")
