"""`guide-sim halls --seeds A-B --out DIR`: write generated halls as scene files, each with a
preview picture (the `show` map)."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from guide_sim.common.errors import GuideSimError
from guide_sim.common.files import remove_stale_stages, staged_outputs
from guide_sim.config.trial_config import DEFAULT_CONFIG
from guide_sim.scene.names import GENERATED, generated_seeds


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("halls", help="write generated halls (generated:SEED) as scene files "
                                     "with a preview picture of each")
    p.add_argument("--seeds", required=True, metavar="A-B",
                   help="a seed (7) or a range of seeds (0-29, both included)")
    p.add_argument("--out", required=True, metavar="DIR")
    p.add_argument("--no-preview", action="store_true", help="scene files only")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="a halls.* knob (repeatable; docs/configuration.md)")
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    from guide_sim.scene.halls import generate

    config = DEFAULT_CONFIG.with_overrides(args.set)
    seeds = generated_seeds(f"{GENERATED}{args.seeds}", f"--seeds {args.seeds}")
    out = Path(args.out)
    if not str(args.out).strip():
        raise GuideSimError("--out: empty path")
    if out.exists() and not out.is_dir():
        raise GuideSimError(f"{out}: --out: exists and is not a directory")
    t0 = time.perf_counter()
    halls = [generate(seed, config.halls) for seed in seeds]
    seconds = time.perf_counter() - t0
    names = [f"{h.scene.name}.toml" for h in halls]
    if not args.no_preview:
        names += [f"{h.scene.name}.png" for h in halls]
    out.mkdir(parents=True, exist_ok=True)
    remove_stale_stages(out)
    with staged_outputs(out, names) as stage:
        for h in halls:
            (stage / f"{h.scene.name}.toml").write_bytes(h.text.encode())
        if not args.no_preview:
            from guide_sim.plots.scene_map import plot_scene_map

            for h in halls:
                plot_scene_map(stage / f"{h.scene.name}.png", h.scene, config=config)
    redrawn = sum(h.draws > 1 for h in halls)
    print(f"{out}: {len(halls)} halls ({redrawn} drawn again after a refusal), generated in "
          f"{seconds:.2f} s ({seconds / len(halls) * 1e3:.0f} ms per hall)")
    return 0


if __name__ == "__main__":  # python -m guide_sim.cli.halls ARGS is guide-sim halls ARGS
    from guide_sim.cli import run_as_script

    run_as_script("halls")
