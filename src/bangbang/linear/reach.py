"""Targets that no admissible control can reach, recognised before any work is done."""

from __future__ import annotations

import numpy as np

from .problem import TimeOptimalProblem

__all__ = [
    "HOLDING_TOL",
    "RESOLVABLE_GROWTH",
    "equilibrium_residual_ok",
    "held_at_rest",
    "holding_controls",
    "separation_reason",
    "transition_growth",
    "unreachable_reason",
    "unresolvable_reason",
]


def unreachable_reason(problem: TimeOptimalProblem) -> str | None:
    """Why the target cannot be reached at any time, or None when no reason is found.

    For a real eigenvalue ``λ > 0`` of ``A`` with left eigenvector ``w`` the mode
    ``y = wᵀx`` obeys ``y' = λ y + b u`` (``b = wᵀB``), so ``e^{-λT} y(T) - y(0)`` lies in
    ``b ∫₀ᵀ e^{-λs} u ds = c(T) [m, M]`` with ``c(T) = (1 − e^{−λT})/λ ∈ (0, 1/λ)`` and
    ``[m, M]`` the range of ``b·u``.  Over all ``T`` that is inside
    ``[min(0, m/λ), max(0, M/λ)]`` (with one-signed bounds ``c(T) [m, M]`` comes arbitrarily
    near 0 for short times, so 0 must be included: leaving it out called reachable targets
    unreachable).  The left side moves monotonically from ``yf - y0`` (``T = 0``) to ``-y0``
    (``T → ∞``); when that whole segment lies outside the interval no time works.  A
    sufficient test (complex unstable modes are left to the solver's own search), exact for
    the scalar unstable system with ``umin < 0 < umax``.
    """
    if problem.target is not None:
        return None  # a target set: left to the solver's search
    eigenvalues, left = np.linalg.eig(problem.A.T)
    scale = max(1.0, float(np.max(np.abs(eigenvalues))))
    eps = float(np.finfo(float).eps)
    norm_A = float(np.linalg.norm(problem.A, 1))
    bound = float(np.max(np.abs(np.concatenate([np.atleast_1d(problem.umin),
                                                np.atleast_1d(problem.umax)]))))
    for value, w in zip(eigenvalues, left.T, strict=True):
        # a rigid body in non-modal coordinates has eigenvalues ±sqrt(eps)·scale from its
        # defective zero pair: rates below 1e-6·scale are not trusted as unstable modes
        if abs(value.imag) > 1e-12 * scale or not value.real > 1e-6 * scale:
            continue
        rate, w = float(value.real), w.real / np.linalg.norm(w.real)
        b = np.atleast_1d(w @ problem.B)  # one entry per input
        ends = np.sort(np.stack([b * problem.umin, b * problem.umax]), axis=0) / rate
        low, high = min(float(ends[0].sum()), 0.0), max(float(ends[1].sum()), 0.0)
        y0, yf = float(w @ problem.x0), float(w @ problem.xf)
        first, last = sorted((yf - y0, -y0))
        # the computed w is a left eigenvector only to its residual over the gap to the
        # other eigenvalues; times a start or a target of 1e22 (fuzz seed 837: an unstable
        # mode at 9.6/s over 5.6 s) that error was all of yf = -1.2e7, and a reachable target
        # was called unreachable
        # (the gap alone understates it for a non-normal A, where sep ≪ gap: an independent
        # review's reproducer, a reachable target called unreachable; Stewart's bound
        # 2‖E‖/sep, with sep = σ_min(T22 − λI) of the Schur form with λ deflated first)
        separation = _deflated_separation(problem.A.T, rate, scale)
        if separation is None:
            continue  # λ not simple to working accuracy: no claim from this mode
        residual = float(np.linalg.norm(w @ problem.A - rate * w)) + eps * norm_A
        error = 10.0 * (2.0 * residual / max(separation, eps * scale) + len(w) * eps)
        noise = error * (float(np.abs(problem.x0).sum()) + float(np.abs(problem.xf).sum())
                         + float(np.abs(problem.B).sum()) * bound / rate)
        margin = 1e-9 * max(abs(y0), abs(yf), abs(high), abs(low), 1e-300) + noise
        if first > high + margin or last < low - margin:
            return (f"the target is unreachable: the unstable mode with rate {rate:.4g} 1/s "
                    f"(y = wᵀx, from {y0:.4g} to {yf:.4g}) can be moved by at most "
                    f"[{low:.4g}, {high:.4g}] against its own growth, whatever the time; "
                    "raise the control bound, or move the start or the target")
    return None


def _deflated_separation(M: np.ndarray, value: float, scale: float) -> float | None:
    """``sep(λ, rest) = σ_min(T22 − λI)`` for the real eigenvalue ``λ`` of ``M`` moved to
    the top of a real Schur form (None when it does not deflate alone: not simple)."""
    from scipy.linalg import schur

    n = M.shape[0]
    if n == 1:
        return scale
    tol = 1e-9 * scale
    try:
        T, _, chosen = schur(M, output="real",
                             sort=lambda re, im: abs(re - value) <= tol and abs(im) <= tol)
    except (ValueError, np.linalg.LinAlgError):
        return None
    if chosen != 1:
        return None
    return float(np.linalg.svd(T[1:, 1:] - value * np.eye(n - 1), compute_uv=False)[-1])


def held_at_rest(problem: TimeOptimalProblem) -> bool:
    """Whether ``x0`` (or ``xf``, for a target point) is an equilibrium under a control
    strictly inside the bounds, ``A x + b u0 = 0`` (one input).

    Waiting there with ``u0`` keeps the sets reachable in a shorter time inside the later
    ones: they grow with time, so the LP start's doubling brackets the minimum time and the
    certificate's extremal is globally time-optimal.
    """
    return bool(holding_controls(problem))


#: Residual of ``A x + B u0 = 0`` in each state, relative to what the control can still do
#: there (``Σ_j |B_ij| w_j``, ``w_j`` the distance of ``u0_j`` to its nearer bound), below
#: which an end counts as held (:func:`equilibrium_residual_ok`).
HOLDING_TOL = 1e-9


def equilibrium_residual_ok(A: np.ndarray, B: np.ndarray, x: np.ndarray,
                            u0: np.ndarray | float, umin, umax) -> bool:
    """Whether ``A x + B u0 = 0`` holds state by state: within :data:`HOLDING_TOL` of the
    control's remaining authority in that state, or within the rounding of computing the
    terms (``4(n+1)·eps·(|A||x| + |B u0|)``).

    Neither test moves with the units of the states, and neither lets a drift through that
    the control cannot cancel.  Two reviews found starts that move passed as held, and their
    slow extremals certified global: one at speed 1 along an integrator mode at ``x ~ 2³¹``
    (against ``|A||x| = 1e9``), and one drifting at 0.025 where ``u0 = 1e7`` left the control
    an authority of 1 (against ``|B u0| = 1e7``: the target was reached 14 times sooner)."""
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float).reshape(len(x), -1)
    u0 = np.atleast_1d(np.asarray(u0, dtype=float))
    drift = A @ x
    push = B @ u0
    residual = np.abs(drift + push)
    room = np.minimum(np.atleast_1d(umax) - u0, u0 - np.atleast_1d(umin))
    authority = np.abs(B) @ np.maximum(room, 0.0)
    rounding = 4 * (len(x) + 1) * np.finfo(float).eps * (np.abs(A) @ np.abs(x) + np.abs(push))
    return bool(np.all((residual <= HOLDING_TOL * authority) | (residual <= rounding)))


def holding_controls(problem: TimeOptimalProblem) -> list[tuple[str, float]]:
    """``("start", u0)`` when ``A x0 + b u0 = 0`` for a ``u0`` strictly inside the bounds, and
    ``("end", u0)`` likewise for ``xf`` (a target point only; one input)."""
    A, b = problem.dynamics.A, np.asarray(problem.dynamics.B).reshape(-1)
    width = problem.umax - problem.umin
    ends = [("start", problem.x0)] + ([("end", problem.xf)] if problem.target is None else [])
    held = []
    for side, x in ends:
        drift = A @ x
        u0 = -float(drift @ b) / float(b @ b)
        if equilibrium_residual_ok(A, b, x, u0, problem.umin, problem.umax) or not np.any(drift):
            if problem.umin + 1e-9 * width < u0 < problem.umax - 1e-9 * width:
                held.append((side, u0))
    return held


#: Largest growth ``‖e^{AT}‖`` over the horizon at which the end conditions can still be met
#: to the solver's tolerance: x(tf) is computed with a relative error of about
#: ``eps · growth`` (the co-states anchored at ``tf`` likewise), so from 1e12 on fewer than 4
#: digits are left.  In the fuzz's seeds 0-299, none of the 23 problems beyond it that were
#: not shown unreachable was certified, against 105 of the 166 below it.
RESOLVABLE_GROWTH = 1e12


def transition_growth(problem: TimeOptimalProblem, horizon: float) -> float:
    """``‖e^{A T}‖₁`` in balanced coordinates (:meth:`LinearDynamics.growth`): how much the
    states grow over the horizon ``T`` (inf when it overflows).

    The co-states anchored at ``tf``, ``λ(t) = e^{Aᵀ(tf − t)} λ(tf)``, grow by as much.
    Strongly damped modes grow backward (``e^{−A T}``) but decay in that anchoring, which the
    certificate takes when they are large: the backward growth limits no digit (the fuzz's
    seed 5, seven stable modes with ``‖e^{−A T}‖ = 2e18``, was called unresolvable by it)."""
    with np.errstate(over="ignore", invalid="ignore"):
        return problem.dynamics.growth(problem.dynamics.transitions([horizon]))


def unresolvable_reason(problem: TimeOptimalProblem, horizon: float) -> str | None:
    """Why a failed solve may not be the solver's fault: the states grow by more than
    :data:`RESOLVABLE_GROWTH` over ``horizon``, so double precision cannot resolve the end
    conditions to the tolerance (None when they grow less)."""
    if not (np.isfinite(horizon) and horizon > 0):
        return None
    growth = transition_growth(problem, horizon)
    if growth < RESOLVABLE_GROWTH:
        return None
    digits = max(0.0, 16.0 - np.log10(growth)) if np.isfinite(growth) else 0.0
    return (f"over the horizon of {horizon:.4g} s the states and the co-states grow by "
            f"{growth:.1e} (‖e^(A t)‖), so in double precision x(tf) and "
            f"the switching function keep about {digits:.0f} correct digits, too few for the "
            "tolerance: rescale the model (remove modes far faster, slower or more unstable "
            "than the maneuver), or shorten the maneuver")


#: A separation is claimed only with this much room, relative to the sizes of the terms that
#: make it up (the verified bound's own rounding is ~1e-12 of them).
_SEPARATION_ROOM = 1e-6
#: Rates below this fraction of ``‖A‖₁`` are not trusted as damped or unstable (a rigid body in
#: non-modal coordinates has eigenvalues ±sqrt(eps)·‖A‖ from its defective zero pair; measured
#: against the largest eigenvalue instead, a review's rigid body with coupling 2^20 passed them).
_TRUSTED_RATE = 1e-6
#: The horizon over which the separating direction is sought and verified sample by sample, in
#: time constants of the slowest mode of the part (the rest is bounded in closed form).
_SETTLED = 30.0
_LP_CELLS = 2000
_LP_SECONDS = 1.0  # HiGHS's time limit: a review found a 6-state LP that took 40 s
_VERIFY_SAMPLES = (4096, 65536, 524288)
#: Above this many states the Sylvester operator whose smallest singular value bounds the
#: invariant subspace's error (``k (n − k)`` square) is not formed: no proof is sought.
_MAX_STATES = 40


def separation_reason(problem: TimeOptimalProblem) -> str | None:
    """A proof that no control reaches the target at any time, or None when none is found.

    The damped (or the unstable) modes span an invariant subspace: with a basis ``Y`` of the
    left invariant subspace, ``p = Yᵀx`` obeys ``p' = F p + β u`` with ``F`` stable, so
    ``x(T) = xf`` needs ``pf − e^{FT} p0 = ∫₀ᵀ e^{Fτ} β w(τ) dτ`` for an admissible ``w``.
    A direction ``c`` proves the target unreachable when, for every ``T ≥ 0``,

        f(T) = cᵀ(pf − e^{FT} p0) − ∫₀ᵀ H(βᵀ e^{Fᵀτ} c) dτ > 0,

    ``H(σ) = Σᵢ max(uminᵢ σᵢ, umaxᵢ σᵢ)`` the most any control makes of ``cᵀ(…)``.  The
    unstable modes give the same form in reversed time (``F = −G``, ``p0 = −qf``,
    ``pf = −q0``: the start must be recoverable against the modes' growth).

    The computed subspace (a reordered real Schur form of ``Aᵀ``) is not exactly invariant, and
    a coupling through its error would act over all time, so the bound is made for the exact
    subspace: by Stewart's theorem it lies within ``‖P‖ ≤ 2‖G₂₁‖/sep`` of the computed one
    (``G`` the Schur form's residual, ``sep`` the smallest singular value of its Sylvester
    operator), which moves ``F``, ``β``, ``p0`` and ``pf`` by amounts bounded from the data
    alone; their effect on ``f`` is bounded through the decay of ``e^{Ft}`` and subtracted.
    ``c`` comes from an LP on a zero-order-hold grid at a horizon where the part has settled;
    the bound on ``f`` is then verified for every ``T``, not on the grid: between samples by
    the second derivative of ``σ`` (the integral) and the first derivative of ``e^{FT}p0``,
    beyond the horizon by a Lyapunov function of ``F``.  A sufficient test: the boundary of the
    reachable set, targets reachable only through modes that neither decay nor grow, and parts
    not well separated from the rest of the spectrum are left to the solver.

    Parameters
    ----------
    problem : TimeOptimalProblem

    Returns
    -------
    str or None
        The message of a failed solve (it starts with "the target is unreachable").
    """
    if problem.target is not None:
        return None
    A = np.asarray(problem.A, dtype=float)
    n = A.shape[0]
    B = np.asarray(problem.B, dtype=float).reshape(n, -1)
    m = B.shape[1]
    umin = np.broadcast_to(np.asarray(problem.umin, dtype=float), (m,))
    umax = np.broadcast_to(np.asarray(problem.umax, dtype=float), (m,))
    x0, xf = np.asarray(problem.x0, dtype=float), np.asarray(problem.xf, dtype=float)
    if n > _MAX_STATES:
        return None
    for part in ("damped", "unstable"):
        with np.errstate(over="ignore", invalid="ignore", divide="ignore", under="ignore"):
            found = _prove_part(A, B, x0, xf, umin, umax, part)
        if found is None:
            continue
        distance, modes = found
        rates = ", ".join(sorted({f"{abs(r):.3g}" for r in modes.real}, key=float)[:4])
        if part == "damped":
            what = (f"its part in the {len(modes)} damped mode(s) (decay rates {rates} 1/s) stays "
                    f"at least {distance:.3g} away from every state the control can reach")
            hint = "raise the control bound, or move the target"
        else:
            what = (f"the {len(modes)} unstable mode(s) (growth rates {rates} 1/s) cannot be "
                    f"held against their growth from the start: they stay at least "
                    f"{distance:.3g} off")
            hint = "raise the control bound, or move the start"
        return (f"the target is unreachable: {what}, at every final time (1-norm in a basis "
                f"of those modes; a separating direction, verified); {hint}")
    return None


def _prove_part(A, B, x0, xf, umin, umax, part):
    """``(distance, eigenvalues of F)`` when a direction in the ``part`` ("damped" or
    "unstable") is verified to separate the target, else None (the eigenvalues in 1/s, for
    the message)."""
    reduced = _invariant_part(A, part)
    if reduced is None:
        return None
    Z, F, subspace, drift_error = reduced
    eps = float(np.finfo(float).eps)
    beta = Z.T @ B
    if part == "damped":
        p0, pf = Z.T @ x0, Z.T @ xf
        start, end = x0, xf
    else:
        p0, pf = -(Z.T @ xf), -(Z.T @ x0)
        start, end = xf, x0
    n = len(A)
    rounding = 4 * n * eps
    errors = {  # the exact subspace's data differ from the computed by at most these
        "F": drift_error,
        "beta": (subspace + rounding) * np.linalg.norm(B, axis=0),
        "p0": (subspace + rounding) * float(np.linalg.norm(start)),
        "pf": (subspace + rounding) * float(np.linalg.norm(end)),
    }
    # in time units of the part's slowest rate: the LP and the samples see F of unit decay
    modes = np.linalg.eigvals(F)
    rate = float(-np.max(modes.real))  # > 0: checked by _invariant_part
    scaled = {"F": errors["F"] / rate, "beta": errors["beta"] / rate, "p0": errors["p0"],
              "pf": errors["pf"]}
    found = _separate(F / rate, beta / rate, p0, pf, umin, umax, scaled)
    if found is None:
        return None
    gap, c = found
    return gap / max(float(np.max(np.abs(c))), 1e-300), modes


def _invariant_part(A: np.ndarray, part: str):
    """``(Z, F, ‖P‖, ‖ΔF‖)``: an orthonormal basis ``Z`` of the computed left invariant
    subspace of the damped (or the unstable) modes and ``F`` with ``Zᵀ A ≈ F Zᵀ`` (``−F`` for
    the unstable part, so ``F`` is stable either way), with Stewart's bounds on how far the
    exact subspace ``Z + Z₂P`` and its ``F`` are from them; None without such modes, or when
    the part is too close to the rest of the spectrum for the bound to hold."""
    from scipy.linalg import schur

    n = len(A)
    norm_A = float(np.linalg.norm(A, 1))
    if not (np.isfinite(norm_A) and norm_A > 0):
        return None
    trusted = _TRUSTED_RATE * norm_A
    sign = -1.0 if part == "damped" else 1.0
    try:
        T, Z, k = schur(A.T, output="real", sort=lambda re, im: sign * re > trusted)
    except (ValueError, np.linalg.LinAlgError):
        return None
    if k == 0:
        return None
    eps = float(np.finfo(float).eps)
    G = Z.T @ A.T @ Z - T  # the Schur form's residual (and Z's departure from orthogonality)
    slack = 8 * n * eps * float(np.linalg.norm(A))
    g11 = float(np.linalg.norm(G[:k, :k])) + slack
    if k < n:
        g12 = float(np.linalg.norm(G[:k, k:])) + slack
        g21 = float(np.linalg.norm(G[k:, :k])) + slack
        g22 = float(np.linalg.norm(G[k:, k:])) + slack
        T11, T22 = T[:k, :k], T[k:, k:]
        sylvester = np.kron(np.eye(k), T22) - np.kron(T11.T, np.eye(n - k))
        sep = float(np.linalg.svd(sylvester, compute_uv=False)[-1]) - g11 - g22
        coupling = float(np.linalg.norm(T[:k, k:])) + g12
        if not (sep > 0 and g21 * coupling < sep ** 2 / 4):
            return None
        subspace = 2 * g21 / sep  # ‖P‖_F (Stewart 1973)
        drift_error = g11 + coupling * subspace
    else:
        subspace, drift_error = 0.0, g11
    F = T[:k, :k].T * (1.0 if part == "damped" else -1.0)
    if not np.max(np.linalg.eigvals(F).real) < -trusted:
        return None
    return Z[:, :k], F, subspace, drift_error


def _separate(F, beta, p0, pf, umin, umax, errors):
    """``(gap, c)`` for a verified separating direction ``c``, or None (``F`` of unit decay)."""
    from scipy.linalg import expm
    from scipy.optimize import linprog
    from scipy.sparse import csr_matrix, hstack, identity, vstack

    from .pontryagin import sample_powers

    k, m = beta.shape
    norm_F = float(np.linalg.norm(F, 2))
    horizon = _SETTLED
    if not np.isfinite(norm_F) or horizon * norm_F > 1e6:
        return None  # too stiff a part to sample
    # the LP: maximise cᵀ d − Σ t over -1 ≤ c ≤ 1, t_ji ≥ u cᵀ g_ji for u = umin_i, umax_i
    cells = _LP_CELLS
    h = horizon / cells
    M = np.zeros((k + m, k + m))
    M[:k, :k], M[:k, k:] = F * h, beta * h
    E = expm(M)
    step, gamma = E[:k, :k], E[:k, k:]
    g = sample_powers(step[None], gamma.T, cells - 1)  # (m, cells, k): e^{F jh} Γ_i
    d = pf - expm(F * horizon) @ p0
    if not (np.all(np.isfinite(g)) and np.all(np.isfinite(d))):
        return None
    G = g.transpose(1, 0, 2).reshape(cells * m, k)  # row (j, i)
    lo = np.tile(umin, cells)[:, None] * G
    hi = np.tile(umax, cells)[:, None] * G
    count = cells * m
    cost = np.concatenate([-d, np.ones(count)])
    minus = -identity(count, format="csr")
    A_ub = vstack([hstack([csr_matrix(lo), minus]), hstack([csr_matrix(hi), minus])],
                  format="csr")
    try:
        res = linprog(cost, A_ub=A_ub, b_ub=np.zeros(2 * count),
                      bounds=[(-1.0, 1.0)] * k + [(None, None)] * count, method="highs",
                      options={"time_limit": _LP_SECONDS})
    except ValueError:
        return None
    if res.status != 0 or res.x is None or not -res.fun > 0:
        return None
    c = res.x[:k]
    decay = _decay_bound(F)
    if decay is None:
        return None
    for samples in _VERIFY_SAMPLES:
        gap = _verified_gap(F, beta, p0, pf, umin, umax, c, horizon, samples, errors, decay)
        if gap is None:
            return None
        if gap > 0:
            return gap, c
    return None


def _decay_bound(F):
    """``(κ, ν)`` with ``‖e^{Ft}‖ ≤ κ e^{−νt}`` for ``t ≥ 0``, from ``V = yᵀPy``,
    ``FP + PFᵀ = −I``: ``V' = yᵀ(FP + PFᵀ)y ≤ μ|y|²`` with ``μ < 0`` verified on the computed
    ``P``, so ``κ = sqrt(λmax/λmin)`` and ``ν = −μ/(2 λmax)``; None when not verified."""
    from scipy.linalg import solve_continuous_lyapunov

    try:
        P = solve_continuous_lyapunov(F, -np.eye(len(F)))
    except (ValueError, np.linalg.LinAlgError):
        return None
    P = 0.5 * (P + P.T)
    eig_P = np.linalg.eigvalsh(P)
    mu = float(np.max(np.linalg.eigvalsh(F @ P + P @ F.T)))
    if not (eig_P[0] > 0 and mu < 0):
        return None
    return float(np.sqrt(eig_P[-1] / eig_P[0])), -mu / (2 * eig_P[-1])


def _verified_gap(F, beta, p0, pf, umin, umax, c, horizon, samples, errors, decay):
    """A lower bound on ``min_T f(T)`` for the direction ``c`` (see
    :func:`separation_reason`), or None when it cannot be bounded.

    ``errors`` bounds how far the exact subspace's ``F``, ``β`` (per input), ``p0`` and ``pf``
    are from the computed ones; their effect on ``f`` is subtracted.  ``decay`` is
    :func:`_decay_bound` of ``F``.  A positive value proves the separation; it is ``-1`` when
    the bound is below :data:`_SEPARATION_ROOM` of the sizes of its terms."""
    from scipy.linalg import expm

    from .pontryagin import sample_powers

    h = horizon / samples
    norm_F = float(np.linalg.norm(F, 2))
    rows = sample_powers(expm(F.T * h)[None], c[None], samples)[0]  # r_j = cᵀ e^{F τ_j}
    if not np.all(np.isfinite(rows)):
        return None
    sigma = rows @ beta  # (samples + 1, m)
    drift = rows @ p0  # cᵀ e^{F τ_j} p0
    reach = np.maximum(np.abs(umin), np.abs(umax))
    spread = np.exp(norm_F * h)  # ‖e^{F s}‖ ≤ e^{‖F‖ s} inside a cell
    size_r = np.linalg.norm(rows, axis=1)
    # ∫ H(σ) over each cell: exact for the linear interpolant of σ, plus the interpolation
    # error |σ − σ_lin| ≤ (h²/8) max|σ''| (h³/12 integrated), |σ''| ≤ ‖r_j‖ e^{‖F‖h} ‖F² β_i‖
    s0, s1 = sigma[:-1], sigma[1:]
    same = s0 * s1 >= 0
    with np.errstate(divide="ignore", invalid="ignore"):
        theta = np.where(same, 0.5, s0 / (s0 - s1))
    side0 = np.where(s0 > 0, umax, umin)
    side1 = np.where(s1 > 0, umax, umin)
    whole = 0.5 * h * (np.maximum(s0 * umin, s0 * umax) + np.maximum(s1 * umin, s1 * umax))
    split = 0.5 * h * (theta * s0 * side0 + (1 - theta) * s1 * side1)
    linear = np.where(same, whole, split).sum(axis=1)
    curvature = np.linalg.norm(F @ F @ beta, axis=0)  # ‖F² β_i‖
    slope = np.linalg.norm(F @ beta, axis=0)  # ‖F β_i‖
    interp = (h ** 3 / 12) * spread * size_r[:-1, None] * curvature * reach
    upper = np.concatenate([[0.0], np.cumsum(linear + interp.sum(axis=1))])  # ≥ ∫₀^{τ_j} H
    # inside a cell [τ_j, τ_j + s] the integral gains at most
    # h Σ ū_i (|σ_ji| + h ‖r_j‖ e^{‖F‖h} ‖Fβ_i‖), and cᵀ e^{FT} p0 moves by at most
    # h ‖r_j‖ e^{‖F‖h} ‖F p0‖
    gain = h * ((np.abs(s0) + h * spread * size_r[:-1, None] * slope) * reach).sum(axis=1)
    wander = h * spread * size_r[:-1] * float(np.linalg.norm(F @ p0))
    target = float(c @ pf)
    inside = target - drift[:-1] - wander - upper[:-1] - gain
    # beyond the horizon: the rows decay as |y(s)| ≤ κ |y(0)| e^{−ν s} (_decay_bound)
    kappa, decay = decay
    last = float(size_r[-1])
    tail_drift = kappa * last * float(np.linalg.norm(p0))
    tail_integral = kappa * last * float(reach @ np.linalg.norm(beta, axis=0)) / decay
    beyond = target - tail_drift - upper[-1] - tail_integral
    # the exact subspace: F + ΔF decays at ν_e = ν − κ‖ΔF‖ (Gronwall), ‖e^{(F+ΔF)t} − e^{Ft}‖
    # ≤ κ² ‖ΔF‖ t e^{−ν_e t}: the effect on f of ΔF, Δβ, Δp0, Δpf, for every T
    exact_decay = decay - kappa * errors["F"]
    if not exact_decay > 0.5 * decay:
        return None
    norm_c = float(np.linalg.norm(c))
    moved = norm_c * (
        errors["pf"] + kappa * errors["p0"]
        + float(np.linalg.norm(p0)) * kappa ** 2 * errors["F"] / (np.e * exact_decay)
        + float(reach @ (kappa * errors["beta"] / exact_decay
                         + np.linalg.norm(beta, axis=0) * kappa ** 2 * errors["F"]
                         / exact_decay ** 2)))
    gap = float(min(np.min(inside), beyond)) - moved
    size = abs(target) + float(np.max(np.abs(drift))) + float(
        np.sum(np.abs(linear)) + np.sum(interp)) + tail_drift + tail_integral + moved
    if not np.isfinite(gap):
        return None
    return gap if gap > _SEPARATION_ROOM * size else -1.0
