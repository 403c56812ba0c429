"""Solving a problem end to end: starts, shooting, repair and certificate."""

from __future__ import annotations

import time
from collections.abc import Mapping

import numpy as np

from ..core.budget import OutOfTime, deadline
from ..core.contracts import Problem
from ..core.control import BangBang, merge_short_arcs
from ..core.errors import InputError, SolveError
from ..core.settings import INIT_METHODS, Settings
from ..core.threads import owns_blas_threads
from ..linear.problem import TimeOptimalProblem
from ..linear.reach import separation_reason, unreachable_reason, unresolvable_reason
from ..nonlinear.problem import NonlinearProblem
from ..starts.base import NoCandidate, Start, StartInfo, StartStrategy
from ..starts.continuation import follow, homotopy_problem
from ..starts.heuristic import newton_length
from ..starts.lp import NoHorizon, NoReach
from ..starts.plan import DefaultStarts
from .attempt import attempt
from .certificate import Certificate, certify, resolved_arc
from .control_set import solve_set
from .fuel import solve_fuel
from .modal import modal_starts
from .newton import ShootingStatus
from .repair import repair
from .result import Solution
from .shooting import ShootingResult

__all__ = ["attempt", "solve"]

#: The start plan of a solve without a guess.
STARTS: StartStrategy = DefaultStarts()


def _state_dimension(problem: object) -> int:
    """The state dimension of a problem (0 for anything else: validation reports it)."""
    return problem.n if isinstance(problem, TimeOptimalProblem | NonlinearProblem) else 0


def _describe(value) -> str:
    """A short description of a wrong argument for an error message."""
    if value is None:
        return "None"
    text = repr(value)
    text = text if len(text) <= 40 else text[:39] + "…"
    return f"{type(value).__name__} {text}"


def _as_guess(guess) -> BangBang:
    if isinstance(guess, BangBang):
        return guess
    if isinstance(guess, Mapping):
        missing = {"levels", "switch_times", "final_time"} - set(guess)
        if missing:
            raise InputError(f"`guess` lacks {', '.join(sorted(missing))}")
        return BangBang(guess["levels"], guess["switch_times"], guess["final_time"])
    raise InputError(
        "`guess` must be a BangBang or a mapping with levels, switch_times, final_time"
    )


@owns_blas_threads(size=lambda problem, *args, **kwargs: _state_dimension(problem))
def solve(
    problem: Problem,
    guess=None,
    *,
    init: str = "auto",
    jacobian: str = "exact",
    step: float = 1.0,
    tol: float = 1e-12,
    max_iter: int = 100,
    fd_step: float = 1e-7,
    time_budget: float = 30.0,
) -> Solution:
    """Compute and certify the time-optimal bang-bang control of ``problem``.

    Parameters
    ----------
    problem : TimeOptimalProblem or NonlinearProblem
    guess : BangBang or mapping, optional
        Levels, switch times and final time to start from (then ``init`` is not used).
    init : {"auto", "heuristic", "lp", "continuation"}
        Where the structure and the first switch times come from without a guess
        (see :class:`bangbang.starts.plan.DefaultStarts`): ``"heuristic"`` tries evenly
        spaced switches around the rigid-body time; ``"lp"`` reads them off a linear program
        on a fine grid; ``"auto"`` tries the best heuristic guess briefly, then the LP, then
        the other heuristic guesses; ``"continuation"`` follows a homotopy from an easy
        problem (:func:`bangbang.starts.continuation.homotopy_problem`).
    jacobian : {"exact", "fd"}
        Closed-form Jacobian or the paper's forward differences (Eq. 16).
    step : float
        The paper's step size ρ in (0, 1].
    tol : float
        Stop Newton when ``‖x(tf) - xf‖₂ <= tol``.
    max_iter : int
        Newton iteration limit.
    fd_step : float
        Finite-difference step h (with ``jacobian="fd"``).
    time_budget : float
        Wall-clock seconds a solve may take: work stops 1.5 s (at most a tenth of the budget)
        before it, so that the step then running ends within it; no start begins after that,
        and a running one is interrupted (Newton, the LP start and the arc optimisation check
        the clock).  A solve stopped by it says so.  Fuel costs and control sets of more
        than two values check it between their starts only.

    Returns
    -------
    Solution
        ``success`` is True only when the state BVP converged and the certificate passed;
        ``init`` says how the guess was found.

    Raises
    ------
    InputError
        For a ``problem`` that is not a problem record, bad settings or a bad guess.
    SolveError
        When no start could be formed, or the linear algebra of a dependency failed on
        numbers out of range (never the dependency's own exception).

    Examples
    --------
    >>> import bangbang
    >>> sol = bangbang.solve(bangbang.models.two_mass_spring())
    >>> round(sol.final_time, 4), sol.success
    (4.2179, True)
    """
    if not isinstance(problem, TimeOptimalProblem | NonlinearProblem):
        raise InputError(
            "`problem` must be a TimeOptimalProblem or NonlinearProblem (e.g. "
            f"bangbang.models.two_mass_spring()), got {_describe(problem)}"
        )
    if init not in INIT_METHODS:
        raise InputError(f"`init` must be one of {', '.join(INIT_METHODS)}, got {init!r}")
    settings = Settings(jacobian, step, tol, max_iter, fd_step, time_budget)
    try:
        # horizons and guesses that overflow are probed on purpose and judged by their
        # values; numpy's warnings about them would only be noise on the user's stderr
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
            return _solve(problem, guess, init, settings)
    except (np.linalg.LinAlgError, FloatingPointError, OverflowError) as exc:
        raise SolveError(_numerical_failure(problem, exc)) from exc
    except ValueError as exc:
        if isinstance(exc, InputError):
            raise
        # scipy/numpy refuse non-finite arrays ("array must not contain infs or NaNs")
        raise SolveError(_numerical_failure(problem, exc)) from exc


def _numerical_failure(problem: Problem, exc: BaseException) -> str:
    """The message of a dependency's numerical error at the boundary of :func:`solve`."""
    return (f"the numerical linear algebra failed on {problem.name} ({type(exc).__name__}: "
            f"{exc}): the problem is probably badly scaled; rescale the units so the matrices, "
            "the control bounds and the maneuver have moderate sizes, or give a guess")


def _solve(problem: Problem, guess, init: str, settings: Settings) -> Solution:
    """:func:`solve` after the arguments were checked."""
    started = time.perf_counter()
    if isinstance(problem, TimeOptimalProblem) and (reason := unreachable_reason(problem)):
        return Solution.unreachable(problem, reason, settings)
    if problem.cost.kind != "time":
        return solve_fuel(problem, None if guess is None else _as_guess(guess), settings, solve)
    if problem.control_set is not None:
        return solve_set(problem, None if guess is None else _as_guess(guess), settings, solve)
    if init == "continuation" and guess is None:
        return _solve_by_continuation(problem, settings, started)
    requested = "user" if guess is not None else init
    best = None
    tried: list[str] = []
    out_of_time = False
    interrupted = None
    declined: list[SolveError] = []  # why starts could not form a candidate
    checked = False  # whether a proof that the target is unreachable was looked for
    # a start still running at the budget is interrupted (core.budget): nothing a user types
    # runs past the budget without saying so.  The clock is read between steps (an LP solve,
    # a Newton iteration), so work stops a step's length early and the solve returns within it
    stop = settings.time_budget - min(_LAST_STEP, 0.1 * settings.time_budget)
    with deadline(stop):
        try:
            if guess is not None:
                plan = [Start.given("user", _as_guess(guess))]
            else:
                plan = STARTS.starts(problem, init, settings, solve)
                if init == "auto" and isinstance(problem, TimeOptimalProblem):
                    _insert_modal_starts(plan, problem, settings)
        except OutOfTime:
            plan, interrupted = [], "planning the starts"
        for start in plan:
            if tried and time.perf_counter() - started > stop:
                out_of_time = True
                break
            if start.label == "lp" and not checked:
                # the cheap starts failed: before the LP start (which ran up to the 30 s
                # budget on the fuzz's unreachable targets), look for a proof that no
                # control reaches the target (one LP, and a verification when it separates)
                checked = True
                if (proof := _unreachable(problem, settings, started, tried,
                                          requested)) is not None:
                    return proof
            try:
                solution = _try_start(problem, start, settings, requested, tried, started,
                                      declined)
            except OutOfTime:
                interrupted = start.label
                break
            if solution is None:
                continue
            if solution.success:
                return solution
            if best is None or solution.status < best.status:
                best = solution
    # a proof that no control reaches the target outranks every start's failure
    if (best is None or not best.converged) and not checked and (
            proof := _unreachable(problem, settings, started, tried, requested)) is not None:
        return proof
    if interrupted is not None:
        text = (f"stopped after the time budget of {settings.time_budget:g} s (interrupted "
                f"in {interrupted}"
                + (f", after {', '.join(tried)}" if tried else "") + "); raise `time_budget`, "
                "or give a guess or another structure")
        if best is None:
            return Solution.out_of_time(problem, text, settings,
                                        StartInfo(interrupted, requested, len(tried) + 1))
        best.message += f" ({text})"
        best.stopped_by_budget = True
        best.init = StartInfo(best.init.method, best.init.requested, len(tried) + 1,
                              best.init.details)
        best.solve_time = time.perf_counter() - started
        return best
    if best is None:
        if time.perf_counter() - started > stop:
            # the starts declined because the clock ran out inside them (a nested solve)
            return Solution.out_of_time(
                problem, f"stopped after the time budget of {settings.time_budget:g} s before "
                f"any start gave a candidate ({'; '.join(tried)}); raise `time_budget`, or "
                "give a guess", settings, StartInfo("none", requested, len(tried)))
        raise SolveError("no initial guess could be formed: " + "; ".join(tried))
    if not best.success and isinstance(problem, TimeOptimalProblem) and (
            note := unresolvable_reason(problem, float(best.final_time))):
        # a hard problem, not necessarily a bad start: said first (after an unreachable target)
        best.message = f"{note}; {best.message}"
    beyond = [exc for exc in declined if isinstance(exc, NoHorizon)]
    if beyond and not best.converged:  # a start that reached the target refutes it
        # the LP saw nothing reach in a time span where later means more: say that first
        best.message = (f"the target appears to be unreachable: {beyond[0]}; the other starts "
                        f"failed too: {best.message}")
    elif not best.converged and (scanned := [exc for exc in declined
                                             if isinstance(exc, NoReach)]):
        # weaker evidence (no proof, no nested sets), still the likeliest reason: said first
        best.message = (f"the target may be unreachable: {scanned[0]}; the other starts "
                        f"failed too: {best.message}")
    if out_of_time:
        best.stopped_by_budget = True
        best.message += (f" (stopped after the time budget of {settings.time_budget:g} s with "
                         f"{len(tried)} of the starts tried: {', '.join(tried)}; raise "
                         "`time_budget`, or give a guess or another structure)")
    elif len(plan) > 1:
        best.message += (f" (tried {len(tried)} starts: {', '.join(tried)}; give a guess or "
                         "another structure to go on)")
    best.init = StartInfo(best.init.method, best.init.requested, len(tried), best.init.details)
    best.solve_time = time.perf_counter() - started
    return best


#: Seconds (at most a tenth of ``time_budget``) before the budget at which no further work
#: starts: the step running when the clock is read (an LP solve or a Newton iteration, up to
#: about a second here) must end within the budget (the fuzz's slowest unreachable targets
#: stopped at 30.0–30.9 s against 30 when work stopped at the budget itself).
_LAST_STEP = 1.5


def _unreachable(problem: Problem, settings: Settings, started: float, tried: list[str],
                 requested: str) -> Solution | None:
    """A failed Solution saying the target is unreachable, when a separating direction
    proves it (:func:`~bangbang.linear.reach.separation_reason`), else None."""
    if not isinstance(problem, TimeOptimalProblem):
        return None
    reason = separation_reason(problem)
    if reason is None:
        return None
    labels = ", ".join(entry.split(":", 1)[0] for entry in tried)
    proof = Solution.unreachable(problem, f"{reason} (found after the starts {labels})"
                                 if tried else reason, settings)
    proof.init = StartInfo("none", requested, len(tried))
    proof.solve_time = time.perf_counter() - started
    return proof


def _try_start(problem: Problem, start: Start, settings: Settings, requested: str,
               tried: list[str], started: float, declined: list) -> Solution | None:
    """One start: make its candidate, shoot, reduce, repair, certify (None: no candidate).

    ``tried`` gets the start's label (with the reason when no candidate could be formed),
    ``declined`` the exception of a start that could not form one.
    """
    try:
        candidate, details = start.make()
    except NoCandidate:
        return None
    except OutOfTime:
        raise
    except SolveError as exc:
        tried.append(f"{start.label}: {exc}")
        declined.append(exc)
        return None
    if isinstance(candidate, Solution):
        if candidate.success and candidate.problem is problem:  # solved by the start itself
            tried.append(start.label)
            candidate.init = StartInfo(start.label, requested, len(tried),
                                       {**candidate.init.details, **details})
            candidate.settings = settings  # the caller's, not the nested quick attempt's
            candidate.solve_time = time.perf_counter() - started
            return candidate
        candidate = candidate.control
    shooting, certificate = attempt(problem, candidate, settings, start.max_iter,
                                    defer_short=True)
    shooting, certificate, reduced = _reduce(problem, shooting, certificate, settings,
                                             start.max_iter)
    if reduced:
        details = {**details, "reduced": reduced}
    tried.append(start.label)
    if (certificate is not None and not certificate.passed and certificate.violations
            and problem.inputs == 1
            and (problem.target is None or not problem.is_linear)):
        repaired = repair(problem, BangBang(shooting.levels, shooting.switch_times,
                                            shooting.final_time), certificate,
                          tol=settings.tol, max_iter=settings.max_iter)
        if repaired is not None:
            shooting, certificate, rounds = repaired
            details = {**details, "repaired": rounds}
    if (certificate is not None and not certificate.passed and shooting.converged
            and problem.inputs == 1):
        pruned = _prune(problem, shooting, settings, start.max_iter)
        if pruned is not None:
            shooting, certificate, arc = pruned
            details = {**details, "pruned_arc": arc}
    if certificate is not None and certificate.faster is not None:
        # the certificate found a faster control without an arc too weak to trust
        faster = certificate.faster
        shooting, certificate = attempt(problem, faster, settings, start.max_iter)
        details = {**details, "refuted": len(faster.switch_times)}
    info = StartInfo(start.label, requested, len(tried), details)
    return Solution(problem, shooting, certificate, info, time.perf_counter() - started,
                    settings)


def _reduce(problem: Problem, shooting: ShootingResult, certificate: Certificate | None,
            settings: Settings, max_iter: int | None):
    """Structure reduction: while Newton drives arcs to zero (or converges with arcs below the
    time resolution), drop them and shoot again.  Returns the last shooting, its certificate,
    and how many arcs were dropped."""
    dropped = 0
    for _ in range(problem.n):
        vanishing = shooting.status == ShootingStatus.ARC_VANISHED
        if not (shooting.converged or vanishing):
            break
        control = BangBang.from_valid(shooting.levels, shooting.switch_times,
                                      shooting.final_time)
        shortest = (resolved_arc(settings.tol) * control.final_time if shooting.converged
                    else float(np.min(control.durations)) * 1.0001)
        reduced = merge_short_arcs(control, shortest)
        if reduced is None:
            break
        dropped += len(control.levels) - len(reduced.levels)
        shooting, certificate = attempt(problem, reduced, settings, max_iter, defer_short=True)
    if certificate is None and shooting.converged:  # a deferred one: what the reduction ends with
        certificate = certify(problem, shooting.levels, shooting.switch_times,
                              shooting.final_time, tol=settings.tol)
    return shooting, certificate, dropped


#: The shortest arcs of a converged, refused extremal that :func:`_prune` tries to remove.
_PRUNE_TRIES = 3


def _prune(problem: Problem, shooting: ShootingResult, settings: Settings,
           max_iter: int | None):
    """A converged extremal the certificate refused, shot again without one of its shortest
    arcs (a first or last arc with its switch, an interior one merged with its neighbours);
    the first that is certified: ``(shooting, certificate, arc)`` (1-based), else None.

    A target on a switching surface is reached by fewer switches than generic, and a start
    for the generic count converges to an extremal with a few short arcs whose φ only
    touches zero (fuzz seed 125: three leading arcs of 0.1–0.5 ms, refused as "not a simple
    zero"; without its second arc, merged, the no-switch optimum is certified at once).
    Arcs below the time resolution are the structure reduction's; these are longer.
    """
    control = BangBang.from_valid(shooting.levels, shooting.switch_times, shooting.final_time)
    last = len(control.levels) - 1
    if last < 1:
        return None
    levels, times = list(control.levels), list(control.switch_times)
    for arc in np.argsort(control.durations, kind="stable")[:_PRUNE_TRIES]:
        arc = int(arc)
        if arc == 0:
            candidate = BangBang(levels[1:], times[1:], control.final_time)
        elif arc == last:
            candidate = BangBang(levels[:-1], times[:-1], control.final_time)
        else:
            candidate = BangBang(levels[:arc] + levels[arc + 2:],
                                 times[:arc - 1] + times[arc + 1:], control.final_time)
        try:
            trial, verdict = attempt(problem, candidate, settings, max_iter, defer_short=True)
            trial, verdict, _ = _reduce(problem, trial, verdict, settings, max_iter)
        except OutOfTime:  # the clock: the refused extremal stands, with its reasons
            return None
        if verdict is not None and verdict.passed:
            return trial, verdict, arc + 1
    return None


#: A first Newton step longer than this many final times: the evenly spaced guess is far
#: (chains of 9 or more masses: 36 … 7e4; those of up to 8 converge from 0.02 … 2.3).
_FAR_GUESS = 3.0


def _insert_modal_starts(plan: list[Start], problem: TimeOptimalProblem,
                         settings: Settings) -> None:
    """A flexible structure (rigid body + 2 or more modes) is continued mode by mode: surer
    than a far evenly spaced guess, and far cheaper than the LP over all modes.  It goes
    before the quick heuristic when that guess is far, after it otherwise."""
    modal = modal_starts(problem, settings, solve)
    heuristic = next((k for k, s in enumerate(plan) if s.label == "heuristic"), None)
    if not modal or heuristic is None:
        plan[:0] = modal
        return
    guess, _ = plan[heuristic].make()
    far = newton_length(problem, guess) > _FAR_GUESS
    plan[heuristic + (0 if far else 1):heuristic + (0 if far else 1)] = modal


def _solve_by_continuation(problem: Problem, settings: Settings, started: float) -> Solution:
    """``init="continuation"``: a homotopy from an easy problem; ``"auto"`` if it fails."""
    try:
        solution, path = follow(homotopy_problem(problem), 0.0, 1.0, solve=solve,
                                **settings.to_dict())
    except SolveError as exc:
        return solve(problem, init="auto", **settings.to_dict())._note(f"(continuation: {exc})")
    solution.init = StartInfo(solution.init.method, "continuation", solution.init.attempts,
                              {**solution.init.details,
                               "path": [[float(s), float(tf), int(k)] for s, tf, k in path]})
    solution.solve_time = time.perf_counter() - started
    return solution
