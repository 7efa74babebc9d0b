"""Exactly rounded fused multiply-add in Python (Python 3.11 has no ``math.fma``), the
reference for the per-tick planar maths: machine-independent, unlike numpy's 2-vector
``norm`` and ``@``, which go through BLAS ``ddot`` and fuse only where OpenBLAS's kernel for
the CPU does (the AVX-512 kernels do; others may not)."""

from __future__ import annotations

import math

import numpy as np


def fma(a: float, b: float, c: float) -> float:
    """a * b + c rounded once, as IEEE 754's fusedMultiplyAdd. Every finite double is an
    integer over a power of two, so the exact sum is one integer over the larger denominator,
    and int / int is correctly rounded (what Fraction's float() does, without its gcd)."""
    if not (math.isfinite(a) and math.isfinite(b) and math.isfinite(c)):
        return a * b + c  # inf and NaN propagate as in the fused operation
    if c == 0.0:  # the product rounded once (an underflow keeps its sign) ...
        return a * b + c if a == 0.0 or b == 0.0 else a * b  # ... an exact zero's as below
    na, da = a.as_integer_ratio()
    nb, db = b.as_integer_ratio()
    nc, dc = c.as_integer_ratio()
    d = da * db  # both powers of two: one divides the other
    if d >= dc:
        n = na * nb + nc * (d // dc)
    else:
        n, d = na * nb * (dc // d) + nc, dc
    if n == 0:
        return a * b + c  # the exact zero's sign: as the unfused sum (both exact here)
    try:
        return n / d  # correctly rounded
    except OverflowError:
        return math.inf if n > 0 else -math.inf


def dot(u: np.ndarray, w: np.ndarray) -> float:
    """``u @ w`` of 2-vectors as a fusing BLAS ddot computes it (from 0.0)."""
    return fma(float(u[1]), float(w[1]), fma(float(u[0]), float(w[0]), 0.0))


def norm(u: np.ndarray) -> float:
    """``np.linalg.norm(u)`` of a 2-vector as a fusing BLAS computes it."""
    x, y = float(u[0]), float(u[1])
    return math.sqrt(fma(y, y, x * x))


def blas_fuses() -> bool:
    """Whether numpy's 2-vector ``@`` and ``norm`` on this machine are the fused forms."""
    rng = np.random.default_rng(3)
    for u, w in rng.normal(size=(2000, 2, 2)):
        if float(u @ w) != dot(u, w) or float(np.linalg.norm(u)) != norm(u):
            return False
    return True
