"""Compiled dynamics of nonlinear control-affine systems and the certificate's view of them."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ..core.contracts import SampleGroup
from ..core.errors import IntegrationError

__all__ = ["NonlinearPontryagin", "SymbolicDynamics"]


#: DOP853 tolerances of the arcs: tight enough that the shooting residual (1e-12) and the
#: certificate see integration errors well below their own thresholds.
RTOL, ATOL = 1e-12, 1e-13

#: Most states for which the arcs compile ``J Φ`` as scalar code (see ``_fast_field``).
_COMPILED_PRODUCT = 4

#: Steps an arc may take (``ode``'s default of 500 is too few for the tolerances above).
_MAX_STEPS = 1_000_000


def _dop853(field: Callable, y0: np.ndarray, duration: float) -> np.ndarray:
    """``y(duration)`` by Hairer's DOP853 (``scipy.integrate.ode``), the same method and
    tolerances as ``solve_ivp(method="DOP853")``, whose Python stepping cost 21 µs a field
    evaluation against about 1 µs here: the arcs without dense output, which Newton and the
    second-order check take by the hundred, are three to six times faster.

    Raises
    ------
    IntegrationError
        When the step size collapses (a trajectory that blows up or a non-finite field)
        or the step limit is reached.
    """
    import warnings

    from scipy.integrate import ode

    solver = ode(field).set_integrator("dop853", rtol=RTOL, atol=ATOL, nsteps=_MAX_STEPS)
    solver.set_initial_value(y0, 0.0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # its failure message, raised below
        y = solver.integrate(duration)
    if not solver.successful():
        reason = {-2: "the step limit was reached", -3: "the step size became too small",
                  -4: "the problem is probably stiff"}.get(solver.get_return_code(),
                                                           "the input was inconsistent")
        raise IntegrationError(f"integration of an arc failed at t = {solver.t:.6g} of "
                               f"{duration:.6g}: {reason} (the trajectory probably blows up)")
    return np.array(y, dtype=float)


#: Functions the scalar (``math``) field may contain: each raises where numpy returns NaN
#: or inf (a domain error, an overflow), so the field falls back to numpy's values.
_SCALAR_FUNCTIONS = frozenset({"sin", "cos", "tan", "asin", "acos", "atan", "sinh", "cosh",
                               "tanh", "exp", "log", "Abs"})


def _scalar_safe(symbolic: tuple) -> bool:
    """Whether the field and its Jacobian evaluate on Python floats as numpy evaluates them.

    Python's ``**`` of a negative float to a fractional power is a complex number, where
    numpy gives NaN, and ``abs`` of it is real again: ``Abs(v**1.5)`` silently took a value
    on the scalar path (an independent review's reproducer).  Powers must have integer
    exponents or ``±1/2`` (printed as ``math.sqrt``, which raises on negatives); sympy's
    ``re`` and ``im`` (in Jacobians of such powers), ``sign`` and the like are not in
    ``math`` at all.  Anything else keeps numpy's field."""
    import sympy

    _, _, rhs, jac = symbolic
    half = sympy.Rational(1, 2)
    for expression in [*rhs, *list(jac)]:
        expression = sympy.sympify(expression)
        for power in expression.atoms(sympy.Pow):
            if not (power.exp.is_integer or power.exp in (half, -half)):
                return False
        for function in expression.atoms(sympy.Function):
            if type(function).__name__ not in _SCALAR_FUNCTIONS:
                return False
    return True


class SymbolicDynamics:
    """Compiled vector field, Jacobian, input field and Lie bracket of a :class:`NonlinearModel`.

    With ``m > 1`` inputs (:attr:`inputs`) the control ``u`` is a sequence of ``m`` values,
    ``b(x)`` is ``n × m`` and the bracket function returns, per input ``j``, ``[a, b_j]`` and
    ``[b_k, b_j]`` for every ``k`` (the slope of ``φ_j`` depends on the other inputs' levels).
    """

    is_linear = False

    def __init__(self, n: int, f: Callable, fj: Callable, b: Callable, bracket: Callable,
                 inputs: int = 1, symbolic: tuple | None = None,
                 restriction: tuple | None = None):
        """From compiled functions of list-valued arguments (see :meth:`from_expressions`):
        ``f(x, u)``, ``fj(x, u) -> (f, ∂f/∂x)``, ``b(x)`` and ``[a, b](x)``; ``symbolic``,
        when given, is ``(z, u, rhs, ∂rhs/∂z)`` in sympy terms, from which the arcs compile
        a faster scalar field on first use (see :meth:`_fast_field`), and ``restriction``
        ``(V, z0)`` says that this system's state is ``ξ`` in ``z = z0 + V ξ``."""
        self.n = int(n)
        self.inputs = int(inputs)
        self._f, self._fj, self._b, self._bracket = f, fj, b, bracket
        self._symbolic = symbolic
        self._restriction = restriction
        self._fast: dict[bool, Callable | None] = {}

    @classmethod
    def from_expressions(cls, x, u, expressions) -> SymbolicDynamics:
        """Compile a vector field given as sympy expressions in the symbols ``x`` and ``u``
        (a list of symbols for several inputs)."""
        import sympy

        rhs = [sympy.sympify(e) for e in expressions]
        if isinstance(u, list | tuple) and len(u) > 1:
            return cls._several(x, list(u), rhs)
        if isinstance(u, list | tuple):
            u = u[0]
        drift = [e.subs(u, 0) for e in rhs]
        inputs = [sympy.diff(e, u) for e in rhs]
        jac = sympy.Matrix(rhs).jacobian(x)
        bracket = (sympy.Matrix(inputs).jacobian(x) * sympy.Matrix(drift)
                   - sympy.Matrix(drift).jacobian(x) * sympy.Matrix(inputs))
        return cls(
            len(x),
            sympy.lambdify([x, u], rhs, modules="numpy", cse=True),
            sympy.lambdify([x, u], [rhs, jac.tolist()], modules="numpy", cse=True),
            sympy.lambdify([x], inputs, modules="numpy", cse=True),
            sympy.lambdify([x], list(bracket), modules="numpy", cse=True),
            symbolic=(list(x), u, rhs, jac),
        )

    @classmethod
    def _several(cls, x, controls, rhs) -> SymbolicDynamics:
        import sympy

        zero = dict.fromkeys(controls, 0)
        drift = sympy.Matrix([e.subs(zero) for e in rhs])
        fields = [sympy.Matrix([sympy.diff(e, u) for e in rhs]) for u in controls]
        jac = sympy.Matrix(rhs).jacobian(x)

        def bracket(first, second):  # [first, second] = D second · first − D first · second
            return list(second.jacobian(x) * first - first.jacobian(x) * second)

        brackets = [[bracket(drift, b_j), [bracket(b_k, b_j) for b_k in fields]]
                    for b_j in fields]
        matrix = [[fields[j][i] for j in range(len(controls))] for i in range(len(x))]
        return cls(
            len(x),
            sympy.lambdify([x, controls], rhs, modules="numpy", cse=True),
            sympy.lambdify([x, controls], [rhs, jac.tolist()], modules="numpy", cse=True),
            sympy.lambdify([x], matrix, modules="numpy", cse=True),
            sympy.lambdify([x], brackets, modules="numpy", cse=True),
            inputs=len(controls),
            symbolic=(list(x), controls, rhs, jac),
        )

    def _level(self, u):
        """A control value as the compiled functions take it: a float, or m floats."""
        if self.inputs == 1:
            return float(np.asarray(u, dtype=float).reshape(-1)[0]) if np.ndim(u) else float(u)
        return [float(v) for v in np.broadcast_to(np.asarray(u, dtype=float), (self.inputs,))]

    def switch_slope(self, x, lam, left, right, column: int) -> float:
        """``φ_j'`` at a switch of input ``j`` (several inputs): ``λᵀ([a, b_j] + Σ_k u_k
        [b_k, b_j])``; where other inputs switch at the same time the two sides differ and
        the one nearer zero is returned (a conservative slope)."""
        drift_part, pairs = self._bracket(list(x))[column]
        base = np.asarray(drift_part, dtype=float)
        pairs = np.array([np.asarray(p, dtype=float) for p in pairs])  # (m, n)
        sides = [lam @ (base + np.asarray(u, dtype=float) @ pairs) for u in (left, right)]
        if sides[0] * sides[1] <= 0:
            return 0.0
        return float(min(sides, key=abs))

    def blended(self, x0, weight: float) -> SymbolicDynamics:
        """``(1 − w) f(x, u) + w (f(x0, 0) + A (x − x0) + B u)``: a homotopy from the
        linearisation at ``x0`` (``w = 1``) to the true field (``w = 0``)."""
        if self.inputs > 1:
            raise NotImplementedError("the linearisation homotopy is for one input")
        x0 = np.asarray(x0, dtype=float)
        A, B = self.jacobian(x0, 0.0), self.input_field(x0)
        f0 = self.rhs(x0, 0.0)
        base, w = self, float(weight)

        def stack(values, tail):
            return np.stack([np.broadcast_to(np.asarray(v, dtype=float), tail) for v in values])

        def f(x, u):  # x: n numbers, or n arrays of one shape (vectorised sampling)
            X = np.asarray(x, dtype=float)
            tail, ones = X.shape[1:], (1,) * (X.ndim - 1)
            linear = (f0.reshape(-1, *ones) + np.tensordot(A, X - x0.reshape(-1, *ones), 1)
                      + B.reshape(-1, *ones) * u)
            return list((1 - w) * stack(base._f(x, u), tail) + w * linear)

        def fj(x, u):
            _, jac = base._fj(x, u)
            return f(x, u), ((1 - w) * np.asarray(jac, dtype=float) + w * A).tolist()

        def b(x):
            X = np.asarray(x, dtype=float)
            tail, ones = X.shape[1:], (1,) * (X.ndim - 1)
            return list((1 - w) * stack(base._b(x), tail) + w * B.reshape(-1, *ones))

        # the bracket is used by the certificate only, at w = 0
        return SymbolicDynamics(self.n, f, fj, b, base._bracket)

    def restricted(self, basis: np.ndarray, offset: np.ndarray) -> SymbolicDynamics:
        """The same system on the invariant affine subspace ``z = offset + basis @ ξ``.

        Valid when every trajectory stays in that subspace (the vector fields are tangent to
        it): then ``ξ' = Vᵀ f(z, u)``, ``∂ξ'/∂ξ = Vᵀ (∂f/∂z) V``, ``b_ξ = Vᵀ b`` and
        ``[a, b]_ξ = Vᵀ [a, b]``, all numerically, with no symbolic substitution.
        """
        V = np.asarray(basis, dtype=float)
        z0 = np.asarray(offset, dtype=float)
        base = self

        def lift(xi):
            stacked = np.asarray(xi, dtype=float)
            return list(np.tensordot(V, stacked, axes=1) + z0.reshape((-1,) + (1,) * (
                stacked.ndim - 1)))

        def project(values):
            stacked = np.stack([np.broadcast_to(np.asarray(v, dtype=float),
                                                np.shape(values[0]) if np.ndim(values[0])
                                                else ()) for v in values])
            return list(np.tensordot(V.T, stacked, axes=1))

        def f(xi, u):
            return project(base._f(lift(xi), u))

        def fj(xi, u):
            rhs, jac = base._fj(lift(xi), u)
            return project(rhs), (V.T @ np.asarray(jac, dtype=float) @ V).tolist()

        if self.inputs > 1:
            def b(xi):
                return (V.T @ np.asarray(base._b(lift(xi)), dtype=float)).tolist()

            def bracket(xi):
                return [[project(ab), [project(pair) for pair in pairs]]
                        for ab, pairs in base._bracket(lift(xi))]

            return SymbolicDynamics(V.shape[1], f, fj, b, bracket, inputs=self.inputs,
                                    symbolic=self._symbolic,
                                    restriction=self._composed(V, z0))
        return SymbolicDynamics(V.shape[1], f, fj, lambda xi: project(base._b(lift(xi))),
                                lambda xi: project(base._bracket(lift(xi))),
                                symbolic=self._symbolic, restriction=self._composed(V, z0))

    def _composed(self, basis: np.ndarray, offset: np.ndarray) -> tuple:
        """``(V, z0)`` of the symbolic state for ``x = offset + basis ξ`` of this one."""
        if self._restriction is None:
            return basis, offset
        V, z0 = self._restriction
        return V @ basis, z0 + V @ offset

    # -- numeric pieces ------------------------------------------------------------------------
    def rhs(self, x, u) -> np.ndarray:
        """``f(x, u)``."""
        return np.asarray(self._f(list(x), self._level(u)), dtype=float)

    def jacobian(self, x, u) -> np.ndarray:
        """``∂f/∂x`` at ``(x, u)``."""
        return np.asarray(self._fj(list(x), self._level(u))[1], dtype=float)

    def input_field(self, x) -> np.ndarray:
        """``b(x) = ∂f/∂u`` (``n × m`` for several inputs)."""
        return np.asarray(self._b(list(x)), dtype=float)

    def rhs_many(self, states: np.ndarray, u) -> np.ndarray:
        """``f(x, u)`` at many states (shape ``(..., n)``) for one control value."""
        return self._many(lambda cols: self._f(cols, self._level(u)), states)

    def _many(self, function, states):
        """Evaluate a compiled list-valued function at many states (constants broadcast)."""
        columns = function(list(np.moveaxis(np.asarray(states), -1, 0)))
        return np.stack([np.broadcast_to(np.asarray(c, dtype=float), states.shape[:-1])
                         for c in columns], axis=-1)

    # -- arcs ----------------------------------------------------------------------------------
    def _fast_field(self, with_stm: bool) -> Callable | None:
        """``(y, u) -> y'`` compiled with Python's ``math`` on scalars (None: no symbolic form).

        The arcs evaluate the field thousands of times per solve, and numpy's per-call cost on
        arrays of three or four entries was most of it (26 µs against 6 µs a call for the F-8
        aircraft's state and transition matrix).  Up to four states the product ``J Φ`` is
        compiled too; beyond, its ``n³`` terms compile slowly and run slower than one matrix
        product, so only ``f`` and ``J`` are.  Compiled on first use: a model built and never
        integrated pays nothing.
        """
        if with_stm in self._fast:
            return self._fast[with_stm]
        fast = None
        if self._symbolic is not None and not _scalar_safe(self._symbolic):
            pass  # numpy's field: math would differ (see _scalar_safe)
        elif self._symbolic is not None and self._restriction is not None:
            fast = self._restricted_field(with_stm)
        elif self._symbolic is not None:
            import sympy

            x, u, rhs, jac = self._symbolic
            n = self.n
            if not with_stm:
                field = sympy.lambdify([x, u], rhs, modules="math", cse=True)

                def fast(y, level):
                    return np.array(field(y.tolist(), level), dtype=float)
            elif n <= _COMPILED_PRODUCT:
                stm = sympy.Matrix(n, n, [sympy.Dummy() for _ in range(n * n)])
                flow = sympy.lambdify([x, list(stm), u], list(rhs) + list(jac * stm),
                                      modules="math", cse=True)

                def fast(y, level):
                    values = y.tolist()
                    return np.array(flow(values[:n], values[n:], level), dtype=float)
            else:
                pieces = sympy.lambdify([x, u], list(rhs) + list(jac), modules="math",
                                        cse=True)

                def fast(y, level):
                    out = np.array(pieces(y[:n].tolist(), level), dtype=float)
                    product = out[n:].reshape(n, n) @ y[n:].reshape(n, n)
                    return np.concatenate((out[:n], product.ravel()))
        self._fast[with_stm] = fast
        return fast

    def _restricted_field(self, with_stm: bool) -> Callable:
        """The scalar field of a restricted system: ``ξ' = Vᵀ f(z0 + V ξ)`` and
        ``(VᵀJV) Φ`` (the robust designs' invariant subspace: 120 µs a call through the
        numpy-compiled field, 20 µs here)."""
        import sympy

        assert self._symbolic is not None and self._restriction is not None
        x, u, rhs, jac = self._symbolic
        V, z0 = (np.asarray(a, dtype=float) for a in self._restriction)
        size, n = V.shape
        if not with_stm:
            field = sympy.lambdify([x, u], rhs, modules="math", cse=True)

            def fast(y, level):
                return V.T @ np.array(field((V @ y + z0).tolist(), level), dtype=float)
            return fast
        pieces = sympy.lambdify([x, u], list(rhs) + list(jac), modules="math", cse=True)

        def fast_stm(y, level):
            out = np.array(pieces((V @ y[:n] + z0).tolist(), level), dtype=float)
            J = V.T @ out[size:].reshape(size, size) @ V
            return np.concatenate((V.T @ out[:size], (J @ y[n:].reshape(n, n)).ravel()))
        return fast_stm

    def _field(self, level, with_stm: bool) -> Callable:
        """The arc's right-hand side ``(t, y) -> y'`` (``y = [x; vec Φ]`` with ``with_stm``)."""
        n = self.n

        def generic(y):
            if with_stm:
                f, J = self._fj(list(y[:n]), level)
                stm = np.asarray(J, dtype=float) @ y[n:].reshape(n, n)
                return np.concatenate([np.asarray(f, dtype=float), stm.ravel()])
            return np.asarray(self._f(list(y), level), dtype=float)

        fast = self._fast_field(with_stm)
        if fast is None:
            return lambda t, y: generic(y)

        def field(t, y):
            try:
                return fast(y, level)
            except (ArithmeticError, ValueError, TypeError, NameError):
                # math raises where numpy returns inf or nan (exp(1000), log(-1), a power
                # that is complex): numpy's values, which the integrator then judges
                return generic(y)
        return field

    def _arc(self, x, level, duration, with_stm: bool, dense: bool = False):
        n = self.n
        y0 = np.concatenate([x, np.eye(n).ravel()]) if with_stm else np.asarray(x, dtype=float)
        if duration == 0:
            return y0, None
        field = self._field(level, with_stm)
        if dense:  # the certificate's and the plots' samples: solve_ivp's dense output
            from scipy.integrate import solve_ivp

            run = solve_ivp(field, (0.0, float(duration)), y0, method="DOP853", rtol=RTOL,
                            atol=ATOL, dense_output=True)
            if not run.success:
                raise IntegrationError(f"integration of an arc failed: {run.message}")
            return run.y[:, -1], run.sol
        raised: list[Exception] = []

        def guarded(t, y):
            try:
                return field(t, y)
            except Exception as exc:  # inside ode's callback it would surface as a ValueError
                raised.append(exc)    # about tuples: NaN ends the arc, and it is raised below
                return np.full(len(y), np.nan)
        try:
            return _dop853(guarded, y0, float(duration)), None
        except IntegrationError:
            if raised:
                raise raised[0] from None
            raise

    def propagate(self, x0, levels, durations):
        """States at the arc boundaries (and no maps: the arcs are not affine)."""
        nodes = [np.asarray(x0, dtype=float)]
        for level, duration in zip(levels, durations, strict=True):
            nodes.append(self._arc(nodes[-1], self._level(level), duration, False)[0])
        return np.array(nodes), None

    def endpoint(self, x0, levels, edges, jacobian: bool = True):
        """``x(tf)`` and ``∂x(tf)/∂(t_1 … t_N, tf)`` from the state-transition matrices.

        ``∂x(tf)/∂t_i = Φ(tf, t_i) [f(x(t_i), u_i) − f(x(t_i), u_{i+1})]`` and
        ``∂x(tf)/∂tf = f(x(tf), u_{N+1})``.
        """
        levels = np.asarray(levels, dtype=float)
        durations = np.diff(edges)
        if not jacobian:
            nodes, _ = self.propagate(x0, levels, durations)
            return nodes[-1], None
        n = self.n
        x = np.asarray(x0, dtype=float)
        nodes, stms = [x], []
        for level, duration in zip(levels, durations, strict=True):
            y, _ = self._arc(nodes[-1], self._level(level), duration, True)
            nodes.append(y[:n])
            stms.append(y[n:].reshape(n, n))
        switches = len(levels) - 1
        J = np.empty((n, switches + 1))
        transition = np.eye(n)
        for i in range(switches, 0, -1):
            transition = transition @ stms[i]
            jump = self.rhs(nodes[i], levels[i - 1]) - self.rhs(nodes[i], levels[i])
            J[:, i - 1] = transition @ jump
        J[:, switches] = self.rhs(nodes[-1], levels[-1])
        return nodes[-1], J

    def transition_nodes(self, x0, levels, edges) -> tuple[np.ndarray, np.ndarray]:
        """States at the arc boundaries and the maps ``Φ(t_k, 0)`` there (shapes
        ``(N + 2, n)`` and ``(N + 2, n, n)``): what the combined state and co-state BVP
        needs, without the dense output of :class:`NonlinearPontryagin`."""
        n = self.n
        nodes, maps = [np.asarray(x0, dtype=float)], [np.eye(n)]
        for level, duration in zip(levels, np.diff(edges), strict=True):
            y, _ = self._arc(nodes[-1], self._level(level), duration, True)
            nodes.append(y[:n])
            maps.append(y[n:].reshape(n, n) @ maps[-1])
        return np.array(nodes), np.array(maps)

    def states_at(self, nodes, levels, edges, t) -> np.ndarray:
        """States at arbitrary times, from each arc's dense output."""
        t = np.asarray(t, dtype=float).reshape(-1)
        index = np.clip(np.searchsorted(edges, t, side="right") - 1, 0, len(levels) - 1)
        out = np.empty((len(t), self.n))
        for k in np.unique(index):
            _, sol = self._arc(nodes[k], self._level(levels[k]), edges[k + 1] - edges[k],
                               False, dense=True)
            mask = index == k
            out[mask] = nodes[k] if sol is None else sol(t[mask] - edges[k]).T
        return out

    def pontryagin(self, x0, levels, edges):
        """The certificate's view of this system (see :class:`NonlinearPontryagin`)."""
        return NonlinearPontryagin(self, x0, np.asarray(levels, dtype=float), edges)


class NonlinearPontryagin:
    """Co-states ``λ(t) = Φ(t, 0)^{-T} λ(0)`` along the computed trajectory."""

    def __init__(self, dynamics: SymbolicDynamics, x0, levels, edges):
        self.dyn = dynamics
        self.levels = levels
        self.edges = np.asarray(edges, dtype=float)
        n = dynamics.n
        nodes = [np.asarray(x0, dtype=float)]
        self.stm_nodes = [np.eye(n)]  # Φ(t_k, 0)
        self.solutions = []
        for level, duration in zip(levels, np.diff(self.edges), strict=True):
            y, sol = dynamics._arc(nodes[-1], dynamics._level(level), duration, True,
                                   dense=True)
            self.solutions.append(sol)
            nodes.append(y[:n])
            self.stm_nodes.append(y[n:].reshape(n, n) @ self.stm_nodes[-1])
        self.nodes = np.array(nodes)
        if levels.ndim == 2:  # several inputs: which input switches at which boundary
            self.switch_pairs = np.argwhere(levels[:-1] != levels[1:])

    def _state_stm(self, arc: int, t):
        n = self.dyn.n
        tau = np.atleast_1d(np.asarray(t, dtype=float) - self.edges[arc])
        sol = self.solutions[arc]
        if sol is None:
            y = np.tile(np.concatenate([self.nodes[arc], np.eye(n).ravel()]), (len(tau), 1))
        else:
            y = sol(tau).T
        stm = y[:, n:].reshape(-1, n, n) @ self.stm_nodes[arc]
        return y[:, :n], stm

    def final_map(self) -> np.ndarray:
        """``λ(tf) = Φ(tf, 0)^{-T} λ(0)``: the map from the unknown to the final co-state."""
        return np.linalg.inv(self.stm_nodes[-1]).T

    def initial_costate(self, costate0) -> np.ndarray:
        """``λ(0)`` (the unknown itself)."""
        return np.asarray(costate0, dtype=float)

    def trajectory_on(self, arc: int, t, costate0) -> tuple[np.ndarray, np.ndarray]:
        """States and co-states at times ``t`` inside ``arc`` (shapes ``(len(t), n)``)."""
        states, stm = self._state_stm(arc, t)
        return states, self.costates(stm, costate0)

    def costate_rows(self) -> np.ndarray:
        """Rows of ``φ(t_i) = 0`` (one per switching input) and of ``H(tf) = 0``."""
        if self.levels.ndim == 2:
            pair_rows = [np.linalg.solve(self.stm_nodes[i + 1],
                                         self.dyn.input_field(self.nodes[i + 1])[:, j])
                         for i, j in self.switch_pairs]
            f_final = self.dyn.rhs(self.nodes[-1], self.levels[-1])
            pair_rows.append(np.linalg.solve(self.stm_nodes[-1], f_final))
            return np.array(pair_rows)
        rows = np.empty((len(self.levels), self.dyn.n))
        for i in range(1, len(self.levels)):
            b = self.dyn.input_field(self.nodes[i])
            rows[i - 1] = np.linalg.solve(self.stm_nodes[i], b)  # (Φ⁻¹ b)ᵀ λ0 = φ(t_i)
        f_final = self.dyn.rhs(self.nodes[-1], self.levels[-1])
        rows[-1] = np.linalg.solve(self.stm_nodes[-1], f_final)
        return rows

    def costates(self, stm, costate0) -> np.ndarray:
        return np.linalg.solve(stm.transpose(0, 2, 1), np.broadcast_to(
            costate0, (len(stm), len(costate0)))[..., None])[..., 0]

    def sample(self, costate0, count: int = 256) -> list[SampleGroup]:
        """φ, λᵀf, states and co-states on 256 intervals per arc."""
        arcs = len(self.levels)
        times = self.edges[:-1, None] + np.diff(self.edges)[:, None] * (
            np.arange(count + 1) / count)
        states = np.empty((arcs, count + 1, self.dyn.n))
        costates = np.empty_like(states)
        for k in range(arcs):
            states[k], stm = self._state_stm(k, times[k])
            costates[k] = self.costates(stm, costate0)
        if self.levels.ndim == 2:
            fields = np.stack([self.dyn.input_field(x)
                               for x in states.reshape(-1, self.dyn.n)])
            fields = fields.reshape(*states.shape[:2], self.dyn.n, -1)
            levels = [np.broadcast_to(self.levels[:, j, None], states.shape[:2])
                      for j in range(self.levels.shape[1])]
            f = self.dyn._many(lambda cols: self.dyn._f(cols, levels), states)
            phi = np.einsum("kci,kcij->kcj", costates, fields)
            work = np.sum(costates * f, axis=-1)
            return [SampleGroup(np.arange(arcs), count, times, phi, work, states, costates)]
        b = self.dyn._many(self.dyn._b, states)
        u = np.broadcast_to(self.levels[:, None], states.shape[:2])
        f = self.dyn._many(lambda cols: self.dyn._f(cols, u), states)
        phi = np.sum(costates * b, axis=-1)
        work = np.sum(costates * f, axis=-1)
        return [SampleGroup(np.arange(arcs), count, times, phi, work, states, costates)]

    def switch_slopes(self, costate0) -> np.ndarray:
        """``φ'(t_i) = λ(t_i)ᵀ [a, b](x(t_i))`` (the control terms cancel); several inputs:
        ``φ_j'`` for each switching pair (see :meth:`SymbolicDynamics.switch_slope`)."""
        if self.levels.ndim == 2:
            out = []
            for i, j in self.switch_pairs:
                lam = np.linalg.solve(self.stm_nodes[i + 1].T, costate0)
                out.append(self.dyn.switch_slope(self.nodes[i + 1], lam, self.levels[i],
                                                 self.levels[i + 1], int(j)))
            return np.array(out)
        slopes = np.empty(len(self.levels) - 1)
        for i in range(1, len(self.levels)):
            lam = np.linalg.solve(self.stm_nodes[i].T, costate0)
            slopes[i - 1] = lam @ np.asarray(self.dyn._bracket(list(self.nodes[i])), float)
        return slopes

    def _arc_of(self, t) -> np.ndarray:
        index = np.searchsorted(self.edges, np.asarray(t, dtype=float), side="right") - 1
        return np.clip(index, 0, len(self.levels) - 1)

    def phi_at(self, t: float, costate0, column: int = 0) -> float:
        """``φ(t) = λ(t)ᵀ b(x(t))`` (of input ``column`` when there are several)."""
        x, stm = self._state_stm(int(self._arc_of(t)), t)
        lam = self.costates(stm, costate0)[0]
        b = self.dyn.input_field(x[0])
        return float(lam @ (b[:, column] if b.ndim == 2 else b))

    def costates_at(self, t, costate0) -> np.ndarray:
        """``λ(t) = Φ(t, 0)^{-T} λ(0)`` at the times ``t``, arc by arc."""
        t = np.asarray(t, dtype=float).reshape(-1)
        arcs = self._arc_of(t)
        values = np.empty((len(t), self.dyn.n))
        for k in np.unique(arcs):
            mask = arcs == k
            _, stm = self._state_stm(int(k), t[mask])
            values[mask] = self.costates(stm, costate0)
        return values
