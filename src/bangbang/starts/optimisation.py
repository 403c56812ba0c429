"""A start by parameter optimisation in the arc lengths: minimise tf subject to x(tf) = xf.

Shooting on the switch times solves a square system: ``N = n − 1`` switches and ``tf`` for the
``n`` end conditions.  Some optimal controls have more switches than that (the hard spring
robust to ``k1`` and ``k2`` together: 9 switches for 8 independent conditions), and then every
solution of the square system with ``n − 1`` switches is a wrong extremal (or none at all), and
the state BVP with more switches is under-determined.  The classical remedy of the paper's
references [1–6] finds such structures: take a few spare arcs, and minimise
``tf = Σ_k w_k`` over the arc lengths ``w_k >= 0`` subject to ``x(tf; w) = xf``.  Spare arcs
the optimum does not need shrink to zero and are merged away; the ones it needs open.  The
constraint Jacobian is exact (``∂x(tf)/∂w_k = Σ_{i >= k} ∂x(tf)/∂t_i``, from the
state-transition matrices), so SLSQP converges superlinearly to a point where the multipliers
of the end conditions are the co-states ``λ(tf)`` (its KKT conditions are Pontryagin's
``φ(t_i) = 0`` and ``H(tf) = 0``).  The result is a start: the solver re-shoots it and the
certificate judges it.
"""

from __future__ import annotations

import numpy as np

from ..core.budget import check as check_budget
from ..core.contracts import Problem
from ..core.control import BangBang, merge_short_arcs, split_switch
from ..core.errors import IntegrationError, SolveError

__all__ = ["mirrored_pulse_pairs", "optimise_arcs"]

#: SLSQP's stopping tolerance on tf (tf ≈ 1–10): with the exact constraint Jacobian its last
#: steps are superlinear, and the hard spring robust to k1, k2 comes out with H(tf) inside the
#: certificate's tolerance (1e-8) at 1e-14 (at 1e-12 it misses: max |H| = 5e-8).
_FTOL = 1e-14
#: An arc shorter than this fraction of tf after the optimisation is a spare arc the optimum
#: does not use (SLSQP leaves them at its bound 0 or at rounding above it).
_SPARE_ARC = 1e-7


def optimise_arcs(problem: Problem, guess: BangBang, *, max_iter: int = 100) -> BangBang:
    """The minimum-time control with (at most) the arcs of ``guess``, by SLSQP on arc lengths.

    Parameters
    ----------
    problem : TimeOptimalProblem or NonlinearProblem
        A single-input problem with a target point.
    guess : BangBang
        Levels (fixed) and first arc lengths; give more arcs than the optimum may need.
    max_iter : int
        SLSQP iteration limit.

    Returns
    -------
    BangBang
        The optimal levels and times, with the arcs that shrank to zero merged away.

    Raises
    ------
    SolveError
        When SLSQP does not reach a point that meets the end conditions.

    References
    ----------
    The paper's references [1–6] (parameter optimisation of the switch times); D. Kraft,
    "A software package for sequential quadratic programming", DFVLR-FB 88-28, 1988 (SLSQP).
    """

    levels = np.asarray(guess.levels, dtype=float)
    arcs = len(levels)
    scale = max(float(np.linalg.norm(problem.xf - problem.x0)), 1e-300)
    memo: dict = {}

    def evaluate(w):
        key = w.tobytes()
        if key not in memo:
            check_budget("the arc-length optimisation")
            memo.clear()
            edges = np.concatenate([[0.0], np.cumsum(np.maximum(w, 0.0))])
            x_final, J = problem.dynamics.endpoint(problem.x0, levels, edges)
            # ∂x(tf)/∂w_k = Σ_{i >= k} ∂x(tf)/∂t_i (the last column is ∂/∂tf)
            memo[key] = ((x_final - problem.xf) / scale,
                         np.cumsum(J[:, ::-1], axis=1)[:, ::-1] / scale)
        return memo[key]

    w0 = np.asarray(guess.durations, dtype=float)
    try:
        result = _minimise(evaluate, w0, arcs, max_iter)
    except IntegrationError as exc:  # a trial the optimiser tried blew up (finite escape)
        raise SolveError(f"the arc-length optimisation left the region where the arcs can be "
                         f"integrated ({exc})") from None
    w = np.maximum(result.x, 0.0)
    residual = float(np.linalg.norm(evaluate(result.x)[0]))
    if not np.isfinite(residual) or residual > 1e-8:
        raise SolveError(f"the arc-length optimisation did not meet the end conditions "
                         f"(‖x(tf) − xf‖/‖xf − x0‖ = {residual:.1e}: {result.message})")
    return _merged(levels, w)


def _minimise(evaluate, w0, arcs: int, max_iter: int):
    """SLSQP on the arc lengths: least tf subject to the end conditions."""
    from scipy.optimize import minimize

    return minimize(lambda w: float(np.sum(w)), w0, jac=lambda w: np.ones(arcs),
                    method="SLSQP", bounds=[(0.0, None)] * arcs,
                    constraints=[{"type": "eq", "fun": lambda w: evaluate(w)[0],
                                  "jac": lambda w: evaluate(w)[1]}],
                    options={"maxiter": max_iter, "ftol": _FTOL})


def _merged(levels: np.ndarray, w: np.ndarray) -> BangBang:
    """The control of arc lengths ``w``, with the spare arcs merged away."""
    edges = np.cumsum(w)
    keep = w > _SPARE_ARC * edges[-1]
    # merge the spare arcs: first drop zero-length ones, then join equal neighbours
    control = BangBang.from_valid(levels, edges[:-1], edges[-1]) if np.all(keep) else None
    if control is None:
        merged_levels: list[float] = []
        merged_edges = [0.0]
        for level, length in zip(levels[keep], w[keep], strict=True):
            if merged_levels and merged_levels[-1] == level:
                merged_edges[-1] += length
            else:
                merged_levels.append(level)
                merged_edges.append(merged_edges[-1] + length)
        control = BangBang(merged_levels, merged_edges[1:-1], merged_edges[-1])
    shorter = merge_short_arcs(control, _SPARE_ARC * control.final_time)
    return shorter if shorter is not None else control


def mirrored_pulse_pairs(control: BangBang, width: float = 0.025) -> list[BangBang]:
    """``control`` with a pulse pair inserted at each of two mirror-image switches.

    For a rest-to-rest design symmetric in time (``t_i + t_{N+1-i} = tf``), the pairs of
    switches ``(i, N + 1 − i)`` from the middle outward; each variant has four more
    switches, i.e. two more than a design with two more conditions needs, so the
    arc-length optimisation (:func:`optimise_arcs`) may still shrink a spare pair away.

    Parameters
    ----------
    control : BangBang
        A design with ``N`` switches, e.g. the one robust to fewer parameters.
    width : float
        Half-width of each pulse as a fraction of ``tf``.

    Returns
    -------
    list of BangBang
    """
    count = len(control.switch_times)
    variants = []
    for i in range((count - 1) // 2, -1, -1):
        j = count - 1 - i
        if i >= j:
            continue
        delta = width * control.final_time
        variants.append(split_switch(split_switch(control, j, delta), i, delta))
    return variants
