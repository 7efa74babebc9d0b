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


def clip(x: float, lo: float, hi: float) -> float:
    """``np.clip(x, lo, hi)`` for ``lo <= hi`` (NaN stays NaN)."""
    return lo if x < lo else hi if x > hi else x
