"""Structure and switch times from linear programs on zero-order-hold grids (the LP start)."""

from __future__ import annotations

import numpy as np

from ..core.budget import OutOfTime, remaining
from ..core.budget import check as check_budget
from ..core.conditioning import nearest_power_of_two
from ..core.control import BangBang
from ..core.errors import SolveError
from ..linear.dynamics import sample_powers
from ..linear.problem import TimeOptimalProblem
from ..linear.reach import held_at_rest
from .base import NoCandidate
from .heuristic import rigid_body_time

#: Bisection on tf stops at this relative gap: Newton then polishes the structure the LP found.
_LP_REL_GAP = 1e-4

__all__ = ["NoHorizon", "NoReach", "banded_edges", "lp_dual_structure", "lp_guess",
           "lp_quick_guess", "reach_matrix", "rigid_body_bound"]


#: The scaled distance to the target below which a horizon counts as long enough.
_LP_REACHED = 1e-9
#: A refined grid must reach the target within this factor of the bracket before it.
_REBRACKET = 1.5


#: Arcs shorter than this many cells trigger a finer grid (they may be mis-resolved).
_MIN_ARC_CELLS = 3


_MAX_CELLS = 16384


#: Most cells in the band refined around the switches (bounds the LP size).
_BAND_CELLS = 8192


#: The scan below the first horizon for problems whose reachable sets need not grow:
#: horizons ``upper · 1.25^-k`` for ``k = 31 … 1`` (down to a thousandth of ``upper``).
_SCAN_FACTOR, _SCAN_STEPS = 1.25, 31


class NoReach(SolveError):
    """The LP start found no horizon that reaches the target: evidence (not a proof) that it
    is unreachable, which :func:`bangbang.solve` puts first when no other start converges.

    ``closest`` is the bang-bang structure of the LP's control at the horizon that came
    closest, when a scan for a window of reaching times found one (else None): a target
    reached only at one instant (a one-signed control, a moving start) is reached by no
    horizon the scan can hit, but the control there has its structure.
    """

    closest: BangBang | None = None


class NoHorizon(NoReach):
    """The LP start found no horizon up to ``horizon`` that reaches the target, for a problem
    whose reachable sets grow with time: the target is then out of reach up to that time
    for every control on the grid (and, up to the grid's resolution, for every control)."""

    def __init__(self, message: str, horizon: float):
        super().__init__(message)
        self.horizon = horizon


def _window(distance, scanned: list, tries: int = 2) -> tuple[float | None, tuple]:
    """A horizon that reaches, found by minimising ``ε(T)`` between the neighbours of the
    scan's ``tries`` deepest interior local minima (None when none gets to zero), and the
    closest ``(ε, T)`` it found."""
    from scipy.optimize import minimize_scalar

    gaps = np.array([gap for _, gap in scanned])
    minima = [k for k in range(1, len(gaps) - 1) if gaps[k] <= gaps[k - 1]
              and gaps[k] <= gaps[k + 1]]
    closest: tuple = (np.inf, None)
    for k in sorted(minima, key=lambda k: gaps[k])[:tries]:
        lo, hi = scanned[k - 1][0], scanned[k + 1][0]
        best = minimize_scalar(distance, bounds=(lo, hi), method="bounded",
                               options={"xatol": 1e-6 * hi, "maxiter": 40})
        closest = min(closest, (float(best.fun), float(best.x)), key=lambda c: c[0])
        if best.fun <= _LP_REACHED:
            return float(best.x), closest
    return None, closest


#: The scaled distance ``ε`` at the closest horizon up to which its control's structure is
#: offered as a start (:attr:`NoReach.closest`).
_CLOSE_ENOUGH = 1e-2


def _primal_structure(problem: TimeOptimalProblem, horizon: float, control: np.ndarray,
                      grid: np.ndarray) -> BangBang | None:
    """The bang-bang structure of the LP's control on the cells ``horizon · grid`` (each cell
    at the bound it is nearest; one input)."""
    values = np.asarray(control, dtype=float).reshape(-1)
    if values.size != len(grid) - 1 or not np.all(np.isfinite(values)):
        return None
    levels = np.where(np.abs(values - problem.umax) <= np.abs(values - problem.umin),
                      float(problem.umax), float(problem.umin))
    changes = np.flatnonzero(levels[1:] != levels[:-1]) + 1
    return BangBang([levels[0], *levels[changes]], list(horizon * grid[changes]), horizon)


def lp_guess(problem: TimeOptimalProblem, *, cells: int = 256, rel_gap: float = _LP_REL_GAP,
             refine: int = 4, samples: int = 50000):
    """Switching structure and switch times from linear programs on zero-order-hold grids.

    For a grid of cells on ``[0, T]`` the final state is linear in the cell values, so whether
    ``T`` is long enough is an LP question, decided by HiGHS: the scaled distance ``ε(T)`` to
    the target is zero or not.  The minimum time of a rest-to-rest problem is quasi-convex in
    ``T``, so ``T`` is bracketed (by secant steps on ``ε``, which is nearly linear just below
    the minimum, safeguarded by bisection).  The structure is read off the LP's *dual* at the
    longest horizon found too short (:func:`lp_dual_structure`): its switching function is
    evaluated in continuous time, so the switch times are not limited by the grid and do not
    chatter as the primal does when ``ε(T)`` is flat.  While an arc is shorter than three
    cells, the grid is refined and the bracket tightened again: around the switches only
    (cells of a quarter of the shortest arc, at most a twentieth of the fastest period); or,
    while the cells there are too coarse to resolve the fastest mode (then the continuous
    dual oscillates at that mode everywhere), in windows around the grid's own switches.

    Parameters
    ----------
    problem : TimeOptimalProblem
    cells : int, default 256
        Initial (uniform) grid size.
    rel_gap : float, default 1e-4
        Relative gap at which the bisection on the horizon stops.
    refine : int, default 4
        Most grid refinements.
    samples : int, default 50000
        Points on which the dual's switching function is evaluated to find its zeros.

    Returns
    -------
    guess : BangBang
    info : dict
        ``cells`` (final grid), ``grid_final_time``, ``lp_solves``, ``refinements`` and
        ``costate0`` (the dual's co-state estimate).

    Raises
    ------
    SolveError
        If no feasible horizon is found.
    """

    simple = problem.inputs == 1 and problem.target is None
    rigid = rigid_body_time(problem) if simple else None
    floor = rigid[0] if rigid is not None else 0.0  # the rigid body alone needs this long
    grid = np.linspace(0.0, 1.0, cells + 1)  # normalised: edges = T * grid
    solves = 0

    duals = {}  # horizon -> (ε, η) on the latest grid, so the bracket's end is not solved twice

    def distance(horizon):
        nonlocal solves
        solves += 1
        duals[horizon] = _reach_lp(problem, horizon, horizon * grid)
        return duals[horizon][0]

    short = []  # horizons found too short, with their distances (for the secant)
    closest = None  # the structure at the closest horizon of a window scan (NoReach.closest)
    lower, upper = floor, 2 * floor if rigid is not None else 1.0
    eigenvalues = np.linalg.eigvals(problem.dynamics.A)
    trusted = 1e-6 * max(1.0, problem.dynamics.fastest_rate)
    if simple and not held_at_rest(problem) and distance(upper) > _LP_REACHED:
        # the reachable sets need not grow with T (a moving start, one-signed bounds): the
        # target may be reachable only in a window below `upper`, which doubling never sees;
        # scan up to it from a thousandth of it, and bracket the first reachable horizon
        scanned = []
        # the scan reaches up to the slowest damped time constant too (×4, at most 64× the
        # first horizon): with no rigid floor `upper` is 1 s, and the fuzz's overdamped and
        # stable targets built at 0.4-8 s (seeds 41, 47, 212, …) were reachable only in
        # windows above it, which doubling from 1 s stepped over
        rates = np.abs(eigenvalues)
        rates = rates[rates > trusted]
        if len(rates):
            upper = max(upper, min(4.0 / float(np.min(rates)), 64.0 * upper))
        top_reaches = distance(upper) <= _LP_REACHED
        for trial in upper * _SCAN_FACTOR ** np.arange(-_SCAN_STEPS, 0):
            if trial <= lower:
                continue
            if (gap := distance(trial)) <= _LP_REACHED:
                upper = trial
                break
            scanned.append((trial, gap))
        else:
            # with a moving start the times that reach can be a window narrower than a scan
            # step (the fuzz: ±5 % around the constructing control's time, one-signed bounds):
            # minimise ε(T) between the neighbours of the scan's deepest local minima
            reached, (gap, near) = _window(distance, [*scanned, (upper, distance(upper))])
            if reached is not None and (not top_reaches or reached < upper):
                upper = reached
            elif reached is None and gap <= _CLOSE_ENOUGH:
                closest = _primal_structure(problem, near, duals[near][2], grid)
        below = [(t, g) for t, g in scanned if t < upper]
        if below:
            lower = below[-1][0]
            short.extend(below[-2:])
    # with every mode stable or undamped a target held at rest is reachable in some finite
    # time (null controllability): then the grid, not the target, is at fault; with an
    # unstable mode and nested reachable sets, no horizon reaching up to the last one that
    # can be computed (e^{AT} overflows next) is the LP's evidence that none does
    def beyond(horizon: float, why: str) -> NoHorizon | None:
        unstable = np.max(eigenvalues.real) > trusted
        if simple and unstable and held_at_rest(problem):
            return NoHorizon(f"no horizon up to {horizon:.3g} s reaches the target on a "
                             f"{cells}-cell grid{why}, and the reachable sets grow with time "
                             "here (a start or target held at rest)", horizon)
        return None

    settled = np.inf
    if simple and held_at_rest(problem) and np.max(eigenvalues.real) < -trusted:
        settled = 40.0 / float(-np.max(eigenvalues.real))
    try:
        while True:
            try:
                gap = distance(upper)
            except OutOfTime:  # the clock, not the horizon: no verdict on the target
                raise
            except SolveError:  # e^{A T} overflows at this horizon
                found = beyond(lower, " (beyond it e^(A T) overflows)") if short else None
                if found is not None:
                    raise found from None
                raise
            if gap <= _LP_REACHED:
                break
            short.append((upper, gap))
            lower, upper = upper, 2 * upper
            if lower > settled:
                # every mode is damped and has settled (e^{A T} < e^-40): from a start at rest
                # the later reachable sets add nothing the LP could see
                raise NoReach(
                    f"no horizon up to {lower:.3g} s reaches the target on the LP's grid, and "
                    "every mode of the system has settled by then: the target is probably "
                    "outside the reachable set")
            if upper > 1e6 * max(1.0, floor):
                upper = lower  # the last horizon tried, for the messages
                found = beyond(upper, "")
                if found is not None:
                    raise found
                raise NoReach(
                    f"no horizon up to {upper:.3g} s reaches the target on the LP's grid: it is "
                    "unreachable, further than any time scale of the problem, or (from a start "
                    "that is not at rest) reachable only in a window of times too narrow for the "
                    "grid")
    except NoReach as exc:
        exc.closest = closest
        raise
    refinements = 0
    rate = problem.dynamics.fastest_rate or 1.0
    period = 2 * np.pi / rate
    while True:
        lower, upper = _tighten(distance, lower, upper, short, rel_gap)
        if lower <= 0:
            lower = upper * (1 - rel_gap)
        if not duals.get(lower, (0.0,))[0] > _LP_REACHED:
            lower = upper * (1 - rel_gap)  # `lower` is the rigid floor, reachable or unsolved
            distance(lower)
        eta = duals[lower][1]
        guess, costate0 = _dual_structure(problem, lower, eta, samples, lower * grid)
        if problem.inputs > 1:
            guess = _free_inputs_from_primal(problem, guess, eta, upper * grid,
                                             duals[upper][2])
        cell = np.diff(grid) * lower
        if (len(guess.switch_times) == 0 or _resolved(guess, grid * lower)
                or refinements >= refine or len(grid) > _MAX_CELLS):
            break
        # the grid's own switches: sign changes of the reduced costs ηᵀG_k
        reduced = eta @ reach_matrix(problem, lower, lower * grid, in_states=True)[0]
        reduced = reduced.reshape(len(grid) - 1, -1)  # a column per input
        changes = np.flatnonzero(np.any(np.sign(reduced[:-1]) * np.sign(reduced[1:]) < 0,
                                        axis=1)) + 1
        before = (guess, costate0, grid, upper)  # kept when the refined grid fails
        if refinements == 0 and len(changes) and float(np.max(cell[changes])) > period / 4:
            grid = _windows(grid, changes, lower, period / 6)
        else:
            grid = _band(grid, guess, lower, float(np.min(guess.durations)), period)
        refinements += 1
        # refined grids are not nested: bracket again, starting next to the old bracket
        short, duals = [], {}
        lower, upper = lower * (1 - 1e-3), upper * (1 + 1e-3)
        while (gap := distance(lower)) <= _LP_REACHED and lower > floor:
            lower = max(floor, lower * (1 - 1e-2))
        if gap > _LP_REACHED:
            short.append((lower, gap))
        while (gap := distance(upper)) > _LP_REACHED:
            short.append((upper, gap))
            lower, upper = upper, upper * 1.01
            if upper > _REBRACKET * before[3]:
                # the refined grid reaches nothing near the old bracket (a degenerate
                # refinement: fuzz seed 215 grew it 1 % at a time from 0.38 to 3.8 s in 400
                # LPs, and ended with a structure that misses the target by 5): keep the
                # structure of the grid before it
                guess, costate0, grid, upper = before
                refinements -= 1
                break
        else:
            continue
        break
    if len(guess.switch_times) > len(grid) - 1:
        # more switches than cells: the dual chatters at a mode the grid cannot resolve, and
        # Newton on it is hopeless (fuzz seed 376: 23 654 switches over 74 520 s from 8 252
        # cells; its first residual alone ran 15 s past the budget)
        raise SolveError(f"the LP dual's switching function changes sign "
                         f"{len(guess.switch_times)} times on a grid of {len(grid) - 1} cells "
                         f"(T = {upper:.4g} s): it chatters at a mode the grid does not resolve, "
                         "so it gives no structure; give a guess, or rescale the model")
    info = {"cells": len(grid) - 1, "grid_final_time": upper, "lp_solves": solves,
            "refinements": refinements,
            **({} if costate0 is None else {"costate0": [float(v) for v in costate0]})}
    return guess, info


def lp_quick_guess(problem: TimeOptimalProblem, *, cells: int = 32):
    """Several inputs: the structure from one LP's dual at 95 % of a rigid-body lower bound
    of the minimum time (any horizon below it is short, and the dual's switching functions
    there already have the optimum's structure in most cases; Newton moves the times).

    Raises
    ------
    NoCandidate
        Without a rigid mode that bounds the time (then the bracketing LP starts follow).
    """
    bound = rigid_body_bound(problem)
    if bound is None:
        raise NoCandidate
    horizon = 0.95 * bound
    grid = np.linspace(0.0, horizon, cells + 1)
    epsilon, eta, _ = _reach_lp(problem, horizon, grid)
    if not epsilon > _LP_REACHED:
        raise NoCandidate  # not short after all: the bracketing start finds the time
    guess, costate0 = _dual_structure(problem, horizon, eta, 4096, grid)
    guess = _free_inputs_from_primal(problem, guess, eta, grid, None)
    return guess, {"cells": cells, "lp_solves": 1, "lower_bound": bound,
                   **({} if costate0 is None else {"costate0": [float(v) for v in costate0]})}


def rigid_body_bound(problem: TimeOptimalProblem) -> float | None:
    """A lower bound of the minimum time from a rigid coordinate ``y = wᵀx`` (``wᵀA² = 0``,
    ``wᵀB = 0``): ``y'' = Σ_j (wᵀA b_j) u_j`` with every input at its most useful bound, a
    double integrator moved by ``wᵀ(xf − x0)`` from rest; the largest such bound, or None.
    """
    if problem.target is not None:
        return None
    A = problem.A
    B = np.asarray(problem.B).reshape(problem.n, -1)
    _, sigma, vt = np.linalg.svd((A @ A).T)
    left = vt[int(np.sum(sigma > 1e-10 * max(float(sigma[0]), 1e-300))):].T if sigma.size \
        else np.eye(problem.n)
    if left.size == 0:
        return None
    reach = left.T @ B
    _, s2, v2 = np.linalg.svd(reach.T)
    free = v2[int(np.sum(s2 > 1e-10 * max(float(s2[0]) if s2.size else 0.0, 1e-300))):].T
    upper, lower = np.atleast_1d(problem.umax), np.atleast_1d(problem.umin)
    best = None
    for w in (left @ free).T:
        w = w / np.linalg.norm(w)
        gains = w @ A @ B
        distance = float(w @ (problem.xf - problem.x0))
        if not np.any(gains) or abs(distance) < 1e-12:
            continue
        s = np.sign(distance)
        push = float(np.sum(np.maximum(s * gains * upper, s * gains * lower)))
        brake = float(np.sum(np.maximum(-s * gains * upper, -s * gains * lower)))
        if push <= 0 or brake <= 0:
            continue
        ratio = push / brake
        time = float(np.sqrt(2 * abs(distance) / (push * (1 + ratio))) * (1 + ratio))
        best = time if best is None else max(best, time)
    return best


def _resolved(guess: BangBang, edges: np.ndarray) -> bool:
    """Whether every arc spans at least ``_MIN_ARC_CELLS`` of the cells at its ends."""
    cell = np.diff(edges)
    at = cell[np.clip(np.searchsorted(edges, guess.switch_times) - 1, 0, len(cell) - 1)]
    ends = np.concatenate([[at[0]], np.maximum(at[:-1], at[1:]), [at[-1]]])
    return bool(np.all(guess.durations >= _MIN_ARC_CELLS * ends))


def _tighten(distance, lower: float, upper: float, short: list,
             rel_gap: float = _LP_REL_GAP) -> tuple[float, float]:
    """Shrink ``[lower, upper]`` (``ε(upper) = 0``) to the relative gap ``rel_gap``.

    ``short`` holds horizons found too short with their ``ε > 0``.  Just below the minimum
    time ``ε`` is close to linear in ``T``, so the root is extrapolated from the last two and
    probed a quarter of the gap above it (to bring ``upper`` down) and then below it (to bring
    ``lower`` up): two or three solves instead of a dozen bisections.  A probe that would
    leave the bracket is replaced by the midpoint.
    """
    while upper - lower > rel_gap * upper:
        trial = 0.5 * (lower + upper)
        if len(short) >= 2 and short[-1][0] == lower and short[-2][1] > short[-1][1]:
            (t1, e1), (t2, e2) = short[-2], short[-1]
            root = t2 + e2 * (t2 - t1) / (e1 - e2)
            step = 0.25 * rel_gap * upper
            aim = root + step if upper - root > 2 * step else root - step
            if lower + 0.01 * step < aim < upper - 0.01 * step:
                trial = aim
        gap = distance(trial)
        if gap <= _LP_REACHED:
            upper = trial
        else:
            lower = trial
            short.append((trial, gap))
    return lower, upper


def _windows(grid: np.ndarray, changes: np.ndarray, horizon: float, fine: float) -> np.ndarray:
    """``grid`` plus cells of ``fine`` in windows two cells either side of ``grid[changes]``."""
    cell = np.diff(grid)
    reach = 2 * np.maximum(cell[changes - 1], cell[np.minimum(changes, len(cell) - 1)])
    starts = np.maximum(grid[changes] - reach, 0.0)
    ends = np.minimum(grid[changes] + reach, 1.0)
    order = np.argsort(starts)
    merged: list[list[float]] = []
    for a, b in zip(starts[order], ends[order], strict=True):
        if merged and a <= merged[-1][1]:
            merged[-1][1] = max(merged[-1][1], b)
        else:
            merged.append([a, b])
    total = sum(b - a for a, b in merged)
    step = max(fine / horizon, total / _BAND_CELLS)
    pieces = [grid] + [np.linspace(a, b, int(np.ceil((b - a) / step)) + 1) for a, b in merged]
    return np.unique(np.concatenate(pieces))


def _band(grid: np.ndarray, guess: BangBang, horizon: float, shortest: float,
          period: float) -> np.ndarray:
    """Fine cells from the first to the last switch (plus a margin), 60 coarse ones each side.

    A coarse dual may show spurious near-coincident zeros: never finer than 1/40 of the
    fastest period, and never more than ``_BAND_CELLS`` cells in the band.
    """
    fine = max(min(shortest / 4, period / 20), period / 40) / horizon
    first, last = guess.switch_times[0] / horizon, guess.switch_times[-1] / horizon
    margin = 0.1 * (last - first) + 2 * fine
    fine = max(fine, (min(last + margin, 1.0) - max(first - margin, 0.0)) / _BAND_CELLS)
    return banded_edges(max(first - margin, 0.0), min(last + margin, 1.0), 1.0, fine, 61)


def banded_edges(start: float, stop: float, end: float, fine: float,
                 coarse: int) -> np.ndarray:
    """Cell edges on ``[0, end]``: cells of ``fine`` on ``[start, stop]``, ``coarse`` evenly
    spaced points on either side."""
    return np.unique(np.concatenate([np.linspace(0.0, start, coarse),
                                     np.arange(start, stop, fine),
                                     np.linspace(stop, end, coarse)]))


def lp_dual_structure(problem: TimeOptimalProblem, horizon: float, edges: np.ndarray, *,
                      samples: int = 50000):
    """Structure and co-states from the dual of the reach LP at a horizon that is too short.

    For ``horizon`` below the minimum time, the LP ``min ε`` s.t. ``|G u − target| <= ε`` has
    a dual ``η`` that separates the target from the reachable set; ``σ(t) = ηᵀ e^{A(T−t)} B``
    is then the switching function of a co-state ``λ(t) = e^{Aᵀ(T−t)} η``, evaluated in
    continuous time.  Its zeros are switch times not limited by the grid, and unlike the
    primal (which chatters when the reach distance is flat in ``T``) the dual is unique.

    Parameters
    ----------
    problem : TimeOptimalProblem
    horizon : float
        Must be shorter than the minimum time.
    edges : ndarray
        Cell boundaries ``0 = e_0 < … < e_K = horizon`` (may be non-uniform).
    samples : int
        Points on which ``σ`` is evaluated to find its zeros.

    Returns
    -------
    guess : BangBang
    costate0 : ndarray or None
        ``λ(0)`` scaled so that ``H(T) = 0``; None when the dual is orthogonal to the final
        velocity (no scale makes ``H(T) = 0``).
    """

    epsilon, eta, _ = _reach_lp(problem, horizon, edges)
    if not epsilon > _LP_REACHED:
        raise SolveError("the dual start needs a horizon shorter than the minimum time")
    return _dual_structure(problem, horizon, eta, samples)


def _dual_structure(problem: TimeOptimalProblem, horizon: float, eta: np.ndarray,
                    samples: int = 50000, edges: np.ndarray | None = None):
    """The zeros of ``σ(t) = ηᵀ e^{A(T−t)} B`` in continuous time, and ``λ(0)``."""

    dyn = problem.dynamics
    # λ on a uniform grid backwards from T by powers of one step (no array of matrices)
    back = dyn.transitions([horizon / samples])[0].T  # e^{Aᵀ h}
    lam = sample_powers(back[None], eta[None], samples)[0][::-1]  # λ at t_j = j h, up to sign
    times = np.linspace(0.0, horizon, samples + 1)
    if problem.inputs > 1:
        return _dual_structure_inputs(problem, horizon, eta, lam, times, edges)
    sigma = lam @ problem.B
    crossing = np.flatnonzero(np.sign(sigma[:-1]) * np.sign(sigma[1:]) < 0)
    a, b = sigma[crossing], sigma[crossing + 1]
    switches = times[crossing] + (times[crossing + 1] - times[crossing]) * a / (a - b)
    # the dual maximises progress along η: u = umax where σ > 0; λ = −η in Pontryagin's sign
    levels = np.where(_sign_inside_arcs(sigma, switches, horizon) > 0, problem.umax,
                      problem.umin)
    guess = BangBang(levels, switches, horizon)
    return guess, _scaled_costate0(problem, guess, eta)


#: Zeros of different inputs' σ closer than this fraction of T are one simultaneous switch
#: (symmetric problems switch several inputs at once; the state BVP then has one unknown).
_SIMULTANEOUS = 1e-6


def _dual_structure_inputs(problem: TimeOptimalProblem, horizon: float, eta, lam, times,
                           edges: np.ndarray | None = None):
    """Several inputs: the zeros of every ``σ_j(t) = λ(t)ᵀ b_j``, merged into one sequence.

    Zeros of different inputs closer than the grid cell they fall in are one simultaneous
    switch: the grid cannot tell them apart, and symmetric problems do switch several inputs
    at once (a wrong merge leaves an inconsistent state BVP, and the finer LP follows)."""
    sigma = lam @ problem.B  # (samples + 1, m)
    found = []
    for j in range(problem.inputs):
        s = sigma[:, j]
        crossing = np.flatnonzero(np.sign(s[:-1]) * np.sign(s[1:]) < 0)
        a, b = s[crossing], s[crossing + 1]
        found.append(times[crossing] + (times[crossing + 1] - times[crossing]) * a / (a - b))
    switches = np.sort(np.concatenate(found))
    if len(switches):
        close = np.full(len(switches) - 1, _SIMULTANEOUS * horizon)
        if edges is not None:
            cell = np.diff(edges)
            at = np.clip(np.searchsorted(edges, switches[1:]) - 1, 0, len(cell) - 1)
            close = np.maximum(close, cell[at])
        keep = np.concatenate([[True], np.diff(switches) > close])
        groups = np.cumsum(keep) - 1
        switches = np.bincount(groups, switches) / np.bincount(groups)
    levels = np.where(_sign_inside_arcs(sigma, switches, horizon) > 0, problem.umax,
                      problem.umin)
    guess = BangBang(levels, switches, horizon)
    return guess, _scaled_costate0(problem, guess, eta)


def _sign_inside_arcs(sigma: np.ndarray, switches: np.ndarray, horizon: float) -> np.ndarray:
    """σ on each arc, at the sample nearest the arc's centre (``sigma`` on a uniform grid of
    ``[0, T]``).  Between two zeros found on the grid that sample is inside the arc, and
    nonzero where the arc is one sample long.  It was ``σ`` at the centres themselves, by
    one ``expm`` each: where σ chatters (an undamped mode in huge units, fuzz seed 376) that
    was thousands of exponentials in one uninterruptible step, and the solve ran 2 s past
    its budget."""
    bounds = np.concatenate([[0.0], switches, [horizon]])
    centres = 0.5 * (bounds[:-1] + bounds[1:])
    samples = len(sigma) - 1
    nearest = np.clip(np.rint(centres / horizon * samples).astype(int), 0, samples)
    return sigma[nearest]


#: ``max|σ_j| / (max‖λ‖ ‖b_j‖)`` below which the dual says nothing about input ``j``.
_SILENT_INPUT = 1e-6


def _free_inputs_from_primal(problem: TimeOptimalProblem, guess: BangBang, eta, edges,
                             cells) -> BangBang:
    """Inputs the dual leaves free (``σ_j ≈ 0``: an axis that is not the slowest, whose
    switching function vanishes) take their structure from the primal at a feasible horizon:
    cells rounded to the nearer bound, runs of one cell dropped, times scaled to the guess."""
    if cells is None:
        return guess
    dyn = problem.dynamics
    times = np.linspace(0.0, guess.final_time, 257)
    lam = dyn.transitions(guess.final_time - times).transpose(0, 2, 1) @ eta
    sigma = np.max(np.abs(lam @ dyn.B), axis=0)
    silent = sigma < _SILENT_INPUT * np.max(np.linalg.norm(lam, axis=1)) * np.linalg.norm(
        dyn.B, axis=0)
    if not np.any(silent):
        return guess
    controls = guess.input_controls()
    upper, lower = np.asarray(problem.umax), np.asarray(problem.umin)
    stretch = guess.final_time / edges[-1]
    for j in np.flatnonzero(silent):
        high = cells[:, j] > 0.5 * (upper[j] + lower[j])
        starts = np.concatenate([[0], np.flatnonzero(high[1:] != high[:-1]) + 1])
        runs = np.diff(np.concatenate([starts, [len(high)]]))
        keep = starts[runs > 1] if np.any(runs > 1) else starts[:1]
        levels = np.where(high[keep], upper[j], lower[j])
        merged = np.concatenate([[True], levels[1:] != levels[:-1]])
        switch_times = edges[keep[merged][1:]] * stretch
        controls[j] = BangBang(levels[merged], switch_times, guess.final_time)
    return BangBang.from_inputs(controls)


def _scaled_costate0(problem: TimeOptimalProblem, guess: BangBang, eta):
    """``λ(0)`` from the dual ``η`` (``λ(T) = −η``), scaled so that ``H(T) = 0`` (None when
    ``η ⊥ f(tf)`` leaves no scale)."""
    dyn = problem.dynamics
    horizon, levels = guess.final_time, guess.levels
    lam_final = -eta
    costate0 = dyn.transitions([horizon])[0].T @ lam_final
    if problem.target is None:
        end = problem.xf
    else:  # a target set: where the guess ends (its free components are not known before)
        end = dyn.endpoint(problem.x0, levels, guess.edges, jacobian=False)[0]
    f_final = dyn.rhs(end, levels[-1])
    work = float(lam_final @ f_final)
    if not (np.isfinite(work) and abs(work) > 1e-300):
        # η ⊥ f(tf): no scale for H = 0, but the structure stands (a target on a switching
        # surface, fuzz seed 51); the shooting fits its own co-states to it
        return None
    return costate0 * (-1.0 / work)


def reach_matrix(problem: TimeOptimalProblem, horizon: float, edges: np.ndarray,
                 in_states: bool = False):
    """``G`` (final state per unit input on each cell) and the target ``xf − e^{AT} x0``.

    Parameters
    ----------
    problem : TimeOptimalProblem
    horizon : float
        The final time ``T``.
    edges : ndarray
        Cell edges on ``[0, T]``.
    in_states : bool
        For a target set, keep ``G`` in the states (else mapped by ``C``).

    Returns
    -------
    G : ndarray
        With ``m`` inputs, ``m`` columns per cell (cell-major); for a target set ``C x = d``
        it maps to ``C x(T)``.
    target : ndarray
        ``xf − e^{AT} x0``, or ``d − C e^{AT} x0``.
    """
    dyn, n = problem.dynamics, problem.n
    steps = np.diff(edges)
    # a horizon where e^{AT} overflows gives inf/NaN entries, which the callers test for
    # ("e^(A T) overflows there"): numpy's warnings would only repeat that on stderr
    with np.errstate(over="ignore", invalid="ignore"):
        if problem.inputs == 1:
            # a refined grid has a few distinct widths: one arc map per width; and
            # e^{A(T − t_{j+1})} is the product of the later cells' e^{AΔ}, made by a
            # suffix scan in log2(cells) batched products (scipy's expm, a Python loop over
            # slices, took 25 of the 33 s the c = 100 two-mass spring spent in this start)
            widths, which = np.unique(steps, return_inverse=True)
            maps = dyn.arc_maps(np.ones(len(widths)), widths)[which]
            G = np.einsum("kab,kb->ak", _later_transitions(maps[:, :n, :n]), maps[:, :n, n])
        else:
            G = _reach_columns(dyn, horizon, edges)
        free_end = dyn.transitions([horizon])[0] @ problem.x0
    if problem.target is None or in_states:
        return G, problem.xf - free_end
    C = problem.target.matrix
    return C @ G, problem.target.offset - C @ free_end


def _later_transitions(factors: np.ndarray) -> np.ndarray:
    """``S_k = F_{k+1} F_{k+2} ⋯ F_{K-1}`` (``S_{K-1} = I``) for a stack of commuting
    factors ``F_k = e^{AΔ_k}``: a suffix scan of ``log2 K`` batched products."""
    count, n = factors.shape[0], factors.shape[1]
    suffix = np.empty_like(factors)
    suffix[:-1] = factors[1:]
    suffix[-1] = np.eye(n)
    shift = 1
    while shift < count:
        # suffix[k] holds F_{k+1} ⋯ F_{k+shift}: extend it by the next `shift` factors
        suffix[:-shift] = suffix[:-shift] @ suffix[shift:]
        shift *= 2
    return suffix


def _reach_columns(dyn, horizon: float, edges: np.ndarray) -> np.ndarray:
    """Several inputs: ``e^{A(T − e_{k+1})} ∫ e^{As} ds B`` for every cell, ``m`` columns each.

    On a uniform grid every cell has the same integral and the transitions are powers of one
    step (by doubling: one ``expm`` instead of two batches of them)."""
    from scipy.linalg import expm

    n, m = dyn.n, dyn.inputs
    steps = np.diff(edges)
    uniform = np.allclose(steps, steps[0], rtol=1e-12, atol=0.0)
    lengths = steps[:1] if uniform else steps
    M = np.zeros((len(lengths), n + m, n + m))
    M[:, :n, :n], M[:, :n, n:] = dyn.A, dyn.B
    blocks = expm(M * lengths[:, None, None])  # [[e^{Ah}, ∫ e^{As} ds B], [0, I]]
    if uniform:
        cells = len(steps)
        step = blocks[0, :n, :n]
        # columns of E^k Γ for k = 0 … cells − 1, the last cell first (nearest to T)
        columns = sample_powers(np.repeat(step[None], m, axis=0), blocks[0, :n, n:].T,
                                cells - 1)  # (m, cells, n)
        return columns[:, ::-1, :].transpose(2, 1, 0).reshape(n, -1)
    return np.einsum("kab,kbj->akj", dyn.transitions(horizon - edges[1:]),
                     blocks[:, :n, n:]).reshape(n, -1)


def _reach_lp(problem: TimeOptimalProblem, horizon: float, edges: np.ndarray):
    """``min ε`` s.t. ``|G u − target| <= ε`` (scaled) on cells ``edges``: (ε, dual η)."""
    from scipy.optimize import linprog

    check_budget("the LP start")
    G, target = reach_matrix(problem, horizon, edges)
    n = len(target)  # conditions: the states, or the rows of a target set
    if not (np.all(np.isfinite(G)) and np.all(np.isfinite(target))):
        raise NoReach(f"the LP start found no horizon up to {horizon:.3g} s that reaches "
                      "the target (e^(A T) overflows there): an unstable mode may be beyond "
                      "the control authority, or the problem's time scales too far apart "
                      "for one grid")
    # scale each condition by its largest influence so fast modes are not lost to tolerances
    width = np.tile(np.atleast_1d(np.subtract(problem.umax, problem.umin)),
                    G.shape[1] // problem.inputs)
    scale = np.max(np.abs(G) * width, axis=1)
    scale[scale == 0] = 1.0
    # and each cell's value in units of its bound when that is far from 1: HiGHS drops
    # coefficients below 1e-9 and has absolute tolerances, so with |u| ~ 1e10 (the fuzz's
    # huge scale, seed 273) the scaled rows were ~1e-10 per unit of u and the LP reached
    # nothing at any horizon.  The unit is a power of 2 (exact), and 1 for bounds within
    # 1e-3 … 1e3, where the tolerances are no concern: a degenerate LP's path depends on its
    # data's last bits, and a rescaled seed 215 took 158 LPs to a worse bracket instead of 90
    cells = G.shape[1]
    size = np.max(np.abs(np.stack([np.atleast_1d(problem.umin), np.atleast_1d(problem.umax)])),
                  axis=0)
    unit = np.where((size > 1e-3) & (size < 1e3), 1.0, nearest_power_of_two(size))
    unit = np.tile(unit, cells // problem.inputs)
    Gs, ts = G * unit / scale[:, None], target / scale
    bounds = list(zip(np.tile(np.atleast_1d(problem.umin), cells // problem.inputs) / unit,
                      np.tile(np.atleast_1d(problem.umax), cells // problem.inputs) / unit,
                      strict=True))
    A_ub = np.block([[Gs, -np.ones((n, 1))], [-Gs, -np.ones((n, 1))]])
    cost = np.zeros(cells + 1)
    cost[-1] = 1.0
    options: dict = {"presolve": False}  # dense: nothing to presolve
    left = remaining()
    if left is not None:
        # one LP on a refined grid of 8000 cells took 1.0 s here, and up to 2 s under load:
        # past the budget's last-step margin (fuzz seed 376 ran 5 s over under load)
        options["time_limit"] = max(left, 0.01)
    result = linprog(cost, A_ub=A_ub, b_ub=np.concatenate([ts, -ts]),
                     bounds=[*bounds, (0, None)], method="highs-ds", options=options)
    if result.status == 1 and left is not None and not (remaining() or 0.0) > 0:
        raise OutOfTime("the time budget ran out during the LP start")
    if result.status != 0:
        return np.inf, np.zeros(problem.n), None
    marginals = result.ineqlin.marginals
    eta = (marginals[:n] - marginals[n:]) / scale
    if problem.target is not None:
        eta = problem.target.matrix.T @ eta  # the separating direction in the state space
    return float(result.x[-1]), eta, (result.x[:-1] * unit).reshape(-1, problem.inputs)
