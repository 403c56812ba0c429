"""Robust time-optimal designs by sensitivity augmentation (the paper's Section 2).

For parameters ``p`` the sensitivities ``D^α x = ∂^{|α|} x / ∂p^α`` obey, by Leibniz's rule,
``(D^α x)' = Σ_{β <= α} C(α, β) (D^{α-β} A)(D^β x) + (D^α B) u``.  Appending them to the state
and requiring ``D^α x(tf) = D^α xf`` makes the final state insensitive to ``p`` to order ``K``.

Some of these conditions follow from others (the momentum of two masses does not depend on the
spring, so ``m1 x1s + m2 x2s ≡ 0``).  The trajectory of the augmented system from rest stays in
its controllable (Krylov) subspace, so only the conditions inside that subspace are
independent: the problem is restricted to it, which keeps unknowns and conditions in balance
and gives a controllable problem that can be certified as it is.
"""

from __future__ import annotations

from collections.abc import Sequence
from math import comb, prod

import numpy as np

from ..core.contracts import DifferentiableModel, Problem
from ..core.errors import InputError
from ..core.records import Outputs, RobustRecord
from ..linear.model import multi_indices
from ..linear.problem import TimeOptimalProblem
from ..nonlinear.dynamics import SymbolicDynamics
from ..nonlinear.problem import NonlinearProblem

__all__ = ["controllable_subspace", "robustify"]

#: Arnoldi stops when the new Krylov direction is below this fraction of ‖Ã‖ times the
#: previous one: such a direction is rounding noise of an exactly dependent condition (exact
#: redundancies leave ~1e-16; genuine, weakly excited directions of our models are > 1e-6).
KRYLOV_TOL = 1e-10


def controllable_subspace(A: np.ndarray, B: np.ndarray, tol: float = KRYLOV_TOL) -> np.ndarray:
    """Orthonormal basis of the controllable subspace ``span{B, AB, A²B, …}``.

    Built by Arnoldi with re-orthogonalisation, which avoids the loss of digits of the explicit
    Krylov matrix when ``A`` has fast modes.

    Parameters
    ----------
    A : ndarray, shape (n, n)
    B : ndarray, shape (n,)
    tol : float
        Relative size below which a new direction counts as dependent (see ``KRYLOV_TOL``).

    Returns
    -------
    ndarray, shape (n, r)
    """
    n = A.shape[0]
    if B.ndim == 2:
        return _block_krylov(A, B, tol)
    norm_b = np.linalg.norm(B)
    if norm_b == 0:
        return np.zeros((n, 0))
    scale = max(float(np.linalg.norm(A, 2)), 1e-300)
    basis = [B / norm_b]
    while len(basis) < n:
        w = A @ basis[-1]
        size = float(np.linalg.norm(w))
        for _ in range(2):  # twice is enough (Kahan–Parlett)
            for v in basis:
                w = w - (v @ w) * v
        remaining = np.linalg.norm(w)
        if remaining <= tol * max(scale, size):
            break
        basis.append(w / remaining)
    return np.column_stack(basis)


def _block_krylov(A: np.ndarray, B: np.ndarray, tol: float) -> np.ndarray:
    """``span{B, AB, A²B, …}`` for several inputs: block Arnoldi, one new block per power."""
    n = A.shape[0]
    scale_b = max(float(np.linalg.norm(B, 2)), 1e-300)
    scale = max(float(np.linalg.norm(A, 2)), 1e-300)
    basis: list[np.ndarray] = []
    frontier = [B[:, j] for j in range(B.shape[1])]
    first = True
    while frontier and len(basis) < n:
        fresh = []
        for w in frontier:
            size = float(np.linalg.norm(w))
            for _ in range(2):  # twice is enough (Kahan–Parlett)
                for v in basis:
                    w = w - (v @ w) * v
            remaining = float(np.linalg.norm(w))
            if remaining <= tol * (scale_b if first else max(scale, size)) or len(basis) == n:
                continue
            basis.append(w / remaining)
            fresh.append(basis[-1])
        frontier = [A @ v for v in fresh]
        first = False
    return np.column_stack(basis) if basis else np.zeros((n, 0))


def _sensitivity_label(state: str, names: Sequence[str], alpha: tuple[int, ...]) -> str:
    order = sum(alpha)
    if order == 0:
        return state
    parts = "".join(f"∂{name}" + (f"^{count}" if count > 1 else "")
                    for name, count in zip(names, alpha, strict=True) if count)
    prefix = "∂" if order == 1 else f"∂^{order}"
    return f"{prefix}{state}/{parts}"


def robustify(problem: TimeOptimalProblem, parameters: Sequence[str] | str,
              order: int = 1) -> TimeOptimalProblem:
    """The time-optimal problem whose final state is insensitive to ``parameters``.

    Parameters
    ----------
    problem : TimeOptimalProblem
        A problem built from a parametrised model (``model.problem(...)``), so that exact
        derivatives of ``A`` and ``B`` are available.
    parameters : str or sequence of str
        Parameter names, e.g. ``"k"`` or ``["k", "m2"]``.
    order : int, default 1
        Highest derivative order made to vanish at ``tf``.

    Returns
    -------
    TimeOptimalProblem
        A controllable problem in the coordinates of the augmented system's controllable
        subspace; its outputs are the original states and sensitivities, and its ``robust``
        attribute records what was done (``explanation`` says it in words).

    Raises
    ------
    InputError
        For an unknown parameter, one the dynamics do not depend on, ``order < 1``, a problem
        without a model, or a start that is not at rest.

    References
    ----------
    The paper, Section 2 (Eqs. 17–23); Q. Liu and B. Wie, J. Guid. Control Dyn. 15(3), 1992;
    T. Singh and S. R. Vadali, J. Guid. Control Dyn. 17(2), 1994.
    """
    if isinstance(parameters, str):
        parameters = [p.strip() for p in parameters.split(",") if p.strip()]
    names = list(dict.fromkeys(parameters))
    if not names:
        raise InputError("`parameters` must name at least one parameter to be robust to")
    if isinstance(order, bool) or int(order) != order or order < 1:
        raise InputError(f"`order` must be an integer >= 1, got {order}")
    if problem.cost.kind != "time":
        raise InputError("robust designs are made for the time cost; make the problem robust "
                         "first and then choose the fuel cost")
    if problem.target is not None:
        raise InputError("robust designs need a target point (every component of `xf`): the "
                         "sensitivities of a free final state are not driven to zero")
    order = int(order)
    augmented = problem.n * comb(len(names) + order, order)  # n · #(multi-indices ≤ order)
    if augmented > MAX_AUGMENTED_STATES:
        raise InputError(
            f"`order` = {order} for {', '.join(names)} gives {augmented} augmented states "
            f"(n·C(p+K, K) = {problem.n}·C({len(names)}+{order}, {order})); at most "
            f"{MAX_AUGMENTED_STATES} are built: lower the order or use fewer parameters"
        )
    model = problem.model
    if problem.control_set is not None:
        raise InputError("robust designs are made for controls between bounds, not for a "
                         "finite control set (the sensitivities need a control-affine model)")
    if not problem.is_linear:
        if model is None:
            raise InputError("robust designs need a parametrised model (a NonlinearModel or a "
                             "problem file), not a bare NonlinearProblem")
        _check_robust_names(problem, model, names)
        return _robustify_nonlinear(problem, names, order)
    if not isinstance(model, DifferentiableModel):
        raise InputError(
            "robust designs need a parametrised model (e.g. bangbang.models.get(name).problem()"
            " or a problem file), not bare matrices"
        )
    _check_robust_names(problem, model, names)

    n = problem.n
    # a modal problem's size is part of the model's answer (the hub's modes)
    modal_size = {} if problem.modal is None else {"modes": problem.modal.modes,
                                             "assumed_modes": problem.modal.assumed_modes}
    derivatives = model.derivatives(problem.parameters, names, order, **modal_size)
    indices = multi_indices(len(names), order)
    position = {alpha: k for k, alpha in enumerate(indices)}
    size = n * len(indices)
    A_aug = np.zeros((size, size))
    B_aug = np.zeros(size) if problem.inputs == 1 else np.zeros((size, problem.inputs))
    z0 = np.zeros(size)
    zf = np.zeros(size)
    for alpha in indices:
        row = slice(n * position[alpha], n * (position[alpha] + 1))
        _, dB, dx0, dxf = derivatives[alpha]
        B_aug[row] = dB
        z0[row], zf[row] = dx0, dxf
        for beta in indices:
            if all(b <= a for a, b in zip(alpha, beta, strict=True)):
                gap = tuple(a - b for a, b in zip(alpha, beta, strict=True))
                weight = prod(comb(a, b) for a, b in zip(alpha, beta, strict=True))
                column = slice(n * position[beta], n * (position[beta] + 1))
                A_aug[row, column] += weight * derivatives[gap][0]

    scale = max(1.0, float(np.linalg.norm(A_aug, 2)) * max(1.0, float(np.linalg.norm(z0))))
    if np.linalg.norm(A_aug @ z0) > 1e-12 * scale:
        raise InputError(
            "robust designs need a start at rest (A x0 = 0 and its parameter derivatives): "
            "the sensitivities of a moving start change with tf"
        )
    basis = controllable_subspace(A_aug, B_aug)
    rank = basis.shape[1]
    if rank > MAX_ROBUST_STATES:
        raise InputError(
            f"`order` = {order} for {', '.join(names)} gives a robust problem of {rank} "
            f"independent states; at most {MAX_ROBUST_STATES} are solved (the solve time "
            "grows quickly with them): lower the order or use fewer parameters"
        )
    xi_f, unattainable = _target_in_subspace(basis, zf - z0, n, names)
    A_red = basis.T @ A_aug @ basis
    B_red = basis.T @ B_aug
    labels = [_sensitivity_label(state, names, alpha)
              for alpha in indices for state in problem.state_names]
    return TimeOptimalProblem(
        A_red, B_red, np.zeros(rank), xi_f, problem.umax, problem.umin, name=problem.name,
        state_names=[f"ξ{i + 1}" for i in range(rank)], parameters=problem.parameters,
        model=model, outputs=Outputs(basis, z0, tuple(labels), physical=n),
        robust=_record(names, order, n, size, rank, labels, unattainable), nominal=problem,
    )


#: Most states of the augmented system ``n·C(p+K, K)`` (state and all sensitivities up to
#: order K in p parameters) that are built: beyond, forming it alone takes long.
MAX_AUGMENTED_STATES = 200
#: Most independent states of a robust problem (its controllable dimension) that are solved:
#: two-mass-spring robust to k at order 14 has 30 and takes about 15 s; the time grows
#: quickly with the dimension (order 50: beyond ten minutes).
MAX_ROBUST_STATES = 30

#: Singular values of condition blocks below this are zero: the rows are those of an
#: orthonormal basis (entries of order one), so this is an absolute rounding threshold.
_RANK_TOL = 1e-10


def _null_space(M: np.ndarray) -> np.ndarray:
    if M.shape[0] == 0:
        return np.eye(M.shape[1])
    _, sigma, vt = np.linalg.svd(M)
    return vt[int(np.sum(sigma > _RANK_TOL)):].T


def _least_squares(M: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """Minimum-norm least squares with the absolute cutoff ``_RANK_TOL``."""
    u, sigma, vt = np.linalg.svd(M, full_matrices=False)
    keep = sigma > _RANK_TOL
    return vt[keep].T @ ((u[:, keep].T @ rhs) / sigma[keep])


def _target_in_subspace(basis, offset, n, names):
    """Target coordinates ``ξf`` in the reachable subspace, with ``basis @ ξf ≈ offset``.

    The nominal conditions (rows ``0 … n-1``) are met exactly.  The sensitivity conditions
    follow in groups of ``n`` rows — by derivative order, then parameter order — each imposed
    exactly where it is compatible with the groups before it; of a group that no control can
    meet (e.g. a rigid-body displacement that depends on a mass), only the one combination
    in conflict is relaxed, to its least-squares value.  Returns ``ξf`` and the sensitivities
    that remain non-zero ``{row: value}``.
    """
    scale = max(1.0, float(np.linalg.norm(offset)))
    nominal = basis[:n]
    xi = _least_squares(nominal, offset[:n])
    if np.linalg.norm(nominal @ xi - offset[:n]) > 1e-9 * scale:
        raise InputError("the nominal target is not reachable from the start")
    free = _null_space(nominal)  # directions of ξ the conditions so far leave open
    for start in range(n, basis.shape[0], n):
        rows, target = basis[start:start + n], offset[start:start + n]
        if free.shape[1] == 0:
            break
        R, rhs = rows @ free, target - rows @ xi
        step = _least_squares(R, rhs)
        conflict = R @ step - rhs
        if np.linalg.norm(conflict) > 1e-9 * scale:
            # keep every combination of this group orthogonal to the conflict exactly
            keep = _null_space(conflict[None, :] / np.linalg.norm(conflict))
            R, rhs = keep.T @ R, keep.T @ rhs
            step = _least_squares(R, rhs)
        xi = xi + free @ step
        free = free @ _null_space(R)
    if free.shape[1]:
        raise InputError(
            f"the robustness conditions for {', '.join(names)} leave the final state "
            "undetermined; this case is not supported"
        )
    leftover = basis[n:] @ xi - offset[n:]
    unattainable = {n + i: float(v) for i, v in enumerate(leftover) if abs(v) > 1e-9 * scale}
    return xi, unattainable


#: Random controls used to find the linear invariants of a nonlinear augmented system, and the
#: relative singular value below which a direction of ∂z(tf)/∂t counts as never reached.
_PROBE_CONTROLS = 3
_INVARIANT_TOL = 1e-8


def _robustify_nonlinear(problem: Problem, names: list[str], order: int):
    """First-order sensitivities of a nonlinear model, reduced to the directions it reaches.

    The augmented model ``z = [x; s_p …]`` with ``s_p' = (∂f/∂x) s_p + ∂f/∂p`` is built
    symbolically.  A linear relation ``wᵀz ≡ wᵀz0`` that holds for every control (the momentum
    of two masses does not depend on a spring) shows as a common left null vector of
    ``∂z(tf)/∂(t_1 … t_M)`` for a few random bang-bang controls with many switches: the
    reachable directions are probed numerically along those trajectories (unlike the linear
    case, a rank test at rest would miss the cubic spring, whose sensitivity vanishes there).
    The trajectories then stay in ``z0 + span V`` and the model is restricted to it exactly.
    """
    import sympy


    if order != 1:
        raise InputError("robust designs of nonlinear models support `order` = 1 only")
    model = problem.model
    n = problem.n
    values = problem.parameters
    subs = {model.p_symbols[k]: v for k, v in values.items()}
    x = model.x_symbols
    f = sympy.Matrix(model.rhs)
    jac = f.jacobian(x)
    symbols, rhs = list(x), list(model.rhs)
    for name in names:
        s = [sympy.Symbol(f"d{state}_d{name}", real=True) for state in model.state_names]
        symbols += s
        rhs += list(jac * sympy.Matrix(s) + sympy.diff(f, model.p_symbols[name]))
    dyn = SymbolicDynamics.from_expressions(symbols, model.u_symbol,
                                            [sympy.sympify(e).subs(subs) for e in rhs])
    size = len(symbols)
    z0 = np.concatenate([problem.x0, np.zeros(size - n)])
    zf = np.concatenate([problem.xf, np.zeros(size - n)])

    rng = np.random.default_rng(0)
    columns = []
    horizon = max(1.0, float(np.linalg.norm(problem.xf - problem.x0)))
    for _ in range(_PROBE_CONTROLS):
        switches = 3 * size
        times = np.sort(rng.uniform(0, 2 * horizon, switches))
        if problem.inputs == 1:
            levels = np.where(np.arange(switches + 1) % 2 == 0, problem.umax, problem.umin)
        else:  # every input flips at random boundaries
            high = rng.integers(0, 2, (switches + 1, problem.inputs)).astype(bool)
            levels = np.where(high, problem.umax, problem.umin)
        _, J = dyn.endpoint(z0, levels, np.concatenate([[0.0], times, [2 * horizon + 0.1]]))
        columns.append(J / np.linalg.norm(J))
    u, sigma, _ = np.linalg.svd(np.hstack(columns), full_matrices=True)
    rank = int(np.sum(sigma > _INVARIANT_TOL * sigma[0]))
    basis = u[:, :rank]
    xi_f, unattainable = _target_in_subspace(basis, zf - z0, n, names)
    labels = [str(v) for v in x] + [
        f"∂{state}/∂{name}" for name in names for state in model.state_names]
    substituted = [sympy.sympify(e).subs(subs) for e in rhs]
    restricted = (_restricted(symbols, model.u_symbol, substituted, basis, z0)
                  if problem.inputs == 1 else dyn.restricted(basis, z0))  # fast path: one input
    return NonlinearProblem(
        restricted, np.zeros(rank), xi_f, problem.umax, problem.umin,
        name=model.name, state_names=[f"ξ{i + 1}" for i in range(rank)], parameters=values,
        model=model, outputs=Outputs(basis, z0, tuple(labels), physical=n),
        robust=_record(names, 1, n, size, rank, labels, unattainable,
                       how=", found numerically along random trajectories"),
        nominal=problem)


def _restricted(symbols, u, rhs, basis: np.ndarray, offset: np.ndarray) -> SymbolicDynamics:
    """The augmented system on its invariant affine subspace ``z = offset + basis @ ξ``.

    The same system as ``SymbolicDynamics.restricted`` (``ξ' = Vᵀ f(offset + V ξ, u)``,
    ``∂ξ'/∂ξ = Vᵀ (∂f/∂z) V``, ``b_ξ = Vᵀ b``, ``[a, b]_ξ = Vᵀ [a, b]``), with a fast path
    for one state at a time: a single matrix product instead of broadcasting each
    component.  The arcs evaluate the field thousands of times per solve, and the robust
    designs with several parameters (the hard spring robust to ``k1`` and ``k2``) are about
    three times faster for it.
    """
    import sympy

    V = np.asarray(basis, dtype=float)
    z0 = np.asarray(offset, dtype=float)
    exprs = [sympy.sympify(e) for e in rhs]
    drift = [e.subs(u, 0) for e in exprs]
    inputs = [sympy.diff(e, u) for e in exprs]
    jac = sympy.Matrix(exprs).jacobian(symbols)
    bracket = (sympy.Matrix(inputs).jacobian(symbols) * sympy.Matrix(drift)
               - sympy.Matrix(drift).jacobian(symbols) * sympy.Matrix(inputs))
    f_z = sympy.lambdify([symbols, u], exprs, modules="numpy", cse=True)
    fj_z = sympy.lambdify([symbols, u], [exprs, jac.tolist()], modules="numpy", cse=True)
    b_z = sympy.lambdify([symbols], inputs, modules="numpy", cse=True)
    bracket_z = sympy.lambdify([symbols], list(bracket), modules="numpy", cse=True)

    def lift(xi):
        stacked = np.asarray(xi, dtype=float)
        if stacked.ndim == 1:
            return list(V @ stacked + z0)
        return list(np.tensordot(V, stacked, axes=1) + z0.reshape((-1,) + (1,) * (
            stacked.ndim - 1)))

    def project(values):
        shape = np.shape(values[0])
        if not shape and all(np.ndim(v) == 0 for v in values):
            return list(V.T @ np.array(values, dtype=float))
        shape = np.broadcast_shapes(*(np.shape(v) for v in values))
        stacked = np.stack([np.broadcast_to(np.asarray(v, dtype=float), shape) for v in values])
        return list(np.tensordot(V.T, stacked, axes=1))

    def f(xi, level):
        return project(f_z(lift(xi), level))

    def fj(xi, level):
        values, J = fj_z(lift(xi), level)
        return project(values), (V.T @ np.asarray(J, dtype=float) @ V).tolist()

    return SymbolicDynamics(V.shape[1], f, fj, lambda xi: project(b_z(lift(xi))),
                            lambda xi: project(bracket_z(lift(xi))),
                            symbolic=(list(symbols), u, exprs, jac), restriction=(V, z0))


def _record(names, order, n, size, rank, labels, unattainable, how: str = "") -> RobustRecord:
    """What robustify did, with the sentence that explains it (the JSON's ``robust``)."""
    added, redundant = rank - n, size - rank
    order_text = "" if order == 1 else f" to order {order}"
    explanation = (
        f"robust to {', '.join(names)}{order_text}: {added} independent conditions added"
        f" ({redundant} of the {size - n} sensitivity conditions are implied by others{how}), "
        f"{n - 1} → {rank - 1} switches"
    )
    if unattainable:
        worst = max(unattainable, key=lambda k: abs(unattainable[k]))
        explanation += (
            "; no control can make every sensitivity vanish (e.g. a rigid-body displacement "
            "that depends on the parameter): the rest are kept at their least values, largest "
            f"{labels[worst]}(tf) = {unattainable[worst]:.4g}"
        )
    return RobustRecord(
        parameters=tuple(names), order=order, conditions=size - n,
        independent_conditions=added, redundant_conditions=redundant,
        nominal_switches=n - 1, switches=rank - 1, explanation=explanation,
        unattainable={labels[k]: v for k, v in unattainable.items()},
    )


def _check_robust_names(problem: Problem, model, names: list[str]) -> None:
    """Every name is a parameter of the model that its dynamics depend on."""
    for name in names:
        if name not in problem.parameters:
            known = ", ".join(problem.parameters) or "none"
            raise InputError(f"cannot be robust to unknown parameter `{name}` (known: {known})")
        if not model.depends_on(name):
            raise InputError(
                f"the dynamics of {model.name} do not depend on `{name}`: there is nothing to be "
                "robust to (the right-hand side does not contain it)"
            )
