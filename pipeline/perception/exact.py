"""Scalar arithmetic for numba kernels that rounds exactly as the Python and numpy code it
replaced did (:mod:`pipeline.perception.features`, :mod:`pipeline.perception.doorway`).

The kernels were checked bit for bit against the numpy implementations; three operations
round differently in numba unless written out: Python's ``math.hypot`` (CPython's own
algorithm, not the C library's ``hypot`` that numba calls), division by zero (numpy gives
±inf or nan, numba raises), and numpy's small matrix products (OpenBLAS rounds them with
fused multiply-adds). An exact ``fma`` is LLVM's ``llvm.fma`` intrinsic: IEEE, not a
fast-math contraction, so the kernels stay deterministic; it needs numba to run.
"""

from __future__ import annotations

import math

from llvmlite import ir
from numba import types
from numba.extending import intrinsic
from wheelchair_twin.pipeline.kernels import kernel


@kernel
def py_hypot(x: float, y: float) -> float:
    """``math.hypot`` exactly as CPython 3.10+ computes it (``vector_norm`` of
    Modules/mathmodule.c: lossless scaling, Dekker splitting, one differential
    correction), which is not the C library's ``hypot`` that numba calls. The kernels use
    it wherever the numpy implementation used Python's ``math.hypot`` so that every
    threshold test gives the same answer."""
    ax, ay = abs(x), abs(y)
    if math.isinf(ax) or math.isinf(ay):
        return math.inf
    if math.isnan(ax) or math.isnan(ay):
        return math.nan
    mx = ax if ax > ay else ay
    if mx == 0.0:
        return mx
    t27 = 134217729.0  # 2**27 + 1
    csum, frac1, frac2, frac3 = 1.0, 0.0, 0.0, 0.0
    factor = 1.0
    max_e = math.frexp(mx)[1]
    if max_e < -1023:  # subnormal: CPython rescales by DBL_MIN (and recurses once)
        factor = 2.2250738585072014e-308
        ax, ay, mx = ax / factor, ay / factor, mx / factor
        max_e = math.frexp(mx)[1]
    scale = math.ldexp(1.0, -max_e)
    for v in (ax, ay):
        v *= scale
        t = v * t27
        hi = t - (t - v)
        lo = v - hi
        v = hi * hi
        old = csum
        csum += v
        frac1 += (old - csum) + v
        v = 2.0 * hi * lo
        old = csum
        csum += v
        frac2 += (old - csum) + v
        frac3 += lo * lo
    h = math.sqrt(csum - 1.0 + (frac1 + frac2 + frac3))
    t = h * t27
    hi = t - (t - h)
    lo = h - hi
    v = -hi * hi
    old = csum
    csum += v
    frac1 += (old - csum) + v
    v = -2.0 * hi * lo
    old = csum
    csum += v
    frac2 += (old - csum) + v
    v = -lo * lo
    old = csum
    csum += v
    frac3 += (old - csum) + v
    v = csum - 1.0 + (frac1 + frac2 + frac3)
    return factor * ((h + v / (2.0 * h)) / scale)


@kernel
def py_div(a: float, b: float) -> float:
    """``a / b`` with numpy's semantics (±inf or nan for ``b == 0``): numba's scalar
    division raises ``ZeroDivisionError`` instead."""
    if b != 0.0:
        return a / b
    if a == 0.0 or math.isnan(a):
        return math.nan
    return math.copysign(math.inf, a) * math.copysign(1.0, b)


@intrinsic
def fma(typingctx, a, b, c):
    """``a·b + c`` rounded once (LLVM's ``llvm.fma``; IEEE, not a fast-math contraction)."""
    sig = types.float64(types.float64, types.float64, types.float64)

    def codegen(context, builder, signature, args):
        d = ir.DoubleType()
        fn = builder.module.declare_intrinsic("llvm.fma", [d], ir.FunctionType(d, [d, d, d]))
        return builder.call(fn, args)

    return sig, codegen
