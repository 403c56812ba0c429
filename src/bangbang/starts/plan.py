"""The default start plans: which starts a solve tries, in which order, with which budget."""

from __future__ import annotations

from collections.abc import Callable
from functools import partial
from typing import cast

import numpy as np

from ..core.budget import OutOfTime
from ..core.contracts import Problem
from ..core.control import BangBang, split_switch
from ..core.errors import SolveError
from ..core.settings import Settings
from ..linear.pontryagin import sample_powers
from ..linear.problem import TimeOptimalProblem
from ..nonlinear.problem import NonlinearProblem
from .base import NoCandidate, SolveFunction, Start, StartStrategy
from .heuristic import _TIME_FACTORS, _base_time, heuristic_guesses
from .linearisation import (
    ARC_STARTS,
    arc_optimisation_start,
    from_linearisation,
    nonlinear_heuristic,
)
from .lp import lp_guess, lp_quick_guess

__all__ = ["QUICK_ITERATIONS", "DefaultStarts"]

#: Newton budget of the quick first heuristic try under ``init="auto"``: a good guess
#: converges in a handful of iterations, a poor one is better replaced by the LP.
QUICK_ITERATIONS = 25
#: How many pulse-pair variants of the LP structure are tried (see `_split_variant`).
_SPLIT_VARIANTS = 3


class DefaultStarts:
    """The starts of :func:`bangbang.solve` without a guess.

    Linear problems: ``"heuristic"`` evenly spaced switches around the rigid-body time,
    ``"lp"`` the structure of a linear program on a fine grid (and pulse-pair variants of it),
    ``"auto"`` the best heuristic guess briefly, then the LP, then the other heuristic guesses.
    Nonlinear problems: the optimum of the linearisation at the start, then evenly spaced
    guesses around the linearised time, then ``2n + 3`` spare arcs optimised in their
    lengths (for optima with more switches than ``n − 1``).
    """

    def starts(self, problem: Problem, init: str, settings: Settings,
               solve: SolveFunction) -> list[Start]:
        """The starts to try, most promising first."""
        own = (problem.model.starts(problem, init, settings, solve)
               if init == "auto" and isinstance(problem.model, StartStrategy) else [])
        return own + self._default(problem, init, settings, solve)

    def _default(self, problem: Problem, init: str, settings: Settings,
                 solve: SolveFunction) -> list[Start]:
        if not problem.is_linear:
            nonlinear = cast(NonlinearProblem, problem)
            plan = [Start("linearisation",
                          lambda: from_linearisation(nonlinear, init, settings, solve))]
            # several inputs split their switches in more ways: more guesses are ranked
            tries = 3 if nonlinear.inputs == 1 else 6
            plan += [Start("heuristic",
                           partial(nonlinear_heuristic, nonlinear, settings, solve, k),
                           QUICK_ITERATIONS) for k in range(tries)]
            # optima with more switches than the generic count: spare arcs, optimised
            plan += [Start("arc-optimisation",
                           partial(arc_optimisation_start, nonlinear, settings, solve, k))
                     for k in range(ARC_STARTS)]
            return plan
        linear = cast(TimeOptimalProblem, problem)
        simple = linear.inputs == 1 and linear.target is None
        # the heuristics and the pulse-pair variants are for one input and a target point
        heuristic = heuristic_guesses(linear) if simple else []
        lp_cache: list = []

        def from_lp():
            if not lp_cache:  # one LP solve, whether it succeeds or fails
                try:
                    lp_cache.append(lp_guess(linear))
                except OutOfTime:
                    raise
                except SolveError as exc:
                    lp_cache.append(exc)
                    raise
            if isinstance(lp_cache[0], SolveError):
                raise NoCandidate  # said once, by the "lp" start itself
            return lp_cache[0]

        def from_window():
            # the structure at the closest horizon of the LP's window scan, when no horizon
            # reached: fuzz seed 2845 (a double integrator with one-signed bounds) reaches
            # its target at one instant only, 12.525 s, with one arc
            try:
                from_lp()
            except NoCandidate:
                closest = getattr(lp_cache[0], "closest", None)
                if closest is not None:
                    return closest, {"closest_horizon": closest.final_time}
            raise NoCandidate

        lp = [Start("lp", from_lp)]
        if not simple:
            # a coarse LP first: four LP solves on 32 cells give the structure of most
            # several-input problems, and Newton polishes it; the fine LP when it does not
            coarse = Start("lp-coarse", partial(lp_guess, linear, cells=32, rel_gap=1e-2, refine=0,
                                                  samples=4096),
                           QUICK_ITERATIONS)
            quick = Start("lp-quick", partial(lp_quick_guess, linear), QUICK_ITERATIONS)
            return lp if init == "lp" else [quick, coarse, *lp]
        # near-degenerate structures: the LP may merge a pair of very short arcs; split each
        # of its switches into a pulse pair (nearest mid-maneuver first)
        lp += [Start("lp-closest", from_window)]
        lp += [Start(f"lp-split-{k}", partial(_split_variant, problem, from_lp, k),
                     QUICK_ITERATIONS) for k in range(_SPLIT_VARIANTS)]
        if init == "heuristic":
            return [Start.given("heuristic", g) for g in heuristic]
        if init == "lp":
            return lp
        # the one-arc scan (fewer-switch starts with no switch) is cheap and converges only
        # where the target lies on a one-arc trajectory: before the other heuristic guesses
        fewer = _fewer_switch_starts(linear)
        return [Start.given("heuristic", heuristic[0], QUICK_ITERATIONS), *lp,
                *fewer[:_SINGLE_ARC_CANDIDATES],
                *(Start.given("heuristic", g) for g in heuristic[1:]),
                *fewer[_SINGLE_ARC_CANDIDATES:]]


#: Guesses tried per switch count below ``n − 1`` (the nearest by their first Newton step),
#: from times of a fifth to three times the heuristic's base: a target on a switching
#: surface may be reached sooner than the slowest time constant.
_FEWER_PER_COUNT = 2
_FEWER_FACTORS = (0.2, 0.3, 0.45, 0.65, 1.0, 1.5, 2.2, 3.0)


def _fewer_switch_starts(problem: TimeOptimalProblem) -> list[Start]:
    """Evenly spaced guesses with ``0 … n − 2`` switches, fewest first, after every other
    start: a target on a switching surface (the fuzz's ``surface`` targets, a start on the
    double integrator's switching curve) is reached with fewer switches than ``n − 1``, and
    is on the boundary of the reachable set, where no control on the LP's grid reaches it.
    Newton on the overdetermined system is a least-squares one; the guesses are made only
    when their turn comes (fuzz seed 152: the one-arc optimum at tf = 0.9596 was missed by
    15 starts of one switch)."""
    single: list = []

    def make(switches: int, rank: int):
        if switches == 0:
            if not single:
                single.append(_single_arc_guesses(problem))
            guesses = single[0]
        else:
            guesses = heuristic_guesses(problem, switches=switches, factors=_FEWER_FACTORS)
        if rank >= len(guesses) or not np.isfinite(guesses[rank].final_time):
            raise NoCandidate
        return guesses[rank], {"switches": switches}

    return [Start("fewer-switches", partial(make, k, rank), QUICK_ITERATIONS)
            for k in range(problem.n - 1)
            for rank in range(_SINGLE_ARC_CANDIDATES if k == 0 else _FEWER_PER_COUNT)]


#: Samples of the one-arc scan and the candidates it keeps (see `_single_arc_guesses`).
_SINGLE_ARC_SAMPLES, _SINGLE_ARC_CANDIDATES = 1024, 3


def _single_arc_guesses(problem: TimeOptimalProblem) -> list[BangBang]:
    """One-arc guesses ``u ≡ umax`` or ``u ≡ umin`` to ``T``, at the local minima of the
    scaled miss ``‖(x(T) − xf) / s‖`` over a uniform grid of ``T`` up to the heuristic's
    longest time (evenly spaced guesses only offer ``T`` at one to three times the slowest
    time constant; fuzz seed 152 reaches its target at a quarter of it).  The states along
    each arc come from one arc map and its powers."""
    # the heuristic's longest time, without ranking its guesses (seven Newton steps) for it
    longest = _base_time(problem)[0] * max(_TIME_FACTORS)
    if not (np.isfinite(longest) and longest > 0):
        return []
    n, count = problem.n, _SINGLE_ARC_SAMPLES
    step = longest / count
    levels = np.array([problem.umax, problem.umin], dtype=float)
    maps = problem.dynamics.arc_maps(levels, np.full(2, step))
    starts = np.broadcast_to(np.append(problem.x0, 1.0), (2, n + 1))
    states = sample_powers(maps, np.ascontiguousarray(starts), count)[:, :, :n]  # (2, count+1, n)
    scale = np.max(np.abs(states - problem.x0), axis=(0, 1)) + np.abs(problem.xf - problem.x0)
    scale = np.where(scale > 0, scale, 1.0)
    miss = np.linalg.norm((states - problem.xf) / scale, axis=-1)
    miss = np.where(np.isfinite(miss), miss, np.inf)  # an arc that overflows is no guess
    candidates = []
    for which in range(2):
        m = miss[which]
        interior = np.flatnonzero((m[1:-1] <= m[:-2]) & (m[1:-1] <= m[2:])) + 1
        ends = [count] if m[-1] < m[-2] else []
        candidates += [(float(m[j]), float(levels[which]), float(j * step))
                       for j in [*interior, *ends] if np.isfinite(m[j])]
    candidates.sort()
    return [BangBang([level], [], T) for _, level, T in candidates[:_SINGLE_ARC_CANDIDATES]]


def _split_variant(problem: Problem, lp_start: Callable[[], tuple[BangBang, dict]], rank: int):
    """The LP structure with its ``rank``-th switch (nearest mid-maneuver first) split in three.

    Only for structures with fewer switches than states minus one, where a pair of arcs
    shorter than a grid cell may have been merged away.
    """
    guess, details = lp_start()
    if len(guess.switch_times) >= problem.n - 1 or rank >= len(guess.switch_times):
        raise NoCandidate
    order = np.argsort(np.abs(guess.switch_times - 0.5 * guess.final_time), kind="stable")
    cell = details["grid_final_time"] / details["cells"]
    return split_switch(guess, int(order[rank]), cell), {**details, "split": int(order[rank])}
