"""The state boundary-value problem: damped Newton on the switch times (the paper's Steps 1–7).

Unknowns ``z = (t_1, …, t_N, tf)``; equations ``F(z) = x(tf; z) - xf``; iteration
``Del = -J⁻¹ F``, ``z ← z + ρ·Del`` until ``‖F‖₂ <= tol``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .errors import InputError

__all__ = ["ShootingResult", "shoot"]

#: Each Newton step may shrink an arc by at most this fraction, so switch times stay ordered
#: inside (0, tf) whatever the Newton direction (a fraction-to-the-boundary rule).
_MAX_SHRINK = 0.9
#: ``σ_min/σ_max`` of the Jacobian below this is numerically singular: at 1e-13 the Newton
#: step carries no correct digit in double precision.
_SINGULAR_RCOND = 1e-13
#: An arc shorter than this fraction of tf has vanished: two switches are merging.
_VANISHED_ARC = 1e-12
_MAX_HALVINGS = 40
_POLISH_STEPS = 2

CONVERGED, MAX_ITERATIONS, SINGULAR, NO_DECREASE, ARC_VANISHED = range(5)


@dataclass
class ShootingResult:
    """Outcome of :func:`shoot`.

    Attributes
    ----------
    converged : bool
        ``‖F‖₂ <= tol`` was reached.
    status : int
        0 converged, 1 iteration limit, 2 singular Jacobian, 3 no decrease along the Newton
        direction, 4 an arc vanished.
    message : str
        What happened and, on failure, what to try.
    levels, switch_times, final_time
        The structure and the last iterate.
    iterations : int
        Newton iterations taken.
    residual_norm : float
        ``‖x(tf) - xf‖₂`` at the last iterate.
    history : list of float
        ``‖F‖₂`` at every iterate, starting with the guess.
    evaluations : int
        Number of trajectory evaluations (for the finite-difference Jacobian these dominate).
    """

    converged: bool
    status: int
    message: str
    levels: np.ndarray
    switch_times: np.ndarray
    final_time: float
    iterations: int
    residual_norm: float
    history: list = field(default_factory=list)
    evaluations: int = 0
    jacobian: str = "exact"


def _evaluate(problem, levels, z, method, fd_step, residual=None):
    """Residual at ``z`` and, for ``method`` "exact" or "fd", the Jacobian (else None)."""
    evaluations = 0
    J = None
    if residual is None or method == "exact":
        edges = np.concatenate([[0.0], z])
        x_final, J = problem.dynamics.endpoint(
            problem.x0, levels, edges, jacobian=method == "exact"
        )
        residual = x_final - problem.xf
        evaluations += 1
    if method == "fd":
        # the paper's Eq. 16: J_ij ≈ (F_i(z + h e_j) - F_i(z)) / h
        J = np.empty((problem.n, len(z)))
        for j in range(len(z)):
            shifted = z.copy()
            shifted[j] += fd_step
            x_shift, _ = problem.dynamics.endpoint(
                problem.x0, levels, np.concatenate([[0.0], shifted]), jacobian=False
            )
            J[:, j] = (x_shift - problem.xf - residual) / fd_step
        evaluations += len(z)
    return residual, J, evaluations


def shoot(
    problem,
    levels,
    switch_times,
    final_time: float,
    *,
    jacobian: str = "exact",
    step: float = 1.0,
    tol: float = 1e-12,
    max_iter: int = 100,
    fd_step: float = 1e-7,
) -> ShootingResult:
    """Solve the state BVP for the switch times and the final time.

    Parameters
    ----------
    problem : TimeOptimalProblem
        Dynamics and boundary conditions.
    levels : array_like, shape (N + 1,)
        Control level of each arc (fixed during the iteration).
    switch_times : array_like, shape (N,)
        Initial guess, strictly increasing in ``(0, final_time)``.
    final_time : float
        Initial guess of ``tf``.
    jacobian : {"exact", "fd"}
        Closed-form Jacobian (DESIGN.md §1) or forward differences (the paper's Eq. 16).
    step : float
        The paper's step size ``ρ ∈ (0, 1]`` (Step 6); a step that does not decrease ``‖F‖``
        is further halved.
    tol : float
        Stop when ``‖x(tf) - xf‖₂ <= tol`` (Step 7).
    max_iter : int
        Iteration limit.
    fd_step : float
        Finite-difference step ``h`` (with ``jacobian="fd"``).

    Returns
    -------
    ShootingResult

    Notes
    -----
    When the number of unknowns differs from the number of states the Newton step is the
    least-squares (minimum-norm) solution of ``J Del = -F``.

    References
    ----------
    The paper, Section 1.2, Steps 1–7 and Eq. 16.
    """
    if jacobian not in ("exact", "fd"):
        raise InputError(f"`jacobian` must be 'exact' or 'fd', got {jacobian!r}")
    if not (np.isfinite(step) and 0 < step <= 1):
        raise InputError(f"`step` (ρ) must be in (0, 1], got {step}")
    if not (np.isfinite(tol) and tol > 0):
        raise InputError(f"`tol` must be positive, got {tol}")
    if not (np.isfinite(fd_step) and fd_step > 0):
        raise InputError(f"`fd_step` (h) must be positive, got {fd_step}")
    if int(max_iter) < 1:
        raise InputError(f"`max_iter` must be at least 1, got {max_iter}")
    levels = np.array(levels, dtype=float)
    z = np.append(np.array(switch_times, dtype=float), float(final_time))
    if len(levels) != len(z):
        raise InputError(
            f"`levels` must have one more entry than `switch_times`: got {len(levels)} levels"
            f" and {len(z) - 1} switch times"
        )
    if not np.all(np.isfinite(z)) or np.any(np.diff(np.concatenate([[0.0], z])) <= 0):
        raise InputError(
            "the guess must have strictly increasing switch times inside (0, final_time), got "
            f"switch_times={z[:-1].tolist()}, final_time={z[-1]}"
        )

    F, J, evaluations = _evaluate(problem, levels, z, jacobian, fd_step)
    norm = float(np.linalg.norm(F))
    history = [norm]

    def result(status, message, iterations):
        return ShootingResult(
            converged=status == CONVERGED,
            status=status,
            message=message,
            levels=levels,
            switch_times=z[:-1].copy(),
            final_time=float(z[-1]),
            iterations=iterations,
            residual_norm=norm,
            history=history,
            evaluations=evaluations,
            jacobian=jacobian,
        )

    for iteration in range(int(max_iter) + 1):
        if norm <= tol:
            # polish: up to two chord steps with the last Jacobian, kept only if they help,
            # take the residual from `tol` down to the rounding floor at almost no cost
            for _ in range(_POLISH_STEPS):
                trial = z - np.linalg.lstsq(J, F, rcond=None)[0]
                if np.any(np.diff(np.concatenate([[0.0], trial])) <= 0):
                    break
                F_trial, _, used = _evaluate(problem, levels, trial, None, fd_step)
                evaluations += used
                norm_trial = float(np.linalg.norm(F_trial))
                if not norm_trial < norm:
                    break
                z, F, norm = trial, F_trial, norm_trial
                history.append(norm)
            return result(
                CONVERGED, f"converged: ‖x(tf) - xf‖ = {norm:.1e} <= tol = {tol:.0e}", iteration
            )
        if iteration == max_iter:
            break
        U, sigma, Vt = np.linalg.svd(J, full_matrices=False)
        if sigma[-1] <= _SINGULAR_RCOND * sigma[0]:
            return result(
                SINGULAR,
                f"singular Jacobian (σ_min/σ_max = {sigma[-1] / sigma[0]:.1e}) at iteration "
                f"{iteration}: switch times are merging or an arc is vanishing; try fewer "
                "switches or another guess",
                iteration,
            )
        delta = -(Vt.T @ ((U.T @ F) / sigma))
        # fraction to the boundary: every arc keeps at least (1 - _MAX_SHRINK) of its length
        arcs = np.diff(np.concatenate([[0.0], z]))
        arc_change = np.diff(np.concatenate([[0.0], delta]))
        shrinking = arc_change < 0
        alpha = step
        if np.any(shrinking):
            limits = -_MAX_SHRINK * arcs[shrinking] / arc_change[shrinking]
            alpha = min(alpha, float(np.min(limits)))
        for _ in range(_MAX_HALVINGS):
            trial = z + alpha * delta
            # the exact Jacobian comes almost free with the residual; keep it for the next step
            trial_method = "exact" if jacobian == "exact" else None
            F_trial, J_trial, used = _evaluate(problem, levels, trial, trial_method, fd_step)
            evaluations += used
            norm_trial = float(np.linalg.norm(F_trial))
            if norm_trial < norm:
                break
            alpha *= 0.5
        else:
            return result(
                NO_DECREASE,
                f"no decrease of ‖x(tf) - xf‖ = {norm:.1e} along the Newton direction at "
                f"iteration {iteration}: the switching structure (levels "
                f"{levels.tolist()}) may be wrong or the guess too far; try another structure "
                "or guess, or a looser `tol` if this is the rounding floor",
                iteration,
            )
        z = trial
        arcs = np.diff(np.concatenate([[0.0], z]))
        if np.min(arcs) < _VANISHED_ARC * z[-1]:
            k = int(np.argmin(arcs))
            return result(
                ARC_VANISHED,
                f"arc {k + 1} shrank to {arcs[k]:.1e} s: its switches merge, so the optimum has "
                "fewer switches than this structure; remove two switches or try another guess",
                iteration + 1,
            )
        F, norm = F_trial, norm_trial
        if jacobian == "fd":
            _, J_trial, used = _evaluate(problem, levels, z, "fd", fd_step, residual=F)
            evaluations += used
        J = J_trial
        history.append(norm)
    return result(
        MAX_ITERATIONS,
        f"no convergence in {max_iter} iterations (‖x(tf) - xf‖ = {norm:.1e}); raise "
        "`max_iter`, use step ρ = 1, or try another guess",
        int(max_iter),
    )
