"""`guide-sim gestures SCENE`: a sweep of pointing gestures in physics, with its report."""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import re
from pathlib import Path

from guide_sim.cli.inputs import command_inputs
from guide_sim.common.errors import GuideSimError
from guide_sim.common.files import check_outputs, remove_stale_stages, staged_outputs
from guide_sim.gesture_bench.report import OUTPUTS, REPORT_FILE, stats_dict, write_report
from guide_sim.gesture_bench.sweep import (
    GESTURES_FILE,
    SweepSpec,
    check_sweep,
    parse_distances,
    parse_range,
    read_records,
    run_sweep,
)
from guide_sim.scene import load_scene
from guide_sim.sim.robot_file import check_robot_file, robot_path
from guide_sim.sim.world import DEFAULT_PARAMS, WorldParams

DEFAULT = SweepSpec()


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("gestures", help="a sweep of pointing gestures in physics, with a report")
    p.add_argument("scene", help="a built-in scene name (scene1) or a path to a TOML file")
    p.add_argument("--azimuth", default=str(DEFAULT.azimuth), metavar="A0:A1:STEP",
                   help="degrees from the robot's heading, + to its left (default %(default)s)")
    p.add_argument("--elevation", default=str(DEFAULT.elevation), metavar="E0:E1:STEP",
                   help="degrees above the robot's eye level (default %(default)s)")
    p.add_argument("--distance", default=",".join(f"{d:g}" for d in DEFAULT.distances),
                   metavar="D1,D2,...", help="metres from the robot's eyes (default %(default)s)")
    p.add_argument("--boards", action="store_true", help="also point at the scene's boards")
    p.add_argument("--robot", default=None, metavar="FILE.xml",
                   help="another robot model (docs/robot-model.md)")
    p.add_argument("--out", default="runs/gestures", metavar="DIR")
    p.add_argument("--json", action="store_true", help="print the table as JSON")
    p.add_argument("--no-progress", action="store_true")
    # "-90:90:15" is a value, not an option: Python 3.12's argparse reads any "-<digit>..." as
    # a negative number; 3.11's only plain numbers, so give it 3.12's rule
    p._negative_number_matcher = re.compile(r"^-\.?\d")
    p.set_defaults(func=main)


def check_out_dir(out: str) -> Path:
    """An output directory that exists (writable) or can be created in an existing one."""
    if not str(out).strip():
        raise GuideSimError("--out: empty path")
    p = Path(out)
    if p.exists() and not p.is_dir():
        raise GuideSimError(f"{p}: --out: exists and is not a directory")
    where = p if p.exists() else p.resolve().parent
    if not where.is_dir():
        raise GuideSimError(f"{p}: --out: directory {where} does not exist")
    if not os.access(where, os.W_OK | os.X_OK):
        raise GuideSimError(f"{p}: --out: directory {where} is not writable")
    return p


def main(args: argparse.Namespace) -> int:
    """Validate every argument first; then sweep and write gestures.jsonl, the report and its
    heat maps as one set (all of them or, on any failure, none; a --out directory this run
    created is removed again)."""
    azimuth = parse_range(args.azimuth, "--azimuth", -180.0, 180.0)
    elevation = parse_range(args.elevation, "--elevation", -90.0, 90.0)
    distances = parse_distances(args.distance)
    world = DEFAULT_PARAMS
    if args.robot is not None:
        robot = check_robot_file(args.robot)
        world = WorldParams(robot_xml=str(robot.resolve()))
    out = check_out_dir(args.out)
    scene = load_scene(args.scene)
    spec = SweepSpec(azimuth=azimuth, elevation=elevation, distances=distances,
                     boards=args.boards, world=world)
    n = check_sweep(scene, spec)
    names = (GESTURES_FILE, *OUTPUTS)
    if out.exists():
        check_outputs({f"--out {name}": str(out / name) for name in names},
                      inputs=command_inputs(args.scene, robot=args.robot))
    created = not out.exists()
    try:
        out.mkdir(exist_ok=True)
        remove_stale_stages(out)
        with staged_outputs(out, names) as stage:
            run_sweep(scene, spec, stage, progress=not args.no_progress)
            records = read_records(stage / GESTURES_FILE)  # the report: a recount of the file
            header = {
                "scene": f"{scene.name} ({scene.path})", "robot": str(robot_path(world)),
                "azimuth [deg]": str(azimuth), "elevation [deg]": str(elevation),
                "distances [m]": ", ".join(f"{d:g}" for d in distances),
                "boards": args.boards, "targets": n,
                "gesture duration [s]": spec.gesture.gesture_duration,
                "tolerance [deg]": spec.tolerance_deg,
            }
            rows = write_report(records, stage, header, spec.tolerance_deg)
    except BaseException:
        if created:
            with contextlib.suppress(OSError):
                out.rmdir()  # only if nothing else appeared in it
        raise
    if args.json:
        print(json.dumps({"out": str(out), "targets": n, "groups": stats_dict(rows)}))
        return 0
    for s in rows:
        err = ("-" if s.median_error_deg is None else
               f"median {s.median_error_deg:.2f} deg, worst {s.worst_error_deg:.2f} deg, "
               f"{100 * s.within_tol:.1f}% within {spec.tolerance_deg:g} deg")
        settle = ("-" if s.median_settle_s is None else f"settle {s.median_settle_s:.2f} s")
        invalid = f"{s.invalid} invalid, " if s.invalid else ""
        print(f"{s.group}: {s.targets} targets, {invalid}{s.unreachable} unreachable, {err}, "
              f"{settle}")
    print(f"wrote {out / GESTURES_FILE} and {out / REPORT_FILE}")
    return 0


if __name__ == "__main__":  # python -m guide_sim.cli.gesture_sweep ARGS is guide-sim gestures ARGS
    from guide_sim.cli import run_as_script

    run_as_script("gestures")
