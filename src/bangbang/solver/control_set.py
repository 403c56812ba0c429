"""Controls from a finite set: arcs carry set values, H is minimised over the set.

For ``x' = f(x, u)`` with ``u(t) ∈ {v_1, …, v_r}`` (``f`` any smooth function of ``u``: the
switching-time computation of Kaya & Noakes), the shooting is the paper's: the unknowns are
the switch times and tf, and the exact Jacobian has the jump ``f(x, v_i) − f(x, v_{i+1})`` at
each switch (:meth:`SymbolicDynamics.endpoint` already forms it).  Pontryagin's principle asks
``H(x, λ, u(t)) ≤ H(x, λ, v)`` for every ``v`` in the set and all ``t``, with
``H = 1 + λᵀf``; at a switch the two adjacent values tie, ``λᵀ(f(x, v_i) − f(x, v_{i+1})) = 0``,
which with ``H(tf) = 0`` is again linear in ``λ(0)``.

The set of velocities ``f(x, U)`` is not convex, so an optimum need not exist among set-valued
controls (a chattering relaxation can do better), and what a passed check proves is local,
among controls with values in the set: the scope is always ``"local"``.

References
----------
C. Y. Kaya and J. L. Noakes, "Computations and time-optimal controls", Optimal Control
Applications and Methods 17 (1996); "Computational method for time-optimal switching
control", J. Optim. Theory Appl. 117 (2003).
"""

from __future__ import annotations

import time
import weakref
from itertools import permutations

import numpy as np

from ..core.contracts import Problem
from ..core.control import BangBang, merge_short_arcs
from ..core.errors import SolveError
from ..core.settings import Settings
from ..starts.base import StartInfo
from ..starts.heuristic import newton_length
from .certificate import (
    BOUNDARY_TOL,
    COSTATE_RESIDUAL_TOL,
    HAMILTONIAN_TOL,
    TOUCH_TOL,
    Certificate,
    resolved_arc,
)
from .newton import ShootingStatus
from .shooting import shoot

__all__ = ["certify_set", "set_guesses", "solve_set"]

#: Per problem (immutable, hashed by identity): its bang-bang twin, or None.
_TWINS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
#: Central part of each arc over which the margin of the minimum is measured.
_MARGIN_TRIM = 0.1
#: Grid intervals per arc for the pointwise minimum of H over the set.
_SAMPLES = 256


def set_guesses(problem: Problem, scales=(1.0, 1.5, 2.0, 3.0)) -> list[BangBang]:
    """Alternating pairs of set values with ``n − 1`` evenly spaced switches, for tf at
    several multiples of a time scale, ranked by the length of the first Newton step.

    The time scale is the distance to the target over the fastest velocity the set gives at
    the start (a rough rigid-body time); every ordered pair of values is tried, so a set
    whose extreme values drive nothing (``u³ − u`` at ``±1``) still finds its interior ones.
    """
    values = problem.control_set
    gap = float(np.linalg.norm(problem.xf - problem.x0))
    speed = max(float(np.linalg.norm(problem.dynamics.rhs(problem.x0, v))) for v in values)
    scale = np.sqrt(gap / speed) * 2.0 if speed > 0 else 1.0
    switches = problem.n - 1
    guesses = []
    for first, second in permutations(values, 2):
        levels = [first if k % 2 == 0 else second for k in range(switches + 1)]
        for factor in scales:
            tf = factor * scale
            guesses.append(BangBang(levels, tf * np.arange(1, switches + 1) / (switches + 1), tf))
    ranked = []
    for guess in guesses:
        try:
            ranked.append((newton_length(problem, guess), guess))
        except (ArithmeticError, ValueError, np.linalg.LinAlgError):
            continue
    return [g for _, g in sorted(ranked, key=lambda pair: pair[0])]


def certify_set(problem: Problem, levels, switch_times, final_time: float, *,
                tol: float = 1e-12) -> Certificate:
    """Pontryagin's conditions for a set-valued control, on the whole interval.

    ``λ(0)`` from the ties at the switches and ``H(tf) = 0``; then at every grid point the
    arc's value must minimise ``H`` over the set (``sign_margin``: the least gap
    ``min_{v ≠ u} H_v − H_u`` on the arcs' central parts, relative to ``max |λᵀf|``); each
    switch must be a transversal crossing of the tie (``min_switch_slope``), and ``H ≡ 0``.

    Returns
    -------
    Certificate
        Scope ``"local"``: necessary conditions among controls with values in the set.
    """
    dyn = problem.dynamics
    values = np.asarray(problem.control_set, dtype=float)
    levels = np.asarray(levels, dtype=float)
    switch_times = np.asarray(switch_times, dtype=float)
    edges = np.concatenate([[0.0], switch_times, [final_time]])
    context = dyn.pontryagin(problem.x0, levels, edges)
    reasons: list[str] = []
    boundary = float(np.linalg.norm(context.nodes[-1] - problem.xf))
    size = max(float(np.linalg.norm(problem.xf - problem.x0)), float(np.linalg.norm(problem.xf)))
    if boundary > BOUNDARY_TOL * size:
        reasons.append(f"the control does not reach the target (‖x(tf) - xf‖ = {boundary:.1e})")
    outside = [k + 1 for k, u in enumerate(levels) if not np.any(values == u)]
    if outside:
        reasons.append(f"arcs {outside} take values outside the control set")
    durations = np.diff(edges)
    for k in np.flatnonzero(durations < resolved_arc(tol) * final_time):
        reasons.append(f"arc {k + 1} lasts {durations[k]:.1e} s, below the time resolution "
                       "sqrt(tol)·tf: its switches are an artefact; remove them")
    # co-state BVP: ties λ(t_i)ᵀ(f(x, u_i) − f(x, u_{i+1})) = 0 and H(tf) = 0
    rows = []
    for i in range(1, len(levels)):
        jump = dyn.rhs(context.nodes[i], levels[i - 1]) - dyn.rhs(context.nodes[i], levels[i])
        rows.append(np.linalg.solve(context.stm_nodes[i], jump))
    rows.append(np.linalg.solve(context.stm_nodes[-1], dyn.rhs(context.nodes[-1], levels[-1])))
    R = np.array(rows)
    rhs = np.zeros(len(R))
    rhs[-1] = -1.0
    norms = np.linalg.norm(R, axis=1)
    norms[norms == 0] = 1.0
    R, rhs = R / norms[:, None], rhs / norms
    costate0, _, rank, _ = np.linalg.lstsq(R, rhs, rcond=None)
    residual = float(np.linalg.norm(R @ costate0 - rhs)
                     / (np.linalg.norm(R, 2) * np.linalg.norm(costate0) + 1.0))
    if residual > COSTATE_RESIDUAL_TOL:
        reasons.append(f"the co-state BVP has no solution (relative residual {residual:.1e}): "
                       "no λ makes the adjacent values tie at every switch with H(tf) = 0")
    if rank < problem.n:
        reasons.append(f"the ties leave λ(0) in a {problem.n - rank}-dimensional family: the "
                       "structure does not determine the co-states")
    # H of every set value on a grid inside every arc
    times = edges[:-1, None] + durations[:, None] * (np.arange(_SAMPLES + 1) / _SAMPLES)
    margin, max_abs_h, work_scale = np.inf, 0.0, 0.0
    violations: list = []
    grid: dict[str, list] = {"t": [], "x": [], "lambda": [], "H": [], "phi": []}
    for arc in range(len(levels)):
        states, lam = context.trajectory_on(arc, times[arc], costate0)
        work = np.stack([np.einsum("ci,ci->c", lam, dyn.rhs_many(states, v))
                         for v in values], axis=1)  # λᵀf for every set value: (samples, r)
        grid["t"].append(times[arc])
        grid["x"].append(states)
        grid["lambda"].append(lam)
        own = (int(np.flatnonzero(values == levels[arc])[0]) if np.any(values == levels[arc])
               else 0)
        grid["H"].append(1.0 + work[:, own])
        # two values: the twin's switching function (φ = λᵀb for an affine f); u = v₂ where
        # it is negative
        grid["phi"].append((work[:, -1] - work[:, 0]) / (values[-1] - values[0]))
        others = np.delete(work, own, axis=1)
        gap = np.min(others, axis=1) - work[:, own]
        work_scale = max(work_scale, float(np.max(np.abs(work))))
        max_abs_h = max(max_abs_h, float(np.max(np.abs(1.0 + work[:, own]))))
        scale = max(float(np.max(np.abs(work))), 1e-300)
        trim = max(1, int(_MARGIN_TRIM * _SAMPLES))
        margin = min(margin, float(np.min(gap[trim:_SAMPLES + 1 - trim])) / scale)
        bad = gap[1:-1] < -TOUCH_TOL * scale
        if np.any(bad):
            where = times[arc, 1:-1][bad]
            violations.append((arc, float(where.min()), float(where.max())))
            best = values[np.argmin(work[1:-1][bad][0])]
            reasons.append(f"another value ({best:g}) has a lower H than {levels[arc]:g} on "
                           f"arc {arc + 1} for t in [{where.min():.6g}, {where.max():.6g}]")
        else:
            # a near-tie between grid points may hide a crossing: minimise the gap there
            inner = gap[1:-1] / scale
            lows = np.flatnonzero((inner[1:-1] <= inner[:-2]) & (inner[1:-1] <= inner[2:])
                                  & (inner[1:-1] < 1e-2)) + 2
            for j in lows[:20]:
                t_touch, value = _refine_gap(context, costate0, arc, times[arc, j - 1],
                                             times[arc, j + 1], levels[arc], values, dyn)
                if value < -TOUCH_TOL * scale:
                    violations.append((arc, t_touch, t_touch))
                    reasons.append(f"another value has a lower H than {levels[arc]:g} near "
                                   f"t = {t_touch:.6g} on arc {arc + 1} (between grid points)")
    if max_abs_h > HAMILTONIAN_TOL * max(1.0, work_scale):
        reasons.append(f"H is not identically zero (max |H| = {max_abs_h:.1e})")
    # transversality of each switch: the tie H_{u_{i+1}} − H_{u_i} is positive just before
    # (u_i the better value) and negative just after, one grid step either side
    slopes = []
    for i in range(1, len(levels)):
        left = _tie(context, costate0, i - 1, edges[i] - durations[i - 1] / _SAMPLES,
                    levels[i - 1], levels[i], dyn)
        right = _tie(context, costate0, i, edges[i] + durations[i] / _SAMPLES,
                     levels[i - 1], levels[i], dyn)
        slopes.append(min(left, -right) / max(work_scale, 1e-300))
    slopes_array = np.array(slopes)
    for switch in np.flatnonzero(slopes_array <= TOUCH_TOL):
        reasons.append(f"the values {levels[switch]:g} and {levels[switch + 1]:g} do not "
                       f"cross transversally at switch {switch + 1} "
                       f"(t = {switch_times[switch]:.6g})")
    passed = not reasons
    statement = ("proves the necessary conditions of Pontryagin's principle among controls with "
                 "values in the set (a local statement: the velocities of a finite set are not "
                 "convex, so a chattering relaxation may do better)") if passed else (
                 "no proof: the necessary conditions fail")
    return Certificate(
        passed=passed, scope="local", costate0=costate0, reasons=reasons,
        sign_margin=float(margin),
        min_switch_slope=float(np.min(slopes_array)) if len(slopes) else float("inf"),
        max_abs_hamiltonian=max_abs_h, costate_residual=residual, boundary_residual=boundary,
        samples_per_arc=_SAMPLES, statement=statement, violations=violations,
        grid={key: np.concatenate(rows) for key, rows in grid.items()
              if key != "phi" or len(values) == 2},
    )


def _refine_gap(context, costate0, arc: int, lo: float, hi: float, level: float, values,
                dyn) -> tuple[float, float]:
    """The least ``min_{v ≠ u} H_v − H_u`` on ``[lo, hi]`` (bounded scalar minimisation)."""
    from scipy.optimize import minimize_scalar

    others = [v for v in values if v != level]

    def gap(t):
        states, lam = context.trajectory_on(arc, np.array([t]), costate0)
        own = lam[0] @ dyn.rhs(states[0], level)
        return min(float(lam[0] @ dyn.rhs(states[0], v)) for v in others) - float(own)

    best = minimize_scalar(gap, bounds=(lo, hi), method="bounded",
                           options={"xatol": 1e-12 * max(1.0, hi)})
    return float(best.x), float(best.fun)


def _tie(context, costate0, arc: int, t: float, first: float, second: float, dyn) -> float:
    """``λᵀ(f(x, second) − f(x, first)) = H_second − H_first`` at time ``t`` on ``arc``
    (positive while ``first`` is the better value, negative after the switch)."""
    states, lam = context.trajectory_on(arc, np.array([t]), costate0)
    return float(lam[0] @ (dyn.rhs(states[0], second) - dyn.rhs(states[0], first)))


def solve_set(problem: Problem, guess: BangBang | None, settings: Settings, solve=None):
    """:func:`bangbang.solve` for a set-valued control: the given guess, or the ranked
    alternating pairs of :func:`set_guesses`; arcs that vanish are dropped.  A two-value set
    is solved as its bang-bang twin with ``solve`` (:func:`bangbang.solve`, passed in: this
    module does not import the solver's entry point)."""
    from .result import Solution

    started = time.perf_counter()
    if problem not in _TWINS:  # compiled once per problem (sympy's lambdify takes ~0.3 s)
        _TWINS[problem] = getattr(problem.model, "two_value_twin", lambda _: None)(problem)
    twin = _TWINS[problem]
    if twin is not None and solve is not None:
        return _solve_twin(problem, twin, guess, settings, started, solve)
    plan = [guess] if guess is not None else set_guesses(problem)
    if not plan:
        raise SolveError("no initial guess could be formed for the control set")
    best = None
    for attempt_number, candidate in enumerate(plan[:12], start=1):
        if attempt_number > 1 and time.perf_counter() - started > settings.time_budget:
            break
        # the best-ranked guess gets the full Newton budget, the others a quick one: a guess
        # that is not near a solution in 25 steps rarely gets there (and each step integrates)
        budget = settings.max_iter if attempt_number == 1 else min(settings.max_iter, 25)
        shooting = shoot(problem, candidate.levels, candidate.switch_times,
                         candidate.final_time, jacobian=settings.jacobian, step=settings.step,
                         tol=settings.tol, max_iter=budget, fd_step=settings.fd_step)
        for _ in range(problem.n):
            if shooting.status != ShootingStatus.ARC_VANISHED:
                break
            last = BangBang.from_valid(shooting.levels, shooting.switch_times,
                                       shooting.final_time)
            reduced = merge_short_arcs(last, float(np.min(last.durations)) * 1.0001)
            if reduced is None:
                break
            shooting = shoot(problem, reduced.levels, reduced.switch_times, reduced.final_time,
                             jacobian=settings.jacobian, step=settings.step, tol=settings.tol,
                             max_iter=settings.max_iter, fd_step=settings.fd_step)
        certificate = None
        if shooting.converged:
            certificate = certify_set(problem, shooting.levels, shooting.switch_times,
                                      shooting.final_time, tol=settings.tol)
        method = "user" if guess is not None else "heuristic"
        solution = Solution(problem, shooting, certificate,
                            StartInfo(method, method if guess is not None else "auto",
                                      attempt_number, {"control_set": list(problem.control_set)}),
                            time.perf_counter() - started, settings)
        if solution.success:
            return solution
        if best is None or solution.status < best.status:
            best = solution
    assert best is not None
    return best


def _solve_twin(problem: Problem, twin: Problem, guess: BangBang | None, settings: Settings,
                started: float, solve):
    """A two-value set solved as its bang-bang twin (``NonlinearModel.two_value_twin``) and
    judged again in the set's own terms by :func:`certify_set`."""
    from dataclasses import replace

    from .result import Solution

    low, high = problem.control_set
    if guess is not None:
        outside = [v for v in np.unique(guess.levels) if v not in (low, high)]
        if outside:
            from ..core.errors import InputError
            raise InputError(f"the guess has levels {outside} outside the control set "
                             f"{[low, high]}")
        guess = BangBang(np.where(np.asarray(guess.levels) == high, 1.0, -1.0),
                         guess.switch_times, guess.final_time)
    inner = solve(twin, guess, **settings.to_dict())
    shooting = inner.shooting
    levels = np.where(np.asarray(shooting.levels) > 0, high, low)
    shooting = replace(shooting, levels=levels)
    certificate = None
    if shooting.converged:
        certificate = certify_set(problem, levels, shooting.switch_times, shooting.final_time,
                                  tol=settings.tol)
        twin_certificate = inner.certificate
        if certificate.passed and twin_certificate is not None and twin_certificate.passed:
            certificate.second_order = twin_certificate.second_order
    info = inner.init.with_details(control_set=[low, high], solved_as="bang-bang twin")
    solution = Solution(problem, shooting, certificate, info, time.perf_counter() - started,
                        settings)
    if not solution.success and not shooting.converged:
        solution.message = inner.message
    return solution
