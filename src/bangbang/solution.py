"""Solving a problem end to end, and the result object."""

from __future__ import annotations

import json
import time
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from .certificate import Certificate, certify
from .control import BangBang
from .errors import InputError
from .initial import heuristic_guesses, newton_length
from .shooting import ShootingResult, shoot

__all__ = ["Solution", "solve"]

SOLVED, NOT_CERTIFIED, NOT_CONVERGED = 0, 1, 2


class Solution:
    """A computed bang-bang control with its certificate.

    Modelled on ``scipy.optimize.OptimizeResult``: ``success``, ``status``, ``message`` and
    counters, plus the control, the exact trajectory and the co-states.

    Attributes
    ----------
    success : bool
        Converged **and** certified.
    status : int
        0 solved and certified, 1 converged but not certified, 2 not converged.
    message : str
        What happened; on failure, why and what to try.
    problem : TimeOptimalProblem
    control : BangBang
        Levels, switch times and final time (the last iterate when not converged).
    converged : bool
        The state BVP was solved to ``tol``.
    iterations : int
        Newton iterations of the successful (or last) attempt.
    residual_norm : float
        ``‖x(tf) - xf‖₂``.
    residual_history : list of float
        ``‖x(tf) - xf‖₂`` at every iterate.
    certificate : Certificate or None
        None when the state BVP did not converge.
    init : dict
        How the guess was obtained (``method``, ``attempts``).
    solve_time : float
        Wall time of the solve in seconds.
    """

    def __init__(self, problem, shooting: ShootingResult, certificate: Certificate | None,
                 init: dict, solve_time: float, settings: dict):
        self.problem = problem
        self.shooting = shooting
        self.certificate = certificate
        self.init = init
        self.solve_time = solve_time
        self.settings = settings
        # the shooting keeps switch times ordered inside (0, tf), so no re-validation
        self.control = BangBang._trusted(shooting.levels, shooting.switch_times,
                                         shooting.final_time)
        self.converged = shooting.converged
        if not shooting.converged:
            self.status, self.message = NOT_CONVERGED, shooting.message
        elif certificate is None or not certificate.passed:
            reasons = "; ".join(certificate.reasons) if certificate else "not checked"
            self.status = NOT_CERTIFIED
            self.message = (
                f"converged but not certified: {reasons}. The switching structure is not "
                "optimal; try another number of switches or levels"
            )
        else:
            self.status = SOLVED
            self.message = f"solved and certified ({certificate.scope}): {certificate.statement}"
        self.success = self.status == SOLVED

    # -- the numbers -------------------------------------------------------------------------
    @property
    def levels(self) -> np.ndarray:
        """Control level of each arc."""
        return self.control.levels

    @property
    def switch_times(self) -> np.ndarray:
        """Switch times ``t_1 … t_N``."""
        return self.control.switch_times

    @property
    def final_time(self) -> float:
        """Final time ``tf``."""
        return self.control.final_time

    @property
    def iterations(self) -> int:
        """Newton iterations."""
        return self.shooting.iterations

    @property
    def residual_norm(self) -> float:
        """``‖x(tf) - xf‖₂``."""
        return self.shooting.residual_norm

    @property
    def residual_history(self) -> list:
        """``‖x(tf) - xf‖₂`` at every iterate."""
        return list(self.shooting.history)

    @property
    def costate0(self) -> np.ndarray | None:
        """``λ(0)`` from the co-state BVP (None when not converged)."""
        return None if self.certificate is None else self.certificate.costate0

    # -- trajectories ------------------------------------------------------------------------
    def _arc_index(self, t):
        t = np.asarray(t, dtype=float)
        if np.any((t < 0) | (t > self.final_time)) or not np.all(np.isfinite(t)):
            raise InputError(f"`t` must lie in [0, tf] = [0, {self.final_time:.6g}]")
        index = np.searchsorted(self.switch_times, t, side="right")
        return t, index

    def state(self, t) -> np.ndarray:
        """Exact state ``x(t)`` (shape ``t.shape + (n,)``), by the matrix exponential."""
        t, _ = self._arc_index(t)
        dyn = self.problem.dynamics
        nodes, _ = dyn.propagate(self.problem.x0, self.levels, self.control.durations)
        values = dyn.states_at(nodes, self.levels, self.control.edges, t)
        return values.reshape((*t.shape, dyn.n))

    def output(self, t) -> np.ndarray:
        """Outputs ``y(t) = C x(t) + offset`` (shape ``t.shape + (m,)``).

        For a robust problem these are the original states followed by their sensitivities
        (names in ``problem.output_names``); otherwise they are the states.
        """
        p = self.problem
        return self.state(t) @ p.output_matrix.T + p.output_offset

    def costate(self, t) -> np.ndarray:
        """Co-state ``λ(t) = e^{-Aᵀt} λ(0)`` (shape ``t.shape + (n,)``)."""
        if self.certificate is None:
            raise InputError("no co-states: the state BVP did not converge")
        t, index = self._arc_index(t)
        dyn = self.problem.dynamics
        flat = t.reshape(-1)
        if hasattr(dyn, "pontryagin"):  # nonlinear: λ(t) = Φ(t, 0)^{-T} λ(0) along the arcs
            context = dyn.pontryagin(self.problem.x0, self.levels, self.control.edges)
            values = np.empty((len(flat), self.problem.n))
            arcs = np.minimum(index.reshape(-1), len(self.levels) - 1)
            for k in np.unique(arcs):
                mask = arcs == k
                _, stm = context._state_stm(int(k), flat[mask])
                values[mask] = context.costates(stm, self.certificate.costate0)
        else:
            values = dyn.costate_transition(flat) @ self.certificate.costate0
        return values.reshape((*t.shape, self.problem.n))

    def switching_function(self, t) -> np.ndarray:
        """``φ(t) = λ(t)ᵀ b(x(t))``."""
        dyn = self.problem.dynamics
        lam = self.costate(t)
        if dyn.is_linear:
            return lam @ dyn.B
        x = self.state(t)
        b = np.array([dyn.input_field(row) for row in x.reshape(-1, self.problem.n)])
        return np.sum(lam * b.reshape(x.shape), axis=-1)

    def hamiltonian(self, t) -> np.ndarray:
        """``H(t) = 1 + λᵀ f(x, u)``; identically zero on an optimal solution."""
        x, lam, u = self.state(t), self.costate(t), self.control(t)
        dyn = self.problem.dynamics
        flat_x = x.reshape(-1, self.problem.n)
        f = np.array([dyn.rhs(row, level) for row, level in
                      zip(flat_x, np.ravel(u), strict=True)]).reshape(x.shape)
        return 1.0 + np.sum(lam * f, axis=-1)

    # -- output ------------------------------------------------------------------------------
    def plot(self, path: str | Path | None = None):
        """States (the paper's Fig. 3) above the control with the switching function (Fig. 4).

        Returns
        -------
        matplotlib.figure.Figure
        """
        from .plotting import plot_solution

        return plot_solution(self, path)

    def _note(self, text: str) -> Solution:
        self.message += f" {text}"
        return self

    def to_dict(self) -> dict:
        """The solution in the JSON schema of DESIGN.md §3 (plus extra fields)."""
        robust = getattr(self.problem, "robust", None) or {"parameters": [], "order": 0}
        data = {
            "model": self.problem.name,
            "parameters": {k: float(v) for k, v in self.problem.parameters.items()},
            "robust": dict(robust),
            "levels": self.levels.tolist(),
            "switch_times": self.switch_times.tolist(),
            "final_time": self.final_time,
            "converged": bool(self.converged),
            "iterations": int(self.iterations),
            "residual_norm": float(self.residual_norm),
            "certificate": None if self.certificate is None else self.certificate.to_dict(),
            "success": bool(self.success),
            "status": int(self.status),
            "message": self.message,
            "jacobian": self.shooting.jacobian,
            "residual_history": [float(v) for v in self.residual_history],
            "init": dict(self.init),
            "settings": dict(self.settings),
            "bounds": {"umin": self.problem.umin, "umax": self.problem.umax},
            "state_names": list(self.problem.state_names),
            "output_names": list(self.problem.output_names),
            "x0": self.problem.x0.tolist(),
            "xf": self.problem.xf.tolist(),
            "solve_time": float(self.solve_time),
        }
        return data

    def to_json(self, path: str | Path | None = None) -> str:
        """Serialise :meth:`to_dict`; write to ``path`` when given."""
        text = json.dumps(self.to_dict(), indent=2) + "\n"
        if path is not None:
            Path(path).write_text(text)
        return text

    def summary(self) -> str:
        """A short human-readable account."""
        lines = [f"{self.problem.name}: {'SOLVED' if self.success else 'FAILED'}"]
        lines.append(f"  {self.message}")
        if self.problem.robust:
            lines.append(f"  robust        {self.problem.robust['explanation']}")
        switches = ", ".join(f"{t:.7f}" for t in self.switch_times)
        lines.append(f"  levels        {', '.join(f'{u:g}' for u in self.levels)}")
        lines.append(f"  switch times  {switches}")
        lines.append(f"  final time    {self.final_time:.7f}")
        lines.append(
            f"  Newton        {self.iterations} iterations ({self.shooting.jacobian} Jacobian),"
            f" ‖x(tf) - xf‖ = {self.residual_norm:.1e}"
        )
        lines.append(f"  start         {_describe_start(self.init)}")
        if self.certificate is not None:
            c = self.certificate
            lam = ", ".join(f"{v:.6g}" for v in c.costate0)
            lines.append(f"  λ(0)          [{lam}]")
            lines.append(
                f"  certificate   {'passed' if c.passed else 'FAILED'} ({c.scope}); sign margin "
                f"{c.sign_margin:.3g}, min switch slope {c.min_switch_slope:.3g}, "
                f"max |H| {c.max_abs_hamiltonian:.1e}"
            )
        return "\n".join(lines)

    def __repr__(self) -> str:
        return (
            f"Solution(success={self.success}, final_time={self.final_time:.10g}, "
            f"switch_times={self.switch_times.tolist()})"
        )


def _describe_start(init: dict) -> str:
    """One line on where the structure and the first switch times came from."""
    method = init.get("method", "?")
    words = {
        "user": "the given guess",
        "heuristic": "evenly spaced switches around the rigid-body time (heuristic)",
        "lp": "a linear program on a zero-order-hold grid",
        "linearisation": "the certified optimum of the linearised problem",
        "continuation": "continuation",
    }
    text = words.get(method, method)
    if method.startswith("lp-split"):
        text = "the LP structure with a switch split into a pulse pair"
    if "cells" in init:
        text += f" ({init['cells']} cells, {init['lp_solves']} LP solves)"
    if "steps" in init:
        text += f" ({init['steps']} steps)"
    if init.get("repaired"):
        text += f", repaired in {init['repaired']} round(s)"
    if init.get("attempts", 1) > 1:
        text += f"; start {init['attempts']} of those tried"
    return text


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


INIT_METHODS = ("auto", "heuristic", "lp", "continuation")
#: How many pulse-pair variants of the LP structure are tried (see `_split_variant`).
_SPLIT_VARIANTS = 3
#: Newton budget of the quick first heuristic try under ``init="auto"``: a good guess
#: converges in a handful of iterations, a poor one is better replaced by the LP.
_QUICK_ITERATIONS = 25


def _attempt(problem, candidate, settings, max_iter=None, costate0=None):
    """Shoot from ``candidate`` and certify a converged result: (shooting, certificate).

    ``settings`` are :func:`solve`'s (any subset: shoot's defaults fill the rest);
    ``costate0`` starts the combined BVP when one is known (an LP dual's), otherwise the
    co-states that fit the guess best are used.
    """
    options = dict(settings)
    if max_iter is not None:
        options["max_iter"] = min(options.get("max_iter", max_iter), max_iter)
    if problem.is_linear and len(candidate.switch_times) > problem.n - 1:
        # more switches than states - 1: the state BVP alone is under-determined; solve the
        # combined state and co-state BVP
        from .shooting import shoot_extremal

        if costate0 is None:
            from .certificate import LinearPontryagin

            rows = LinearPontryagin(problem.dynamics, problem.x0, candidate.levels,
                                    candidate.edges).costate_rows()
            rhs = np.zeros(len(rows))
            rhs[-1] = -1.0
            costate0 = np.linalg.lstsq(rows, rhs, rcond=None)[0]
        shooting = shoot_extremal(problem, candidate.levels, candidate.switch_times,
                                  candidate.final_time, costate0,
                                  **{k: options[k] for k in ("step", "tol", "max_iter")
                                     if k in options})
    else:
        shooting = shoot(problem, candidate.levels, candidate.switch_times,
                         candidate.final_time, **options)
    certificate = None
    if shooting.converged:
        certificate = certify(problem, shooting.levels, shooting.switch_times,
                              shooting.final_time)
    return shooting, certificate


def _linearised_solution(problem, settings, init="auto"):
    """The optimum of ``problem``'s linearisation at the start, solved once per problem.

    Raises InputError when the linearisation is not a valid problem (e.g. uncontrollable).
    """
    cache = problem.__dict__.setdefault("_linearised", {})
    key = (init, *sorted(settings.items()))
    if key not in cache:
        cache[key] = solve(problem.linearization(), init=init, **settings)
    return cache[key]


def _from_linearisation(problem, init, settings):
    """Structure and times of the linearised problem's optimum (a guess for the nonlinear one)."""
    from .errors import SolveError

    try:
        linear = _linearised_solution(problem, settings, init)
    except InputError as exc:  # e.g. uncontrollable at rest; the heuristics come next
        raise SolveError(f"no linearisation to start from ({exc})") from None
    if not linear.converged:
        raise SolveError(f"the linearised problem did not converge: {linear.message}")
    return linear.control, {"linearised_final_time": linear.final_time,
                            "linearised_init": linear.init.get("method")}


def _split_variant(problem, lp_result, rank: int):
    """The LP structure with its ``rank``-th switch (nearest mid-maneuver first) split in three.

    Only for structures with fewer switches than states minus one, where a pair of arcs
    shorter than a grid cell may have been merged away.
    """
    from .errors import SolveError
    from .structure import split_switch

    guess, details = lp_result
    if len(guess.switch_times) >= problem.n - 1 or rank >= len(guess.switch_times):
        raise SolveError("no split variant needed")
    order = np.argsort(np.abs(guess.switch_times - 0.5 * guess.final_time), kind="stable")
    cell = details["grid_final_time"] / details["cells"]
    return split_switch(guess, int(order[rank]), cell), {**details, "split": int(order[rank])}


def _nonlinear_heuristic(problem, settings, rank: int):
    """The ``rank``-th best evenly spaced guess, around the linearised nominal minimum time.

    Used when the linearisation at the start cannot be solved (a robust problem whose
    sensitivities vanish at rest, e.g. to a cubic spring constant).
    """
    from .errors import SolveError

    cache = problem.__dict__.setdefault("_heuristic_guesses", [])
    if not cache:
        base = getattr(problem, "nominal", problem)
        try:  # the same linear solve as _from_linearisation's when base is the problem
            scale = _linearised_solution(base, settings).final_time
        except InputError:
            scale = 1.0
        switches = problem.n - 1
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
        raise SolveError("no more heuristic guesses")
    return cache[rank], {"rank": rank}


def solve(
    problem,
    guess=None,
    *,
    init: str = "auto",
    jacobian: str = "exact",
    step: float = 1.0,
    tol: float = 1e-12,
    max_iter: int = 100,
    fd_step: float = 1e-7,
) -> Solution:
    """Compute and certify the time-optimal bang-bang control of ``problem``.

    Parameters
    ----------
    problem : TimeOptimalProblem
    guess : BangBang or mapping, optional
        Levels, switch times and final time to start from (then ``init`` is not used).
    init : {"auto", "heuristic", "lp", "continuation"}
        Where the structure and the first switch times come from without a guess
        (``"continuation"``: a homotopy from an easy problem, see
        :func:`bangbang.continuation.homotopy_problem`):
        ``"heuristic"`` tries evenly spaced switches around the rigid-body time
        (:func:`bangbang.initial.heuristic_guesses`); ``"lp"`` reads them off a linear program
        on a fine grid (:func:`bangbang.initial.lp_guess`); ``"auto"`` tries the best
        heuristic guess briefly, then the LP, then the other heuristic guesses.
    jacobian : {"exact", "fd"}
        See :func:`bangbang.shooting.shoot`; likewise ``step`` (ρ), ``tol``, ``max_iter`` and
        ``fd_step`` (h).

    Returns
    -------
    Solution
        ``success`` is True only when the state BVP converged and the certificate passed;
        ``init`` says how the guess was found.

    Examples
    --------
    >>> import bangbang
    >>> sol = bangbang.solve(bangbang.models.two_mass_spring())
    >>> round(sol.final_time, 4), sol.success
    (4.2179, True)
    """
    from .errors import SolveError
    from .initial import lp_guess

    if init not in INIT_METHODS:
        raise InputError(f"`init` must be one of {', '.join(INIT_METHODS)}, got {init!r}")
    started = time.perf_counter()
    settings = {"jacobian": jacobian, "step": step, "tol": tol, "max_iter": max_iter,
                "fd_step": fd_step}
    if init == "continuation" and guess is None:
        from .continuation import continuation, homotopy_problem

        try:
            solution, path = continuation(homotopy_problem(problem), 0.0, 1.0, **settings)
        except SolveError as exc:
            return solve(problem, init="auto", **settings)._note(f"(continuation: {exc})")
        solution.init["path"] = [[float(s), float(tf), int(k)] for s, tf, k in path]
        solution.init["requested"] = "continuation"
        solution.solve_time = time.perf_counter() - started
        return solution
    # plan: (label, candidate or a function making one, iteration cap)
    if guess is not None:
        plan = [("user", _as_guess(guess), None)]
    elif not problem.is_linear:
        plan = [("linearisation", lambda: _from_linearisation(problem, init, settings), None)]
        plan += [("heuristic", lambda k=k: _nonlinear_heuristic(problem, settings, k),
                  _QUICK_ITERATIONS) for k in range(3)]
    else:
        heuristic = heuristic_guesses(problem)
        lp_cache: list = []

        def from_lp():
            if not lp_cache:
                lp_cache.append(lp_guess(problem))
            return lp_cache[0]

        lp = [("lp", from_lp, None)]
        # near-degenerate structures: the LP may merge a pair of very short arcs; split each
        # of its switches into a pulse pair (nearest mid-maneuver first)
        lp += [(f"lp-split-{k}", lambda k=k: _split_variant(problem, from_lp(), k),
                _QUICK_ITERATIONS) for k in range(_SPLIT_VARIANTS)]
        if init == "heuristic":
            plan = [("heuristic", g, None) for g in heuristic]
        elif init == "lp":
            plan = lp
        else:
            plan = [("heuristic", heuristic[0], _QUICK_ITERATIONS), *lp]
            plan += [("heuristic", g, None) for g in heuristic[1:]]
    best = None
    tried = []
    for label, candidate, cap in plan:
        details = {}
        if not isinstance(candidate, BangBang):  # a deferred maker (the LP)
            try:
                candidate, details = candidate()
            except SolveError as exc:
                tried.append(f"{label}: {exc}")
                continue
        shooting, certificate = _attempt(problem, candidate, settings, cap)
        tried.append(label)
        if certificate is not None and not certificate.passed and certificate.violations:
            from .structure import repair

            repaired = repair(problem, BangBang(shooting.levels, shooting.switch_times,
                                                shooting.final_time), certificate,
                              tol=tol, max_iter=max_iter)
            if repaired is not None:
                shooting, certificate, rounds = repaired
                details = {**details, "repaired": rounds}
        init_info = {"method": label, "requested": "user" if guess is not None else init,
                     "attempts": len(tried), **details}
        solution = Solution(problem, shooting, certificate, init_info,
                            time.perf_counter() - started, settings)
        if solution.success:
            return solution
        if best is None or solution.status < best.status:
            best = solution
    if best is None:
        raise SolveError("no initial guess could be formed: " + "; ".join(tried))
    if len(plan) > 1:
        best.message += (f" (tried {len(tried)} starts: {', '.join(tried)}; give a guess or "
                         "another structure to go on)")
    best.init["attempts"] = len(tried)
    best.solve_time = time.perf_counter() - started
    return best
