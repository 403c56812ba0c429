"""When a small linear system is numerically singular, judged the same way by every layer."""

from __future__ import annotations

import numpy as np

__all__ = ["SINGULAR_RCOND", "equilibration", "nearest_power_of_two"]

#: A reciprocal condition of a Jacobian (``σ_min/σ_max``, or LAPACK's 1-norm estimate for
#: square systems), after :func:`equilibration`, below which it is numerically singular: at
#: 1e-13 a Newton step carries no correct digit in double precision.
SINGULAR_RCOND = 1e-13


def equilibration(J: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Row and column scales, powers of 2 (exact), that bring every row and then every column
    of ``J`` (shape ``(..., m, n)``) to a largest entry near 1: ``R J C`` with ``R``, ``C``
    diagonal.

    A square system's solution is unchanged by them (``x = C (R J C)⁻¹ R b``), and its
    accuracy is governed by the condition of ``R J C``, not of ``J``: the combined state and
    co-state BVP mixes rows and unknowns whose units differ by ``1/(|b| umax)²``, and states in
    units far apart make regular Jacobians look singular.

    Returns
    -------
    rows : ndarray, shape (..., m)
    columns : ndarray, shape (..., n)
    """
    rows = 1.0 / nearest_power_of_two(np.max(np.abs(J), axis=-1))
    columns = 1.0 / nearest_power_of_two(np.max(np.abs(J * rows[..., :, None]), axis=-2))
    return rows, columns


def nearest_power_of_two(values) -> np.ndarray:
    """``2^round(log2 v)`` for each positive ``v`` (1 for zero or non-finite): a unit by
    which ``v`` can be divided and multiplied back exactly.

    Parameters
    ----------
    values : array_like
    """
    values = np.asarray(values, dtype=float)
    good = np.isfinite(values) & (values > 0)
    with np.errstate(divide="ignore", over="ignore", under="ignore", invalid="ignore"):
        exponents = np.where(good, np.round(np.log2(np.where(good, values, 1.0))), 0.0)
    # within ±1000: a subnormal row (2^-1074) would otherwise overflow its inverse to inf
    return np.ldexp(1.0, np.clip(exponents, -1000, 1000).astype(int))
