"""Fuzz campaign: random single-input linear time-optimal problems, checked independently.

Run: python benchmarks/fuzz.py --count 10000 --seed 0 [--jobs 2] [--out fuzz.json]
     python benchmarks/fuzz.py --only 1234          # one problem by its seed, verbose
     python benchmarks/fuzz.py --report fuzz.json   # the tables again from saved records

Problem ``i`` of a campaign has the seed ``seed + i``; ``generate(seed)`` rebuilds it
(``numpy.random.default_rng(seed)``).  Each problem is built with
``bangbang.TimeOptimalProblem`` (an ``InputError`` there is "rejected", not a failure),
solved with ``bangbang.solve`` under its 30 s budget (not back 5 s after it: a "hang"), and
checked with code that shares nothing with the solver:

(a) re-simulation of ``x' = Ax + Bu`` under the returned control with ``solve_ivp``
    (DOP853, rtol 1e-11, arc by arc) — the target must be hit relative to ``‖xf - x0‖``;
(b) a zero-order-hold LP on a fine grid (``linprog``/HiGHS, tight tolerances, residual
    re-measured here): if it reaches ``xf`` at ``0.995·tf`` (or ``0.9·tf``) the reported
    ``tf`` is not minimal; its own minimum time by bisection is a cross-check of ``tf``;
(c) for ``n <= 3`` a brute force over switch counts (``least_squares`` from random
    starts): no bang-bang control may reach ``xf`` faster than ``tf``;
(d) reachability by the LP over a long horizon, for problems bangbang did not certify
    (a target built from an admissible control is reachable by construction, and the
    construction time bounds the minimum time: a certified ``tf`` above it is wrong);
(e) sanity: levels at the bounds, switch times increasing inside ``(0, tf)``.

A "false certificate" is ``success`` with any of (a), (b), (c), (d)-bound or (e) failing for a
"global" certificate, or (a) or (e) failing for a "local" one (which proves Pontryagin's
necessary conditions and claims no optimality: a faster control is then "local, not fastest").
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse
import itertools
import json
import re
import signal
import sys
import time
import traceback
import warnings
from collections import Counter, defaultdict
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

import numpy as np
from scipy.integrate import solve_ivp
from scipy.linalg import expm
from scipy.optimize import least_squares, linprog

CLASSES = ("stable", "oscillatory", "oscillatory-rigid", "unstable", "overdamped",
           "near-uncontrollable", "dense")
SOLVE_BUDGET = 30.0  # s: the solver's own default ``time_budget``, passed explicitly
#: A hang is a solve that has not returned by itself this long after its budget: the solver
#: reads its clock between steps (an LP, a Newton iteration) and stops a step early, but one
#: step of an 8000-cell LP under the campaign's load can end past the budget (seed 247 ended at
#: 30.0-30.6 s, with its message, against an alarm set at the budget itself).
HANG_MARGIN = 5.0
CHECK_BUDGET = 120.0  # s for the independent checks of one problem
RESIM_TOL = 1e-6  # re-simulated miss relative to ‖xf - x0‖ (plus rounding of |x|)
#: LP residual per row, relative to the row's control authority, below which the LP "reaches"
#: xf.  Near an optimal tf the residual falls linearly, with slopes as small as 1e-4 per unit
#: of relative time, and a grid of 200 cells leaves ~1e-9 at tf itself: 1e-10 is tight enough
#: to flag only a target reached clearly early (the gross false certificates reach ~1e-14).
LP_REACHED = 1e-10
LP_BISECT = 1e-9  # "reached" for the bisection of the LP's own minimum time (grid-limited)
#: Fractions of tf at which the LP must not reach xf (reachable sets need not be nested:
#: x0 not at rest, or bounds that exclude the control holding x0, can reach xf early).
LP_FRACTIONS = (0.05, 0.1, 0.2, 0.35, 0.5, 0.7, 0.9, 0.995)
LP_CELLS = 200
BRUTE_STARTS = 4
BRUTE_FEASIBLE = 1e-9  # ‖x(T) - xf‖ / ‖xf - x0‖ for a brute-force control to count
FASTER = 1e-6  # relative margin by which a brute-force control must beat tf


# ---------------------------------------------------------------------------------------------
# generator


def _random_orthogonal(rng, n):
    q, r = np.linalg.qr(rng.standard_normal((n, n)))
    return q * np.sign(np.diag(r))


def _similarity(rng, n):
    """A random, moderately conditioned change of coordinates."""
    return _random_orthogonal(rng, n) @ np.diag(np.exp(rng.uniform(-1, 1, n))) \
        @ _random_orthogonal(rng, n)


def _real_modes(rng, n, signs):
    rates = np.exp(rng.uniform(np.log(0.1), np.log(10.0), n))
    if n > 1 and rng.random() < 0.2:  # a near-repeated pair
        rates[1] = rates[0] * (1 + 10 ** rng.uniform(-6, -2))
    return signs * rates


def _oscillator(rng, damped=True):
    omega = np.exp(rng.uniform(np.log(0.3), np.log(10.0)))
    zeta = 0.0 if (not damped or rng.random() < 0.3) else rng.uniform(0.0, 0.05)
    return np.array([[0.0, 1.0], [-omega ** 2, -2 * zeta * omega]])


def _block_diag(blocks):
    n = sum(b.shape[0] for b in blocks)
    A = np.zeros((n, n))
    k = 0
    for b in blocks:
        m = b.shape[0]
        A[k:k + m, k:k + m] = b
        k += m
    return A


def _modal_b(rng, blocks):
    """Input vector of a modal model: each oscillator is driven through its velocity."""
    parts = []
    for b in blocks:
        if b.shape[0] == 2:
            parts.append([0.0, rng.choice([-1, 1]) * np.exp(rng.uniform(-1, 1))])
        else:
            parts.append([rng.choice([-1, 1]) * np.exp(rng.uniform(-1, 1))])
    return np.concatenate(parts)


def _build_dynamics(rng, cls, n):
    if cls in ("stable", "unstable"):
        signs = -np.ones(n)
        if cls == "unstable":
            positive = rng.integers(1, n + 1)
            signs[rng.permutation(n)[:positive]] = 1.0
        lam = _real_modes(rng, n, signs)
        V = _similarity(rng, n)
        return V @ np.diag(lam) @ np.linalg.inv(V), rng.standard_normal(n)
    if cls == "overdamped":
        poles = -np.sort(np.exp(np.linspace(np.log(0.2), np.log(5.0), n)
                                * rng.uniform(0.7, 1.3)))
        if rng.random() < 0.5:  # controllable canonical (companion) form, B = e_n
            coeffs = np.poly(poles)  # s^n + c1 s^{n-1} + ... + cn
            A = np.zeros((n, n))
            A[:-1, 1:] = np.eye(n - 1)
            A[-1, :] = -coeffs[1:][::-1]
            B = np.zeros(n)
            B[-1] = 1.0
            return A, B
        return np.diag(poles), rng.standard_normal(n)
    if cls in ("oscillatory", "oscillatory-rigid"):
        blocks = []
        if cls == "oscillatory-rigid":
            blocks.append(np.array([[0.0, 1.0], [0.0, 0.0]]))
        while sum(b.shape[0] for b in blocks) + 2 <= n:
            blocks.append(_oscillator(rng))
        if sum(b.shape[0] for b in blocks) < n:
            blocks.append(np.array([[-np.exp(rng.uniform(np.log(0.2), np.log(5.0)))]]))
        A, B = _block_diag(blocks), _modal_b(rng, blocks)
        if rng.random() < 0.5:
            V = _similarity(rng, n)
            A, B = V @ A @ np.linalg.inv(V), V @ B
        return A, B
    if cls == "dense":
        A = rng.standard_normal((n, n)) * np.exp(rng.uniform(np.log(0.3), np.log(3.0))) \
            / np.sqrt(n)
        return A, rng.standard_normal(n)
    if cls == "near-uncontrollable":
        base = rng.choice(["stable", "oscillatory", "dense"]) if n >= 2 else "stable"
        A, B = _build_dynamics(rng, str(base), n)
        lam, W = np.linalg.eig(A.T)  # left eigenvectors of A
        k = rng.integers(n)
        w = W[:, k]
        basis = np.linalg.qr(np.column_stack([w.real, w.imag]) if abs(lam[k].imag) > 0
                             else w.real[:, None])[0]
        size = np.linalg.norm(B)
        B = B - basis @ (basis.T @ B)
        eps = 10 ** rng.uniform(-10, -3)
        B = B + eps * size * basis @ rng.standard_normal(basis.shape[1])
        return A, B
    raise ValueError(cls)


def _time_scale(A):
    rates = np.abs(np.linalg.eigvals(A))
    rates = rates[rates > 1e-9]
    return 1.0 / float(np.clip(np.median(rates), 0.05, 20.0)) if len(rates) else 1.0


def _exact_arc(A, B, x, u, dt):
    """State after an arc of constant control (augmented matrix exponential)."""
    n = len(x)
    M = np.zeros((n + 1, n + 1))
    M[:n, :n], M[:n, n] = A * dt, B * u * dt
    E = expm(M)
    return E[:n, :n] @ x + E[:n, n]


BOUNDS = {"symmetric": 0.4, "asymmetric": 0.3, "positive": 0.2, "negative": 0.1}
TARGETS = {"rest": 0.3, "random": 0.15, "constructed": 0.3, "surface": 0.25}
SCALES = {"unit": 0.7, "tiny": 0.1, "huge": 0.2}


def _pick(rng, weights: dict, allowed):
    names = [k for k in weights if allowed is None or k in allowed]
    p = np.array([weights[k] for k in names])
    return str(rng.choice(names, p=p / p.sum()))


def generate(seed: int, *, classes=CLASSES, max_n: int = 8, bounds_kinds=None,
             targets=None, scales=None, x0_at_rest: bool = False) -> dict:
    """The problem of ``seed`` as a dict of plain numbers (a failure's reproducer).

    The keywords restrict the draw (the test's sample); with their defaults the campaign's
    problems are drawn, and the same seed always gives the same problem.
    """
    rng = np.random.default_rng(seed)
    cls = classes[rng.integers(len(classes))]
    n = int(rng.integers(2, max_n + 1)) if cls.startswith("oscillatory") \
        else int(rng.integers(1, max_n + 1))
    A, B = _build_dynamics(rng, cls, n)
    # bounds
    bounds = _pick(rng, BOUNDS, bounds_kinds)
    U = float(np.exp(rng.uniform(np.log(0.2), np.log(5.0))))
    if bounds == "symmetric":
        umax, umin = U, -U
    elif bounds == "asymmetric":
        umax, umin = U, -U * float(np.exp(rng.uniform(np.log(0.1), np.log(3.0))))
    elif bounds == "positive":
        umax, umin = U, U * float(rng.uniform(0.1, 0.9))
    else:
        umax, umin = -U * float(rng.uniform(0.1, 0.9)), -U
    # targets
    tau = _time_scale(A)
    target = _pick(rng, TARGETS, targets)
    natural = max(abs(umax), abs(umin)) * max(float(np.linalg.norm(B)), 1e-3) * tau
    x0 = np.zeros(n)
    construct_time = None
    if target == "rest":
        xf = rng.standard_normal(n) * natural * 10 ** rng.uniform(-1, 1)
    elif target == "random":
        x0 = rng.standard_normal(n) * natural * 10 ** rng.uniform(-1, 1)
        xf = rng.standard_normal(n) * natural * 10 ** rng.uniform(-1, 1)
    else:
        if rng.random() < 0.4 and not x0_at_rest:
            x0 = rng.standard_normal(n) * natural * 10 ** rng.uniform(-1, 0)
        total = tau * float(rng.uniform(0.2, 3.0))
        if target == "constructed":  # an admissible piecewise-constant control (not bang-bang)
            cells = int(rng.integers(1, 7))
            values = rng.uniform(umin, umax, cells)
        else:  # bang-bang with fewer switches than n - 1: on a switching surface
            cells = int(rng.integers(1, max(1, n - 1) + 1))
            first = rng.integers(2)
            values = np.array([[umax, umin][(first + j) % 2] for j in range(cells)])
        durations = rng.dirichlet(np.ones(cells)) * total
        x = x0.copy()
        for u, d in zip(values, durations, strict=True):
            x = _exact_arc(A, B, x, u, d)
        xf = x
        construct_time = float(total)
    scale_kind = _pick(rng, SCALES, scales)
    s = 1.0 if scale_kind == "unit" else 1e-12 if scale_kind == "tiny" else \
        float(10 ** rng.uniform(6, 12))
    return {
        "seed": int(seed), "cls": cls, "n": n, "bounds": str(bounds), "target": str(target),
        "scale": str(scale_kind), "A": A.tolist(), "B": B.tolist(), "x0": (x0 * s).tolist(),
        "xf": (xf * s).tolist(), "umax": umax * s, "umin": umin * s,
        "construct_time": construct_time,
    }


def reproducer(p: dict) -> str:
    """The problem as Python literals."""
    return (
        "import bangbang\n"
        f"A = {p['A']!r}\nB = {p['B']!r}\nx0 = {p['x0']!r}\nxf = {p['xf']!r}\n"
        f"sol = bangbang.solve(bangbang.TimeOptimalProblem(A, B, x0, xf, "
        f"umax={p['umax']!r}, umin={p['umin']!r}))\n"
        "print(sol.success, sol.final_time, sol.switch_times, sol.message)\n"
    )


# ---------------------------------------------------------------------------------------------
# independent checks


def resimulate(A, B, x0, levels, edges):
    """``x(tf)`` by ``solve_ivp`` (DOP853), restarted at every switch."""
    x = np.array(x0, dtype=float)
    size = max(float(np.max(np.abs(x))), 1e-300)
    for u, a, b in zip(levels, edges[:-1], edges[1:], strict=True):
        if b <= a:
            continue
        bu = B * u
        sol = solve_ivp(lambda _t, y, bu=bu: A @ y + bu, (a, b), x, method="DOP853",
                        rtol=1e-11, atol=1e-13 * max(size, float(np.max(np.abs(bu))) * (b - a)))
        x = sol.y[:, -1]
        size = max(size, float(np.max(np.abs(x))))
    return x


def resimulate_exactly(A, B, x0, levels, edges, digits: int = 50):
    """``x(tf)`` by exact arcs in ``digits``-digit arithmetic (mpmath's ``expm``): the
    arbiter when :func:`resimulate` reports a miss.  DOP853 at rtol 1e-11 loses digits where
    the states grow: seed 3030 (unstable, growth 4.7e8, tiny units) was re-simulated 8.5e-6
    off where the exact arcs are 2.7e-7 off."""
    import mpmath

    with mpmath.workdps(digits):
        n = len(x0)
        x = mpmath.matrix([mpmath.mpf(float(v)) for v in x0])
        for u, a, b in zip(levels, edges[:-1], edges[1:], strict=True):
            dt = mpmath.mpf(float(b)) - mpmath.mpf(float(a))
            M = mpmath.zeros(n + 1, n + 1)
            for i in range(n):
                for j in range(n):
                    M[i, j] = mpmath.mpf(float(A[i][j])) * dt
                M[i, n] = mpmath.mpf(float(B[i])) * mpmath.mpf(float(u)) * dt
            v = mpmath.expm(M) * mpmath.matrix([*x, 1])
            x = mpmath.matrix([v[i] for i in range(n)])
        return np.array([float(x[i]) for i in range(n)])


def _zoh(A, B, h):
    n = len(B)
    M = np.zeros((n + 1, n + 1))
    M[:n, :n], M[:n, n] = A * h, B * h
    E = expm(M)
    return E[:n, :n], E[:n, n]


def reach_lp(A, B, x0, xf, umin, umax, T, cells=LP_CELLS):
    """Smallest residual of ``x(T) = xf`` over ZOH controls on ``cells`` cells.

    Returns ``(s, v)``: ``s`` the max over rows of ``|G v - r|`` divided by the row's control
    authority ``Σ|G_ij|`` (re-measured here, not HiGHS's number), ``v`` the cell values in
    ``[0, 1]`` (``u = umin + (umax - umin) v``).
    """
    n = len(B)
    Phi, Gam = _zoh(A, B, T / cells)
    cols = np.empty((n, cells))
    c = Gam.copy()
    for j in range(cells - 1, -1, -1):
        cols[:, j] = c
        c = Phi @ c
    free = expm(A * T) @ x0
    G = cols * (umax - umin)
    r = xf - free - cols.sum(axis=1) * umin
    w = np.abs(G).sum(axis=1)
    w = np.where(w > 0, w, 1.0)
    if not (np.all(np.isfinite(G)) and np.all(np.isfinite(r))):
        return np.inf, None
    Gs, rs = G / w[:, None], r / w
    # min s  s.t.  -s <= Gs v - rs <= s,  0 <= v <= 1
    cost = np.zeros(cells + 1)
    cost[-1] = 1.0
    ones = np.ones((n, 1))
    A_ub = np.vstack([np.hstack([Gs, -ones]), np.hstack([-Gs, -ones])])
    b_ub = np.concatenate([rs, -rs])
    res = linprog(cost, A_ub=A_ub, b_ub=b_ub, bounds=[(0, 1)] * cells + [(0, None)],
                  method="highs", options={"primal_feasibility_tolerance": 1e-10,
                                           "dual_feasibility_tolerance": 1e-10})
    if res.x is None:
        return np.inf, None
    v = np.clip(res.x[:cells], 0.0, 1.0)
    return float(np.max(np.abs(Gs @ v - rs))), v


#: Relative gap ``(cᵀr − h(c)) / |cᵀr|`` above which a separating direction proves the
#: target unreachable at a horizon (the quadrature is asked for 1e-12 relative).
SEPARATED = 1e-6


def separation_gap(A, B, x0, xf, umin, umax, T, direction):
    """``max_± (cᵀr − h(c)) / |cᵀr|`` for ``c = ±direction`` and ``r = xf − e^{AT}x0``, with
    ``h(c) = ∫₀ᵀ max(cᵀe^{A(T−s)}B umax, cᵀe^{A(T−s)}B umin) ds`` the support function of
    the set the control reaches: positive means no control reaches ``xf`` at ``T`` (the
    reachable set is convex).  None when it cannot be computed."""
    from scipy.integrate import quad

    if direction is None or not np.all(np.isfinite(direction)) or not np.any(direction):
        return None
    c = np.asarray(direction, float) / np.linalg.norm(direction)
    # the integrand's sign changes must be resolved by the samples (and passed to quad as
    # breakpoints): an oscillation too fast for them aliased them away (an independent
    # review's reproducer, a target at 0.999999 of the boundary called separated)
    omega = float(np.max(np.abs(np.linalg.eigvals(A).imag), initial=0.0))
    if omega * T / np.pi > 200:
        return None
    transition = expm(A * T)
    r = xf - transition @ x0
    nodes = np.linspace(0.0, T, 2001)
    sigma = np.array([c @ expm(A * (T - t)) @ B for t in nodes])
    breaks = [float(nodes[i]) for i in np.flatnonzero(sigma[:-1] * sigma[1:] < 0)]
    best = None
    for sign in (1.0, -1.0):
        def support(t, sign=sign):
            v = sign * float(c @ expm(A * (T - t)) @ B)
            return max(v * umax, v * umin)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            h, error = quad(support, 0.0, T, points=breaks or None, limit=1000, epsabs=0.0,
                            epsrel=1e-12)[:2]
        projected = sign * float(c @ r)
        if projected == 0 or not np.isfinite(h):
            continue
        gap = (projected - h) / abs(projected)
        # a gap inside the rounding of r (e^{AT}x0 loses eps·‖e^{AT}‖·‖x0‖ to cancellation,
        # the review's second reproducer) or inside quad's own error estimate proves nothing
        eps = np.finfo(float).eps
        noise = 1e3 * eps * (np.linalg.norm(transition, 1) * float(np.abs(x0).sum())
                             + float(np.abs(xf).sum())
                             + T * float(np.max(np.abs(sigma))) * max(abs(umax), abs(umin)))
        if not projected - h > max(noise, 10.0 * error):
            gap = min(gap, 0.0)
        best = gap if best is None else max(best, gap)
    return best


def lp_check(A, B, x0, xf, umin, umax, tf, bisect=True):
    """LP at fractions of tf up to 0.995·tf, then the LP's minimum time by bisection."""
    out = {}
    early = {f: reach_lp(A, B, x0, xf, umin, umax, f * tf)[0] for f in LP_FRACTIONS}
    out["lp_s995"] = early[0.995]
    out["lp_early"] = min(early.items(), key=lambda kv: kv[1])  # (fraction, residual)
    out["lp_faster"] = bool(out["lp_early"][1] <= LP_REACHED)
    out["lp_reached_at"] = [f for f, gap in early.items() if gap <= LP_REACHED]
    if not bisect:
        return out
    lo, hi = 0.995 * tf, None
    for factor in (1.0, 1.003, 1.01, 1.03, 1.1, 1.3, 2.0):
        if reach_lp(A, B, x0, xf, umin, umax, factor * tf)[0] <= LP_BISECT:
            hi = factor * tf
            break
        lo = factor * tf
    if hi is not None:
        for _ in range(6):
            mid = 0.5 * (lo + hi)
            if reach_lp(A, B, x0, xf, umin, umax, mid)[0] <= LP_BISECT:
                hi = mid
            else:
                lo = mid
    out["lp_time"] = hi  # None: not reached within 2·tf on the grid
    return out


def nested(A, B, x0, umin, umax):
    """True when some ``u_e`` strictly inside the bounds holds ``x0`` at rest (A x0 + B u_e = 0).

    Then the reachable sets grow with time (hold ``x0``, then go), and an extremal that reaches
    xf on the boundary of the reachable set is time-optimal.  Otherwise they need not be nested
    and an extremal can be slower than a control that reaches xf earlier.
    """
    drift = A @ x0
    u_e = -float(B @ drift) / float(B @ B)
    scale = max(float(np.linalg.norm(drift)), 1e-300)
    at_rest = np.linalg.norm(drift + B * u_e) <= 1e-10 * scale or not np.any(x0)
    return bool(at_rest and umin < u_e < umax)


def reachability(A, B, x0, xf, umin, umax):
    """LP reachability over a long horizon: True, False or None (undecided)."""
    re = np.linalg.eigvals(A).real
    stable = np.abs(re[re < -1e-9])
    horizon = 1e3 if not len(stable) else min(1e3, 50.0 / float(stable.min()))
    horizon = max(horizon, 10 * _time_scale(A))
    if np.any(re > 1e-9):
        horizon = min(horizon, 30.0 / float(re.max()))
    best = np.inf
    unverified = False
    for k in range(10):
        T = horizon * 2.0 ** -k
        s, v = reach_lp(A, B, x0, xf, umin, umax, T, cells=600)
        best = min(best, s)
        if s <= LP_BISECT:
            # the LP's residual is per row's control authority, which e^{AT} ~ 1e13 makes
            # huge: seeds 13, 39, 208 "reached" with the LP's own control missing by 16×
            # ‖xf‖; the control is propagated exactly here and must hit the target
            if _zoh_miss(A, B, x0, xf, umin + (umax - umin) * v, T) <= RESIM_TOL:
                return True, horizon, best
            unverified = True
    return (None if unverified else False), horizon, best


def projection_unreachable(A, B, x0, xf, umin, umax) -> bool:
    """Evidence (not proof) that the damped or the unstable modes alone cannot be steered:
    the LP on the projected system, in a basis of left eigenvectors (not bangbang's Schur
    form), misses at every horizon of a scan by more than 1e-3 of its control authority.

    The unstable part is run backward (``q' = −Gq − γu`` from ``qf`` to ``q0``: stable).  Only
    where the part's reachable sets grow with time (the start, or for the backward run the
    target, held at rest inside the bounds): otherwise a target can be reachable in a window
    of times narrower than the scan (seed 6: at 0.199 s only, one-signed bounds)."""
    lam, W = np.linalg.eig(A.T)
    scale = float(np.abs(lam).max())
    for sign in (-1.0, 1.0):
        part = sign * lam.real > 1e-6 * scale
        if not np.any(part) or not nested(A, B, x0 if sign < 0 else xf, umin, umax):
            continue
        V = np.hstack([W[:, part].real, W[:, part].imag])
        U, sv, _ = np.linalg.svd(V, full_matrices=False)
        Z = U[:, sv > 1e-10 * sv[0]]
        F = Z.T @ A @ Z
        if np.linalg.norm(Z.T @ A - F @ Z.T) > 1e-9 * np.linalg.norm(A):
            continue
        b, z0, zf = Z.T @ B, Z.T @ x0, Z.T @ xf
        if sign > 0:
            F, b, z0, zf = -F, -b, zf, z0
        ev = np.linalg.eigvals(F)
        rate, fastest = -float(ev.real.max()), float(np.abs(ev).max())
        longest = 40.0 / rate
        cells = int(min(8000, max(800, 20 * longest * fastest / (2 * np.pi))))
        best = min(reach_lp(F, b, z0, zf, umin, umax, T, cells=cells)[0]
                   for T in np.geomspace(1e-3 * longest, longest, 40))
        if best > 1e-3:
            return True
    return False


def _zoh_miss(A, B, x0, xf, cell_values, T):
    """``‖x(T) − xf‖ / ‖xf − x0‖`` under piecewise-constant controls on equal cells."""
    Phi, Gam = _zoh(A, B, T / len(cell_values))
    x = np.array(x0, dtype=float)
    for u in cell_values:
        x = Phi @ x + Gam * u
    return float(np.linalg.norm(x - xf)) / max(float(np.linalg.norm(xf - x0)), 1e-300)


def _bang_final(A, B, x0, levels, durations):
    """Final state and its derivatives with respect to the arc durations."""
    n = len(x0)
    xs, Es = [np.asarray(x0, float)], []
    for u, d in zip(levels, durations, strict=True):
        M = np.zeros((n + 1, n + 1))
        M[:n, :n], M[:n, n] = A * d, B * u * d
        E = expm(M)
        Es.append(E[:n, :n])
        xs.append(E[:n, :n] @ xs[-1] + E[:n, n])
    J = np.empty((n, len(levels)))
    tail = np.eye(n)
    for i in range(len(levels) - 1, -1, -1):
        J[:, i] = tail @ (A @ xs[i + 1] + B * levels[i])
        tail = tail @ Es[i]
    return xs[-1], J


def brute_force(A, B, x0, xf, umin, umax, tf, k_max, rng):
    """Fastest bang-bang found over switch counts 0…k_max from random starts."""
    S = float(np.linalg.norm(xf - x0))
    best = None
    for k in range(k_max + 1):
        for first in (umax, umin):
            levels = np.array([[first, umin if first == umax else umax][j % 2]
                               for j in range(k + 1)])

            def fun(d, levels=levels):
                return (_bang_final(A, B, x0, levels, d)[0] - xf) / S

            def jac(d, levels=levels):
                return _bang_final(A, B, x0, levels, d)[1] / S

            for _ in range(BRUTE_STARTS):
                d0 = rng.dirichlet(np.ones(k + 1)) * tf * rng.uniform(0.3, 1.0)
                try:
                    res = least_squares(fun, d0, jac=jac, bounds=(0, np.inf), xtol=1e-15,
                                        ftol=1e-15, gtol=1e-15, max_nfev=60)
                except (ValueError, np.linalg.LinAlgError):
                    continue
                if np.linalg.norm(res.fun) <= BRUTE_FEASIBLE:
                    T = float(res.x.sum())
                    if best is None or T < best[0]:
                        best = (T, levels.tolist(), res.x.tolist())
    return best


class _Timeout(Exception):
    pass


def _alarm(_signum, _frame):
    raise _Timeout()


def _is_oscillatory(A):
    return bool(np.any(np.abs(np.linalg.eigvals(A).imag) > 1e-9))


#: Growth bands of the transition maps over the horizon (see ``bangbang.linear.reach``).
#: From 0: a strongly damped system has ‖e^{AT}‖ < 1 (40 such problems fell outside a first
#: band that began at 1, while the "resolvable" count below included them)
GROWTH_BANDS = (0.0, 1e2, 1e4, 1e6, 1e8, 1e10, 1e12, 1e16, np.inf)


def _growth_table(records) -> str:
    """Certified share by how much the dynamics grow over the horizon, among the problems
    not shown unreachable: beyond 1e12 double precision leaves < 4 digits in x(tf)."""
    from bangbang.linear.reach import RESOLVABLE_GROWTH

    reach = [r for r in records if r["outcome"] != "rejected" and r.get("reachable") is not False]
    for r in reach:  # records saved before the forward growth was recorded: from the seed
        if "forward_growth" not in r:
            horizon = r.get("final_time") if r["outcome"] == "certified" else (
                r.get("reach_horizon") or r.get("final_time"))
            r["forward_growth"] = _growth(np.array(generate(r["seed"])["A"]), horizon)
    lines = ["\ncertified by the growth ‖e^(AT)‖ over the horizon (problems not shown "
             "unreachable):"]
    for low, high in itertools.pairwise(GROWTH_BANDS):
        sel = [r for r in reach if r.get("forward_growth") is not None
               and low <= r["forward_growth"] < high]
        good = sum(r["outcome"] == "certified" and not false_certificate(r) for r in sel)
        rate = f"{100 * good / len(sel):5.1f} %" if sel else "    -  "
        lines.append(f"  {low:8.0e} – {high:<8.0e} {len(sel):5d} problems, {good:5d} "
                     f"certified ({rate})")
    resolvable = [r for r in reach if r.get("forward_growth") is not None
                  and r["forward_growth"] < RESOLVABLE_GROWTH]
    good = sum(r["outcome"] == "certified" and not false_certificate(r) for r in resolvable)
    if resolvable:
        lines.append(f"  resolvable (growth < {RESOLVABLE_GROWTH:.0e}): {good} of "
                     f"{len(resolvable)} certified ({100 * good / len(resolvable):.1f} %)")
    return "\n".join(lines)


def run_one(seed: int, brute: bool = True, lp: bool = True, **restrict) -> dict:
    """Generate, build, solve and check the problem of ``seed``: one record.

    ``restrict`` goes to :func:`generate`; ``brute``/``lp`` switch the checks (c) and the
    LP's bisection (the early-reach LPs of (b) always run).
    """
    import bangbang

    p = generate(seed, **restrict)
    rec = {k: p[k] for k in ("seed", "cls", "n", "bounds", "target", "scale")}
    A, B = np.array(p["A"]), np.array(p["B"])
    x0, xf = np.array(p["x0"]), np.array(p["xf"])
    umin, umax = p["umin"], p["umax"]
    try:
        problem = bangbang.TimeOptimalProblem(A, B, x0, xf, umax=umax, umin=umin)
    except bangbang.InputError as exc:
        rec.update(outcome="rejected", message=str(exc))
        return rec
    signal.signal(signal.SIGALRM, _alarm)
    started = time.perf_counter()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        signal.setitimer(signal.ITIMER_REAL, SOLVE_BUDGET + HANG_MARGIN)
        try:
            sol = bangbang.solve(problem, time_budget=SOLVE_BUDGET)
        except _Timeout:
            sol = None
            rec.update(outcome="hang", message=f"solve took over {SOLVE_BUDGET + HANG_MARGIN:g} "
                       f"s (its budget: {SOLVE_BUDGET:g} s)")
        except Exception as exc:
            sol = None
            rec.update(outcome="exception", exc_type=type(exc).__name__, message=str(exc),
                       where=traceback.format_exc().strip().splitlines()[-3:])
        finally:
            signal.setitimer(signal.ITIMER_REAL, 0)
    rec["solve_time"] = time.perf_counter() - started
    rec["warnings"] = sorted({f"{w.category.__name__}: {w.message}"[:120] for w in caught})
    if sol is not None:
        rec.update(outcome="certified" if sol.success else "failed", status=int(sol.status),
                   message=sol.message, final_time=sol.final_time,
                   switches=len(sol.switch_times), stopped_by_budget=sol.stopped_by_budget)
        if sol.certificate is not None:
            rec["scope"] = sol.certificate.scope
    checks_started = time.perf_counter()
    signal.setitimer(signal.ITIMER_REAL, CHECK_BUDGET)
    try:
        rec.update(_checks(p, sol, A, B, x0, xf, umin, umax, brute, lp))
    except _Timeout:
        rec["check_timeout"] = True
    except Exception as exc:  # a check itself broke: record, never hide
        rec["check_error"] = f"{type(exc).__name__}: {exc}"
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
    rec["check_time"] = time.perf_counter() - checks_started
    horizon = rec.get("final_time") if rec["outcome"] == "certified" else (
        rec.get("reach_horizon") or rec.get("final_time"))
    rec["forward_growth"] = _growth(A, horizon)
    return rec


def _growth(A, horizon) -> float | None:
    """``‖e^{AT}‖₁`` at the horizon (inf on overflow; None without one): how many digits
    double precision leaves in x(tf), and in the co-states anchored at ``tf`` (strongly damped
    modes grow backward, ``e^{−AT}``, but they decay in that anchoring: the certificate takes
    it, so the backward growth is no limit)."""
    from scipy.linalg import expm

    if horizon is None or not np.isfinite(horizon) or horizon <= 0:
        return None
    with np.errstate(over="ignore", invalid="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore")
        growth = float(np.abs(expm(A * horizon)).sum(axis=0).max())
    return growth if np.isfinite(growth) else float("inf")


def _checks(p, sol, A, B, x0, xf, umin, umax, brute, bisect=True):
    out: dict = {"problems": [], "kinds": [], "nested": nested(A, B, x0, umin, umax)}
    S = float(np.linalg.norm(xf - x0))
    size = max(float(np.linalg.norm(x0)), float(np.linalg.norm(xf)), S)
    ct = p["construct_time"]
    if sol is not None and sol.success:
        levels = np.asarray(sol.levels, float)
        switches = np.asarray(sol.switch_times, float)
        tf = float(sol.final_time)
        edges = np.concatenate([[0.0], switches, [tf]])
        # (e) sanity
        at_bounds = np.all(np.isclose(levels, umax, rtol=1e-12, atol=0)
                           | np.isclose(levels, umin, rtol=1e-12, atol=0))
        if not at_bounds:
            out["kinds"].append("sanity")
            out["problems"].append(f"levels not at the bounds: {levels.tolist()}")
        if not (np.isfinite(tf) and tf > 0 and np.all(np.diff(edges) > 0)):
            out["kinds"].append("sanity")
            out["problems"].append(f"switch times not inside (0, tf): {edges.tolist()}")
        cost = sol.certificate.costate0
        if cost is None or not np.all(np.isfinite(cost)) or np.linalg.norm(cost) == 0:
            out["kinds"].append("sanity")
            out["problems"].append("costate0 zero or not finite")
        # (a) re-simulation
        xT = resimulate(A, B, x0, levels, edges)
        miss = float(np.linalg.norm(xT - xf))
        out["resim_rel"] = miss / S
        if not miss <= RESIM_TOL * S + 1e-9 * size:
            # the integrator's verdict is confirmed (or not) by exact arcs in 50 digits
            miss = float(np.linalg.norm(resimulate_exactly(A, B, x0, levels, edges) - xf))
            out["resim_exact_rel"] = miss / S
        if not miss <= RESIM_TOL * S + 1e-9 * size:
            out["kinds"].append("resim")
            out["problems"].append(f"re-simulation misses the target: ‖x(tf) - xf‖ = "
                                   f"{miss:.3e}, ‖xf - x0‖ = {S:.3e}")
        # construction bound
        if ct is not None and tf > ct * (1 + 1e-7):
            out["construct_excess"] = tf / ct - 1
            # a tf above the construction time by < 1e-4 is the spurious tiny arc at a
            # switching-surface target (tf too large by ~sqrt(tol)); larger is a wrong extremal
            out["kinds"].append("construction" if tf > ct * (1 + 1e-4)
                                else "construction-marginal")
            out["problems"].append(f"tf = {tf:.10g} exceeds the time {ct:.10g} of the "
                                   "admissible control the target was built from")
        # a faster "reach" by the LP or the brute force is within their tolerances only; in
        # a thin reachable set (fuzz seed 1064: Gramian singular values 0.33, 0.013, 9e-18)
        # such a miss can be a target out of reach.  A separating direction settles it:
        # cᵀ(xf − e^{AT}x0) > ∫ max_u cᵀe^{A(T−s)}B u ds proves no control reaches xf at T.
        # The candidate c is the certificate's −λ(tf), a hint only: the inequality is
        # computed here by quadrature (scipy.integrate.quad), with no code of the solver's
        lam_tf = expm(-A.T * tf) @ np.asarray(cost, float) if cost is not None else None

        def separated(T):
            gap = separation_gap(A, B, x0, xf, umin, umax, T, lam_tf)
            out.setdefault("separation_gaps", []).append([T / tf, gap])
            return gap is not None and gap > SEPARATED
        # (b) LP
        lp = lp_check(A, B, x0, xf, umin, umax, tf, bisect)
        out.update(lp)
        # every horizon the LP reaches must be separated, not only the one it reaches best
        unseparated = [f for f in lp.get("lp_reached_at", []) if not separated(f * tf)]
        if lp["lp_faster"] and unseparated:
            out["kinds"].append("lp")
            f, s = lp["lp_early"]
            out["problems"].append(f"the LP reaches xf at {f:g}·tf (residual {s:.1e}; not "
                                   f"separated at {', '.join(f'{u:g}' for u in unseparated)}·tf)")
        # (c) brute force
        n = len(x0)
        if brute and n <= 3:
            k_max = n - 1 + (2 if _is_oscillatory(A) else 0)
            best = brute_force(A, B, x0, xf, umin, umax, tf, k_max,
                               np.random.default_rng(p["seed"]))
            if best is not None:
                out["brute_time"] = best[0]
                if best[0] < tf * (1 - FASTER):
                    e = np.concatenate([[0.0], np.cumsum(best[2])])
                    check = float(np.linalg.norm(resimulate(A, B, x0, np.array(best[1]), e)
                                                 - xf))
                    if check <= RESIM_TOL * S + 1e-9 * size and not separated(best[0]):
                        out["kinds"].append("brute")
                        out["problems"].append(
                            f"brute force: levels {best[1]} durations {best[2]} reach xf at "
                            f"T = {best[0]:.10g} < tf = {tf:.10g}")
        out["reachable"] = True
    else:
        # (d) reachability decides whether this failure is bangbang's fault
        if ct is not None:
            out["reachable"], out["reach_how"] = True, "constructed"
        elif (np.all(np.abs(np.linalg.eigvals(A).real) <= 1e-7 * max(1.0, np.abs(A).max()))
              and umin < 0 < umax):
            # all modes undamped (integrators, oscillators), 0 inside the bounds: every state
            # can be steered to the origin and from it to every state
            out["reachable"], out["reach_how"] = True, "theory"
        else:
            ok, horizon, best = reachability(A, B, x0, xf, umin, umax)
            out["reachable"], out["reach_how"], out["reach_s"] = ok, "lp", best
            if ok is not True and projection_unreachable(A, B, x0, xf, umin, umax):
                out["reachable"], out["reach_how"] = False, "projection"
            out["reach_horizon"] = horizon
    return out


# ---------------------------------------------------------------------------------------------
# the campaign


def _new_pool(jobs):
    return ProcessPoolExecutor(max_workers=jobs, initializer=_worker_init)


def _worker_init():
    os.environ["OPENBLAS_NUM_THREADS"] = "1"
    try:
        from threadpoolctl import threadpool_limits

        threadpool_limits(1)
    except ImportError:
        pass
    warnings.simplefilter("ignore")


def _kill_pool(pool):
    for proc in list(getattr(pool, "_processes", {}).values()):  # our own workers, by pid
        proc.kill()
    pool.shutdown(wait=False, cancel_futures=True)


def campaign(seeds, jobs, brute, hard_timeout, progress=True):
    records = []
    todo = list(seeds)[::-1]
    pool = _new_pool(jobs)
    running = {}
    started = time.perf_counter()
    while todo or running:
        while todo and len(running) < jobs:
            seed = todo.pop()
            running[pool.submit(run_one, seed, brute)] = (seed, time.perf_counter())
        done, _ = wait(list(running), timeout=1.0, return_when=FIRST_COMPLETED)
        for fut in done:
            seed, _t = running.pop(fut)
            try:
                records.append(fut.result())
            except Exception as exc:  # a worker died
                records.append({**_meta(seed), "outcome": "exception",
                                "exc_type": type(exc).__name__, "message": str(exc)})
        now = time.perf_counter()
        stuck = [f for f, (_s, t) in running.items() if now - t > hard_timeout]
        if stuck:
            for f in stuck:
                seed, _t = running.pop(f)
                records.append({**_meta(seed), "outcome": "hang",
                                "message": f"no answer from the worker in {hard_timeout:g} s"})
            # the other in-flight problems are resubmitted to a fresh pool
            todo.extend(s for s, _t in running.values())
            running.clear()
            _kill_pool(pool)
            pool = _new_pool(jobs)
        if progress and done and len(records) % 100 == 0:
            rate = len(records) / (now - started)
            print(f"  {len(records)} problems, {rate:.2f}/s", file=sys.stderr, flush=True)
    pool.shutdown()
    return records, time.perf_counter() - started


def _meta(seed):
    p = generate(seed)
    return {k: p[k] for k in ("seed", "cls", "n", "bounds", "target", "scale")}


#: Checks that say a certified control is not the fastest: they contradict a "global"
#: certificate only (a "local" one proves the necessary conditions and claims no more).
_TIMING = ("construction", "construction-marginal", "lp", "brute")


def false_certificate(r):
    """Certified, and an independent check contradicts what the certificate claims."""
    if r["outcome"] != "certified" or not r.get("problems"):
        return False
    if r.get("scope") == "local":
        return any(k not in _TIMING for k in r.get("kinds", []))
    return True


def claims_unreachable(r):
    """The solver's message says the target is unreachable (a proof or a scalar bound)."""
    return r["outcome"] == "failed" and r.get("message", "").startswith(
        "the target is unreachable")


def false_unreachable(r):
    """The solver says the target is unreachable, and the fuzz shows it reachable (built
    from an admissible control, by theory, or by an LP whose control was propagated and hit
    it): as bad as a false certificate."""
    return claims_unreachable(r) and r.get("reachable") is True


def local_not_fastest(r):
    """Certified "local" (necessary conditions only), and a faster control exists."""
    return (r["outcome"] == "certified" and r.get("scope") == "local"
            and bool(r.get("problems")) and not false_certificate(r))


def summarise(records, wall, jobs):
    lines = []
    rows = defaultdict(list)
    for r in records:
        rows[(r["n"], r["cls"])].append(r)
        rows[("all", r["cls"])].append(r)
        rows[(r["n"], "all")].append(r)
        rows[("all", "all")].append(r)
    head = (f"{'n':>3} {'class':<20} {'total':>6} {'rej':>5} {'cert':>5} {'fail-R':>6} "
            f"{'fail-U':>6} {'fail-?':>6} {'exc':>4} {'hang':>4} {'FALSE':>5} "
            f"{'cert% R':>8} {'mean s':>7} {'max s':>7}")

    def row(key, rs):
        c = Counter(r["outcome"] for r in rs)
        failed = [r for r in rs if r["outcome"] == "failed"]
        fr = sum(r.get("reachable") is True for r in failed)
        fu = sum(r.get("reachable") is False for r in failed)
        fq = len(failed) - fr - fu
        false = sum(false_certificate(r) for r in rs)
        reach = [r for r in rs if r["outcome"] != "rejected" and r.get("reachable") is not False]
        good = sum(r["outcome"] == "certified" and not false_certificate(r) for r in reach)
        rate = f"{100 * good / len(reach):.1f}" if reach else "-"
        times = [r["solve_time"] for r in rs if "solve_time" in r]
        mean = f"{np.mean(times):.3f}" if times else "-"
        mx = f"{np.max(times):.2f}" if times else "-"
        return (f"{key[0]!s:>3} {key[1]:<20} {len(rs):>6} {c['rejected']:>5} "
                f"{c['certified']:>5} {fr:>6} {fu:>6} {fq:>6} {c['exception']:>4} "
                f"{c['hang']:>4} {false:>5} {rate:>8} {mean:>7} {mx:>7}")

    lines.append("fail-R/U/?: failed with a message on a reachable / LP-unreachable / undecided "
                 "target; cert% R: certified and passing every check, among the "
                 "non-rejected problems not shown unreachable; mean/max s: solve wall time")
    lines.append(head)
    order = sorted(rows, key=lambda k: (k[0] == "all", str(k[0]).zfill(3), k[1] == "all", k[1]))
    for key in order:
        lines.append(row(key, rows[key]))
    lines.append(_growth_table(records))
    lines.append(f"\nwall {wall:.1f} s for {len(records)} problems at --jobs {jobs}: "
                 f"{len(records) / wall:.2f} problems/s")
    # details
    rejected = Counter(_rejection_kind(r["message"]) for r in records
                       if r["outcome"] == "rejected")
    lines.append("\nrejected at construction (InputError): " +
                 "; ".join(f"{v}× {k}" for k, v in rejected.most_common()))
    rej_cls = Counter(r["cls"] for r in records if r["outcome"] == "rejected")
    lines.append("  by class: " + ", ".join(f"{k} {v}" for k, v in rej_cls.most_common()))
    budgeted = [r for r in records if r.get("stopped_by_budget")]
    slowest = max((r.get("solve_time", 0.0) for r in records if r["outcome"] != "hang"),
                  default=0.0)
    lines.append(f"\nstopped by their {SOLVE_BUDGET:g} s budget, with a message: "
                 f"{len(budgeted)} (seeds {' '.join(str(r['seed']) for r in budgeted)}); the "
                 f"longest solve that returned took {slowest:.2f} s")
    for title, pick in (("FALSE CERTIFICATES", false_certificate),
                        ("FALSE UNREACHABLE CLAIMS", false_unreachable),
                        ("EXCEPTIONS", lambda r: r["outcome"] == "exception"),
                        ("HANGS", lambda r: r["outcome"] == "hang"),
                        ("CHECK ERRORS/TIMEOUTS",
                         lambda r: "check_error" in r or r.get("check_timeout"))):
        sel = [r for r in records if pick(r)]
        lines.append(f"\n{title}: {len(sel)}")
        for r in sel[:60]:
            what = "; ".join(r.get("problems", [])) if title.startswith("FALSE") else \
                f"{r.get('exc_type', '')} {r.get('message', '')}"[:300]
            if title.startswith("CHECK"):
                what = r.get("check_error", "timeout")
            lines.append(f"  seed {r['seed']} n={r['n']} {r['cls']} {r['bounds']} "
                         f"{r['target']} {r['scale']}: {what}")
        lines.append("    all seeds: " + " ".join(str(r["seed"]) for r in sel))
        if title.startswith("FALSE"):
            kinds = Counter((" + ".join(r["kinds"]), r["scale"],
                             "nested" if r.get("nested") else "not nested") for r in sel)
            for k, v in kinds.most_common():
                lines.append(f"    {v}× failed checks: {k[0]}; scale {k[1]}; {k[2]}")
        if title == "EXCEPTIONS":
            kinds = Counter(f"{r.get('exc_type')}: {r.get('message', '')[:70]}" for r in sel)
            for k, v in kinds.most_common():
                lines.append(f"    {v}× {k}")
    failed = [r for r in records if r["outcome"] == "failed"]
    lines.append(f"\nFAILED (with a message): {len(failed)}")
    for reach in (True, False, None):
        sel = [r for r in failed if r.get("reachable") is reach]
        msgs = Counter(_message_kind(r["message"]) for r in sel)
        lines.append(f"  reachable={reach}: {len(sel)}; messages: " +
                     "; ".join(f"{v}× {k}" for k, v in msgs.most_common(8)))
        lines.append("    seeds: " + " ".join(str(r["seed"]) for r in sel))
    unreach = [r for r in records if r.get("reachable") is False]
    says = sum("unreach" in r.get("message", "").lower() for r in unreach)
    horizon = sum("no horizon that reaches" in r.get("message", "") for r in unreach)
    lines.append(f"\nLP-unreachable targets: {len(unreach)} (outcomes "
                 f"{dict(Counter(r['outcome'] for r in unreach))}); messages saying "
                 f"'unreachable': {says}; mentioning the LP start's 'no horizon that reaches "
                 f"the target' among the starts tried: {horizon}")
    for outcome in ("failed", "exception", "hang", "certified"):
        kinds = Counter(_message_kind(r.get("message", "")) for r in unreach
                        if r["outcome"] == outcome)
        if kinds:
            lines.append(f"  {outcome}: " + "; ".join(f"{v}× {k}" for k, v in
                                                      kinds.most_common(6)))
    claims = [r for r in records if claims_unreachable(r)]
    evidence = Counter(r.get("reach_how") if r.get("reachable") is False
                       else "undecided" if r.get("reachable") is None else "REACHABLE"
                       for r in claims)
    lines.append(f"the solver says 'the target is unreachable' for {len(claims)} targets: "
                 f"{dict(evidence)} "
                 "by the fuzz's own evidence (lp: no horizon of its scan reaches; projection: "
                 "the damped or unstable modes alone cannot be steered, nested sets)")
    reach_fail = [r for r in failed if r.get("reachable") is True]
    lines.append(f"reachable targets whose failure message includes the LP start's 'no horizon "
                 f"that reaches the target': "
                 f"{sum('no horizon that reaches' in r['message'] for r in reach_fail)} of "
                 f"{len(reach_fail)}")
    gaps = [(r["lp_time"] - r["final_time"]) / r["final_time"] for r in records
            if r.get("lp_time") is not None and r["outcome"] == "certified"
            and not false_certificate(r)]
    if gaps:
        q = np.quantile(gaps, [0, 0.05, 0.5, 0.95, 1])
        lines.append(f"\nLP minimum time vs tf, (T_lp - tf)/tf over {len(gaps)} certified "
                     "without a failed check: "
                     f"min {q[0]:.2e} 5% {q[1]:.2e} median {q[2]:.2e} 95% {q[3]:.2e} "
                     f"max {q[4]:.2e}; LP not reached within 2·tf: "
                     f"{sum(r.get('lp_time') is None and 'lp_s995' in r for r in records)}")
    s995 = [r["lp_s995"] for r in records if "lp_s995" in r]
    if s995:
        q = np.quantile(s995, [0, 0.01, 0.5])
        lines.append(f"LP residual at 0.995·tf (>0: not reachable faster): min {q[0]:.2e} "
                     f"1% {q[1]:.2e} median {q[2]:.2e}")
    res = [r["resim_rel"] for r in records if "resim_rel" in r]
    if res:
        q = np.quantile(res, [0.5, 0.99, 1])
        lines.append(f"re-simulated miss / ‖xf - x0‖: median {q[0]:.1e} 99% {q[1]:.1e} "
                     f"max {q[2]:.1e}")
    bf = [(r["brute_time"] - r["final_time"]) / r["final_time"] for r in records
          if "brute_time" in r and r["outcome"] == "certified"]
    if bf:
        lines.append(f"brute force (n <= 3) on {len(bf)} certified: best found vs tf, "
                     f"min {min(bf):.2e} median {np.median(bf):.2e}")
    return "\n".join(lines)


def upgrade(r):
    """Fill the fields an older record lacks (kinds, nested, theory-decided reachability)."""
    if r["outcome"] == "rejected" or "check_time" not in r:
        return r
    p = generate(r["seed"])
    A, B, x0 = np.array(p["A"]), np.array(p["B"]), np.array(p["x0"])
    r.setdefault("nested", nested(A, B, x0, p["umin"], p["umax"]))
    if "kinds" not in r:
        tags = (("re-simulation", "resim"), ("the LP reaches", "lp"), ("brute force", "brute"),
                ("levels not", "sanity"), ("switch times not", "sanity"), ("costate0", "sanity"))
        r["kinds"] = [k for text in r.get("problems", []) for key, k in tags if key in text]
    ct = p["construct_time"]
    if ct is not None and any("exceeds the time" in t for t in r.get("problems", [])):
        r["construct_excess"] = r["final_time"] / ct - 1
        r["kinds"] = [k for k in r["kinds"] if not k.startswith("construction")]
        r["kinds"].append("construction" if r["construct_excess"] > 1e-4
                          else "construction-marginal")
    if r.get("reach_how") == "lp" and r.get("reachable") is False and \
            np.all(np.abs(np.linalg.eigvals(A).real) <= 1e-7 * max(1.0, np.abs(A).max())) \
            and p["umin"] < 0 < p["umax"]:
        r["reachable"], r["reach_how"] = True, "theory"
    return r


def _rejection_kind(message):
    if "not controllable" in message:
        return "(A, B) not controllable (PBH margin < 1e-9)"
    if "equals `x0`" in message:
        return "xf equals x0"
    return message[:80]


def _message_kind(message):
    """The message with its numbers blanked, cut at its first clause (for counting)."""
    m = message.split(" (tried")[0]
    m = re.sub(r"arc \d+", "arc #", m)
    m = re.sub(r"[-+]?\d+(\.\d+)?(e[-+]?\d+)?", "#", m)
    return m.split(":")[0][:90]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--count", type=int, default=500)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--out", help="write the raw records as JSON")
    ap.add_argument("--only", type=int, help="run one problem by its seed and print it")
    ap.add_argument("--report", nargs="+", help="print the tables from saved --out files")
    ap.add_argument("--no-brute", action="store_true", help="skip the brute force (c)")
    ap.add_argument("--hard-timeout", type=float, default=SOLVE_BUDGET + CHECK_BUDGET + 30)
    args = ap.parse_args(argv)
    if args.only is not None:
        p = generate(args.only)
        print(reproducer(p))
        print(json.dumps(run_one(args.only, not args.no_brute), indent=1, default=str))
        return
    if args.report:
        records, wall, jobs = [], 0.0, 0
        for path in args.report:
            with open(path) as fh:
                data = json.load(fh)
            records += [upgrade(r) for r in data["records"]]
            wall, jobs = wall + data["wall"], data["jobs"]
        records.sort(key=lambda r: r["seed"])
        print(summarise(records, wall, jobs))
        return
    seeds = range(args.seed, args.seed + args.count)
    records, wall = campaign(seeds, args.jobs, not args.no_brute, args.hard_timeout)
    records.sort(key=lambda r: r["seed"])
    text = summarise(records, wall, args.jobs)
    print(text)
    if args.out:
        repro = {r["seed"]: reproducer(generate(r["seed"])) for r in records
                 if false_certificate(r) or r["outcome"] in ("exception", "hang")}
        with open(args.out, "w") as fh:
            json.dump({"records": records, "wall": wall, "jobs": args.jobs,
                       "reproducers": repro}, fh, default=str)


if __name__ == "__main__":
    main()
