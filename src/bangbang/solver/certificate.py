"""The co-state boundary-value problem and the Pontryagin certificate (the paper's Section 1.3).

Given converged switch times, ``λ(0)`` solves the linear equations ``φ(t_i) = 0`` at every
switch and ``H(tf) = 0``; the certificate then checks the whole interval: ``φ`` has the sign
that selects each arc's level, its zeros are exactly the switch times and simple, ``H ≡ 0``.
"""

from __future__ import annotations

import math
import weakref
from collections.abc import Iterator
from contextlib import contextmanager
from contextvars import ContextVar
from dataclasses import dataclass, field
from typing import Any, NamedTuple, cast

import numpy as np

from ..core.budget import no_deadline
from ..core.contracts import Problem
from ..core.control import BangBang
from ..core.display import Rows, html_table, markdown_table
from ..core.errors import SolveError
from ..core.threads import owns_blas_threads
from ..linear.pontryagin import MAX_SAMPLES_PER_ARC, SAMPLES_PER_PERIOD, undersampled_arcs
from ..linear.problem import TimeOptimalProblem
from ..linear.reach import equilibrium_residual_ok, held_at_rest, holding_controls
from .shooting import end_conditions, maneuver_size

__all__ = ["Certificate", "certify", "intermediate_designs", "resolved_arc"]

# Tolerances, each relative to the scale of the quantity it bounds.
#: Co-state BVP residual ``‖R λ0 - r‖ / (‖R‖‖λ0‖ + 1)``: the equations are solved by an SVD, so
#: anything above rounding (≈1e-15) times a generous conditioning factor means inconsistency.
COSTATE_RESIDUAL_TOL = 1e-8
#: ``max |H| / max(1, max |λᵀ f|)`` on the grid: H is constant on each arc of a linear system,
#: so its variation is rounding in the products λᵀf.
HAMILTONIAN_TOL = 1e-8
#: Slope of ``φ`` at a switch relative to ``max|φ| / tf``: a smaller slope is a (numerically)
#: double zero, where φ touches zero instead of crossing it.
SIMPLE_ZERO_TOL = 1e-6
#: ``|φ|`` below this fraction of ``max|φ|`` away from the switches is treated as touching
#: zero; it is far above rounding and far below any honest margin.
TOUCH_TOL = 1e-9
#: Boundary residual ``‖x(tf) - xf‖ / max(‖xf - x0‖, ‖xf‖)`` for the certificate to apply.
BOUNDARY_TOL = 1e-8
#: An arc shorter than ``sqrt(tol)·tf`` is below the time resolution of a solve to ``tol``:
#: it moves the final state by O(arc²), which the tolerance cannot see, so such an arc is an
#: artefact (a switch pair merging, or a spurious last arc) and is never certified.
def resolved_arc(tol: float) -> float:
    """The shortest arc, as a fraction of tf, that a solve to ``tol`` can resolve."""
    return float(np.sqrt(tol))


#: ``max_arc |φ| / max_arc ‖λ‖‖b‖`` below this on some arc: the arc's sign rests on the
#: last digits of the co-states, so the structure without it is tried before a global claim
#: (the hub's 8-mode design has 3e-10 on its weakest arc and survives the test; fuzz seeds
#: 161, 225, 294 had 3e-12 … 1e-10 and were refuted).
WEAK_ARC = 1e-6
#: Central part of each arc over which the sign margin is measured (ends excluded because
#: φ vanishes linearly at the switches).
_MARGIN_TRIM = 0.1


@dataclass
class Certificate:
    """Outcome of the Pontryagin check.

    Attributes
    ----------
    passed : bool
        All checks held.
    scope : str
        ``"global"``: for a controllable (normal) linear system a passed check proves the
        control is the unique time-optimal one.  ``"global-time"``: tf is the global minimum
        time, but the switching function of some input vanishes identically, so its control
        is not unique.  ``"local"``: the necessary conditions hold (nonlinear systems).
    costate0 : ndarray
        ``λ(0)`` from the co-state BVP.
    reasons : list of str
        Why it failed (empty when passed).
    sign_margin : float
        ``min s·φ(t) / max|φ|`` over the central 80 % of every arc, where ``s = -1`` on
        ``umax`` arcs and ``+1`` on ``umin`` arcs; positive when the signs are right.
    min_switch_slope : float
        Smallest ``s·φ'(t_i)`` at a switch relative to ``max|φ| / tf`` (positive: φ crosses
        zero in the direction that flips the control).
    max_abs_hamiltonian : float
        ``max |H(t)|`` on the grid.
    costate_residual : float
        Relative residual of the co-state BVP.
    boundary_residual : float
        ``‖x(tf) - xf‖₂``.
    samples_per_arc : int
        Largest grid size used on an arc.
    statement : str
        What a passed certificate proves, in words.
    grid : dict
        The check's time grid and the trajectories on it (``t``, ``x``, ``phi``, …), for plots.
    violations : list of tuple
        ``(arc index, first, last)`` time spans where φ has the wrong sign or touches zero.
    singular_inputs : list of int
        Several inputs: the (0-based) inputs whose switching function vanishes identically;
        their control is not unique (scope ``"global-time"``).  JSON: 1-based, with
        ``unique``.
    multipliers : ndarray or None
        ``ν`` of the transversality condition ``λ(tf) = Cᵀ ν`` for a target set ``C x = d``
        (JSON ``target_multipliers``).
    second_order : dict or None
        The second-order sufficient conditions (:func:`second_order_check`): set by
        :func:`solve` for nonlinear problems, None otherwise (JSON ``second_order`` only when
        set).  When it passed, its ``statement`` says the control is a strict strong local
        minimum; ``scope`` is unchanged.
    abnormal : bool
        Whether the multiplier is abnormal (``λ0 = 0``: ``H = λᵀf`` vanishes without the
        cost term), because no normal one (``H = 1 + λᵀf = 0``) has the right signs (JSON
        ``abnormal``, only when True).
    faster : BangBang or None
        A control that reaches the target sooner, found by dropping an arc whose φ is too
        small against ``‖λ‖‖b‖`` to trust (then ``passed`` is False); internal, not in the JSON.
    """

    passed: bool
    scope: str
    costate0: np.ndarray
    reasons: list = field(default_factory=list)
    sign_margin: float = float("nan")
    min_switch_slope: float = float("nan")
    max_abs_hamiltonian: float = float("nan")
    costate_residual: float = float("nan")
    boundary_residual: float = float("nan")
    samples_per_arc: int = 0
    statement: str = ""
    grid: dict = field(default_factory=dict, repr=False)
    #: ``(arc index, first, last)`` time spans where φ has the wrong sign (or touches zero)
    violations: list = field(default_factory=list, repr=False)
    #: inputs (0-based) whose switching function vanishes identically (several inputs only)
    singular_inputs: list = field(default_factory=list)
    #: ``ν`` of the transversality condition ``λ(tf) = Cᵀ ν`` (target sets only)
    multipliers: np.ndarray | None = None
    #: the second-order check (:func:`second_order_check`), when one was made
    second_order: dict | None = None
    #: the multiplier is abnormal (λ0 = 0)
    abnormal: bool = False
    #: a faster control found when an arc too weak to trust was dropped (then not passed)
    faster: Any = field(default=None, repr=False)

    def _summary_rows(self) -> Rows:
        """``λ(0)`` and the certificate's line of :meth:`Solution.summary`."""
        lam = ", ".join(f"{v:.6g}" for v in self.costate0)
        return [
            ("λ(0)", f"[{lam}]"),
            ("certificate", f"{'passed' if self.passed else 'FAILED'} ({self.scope}); sign margin "
             f"{self.sign_margin:.3g}, min switch slope {self.min_switch_slope:.3g}, "
             f"max |H| {self.max_abs_hamiltonian:.1e}"),
            *self._second_order_rows(),
        ]

    def _second_order_rows(self) -> Rows:
        """One line on the second-order check, when one was made."""
        check = self.second_order
        if check is None:
            return []
        if not check["passed"]:
            return [("second order", "not proved: " + "; ".join(check["reasons"]))]
        if check["reduced"]:
            return [("second order", "strict strong local minimum (reduced form: critical cone "
                     f"{{0}}, Jacobian condition {check['jacobian_condition']:.3g})")]
        return [("second order", "strict strong local minimum (min eigenvalue "
                 f"{check['min_eigenvalue']:.3g} ± {check['eigenvalue_error']:.1e} on a cone "
                 f"of dimension {check['cone_dimension']})")]

    def _title(self) -> str:
        return f"certificate: {'PASSED' if self.passed else 'FAILED'} ({self.scope})"

    def _display_rows(self) -> Rows:
        rows: Rows = [(None, self.statement)] if self.statement else []
        rows += [(None, f"reason: {r}") for r in self.reasons]
        rows += self._summary_rows()
        rows += [("co-state BVP", f"relative residual {self.costate_residual:.1e}"),
                 ("boundary", f"‖x(tf) - xf‖ = {self.boundary_residual:.1e}")]
        if self.second_order is not None:
            rows += [(None, self.second_order["statement"])]
        return rows

    def _repr_html_(self) -> str:
        """The certificate's numbers as an HTML table (the digits of ``Solution.summary()``)."""
        return html_table(self._title(), self._display_rows())

    def _repr_markdown_(self) -> str:
        """The certificate's numbers as a Markdown table."""
        return markdown_table(self._title(), self._display_rows())

    def to_dict(self) -> dict:
        """JSON-ready fields (the solution JSON's ``certificate``)."""
        return {
            "passed": bool(self.passed),
            "scope": self.scope,
            "costate0": [float(v) for v in self.costate0],
            "reasons": list(self.reasons),
            "statement": self.statement,
            "sign_margin": float(self.sign_margin),
            "min_switch_slope": float(self.min_switch_slope),
            "max_abs_hamiltonian": float(self.max_abs_hamiltonian),
            "costate_residual": float(self.costate_residual),
            "boundary_residual": float(self.boundary_residual),
            "samples_per_arc": int(self.samples_per_arc),
            **({"singular_inputs": [j + 1 for j in self.singular_inputs],
                "unique": not self.singular_inputs} if self.scope == "global-time"
               or self.singular_inputs else {}),
            **({"target_multipliers": [float(v) for v in self.multipliers]}
               if self.multipliers is not None else {}),
            **({"second_order": dict(self.second_order)}
               if self.second_order is not None else {}),
            **({"abnormal": True} if self.abnormal else {}),
        }


@owns_blas_threads(size=lambda problem, *args, **kwargs: problem.n)
def certify(problem: Problem, levels, switch_times, final_time: float, *,
            tol: float = 1e-12) -> Certificate:
    """Solve the co-state BVP and check Pontryagin's conditions on the whole interval.

    Parameters
    ----------
    problem : TimeOptimalProblem
    levels : array_like, shape (N + 1,)
    switch_times : array_like, shape (N,)
    final_time : float
    tol : float
        The tolerance the switch times were solved to: arcs shorter than ``sqrt(tol)·tf`` are
        below its time resolution and fail the check.

    Returns
    -------
    Certificate

    References
    ----------
    The paper, Section 1.3 (Eqs. 15a, 15b); L. S. Pontryagin et al., *The Mathematical Theory
    of Optimal Processes* (1962); for the uniqueness of time-optimal controls of normal linear
    systems, H. Hermes and J. P. LaSalle, *Functional Analysis and Time Optimal Control* (1969).
    """
    levels = np.asarray(levels, dtype=float)
    switch_times = np.asarray(switch_times, dtype=float)
    edges = np.concatenate([[0.0], switch_times, [final_time]])
    try:
        context = problem.dynamics.pontryagin(problem.x0, levels, edges)
        verdict = _certify_in(problem, context, levels, switch_times, final_time, tol)
    except (np.linalg.LinAlgError, ValueError, FloatingPointError, OverflowError) as exc:
        # co-states or samples that overflow (inf/NaN rows for LAPACK): no proof, said so;
        # the solve goes on with its other starts instead of ending in an exception
        return Certificate(
            passed=False, scope="local", costate0=np.full(problem.n, np.nan),
            reasons=[f"the certificate's linear algebra failed ({type(exc).__name__}: {exc}): "
                     "the co-states overflow or lose every digit over this horizon"],
            statement="no proof: the necessary conditions could not be evaluated")
    other = getattr(problem.dynamics, "other_anchor", None)
    if not verdict.passed and other is not None:
        # where the co-states span many orders of magnitude, the rounding of one anchor (λ(0)
        # or λ(tf)) can fail a true extremal that the other resolves (fuzz seed 87: max |H|
        # 5.9e-8 forward, 5e-15 anchored at tf): judge in the more accurate one
        alternative = other(problem.x0, levels, edges)
        if alternative is not None:
            try:
                second = _certify_in(problem, alternative, levels, switch_times, final_time,
                                     tol)
            except (np.linalg.LinAlgError, ValueError, FloatingPointError, OverflowError):
                # the other anchor overflowed (fuzz seed 1064 with e^{-Aᵀ tf} beyond double
                # range): it gives no second opinion, and the first verdict stands
                return verdict
            if second.passed:
                return second
    return verdict


def _certify_in(problem: Problem, context, levels: np.ndarray, switch_times: np.ndarray,
                final_time: float, tol: float, abnormal_only: bool = False) -> Certificate:
    """:func:`certify` in one view of the co-states (``context``); ``abnormal_only`` skips
    the normal multiplier (see the time bound below)."""
    edges = np.concatenate([[0.0], switch_times, [final_time]])
    reasons: list[str] = []
    boundary_residual = _check_boundary(problem, context, levels, reasons)
    reached = not reasons and problem.target is None  # then checked state by state, below
    state_reason_at = len(reasons)
    durations = np.diff(edges)
    for k in np.flatnonzero(durations < resolved_arc(tol) * final_time):
        reasons.append(f"arc {k + 1} lasts {durations[k]:.1e} s, below the time resolution "
                       f"sqrt(tol)·tf = {resolved_arc(tol) * final_time:.1e} s: its switches "
                       "are an artefact; remove them")
    if problem.is_linear and len(levels) > 1:
        # an end arc that only holds the start (or the target) at rest is waiting: the same
        # control without it gets there sooner.  A review: the double integrator with
        # 0 <= u <= 1 waiting 1 s at rest, then u = 1 to (0.5, 1), passed "local" with an
        # abnormal multiplier at twice the optimal time
        A, B = problem.dynamics.A, problem.dynamics.B
        ends = [(0, problem.x0, "start")]
        if problem.target is None:
            ends.append((len(levels) - 1, problem.xf, "target"))
        for arc, x, what in ends:
            if equilibrium_residual_ok(A, B, x, levels[arc], levels[arc], levels[arc]):
                reasons.append(f"arc {arc + 1} only holds the {what} at rest (its control keeps "
                               f"it fixed): the control without that arc gets there sooner")
    if problem.is_linear:
        rate = problem.dynamics.fastest_rate
        for k in undersampled_arcs(rate, durations):
            # a review: one arc of 102 945 s on x'' + x = u, samples one period apart,
            # certified global where the same arc reaches the target at t = 1.03
            reasons.append(
                f"arc {k + 1} spans {durations[k] * rate / (2 * np.pi):.3g} periods of the "
                f"fastest mode, more than the sign check resolves ({MAX_SAMPLES_PER_ARC} "
                f"samples, {SAMPLES_PER_PERIOD} per period): φ's sign cannot be made sure "
                "between them")
    costates = _solve_costates(problem, context, levels, len(switch_times), final_time,
                               reasons, abnormal_only)
    costate0 = costates.costate0
    groups = context.sample(costate0)
    if reached and (state_reason := _check_each_state(problem, context, groups)):
        reasons.insert(state_reason_at, state_reason)
    expected = _expected_signs(problem, levels)
    scale, max_abs_h, singular = _check_hamiltonian(problem, groups, reasons, context.nodes,
                                                    levels, abnormal=costates.abnormal)
    sign_margin, violations = _check_signs(context, costate0, groups, levels, expected, scale,
                                           singular, reasons)
    if costates.abnormal:
        # the null vector came from rows equilibrated in the states' units: φ must vanish at
        # every switch against its own size, which no change of units moves
        at_switches = np.array([context.phi_at(float(t), costate0) for t in switch_times])
        if at_switches.size and float(np.max(np.abs(at_switches))) > (
                COSTATE_RESIDUAL_TOL * float(scale[0])):
            reasons.append(
                f"the abnormal multiplier does not make φ vanish at the switches (max "
                f"|φ(t_i)|/max|φ| = {float(np.max(np.abs(at_switches))) / scale[0]:.1e})")
    min_slope = _check_switch_slopes(context, costate0, expected, switch_times,
                                     scale / final_time, singular, reasons)
    nested = problem.is_linear and _reachable_sets_nested(problem)
    unique = not singular
    scope = ("global" if unique else "global-time") if nested else "local"
    faster = None
    if (not reasons and nested and problem.inputs == 1 and problem.target is None
            and _REFUTE_WEAK_ARCS.get()):
        faster = _refute_weak_arcs(problem, levels, switch_times, final_time, groups, tol,
                                   reasons)
    sooner = float("nan")
    if not reasons:
        sooner = time_bound(problem, context, groups, final_time, costates.multipliers)
        if np.isnan(sooner) and nested:
            reasons.append("the worth of the target's miss in time cannot be bounded here, so "
                           "global optimality is not proven")
        if sooner > TIME_TOL * final_time and not costates.abnormal and not abnormal_only:
            # a target on the boundary of the reachable set (a switching-surface target held
            # at rest) has a normal multiplier only as large as rounding lets it be, whose
            # bound proves nothing, and an abnormal one that bounds tf to sqrt(rounding):
            # either is a multiplier of the control, so the better bound stands (fuzz seeds
            # 2945 and 3089, at their constructing times to 1e-9)
            second = _certify_in(problem, context, levels, switch_times, final_time, tol,
                                 abnormal_only=True)
            if second.passed:
                return second
        if sooner > TIME_TOL * final_time:
            what = ("the multiplier is abnormal (λ0 = 0), where the reachable set's boundary "
                    "moves out only at second order" if costates.abnormal else
                    "the co-states are large (next to an abnormal point), where the reachable "
                    "set's boundary moves out slowly")
            reasons.append(
                f"{what}: the miss of the target could be worth more than {TIME_TOL:.0e}·tf "
                f"(= {TIME_TOL * final_time:.1e} s) of tf = {final_time:.6g} s; tighten the "
                "end conditions (a smaller `tol`) or give the target more exactly")
        elif costates.abnormal and np.isnan(sooner):
            costates = costates._replace(note=costates.note + (
                "; no end is held at rest, so how much sooner xf itself could be reached than "
                "the end x(tf) the control reaches is not bounded (near an abnormal multiplier "
                "a miss within the tolerance can be worth far more time than a normal one's)"))
        elif costates.abnormal:
            costates = costates._replace(note=costates.note + (
                f" (so tf is exact only to {sooner:.1e} s: the boundary moves out at second "
                "order)"))
        elif sooner > TIME_NOTE * final_time:
            costates = costates._replace(note=costates.note + (
                f"; the target is reached no sooner than {sooner:.1e} s before tf (the worth "
                "of its miss, ‖λ(tf)‖ being large)"))
    passed = not reasons
    transversality = _transversality_note(problem, costates.multipliers)
    if not passed:
        statement = "no proof: the necessary conditions fail"
    elif nested and unique:
        statement = (
            "proves global time-optimality: the system is controllable (normal), so the "
            "extremal control is the unique time-optimal one" + transversality + costates.note
        )
    elif nested:
        names = ", ".join(str(j + 1) for j in singular)
        statement = (
            "proves that tf is the global minimum time, but not that the control is unique: "
            f"the switching function of input {names} vanishes identically (the pair "
            f"(A, b_{singular[0] + 1}) is not controllable), so Pontryagin's principle leaves "
            "that input free and other controls reach the target as fast" + transversality
            + costates.note
        )
    elif problem.is_linear:
        statement = ("proves the necessary conditions of Pontryagin's principle, not global "
                     "optimality: " + _not_nested_reason(problem) + ", so the reachable sets "
                     "need not grow with time and an extremal need not be the fastest"
                     + transversality + costates.note)
    else:
        statement = ("proves the necessary conditions of Pontryagin's principle (a local "
                     "statement)" + costates.note)
    return Certificate(
        passed=passed,
        scope=scope,
        costate0=context.initial_costate(costate0),
        reasons=reasons,
        sign_margin=sign_margin,
        min_switch_slope=min_slope,
        max_abs_hamiltonian=max_abs_h,
        costate_residual=costates.residual,
        boundary_residual=boundary_residual,
        samples_per_arc=int(max(g.count for g in groups)),
        statement=statement,
        grid=_stitch(groups),
        violations=violations,
        singular_inputs=[int(j) for j in singular] if problem.inputs > 1 else [],
        multipliers=costates.multipliers,
        abnormal=costates.abnormal,
        faster=faster,
    )


#: False while a continuation makes designs it only steps through (:func:`intermediate_designs`)
_REFUTE_WEAK_ARCS: ContextVar[bool] = ContextVar("refute_weak_arcs", default=True)


@contextmanager
def intermediate_designs() -> Iterator[None]:
    """Certificates made inside skip the weak-arc trial (:func:`_refute_weak_arcs`).

    For a continuation's intermediate designs (the hub's rigid + 1 … N − 1 modes on the way
    to N), which are never reported: they only lead to the next design, and the design the
    solve returns is certified afterwards with the trial.  For the hub the trials always
    failed (the structures without a weak interior arc are overdetermined) and were 60 of the
    220 ms of ``solve`` with 10 modes.
    """
    token = _REFUTE_WEAK_ARCS.set(False)
    try:
        yield
    finally:
        _REFUTE_WEAK_ARCS.reset(token)


def _weak_arcs(groups, input_norm: float) -> tuple[float, int]:
    """The least, over the arcs, of ``max_arc |φ| / max_arc ‖λ‖‖b‖``, and that arc.

    An arc where φ stays this small against the co-states' own size is decided by the last
    digits of ``λ``: its sign, and so the proof, rests on cancellation (a pair of tiny arcs
    left at the start of a target on a switching surface: φ ≈ 1e-11 of ‖λ‖‖b‖ there).
    """
    ratios = _arc_ratios(groups, input_norm)
    where = int(np.argmin(ratios))
    return float(ratios[where]), where


def _arc_ratios(groups, input_norm: float) -> np.ndarray:
    """``max_arc |φ| / max_arc ‖λ‖‖b‖`` of every arc (indexed by arc)."""
    arcs = max(int(np.max(g.arcs)) for g in groups) + 1
    ratios = np.full(arcs, np.inf)
    for g in groups:
        size = np.linalg.norm(g.costates, axis=-1) * input_norm
        ratios[g.arcs] = np.max(np.abs(_columns(g.phi)[..., 0]), axis=1) / np.maximum(
            np.max(size, axis=1), 1e-300)
    return ratios


def _refute_weak_arcs(problem: Problem, levels, switch_times, final_time: float, groups,
                      tol: float, reasons: list[str]) -> BangBang | None:
    """Try the structure without the weakest arc when its φ is near the co-states' rounding.

    Such an arc's sign cannot be trusted to prove optimality, so the structure without it is
    shot: a first or last arc is dropped, an interior one merged with its neighbours.  If
    that control reaches the target sooner, the extremal is not optimal: a reason is added
    and the faster control returned (the solver certifies it in its own right).  If not,
    nothing is refuted and the certificate stands on its margins.
    """
    from .shooting import shoot

    ratios = _arc_ratios(groups, float(np.linalg.norm(problem.dynamics.B)))
    arc = int(np.argmin(ratios))
    ratio = float(ratios[arc])
    if not ratio < WEAK_ARC or len(levels) < 2:
        return None
    shooting = None
    for candidate in _without_weak_arcs(levels, switch_times, final_time, ratios, arc):
        try:
            # the verdict must not depend on the clock: a deadline here would pass the
            # extremal unrefuted (each trial ends by its own 30 iterations)
            with no_deadline():
                trial = shoot(problem, *candidate, tol=tol, max_iter=30)
        except (SolveError, ValueError, np.linalg.LinAlgError):  # an unfollowable structure
            continue
        if trial.converged and trial.final_time < final_time * (1 - 1e-12):
            # faster only if it reaches the target by the certificate's own test, state by
            # state (scaled units: a "converged" one-switch trial missed v2 by 0.53, a million
            # times its motion, and refuted the benchmark's optimum)
            edges = np.concatenate([[0.0], trial.switch_times, [trial.final_time]])
            context = problem.dynamics.pontryagin(problem.x0, trial.levels, edges)
            missed: list[str] = []
            _check_boundary(problem, context, np.asarray(trial.levels), missed)
            if missed or _check_each_state(problem, context,
                                           context.sample(np.zeros(problem.n))):
                continue
            shooting = trial
            break
    if shooting is None:
        return None
    reasons.append(
        f"arc {arc + 1} has |φ| at {ratio:.1e} of ‖λ‖‖b‖, below the {WEAK_ARC:.0e} that the "
        f"co-states resolve, and without it the target is reached sooner (tf = "
        f"{shooting.final_time:.10g} < {final_time:.10g}, {len(shooting.switch_times)} "
        "switches): this extremal is not optimal")
    return BangBang.from_valid(shooting.levels, shooting.switch_times, shooting.final_time)


def _without_weak_arcs(levels, switch_times, final_time: float, ratios: np.ndarray,
                       arc: int) -> list[tuple]:
    """The structures the weak-arc trial shoots, most likely first: the weakest arc dropped
    at an end, or taken out of the interior with the neighbour on either side (alternation
    kept); and where weak arcs run from the start or to the end, the first or last ``j`` of
    them dropped.  Fuzz seed 1332 (eight states, a target on a switching surface) had three
    weak arcs of 1e-4 to 2e-3 s at the start; the trial took the weakest, the third, out
    with the long arc after it, which converged to nothing faster, and the extremal was
    certified global at tf = 2.4193 against the constructing control's 2.4165."""
    last = len(levels) - 1
    out: list[tuple] = []
    if arc == 0:
        out.append((levels[1:], switch_times[1:], final_time))
    elif arc == last:
        out.append((levels[:-1], switch_times[:-1], switch_times[-1]))
    else:
        for pair in ((arc, arc + 1), (arc - 1, arc)):
            if pair[0] == 0 or pair[1] == last:
                continue  # an end arc and its neighbour: the runs below drop those
            keep = [k for k in range(len(levels)) if k not in pair]
            times = [t for i, t in enumerate(switch_times) if i not in (pair[0] - 1, pair[0])]
            out.append((levels[keep], np.array(times), final_time))
    weak = ratios < WEAK_ARC
    leading = int(np.argmin(weak)) if not weak.all() else len(levels) - 1
    trailing = int(np.argmin(weak[::-1])) if not weak.all() else len(levels) - 1
    out += [(levels[j:], switch_times[j:], final_time) for j in range(1, leading + 1)
            if not (arc == 0 and j == 1)]
    out += [(levels[:-j], switch_times[:-j], switch_times[-j]) for j in range(1, trailing + 1)
            if not (arc == last and j == 1)]
    return out


def _not_nested_reason(problem: Problem) -> str:
    if problem.target is not None:
        return "x0 is not an equilibrium under a control strictly inside the bounds"
    return ("neither x0 nor xf is an equilibrium under a control strictly inside the bounds")


def _transversality_note(problem: Problem, multipliers) -> str:
    if problem.target is None or multipliers is None:
        return ""
    return ("; the target is a set C x = d, and transversality λ(tf) = Cᵀν holds with "
            f"ν = [{', '.join(f'{v:.6g}' for v in multipliers)}]")


def _expected_signs(problem: Problem, levels: np.ndarray) -> np.ndarray:
    """``s = -1`` where a level is the upper bound (φ < 0 selects umax), ``+1`` else;
    shape ``(N + 1,)`` for one input, ``(N + 1, m)`` for several."""
    return np.where(levels == problem.umax, -1.0, 1.0)


def _reachable_sets_nested(problem: Problem) -> bool:
    """Whether the sets reachable from ``x0`` (or those that reach ``xf``) grow with time.

    They do when ``x0`` (or ``xf``) is an equilibrium under a control ``u0`` strictly inside
    the bounds, ``A x + B u0 = 0``: waiting there with ``u0`` keeps every earlier set inside the
    later ones, and for a normal system inside their interiors.  Then a target on the boundary
    of the set of time ``tf`` (what Pontryagin's principle gives) is not reached sooner, and the
    extremal is the unique time-optimal control (Hermes & LaSalle 1969, Thm. 15.1); without it
    an extremal may well be beaten (from a moving start, or with bounds that exclude 0).
    """
    if problem.inputs > 1:
        return _interior_equilibrium(problem)
    return held_at_rest(cast(TimeOptimalProblem, problem))


def _interior_equilibrium(problem: Problem) -> bool:
    """Several inputs: is ``A x + B u0 = 0`` solved by a ``u0`` strictly inside the box, at
    ``x0`` (or at ``xf`` for a target point)?  (:func:`_interior_controls`.)"""
    return bool(_interior_controls(problem))


#: Per problem: the held ends and their controls, for several inputs (:func:`_bound_ends`).
_CONTROLS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _interior_controls(problem: Problem) -> list[tuple[str, np.ndarray]]:
    """Several inputs: ``("start", u0)`` when ``A x0 + B u0 = 0`` for a ``u0`` strictly inside
    the box (the LP's, furthest from the bounds), and ``("end", u0)`` likewise for a target
    point; cached per problem."""
    if problem in _CONTROLS:
        return _CONTROLS[problem]
    from scipy.optimize import linprog

    A, B = problem.dynamics.A, problem.dynamics.B
    width = np.asarray(problem.umax) - np.asarray(problem.umin)
    m = B.shape[1]
    held = []
    ends = [("start", problem.x0)] + ([("end", problem.xf)] if problem.target is None else [])
    for side, x in ends:
        drift = A @ x
        scale = max(float(np.max(np.abs(B))) * float(np.max(width)), 1e-300)
        # unknowns (u0, s): maximise s with umin + s·w <= u0 <= umax - s·w, B u0 = -A x
        cost = np.zeros(m + 1)
        cost[-1] = -1.0
        upper = np.hstack([np.eye(m), width[:, None]])
        lower = np.hstack([-np.eye(m), width[:, None]])
        result = linprog(cost, A_ub=np.vstack([upper, lower]),
                         b_ub=np.concatenate([problem.umax, -np.asarray(problem.umin)]),
                         A_eq=np.hstack([B, np.zeros((len(x), 1))]) / scale,
                         b_eq=-drift / scale, bounds=[(None, None)] * m + [(None, 0.5)],
                         method="highs")
        if result.status == 0 and result.x[-1] > 1e-9:
            if (equilibrium_residual_ok(A, B, x, result.x[:-1], problem.umin, problem.umax)
                    or not np.any(drift)):
                held.append((side, np.asarray(result.x[:-1], dtype=float)))
    _CONTROLS[problem] = held
    return held


def _bound_ends(problem: Problem) -> list[tuple[str, np.ndarray]]:
    """The held ends and their controls (one value per input) from which :func:`time_bound`
    bounds how much sooner the target could be reached: linear problems, any number of
    inputs; with a target set, the start only."""
    if not problem.is_linear:
        return []
    if problem.inputs == 1:
        if problem.target is None:
            return [(side, np.array([u0])) for side, u0 in _held_ends(problem)]
        return [(side, np.array([u0])) for side, u0 in
                holding_controls(cast(TimeOptimalProblem, problem))]
    return _interior_controls(problem)


def _check_boundary(problem: Problem, context, levels, reasons: list[str]) -> float:
    """``‖x(tf) − xf‖`` (the target must be reached) and every arc at a bound (state by state:
    :func:`_check_each_state`)."""
    boundary_residual = float(np.linalg.norm(end_conditions(problem, context.nodes[-1])))
    # relative to the states' own size (not to 1): a tiny maneuver is not reached by being small
    aim = float(np.linalg.norm(problem.xf)) if problem.target is None else problem.target.scale
    size = max(maneuver_size(problem), aim)
    if boundary_residual > BOUNDARY_TOL * size:
        what = "‖x(tf) - xf‖" if problem.target is None else problem.target.residual_label
        reasons.append(
            f"the control does not reach the target ({what} = {boundary_residual:.1e})"
        )
    at_bound = (levels == problem.umax) | (levels == problem.umin)
    off_bounds = [k + 1 for k in np.flatnonzero(~at_bound.reshape(len(levels), -1).all(axis=1))]
    if off_bounds:
        reasons.append(
            f"arcs {off_bounds} are not at a control bound: the control is not bang-bang"
        )
    return boundary_residual


def _check_each_state(problem: Problem, context, groups) -> str | None:
    """The end condition state by state, against how far each state moves on the sampled
    trajectory: with states in units 1e14 apart (the benchmark with x1 in 1e-7 and v2 in
    1e7) a miss of 0.07 is 7e-9 of ‖xf‖ = 1e7 but a million times v2's whole excursion, and a
    one-switch control at tf = 5.60 was certified global against the optimum's 4.22.  The
    excursion is taken over the samples, not the switch states alone: a one-arc optimum of
    an oscillator returns its velocity to 0, and at the nodes v never moved."""
    nodes = np.asarray(context.nodes, dtype=float)
    size = max(maneuver_size(problem), float(np.linalg.norm(problem.xf)))
    excursion = np.max(np.abs(nodes - problem.x0), axis=0)
    for g in groups:
        excursion = np.maximum(excursion, np.max(np.abs(g.states - problem.x0), axis=(0, 1)))
    scale = np.maximum(np.maximum(excursion, np.abs(problem.xf - problem.x0)), 1e-12 * size)
    miss = np.abs(nodes[-1] - problem.xf)
    worst = int(np.argmax(miss / scale))
    if miss[worst] <= BOUNDARY_TOL * scale[worst]:
        return None
    name = problem.state_names[worst] if problem.state_names else f"x{worst + 1}"
    return (f"the control does not reach the target in state {name}: it misses by "
            f"{miss[worst]:.1e}, against a motion of {scale[worst]:.1e} of that state")


def _motion_units(problem: Problem, nodes) -> np.ndarray:
    """Each state's motion (from ``x0`` to the switch states ``nodes`` and ``xf``), rounded
    to a power of 2 and floored at 1e-8 of the largest: units in which no state is much
    larger than another, whatever units the user's are."""
    nodes = np.asarray(nodes, dtype=float)
    motion = np.max(np.abs(nodes - problem.x0), axis=0)
    if problem.target is None:
        motion = np.maximum(motion, np.abs(problem.xf - problem.x0))
    largest = float(np.max(motion)) if motion.size else 0.0
    if not (np.isfinite(largest) and largest > 0):
        return np.ones(problem.n)
    _, exponent = np.frexp(np.maximum(motion, 1e-8 * largest))
    return np.ldexp(1.0, exponent)


class _Costates(NamedTuple):
    costate0: np.ndarray
    residual: float  #: relative residual of the co-state BVP
    note: str  #: what the statement adds for a degenerate structure
    multipliers: np.ndarray | None  #: ν of λ(tf) = Cᵀν for a target set
    abnormal: bool = False  #: λ0 = 0: every row is met with a zero right-hand side


def _solve_costates(problem: Problem, context, levels, switches: int, final_time: float,
                    reasons: list[str], abnormal_only: bool = False) -> _Costates:
    """``λ(0)`` from the co-state BVP: ``λ(t) = Ψ(t) λ(0)`` is linear in ``λ(0)``, with rows
    ``φ(t_i) = 0`` and ``H(tf) = 0``; a family of solutions when the structure is degenerate.

    A target set ``C x(tf) = d`` adds the transversality rows ``Nᵀ λ(tf) = 0`` (``N`` spans
    the null space of ``C``: ``λ(tf)`` lies in the row space of ``C``)."""
    rows = context.costate_rows()
    final_map = None
    if problem.target is not None:
        final_map = context.final_map()  # λ(tf) = M · (the unknown)
        free = problem.target.free_directions_at(context.nodes[-1])
        if free.shape[1]:
            rows = np.vstack([rows[:-1], free.T @ final_map, rows[-1:]])
    rhs = np.zeros(len(rows))
    rhs[-1] = -1.0
    # equilibrated rows: φ(t_i) rows scale with |b|, the H row with |f| (umax times larger),
    # and unscaled the small ones sink below lstsq's rank cutoff in a problem of large units
    norms = np.linalg.norm(rows, axis=1)
    norms[norms == 0] = 1.0
    rows, rhs = rows / norms[:, None], rhs / norms
    # and the unknowns in the units of each state's motion (powers of 2, exact): the rank,
    # the null space and the residual are then the same in any units of the states.  In
    # states 1e16 apart (x → diag(1e-8, 1e8) x of an oscillator) λ(0)'s small component was
    # lost below the large one's rounding, and H came out 0.17 where the optimum has 0.
    # (Not by the rows' own column sizes: a column of rounding, 2.5e-29 where the exact
    # entry is 0, was blown up to full weight.)
    columns = _motion_units(problem, context.nodes)
    rows = rows / columns
    scaled, _, rank, _ = np.linalg.lstsq(rows, rhs, rcond=None)
    residual = float(
        np.linalg.norm(rows @ scaled - rhs)
        / (np.linalg.norm(rows, 2) * np.linalg.norm(scaled) + 1.0)
    )
    costate0 = scaled / columns
    note = ""
    null = (_null_space_of(rows) / columns[:, None] if rank < problem.n
            else np.zeros((problem.n, 0)))
    normal = residual <= COSTATE_RESIDUAL_TOL and not abnormal_only
    if null.shape[1] and normal:
        # fewer independent conditions than states (a degenerate structure): λ(0) ranges over
        # λp + Z c, and the proof needs just one member of that family to satisfy the signs
        costate0, normal = _best_multiplier(context, costate0, null, levels, problem)
        if normal:
            note = (f"; λ(0) is not unique ({null.shape[1]}-dimensional family: the structure "
                    "has fewer switches than generic), and a member satisfying the conditions "
                    "was selected by a linear program")
    abnormal = False
    if not normal and null.shape[1] and _abnormal_allowed(problem):
        # no normal multiplier: an abnormal one (λ0 = 0) is a member of Z alone.  The
        # oscillator x'' + 2x = u from rest to its one-arc turning point (1, 0): φ ∝
        # sin(ω(tf − t)) vanishes at 0 and tf, and λ(tf) ⟂ f(tf), so no λ has H = 1 + λᵀf = 0
        candidate, abnormal = _best_multiplier(context, np.zeros(problem.n), null, levels,
                                               problem)
        if abnormal:
            costate0 = candidate / np.linalg.norm(candidate * columns)
            residual = float(np.linalg.norm(rows @ (costate0 * columns))
                             / np.linalg.norm(rows, 2))
            note = ("; the multiplier is abnormal (λ0 = 0: no λ with H = 1 + λᵀf = 0 has the "
                    "right signs, and one with H = λᵀf = 0 has): the target lies where the "
                    "reachable set's boundary stops moving outward, e.g. the turning point of "
                    "an oscillation driven by one arc")
    if not normal and not abnormal:
        if (null.shape[1] and problem.inputs == 1 and not _abnormal_allowed(problem)
                and _best_multiplier(context, np.zeros(problem.n), null, levels, problem)[1]):
            # say what was found, though it proves nothing here (fuzz-free example: the
            # spring x'' = −1.5x − x³ + u from rest to its one-arc turning point x = 1)
            reasons.append(
                "the only multipliers with the right signs are abnormal (λ0 = 0: H = λᵀf), "
                "which are certified only for linear systems of one input and a target point "
                "(docs/certificate.md), so nothing is proven; this may still be the optimum")
        elif residual > COSTATE_RESIDUAL_TOL:
            reasons.append(
                f"the co-state BVP has no solution (relative residual {residual:.1e}): no λ"
                " makes φ vanish at every switch with H(tf) = 0"
            )
        else:
            reasons.append(
                f"{switches} switches leave λ(0) in a {null.shape[1]}-dimensional "
                "family and no member of it has the right signs everywhere"
            )
    multipliers = None
    if final_map is not None:
        C = problem.target.jacobian(context.nodes[-1])
        multipliers = np.linalg.lstsq(C.T, final_map @ costate0, rcond=None)[0]
    return _Costates(costate0, residual, note, multipliers, abnormal)


#: ``max|φ_j|·(umax_j − umin_j)`` (the most input ``j`` can change H by, in H's unit) below
#: which its switching function counts as vanishing identically (several inputs).
SINGULAR_TOL = 1e-9


def _columns(phi: np.ndarray) -> np.ndarray:
    """φ samples with the input axis last (one input: a trailing axis of one)."""
    return phi[..., None] if phi.ndim == 2 else phi


def _check_hamiltonian(problem: Problem, groups, reasons: list[str], nodes=None,
                       levels=None, abnormal: bool = False) -> tuple[np.ndarray, float, list[int]]:
    """``max |φ_j|`` per input (the scales of the sign checks), ``max |H|``, which must vanish,
    and the inputs whose φ vanishes identically (several inputs: singular, not unique).

    An abnormal multiplier (``λ0 = 0``, ``‖λ(0)‖ = 1``) has ``H = λᵀf``, with no 1 to measure
    it against: :func:`_check_abnormal_hamiltonian` judges it against its own terms."""
    if abnormal:
        return _check_abnormal_hamiltonian(problem, groups, reasons, levels)
    scale = np.max([np.max(np.abs(_columns(g.phi)), axis=(0, 1)) for g in groups], axis=0)
    singular: list[int] = []
    if problem.inputs == 1:
        if not scale[0] > 0:
            scale = np.ones(1)
            reasons.append("the switching function vanishes identically (singular arc)")
    else:
        # φ_j·(umax_j − umin_j) is what input j can change H by, in H's own unit (the 1 in
        # H = 1 + λᵀf): independent of the units of the states, unlike ‖λ‖‖b_j‖
        width = np.atleast_1d(np.subtract(problem.umax, problem.umin))
        for j in range(problem.inputs):
            if scale[j] * width[j] > SINGULAR_TOL:
                continue
            if not problem.is_linear:
                reasons.append(f"φ_{j + 1} vanishes on the whole interval: a singular arc of "
                               f"input {j + 1}, which bang-bang shooting does not solve")
            elif _normal_input(problem, j):
                reasons.append(f"φ_{j + 1} nearly vanishes on the whole interval although "
                               f"(A, b_{j + 1}) is controllable: its sign cannot be decided")
            else:
                singular.append(j)
            scale[j] = 1.0
    max_abs_h = max(float(np.max(np.abs(1.0 + g.work))) for g in groups)
    work_scale = max(float(np.max(np.abs(g.work))) for g in groups)
    if problem.is_linear:
        # each sample's rounding of λᵀf is relative to ‖λ(t)‖‖f(t)‖ (λ's own error is
        # relative to its norm), not to the sum (large co-states of a strongly damped mode
        # cancel in it), and never to another sample's; the norms are taken in the units of
        # each state's motion: in the user's, in units 1e16 apart, they let H = 0.83 pass, and
        # a control 6e-5 s too slow was certified "global" (an independent review's case)
        A, B = problem.dynamics.A, problem.dynamics.B
        units = _motion_units(problem, nodes)
        worst = 0.0
        for g in groups:
            drive = (np.asarray(levels)[g.arcs] @ B.T if B.ndim == 2
                     else np.asarray(levels)[g.arcs, None] * B)
            f = g.states @ A.T + drive[:, None, :]
            terms = (np.linalg.norm(g.costates * units, axis=-1)
                     * np.linalg.norm(f / units, axis=-1))
            worst = max(worst, float(np.max(np.abs(1.0 + g.work)
                                            / np.maximum(1.0, np.maximum(terms, np.abs(g.work))))))
        h_failed = worst > HAMILTONIAN_TOL
    else:
        h_failed = max_abs_h > HAMILTONIAN_TOL * max(1.0, work_scale)
    if h_failed:
        reasons.append(f"H is not identically zero (max |H| = {max_abs_h:.1e})")
    return scale, max_abs_h, singular


#: Per problem (immutable, hashed by identity): its held ends (every certificate asks).
_HELD: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _abnormal_allowed(problem: Problem) -> bool:
    """Whether an abnormal multiplier (λ0 = 0) is looked for: linear, one input, a target
    point (its H test, :func:`_check_abnormal_hamiltonian`, is written for these).  With an
    end held at rest its time bound makes the verdict global; from a start that is not (fuzz
    seeds 2774, 2879, 2923, …: one-signed bounds from rest, switching-surface targets, each
    at its constructing time), the necessary conditions it proves are a local statement, as
    a normal multiplier's are there."""
    return problem.is_linear and problem.inputs == 1 and problem.target is None


def _held_ends(problem: Problem) -> list[tuple[str, float]]:
    """``("start", u0)`` when ``A x0 + b u0 = 0`` for a ``u0`` strictly inside the bounds, and
    ``("end", u0)`` likewise for ``xf`` (one input, linear, a target point): the ends from
    which :func:`time_bound` can bound how much sooner the target could be reached."""
    if not problem.is_linear or problem.inputs != 1 or problem.target is not None:
        return []
    if problem not in _HELD:
        _HELD[problem] = holding_controls(cast(TimeOptimalProblem, problem))
    return _HELD[problem]


#: Per problem: ``A`` balanced, ``D⁻¹AD``, and the diagonal of ``D`` (:func:`time_bound`).
_BALANCED: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _balanced(problem: Problem) -> tuple[np.ndarray, np.ndarray]:
    """``(D⁻¹AD, diag D)`` by LAPACK's balancing (powers of 2, no permutation), cached."""
    if problem not in _BALANCED:
        from scipy.linalg import matrix_balance

        balanced, (scaling, _) = matrix_balance(problem.dynamics.A, permute=False,
                                                separate=True)
        _BALANCED[problem] = (balanced, scaling)
    return _BALANCED[problem]



#: Largest bound on how much sooner the target could be reached, relative to tf, that a
#: certificate may leave (:func:`time_bound`): tf to five digits at the least.  Fuzz seed
#: 1064 (nearly uncontrollable, states of 1e7, ‖λ‖ = 100) has 8e-6 from the rounding of its
#: states alone; the review's near-abnormal cases have 1e-3 and more.
TIME_TOL = 1e-5
#: Above this (relative to tf) a passed certificate states its bound: tf is not exact to the
#: shooting's tolerance there.
TIME_NOTE = 1e-8
#: Points of the geometric grid (1e-12·tf … 2·TIME_TOL·tf, ratio 1.05) on which φ is
#: integrated.
_TIME_GRID = 300
#: The grid over ``tf``: far enough to decide (beyond ``TIME_TOL·tf`` the certificate fails
#: whatever the bound is).
_UNIT_GRID = np.concatenate([[0.0], np.geomspace(1e-12, 2 * TIME_TOL, _TIME_GRID)])
#: Terms of the Taylor series of ``e^{±As} b`` on ``‖A‖ s <= 1/2`` (error below 1e-40).
_SERIES_TERMS = 40


def _phi_from_end(coefficients: np.ndarray, costate: np.ndarray, A: np.ndarray, b: np.ndarray,
                  sign: float, s: np.ndarray) -> np.ndarray:
    """``costateᵀ e^{sign·A s} b`` at each ``s`` (measured from the end concerned): by the
    Taylor series (``coefficients``, :func:`_first_gain`) where ``‖A‖₁ s <= 1/2``, by
    ``expm`` beyond."""
    near = s * float(np.abs(A).sum(axis=0).max()) <= 0.5
    out = np.empty(len(s))
    out[near] = np.polynomial.polynomial.polyval(s[near], coefficients)
    if not np.all(near):
        from scipy.linalg import expm

        out[~near] = expm(sign * A[None] * s[~near, None, None]) @ b @ costate
    return out


def _first_gain(costate, A, b, sign: float, w: float, delta: float, s: np.ndarray) -> float:
    """The first ``s`` at which ``w ∫₀^s |φ|`` (bounded below) exceeds ``delta``, else
    ``s[-1]``.

    A normal multiplier usually gets there at the first grid point: there
    ``|φ| >= |φ(0)| − |λᵀAb| s − ‖λ‖₁‖b‖∞(norm·s)²e^{norm·s}`` decides it in a few scalar
    products (``norm`` bounds both ``‖A‖₁`` and ``‖A‖∞``, so ``|λᵀAᵏb| <= ‖λ‖₁ ‖b‖∞
    normᵏ``).  Otherwise φ is evaluated in full a chunk at a time (``expm`` beyond the
    Taylor series is costly)."""
    norm = max(float(np.abs(A).sum(axis=0).max()), float(np.abs(A).sum(axis=1).max()))
    phi0, slope = float(costate @ b), float(costate @ (A @ b))
    step = float(s[1])
    if norm * step <= 1.0:
        drop = abs(slope) * step + float(np.linalg.norm(costate, 1)) * float(
            np.abs(b).max()) * (norm * step) ** 2 * math.exp(norm * step)
        if 0.5 * w * max(abs(phi0) - drop, 0.0) * step > delta:
            return step
    coefficients = np.empty(_SERIES_TERMS)  # costateᵀ (sign·A)ʲ b / j!, once for all chunks
    v = b.astype(float)
    for k in range(_SERIES_TERMS):
        coefficients[k] = costate @ v
        v = sign * (A @ v) / (k + 1)
    total, start = 0.0, 0
    while start < len(s) - 1:
        stop = min(len(s), start + 50)
        phi = np.abs(_phi_from_end(coefficients, costate, A, b, sign, s[start:stop]))
        # a lower bound of the integral: each interval at half the smaller of its end values
        gains = total + 0.5 * w * np.cumsum(np.minimum(phi[:-1], phi[1:])
                                            * np.diff(s[start:stop]))
        beyond = np.flatnonzero(gains > delta)
        if beyond.size:
            return float(s[start + beyond[0] + 1])
        total, start = float(gains[-1]), stop - 1
    return float(s[-1])


#: Rounding of one arc's map and of the product with it, per entry and relative to
#: ``|E_k||v_k|``, before the exponential's condition number ``1 + ‖A‖Δt``: 4 unit roundoffs.
_ARC_ROUNDING = 4.4e-16


def _rounding_of_end(problem: Problem, context) -> np.ndarray:
    """An estimate, state by state and from above, of the rounding in the computed
    ``x(tf)``: what each arc rounds (:data:`_ARC_ROUNDING` times ``(1 + ‖A‖Δt_k)|E_k||v_k|``),
    carried to ``tf`` by the absolute values of the exact product of the later maps.

    Each state's last digits at the size of its own motion were the allowance before, and
    states that grow along the way lose more: fuzz seed 3030 (unstable, growth 4.7e8, in
    units of 1e-13) has ``x(tf)`` 3.5e-20 from its double-precision value by 50-digit arcs,
    350 times its computed miss; this says 6.2e-20.  On seed 1064 (states of 4e7) it says
    9.0e-8 against the 50-digit arcs' 8.0e-9 (a product of |E|'s said 1.9e-7)."""
    nodes = np.asarray(context.nodes, dtype=float)
    _, maps = problem.dynamics.propagate(problem.x0, context.levels, context.durations)
    n = problem.n
    # the sign of what an arc rounds is unknown, but not the cancellations in the product
    # of the maps after it
    error = np.zeros(n + 1)
    later = np.eye(n + 1)
    norm = problem.dynamics.block_norm
    for k in range(len(maps) - 1, -1, -1):
        local = np.abs(maps[k]) @ np.append(np.abs(nodes[k]), 1.0)
        # e^M's relative condition number is about ‖M‖ (Higham, Functions of Matrices, 10.2)
        error += np.abs(later) @ (_ARC_ROUNDING * (1.0 + norm * context.durations[k]) * local)
        later = later @ maps[k]
    motion = np.max(np.abs(nodes - problem.x0), axis=0)
    if problem.target is None:  # (a target set's xf has NaN for its free entries)
        motion = np.maximum(motion, np.abs(problem.xf - problem.x0))
    return np.maximum(error[:n], 1e-15 * motion)


def time_bound(problem: Problem, context, groups, final_time: float,
               multipliers: np.ndarray | None = None) -> float:
    """How much sooner than ``tf`` the *given* target could be reached, at most, when its
    start (or the target) is held at rest by a control ``u0`` strictly inside the bounds
    (NaN when neither is, and for nonlinear problems).  ``multipliers`` are the ν of
    ``λ(tf) = Cᵀν`` for a target set ``C x = d``.

    From a held start, with ``y = x − x0`` and ``v = u − u0``, the support function of the
    set reachable at ``T`` along ``c = −λ(tf)`` is ``h(T) = ∫₀ᵀ σ(cᵀe^{Aτ}b) dτ`` with
    ``σ(z) >= w|z|``, ``w = min(umax − u0, u0 − umin)``, so ``h(tf) − h(T) >= w ∫₀^{tf−T} |φ|``
    (``φ(t) = λ(tf)ᵀe^{A(tf−t)}b``).  The target is reached at ``T`` only if
    ``h(tf) − h(T) <= cᵀ(x(tf) − xf) = δ``, the worth of the miss (with a rounding allowance):
    ``tf − T`` is at most the ``Δ`` at which ``w ∫₀^Δ |φ|`` exceeds ``δ``.  A held target is
    the same argument reversed in time, with φ integrated back from ``tf``.

    A normal multiplier from a held start has ``|φ(0)|·|u − u0| = 1`` (``H = 0``), so
    ``Δ ≈ δ``; but ``δ`` grows with ``‖λ‖``, without bound next to an abnormal point (an
    independent review: ``‖λ(tf)‖ = 3.8e5`` made a miss of 8e-9 worth 1e-4 s, 34× the time
    resolution, and the certificate said "global").  An abnormal multiplier (``λ0 = 0``) has
    ``φ(0) = 0`` and ``Δ ~ sqrt(δ)``.

    Several inputs: ``σ(z) = Σ_j σ_j(z_j) >= w_j|z_j|`` for each input ``j`` alone, so the best
    of the inputs' bounds holds.  A target set: ``λ(tf)ᵀy = νᵀd`` on all of it, so the worth
    of the miss is ``δ = |νᵀ(C x(tf) − d)|``.  (Without these a near-abnormal control of two
    inputs, and one to a target line, were certified global 9.6e-5 s too slow: a review.)
    """
    ends = _bound_ends(problem)
    if not ends or (problem.target is not None and multipliers is None):
        return float("nan")
    # φ in balanced coordinates (D⁻¹AD, D⁻¹b, Dλ: the same φ): in states 1e15 apart e^{As}'s
    # small entries are lost to rounding, and the bound came out 20× too small (a review)
    A, scaling = _balanced(problem)
    inputs = np.asarray(problem.dynamics.B, dtype=float).reshape(problem.n, -1) / scaling[:, None]
    first = min(groups, key=lambda g: int(np.min(g.arcs)))
    last = max(groups, key=lambda g: int(np.max(g.arcs)))
    costate_start = first.costates[int(np.argmin(first.arcs)), 0]
    costate_end = last.costates[int(np.argmax(last.arcs)), -1]
    end = np.asarray(context.nodes[-1], dtype=float)
    worth = (float(costate_end @ (end - problem.xf)) if problem.target is None
             else float(np.asarray(multipliers) @ problem.target.residual(end)))
    delta = abs(worth) + float(np.abs(costate_end) @ _rounding_of_end(problem, context))
    s = final_time * _UNIT_GRID
    best = float("inf")
    umax, umin = np.atleast_1d(problem.umax), np.atleast_1d(problem.umin)
    for side, u0 in ends:
        for j, b in enumerate(inputs.T):
            w = min(float(umax[j] - u0[j]), float(u0[j] - umin[j]))
            if not w > 0:
                continue
            # φ(t) near t = 0 is λ(0)ᵀe^{−At}b; near tf it is λ(tf)ᵀe^{A s}b, s = tf − t
            reach = (_first_gain(costate_start * scaling, A, b, -1.0, w, delta, s)
                     if side == "start" else
                     _first_gain(costate_end * scaling, A, b, 1.0, w, delta, s))
            best = min(best, reach)
    return best


def _check_abnormal_hamiltonian(problem: Problem, groups, reasons: list[str],
                                levels) -> tuple[np.ndarray, float, list[int]]:
    """:func:`_check_hamiltonian` for ``λ0 = 0`` (one input, linear: see
    :func:`_held_ends`): ``max |λᵀf| <= tol·max Σ|λ_i f_i|`` over the samples.

    Against its own terms ``Σ|λ_i f_i|``, which do not change with the units of the states
    (``‖λ‖‖f‖`` does: in units 1e14 apart a normal multiplier with a large ‖λ‖, λᵀf = −1,
    passed as abnormal, and its time bound then proved nothing — an independent review)."""
    scale = np.array([max(float(np.max(np.abs(g.phi))) for g in groups)])
    if not scale[0] > 0:
        reasons.append("the switching function vanishes identically (singular arc)")
        scale = np.ones(1)
    levels = np.asarray(levels, dtype=float)
    max_abs_h = terms = 0.0
    for g in groups:
        for row, arc in enumerate(g.arcs):
            f = g.states[row] @ problem.dynamics.A.T + levels[arc] * problem.dynamics.B
            terms = max(terms, float(np.max(np.sum(np.abs(g.costates[row] * f), axis=-1))))
            max_abs_h = max(max_abs_h, float(np.max(np.abs(g.work[row]))))
    # against the largest terms on the trajectory (where λ and f are nearly orthogonal
    # component by component, both vanish and their ratio is rounding over rounding)
    worst = max_abs_h / max(terms, 1e-300)
    if worst > HAMILTONIAN_TOL:
        reasons.append(f"H = λᵀf is not identically zero for the abnormal multiplier "
                       f"(max |λᵀf| / Σ|λ_i f_i| = {worst:.1e})")
    return scale, max_abs_h, []


def _normal_input(problem: Problem, column: int) -> bool:
    """Whether ``(A, b_j)`` is controllable (then φ_j cannot vanish on an interval)."""
    from ..linear.problem import CONTROLLABILITY_TOL, controllability_margin

    B = problem.dynamics.B
    return controllability_margin(problem.dynamics.A, B[:, column]) >= CONTROLLABILITY_TOL


def _phi_name(inputs: int, j: int) -> str:
    return "φ" if inputs == 1 else f"φ_{j + 1}"


def _check_signs(context, costate0, groups, levels, expected, scale: np.ndarray,
                 singular: list[int], reasons: list[str]) -> tuple[float, list]:
    """φ has the sign that selects each arc's level inside every arc, and no touch of zero.

    Returns the sign margin and the ``(arc, first, last)`` spans where φ has the wrong sign
    or touches zero (where switches are missing).
    """
    inputs = len(scale)
    expected = expected.reshape(len(levels), inputs)
    level_columns = levels.reshape(len(levels), inputs)
    sign_margin = np.inf
    touches = []
    violations = []
    for g in groups:
        phi = _columns(g.phi)
        for j in range(inputs):
            if j in singular:
                continue
            signed = expected[g.arcs, j, None] * phi[..., j] / scale[j]
            trim = max(1, int(_MARGIN_TRIM * g.count))
            sign_margin = min(sign_margin, float(np.min(signed[:, trim : g.count + 1 - trim])))
            interior = signed[:, 1:-1]
            bad = interior < -TOUCH_TOL
            for row in np.flatnonzero(np.any(bad, axis=1)):
                where = g.times[row, 1:-1][bad[row]]
                violations.append((int(g.arcs[row]), float(where.min()), float(where.max())))
                level = level_columns[g.arcs[row], j]
                reasons.append(
                    f"{_phi_name(inputs, j)} has the wrong sign on arc {g.arcs[row] + 1} for t "
                    f"in [{where.min():.6g}, {where.max():.6g}] (level {level:g}): extra "
                    "switches are needed there"
                )
            # a small local minimum of s·φ between grid points may hide a double zero
            left, mid, right = interior[:, :-2], interior[:, 1:-1], interior[:, 2:]
            minima = np.argwhere((mid <= left) & (mid <= right) & (mid < 1e-2))
            suspects = [(row, k) for row, k in minima if not np.any(bad[row])]
            if suspects:
                touches += [(arc, t, value, j) for arc, t, value in _refine_touches(
                    context, costate0, expected[:, j], g.arcs, g.times, scale[j], suspects,
                    column=j)]
    for k, t_touch, value, j in touches:
        violations.append((k, t_touch, t_touch))
        reasons.append(
            f"{_phi_name(inputs, j)} touches or crosses zero at t = {t_touch:.6g} inside arc "
            f"{k + 1} (s·φ/max|φ| = {value:.1e}): the control is not strictly bang-bang there"
        )
    return float(sign_margin), violations


def _check_switch_slopes(context, costate0, expected, switch_times, slope_scale,
                         singular: list[int], reasons: list[str]) -> float:
    """Simple zeros at the switches, crossing in the direction of the flip."""
    slopes = context.switch_slopes(costate0)
    if not len(slopes):
        return float("inf")
    inputs = len(np.atleast_1d(slope_scale))
    if inputs == 1:
        direction = expected[1:] - expected[:-1]  # +2 when φ goes from - to +, -2 for + to -
        normalised = 0.5 * direction * slopes / np.atleast_1d(slope_scale)[0]
        columns = np.zeros(len(slopes), dtype=int)
        switch_index = np.arange(len(slopes))
    else:
        switch_index, columns = context.switch_pairs.T
        direction = expected[switch_index + 1, columns] - expected[switch_index, columns]
        normalised = 0.5 * direction * slopes / slope_scale[columns]
        keep = ~np.isin(columns, singular)
        switch_index, columns, normalised = switch_index[keep], columns[keep], normalised[keep]
        if not len(normalised):
            return float("inf")
    for k in np.flatnonzero(normalised <= SIMPLE_ZERO_TOL):
        i = switch_index[k]
        state = "crosses the wrong way" if normalised[k] < 0 else "does not cross"
        which = "switch" if inputs == 1 else f"the switch of input {columns[k] + 1} at boundary"
        reasons.append(
            f"{_phi_name(inputs, columns[k])} {state} at {which} {i + 1} "
            f"(t = {switch_times[i]:.6g}): not a simple zero"
        )
    return float(np.min(normalised))


def _stitch(groups) -> dict:
    """The grid values of all groups, arc after arc (for plots)."""
    order = np.argsort(np.concatenate([g.arcs for g in groups]))

    def arc_after_arc(name: str) -> np.ndarray:
        pieces = [row for g in groups for row in getattr(g, name)]
        return np.concatenate([pieces[k] for k in order])

    return {"t": arc_after_arc("times"), "phi": arc_after_arc("phi"),
            "H": 1.0 + arc_after_arc("work"), "x": arc_after_arc("states"),
            "lambda": arc_after_arc("costates")}


def _refine_touches(context, costate0, expected, arcs, times, scale, suspects, column=0):
    """Minimise ``s·φ`` near small interior local minima of the grid values."""
    from scipy.optimize import minimize_scalar  # only when needed: it is slow to import

    found = []
    for row, j in suspects[:50]:
        k = int(arcs[row])
        t_lo, t_hi = times[row, j + 1], times[row, j + 3]

        def signed_phi(t, k=k):
            phi = (context.phi_at(t, costate0) if column == 0
                   else context.phi_at(t, costate0, column))
            return expected[k] * phi / scale

        best = minimize_scalar(signed_phi, bounds=(t_lo, t_hi), method="bounded",
                               options={"xatol": 1e-12 * max(1.0, t_hi)})
        if best.fun < TOUCH_TOL:
            found.append((k, float(best.x), float(best.fun)))
    return found


def _null_space_of(rows: np.ndarray) -> np.ndarray:
    """Directions of λ(0) the co-state conditions leave free (relative rank test)."""
    _, sigma, vt = np.linalg.svd(rows)
    if sigma.size == 0:
        return np.eye(rows.shape[1])
    rank = int(np.sum(sigma > 1e-10 * sigma[0]))
    return vt[rank:].T


def _best_multiplier(context, particular, null, levels, problem: Problem):
    """λ(0) = λp + Z c maximising the smallest signed φ on the arcs' central parts (an LP).

    φ is linear in λ(0), so the samples of φ for λp and for each column of Z span the family.
    Returns ``(λ(0), found)``: found is True when the best margin is positive.
    """
    from scipy.optimize import linprog

    expected = _expected_signs(problem, levels).reshape(len(levels), -1)
    last = len(levels) - 1
    columns, outer_columns = [], []
    for vector in [particular, *null.T]:
        parts, outer = [], []
        for g in context.sample(vector):
            trim = max(1, int(_MARGIN_TRIM * g.count))
            signed = expected[g.arcs, None, :] * _columns(g.phi)
            parts.append(signed[:, trim : g.count + 1 - trim].ravel())
            # the rest of each arc must have the right sign too (φ vanishes only at the
            # switches): the trimmed ends, and t = 0 and tf, which are not switches
            for row, arc in enumerate(g.arcs):
                first = 0 if arc == 0 else 1
                stop = g.count + 1 if arc == last else g.count
                keep = np.r_[first:trim, g.count + 1 - trim:stop]
                outer.append(signed[row, keep].ravel())
        columns.append(np.concatenate(parts))
        outer_columns.append(np.concatenate(outer) if outer else np.zeros(0))
    base, directions = columns[0], np.column_stack(columns[1:])
    outer_base, outer_directions = outer_columns[0], np.column_stack(outer_columns[1:])
    k = null.shape[1]
    # everything in the unit of the particular member's φ, and each direction scaled to it:
    # λp is ~1/(|b| umax) while the null vectors are unit vectors, so with umax ~ 1e-13 their
    # φ are 1e-13 of λp's, below HiGHS's smallest coefficient (1e-9), and with umax ~ 1e10 λp's
    # own φ is 1e-10 of theirs, inside HiGHS's absolute tolerances: either way the LP could not
    # tell a member with the right signs (fuzz seeds 126 and 273, certified at unit scale)
    reach = np.max(np.abs(np.vstack([directions, outer_directions])), axis=0)
    scale = float(np.max(np.abs(base)))
    if not scale > 1e-300:  # λp's φ vanishes (a member orthogonal to b): the directions' unit
        scale = max(float(np.max(reach)), 1e-300)
    unit = np.where(reach > 0, scale / np.where(reach > 0, reach, 1.0), 1.0)
    # maximise m subject to base + D c >= m on the central parts and >= 0 on the rest
    # (scaled), |c| bounded by a thousand times λp's own φ
    cost = np.zeros(k + 1)
    cost[-1] = -1.0
    A_ub = np.vstack([np.hstack([-directions * unit / scale, np.ones((len(base), 1))]),
                      np.hstack([-outer_directions * unit / scale,
                                 np.zeros((len(outer_base), 1))])])
    b_ub = np.concatenate([base / scale, outer_base / scale])
    result = linprog(cost, A_ub=A_ub, b_ub=b_ub,
                     bounds=[(-1e3, 1e3)] * k + [(None, None)], method="highs")
    if result.status != 0:
        return particular, False
    c, margin = result.x[:-1] * unit, result.x[-1]
    return particular + null @ c, bool(margin > TOUCH_TOL)
