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


def _fma_by_fractions(a: float, b: float, c: float) -> float:
    """a * b + c rounded once, through exact rationals (the slow, plain definition)."""
    from fractions import Fraction

    if not (math.isfinite(a) and math.isfinite(b) and math.isfinite(c)):
        return a * b + c
    exact = Fraction(a) * Fraction(b) + Fraction(c)
    if exact == 0:
        return a * b + c
    try:
        return float(exact)
    except OverflowError:
        return math.inf if exact > 0 else -math.inf


def test_the_references_fma_is_the_exactly_rounded_sum():
    rng = np.random.default_rng(13)
    n = 5_000
    finite = rng.normal(size=(n, 3)) * 2.0 ** rng.integers(-1074, 1023, size=(n, 3))
    cancel = rng.normal(size=(n, 3))
    cancel[:, 2] = -cancel[:, 0] * cancel[:, 1]  # the product's rounding error is all left
    zero = finite.copy()
    zero[:, 2] = np.where(rng.random(n) < 0.5, 0.0, -0.0)  # a product rounded once
    edge = [0.0, -0.0, 5e-324, -5e-324, 2.2250738585072014e-308, 1.7976931348623157e308,
            -1.7976931348623157e308, 1.0, -3.0, math.inf, -math.inf, math.nan]
    grid = [(a, b, c) for a in edge for b in edge for c in edge]
    with np.errstate(all="ignore"):
        bad = [(a, b, c) for a, b, c in [*finite.tolist(), *cancel.tolist(), *zero.tolist(), *grid]
               if not _same(fused.fma(a, b, c), _fma_by_fractions(a, b, c))]
    assert not bad, bad[:5]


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


def _closest_reference(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The closest points of segments a-b to points p, (n, 2) each: numpy's form."""
    d = b - a
    length2 = (d * d).sum(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        s = np.where(length2 > 0.0, ((p - a) * d).sum(axis=1) / length2, 0.0)
    s = np.clip(s, 0.0, 1.0)
    return a + s[:, None] * d


def test_closest_on_segment_is_the_projection_clipped_to_the_segment():
    rng = np.random.default_rng(3)
    p, a, b = (rng.normal(size=(2000, 2)) * 2.0 for _ in range(3))
    b[:50] = a[:50]  # segments that are points
    ref = _closest_reference(p, a, b)
    got = np.array([planar.closest_on_segment(*p[i], *a[i], *b[i]) for i in range(len(p))])
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(got[:50], a[:50])
    dist = np.array([planar.segment_distance(*p[i], *a[i], *b[i]) for i in range(len(p))])
    np.testing.assert_allclose(dist, np.hypot(*(p - ref).T), rtol=0, atol=1e-12)
    # Nothing on the segment is nearer than the closest point.
    t = np.linspace(0.0, 1.0, 101)
    along = a[:, None] + t[None, :, None] * (b - a)[:, None]
    assert (np.linalg.norm(along - p[:, None], axis=2).min(axis=1) >= dist - 1e-12).all()
