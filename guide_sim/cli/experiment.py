"""`guide-sim experiment`: the paper's study, scenes x planners x trials, parameter sweeps
(--set), on local processes or a Dask cluster; resumable."""

from __future__ import annotations

import argparse
import sys

from guide_sim.cli.arguments import add_plugin_timeout
from guide_sim.study.runner import ExperimentConfig, run_experiment
from guide_sim.trial.guides import GUIDES, PLUGIN_FORM
from guide_sim.trial.visitors import VISITORS


def _csv(text: str) -> list[str]:
    return [t for t in (x.strip() for x in text.split(",")) if t]


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("experiment", help="the paper's study: scenes x trials x planners")
    p.add_argument("--scenes", default="scene1,scene2,scene3")
    p.add_argument("--planners", default="mcts,apf",
                   help=f"comma-separated: {', '.join(GUIDES)} or plug-ins {PLUGIN_FORM} "
                        "(docs/guides.md)")
    p.add_argument("--trials", type=int, default=50)
    p.add_argument("--workers", type=int, default=None, help="default: number of cores")
    p.add_argument("--visitor", default="model", help=" | ".join(VISITORS))
    p.add_argument("--out", default="runs/study")
    p.add_argument("--kinematic", action="store_true", help="planner-level trials, no physics")
    p.add_argument("--no-progress", action="store_true")
    p.add_argument("--set", action="append", default=[], metavar="KEY=V1,V2,...",
                   help="sweep a configuration key over values (repeat for a grid; "
                        "--list-keys lists the keys)")
    p.add_argument("--executor", default="local", help="local (process pool) or dask")
    p.add_argument("--address", default=None,
                   help="Dask scheduler, e.g. tcp://host:8786 (default: a local cluster)")
    p.add_argument("--allow-mixed", action="store_true",
                   help="add to a directory whose trials came from other code or settings")
    p.add_argument("--list-keys", action="store_true",
                   help="print the configuration keys (type, default, accepted values) and exit")
    p.add_argument("--markdown", action="store_true",
                   help="with --list-keys: print docs/configuration.md")
    add_plugin_timeout(p)
    p.set_defaults(func=main)


def _check_settings_read(args: argparse.Namespace) -> None:
    """Refuse a sweep over a key no trial of the study reads; warn of a single such value.
    Any other problem of the inputs is left to the study's own checks, which name it."""
    from guide_sim.common.errors import GuideSimError
    from guide_sim.config.trial_config import DEFAULT_CONFIG
    from guide_sim.scene import load_scene
    from guide_sim.study.sweep import parse_sets, unread_settings

    if not args.set:
        return
    try:
        factors = parse_sets(args.set)
        scenes = [load_scene(s) for s in _csv(args.scenes)]
    except GuideSimError:
        return
    for warning in unread_settings(factors, DEFAULT_CONFIG, tuple(_csv(args.planners)),
                                   args.visitor, scenes):
        print(f"guide-sim: warning: {warning}", file=sys.stderr)


def main(args: argparse.Namespace) -> int:
    if args.list_keys:
        from guide_sim.config.docs import configuration_markdown
        from guide_sim.config.keys import format_value
        from guide_sim.config.trial_config import config_leaves

        if args.markdown:
            print(configuration_markdown(), end="")
        else:
            for leaf in config_leaves().values():
                print(f"{leaf.key}\t{leaf.type_name}\t{format_value(leaf.default)}\t"
                      f"{leaf.accepted()}")
        return 0
    _check_settings_read(args)
    config = ExperimentConfig(
        scenes=tuple(_csv(args.scenes)), planners=tuple(_csv(args.planners)),
        trials=args.trials, workers=args.workers, visitor=args.visitor, out=args.out,
        kinematic=args.kinematic, progress=not args.no_progress, sets=tuple(args.set),
        executor=args.executor, address=args.address, allow_mixed=args.allow_mixed,
        plugin_timeout=args.plugin_timeout,
    )
    run_experiment(config)
    return 0


if __name__ == "__main__":  # python -m guide_sim.cli.experiment ARGS is guide-sim experiment ARGS
    from guide_sim.cli import run_as_script

    run_as_script("experiment")
