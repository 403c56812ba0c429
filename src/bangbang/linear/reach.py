"""Targets that no admissible control can reach, recognised before any work is done."""

from __future__ import annotations

import numpy as np

from .problem import TimeOptimalProblem

__all__ = [
    "RESOLVABLE_GROWTH",
    "held_at_rest",
    "transition_growth",
    "unreachable_reason",
    "unresolvable_reason",
]


def unreachable_reason(problem: TimeOptimalProblem) -> str | None:
    """Why the target cannot be reached at any time, or None when no reason is found.

    For a real eigenvalue ``λ > 0`` of ``A`` with left eigenvector ``w`` the mode
    ``y = wᵀx`` obeys ``y' = λ y + b u`` (``b = wᵀB``), so ``e^{-λT} y(T) - y(0)`` lies in
    ``b ∫₀ᵀ e^{-λs} u ds = c(T) [m, M]`` with ``c(T) = (1 − e^{−λT})/λ ∈ (0, 1/λ)`` and
    ``[m, M]`` the range of ``b·u``.  Over all ``T`` that is inside
    ``[min(0, m/λ), max(0, M/λ)]`` (with one-signed bounds ``c(T) [m, M]`` comes arbitrarily
    near 0 for short times, so 0 must be included: leaving it out called reachable targets
    unreachable).  The left side moves monotonically from ``yf - y0`` (``T = 0``) to ``-y0``
    (``T → ∞``); when that whole segment lies outside the interval no time works.  A
    sufficient test (complex unstable modes are left to the solver's own search), exact for
    the scalar unstable system with ``umin < 0 < umax``.
    """
    if problem.target is not None:
        return None  # a target set: left to the solver's search
    eigenvalues, left = np.linalg.eig(problem.A.T)
    scale = max(1.0, float(np.max(np.abs(eigenvalues))))
    for value, w in zip(eigenvalues, left.T, strict=True):
        # a rigid body in non-modal coordinates has eigenvalues ±sqrt(eps)·scale from its
        # defective zero pair: rates below 1e-6·scale are not trusted as unstable modes
        if abs(value.imag) > 1e-12 * scale or not value.real > 1e-6 * scale:
            continue
        rate, w = float(value.real), w.real / np.linalg.norm(w.real)
        b = np.atleast_1d(w @ problem.B)  # one entry per input
        ends = np.sort(np.stack([b * problem.umin, b * problem.umax]), axis=0) / rate
        low, high = min(float(ends[0].sum()), 0.0), max(float(ends[1].sum()), 0.0)
        y0, yf = float(w @ problem.x0), float(w @ problem.xf)
        first, last = sorted((yf - y0, -y0))
        margin = 1e-9 * max(abs(y0), abs(yf), abs(high), abs(low), 1e-300)
        if first > high + margin or last < low - margin:
            return (f"the target is unreachable: the unstable mode with rate {rate:.4g} 1/s "
                    f"(y = wᵀx, from {y0:.4g} to {yf:.4g}) can be moved by at most "
                    f"[{low:.4g}, {high:.4g}] against its own growth, whatever the time; "
                    "raise the control bound, or move the start or the target")
    return None


def held_at_rest(problem: TimeOptimalProblem) -> bool:
    """Whether ``x0`` (or ``xf``, for a target point) is an equilibrium under a control
    strictly inside the bounds, ``A x + b u0 = 0`` (one input).

    Waiting there with ``u0`` keeps the sets reachable in a shorter time inside the later
    ones: they grow with time, so the LP start's doubling brackets the minimum time and the
    certificate's extremal is globally time-optimal.
    """
    A, b = problem.dynamics.A, np.asarray(problem.dynamics.B).reshape(-1)
    width = problem.umax - problem.umin
    for x in (problem.x0, problem.xf) if problem.target is None else (problem.x0,):
        drift = A @ x
        u0 = -float(drift @ b) / float(b @ b)
        residual = float(np.linalg.norm(drift + b * u0))
        size = max(float(np.linalg.norm(drift)), float(np.linalg.norm(b)) * abs(u0), 1e-300)
        if residual <= 1e-9 * size or not np.any(drift):
            if problem.umin + 1e-9 * width < u0 < problem.umax - 1e-9 * width:
                return True
    return False


#: Largest growth ``‖e^{AT}‖`` over the horizon at which the end conditions can still be met
#: to the solver's tolerance: x(tf) is computed with a relative error of about
#: ``eps · growth`` (the co-states anchored at ``tf`` likewise), so from 1e12 on fewer than 4
#: digits are left.  In the fuzz's seeds 0-299, none of the 23 problems beyond it that were
#: not shown unreachable was certified, against 105 of the 166 below it.
RESOLVABLE_GROWTH = 1e12


def transition_growth(problem: TimeOptimalProblem, horizon: float) -> float:
    """``‖e^{A T}‖₁``: how much the states grow over the horizon ``T`` (inf when it
    overflows).

    The co-states anchored at ``tf``, ``λ(t) = e^{Aᵀ(tf − t)} λ(tf)``, grow by as much.
    Strongly damped modes grow backward (``e^{−A T}``) but decay in that anchoring, which the
    certificate takes when they are large: the backward growth limits no digit (the fuzz's
    seed 5, seven stable modes with ``‖e^{−A T}‖ = 2e18``, was called unresolvable by it)."""
    with np.errstate(over="ignore", invalid="ignore"):
        maps = problem.dynamics.transitions([horizon])
        growth = float(np.max(np.abs(maps).sum(axis=1)))
    return growth if np.isfinite(growth) else float("inf")


def unresolvable_reason(problem: TimeOptimalProblem, horizon: float) -> str | None:
    """Why a failed solve may not be the solver's fault: the states grow by more than
    :data:`RESOLVABLE_GROWTH` over ``horizon``, so double precision cannot resolve the end
    conditions to the tolerance (None when they grow less)."""
    if not (np.isfinite(horizon) and horizon > 0):
        return None
    growth = transition_growth(problem, horizon)
    if growth < RESOLVABLE_GROWTH:
        return None
    digits = max(0.0, 16.0 - np.log10(growth)) if np.isfinite(growth) else 0.0
    return (f"over the horizon of {horizon:.4g} s the states and the co-states grow by "
            f"{growth:.1e} (‖e^(A t)‖), so in double precision x(tf) and "
            f"the switching function keep about {digits:.0f} correct digits, too few for the "
            "tolerance: rescale the model (remove modes far faster, slower or more unstable "
            "than the maneuver), or shorten the maneuver")
