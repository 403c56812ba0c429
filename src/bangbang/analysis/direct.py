"""Side-by-side comparison with the approaches our users have today.

(a) ``bangbang``: shooting on the switch times plus the certificate;
(b) a direct method: CasADi ``Opti``, free ``tf``, multiple shooting with RK4 on ``N``
    intervals, IPOPT (optional extra ``bench``);
(c) the parameter-optimisation approach of the paper's references [1–6]: minimise ``tf`` over
    the switch times subject to the boundary conditions, with scipy's SLSQP (finite-difference
    gradients, as in those references);
(d) a hand-written shooting: ``scipy.optimize.fsolve`` on ``x(tf; z) − xf`` with arcs by
    ``expm``, handed the answer's structure and a guess (it searches no structure);
(e) the fine-grid LP: bisection on the horizon, each horizon an LP feasibility question on
    ``N`` zero-order-hold cells (HiGHS), switch times read off the grid control.

All are measured in one run on the same machine, and their switch times are compared with the
certified ones.  Only (a) proves optimality.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from ..core.control import BangBang
from ..core.errors import InputError
from ..linear.problem import TimeOptimalProblem
from ..solver.solve import solve
from ..starts.heuristic import heuristic_guesses
from ..starts.lp import reach_matrix

__all__ = ["casadi_available", "compare", "direct_casadi", "format_rows", "fsolve_applies",
           "fsolve_shooting", "lp_bisection", "parameter_optimisation"]


def casadi_available() -> bool:
    """True when CasADi can be imported (``pip install bangbang[bench]``)."""
    try:
        import casadi  # noqa: F401
    except ImportError:
        return False
    return True


def _switches_from_grid(values, horizon: float, umax: float, umin: float) -> np.ndarray:
    """Switch times read off a grid control: where it crosses the middle level."""
    cells = len(values)
    centres = (np.arange(cells) + 0.5) * horizon / cells
    shifted = np.asarray(values) - 0.5 * (umax + umin)
    crossings = np.flatnonzero(np.sign(shifted[:-1]) * np.sign(shifted[1:]) < 0)
    a, b = shifted[crossings], shifted[crossings + 1]
    return centres[crossings] + (centres[crossings + 1] - centres[crossings]) * a / (a - b)


def direct_casadi(problem: TimeOptimalProblem, intervals: int, final_time_guess: float) -> dict:
    """Multiple shooting with RK4 on ``intervals`` intervals, free tf, IPOPT."""
    import casadi as ca

    started = time.perf_counter()
    A, B, n = problem.A, problem.B, problem.n
    opti = ca.Opti()
    X = opti.variable(n, intervals + 1)
    U = opti.variable(1, intervals)
    T = opti.variable()
    opti.minimize(T)
    dt = T / intervals
    A_dm, B_dm = ca.DM(A), ca.DM(B)

    def f(x, u):
        return ca.mtimes(A_dm, x) + B_dm * u

    for k in range(intervals):
        x, u = X[:, k], U[0, k]
        k1 = f(x, u)
        k2 = f(x + dt / 2 * k1, u)
        k3 = f(x + dt / 2 * k2, u)
        k4 = f(x + dt * k3, u)
        opti.subject_to(X[:, k + 1] == x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4))
    opti.subject_to(opti.bounded(problem.umin, U, problem.umax))
    opti.subject_to(X[:, 0] == problem.x0)
    opti.subject_to(X[:, intervals] == problem.xf)
    opti.subject_to(T >= 1e-3)
    opti.set_initial(T, final_time_guess)
    opti.solver("ipopt", {"print_time": False},
                {"print_level": 0, "sb": "yes", "max_iter": 3000})
    try:
        solution = opti.solve()
        success = True
    except RuntimeError:  # IPOPT did not converge: report the last iterate, marked
        solution = opti.debug
        success = False
    final_time = float(solution.value(T))
    values = np.asarray(solution.value(U)).reshape(-1)
    return {"method": f"CasADi multiple shooting, RK4, N = {intervals}, IPOPT",
            "seconds": time.perf_counter() - started, "final_time": final_time,
            "switch_times": _switches_from_grid(values, final_time, problem.umax,
                                                problem.umin),
            "success": success, "proven": False}


def parameter_optimisation(problem: TimeOptimalProblem, guess) -> dict:
    """Minimise tf over the switch times subject to x(tf) = xf (SLSQP, FD gradients)."""
    from scipy.optimize import minimize

    started = time.perf_counter()
    levels = guess.levels
    z0 = np.append(guess.switch_times, guess.final_time)

    def boundary(z):
        edges = np.concatenate([[0.0], z])
        return problem.dynamics.endpoint(problem.x0, levels, edges, False)[0] - problem.xf

    ordering = {"type": "ineq", "fun": lambda z: np.diff(np.concatenate([[0.0], z]))}
    result = minimize(lambda z: z[-1], z0, method="SLSQP",
                      constraints=[{"type": "eq", "fun": boundary}, ordering],
                      options={"maxiter": 500, "ftol": 1e-12})
    return {"method": "parameter optimisation (SLSQP on the switch times)",
            "seconds": time.perf_counter() - started, "final_time": float(result.x[-1]),
            "switch_times": result.x[:-1], "success": bool(result.success), "proven": False}


def fsolve_shooting(problem: TimeOptimalProblem, guess) -> dict:
    """``fsolve`` on ``x(tf; z) − xf``, arcs by ``scipy.linalg.expm``, the structure given.

    What a user might write instead of bangbang when the structure is known: it searches no
    structure and proves nothing.

    Parameters
    ----------
    problem : TimeOptimalProblem
    guess : BangBang
        The structure (levels) and the first switch times and tf.
    """
    from scipy.linalg import expm
    from scipy.optimize import fsolve

    if not fsolve_applies(problem, guess):
        raise InputError("fsolve_shooting needs one input, a target point and n − 1 switches "
                         f"(as many unknowns as states): got {problem.inputs} input(s) and "
                         f"{len(guess.switch_times)} switches for {problem.n} states")
    started = time.perf_counter()
    n, A, B = problem.n, problem.A, problem.B

    def residual(z):
        x = problem.x0.copy()
        for level, duration in zip(guess.levels, np.diff(np.concatenate([[0.0], z])),
                                   strict=True):
            M = np.zeros((n + 1, n + 1))
            M[:n, :n], M[:n, n] = A, B * level
            x = (expm(M * duration) @ np.append(x, 1.0))[:n]
        return x - problem.xf

    z, _, flag, _ = fsolve(residual, np.append(guess.switch_times, guess.final_time),
                           xtol=1e-13, full_output=True)
    # fsolve knows no ordering: a root with a negative arc is no control
    ordered = bool(np.all(np.diff(np.concatenate([[0.0], z])) > 0))
    return {"method": "fsolve + expm (structure and guess given)",
            "seconds": time.perf_counter() - started, "final_time": float(z[-1]),
            "switch_times": z[:-1], "success": flag == 1 and ordered, "proven": False}


def fsolve_applies(problem: TimeOptimalProblem, guess) -> bool:
    """Whether :func:`fsolve_shooting` can run: one input, a target point, and as many
    unknowns (switch times and tf) as states."""
    return (problem.inputs == 1 and problem.target is None
            and len(guess.switch_times) + 1 == problem.n)


def lp_bisection(problem: TimeOptimalProblem, cells: int = 200, rel_gap: float = 1e-6) -> dict:
    """Minimum time by bisection on the horizon, each an LP on ``cells`` uniform cells.

    The horizon is feasible when HiGHS finds a grid control reaching the target within
    ``1e-9`` of the maneuver (scaled rows); the bracket starts at ``[0, 2 T]`` with ``T`` the
    heuristic guess's time, doubled until feasible.  Switch times are read off the grid
    control of the shortest feasible horizon.

    Parameters
    ----------
    problem : TimeOptimalProblem
    cells : int
        Grid size.
    rel_gap : float
        The bisection stops when the bracket is this small relative to its upper end.
    """
    from scipy.optimize import linprog

    if problem.inputs != 1 or problem.target is not None:
        raise InputError("lp_bisection handles one input and a target point")
    started = time.perf_counter()

    def feasible(horizon: float):
        G, target = reach_matrix(problem, horizon, np.linspace(0.0, horizon, cells + 1))
        scale = np.maximum(np.max(np.abs(G), axis=1), 1e-300)
        tolerance = 1e-9 * max(float(np.linalg.norm(target / scale)), 1.0)
        result = linprog(np.zeros(cells),
                         A_ub=np.vstack([G / scale[:, None], -G / scale[:, None]]),
                         b_ub=np.concatenate([target / scale + tolerance,
                                              -target / scale + tolerance]),
                         bounds=[(problem.umin, problem.umax)] * cells, method="highs")
        return result.x if result.status == 0 else None

    upper = 2.0 * heuristic_guesses(problem)[0].final_time
    control = feasible(upper)
    while control is None and upper < 1e6:
        upper *= 2.0
        control = feasible(upper)
    lower = 0.0
    while control is not None and upper - lower > rel_gap * upper:
        middle = 0.5 * (lower + upper)
        found = feasible(middle)
        if found is None:
            lower = middle
        else:
            upper, control = middle, found
    success = control is not None
    values = control if success else np.zeros(cells)
    return {"method": f"LP bisection, N = {cells} cells (HiGHS)",
            "seconds": time.perf_counter() - started, "final_time": upper,
            "switch_times": _switches_from_grid(values, upper, problem.umax, problem.umin),
            "success": success, "proven": False}


def compare(cases, intervals=(50, 200, 800), *, include_casadi: bool | None = None) -> list:
    """Run every method on every ``(label, problem[, solver][, intervals])`` case.

    ``solver(problem) -> Solution`` replaces :func:`bangbang.solve` for a case (e.g. the
    continuation over the modes of a flexible structure); ``intervals`` per case override the
    grid sizes of the direct method.

    Returns
    -------
    list of dict
        One row per case and method: ``case``, ``method``, ``seconds``, ``tf_error``,
        ``switch_error`` (largest, against the certified solution; NaN when the switch
        counts differ), ``proven``, ``success``, ``ratio`` (time relative to bangbang).
    """

    if include_casadi is None:
        include_casadi = casadi_available()
    rows = []
    for case in cases:
        label, problem = case[0], case[1]
        solver = case[2] if len(case) > 2 and case[2] is not None else solve
        grid_sizes = case[3] if len(case) > 3 else intervals
        samples = []
        for _ in range(5):  # milliseconds: the median of five in-process runs, warm
            started = time.perf_counter()
            reference = solver(problem)
            samples.append(time.perf_counter() - started)
        ours = float(np.median(samples))
        entries: list[dict[str, Any]] = [{
            "method": "bangbang (shooting + certificate; median of 5)", "seconds": ours,
            "final_time": reference.final_time, "switch_times": reference.switch_times,
            "success": reference.success, "proven": reference.success}]
        guess = heuristic_guesses(problem)[0]
        entries.append(parameter_optimisation(problem, guess))
        # the answer's own structure, from the heuristic guess's times where it has as many
        # switches, else from the answer nudged by 1 % (a user who knows the structure)
        given = guess if np.array_equal(guess.levels, reference.levels) else BangBang(
            reference.levels, reference.switch_times * 1.01, reference.final_time * 1.01)
        if fsolve_applies(problem, given):  # square systems only
            entries.append(fsolve_shooting(problem, given))
        if problem.inputs == 1 and problem.target is None:
            entries.append(lp_bisection(problem))
        if include_casadi:
            entries += [direct_casadi(problem, N, guess.final_time) for N in grid_sizes]
        for entry in entries:
            times = np.asarray(entry["switch_times"])
            same = len(times) == len(reference.switch_times)
            rows.append({
                "case": label, "method": entry["method"], "seconds": entry["seconds"],
                "tf_error": abs(entry["final_time"] - reference.final_time),
                "switch_error": float(np.max(np.abs(times - reference.switch_times)))
                if same and len(times) else float("nan"),
                "switches": len(times), "proven": entry["proven"],
                "success": entry["success"], "ratio": entry["seconds"] / ours,
            })
    return rows


def format_rows(rows) -> list[list[str]]:
    """Table cells for :func:`compare` rows (header first)."""
    table = [["case", "method", "wall time", "× bangbang", "|tf error|", "max switch error",
              "optimality proven"]]
    for r in rows:
        if np.isnan(r["switch_error"]):
            switch = f"— ({r['switches']} switches found)"
        else:
            switch = f"{r['switch_error']:.1e}"
        note = "" if r["success"] else " (not converged)"
        table.append([r["case"], r["method"] + note, f"{r['seconds']:.3g} s",
                      f"{r['ratio']:.3g}", f"{r['tf_error']:.1e}", switch,
                      "yes (certificate)" if r["proven"] else "no"])
    return table
