"""Initial guesses for the switching structure and the switch times.

The default (``heuristic``) follows the paper's counting principle: ``n - 1`` switches for
``n`` states, so that unknowns match boundary conditions.  Times come from the rigid-body
bang-bang time, spread evenly over the arcs.
"""

from __future__ import annotations

import numpy as np

from ..core.conditioning import SINGULAR_RCOND, equilibration
from ..core.contracts import Problem
from ..core.control import BangBang
from ..core.errors import InputError
from ..core.records import end_residual
from ..linear.problem import TimeOptimalProblem

__all__ = ["heuristic_guesses", "newton_length", "rigid_body_time"]


def _left_null_space(M: np.ndarray) -> np.ndarray:
    """Orthonormal basis (columns) of ``{w : wᵀM = 0}``."""
    _, sigma, vt = np.linalg.svd(M.T)
    rank = int(np.sum(sigma > 1e-10 * max(1.0, sigma[0] if sigma.size else 0.0)))
    return vt[rank:].T

#: Time scales tried around the rigid-body time: flexible modes make the optimum longer.
_TIME_FACTORS = (1.0, 1.25, 1.5, 1.75, 2.0, 2.5, 3.0)


def rigid_body_time(problem: TimeOptimalProblem):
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
    left2 = _left_null_space(A @ A)
    if left2.size == 0:
        return None
    left1 = _left_null_space(A)
    candidates = []
    for w in left2.T:
        if left1.size:
            w = w - left1 @ (left1.T @ w)  # drop the single-integrator part
        candidates.append(w)
    # a rigid body in rotated coordinates: no basis vector is orthogonal to B, but a
    # combination of them is (the coordinate the input does not drive directly)
    reach = left2.T @ B
    if np.linalg.norm(reach) > 0:
        candidates += list((left2 @ _left_null_space(reach[:, None])).T)
    best = None
    for w in candidates:
        norm = np.linalg.norm(w)
        if norm < 1e-8:
            continue
        w = w / norm
        gain = float(w @ A @ B)
        if abs(gain) < 1e-8 * np.linalg.norm(A @ B) or abs(w @ B) > 1e-8 * np.linalg.norm(B):
            continue
        distance = float(w @ (problem.xf - problem.x0))
        # relative: in units of 1e-12 (fuzz seed 198) every rigid move looked like none
        if not abs(distance) > 1e-12 * max(float(np.linalg.norm(problem.x0)),
                                           float(np.linalg.norm(problem.xf))):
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


def heuristic_guesses(problem: TimeOptimalProblem, switches: int | None = None,
                      factors=_TIME_FACTORS) -> list[BangBang]:
    """Candidate guesses, most plausible first.

    Parameters
    ----------
    problem : TimeOptimalProblem
    switches : int, optional
        Number of switches; default ``n - 1``.
    factors : sequence of float, optional
        Multiples of the base time tried (default 1 … 3: flexible modes make the optimum
        longer than the rigid body's).

    Returns
    -------
    list of BangBang
        Alternating levels with switch times spread evenly over ``[0, T]``, for ``T`` the
        rigid-body time times 1 … 3 (for a system without a rigid mode, multiples of its
        slowest time constant, with both starting signs), ordered by the length of their
        first Newton step (nearest first).
    """
    n = problem.n
    switches = n - 1 if switches is None else int(switches)
    base, signs = _base_time(problem)
    guesses = []
    for factor in factors:
        final_time = base * factor
        times = final_time * np.arange(1, switches + 1) / (switches + 1)
        for sign in signs:
            levels = _alternating(sign, switches + 1, problem.umax, problem.umin)
            guesses.append(BangBang.from_valid(levels, times, final_time))  # valid by construction
    return [guesses[k] for k in np.argsort(_newton_distances(problem, guesses), kind="stable")]


def _base_time(problem: TimeOptimalProblem) -> tuple[float, list[float]]:
    """The heuristic's time scale and first signs: the rigid-body time and its sign, or the
    slowest time constant with both signs."""
    rigid = rigid_body_time(problem)
    if rigid is not None:
        return rigid[0], [rigid[1]]
    rates = np.abs(np.linalg.eigvals(problem.A))
    # a multiple zero eigenvalue splits by ~sqrt(eps)·‖A‖ in rounding (a rigid body in
    # non-modal coordinates: ±2.6e-9), which is no time scale: relative, not absolute
    rates = rates[rates > 1e-6 * max(float(np.max(rates, initial=0.0)), 1e-300)]
    return (1.0 / float(np.min(rates)) if rates.size else 1.0), [1.0, -1.0]


def newton_length(problem: Problem, guess: BangBang) -> float:
    """Length of the first (least-squares) Newton step from ``guess``, relative to its tf:
    affine invariant, so it ranks guesses of any structure and any problem class."""
    x, J = problem.dynamics.endpoint(problem.x0, guess.levels, guess.edges)
    if problem.target is not None:
        J = problem.target.jacobian(x) @ J
    step = np.linalg.lstsq(J, -end_residual(problem, x), rcond=None)[0]
    return float(np.linalg.norm(step)) / guess.final_time


def _newton_distances(problem: TimeOptimalProblem, guesses) -> np.ndarray:
    """Length of the first Newton step ``‖J⁺F‖ / tf`` of each evenly spaced guess.

    Unlike ``‖F‖`` this is affine invariant (Deuflhard), so it measures the distance to the
    solution the same way whatever the coordinates of the state (robust problems live in an
    arbitrary basis).  All arcs of an evenly spaced guess share one arc map, so ``F`` and the
    exact Jacobian cost one small matrix exponential per guess.
    """
    n = problem.n
    steps = np.array([g.durations[0] for g in guesses])
    maps = problem.dynamics.arc_maps(np.ones(len(steps)), steps)  # [[Φ(Δ), Γ(Δ)], [0, 1]]
    phi, gamma = maps[:, :n, :n], maps[:, :n, n]
    levels = np.array([g.levels for g in guesses])  # (K, N + 1): same count for every guess
    switches = levels.shape[1] - 1
    x = np.broadcast_to(problem.x0, (len(guesses), n))
    for arc in range(switches + 1):  # loops over arcs, batched over the guesses
        x = np.einsum("kab,kb->ka", phi, x) + gamma * levels[:, arc, None]
    J = np.empty((len(guesses), n, switches + 1))
    transition = np.broadcast_to(np.eye(n), phi.shape)
    for i in range(switches, 0, -1):  # e^{A(tf - t_i)} = Φ(Δ)^(N + 1 - i)
        transition = transition @ phi
        J[:, :, i - 1] = (transition @ problem.B) * (levels[:, i - 1] - levels[:, i])[:, None]
    J[:, :, switches] = x @ problem.A.T + np.outer(levels[:, -1], problem.B)
    finals = np.array([g.final_time for g in guesses])
    # a guess whose arcs overflow (an unstable mode over a time set by a slow one: fuzz
    # seed 514, e^{0.67 · 1200 s}) has no Newton step, and LAPACK's SVD fails on its inf/NaN
    finite = np.all(np.isfinite(J), axis=(1, 2)) & np.all(np.isfinite(x), axis=1)
    distances = np.full(len(guesses), np.inf)
    if not finite.any():
        return distances
    J, x = J[finite], x[finite]
    # batched J⁺F on the equilibrated J, as Newton judges it (the step of a square system is
    # unchanged; states in units far apart no longer make every guess look singular)
    rows, columns = equilibration(J)
    U, sigma, Vt = np.linalg.svd(J * rows[:, :, None] * columns[:, None, :],
                                 full_matrices=False)
    with np.errstate(divide="ignore", invalid="ignore"):
        scaled = np.einsum("kab,ka->kb", U, (problem.xf - x) * rows) / sigma
        steps = np.einsum("kba,kb->ka", Vt, scaled) * columns
    found = np.linalg.norm(steps, axis=1) / finals[finite]
    # a Jacobian Newton calls singular has a first step of rounding noise, short or long by
    # chance: such a guess is last, not first (fuzz seed 253 in units 1e12: a singular guess
    # ranked first at 14.9 against 2.8e13 in unit units)
    singular = ~(sigma[:, -1] > SINGULAR_RCOND * sigma[:, 0])
    distances[finite] = np.where(singular | ~np.isfinite(found), np.inf, found)
    return distances


# -- structure and guess from a linear program on a zero-order-hold grid ------------------------




# -- completing a partial guess ------------------------------------------------------------------

def complete_guess(problem: TimeOptimalProblem, levels, switch_times=None,
                   final_time=None) -> BangBang:
    """A full guess from the arc levels and whatever times are known.

    Parameters
    ----------
    problem : TimeOptimalProblem
        The problem to be solved (robust or not); it sets the heuristic's time scale.
    levels : sequence of float
        The level of every arc (the switching structure).
    switch_times : sequence of float, optional
        Default: spread evenly over ``[0, final_time]`` when ``final_time`` is given, else
        the times of the most plausible evenly spaced guess of :func:`heuristic_guesses`
        with ``len(levels) - 1`` switches.
    final_time : float, optional
        Default: that guess's final time.

    Returns
    -------
    BangBang

    Raises
    ------
    InputError
        For an empty ``levels``, or times that do not make a valid control (switch times
        not strictly increasing inside ``(0, final_time)``).
    """

    levels = [float(v) for v in levels]
    if not levels:
        raise InputError("`levels` needs at least one arc, e.g. levels = [1, -1, 1, -1]")
    switches = len(levels) - 1
    if switch_times is None and final_time is not None:
        # the user's final time is kept: a spread over the heuristic's own tf could end after it
        switch_times = float(final_time) * np.arange(1, switches + 1) / (switches + 1)
    if switch_times is None or final_time is None:
        spread = heuristic_guesses(problem, switches=switches)[0]
        switch_times = spread.switch_times if switch_times is None else switch_times
        final_time = spread.final_time if final_time is None else final_time
    return BangBang(levels, switch_times, final_time)
