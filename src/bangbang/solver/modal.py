"""Mode-by-mode continuation: the design for rigid + N modes from the one for N − 1.

The paper (Section 4) designs for the rigid mode first and adds flexible modes one by one.
Each new mode adds two conditions and so, by the counting principle, two switches.  The
design for ``N`` modes starts from the one for ``N - 1``: one of its switches is split into
three (``t - δ, t, t + δ`` with ``δ`` a fraction of the new mode's half period), trying the
switches nearest to mid-maneuver first, or a pulse pair that cancels the new mode's residual
vibration is inserted, the candidates ranked by the length of their first Newton step (affine
invariant).  When the N − 1 design already has as many switches as the N problem needs, its
structure is a candidate as it is.  When no local change works, the structure comes from the
dual of one reach LP (:func:`_dual_start`).

:func:`next_mode_design` is the step, for any problem that carries its modal data
(:class:`~bangbang.core.records.ModalInfo`); :func:`modal_starts` makes it a start of
:func:`bangbang.solve` for undamped mechanical problems in any coordinates (a chain of
masses, a user's own model), by a change to modal coordinates.
"""

from __future__ import annotations

import math

import numpy as np

from ..core.budget import OutOfTime
from ..core.control import BangBang, split_switch
from ..core.errors import InputError, SolveError
from ..core.records import ModalInfo
from ..core.settings import Settings
from ..linear.problem import TimeOptimalProblem
from ..starts.base import SolveFunction, Start, StartInfo
from ..starts.heuristic import newton_length
from ..starts.lp import banded_edges, lp_dual_structure
from .attempt import attempt
from .certificate import intermediate_designs
from .result import Solution

__all__ = ["cancelling_pulses", "modal_starts", "next_mode_design"]

#: δ = _SPLIT_FRACTION · π/ω_N: the new switches of the hub designs sit about 0.4 half
#: periods of the new mode either side of the split one.
_SPLIT_FRACTION = 0.4
#: How many split candidates (nearest mid-maneuver first) are ranked by Newton step.
_CANDIDATES = 5
#: Newton budget of the first, quick split attempt.
_QUICK_ITERATIONS = 15
#: The quick attempt is made only when the first Newton step is shorter than this fraction
#: of tf: the N−1 design is then a near neighbour (~1e-3 for N <= 8 of the hub; ~0.16 at
#: N = 9, where the optimum moves many switches at once).
_NEAR = 0.02
#: Horizons of the dual start, as fractions below tf(N−1): the first is the tightest; the
#: others lift the reach distance well above the LP tolerances (1e-7) for degenerate cases.
_DUAL_SHORTFALLS = (1e-9, 1e-7, 1e-5)
#: Grid cells per period of the new mode near the switches, in the order tried by the dual
#: start (24 variants of the 10-mode hub, EI 60-140, Jh 3-10: all certified either way, in
#: 16.5 s in all against 20.1 s with the order 20, 10, 40).
_CELLS_PER_PERIOD = (6, 20, 10, 40)


def _modal(problem: TimeOptimalProblem) -> ModalInfo:
    if problem.modal is None:
        raise InputError("the mode-by-mode designer needs a modal problem (rigid body + modes)")
    return problem.modal


def cancelling_pulses(problem: TimeOptimalProblem, previous: BangBang, mode: int, umax: float,
                      umin: float):
    """Pulse pairs that cancel the residual vibration of ``mode`` left by ``previous``.

    For ``η'' + ω²η = βu`` the complex amplitude ``a = η' + iωη`` at ``tf`` is
    ``∫ e^{iω(tf - t)} β u dt``; a pulse of jump ``Δ`` on ``[s, s + w]`` adds
    ``βΔ e^{iω(tf - s)} (1 - e^{-iωw}) / (iω)``.  Its modulus fixes ``w``, its phase fixes
    ``s`` up to multiples of the period: one candidate per arc, at the admissible ``s`` nearest
    the arc's middle.  The lower modes are disturbed by ``O(w)`` only, which Newton removes.
    """
    count = _modal(problem).modes + 1
    x, _ = problem.dynamics.endpoint(problem.x0, previous.levels, previous.edges, False)
    omega = float(_modal(problem).frequencies[mode])
    beta = float(_modal(problem).participation[mode])
    amplitude = x[count + mode] + 1j * omega * x[mode]
    tf = previous.final_time
    candidates = []
    edges = previous.edges
    for k, level in enumerate(previous.levels):
        jump = (umin if level == umax else umax) - level
        ratio = abs(omega * amplitude) / abs(2 * beta * jump)
        if ratio >= 1:
            continue
        width = 2 / omega * math.asin(ratio)
        # e^{iω(tf - s)} (1 - e^{-iωw}) = -iω a / (βΔ): solve for the phase of s
        target = -1j * omega * amplitude / (beta * jump) / (1 - np.exp(-1j * omega * width))
        base = tf - np.angle(target) / omega  # s ≡ base (mod 2π/ω)
        period = 2 * math.pi / omega
        start, end = edges[k] + 1e-3 * period, edges[k + 1] - width - 1e-3 * period
        if end <= start:
            continue
        middle = 0.5 * (start + end)
        s = base + period * round((middle - base) / period)
        while s < start:
            s += period
        while s > end:
            s -= period
        if not start <= s <= end:
            continue
        levels = list(previous.levels)
        times = list(previous.switch_times)
        other = umin if level == umax else umax
        levels[k + 1 : k + 1] = [other, level]
        times[k:k] = [s, s + width]
        candidates.append(BangBang(levels, times, tf))
    return candidates


def _continue(problem: TimeOptimalProblem, previous: BangBang, omega: float, settings: dict,
              solve: SolveFunction,
              candidates: int = _CANDIDATES, max_iter: int | None = None,
              max_step: float = np.inf) -> Solution | None:
    mid = 0.5 * previous.final_time
    order = np.argsort(np.abs(previous.switch_times - mid), kind="stable")[:_CANDIDATES]
    delta = _SPLIT_FRACTION * math.pi / omega
    # the N−1 structure itself when it already has as many unknowns as conditions (after a
    # design with extra switches, as N = 10 after N = 9 of the hub)
    guesses = [previous] if len(previous.switch_times) + 1 >= problem.n else []
    guesses += cancelling_pulses(problem, previous, _modal(problem).modes, problem.umax,
                                 problem.umin)
    guesses += [split_switch(previous, int(i), delta) for i in order]
    lengths = [newton_length(problem, g) for g in guesses]
    ranked = [guesses[k] for k in np.argsort(lengths, kind="stable")[:candidates]
              if lengths[k] <= max_step]
    options = dict(settings)
    if max_iter is not None:
        options["max_iter"] = min(options.get("max_iter", 100), max_iter)
    for tries, guess in enumerate(ranked, start=1):
        solution = solve(problem, guess, **options)
        if solution.success:
            solution.init = StartInfo("continuation", solution.init.requested, tries,
                                      {"from_modes": _modal(problem).modes - 1})
            return solution
    return None


def _dual_start(problem: TimeOptimalProblem, previous: BangBang, settings: dict) -> Solution | None:
    """The N-mode design from the dual of one LP at the N−1 design's time.

    More conditions cannot shorten the optimum, so ``tf(N−1)·(1 − 1e-9)`` is too short for the
    N-mode problem and the reach LP's dual there is a co-state estimate (see
    :func:`bangbang.initial.lp_dual_structure`).  The grid is fine only around the previous
    design's switches, coarse elsewhere: first a sixth of the new mode's period there (the
    dual only has to show the structure, which Newton then makes exact: 365 cells and 22 ms
    for the hub's N = 9 against 942 cells and 110 ms at a twentieth), then a twentieth, a
    tenth and a fortieth.  When the new mode costs almost no
    time (tf grows by ~1e-9), the reach distance at that horizon is near HiGHS's tolerances,
    the dual is nearly degenerate and the structure it shows depends on the grid and the
    horizon: coarser and finer grids and shorter horizons are tried before giving up (seen
    with EI = 80 and Jh = 10; the default data succeed at the first attempt).
    """
    period = 2 * math.pi / float(_modal(problem).frequencies[_modal(problem).modes])
    for shortfall in _DUAL_SHORTFALLS:
        horizon = previous.final_time * (1 - shortfall)
        for cells_per_period in _CELLS_PER_PERIOD:
            solution = _dual_attempt(problem, previous, horizon, period / cells_per_period,
                                     settings)
            if solution is not None:
                return solution
    return None


def _dual_attempt(problem: TimeOptimalProblem, previous: BangBang, horizon: float, fine: float,
                  settings: dict) -> Solution | None:

    first, last = previous.switch_times[0], previous.switch_times[-1]
    margin = 0.1 * (last - first) + 1e-3 * horizon
    edges = banded_edges(max(first - margin, 0.0), min(last + margin, horizon), horizon,
                         fine, 60)
    try:
        guess, costate0 = lp_dual_structure(problem, horizon, edges)
    except OutOfTime:
        raise
    except SolveError:
        return None
    shooting, certificate = attempt(problem, guess, Settings(**settings), costate0=costate0)
    if certificate is None:
        return None
    solution = Solution(problem, shooting, certificate,
                        StartInfo("lp-dual", "auto", 1, {"from_modes": _modal(problem).modes - 1,
                                                         "cells": len(edges) - 1}),
                        0.0, Settings(**settings))
    return solution if solution.success else None


def next_mode_design(problem: TimeOptimalProblem, previous: BangBang, settings: dict,
                     solve: SolveFunction, *, local_first: bool = False) -> Solution:
    """The certified design for ``problem`` (rigid + N modes) from the one for N − 1.

    The best split briefly (a few ms when the N − 1 design is a near neighbour); then the
    structure from the LP dual (when no local change works, as at N = 9 of the hub); then the
    other split candidates in full.  With ``local_first`` every local candidate is tried
    before the LP (a chain of masses: its N − 1 design is rarely a near neighbour, but a
    split converges in a few ms where the LP takes ~90).  Returns the best failed attempt,
    with a message, when none is certified (rather than a fine-grid LP, which takes minutes
    at this size).
    """
    modal = _modal(problem)
    omega = float(modal.frequencies[modal.modes])
    if local_first:
        found = _continue(problem, previous, omega, settings, solve)
        if found is None:
            found = _dual_start(problem, previous, settings)
    else:
        found = _continue(problem, previous, omega, settings, solve, candidates=1,
                          max_iter=_QUICK_ITERATIONS, max_step=_NEAR)
        if found is None:
            found = _dual_start(problem, previous, settings)
        if found is None:
            found = _continue(problem, previous, omega, settings, solve)
    if found is not None:
        return found
    solution = solve(problem, split_switch(previous, int(np.argmin(
        np.abs(previous.switch_times - 0.5 * previous.final_time))),
        _SPLIT_FRACTION * math.pi / omega), **settings)
    solution.message += (
        f" (continuation from {modal.modes - 1} modes: no candidate structure with "
        f"{2 * modal.modes + 1} switches was certified; the optimum may have more "
        "switches or arcs too short for double precision)"
    )
    return solution


#: Largest condition number of the mode shapes for the change to modal coordinates: it costs
#: about ``cond(Φ)·eps`` of accuracy, which the final solve in the problem's own coordinates
#: removes anyway; beyond 1e6 the modal problems would be too far from the true one.
_MODAL_CONDITION = 1e6


def _modal_form(problem: TimeOptimalProblem):
    """``(ω, β, ξ0, ξf)`` of an undamped rest-to-rest problem with one rigid and at least two
    flexible modes, in modal coordinates sorted by frequency, or None."""
    n = problem.n
    m = n // 2
    if n % 2 or m < 3:
        return None
    A, B = problem.A, problem.B
    if (np.any(A[:m, :m]) or not np.array_equal(A[:m, m:], np.eye(m)) or np.any(A[m:, m:])
            or np.any(B[:m])):
        return None
    eigenvalues, vectors = np.linalg.eig(-A[m:, :m])
    scale = max(1.0, float(np.max(np.abs(eigenvalues))))
    if (np.max(np.abs(eigenvalues.imag)) > 1e-10 * scale
            or np.min(eigenvalues.real) < -1e-10 * scale):
        return None
    vectors = vectors.real / np.linalg.norm(vectors.real, axis=0)
    if not np.linalg.cond(vectors) <= _MODAL_CONDITION:
        return None
    squares = np.where(np.abs(eigenvalues.real) < 1e-10 * scale, 0.0, eigenvalues.real)
    order = np.argsort(squares, kind="stable")
    squares, vectors = squares[order], vectors[:, order]
    if np.count_nonzero(squares == 0) != 1:  # exactly one rigid mode, which comes first
        return None
    inverse = np.linalg.inv(vectors)
    beta = inverse @ B[m:]
    xi0 = np.concatenate([inverse @ problem.x0[:m], inverse @ problem.x0[m:]])
    xif = np.concatenate([inverse @ problem.xf[:m], inverse @ problem.xf[m:]])
    flexible = np.r_[1:m, m + 1:n]
    size = max(float(np.max(np.abs(xif - xi0))), 1e-300)
    if np.max(np.abs(xi0[flexible])) > 1e-9 * size or np.max(np.abs(xif[flexible])) > 1e-9 * size:
        return None  # the modes' own targets are not rest: the pulses would aim wrong
    return np.sqrt(squares), beta, xi0, xif


def _truncated(problem: TimeOptimalProblem, form, modes: int) -> TimeOptimalProblem:
    """The rigid mode and the first ``modes`` flexible modes, in modal coordinates."""
    omega, beta, xi0, xif = form
    m = len(omega)
    count = modes + 1
    keep = np.r_[0:count, m:m + count]
    A = np.zeros((2 * count, 2 * count))
    A[:count, count:] = np.eye(count)
    A[count:, :count] = -np.diag(omega[:count] ** 2)
    B = np.concatenate([np.zeros(count), beta[:count]])
    modal = ModalInfo(modes=modes, assumed_modes=m - 1, frequencies=omega, participation=beta,
                      vectors=np.eye(m))
    return TimeOptimalProblem(A, B, xi0[keep], xif[keep], problem.umax, problem.umin,
                              name=f"{problem.name} (rigid + {modes} modes)", modal=modal)


def modal_starts(problem: TimeOptimalProblem, settings: Settings,
                 solve: SolveFunction) -> list[Start]:
    """The mode-by-mode continuation as a start of :func:`bangbang.solve`, for undamped
    rest-to-rest problems with a rigid body and at least two flexible modes (else none).

    The modes come from ``A``'s stiffness block by an eigendecomposition; the truncated
    problems live in modal coordinates; the switch times do not depend on the coordinates, so
    the last design is the guess for ``problem`` itself.
    """
    form = _modal_form(problem)
    if form is None:
        return []
    options = settings.to_dict()

    def continue_over_modes():
        last = len(form[0]) - 1
        # every design here is intermediate: the last, in modal coordinates, is the guess
        # that the solve shoots and certifies (in full) in the problem's own coordinates
        with intermediate_designs():
            control = solve(_truncated(problem, form, 0), **options)
            for modes in range(1, last + 1):
                if not control.success:
                    raise SolveError(f"the mode-by-mode continuation stopped at {modes - 1} "
                                     f"modes: {control.message}")
                control = next_mode_design(_truncated(problem, form, modes), control.control,
                                           options, solve, local_first=True)
        if not control.success:
            raise SolveError(f"the mode-by-mode continuation stopped at {last} modes: "
                             f"{control.message}")
        return control.control, {"from_modes": 0, "steps": last}

    return [Start("modal-continuation", continue_over_modes)]
