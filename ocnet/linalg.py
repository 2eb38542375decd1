"""Linear algebra whose bits do not depend on the CPU: what a controller computes while it flies.

NumPy's ``@`` on float64 goes through the BLAS (OpenBLAS picks its kernel for the CPU at run time:
FMA or not, another summation order), and the capture is chaotic, so a matrix product one ulp off
re-rolls a closed-loop mission on another machine. Measured: the LQR's mission on a held-out target
settles at CQI 1.061 with OpenBLAS's SkylakeX kernel and 0.678 with its Haswell kernel
(``OPENBLAS_CORETYPE``), on the same machine.

* :func:`matvec` — ``A @ x`` as an elementwise product and a row sum: NumPy's own correctly rounded
  ufuncs and its fixed-order pairwise sum, the same bits with every SIMD target NumPy may dispatch to
  (checked with ``NPY_DISABLE_CPU_FEATURES`` down to its x86-64 baseline) and no BLAS.
* :func:`dot` — ``a·b`` of two vectors the same way (``a @ b`` of two vectors is the BLAS ``dot``).
* :func:`norm` — ``‖x‖`` of a vector as a fixed-order sum of squares: ``np.linalg.norm`` of a vector is
  the BLAS ``dot``, whose kernel differs between CPUs even for three entries (measured: 1 181 and
  2 144 of 20 000 random 3-vectors change their last bit under OpenBLAS's Prescott and SkylakeX kernels
  against its Haswell one).
* :func:`snap` — a designed matrix rounded onto a grid of ``2^-bits`` of its largest entry. A design
  (python-control's Riccati solvers, ``expm``, ``pinv``: LAPACK and BLAS) is itself CPU-dependent;
  measured across three OpenBLAS kernels its gains differ by at most 5·10⁻¹⁴ of the largest entry, so
  on a 2⁻²⁰ grid a value comes out differently only when it lies that close to a rounding boundary
  (about 5·10⁻⁸ per value), and the design changes by at most 10⁻⁶ of its scale.

Examples
--------
>>> import numpy as np
>>> from ocnet.linalg import matvec, norm, snap
>>> matvec(np.array([[1.0, 2.0], [3.0, 4.0]]), np.array([1.0, -1.0])).tolist()
[-1.0, -1.0]
>>> norm(np.array([3.0, 4.0, 12.0]))
13.0
>>> float(snap(np.array([1.0 + 2.0 ** -30]))[0])
1.0
"""

from __future__ import annotations

import math

import numpy as np

SNAP_BITS = 20
"""Bits of a designed matrix kept below its largest entry (:func:`snap`)."""


def matvec(A: np.ndarray, x: np.ndarray) -> np.ndarray:
    """``A @ x`` for a matrix ``A`` (m, n) and a vector ``x`` (n,), in CPU-independent arithmetic."""
    return (np.asarray(A, np.float64) * np.asarray(x, np.float64)[None, :]).sum(axis=1)


def dot(a: np.ndarray, b: np.ndarray) -> float:
    """``a·b`` of two vectors, in CPU-independent arithmetic (for three entries ``(a₀b₀ + a₁b₁) + a₂b₂``)."""
    return float((np.asarray(a, np.float64) * np.asarray(b, np.float64)).sum())


def norm(x: np.ndarray) -> float:
    """``‖x‖`` of a vector ``x``, in CPU-independent arithmetic (for three entries ``(x₀² + x₁²) + x₂²``)."""
    x = np.asarray(x, np.float64)
    return math.sqrt(float((x * x).sum()))


def snap(a: np.ndarray, bits: int = SNAP_BITS, axes: tuple[int, ...] | None = None) -> np.ndarray:
    """``a`` rounded (half to even) onto a grid of ``2^-bits`` times the power of two at or above its
    largest magnitude — over the whole array, or per slice with ``axes`` the axes one grid spans (e.g.
    ``(1, 2)``: one grid per matrix of a stack)."""
    a = np.asarray(a, np.float64)
    top = np.max(np.abs(a), axis=axes, keepdims=axes is not None)
    _, e = np.frexp(np.where(top > 0.0, top, 1.0))
    step = np.ldexp(1.0, e - bits)
    return np.round(a / step) * step
