"""`guide-sim run SCENE`: one closed-loop guided trial; prints a one-line summary."""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace

from guide_sim.cli.arguments import add_plugin_timeout, seed
from guide_sim.cli.inputs import command_inputs
from guide_sim.common.errors import GuideSimError
from guide_sim.common.files import atomic_write_text, check_outputs
from guide_sim.config.readers import unread
from guide_sim.config.trial_config import DEFAULT_CONFIG
from guide_sim.plugins.plugin_guide import plugin_time_limit
from guide_sim.scene import load_scene
from guide_sim.sim.robot_file import check_robot_file
from guide_sim.trial.group import group_size, group_starts
from guide_sim.trial.guides import GUIDES, PLUGIN_FORM, check_guide
from guide_sim.trial.loop import run_trial
from guide_sim.trial.visitors import VISITORS, check_visitor
from guide_sim.visitors.bystanders import check_bystanders


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("run", help="one closed-loop guided trial")
    p.add_argument("scene", help="a built-in scene name (scene1) or a path to a TOML file")
    p.add_argument("--planner", default="mcts",
                   help=" | ".join(GUIDES) + f" | a plug-in {PLUGIN_FORM} (docs/guides.md)")
    p.add_argument("--seed", type=seed, default=0)
    p.add_argument("--visitor", default="model", help=" | ".join(VISITORS))
    p.add_argument("--kinematic", action="store_true", help="no physics (planner level)")
    p.add_argument("--record", default=None, metavar="F.rrd")
    p.add_argument("--summary", default=None, metavar="F.json")
    p.add_argument("--robot", default=None, metavar="FILE.xml",
                   help="another robot model (docs/robot-model.md)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="set a configuration key for this trial (repeatable; "
                        "docs/configuration.md lists the keys and their ranges)")
    add_video_options(p)
    add_plugin_timeout(p)
    p.set_defaults(func=main)


def add_video_options(p: argparse.ArgumentParser) -> None:
    """--video F.mp4 and --still T F.png (shared by run and gesture)."""
    p.add_argument("--video", default=None, metavar="F.mp4",
                   help="film the run: 30 frames per simulated second, tracking camera, "
                        "behavior and speech captioned (headless OpenGL: EGL)")
    p.add_argument("--still", nargs=2, action="append", default=[], metavar=("T", "F.png"),
                   help="write the video's frame at simulated time T [s] as a PNG "
                        "(repeatable; the last frame if the run ends earlier)")


def video_outputs(args: argparse.Namespace) -> tuple[dict[str, str | None], dict[float, str]]:
    """The --video/--still outputs (flag -> path, for check_outputs) and the stills
    (time -> path); refuses a non-.mp4 video, a non-.png still, a bad time."""
    from guide_sim.recording.video import check_still, check_video_path

    outputs: dict[str, str | None] = {"--video": args.video}
    if args.video:
        check_video_path(args.video)
    stills: dict[float, str] = {}
    for raw_t, path in args.still:
        try:
            t = float(raw_t)
        except ValueError:
            raise GuideSimError(f"{path}: --still: time must be a number of seconds, "
                                f"got {raw_t!r}") from None
        check_still(t, path)
        if t in stills:
            raise GuideSimError(f"{path}: --still: time {t:g} s given twice")
        stills[t] = path
        outputs[f"--still {raw_t}"] = path
    return outputs, stills


def main(args: argparse.Namespace) -> int:
    """Validate everything first, then run; outputs appear whole or not at all. A plug-in's
    every call is bounded by --plugin-timeout."""
    with plugin_time_limit(args.plugin_timeout):
        return _main(args)


def _main(args: argparse.Namespace) -> int:
    check_guide(args.planner)
    check_visitor(args.visitor)
    video_out, stills = video_outputs(args)
    for flag, path in {"--record": args.record, **video_out}.items():
        if path and args.kinematic:
            raise GuideSimError(f"{path}: {flag.split()[0]}: needs physics (drop --kinematic)")
    config = DEFAULT_CONFIG.with_overrides(args.set)
    if args.robot is not None:
        if args.kinematic:
            raise GuideSimError(f"{args.robot}: --robot: the kinematic plant has no robot "
                                "model (drop --kinematic)")
        robot = str(check_robot_file(args.robot).resolve())
        config = replace(config, world=replace(config.world, robot_xml=robot))
    check_outputs({"--record": args.record, "--summary": args.summary, **video_out},
                  inputs=command_inputs(args.scene, robot=args.robot, planners=[args.planner]))
    scene = load_scene(args.scene, config.halls)
    crowd = check_bystanders(scene, config.bystanders) > 0
    group_starts(scene, config)  # a group that does not fit at the start: before anything
    keys = [t.partition("=")[0].strip() for t in args.set]
    groups = group_size(scene, config) > 1
    for key, why in unread(keys, [args.planner], args.visitor, crowd, groups).items():
        print(f"guide-sim: warning: --set {key}: this trial does not read it ({why})",
              file=sys.stderr)
    if args.record or args.video or stills:
        from guide_sim.recording.trial_log import observed_trial

        result = observed_trial(scene, args.planner, args.seed, record=args.record,
                                video=args.video, stills=stills, visitor=args.visitor,
                                config=config)
    else:
        result = run_trial(scene, args.planner, args.seed, visitor=args.visitor,
                           kinematic=args.kinematic, config=config)
    if args.summary:
        atomic_write_text(args.summary, result.summary.to_json() + "\n")
    print(result.summary.one_line())
    return 0


if __name__ == "__main__":  # python -m guide_sim.cli.run ARGS is guide-sim run ARGS
    from guide_sim.cli import run_as_script

    run_as_script("run")
