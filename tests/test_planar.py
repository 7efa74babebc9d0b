"""The per-tick planar helpers give the fused forms bit for bit on every machine (the
same-seed guarantee of every physics trial rests on it), and numpy's results where numpy's
BLAS fuses too."""

import math
import warnings

import numpy as np
import pytest

from guide_sim.common import planar
from tests import fused

SPECIAL = [0.0, -0.0, 1e-300, -1e-300, 1e-8, 1.0, -1.0, 3.0, 1e150, -1e150, 1e300,
           math.inf, -math.inf, math.nan]


def _same(a: float, b: float) -> bool:
    if math.isnan(a) or math.isnan(b):
        return math.isnan(a) and math.isnan(b)
    return a == b and math.copysign(1.0, a) == math.copysign(1.0, b)


def _pairs(n: int = 60_000) -> np.ndarray:
    rng = np.random.default_rng(7)
    scale = rng.choice([1e-4, 1e-2, 1.0, 20.0, 1e5], size=(n, 1))
    random = rng.normal(size=(n, 4)) * scale
    grid = np.array([[a, b, c, d] for a in SPECIAL for b in SPECIAL
                     for c, d in ((1.0, 0.5), (a, b))])
    return np.vstack([random, grid])


def test_norm_dot_hypot_are_the_fused_forms_bit_for_bit():
    bad = []
    with np.errstate(all="ignore"):
        for ax, ay, bx, by in _pairs():
            u, w = np.array([ax, ay]), np.array([bx, by])
            checks = (("norm", planar.norm(ax, ay), fused.norm(u)),
                      ("dot", planar.dot(ax, ay, bx, by), fused.dot(u, w)),
                      ("hypot", planar.hypot(ax, ay), float(np.hypot(ax, ay))))
            bad += [(name, ax, ay, bx, by) for name, ours, theirs in checks
                    if not _same(ours, theirs)]
    assert not bad, bad[:5]


@pytest.mark.skipif(not fused.blas_fuses(), reason="this machine's BLAS ddot does not fuse")
def test_norm_and_dot_are_numpys_bit_for_bit_where_blas_fuses():
    bad = []
    with np.errstate(all="ignore"):
        for ax, ay, bx, by in _pairs(20_000):
            u, w = np.array([ax, ay]), np.array([bx, by])
            bad += [(ax, ay, bx, by) for ours, theirs in
                    ((planar.norm(ax, ay), float(np.linalg.norm(u))),
                     (planar.dot(ax, ay, bx, by), float(u @ w))) if not _same(ours, theirs)]
    assert not bad, bad[:5]


def test_clip_is_numpys():
    for x in [*SPECIAL, 0.5, 2.0, -2.0]:
        for lo, hi in ((-1.0, 1.0), (0.25, 0.75), (-math.inf, math.inf)):
            assert _same(planar.clip(x, lo, hi), float(np.clip(x, lo, hi))), (x, lo, hi)


def test_cell_index_is_to_cell(scenes):
    layout = scenes["scene1"].layout
    rng = np.random.default_rng(5)
    pts = np.vstack([rng.uniform(-3.0, 20.0, size=(5000, 2)),
                     [[v, w] for v in SPECIAL for w in (0.0, 5.5, -0.3, 2e19, -2e19, 9.3e18)]])
    with np.errstate(invalid="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # numpy's cast of NaN and inf
        cells = layout.to_cell(pts)
    assert [layout.cell_index(x, y) for x, y in pts.tolist()] == cells.tolist()
