"""Fuel–time and fuel costs: bang-off-bang controls, their shooting and their certificate.

For ``x' = A x + b u``, ``umin < 0 < umax`` and the cost ``tf + c ∫|u| dt`` (fuel-time, free
``tf``) or ``∫|u| dt`` with ``tf = T`` fixed (fuel, ``c = 1``), the Hamiltonian
``H = λ₀ + c|u| + λᵀ(A x + b u)`` (``λ₀ = 1`` for fuel-time, ``0`` for fuel) is minimised by

    u = umax where φ < −c,   u = 0 where |φ| < c,   u = umin where φ > c      (φ = λᵀb)

a bang-off-bang control with levels in ``{umin, 0, umax}``.  With one-signed bounds
(``0 <= umin``) ``|u| = u`` on the whole range, ``(c + φ) u`` is minimised at a bound, and the
rule is ``u = umin`` where ``φ > −c`` and ``umax`` where ``φ < −c``: bang-bang with the
switching function shifted by ``c`` (``umax <= 0``: ``u = umax`` where ``φ < c``, ``umin``
where ``φ > c``).  In every case the level minimises ``c|v| + φ v`` over the candidates
(the bounds, and 0 when it is inside them), which is how the certificate checks it.

A switch between levels ``u_k`` and ``u_{k+1}`` is where the two tie in H:
``c|u_k| + φ u_k = c|u_{k+1}| + φ u_{k+1}``, affine in ``λ(0)``.  The structure has more
unknowns than end conditions (the double integrator: two switches and tf against two
conditions), so the switch times, tf and ``λ(0)`` are solved together (the combined state and
co-state BVP, square for any structure).  The certificate checks the dead zone on every arc.

With several inputs the cost is ``c Σ_j ∫|u_j| dt``: H is separable, each input follows the
rule with its own ``φ_j = λᵀb_j``, and there is one tie per input switching at a boundary
(more ties than boundaries where inputs switch together: Gauss–Newton).

References
----------
M. Athans and P. L. Falb, *Optimal Control* (1966), Ch. 8 (fuel-optimal and fuel–time
optimal control, the double integrator); L. S. Pontryagin et al. (1962).
"""

from __future__ import annotations

import time
from typing import cast

import numpy as np

from ..core.contracts import Problem
from ..core.control import BangBang, merge_short_arcs
from ..core.errors import InputError, SolveError
from ..core.settings import Settings
from ..linear.pontryagin import LinearPontryagin
from ..linear.problem import TimeOptimalProblem
from ..starts.base import StartInfo
from .certificate import (
    BOUNDARY_TOL,
    COSTATE_RESIDUAL_TOL,
    HAMILTONIAN_TOL,
    SIMPLE_ZERO_TOL,
    TOUCH_TOL,
    Certificate,
    _stitch,
    resolved_arc,
)
from .newton import ShootingStatus, damped_newton
from .shooting import ShootingResult

__all__ = ["certify_fuel", "fuel_value", "shoot_fuel", "solve_fuel"]

#: Central part of each arc over which the dead-zone margin is measured.
_MARGIN_TRIM = 0.1


def _check_supported(problem: Problem) -> None:
    if not problem.is_linear or problem.target is not None:
        raise InputError("fuel costs are solved for linear problems with a target point")


def _bounds(problem: Problem, column: int = 0) -> tuple[float, float]:
    """``(umin, umax)`` of input ``column``."""
    return (float(np.atleast_1d(problem.umin)[column]),
            float(np.atleast_1d(problem.umax)[column]))


def _candidates(problem: Problem, column: int = 0) -> np.ndarray:
    """The values that can minimise ``c|v| + φ v`` over ``[umin, umax]`` (of input
    ``column``): the bounds, and 0 when it lies between them (``c|v| + φ v`` is convex and
    piecewise linear in ``v``)."""
    low, high = _bounds(problem, column)
    if low < 0 < high:
        return np.array([low, 0.0, high])
    return np.array([low, high])


def _pairs(levels: np.ndarray) -> np.ndarray:
    """``(boundary, input)`` for every input that switches at every boundary."""
    grid = levels.reshape(len(levels), -1)
    return np.argwhere(grid[:-1] != grid[1:])


def _ties(levels: np.ndarray, weight: float):
    """The ties of H at the switches, ``φ_j(t_i)·jump = step``: the ``(boundary, input)``
    pairs, the level jumps ``u_ij − u_{i+1,j}`` and the fuel steps
    ``c(|u_{i+1,j}| − |u_ij|)``."""
    grid = levels.reshape(len(levels), -1)
    boundary, column = _pairs(levels).T
    jumps = grid[boundary, column] - grid[boundary + 1, column]
    steps = weight * (np.abs(grid[boundary + 1, column]) - np.abs(grid[boundary, column]))
    return boundary, column, jumps, steps


def fuel_value(levels, switch_times, final_time: float) -> float:
    """``∫|u| dt`` of a piecewise-constant control (``Σ_j ∫|u_j| dt`` with several inputs)."""
    edges = np.concatenate([[0.0], np.asarray(switch_times, dtype=float), [final_time]])
    magnitude = np.abs(np.asarray(levels, dtype=float)).reshape(len(edges) - 1, -1).sum(axis=1)
    return float(np.sum(magnitude * np.diff(edges)))


def _switch_rows(context, problem: Problem, levels: np.ndarray, weight: float):
    """Rows ``r`` and right-hand sides of ``φ_j(t_i)(u_ij − u_{i+1,j}) = c(|u_{i+1,j}| −
    |u_ij|)`` (the tie of H at each switch of each input) and of ``H(tf) = 0``:
    ``fᵀΨ(tf) λ(0) = −1 − c Σ_j |u_Nj|``."""
    n = problem.n
    B = np.asarray(problem.dynamics.B).reshape(n, -1)
    boundary, column, jumps, rhs = _ties(levels, weight)
    rows = np.einsum("ka,kab->kb", B.T[column], context.transitions[1 + boundary]) * jumps[
        :, None]
    f_final = problem.dynamics.rhs(context.nodes[-1], levels[-1])
    h_row = f_final @ context.transitions[-1]
    return rows.reshape(len(jumps), n), rhs, h_row, -1.0 - weight * float(
        np.sum(np.abs(levels.reshape(len(levels), -1)[-1])))


def shoot_fuel(problem: Problem, levels, switch_times, final_time: float, costate0, *,
               step: float = 1.0, tol: float = 1e-12, max_iter: int = 100) -> ShootingResult:
    """Solve the combined BVP of a bang-off-bang structure.

    Unknowns ``(t_1 … t_N, tf, λ(0))`` for fuel-time, ``(t_1 … t_N, λ(0))`` for fuel (tf is
    the horizon); equations ``x(tf) = xf``, the tie of H at every switch and, for fuel-time,
    ``H(tf) = 0``.  The Jacobian is exact: ``∂/∂t_i [φ(t_i) Δu_i] = φ'(t_i) Δu_i`` with
    ``φ' = −bᵀAᵀλ``, ``∂/∂λ(0) = Δu_i bᵀΨ(t_i)``, and the H row as in
    :func:`bangbang.solver.shooting.shoot_extremal`.

    Returns
    -------
    ShootingResult
        With ``costate0`` set.
    """
    _check_supported(problem)
    cost = problem.cost
    dyn = problem.dynamics
    A, B, n = dyn.A, dyn.B, problem.n
    levels = np.asarray(levels, dtype=float)
    switches = len(levels) - 1
    free_time = cost.kind == "fuel-time"
    weight = cost.weight
    horizon = 0.0 if free_time else float(cost.horizon)
    times = np.asarray(switch_times, dtype=float)
    z = np.concatenate([times, [float(final_time)] if free_time else [],
                        np.asarray(costate0, dtype=float)])
    timing = switches + (1 if free_time else 0)  # the unknowns that are times
    # one tie per input switching at each boundary (simultaneous switches: more ties than
    # boundaries, solved in the least-squares sense by Gauss–Newton)
    Bm = np.asarray(B).reshape(n, -1)
    boundary, column, jumps, cost_steps = _ties(levels, weight)
    last_fuel = weight * float(np.sum(np.abs(levels.reshape(switches + 1, -1)[-1])))
    ties_count = len(jumps)

    def residual(trial, want_jacobian):
        tf = trial[switches] if free_time else horizon
        edges = np.concatenate([[0.0], trial[:switches], [tf]])
        lam0 = trial[timing:]
        x_final, Jx = dyn.endpoint(problem.x0, levels, edges)
        psi = dyn.costate_transition(edges[1:])
        lam = psi @ lam0
        f_final = dyn.rhs(x_final, levels[-1])
        phi = lam[:-1] @ Bm  # (switches, inputs)
        ties = phi[boundary, column] * jumps - cost_steps
        rows = [x_final - problem.xf, ties]
        if free_time:
            rows.append([1.0 + last_fuel + lam[-1] @ f_final])
        G = np.concatenate(rows)
        J = np.zeros((len(G), len(trial)))
        J[:n, :switches] = Jx[:, :switches]
        if free_time:
            J[:n, switches] = Jx[:, switches]
        slopes = -((lam[:-1] @ A) @ Bm)  # φ_j' = −b_jᵀAᵀλ
        J[n + np.arange(ties_count), boundary] = slopes[boundary, column] * jumps
        J[n:n + ties_count, timing:] = np.einsum(
            "ka,kab->kb", Bm.T[column], psi[boundary]) * jumps[:, None]
        if free_time:
            J[-1, :switches] = (lam[-1] @ A) @ Jx[:, :switches]
            J[-1, timing:] = f_final @ psi[-1]
        return G, J, 1

    # relative to the maneuver and to H's own unit (the 1 in H), as the other shootings
    scale = max(float(np.linalg.norm(problem.xf - problem.x0)), 1e-300)
    outcome = damped_newton(residual, None, z, timing, step=step, tol=tol * max(scale, 1.0)
                            if free_time else tol * scale,
                            max_iter=max_iter, what="‖(x(tf) - xf, H ties, H(tf))‖",
                            levels=levels)
    z = outcome.z
    tf = float(z[switches]) if free_time else float(horizon)
    return ShootingResult(
        converged=outcome.status == ShootingStatus.CONVERGED, status=outcome.status,
        message=outcome.message, levels=levels, switch_times=z[:switches].copy(),
        final_time=tf, iterations=outcome.iterations, residual_norm=outcome.norm,
        history=outcome.history, evaluations=outcome.evaluations, jacobian="exact",
        costate0=z[timing:].copy(),
    )


def certify_fuel(problem: Problem, levels, switch_times, final_time: float, *,
                 tol: float = 1e-12) -> Certificate:
    """Pontryagin's conditions of the fuel–time or fuel cost on the whole interval.

    ``λ(0)`` solves the linear equations of the H ties at the switches (and ``H(tf) = 0``
    for fuel-time); then on every arc ``φ`` must lie in the level's zone (``φ < −c`` on
    ``umax`` arcs, ``|φ| < c`` on coasting arcs, ``φ > c`` on ``umin`` arcs), cross the
    threshold transversally at each switch, and H must be constant (zero for free tf).

    Returns
    -------
    Certificate
        ``sign_margin`` is the smallest distance of ``φ`` to its zone's thresholds inside the
        arcs, relative to ``c``; ``scope`` is ``"global"`` for the fuel cost (the problem is
        convex, so the necessary conditions with a normal multiplier are sufficient) and
        ``"local"`` for fuel-time.
    """
    _check_supported(problem)
    cost = problem.cost
    weight = cost.weight
    levels = np.asarray(levels, dtype=float)
    switch_times = np.asarray(switch_times, dtype=float)
    edges = np.concatenate([[0.0], switch_times, [final_time]])
    # the forward view: the rows below are in λ(0) (the tf-anchored view takes λ(tf))
    context = LinearPontryagin(problem.dynamics, problem.x0, levels, edges)
    reasons: list[str] = []
    boundary = float(np.linalg.norm(context.nodes[-1] - problem.xf))
    size = max(float(np.linalg.norm(problem.xf - problem.x0)), float(np.linalg.norm(problem.xf)))
    if boundary > BOUNDARY_TOL * size:
        reasons.append(f"the control does not reach the target (‖x(tf) - xf‖ = {boundary:.1e})")
    inputs = problem.inputs
    grid_levels = levels.reshape(len(levels), inputs)
    candidates = [_candidates(problem, j) for j in range(inputs)]
    for j in range(inputs):
        allowed = np.isin(grid_levels[:, j], candidates[j])
        if not np.all(allowed):
            names = "umin, 0 or umax" if len(candidates[j]) == 3 else "umin or umax"
            which = "" if inputs == 1 else f" of input {j + 1}"
            reasons.append(f"arcs {list(np.flatnonzero(~allowed) + 1)}{which} are not at "
                           f"{names}")
    durations = np.diff(edges)
    for k in np.flatnonzero(durations < resolved_arc(tol) * final_time):
        reasons.append(f"arc {k + 1} lasts {durations[k]:.1e} s, below the time resolution "
                       "sqrt(tol)·tf: its switches are an artefact; remove them")
    rows, rhs, h_row, h_rhs = _switch_rows(context, problem, levels, weight)
    if cost.kind == "fuel-time":
        rows, rhs = np.vstack([rows, h_row]), np.append(rhs, h_rhs)
    norms = np.linalg.norm(rows, axis=1)
    norms[norms == 0] = 1.0
    scaled, scaled_rhs = rows / norms[:, None], rhs / norms
    if len(scaled):
        costate0, *_ = np.linalg.lstsq(scaled, scaled_rhs, rcond=None)
        residual = float(np.linalg.norm(scaled @ costate0 - scaled_rhs)
                         / (np.linalg.norm(scaled, 2) * np.linalg.norm(costate0) + 1.0))
        rank = np.linalg.matrix_rank(scaled)
    else:
        costate0, residual, rank = np.zeros(problem.n), 0.0, 0
    if residual > COSTATE_RESIDUAL_TOL:
        reasons.append(f"the co-state BVP has no solution (relative residual {residual:.1e}): "
                       "no λ makes H tie at every switch")
    note = ""
    if rank < problem.n and residual <= COSTATE_RESIDUAL_TOL:
        # a degenerate structure (fewer switches than generic: the optimum sits where a pulse
        # vanishes): λ(0) ranges over a family, and one member with φ in every zone suffices
        vt = np.linalg.svd(scaled)[2] if len(scaled) else np.eye(problem.n)
        null = vt[rank:].T
        costate0, found = _zone_multiplier(context, costate0, null, levels, problem, weight)
        if found:
            note = (f"; λ(0) is not unique ({null.shape[1]}-dimensional family: the structure "
                    "has fewer switches than generic), and a member with φ in every zone was "
                    "selected by a linear program")
        else:
            reasons.append(f"the switch conditions leave λ(0) in a {null.shape[1]}-dimensional "
                           "family and no member of it keeps φ in every level's zone")
    groups = context.sample(costate0)
    # zones: s·φ must exceed c (umax: -φ > c, umin: φ > c); coasting: c - |φ| > 0
    margin = np.inf
    work_scale = 0.0
    max_abs_h = 0.0
    constant_h = 1.0 if cost.kind == "fuel-time" else 0.0
    hamiltonians = []
    violations: list = []
    for g in groups:
        phi = g.phi.reshape(*g.phi.shape[:2], inputs)
        trim = max(1, int(_MARGIN_TRIM * g.count))
        for j in range(inputs):
            u = grid_levels[g.arcs, j][:, None]
            distance = _zone_distance(phi[..., j], u, candidates[j], weight) / weight
            margin = min(margin, float(np.min(distance[:, trim:g.count + 1 - trim])))
            bad = distance[:, 1:-1] < -TOUCH_TOL
            name = "φ" if inputs == 1 else f"φ_{j + 1}"
            for row in np.flatnonzero(np.any(bad, axis=1)):
                where = g.times[row, 1:-1][bad[row]]
                arc = int(g.arcs[row])
                violations.append((arc, float(where.min()), float(where.max())))
                reasons.append(f"{name} leaves the zone of level {grid_levels[arc, j]:g} on arc "
                               f"{arc + 1} for t in [{where.min():.6g}, {where.max():.6g}]: the "
                               "structure needs more switches there")
        h = constant_h + weight * np.abs(grid_levels[g.arcs]).sum(axis=1)[:, None] + g.work
        hamiltonians.append(h)
        work_scale = max(work_scale, float(np.max(np.abs(g.work))))
    values = np.concatenate([h.ravel() for h in hamiltonians])
    target_h = 0.0 if cost.kind == "fuel-time" else float(np.median(values))
    max_abs_h = float(np.max(np.abs(values - target_h)))
    if max_abs_h > HAMILTONIAN_TOL * max(1.0, work_scale, weight):
        what = "zero" if cost.kind == "fuel-time" else "constant"
        reasons.append(f"H is not identically {what} (max deviation {max_abs_h:.1e})")
    min_slope = _check_crossings(context, costate0, levels, switch_times, problem, weight,
                                 final_time, reasons)
    passed = not reasons
    convex = cost.kind == "fuel"
    if not passed:
        statement = "no proof: the necessary conditions fail"
    elif convex:
        statement = ("proves global fuel optimality for the horizon T: the dynamics are linear "
                     "and the cost convex, so Pontryagin's conditions with a normal multiplier "
                     "are sufficient" + note)
    else:
        statement = ("proves the necessary conditions of the fuel–time problem: the control is "
                     "fuel-optimal among all controls with the same final time (a convex "
                     "problem), and H(tf) = 0 makes tf stationary for tf + c·fuel (a local "
                     "statement in tf)" + note)
    return Certificate(
        passed=passed, scope="global" if convex else "local", costate0=costate0,
        reasons=reasons, sign_margin=float(margin), min_switch_slope=min_slope,
        max_abs_hamiltonian=max_abs_h, costate_residual=residual, boundary_residual=boundary,
        samples_per_arc=int(max(g.count for g in groups)), statement=statement,
        grid=_stitch(groups), violations=violations,
    )


def _zone_distance(phi, u, candidates, weight: float):
    """How far φ is inside the zone of level ``u``: ``min_v [(c|v| + φ v) − (c|u| + φ u)] /
    |v − u|`` over the other candidates (``−φ − c`` on ``umax`` arcs, ``c − |φ|`` on coasts,
    ``φ − c`` on ``umin`` arcs when 0 is inside the bounds)."""
    best = np.full(np.broadcast_shapes(np.shape(phi), np.shape(u)), np.inf)
    for v in candidates:
        step = v - u
        with np.errstate(divide="ignore", invalid="ignore"):
            gap = (weight * (np.abs(v) - np.abs(u)) + phi * step) / np.abs(step)
        best = np.where(step != 0, np.minimum(best, gap), best)
    return best


def _zone_multiplier(context, particular, null, levels, problem: Problem, weight: float):
    """``λ(0) = λp + Z c`` maximising the smallest distance of φ to its zones' thresholds on
    the arcs' central parts (an LP: φ is linear in λ(0)).  Returns ``(λ(0), found)``."""
    from scipy.optimize import linprog

    inputs = problem.inputs
    grid_levels = np.asarray(levels).reshape(len(levels), inputs)

    def samples(vector):
        parts = []
        for g in context.sample(vector):
            trim = max(1, int(_MARGIN_TRIM * g.count))
            phi = g.phi.reshape(*g.phi.shape[:2], inputs)[:, trim:g.count + 1 - trim]
            parts.append((np.repeat(g.arcs, g.count + 1 - 2 * trim),
                          phi.reshape(-1, inputs)))
        return np.concatenate([a for a, _ in parts]), np.concatenate([v for _, v in parts])

    arcs, base = samples(particular)
    directions = np.stack([samples(v)[1] for v in null.T], axis=-1)  # (samples, inputs, k)
    # for every input j and other candidate v: (c(|v| − |u|) + φ_j (v − u)) / |v − u| >= m c,
    # with φ_j = φp + D y linear in the unknowns y:
    # −s D y + m c <= s φp + c(|v| − |u|)/|v − u|, s = sign(v − u)
    rows, rhs = [], []
    for j in range(inputs):
        u = grid_levels[arcs, j]
        for v in _candidates(problem, j):
            mask = u != v
            if np.any(mask):
                sign = np.sign(v - u[mask])
                rows.append(np.hstack([-sign[:, None] * directions[mask, j],
                                       np.full((mask.sum(), 1), weight)]))
                rhs.append(sign * base[mask, j] + weight * (abs(v) - np.abs(u[mask]))
                           / np.abs(v - u[mask]))
    cost = np.zeros(null.shape[1] + 1)
    cost[-1] = -1.0
    bound = 1e3 * max(1.0, float(np.linalg.norm(particular)))
    result = linprog(cost, A_ub=np.vstack(rows), b_ub=np.concatenate(rhs),
                     bounds=[(-bound, bound)] * null.shape[1] + [(None, 1.0)], method="highs")
    if result.status != 0:
        return particular, False
    return particular + null @ result.x[:-1], bool(result.x[-1] > TOUCH_TOL)


def _check_crossings(context, costate0, levels, switch_times, problem: Problem,
                     weight: float, final_time: float, reasons: list[str]) -> float:
    """At each switch φ crosses its threshold (±c) in the direction that changes the level."""
    if not len(switch_times):
        return float("inf")
    slopes = context.switch_slopes(costate0)  # one per (boundary, switching input)
    grid = np.asarray(levels).reshape(len(levels), -1)
    pairs = _pairs(np.asarray(levels))
    boundary, column = pairs[:, 0], pairs[:, 1]
    # crossing from level u_k to u_{k+1} < u_k needs φ increasing (higher φ selects lower u)
    direction = np.sign(grid[boundary, column] - grid[boundary + 1, column])
    normalised = direction * slopes * final_time / weight
    for k in np.flatnonzero(normalised <= SIMPLE_ZERO_TOL):
        state = "crosses the wrong way" if normalised[k] < 0 else "does not cross"
        name = "φ" if grid.shape[1] == 1 else f"φ_{column[k] + 1}"
        i = boundary[k]
        reasons.append(f"{name} {state} its threshold at switch {i + 1} "
                       f"(t = {switch_times[i]:.6g})")
    return float(np.min(normalised))


def _fuel_lp(problem: Problem, horizon: float, cells: int):
    """``min ∫|u|`` on a zero-order-hold grid at ``horizon``: (fuel, cell values) or None
    (values of shape ``(cells, m)`` with several inputs)."""
    from scipy.optimize import linprog

    from ..starts.lp import reach_matrix

    if problem.inputs > 1:
        return _fuel_lp_several(problem, horizon, cells)
    edges = np.linspace(0.0, horizon, cells + 1)
    steps = np.diff(edges)
    # the LP start's reach matrix: one arc map per distinct cell width and a suffix scan,
    # not one expm per cell and per edge (the Pareto front's 94 LPs: 3.7 s of its 5.4)
    G, target = reach_matrix(cast(TimeOptimalProblem, problem), horizon, edges,
                             in_states=True)
    scale = np.max(np.abs(G), axis=1) * (problem.umax - problem.umin)
    scale[scale == 0] = 1.0
    Gs, ts = G / scale[:, None], target / scale
    if not problem.umin < 0 < problem.umax:
        # one-signed bounds: |u| = ±u on the whole range, fuel = ±Σ h u
        sign = 1.0 if problem.umin >= 0 else -1.0
        result = linprog(sign * steps, A_eq=Gs, b_eq=ts,
                         bounds=[(problem.umin, problem.umax)] * cells, method="highs")
        return None if result.status != 0 else (float(result.fun), result.x)
    # u = u⁺ − u⁻ with 0 <= u⁺ <= umax, 0 <= u⁻ <= −umin; fuel = Σ h (u⁺ + u⁻)
    result = linprog(np.concatenate([steps, steps]), A_eq=np.hstack([Gs, -Gs]), b_eq=ts,
                     bounds=[(0, problem.umax)] * cells + [(0, -problem.umin)] * cells,
                     method="highs")
    if result.status != 0:
        return None
    values = result.x[:cells] - result.x[cells:]
    return float(result.fun), values


def _fuel_lp_several(problem: Problem, horizon: float, cells: int):
    """:func:`_fuel_lp` for ``m`` inputs: ``min Σ_kj h s_kj`` with ``s_kj >= |u_kj|``,
    ``umin_j <= u_kj <= umax_j`` and the end conditions (one LP for any signs of the bounds)."""
    from scipy.optimize import linprog

    from ..starts.lp import reach_matrix

    m = problem.inputs
    edges = np.linspace(0.0, horizon, cells + 1)
    G, target = reach_matrix(cast(TimeOptimalProblem, problem), horizon, edges)  # (k, j)
    if not (np.all(np.isfinite(G)) and np.all(np.isfinite(target))):
        return None
    width = np.atleast_1d(problem.umax) - np.atleast_1d(problem.umin)
    scale = np.max(np.abs(G), axis=1) * float(np.max(width))
    scale[scale == 0] = 1.0
    Gs, ts = G / scale[:, None], target / scale
    size = cells * m
    steps = np.repeat(np.diff(edges), m)
    eye = np.eye(size)
    result = linprog(np.concatenate([np.zeros(size), steps]),
                     A_ub=np.block([[eye, -eye], [-eye, -eye]]), b_ub=np.zeros(2 * size),
                     A_eq=np.hstack([Gs, np.zeros_like(Gs)]), b_eq=ts,
                     bounds=[(lo, hi) for _ in range(cells)
                             for lo, hi in zip(np.atleast_1d(problem.umin),
                                               np.atleast_1d(problem.umax), strict=True)]
                     + [(0, None)] * size, method="highs")
    if result.status != 0:
        return None
    return float(result.fun), result.x[:size].reshape(cells, m)


def _structure_from_cells(problem: Problem, values: np.ndarray, horizon: float) -> BangBang:
    """Several inputs: each input's structure (:func:`_input_structure`), merged."""
    if problem.inputs == 1:
        return _input_structure(problem, values, horizon)
    return BangBang.from_inputs([_input_structure(problem, values[:, j], horizon, j)
                                 for j in range(problem.inputs)])


def _input_structure(problem: Problem, values: np.ndarray, horizon: float,
                     column: int = 0) -> BangBang:
    """A bang-off-bang control with the impulse of every cell: a cell at a fraction ``f`` of
    a bound becomes a pulse of ``f·h`` at that bound (next to a neighbouring arc of the same
    level, else centred) and coasting for the rest.  Short pulses, which a rounding of the
    cells would lose, are what a large fuel weight makes."""
    h = horizon / len(values)
    low, high = _bounds(problem, column)
    mixed = low < 0 < high
    # the level that costs least fuel: 0, or with one-signed bounds the bound nearer 0
    off = 0.0 if mixed else (low if low >= 0 else high)
    far = high if low >= 0 else low

    def split(v):
        level = (high if v > 0 else low) if mixed else far
        return level, float((v - off) / (level - off)) if v != off else 0.0

    pieces: list[tuple[float, float]] = []
    for k, v in enumerate(values):
        level, fraction = split(v)
        if fraction >= 1 - 1e-9:
            pieces.append((level, h))
        elif fraction <= 1e-9:
            pieces.append((off, h))
        else:
            before = pieces[-1][0] if pieces else off
            after = split(values[k + 1])[1] if k + 1 < len(values) and split(
                values[k + 1])[0] == level else 0.0
            pulse, coast = (level, fraction * h), (off, (1 - fraction) * h)
            if before == level:
                pieces += [pulse, coast]
            elif after >= 1 - 1e-9:
                pieces += [coast, pulse]
            else:
                half = (off, 0.5 * (1 - fraction) * h)
                pieces += [half, pulse, half]
    levels: list[float] = []
    ends: list[float] = []
    clock = 0.0
    for level, duration in pieces:
        clock += duration
        if levels and levels[-1] == level:
            ends[-1] = clock
        else:
            levels.append(level)
            ends.append(clock)
    return BangBang(levels, np.array(ends[:-1]) * horizon / clock, horizon)


def _fuel_start(problem: Problem, settings: Settings, solve, cells: int = 400):
    """The structure and a horizon from LPs: for fuel at the given horizon; for fuel-time a
    golden-section search of ``T + c F(T)`` on ``[T_min, T_min + c F(T_min)]`` (beyond, the
    time alone exceeds the cost at ``T_min``)."""
    from dataclasses import replace

    cost = problem.cost
    timed = solve(replace(cast(TimeOptimalProblem, problem), cost=None), **settings.to_dict())
    t_min = timed.final_time
    if cost.kind == "fuel":
        # only a global minimum time proves a horizon too short: a local one (a moving start,
        # one-signed bounds) may be beaten by the control that reaches the target at T
        if (timed.success and timed.certificate is not None
                and timed.certificate.scope.startswith("global")
                and cost.horizon < t_min * (1 + 1e-9)):
            raise InputError(f"`horizon` = {cost.horizon:g} is shorter than the minimum time "
                             f"{t_min:.7g}: no control reaches the target in time")
        found = _fuel_lp(problem, cost.horizon, cells)
        if found is None:
            raise SolveError(f"the fuel LP found no control that reaches the target at the "
                             f"horizon T = {cost.horizon:g} (on a {cells}-cell grid)")
        return _structure_from_cells(problem, found[1], cost.horizon), t_min
    if not timed.success:
        raise SolveError(f"the minimum-time problem did not solve: {timed.message}")
    # a grid control needs O(cell) longer than the exact minimum time
    low, first = t_min, None
    for _ in range(30):
        low *= 1.002
        if (first := _fuel_lp(problem, low, cells)) is not None:
            break
    if first is None:
        raise SolveError("the fuel LP found no control near the minimum time")
    high = low + cost.weight * first[0]
    golden = (np.sqrt(5) - 1) / 2

    def value(horizon, grid=cells):
        found = _fuel_lp(problem, horizon, grid)
        return np.inf if found is None else horizon + cost.weight * found[0]

    # T + c F(T) is not unimodal (F has kinks where a pulse vanishes, at resonant coasts):
    # scan first, then refine the best bracket by golden sections
    period = 2 * np.pi / (problem.dynamics.fastest_rate or 1.0 / low)
    scan = np.linspace(low, high, int(np.clip((high - low) / (period / 3), 16, 64)) + 1)
    costs = [first[0] * cost.weight + low] + [value(t, cells // 4) for t in scan[1:]]
    best = int(np.argmin(costs))
    low, high = scan[max(best - 1, 0)], scan[min(best + 1, len(scan) - 1)]
    a, b = high - golden * (high - low), low + golden * (high - low)
    fa, fb = value(a), value(b)
    while high - low > 1e-3 * low:
        if fa <= fb:
            high, b, fb = b, a, fa
            a = high - golden * (high - low)
            fa = value(a)
        else:
            low, a, fa = a, b, fb
            b = low + golden * (high - low)
            fb = value(b)
    horizon = 0.5 * (low + high)
    found = _fuel_lp(problem, horizon, cells)
    if found is None:
        raise SolveError("the fuel LP found no control at the best horizon")
    return _structure_from_cells(problem, found[1], horizon), t_min


def _initial_costates(problem: Problem, guess: BangBang) -> np.ndarray:
    """``λ(0)`` that fits the H ties (and ``H(tf) = 0``) of the guess best."""
    context = LinearPontryagin(problem.dynamics, problem.x0, guess.levels, guess.edges)
    rows, rhs, h_row, h_rhs = _switch_rows(context, problem, guess.levels, problem.cost.weight)
    if problem.cost.kind == "fuel-time":
        rows, rhs = np.vstack([rows, h_row]), np.append(rhs, h_rhs)
    if not len(rows):
        return np.zeros(problem.n)
    return np.linalg.lstsq(rows, rhs, rcond=None)[0]


def solve_fuel(problem: Problem, guess: BangBang | None, settings: Settings, solve):
    """:func:`bangbang.solve` for the fuel–time and fuel costs (``solve`` is injected, for the
    minimum-time solve that brackets the horizon)."""
    from .result import Solution

    _check_supported(problem)
    started = time.perf_counter()
    if guess is None:
        try:
            guess, t_min = _fuel_start(problem, settings, solve)
        except SolveError as exc:  # a failed solve, not an exception: say why
            return Solution._failed(problem, ShootingStatus.NO_START, f"no start for "
                                    f"the fuel cost: {exc}; give a guess", settings,
                                    StartInfo("lp", "auto", 1), time.perf_counter() - started)
        details = {"minimum_time": float(t_min)}
        method = "lp"
    else:
        details, method = {}, "user"
    if problem.cost.kind == "fuel" and guess.final_time != problem.cost.horizon:
        guess = BangBang(guess.levels, guess.switch_times * problem.cost.horizon
                         / guess.final_time, problem.cost.horizon)
    best = None
    attempts = 0
    candidate: BangBang | None = guess
    while candidate is not None and attempts <= problem.n + 2:
        # the LP structure, then with its shortest arc dropped, and so on: a pulse the grid
        # suggests may vanish at the optimum (which then sits where the structure changes)
        attempts += 1
        shooting, certificate = _attempt_fuel(problem, candidate, settings)
        solution = Solution(problem, shooting, certificate,
                            StartInfo(method, "user" if method == "user" else "auto",
                                      attempts, {**details, "reduced": attempts - 1}),
                            time.perf_counter() - started, settings)
        if solution.success:
            return solution
        if best is None or solution.status < best.status:
            best = solution
        if len(candidate.levels) < 2:
            break
        if shooting.status == ShootingStatus.ARC_VANISHED:
            # Newton drove an arc to zero: drop that one (with several inputs its neighbours
            # may then switch together)
            candidate = BangBang.from_valid(shooting.levels, shooting.switch_times,
                                            shooting.final_time)
        candidate = merge_short_arcs(candidate, max(float(np.min(candidate.durations)) * 1.0001,
                                                    1e-12 * candidate.final_time))
    assert best is not None
    best.solve_time = time.perf_counter() - started
    return best


def _attempt_fuel(problem: Problem, candidate: BangBang, settings: Settings):
    """Shoot one bang-off-bang structure and certify it: the combined BVP when the structure
    has as many switch times (and tf) as states or more, else the state BVP alone
    (over-determined, consistent at a degenerate optimum; the certificate then picks a
    co-state from the family the ties leave)."""
    from .shooting import shoot

    unknowns = len(candidate.levels) - 1 + (problem.cost.kind == "fuel-time")
    if unknowns >= problem.n or problem.inputs > 1 or problem.cost.kind == "fuel":
        # several inputs: one tie per switching input, so the system is over-determined
        # where inputs switch together (Gauss–Newton); fuel: square for any structure
        shooting = shoot_fuel(problem, candidate.levels, candidate.switch_times,
                              candidate.final_time, _initial_costates(problem, candidate),
                              step=settings.step, tol=settings.tol, max_iter=settings.max_iter)
    else:
        shooting = shoot(problem, candidate.levels, candidate.switch_times,
                         candidate.final_time, step=settings.step, tol=settings.tol,
                         max_iter=settings.max_iter)
    certificate = None
    if shooting.converged:
        certificate = certify_fuel(problem, shooting.levels, shooting.switch_times,
                                   shooting.final_time, tol=settings.tol)
    return shooting, certificate
