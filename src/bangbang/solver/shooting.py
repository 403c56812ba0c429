"""The state boundary-value problem: damped Newton on the switch times (the paper's Steps 1–7).

Unknowns ``z = (t_1, …, t_N, tf)``; equations ``F(z) = x(tf; z) - xf``; iteration
``Del = -J⁻¹ F``, ``z ← z + ρ·Del`` until ``‖F‖₂ <= tol``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..core.contracts import Problem
from ..core.errors import InputError
from ..core.records import condition_count, end_residual
from ..core.settings import Settings
from ..core.threads import owns_blas_threads
from .newton import ShootingStatus, damped_newton

__all__ = ["ShootingResult", "end_conditions", "maneuver_size", "shoot", "shoot_extremal"]


@dataclass
class ShootingResult:
    """Outcome of :func:`shoot`.

    Attributes
    ----------
    converged : bool
        ``‖F‖₂ <= tol`` was reached.
    status : ShootingStatus
        ``CONVERGED`` (0), ``MAX_ITERATIONS`` (1), ``SINGULAR`` (2) Jacobian, ``NO_DECREASE``
        (3) along the Newton direction, ``ARC_VANISHED`` (4), ``INTEGRATION_FAILED`` (5);
        for a solve with no shooting: ``UNREACHABLE`` (6), ``OUT_OF_TIME`` (7) before any
        start ended, ``NO_START`` (8) when none could be formed.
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
        Number of trajectory evaluations (for the finite-difference Jacobian these dominate;
        reported as the solution JSON's ``trajectory_evaluations``).
    jacobian : str
        ``"exact"`` or ``"fd"``.
    costate0 : ndarray or None
        ``λ(0)`` of the combined state and co-state BVP (:func:`shoot_extremal` only).
    """

    converged: bool
    status: ShootingStatus
    message: str
    levels: np.ndarray
    switch_times: np.ndarray
    final_time: float
    iterations: int
    residual_norm: float
    history: list = field(default_factory=list)
    evaluations: int = 0
    jacobian: str = "exact"
    costate0: np.ndarray | None = None


def end_conditions(problem: Problem, x_final: np.ndarray) -> np.ndarray:
    """The end conditions ``x(tf) − xf``, or ``C x(tf) − d`` for a target set."""
    return end_residual(problem, x_final)


def maneuver_size(problem: Problem) -> float:
    """``‖xf − x0‖``, or ``‖C x0 − d‖`` for a target set: the scale of the end conditions."""
    return float(np.linalg.norm(end_conditions(problem, problem.x0)))


#: The end conditions' rounding level, in units of ``eps·max(‖x0‖, ‖xf‖, ‖xf − x0‖)``: on the
#: benchmark grid, Newton's last quadratic step lands at 0.5-4 of them and a chord step after it
#: gains nothing measurable (1.1e-15 → 8e-16) for an evaluation.
_FLOOR_UNITS = 8.0


def _rounding_floor(problem: Problem, maneuver: float) -> float:
    """The residual below which a converged shooting is not polished further
    (``maneuver``: :func:`maneuver_size`)."""
    if problem.target is not None:
        return 0.0  # a target set's residual has its own scale: always polish
    size = max(float(np.linalg.norm(problem.x0)), float(np.linalg.norm(problem.xf)), maneuver)
    return _FLOOR_UNITS * float(np.finfo(float).eps) * size


def _trajectory_floor(problem: Problem, levels):
    """``z ↦`` the rounding level of ``x(tf)`` composed from the arcs of ``z`` (linear
    dynamics): :data:`_FLOOR_UNITS` · eps · ``Σ_k ‖Φ(tf, t_{k+1})‖ (‖Φ_k‖ ‖x_k‖ + ‖g_k‖)``
    over the arc maps ``x_{k+1} = Φ_k x_k + g_k``; consulted only where Newton stalls.
    Long arcs of a rigid body have terms far above the maneuver (seed 36 of the fuzz
    generator's unit-scale sample: ‖g‖ = 4500 and ‖x‖ = 790 for a maneuver of 52 over 197 s,
    so x(tf) is good to ~1e-9 while tol asks 5e-11; Newton met it in unit units by luck and
    stalled in others)."""
    n = problem.n
    eps = float(np.finfo(float).eps)

    def floor_of(z):
        durations = np.diff(np.concatenate([[0.0], z]))
        nodes, maps = problem.dynamics.propagate(problem.x0, levels, durations)
        terms = (np.abs(maps[:, :n, :n]).sum(axis=2).max(axis=1)
                 * np.abs(nodes[:-1]).max(axis=1) + np.abs(maps[:, :n, n]).max(axis=1))
        # each arc's rounding is carried to tf by the later arcs' transitions
        later, carried = np.eye(n), 0.0
        for k in range(len(terms) - 1, -1, -1):
            carried += float(np.abs(later).sum(axis=1).max()) * float(terms[k])
            later = later @ maps[k][:n, :n]
        return _FLOOR_UNITS * eps * carried

    return floor_of


def _evaluate(problem: Problem, levels, z, method, fd_step, residual=None):
    """Residual at ``z`` and, for ``method`` "exact" or "fd", the Jacobian (else None)."""
    evaluations = 0
    J = None
    if residual is None or method == "exact":
        edges = np.concatenate([[0.0], z])
        x_final, J = problem.dynamics.endpoint(
            problem.x0, levels, edges, jacobian=method == "exact"
        )
        residual = end_conditions(problem, x_final)
        if J is not None and problem.target is not None:
            J = problem.target.jacobian(x_final) @ J
        evaluations += 1
    if method == "fd":
        # the paper's Eq. 16: J_ij ≈ (F_i(z + h e_j) - F_i(z)) / h
        J = np.empty((len(residual), len(z)))
        for j in range(len(z)):
            shifted = z.copy()
            shifted[j] += fd_step
            x_shift, _ = problem.dynamics.endpoint(
                problem.x0, levels, np.concatenate([[0.0], shifted]), jacobian=False
            )
            J[:, j] = (end_conditions(problem, x_shift) - residual) / fd_step
        evaluations += len(z)
    return residual, J, evaluations


@owns_blas_threads(size=lambda problem, *args, **kwargs: problem.n)
def shoot(
    problem: Problem,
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
        Closed-form Jacobian  or forward differences (the paper's Eq. 16).
    step : float
        The paper's step size ``ρ ∈ (0, 1]`` (Step 6); a step that does not decrease ``‖F‖``
        is further halved.
    tol : float
        Stop when ``‖x(tf) - xf‖₂ <= tol · ‖xf - x0‖₂`` (Step 7, relative to the maneuver, so a
        problem and the same problem in other units converge alike).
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
    Settings(jacobian, step, tol, max_iter, fd_step)  # validates, with the messages of solve()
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

    def residual(trial, want_jacobian):
        method = jacobian if want_jacobian else ("exact" if jacobian == "exact" else None)
        return _evaluate(problem, levels, trial, method, fd_step)

    def complete_jacobian(trial, F):
        _, J, used = _evaluate(problem, levels, trial, "fd", fd_step, residual=F)
        return J, used

    # relative to the maneuver: an absolute bound passes a tiny problem at its guess and
    # stops a huge one above its rounding floor
    scale = maneuver_size(problem)
    # the end conditions in modal rows, for a Jacobian that unstable or fast modes make look
    # singular (linear problems with a target point; an eigendecomposition, made only then)
    dynamics = problem.dynamics
    rows = ((lambda: dynamics.modal_rows)
            if problem.is_linear and problem.target is None else None)
    outcome = damped_newton(residual, complete_jacobian, z, len(z), step=step, tol=tol * scale,
                             max_iter=max_iter, what="‖x(tf) - xf‖", levels=levels, rows=rows,
                             floor=_rounding_floor(problem, scale),
                             floor_of=(_trajectory_floor(problem, levels)
                                       if problem.is_linear and problem.target is None
                                       else None))
    z = outcome.z
    return ShootingResult(
        converged=outcome.status == ShootingStatus.CONVERGED, status=outcome.status,
        message=outcome.message, levels=levels, switch_times=z[:-1].copy(),
        final_time=float(z[-1]), iterations=outcome.iterations, residual_norm=outcome.norm,
        history=outcome.history, evaluations=outcome.evaluations, jacobian=jacobian,
    )


def shoot_extremal(
    problem: Problem,
    levels,
    switch_times,
    final_time: float,
    costate0,
    *,
    step: float = 1.0,
    tol: float = 1e-12,
    max_iter: int = 100,
) -> ShootingResult:
    """Solve the combined state and co-state BVP (linear problems).

    Unknowns ``(t_1 … t_N, tf, λ(0))``; equations ``x(tf) = xf`` (n), ``φ(t_i) = 0`` (N) and
    ``H(tf) = 0`` (1): square for any number of switches, so it serves structures with more
    switches than ``n - 1``, where the state BVP alone is under-determined .
    The Jacobian is exact: ``∂φ(t_i)/∂t_i = φ'(t_i) = −Bᵀ Aᵀ λ(t_i)``,
    ``∂φ(t_i)/∂λ(0) = Bᵀ Ψ(t_i)``, ``∂H/∂t_j = λ(tf)ᵀ A ∂x(tf)/∂t_j``, ``∂H/∂tf = 0``,
    ``∂H/∂λ(0) = (A x(tf) + B u_{N+1})ᵀ Ψ(tf)``.

    For nonlinear problems (one input, a control set, or a target set) see
    :func:`_nonlinear_extremal`: the same square system with the ties
    ``λ(t_i)ᵀ(f(x, u_i) − f(x, u_{i+1})) = 0`` at the switches.

    Returns
    -------
    ShootingResult
        With ``costate0`` set; ``residual_norm`` is the norm of all equations, each block
        relative (the end conditions over the maneuver's size, ``φ(t_i)`` times the control's
        range).
    """
    if not problem.is_linear:
        return _nonlinear_extremal(problem, levels, switch_times, final_time, costate0,
                                   step=step, tol=tol, max_iter=max_iter)
    dyn = problem.dynamics
    A, B = dyn.A, dyn.B
    levels, z = _extremal_unknowns(problem, levels, switch_times, final_time, costate0)
    switches, n = len(levels) - 1, problem.n
    # every block relative, as in the nonlinear BVP: the end conditions by the maneuver's
    # size, φ(t_i) by the control's range (φ·Δu is in H's unit).  Raw, the blocks' units
    # differ by 1/(|b| umax)² and in units of 1e-12 the norm was all φ and no state (fuzz seed
    # 198: no convergence in 100 iterations, certified in unit units)
    size = maneuver_size(problem)
    width = float(np.max(levels) - np.min(levels)) or 1.0

    def residual(trial, want_jacobian):
        edges = np.concatenate([[0.0], trial[: switches + 1]])
        lam0 = trial[switches + 1 :]
        x_final, Jx = dyn.endpoint(problem.x0, levels, edges)
        psi = dyn.costate_transition(edges[1:])  # at every switch and at tf
        lam = psi @ lam0
        f_final = A @ x_final + B * levels[-1]
        G = np.concatenate([(x_final - problem.xf) / size, (lam[:-1] @ B) * width,
                            [1.0 + lam[-1] @ f_final]])
        J = np.zeros((n + switches + 1, switches + 1 + n))
        J[:n, : switches + 1] = Jx / size
        J[n : n + switches, :switches] = np.diag(-(lam[:-1] @ A) @ B) * width
        J[n : n + switches, switches + 1 :] = (B @ psi[:-1]) * width
        J[-1, :switches] = (lam[-1] @ A) @ Jx[:, :switches]
        J[-1, switches + 1 :] = f_final @ psi[-1]
        return G, J, 1

    outcome = damped_newton(residual, None, z, switches + 1, step=step, tol=tol,
                             max_iter=max_iter,
                             what="‖(x(tf) - xf, φ(t_i) Δu, H)‖ (relative)", levels=levels)
    return _extremal_result(outcome, levels, "exact")


def _extremal_rows(problem: Problem, levels, edges, costate0):
    """The combined BVP's equations of a nonlinear problem at one trial, and what their
    Jacobian needs: ``(G, J_costate, J_end)``.

    ``G = (end conditions / size, transversality, ties, H(tf))``: the end conditions are
    divided by the maneuver's size so every block is relative (the ties and ``H`` are in
    ``H``'s own unit, where ``H = 1 + λᵀf``).  ``λ(t) = Φ(t, 0)^{-T} λ(0)`` is linear in
    ``λ(0)``, so ``∂G/∂λ(0)`` is exact; so is ``∂x(tf)/∂(t, tf)`` from the same maps.
    """
    dyn = problem.dynamics
    nodes, maps = dyn.transition_nodes(problem.x0, levels, edges)
    size = maneuver_size(problem)
    x_final, final_map = nodes[-1], maps[-1]
    switches = len(levels) - 1
    jumps = np.array([dyn.rhs(nodes[i], levels[i - 1]) - dyn.rhs(nodes[i], levels[i])
                      for i in range(1, switches + 1)]).reshape(switches, -1)
    f_final = dyn.rhs(x_final, levels[-1])
    # rows r with r·λ(0) = λ(t)ᵀ v: r = Φ(t, 0)^{-1} v
    tie_rows = np.array([np.linalg.solve(maps[i], jumps[i - 1])
                         for i in range(1, switches + 1)]).reshape(switches, -1)
    h_row = np.linalg.solve(final_map, f_final)
    end = end_conditions(problem, x_final) / size
    blocks: list[np.ndarray] = [end]
    costate_blocks = [np.zeros((len(end), problem.n))]
    if problem.target is not None:
        free = problem.target.free_directions_at(x_final)  # Nᵀ λ(tf) = 0
        transversal = np.linalg.solve(final_map, free).T
        blocks.append(transversal @ costate0)
        costate_blocks.append(transversal)
    blocks += [tie_rows @ costate0, np.array([1.0 + h_row @ costate0])]
    costate_blocks += [tie_rows, h_row[None, :]]
    # ∂x(tf)/∂t_i = Φ(tf, t_i) Δf_i, ∂x(tf)/∂tf = f(x(tf), u_{N+1})
    dx = np.column_stack([final_map @ row for row in tie_rows] + [f_final])
    if problem.target is not None:
        dx = problem.target.jacobian(x_final) @ dx
    return np.concatenate(blocks), np.vstack(costate_blocks), dx / size


def _nonlinear_extremal(problem: Problem, levels, switch_times, final_time: float, costate0,
                        *, step: float, tol: float, max_iter: int,
                        fd_step: float = 1e-7) -> ShootingResult:
    """The combined state and co-state BVP of a nonlinear problem (see :func:`shoot_extremal`).

    Columns for ``λ(0)`` and the end conditions' columns are exact; the ties' and ``H``'s
    dependence on the times is taken by forward differences of step ``fd_step · tf`` (their
    exact form needs the second derivatives of ``f``).  The arcs are integrated to 1e-12, so
    the differences carry about five digits: enough for Newton to converge, linearly at worst.
    """
    levels, z = _extremal_unknowns(problem, levels, switch_times, final_time, costate0)
    switches, n = len(levels) - 1, problem.n
    ends = condition_count(problem)

    def edges_of(trial):
        return np.concatenate([[0.0], trial[: switches + 1]])

    def residual(trial, want_jacobian):
        G, costate_part, dx = _extremal_rows(problem, levels, edges_of(trial),
                                             trial[switches + 1:])
        if not want_jacobian:
            return G, None, 1
        J, used = complete(trial, G, (costate_part, dx))
        return G, J, 1 + used

    def complete(trial, G, parts=None):
        if parts is None:
            _, costate_part, dx = _extremal_rows(problem, levels, edges_of(trial),
                                                 trial[switches + 1:])
        else:
            costate_part, dx = parts
        J = np.zeros((len(G), switches + 1 + n))
        J[:, switches + 1:] = costate_part
        J[:ends, : switches + 1] = dx
        h = fd_step * max(float(trial[switches]), 1e-300)
        for j in range(switches + 1):
            shifted = trial.copy()
            shifted[j] += h
            if j < switches and shifted[j] >= shifted[j + 1]:
                shifted[j] -= 2 * h  # stay ordered: a backward difference
            G_shift = _extremal_rows(problem, levels, edges_of(shifted),
                                     shifted[switches + 1:])[0]
            J[ends:, j] = (G_shift[ends:] - G[ends:]) / (shifted[j] - trial[j])
        return J, switches + 1 + (parts is None)

    outcome = damped_newton(residual, complete, z, switches + 1, step=step, tol=tol,
                            max_iter=max_iter,
                            what="‖(x(tf) - xf, ties, H)‖ (relative)", levels=levels)
    return _extremal_result(outcome, levels, "exact+fd")


def _extremal_unknowns(problem: Problem, levels, switch_times, final_time: float, costate0):
    """The levels and the unknowns ``(t_1 … t_N, tf, λ(0))`` of a combined BVP, checked."""
    levels = np.array(levels, dtype=float)
    z = np.concatenate([np.asarray(switch_times, dtype=float), [float(final_time)],
                        np.asarray(costate0, dtype=float)])
    if len(z) != len(levels) + problem.n:
        raise InputError("`switch_times` and `costate0` do not match `levels` and the states")
    return levels, z


def _extremal_result(outcome, levels: np.ndarray, jacobian: str) -> ShootingResult:
    """The :class:`ShootingResult` of a combined BVP's Newton outcome."""
    z, switches = outcome.z, len(levels) - 1
    return ShootingResult(
        converged=outcome.status == ShootingStatus.CONVERGED, status=outcome.status,
        message=outcome.message, levels=levels, switch_times=z[:switches].copy(),
        final_time=float(z[switches]), iterations=outcome.iterations,
        residual_norm=outcome.norm, history=outcome.history,
        evaluations=outcome.evaluations, jacobian=jacobian, costate0=z[switches + 1:].copy(),
    )
