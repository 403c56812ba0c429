"""Initial guesses for the switching structure and the switch times.

The default (``heuristic``) follows the paper's counting principle: ``n - 1`` switches for
``n`` states, so that unknowns match boundary conditions.  Times come from the rigid-body
bang-bang time, spread evenly over the arcs.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import null_space

from .control import BangBang

__all__ = ["heuristic_guesses", "rigid_body_time"]

#: Tried in this order around the rigid-body time: flexible modes make the optimum longer.
_TIME_FACTORS = (1.0, 1.5, 2.0, 3.0)


def rigid_body_time(problem):
    """Minimum time of the rigid-body (double-integrator) part of the problem, if any.

    A rigid coordinate ``y = wᵀx`` has ``wᵀA² = 0``, ``wᵀA ≠ 0`` and ``wᵀB = 0``, so that
    ``y'' = (wᵀAB) u``.  For a rest-to-rest move of ``D = wᵀ(xf - x0)`` the bang-bang time of
    the double integrator is ``t1 (1 + a1/a2)`` with ``t1 = sqrt(2D / (a1 (1 + a1/a2)))``,
    ``a1``, ``a2`` the accelerating and braking accelerations.

    Returns
    -------
    (time, sign) or None
        The rigid-body time and the sign (+1: start at ``umax``) that pushes toward the
        target; None when the system has no rigid mode or the move does not involve it.
    """
    A, B = problem.A, problem.B
    left2 = null_space((A @ A).T)
    if left2.size == 0:
        return None
    left1 = null_space(A.T)
    best = None
    for w in left2.T:
        if left1.size:
            w = w - left1 @ (left1.T @ w)  # drop the single-integrator part
        norm = np.linalg.norm(w)
        if norm < 1e-8:
            continue
        w = w / norm
        gain = float(w @ A @ B)
        if abs(gain) < 1e-8 * np.linalg.norm(A @ B) or abs(w @ B) > 1e-8 * np.linalg.norm(B):
            continue
        distance = float(w @ (problem.xf - problem.x0))
        if abs(distance) < 1e-12:
            continue
        sign = 1.0 if distance * gain > 0 else -1.0
        push = abs(gain) * (problem.umax if sign > 0 else -problem.umin)
        brake = abs(gain) * (-problem.umin if sign > 0 else problem.umax)
        if push <= 0 or brake <= 0:
            continue
        ratio = push / brake
        t1 = np.sqrt(2 * abs(distance) / (push * (1 + ratio)))
        time = float(t1 * (1 + ratio))
        if best is None or time > best[0]:
            best = (time, sign)
    return best


def _alternating(first: float, count: int, umax: float, umin: float) -> np.ndarray:
    high_first = first > 0
    return np.array(
        [umax if (k % 2 == 0) == high_first else umin for k in range(count)], dtype=float
    )


def heuristic_guesses(problem, switches: int | None = None) -> list[BangBang]:
    """Candidate guesses, most plausible first.

    Parameters
    ----------
    problem : TimeOptimalProblem
    switches : int, optional
        Number of switches; default ``n - 1``.

    Returns
    -------
    list of BangBang
        Alternating levels with switch times spread evenly over ``[0, T]``, for ``T`` the
        rigid-body time times 1, 1.5, 2 and 3 (for a system without a rigid mode, multiples of
        its slowest time constant, with both starting signs).
    """
    n = problem.n
    switches = n - 1 if switches is None else int(switches)
    rigid = rigid_body_time(problem)
    if rigid is not None:
        base, sign = rigid
        signs = [sign]
    else:
        rates = np.abs(np.linalg.eigvals(problem.A))
        rates = rates[rates > 1e-9]
        base = 1.0 / float(np.min(rates)) if rates.size else 1.0
        signs = [1.0, -1.0]
    guesses = []
    for factor in _TIME_FACTORS:
        final_time = base * factor
        times = final_time * np.arange(1, switches + 1) / (switches + 1)
        for sign in signs:
            levels = _alternating(sign, switches + 1, problem.umax, problem.umin)
            guesses.append(BangBang(levels, times, final_time))
    return guesses
