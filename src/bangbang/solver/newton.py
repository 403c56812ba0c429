"""Damped Newton with the safeguards of the shooting (shared by both BVPs)."""

from __future__ import annotations

import enum
from collections.abc import Callable
from typing import NamedTuple

import numpy as np

from ..core.budget import check as check_budget
from ..core.conditioning import SINGULAR_RCOND, equilibration
from ..core.errors import IntegrationError

__all__ = ["NewtonOutcome", "ShootingStatus", "damped_newton", "newton_step"]

#: Each Newton step may shrink an arc by at most this fraction, so switch times stay ordered
#: inside (0, tf) whatever the Newton direction (a fraction-to-the-boundary rule).
_MAX_SHRINK = 0.9
#: An arc shorter than this fraction of tf has vanished: two switches are merging.
_VANISHED_ARC = 1e-12
#: Step halvings before a Newton direction counts as giving no decrease.
_MAX_HALVINGS = 40
#: Chord steps after convergence, which take the residual to the rounding floor.
_POLISH_STEPS = 2


class ShootingStatus(enum.IntEnum):
    """Outcome of the damped Newton iteration (the shooting's ``status``)."""

    CONVERGED = 0
    MAX_ITERATIONS = 1
    SINGULAR = 2
    NO_DECREASE = 3
    ARC_VANISHED = 4
    INTEGRATION_FAILED = 5
    UNREACHABLE = 6
    OUT_OF_TIME = 7
    NO_START = 8


class NewtonOutcome(NamedTuple):
    """What :func:`damped_newton` returns."""

    z: np.ndarray  #: the last iterate
    status: ShootingStatus
    message: str
    iterations: int
    norm: float  #: ‖F‖ at the last iterate
    history: list  #: ‖F‖ at every iterate, starting with the guess
    evaluations: int  #: trajectory evaluations


def newton_step(J: np.ndarray, F: np.ndarray):
    """``Del = −J⁺F`` and the reciprocal condition of ``J``; ``Del`` is None when singular.

    Square systems use an LU factorisation with LAPACK's 1-norm condition estimate (cheaper
    than an SVD on the hot path); others the minimum-norm least-squares step of an SVD.
    """
    if J.shape[0] == J.shape[1]:
        delta, rcond = _lu_step(J, F)
        if delta is None and np.all(np.isfinite(J)):
            # the same system with rows and columns equilibrated (by powers of 2, exactly):
            # the step is unchanged, and its accuracy is governed by this condition.  The
            # combined BVP mixes rows and unknowns of the states and of the co-states, whose
            # units differ by 1/(|b| umax)²: in units of 1e-12 a regular Jacobian had a raw
            # rcond of 6.6e-24 (fuzz seed 198, certified in unit units)
            rows, columns = equilibration(J)
            scaled, rcond = _lu_step(J * rows[:, None] * columns, F * rows)
            if scaled is not None:
                return scaled * columns, rcond
        return delta, rcond
    U, sigma, Vt = np.linalg.svd(J, full_matrices=False)
    rcond = float(sigma[-1] / sigma[0]) if sigma[0] > 0 else 0.0
    if not rcond > SINGULAR_RCOND:
        return None, rcond
    return -(Vt.T @ ((U.T @ F) / sigma)), rcond


def _lu_step(J: np.ndarray, F: np.ndarray):
    """The square case of :func:`newton_step`: LU and LAPACK's 1-norm condition estimate."""
    from scipy.linalg import lapack

    lu, pivots, info = lapack.dgetrf(J)
    if info > 0:
        return None, 0.0
    rcond, _ = lapack.dgecon(lu, float(np.abs(J).sum(axis=0).max()), norm="1")
    if not rcond > SINGULAR_RCOND:
        return None, float(rcond)
    solution, _ = lapack.dgetrs(lu, pivots, -F)
    return solution, float(rcond)


def _conditioned_step(J: np.ndarray, F: np.ndarray,
                      basis: Callable[[], np.ndarray | None] | np.ndarray | None):
    """:func:`newton_step`, and when ``J`` looks singular, the step of the same equations
    taken in the rows ``basis()`` gives (a basis that separates the modes), each row
    equilibrated: the Newton step of a square system is unchanged by such a change of rows,
    its conditioning is not."""
    delta, rcond = newton_step(J, F)
    if delta is not None or basis is None:
        return delta, rcond
    rows = basis() if callable(basis) else basis
    if rows is None or rows.shape[1] != J.shape[0]:
        return delta, rcond
    M, G = rows @ J, rows @ F
    norms = np.linalg.norm(M, axis=1)
    if not np.all(norms > 0):
        return delta, rcond
    better, better_rcond = newton_step(M / norms[:, None], G / norms)
    return (better, better_rcond) if better is not None else (delta, rcond)


def damped_newton(residual, complete_jacobian, z, edges: int, *, step, tol, max_iter,
                   what: str, levels,
                   rows: Callable[[], np.ndarray | None] | np.ndarray | None = None,
                   floor: float = 0.0,
                   floor_of: Callable[[np.ndarray], float] | None = None):
    """Damped Newton with the safeguards of :func:`shoot`.

    ``z[:edges]`` are ``(t_1, …, t_N, tf)`` and must stay ordered in ``(0, tf)``; any further
    entries (co-states) are free.  ``residual(z, want_jacobian)`` returns ``(F, J or None,
    evaluations)``; ``complete_jacobian(z, F)`` supplies ``J`` when the residual did not.
    ``rows`` (optional: an array, or a callable giving one) is a square basis in which a
    singular-looking ``J`` is tried again (:func:`_conditioned_step`); a callable is called
    only then.  ``floor`` is the residual's rounding level: a converged iterate at or below
    it is not polished (nothing is left to gain, and each chord step costs an evaluation).
    ``floor_of(z)`` (optional) is the rounding level of the residual along the trajectory of
    ``z``: where Newton stops making progress (no decrease, or the iteration limit) at or
    below it, the iterate has converged as far as double precision resolves, even when
    ``tol`` is below that.
    """

    def at_floor(z, norm: float, iteration: int) -> NewtonOutcome | None:
        if floor_of is None or not norm <= 1e6 * tol or not norm <= floor_of(z):
            return None
        return NewtonOutcome(
            z, ShootingStatus.CONVERGED,
            f"converged to the rounding floor: {what} = {norm:.1e} (the tolerance, {tol:.0e}, "
            "is below what double precision resolves along this trajectory)",
            iteration, norm, history, evaluations)

    try:
        F, J, evaluations = residual(z, True)
    except IntegrationError as exc:
        return NewtonOutcome(z, ShootingStatus.INTEGRATION_FAILED,
                             f"the guess cannot be followed: {exc}; try another guess", 0,
                             float("inf"), [], 1)
    norm = float(np.linalg.norm(F))
    history = [norm]

    def times_ordered(trial):
        return np.all(np.diff(np.concatenate([[0.0], trial[:edges]])) > 0)

    for iteration in range(int(max_iter) + 1):
        check_budget("the Newton iterations")
        if norm <= tol:
            # polish: up to two chord steps with the last Jacobian, kept only if they help,
            # take the residual from `tol` down to the rounding floor at almost no cost
            for _ in range(_POLISH_STEPS if norm > floor else 0):
                trial = z - np.linalg.lstsq(J, F, rcond=None)[0]
                if not times_ordered(trial):
                    break
                try:
                    F_trial, _, used = residual(trial, False)
                except IntegrationError:
                    break
                evaluations += used
                norm_trial = float(np.linalg.norm(F_trial))
                if not norm_trial < norm:
                    break
                z, F, norm = trial, F_trial, norm_trial
                history.append(norm)
            return NewtonOutcome(z, ShootingStatus.CONVERGED,
                                 f"converged: {what} = {norm:.1e} <= tol = {tol:.0e}",
                                 iteration, norm, history, evaluations)
        if iteration == max_iter:
            break
        delta, rcond = _conditioned_step(J, F, rows)
        if delta is None:
            message = (f"singular Jacobian (reciprocal condition {rcond:.1e}) at iteration "
                       f"{iteration}: switch times are merging or an arc is vanishing; try "
                       "fewer switches or another guess")
            return NewtonOutcome(z, ShootingStatus.SINGULAR, message, iteration, norm, history,
                                 evaluations)
        # fraction to the boundary: every arc keeps at least (1 - _MAX_SHRINK) of its length
        arcs = np.diff(np.concatenate([[0.0], z[:edges]]))
        arc_change = np.diff(np.concatenate([[0.0], delta[:edges]]))
        shrinking = arc_change < 0
        alpha = step
        if np.any(shrinking):
            limits = -_MAX_SHRINK * arcs[shrinking] / arc_change[shrinking]
            alpha = min(alpha, float(np.min(limits)))
        for _ in range(_MAX_HALVINGS):
            trial = z + alpha * delta
            # an exact Jacobian comes almost free with the residual; keep it for the next step
            try:
                F_trial, J_trial, used = residual(trial, False)
            except IntegrationError:  # the trial trajectory blew up: a shorter step
                evaluations += 1
                alpha *= 0.5
                continue
            evaluations += used
            norm_trial = float(np.linalg.norm(F_trial))
            if norm_trial < norm:
                break
            alpha *= 0.5
        else:
            if (settled := at_floor(z, norm, iteration)) is not None:
                return settled
            message = (f"no decrease of {what} = {norm:.1e} along the Newton direction at "
                       f"iteration {iteration}: the switching structure (levels "
                       f"{np.asarray(levels).tolist()}) may be wrong or the guess too far; try "
                       "another structure or guess, or a looser `tol` if this is the rounding "
                       "floor")
            return NewtonOutcome(z, ShootingStatus.NO_DECREASE, message, iteration, norm,
                                 history, evaluations)
        z = trial
        arcs = np.diff(np.concatenate([[0.0], z[:edges]]))
        if np.min(arcs) < _VANISHED_ARC * z[edges - 1]:
            k = int(np.argmin(arcs))
            message = (f"arc {k + 1} shrank to {arcs[k]:.1e} s: its switches merge, so the "
                       "optimum has fewer switches than this structure; remove two switches or "
                       "try another guess")
            return NewtonOutcome(z, ShootingStatus.ARC_VANISHED, message, iteration + 1,
                                 norm_trial, history, evaluations)
        F, norm = F_trial, norm_trial
        if J_trial is None:
            try:
                J_trial, used = complete_jacobian(z, F)
            except IntegrationError as exc:  # a difference step left the integrable region
                return NewtonOutcome(z, ShootingStatus.INTEGRATION_FAILED,
                                     f"the Jacobian could not be formed at iteration "
                                     f"{iteration}: {exc}; try another guess", iteration + 1,
                                     norm, history, evaluations)
            evaluations += used
        J = J_trial
        history.append(norm)
    if (settled := at_floor(z, norm, int(max_iter))) is not None:
        return settled
    message = (f"no convergence in {max_iter} iterations ({what} = {norm:.1e}); raise "
               "`max_iter`, use step ρ = 1, or try another guess")
    return NewtonOutcome(z, ShootingStatus.MAX_ITERATIONS, message, int(max_iter), norm, history,
                         evaluations)
