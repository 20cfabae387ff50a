"""The experiments' small products and solves (n ≤ 7 joints), off BLAS.

numpy's ``@``, ``dot`` and ``linalg`` call OpenBLAS/LAPACK for any size, and OpenBLAS picks its
kernels by core type (Haswell, Zen, SkylakeX, ...), whose sums run in other orders: another CPU,
other last bits (docs/portable_numbers.md). Here every sum runs in one written order of IEEE
additions and multiplications, so the floats are the same wherever numpy's elementwise arithmetic
is (exact IEEE operations on every level). Vectorised over leading axes where arrays are taken.
"""

from __future__ import annotations

import numpy as np


def sum_of_squares(values) -> float:
    """Σ x_i², summed from the first entry on; `values` Python floats (or any iterable of them)."""
    total = 0.0
    for x in values:
        total += x * x
    return total


def dot(x, y) -> float:
    """Σ x_i y_i of two equal-length sequences of Python floats, summed from the first entry on."""
    total = 0.0
    for a, b in zip(x, y, strict=True):
        total += a * b
    return total


def matvec(a, x) -> np.ndarray:
    """A x for A (..., n, m) and x (..., m) (or x (m,) for every A): (..., n), summed over j in order."""
    a, x = np.asarray(a, dtype=float), np.asarray(x, dtype=float)
    products = a * x[..., None, :]
    total = products[..., 0].copy()
    for j in range(1, a.shape[-1]):
        total += products[..., j]
    return total


def weighted_sum(x, weights) -> np.ndarray:
    """Σ_j w_j x_..j over the last axis of x, in order: x (..., m), weights (m,) -> (...)."""
    x = np.asarray(x, dtype=float)
    total = x[..., 0] * weights[0]
    for j in range(1, len(weights)):
        total = total + x[..., j] * weights[j]
    return total


def cholesky(a) -> np.ndarray:
    """L with L Lᵀ = A for symmetric positive definite A (..., n, n); ValueError where A is not
    positive definite (a pivot ≤ 0 or not finite)."""
    a = np.asarray(a, dtype=float)
    n = a.shape[-1]
    lower = np.zeros_like(a)
    for j in range(n):
        pivot = a[..., j, j].copy()
        for k in range(j):
            pivot -= lower[..., j, k] * lower[..., j, k]
        if not np.all(pivot > 0.0):  # NaN fails too
            raise ValueError("cholesky: the matrix is not positive definite")
        lower[..., j, j] = np.sqrt(pivot)
        for i in range(j + 1, n):
            entry = a[..., i, j].copy()
            for k in range(j):
                entry -= lower[..., i, k] * lower[..., j, k]
            lower[..., i, j] = entry / lower[..., j, j]
    return lower


def solve_spd(a, b) -> np.ndarray:
    """x with A x = b for symmetric positive definite A (..., n, n) and b (..., n): Cholesky, then
    forward and back substitution."""
    lower = cholesky(a)
    b = np.asarray(b, dtype=float)
    n = lower.shape[-1]
    y = np.empty(np.broadcast_shapes(lower.shape[:-1], b.shape))
    for i in range(n):
        entry = b[..., i].copy()
        for k in range(i):
            entry -= lower[..., i, k] * y[..., k]
        y[..., i] = entry / lower[..., i, i]
    x = np.empty_like(y)
    for i in reversed(range(n)):
        entry = y[..., i].copy()
        for k in range(i + 1, n):
            entry -= lower[..., k, i] * x[..., k]
        x[..., i] = entry / lower[..., i, i]
    return x
