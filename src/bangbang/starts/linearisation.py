"""Starts for nonlinear problems: the optimum of the linearisation, and evenly spaced guesses."""

from __future__ import annotations

import weakref

import numpy as np

from ..core.control import BangBang
from ..core.errors import InputError, SolveError
from ..core.records import condition_count
from ..core.settings import Settings
from ..nonlinear.problem import NonlinearProblem
from .base import NoCandidate, SolveFunction
from .heuristic import newton_length

__all__ = ["ARC_STARTS", "arc_optimisation_start", "from_linearisation",
           "linearised_solution", "nonlinear_heuristic"]

#: Arc-length optimisation starts: tf as multiples of the linearised optimum's, each from
#: either bound (the F-8 aircraft's optimum, 5 switches for 3 states, comes from 1.5 and 2).
_ARC_FACTORS = (1.5, 2.0)
#: How many arc-optimisation starts there are (each factor from either bound).
ARC_STARTS = 2 * len(_ARC_FACTORS)

#: Per problem (problems are immutable and hashed by identity): the linearised optimum for
#: each set of settings, and the ranked evenly spaced guesses.
_LINEARISED: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
_HEURISTIC_GUESSES: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def linearised_solution(problem: NonlinearProblem, settings: Settings, solve: SolveFunction,
                        init: str = "auto"):
    """The optimum of ``problem``'s linearisation at the start, solved once per problem.

    Raises InputError when the linearisation is not a valid problem (e.g. uncontrollable).
    """
    cache = _LINEARISED.setdefault(problem, {})
    key = (init, settings)
    if key in cache:
        return cache[key]
    solution = solve(problem.linearisation(), init=init, **settings.to_dict())
    rest = problem.rest_point()
    if not solution.converged and not np.array_equal(rest, problem.x0):
        # linearised at a target at rest the start may be out of reach (x' = x − x³ + u from
        # −2: the drift helps, its linearisation x' = x + u does not); then at the start
        at_start = solve(problem.linearisation(problem.x0), init=init, **settings.to_dict())
        if at_start.converged:
            solution = at_start
    if not getattr(solution, "stopped_by_budget", False):  # a stop by the clock is not an answer
        cache[key] = solution
    return solution


def _time_scale(problem: NonlinearProblem, settings: Settings, solve: SolveFunction) -> float:
    """The linearised minimum time, or 1 when the linearisation has none."""
    try:
        scale = float(linearised_solution(problem, settings, solve).final_time)
    except InputError:
        return 1.0
    return scale if np.isfinite(scale) and scale > 0 else 1.0


def from_linearisation(problem: NonlinearProblem, init: str, settings: Settings,
                       solve: SolveFunction):
    """Structure and times of the linearised problem's optimum (a guess for the nonlinear one)."""
    try:
        linear = linearised_solution(problem, settings, solve, init)
    except InputError as exc:  # e.g. uncontrollable at rest; the heuristics come next
        raise SolveError(f"no linearisation to start from ({exc})") from None
    if not linear.converged:
        raise SolveError(f"the linearised problem did not converge: {linear.message}")
    return linear.control, {"linearised_final_time": linear.final_time,
                            "linearised_init": linear.init.get("method")}


def nonlinear_heuristic(problem: NonlinearProblem, settings: Settings, solve: SolveFunction,
                        rank: int):
    """The ``rank``-th best evenly spaced guess, around the linearised nominal minimum time.

    Used when the linearisation at the start cannot be solved (a robust problem whose
    sensitivities vanish at rest, e.g. to a cubic spring constant).
    """
    cache = _HEURISTIC_GUESSES.setdefault(problem, [])
    if not cache and problem.inputs > 1:
        cache.extend(_several_input_guesses(problem, settings, solve))
    if not cache:
        # the same linear solve as from_linearisation's when the base is the problem
        scale = _time_scale(problem.nominal or problem, settings, solve)
        switches = condition_count(problem) - 1  # the generic count: one per end condition
        guesses = []
        for factor in (1.0, 1.25, 1.5, 1.75, 2.0):
            final_time = factor * scale
            times = final_time * np.arange(1, switches + 1) / (switches + 1)
            for first in (problem.umax, problem.umin):
                other = problem.umin if first == problem.umax else problem.umax
                levels = [first if k % 2 == 0 else other for k in range(switches + 1)]
                guesses.append(BangBang(levels, times, final_time))

        cache.extend(sorted(guesses, key=lambda g: newton_length(problem, g)))
    if rank >= len(cache):
        raise NoCandidate
    return cache[rank], {"rank": rank}


def _several_input_guesses(problem: NonlinearProblem, settings: Settings,
                           solve: SolveFunction) -> list[BangBang]:
    """Several inputs: every split of the generic ``n − 1`` switches among the inputs, each
    input's switches evenly spaced over the linearised time, from either bound; ranked by
    the length of the first Newton step.  (The linearisation's own structure often has
    more switches of one input than the nonlinear optimum.)"""
    from itertools import product

    scale = _time_scale(problem.nominal or problem, settings, solve)
    m = problem.inputs
    upper, lower = np.atleast_1d(problem.umax), np.atleast_1d(problem.umin)
    guesses = []
    generic = condition_count(problem) - 1
    for counts in product(range(generic + 1), repeat=m):
        if sum(counts) != generic:
            continue
        for firsts in product((True, False), repeat=m):
            controls = []
            for j, (count, high) in enumerate(zip(counts, firsts, strict=True)):
                times = scale * np.arange(1, count + 1) / (count + 1)
                levels = [upper[j] if (k % 2 == 0) == high else lower[j]
                          for k in range(count + 1)]
                controls.append(BangBang(levels, times, scale))
            guess = BangBang.from_inputs(controls)
            if len(guess.switch_times) == generic:  # no coinciding switches
                guesses.append(guess)
    return sorted(guesses, key=lambda g: newton_length(problem, g))


def arc_optimisation_start(problem: NonlinearProblem, settings: Settings, solve: SolveFunction,
                           rank: int):
    """``2n + 3`` alternating arcs, evenly spaced, optimised in their lengths (SLSQP:
    :func:`bangbang.starts.optimisation.optimise_arcs`); spare arcs shrink away.

    For optima with more switches than ``n − 1`` (then every square state BVP with the
    generic count converges to a wrong extremal, or to none): the F-8 aircraft has 5 for
    3 states.  ``rank`` picks the time factor and the first level.
    """
    from .optimisation import optimise_arcs

    if problem.inputs != 1 or problem.target is not None or problem.nominal is not None:
        raise NoCandidate
    if rank >= ARC_STARTS:
        raise NoCandidate
    scale = _time_scale(problem, settings, solve)
    factor = _ARC_FACTORS[rank // 2]
    first, other = ((problem.umax, problem.umin) if rank % 2 == 0
                    else (problem.umin, problem.umax))
    arcs = 2 * problem.n + 3
    final_time = factor * scale
    guess = BangBang([first if k % 2 == 0 else other for k in range(arcs)],
                     final_time * np.arange(1, arcs) / arcs, final_time)
    control = optimise_arcs(problem, guess)
    return control, {"arcs": arcs, "factor": factor}
