"""docs/configuration.md, generated from the configuration itself: every key with its type,
default, accepted range and meaning (the meaning from the record's docstring)."""

from __future__ import annotations

import ast
import inspect
import itertools
import re
import textwrap
from functools import cache

from guide_sim.config.keys import Leaf, format_value
from guide_sim.config.trial_config import PAIR_CHECKS, config_leaves


@cache
def _field_docs(cls: type) -> dict[str, str]:
    """Field -> description from a dataclass's source: the string under a field, or its entry
    in the class docstring's ``Attributes:`` section (``a, b: text`` names several)."""
    docs: dict[str, str] = {}
    doc = inspect.getdoc(cls) or ""
    if "Attributes:" in doc:
        section = doc.split("Attributes:", 1)[1]
        current: list[str] = []
        for line in section.splitlines():
            m = re.match(r"^    ([A-Za-z_][\w, ]*):\s*(.*)$", line)
            if m:
                current = [n.strip() for n in m.group(1).split(",")]
                for n in current:
                    docs[n] = m.group(2).strip()
            elif line.startswith("        ") and current:
                for n in current:
                    docs[n] += " " + line.strip()
            elif line.strip() and not line.startswith(" "):
                break
    try:
        tree = ast.parse(textwrap.dedent(inspect.getsource(cls)))
    except (OSError, TypeError):
        return docs
    body = tree.body[0].body if tree.body and isinstance(tree.body[0], ast.ClassDef) else []
    for a, b in itertools.pairwise(body):
        if (isinstance(a, ast.AnnAssign) and isinstance(a.target, ast.Name)
                and isinstance(b, ast.Expr) and isinstance(b.value, ast.Constant)
                and isinstance(b.value.value, str)):
            docs[a.target.id] = " ".join(b.value.value.split())
    return docs


def describe(leaf: Leaf) -> str:
    """The field's description from its dataclass's docstring."""
    return _field_docs(leaf.owner).get(leaf.key.rsplit(".", 1)[-1], "")


def configuration_table() -> list[str]:
    """The markdown table of every key: key, type, default, accepted values, meaning."""
    rows = ["| key | type | default | accepted | meaning |", "|---|---|---|---|---|"]
    for leaf in config_leaves().values():
        meaning = describe(leaf).replace("|", "\\|")
        rows.append(f"| `{leaf.key}` | {leaf.type_name} | `{format_value(leaf.default)}` | "
                    f"{leaf.accepted()} | {meaning} |")
    return rows


def configuration_markdown() -> str:
    """The whole of docs/configuration.md."""
    return "\n".join([
        "# Configuration keys",
        "",
        "Every parameter of a trial lives in one frozen configuration (`TrialConfig` in",
        "`guide_sim/config/trial_config.py`), written whole into each trial summary as",
        "`config` and",
        "hashed into `config_digest`. Each key below can be set for one trial with",
        "`guide-sim run SCENE --set KEY=VALUE` (docs/cli.md), swept by `guide-sim experiment",
        "--set KEY=V1,V2,...` (docs/study.md) and given to the Gymnasium environment",
        "(`overrides`, docs/environment.md); `guide-sim experiment --list-keys` prints this",
        "table. Defaults are the paper's values where it gives them (the code's docstrings say",
        "which are ours).",
        "",
        "Every parameter record checks its own values when it is built, wherever the values",
        "come from: a value outside the `accepted` column is refused (one line naming the key,",
        "the value and what is accepted; exit 2, nothing run), and so is an unknown key (with",
        "the closest keys). Numbers are finite; `int` keys take integers",
        "(`planner.iterations=30`), `bool` keys `true` or `false`, `tuple of floats` keys a",
        "bracketed list as long as the default (`prediction.motion.speeds=[0,0.8,1.6]`);",
        "behavior names and the optional robot model file (`--robot`) are not set this way.",
        "Values that only fit together are checked together as well:",
        "",
        "- `world.timestep` is below `execution.control_dt`, which is a whole number of physics",
        "  steps, and `prediction.motion.t_per_step` is a whole number of control periods;",
        "- `metrics.d_intimate` < `metrics.d_personal` < `metrics.d_social`;",
        "- `prediction.motion.speeds` holds a speed above 0;",
        "- `apf.follow_distance` < `apf.stop_distance`;",
        "- `visitor.exhibits.dwell_median` <= `visitor.exhibits.dwell_max`;",
        "- a board panel's lower edge, `world.hall.board_center_z` -",
        "  `world.hall.board_height` / 2, is above the floor;",
        *[f"- {c.rule}{';' if i < len(PAIR_CHECKS) - 1 else '.'}"
          for i, c in enumerate(PAIR_CHECKS)],
        "",
        "A refusal names both keys (`--set visitor.follower.influence_range=1.5`:",
        "`visitor.follower.gap=...: accepted: below 1.5 m: ... (with",
        "visitor.follower.influence_range = 1.5)`). A sweep over a key that none of the",
        "study's guides and visitors reads is refused (`guide-sim experiment`), and `run`",
        "warns of such a key (guide_sim/config/readers.py says which parts read which keys).",
        "",
        "This file is generated from the code: after adding or changing a parameter, run",
        "`guide-sim experiment --list-keys --markdown > docs/configuration.md`",
        "(`make docs` does it too; the test suite fails while this page differs from its output).",
        "",
        *configuration_table(),
        "",
    ])
