"""Planar maths on plain floats for the per-tick control code, equal bit for bit to the numpy
forms they replace where numpy's BLAS fuses (a numpy call on a 2-vector costs ~1 us, these
~0.15 us), and the same on every CPU.

numpy computes the norm and the dot product of 2-vectors through BLAS ``ddot``; OpenBLAS's
AVX-512 kernel fuses each product into the running sum from 0.0: ``[ax, ay] @ [bx, by] ==
fma(ay, by, fma(ax, bx, 0.0))`` and ``np.linalg.norm([x, y]) == sqrt(fma(y, y, x * x))``, not
``sqrt(x * x + y * y)`` (which differs in the last bit in 8 % of cases); kernels for other CPUs
need not fuse. ``np.hypot`` is the C library's ``hypot``, not ``math.hypot`` (0.5 % differ).
Python 3.11 has no ``math.fma``, so :func:`norm`, :func:`dot` and :func:`hypot` are
numba-compiled: LLVM's ``fma`` intrinsic (rounded once, on any CPU) and libm's ``hypot``,
compiled (or loaded from numba's cache) at import. tests/test_planar.py holds them to an exactly
rounded fused multiply-add, and to numpy where numpy's BLAS fuses.

:func:`closest_on_segment` is the one point-to-segment kernel of the per-tick safety code (the
separation monitor's arm segments, the arm's clearance of people and its protective stop): a
numba function that compiled callers inline, and that Python calls too.
"""

from __future__ import annotations

import math

import numba
from llvmlite import ir
from numba.core import types
from numba.extending import intrinsic


@intrinsic
def _fma(typingctx, a, b, c):
    """a * b + c rounded once (LLVM's llvm.fma.f64)."""
    sig = types.float64(types.float64, types.float64, types.float64)

    def codegen(context, builder, signature, args):
        double = ir.DoubleType()
        fn = builder.module.declare_intrinsic("llvm.fma", [double],
                                              ir.FunctionType(double, [double] * 3))
        return builder.call(fn, args)

    return sig, codegen


@numba.njit("float64(float64, float64)", cache=True)
def norm(x: float, y: float) -> float:
    """``np.linalg.norm(np.array([x, y]))``."""
    return math.sqrt(_fma(y, y, x * x))


@numba.njit("float64(float64, float64, float64, float64)", cache=True)
def dot(ax: float, ay: float, bx: float, by: float) -> float:
    """``np.array([ax, ay]) @ np.array([bx, by])``."""
    return _fma(ay, by, _fma(ax, bx, 0.0))  # from 0.0, as ddot: -0.0 * 1.0 sums to +0.0


@numba.njit("float64(float64, float64)", cache=True)
def hypot(x: float, y: float) -> float:
    """``np.hypot(x, y)`` (the C library's)."""
    return math.hypot(x, y)


@numba.njit(cache=True, inline="always")
def closest_on_segment(px: float, py: float, ax: float, ay: float, bx: float,
                       by: float) -> tuple[float, float]:  # pragma: no cover
    """The point of the segment a-b closest to (px, py) (a when the segment is a point)."""
    dx, dy = bx - ax, by - ay
    length2 = dx * dx + dy * dy
    s = 0.0 if length2 <= 0.0 else ((px - ax) * dx + (py - ay) * dy) / length2
    s = 0.0 if s < 0.0 else (1.0 if s > 1.0 else s)
    return ax + s * dx, ay + s * dy


@numba.njit(cache=True, inline="always")
def segment_distance(px: float, py: float, ax: float, ay: float, bx: float,
                     by: float) -> float:  # pragma: no cover
    """Distance [m] of the point (px, py) from the segment a-b (libm's ``hypot``)."""
    cx, cy = closest_on_segment(px, py, ax, ay, bx, by)
    return math.hypot(px - cx, py - cy)


def clip(x: float, lo: float, hi: float) -> float:
    """``np.clip(x, lo, hi)`` for ``lo <= hi`` (NaN stays NaN)."""
    return lo if x < lo else hi if x > hi else x
