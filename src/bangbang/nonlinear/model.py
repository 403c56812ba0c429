"""Nonlinear control-affine systems ``x' = a(x, p) + b(x, p) u`` (the paper's Section 3).

Models are given as expressions (strings parsed safely, sympy expressions, or a Python function
of plain arithmetic traced with sympy symbols).  Everything the method needs is derived
symbolically once and compiled with ``lambdify`` (common subexpressions eliminated): the vector
field, its Jacobian (for the variational equation and the co-states), the input field ``b``,
the Lie bracket ``[a, b]`` (the slope of the switching function at a switch) and, for robust
designs, the parameter derivatives.

Arcs are integrated one by one with DOP853 at tight tolerances, each ending exactly at its
switch time; the exact Jacobian of the state BVP comes from the state-transition matrix
``Φ' = (∂f/∂x) Φ`` along each arc.  The co-states ``λ' = -(∂f/∂x)ᵀ λ`` are
``λ(t) = Φ(t, 0)^{-T} λ(0)``, linear in ``λ(0)``, so the co-state BVP is again a linear solve.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from collections.abc import Callable, Mapping, Sequence

import numpy as np

from ..core.conditions import time_optimal_conditions
from ..core.contracts import Problem
from ..core.errors import InputError
from ..core.expressions import evaluate_bound, parse_bound, parse_expression
from ..core.records import parameter_value, validated_parameters
from .dynamics import SymbolicDynamics
from .problem import NonlinearProblem
from .target import NonlinearTarget

__all__ = ["NonlinearModel"]


def _is_free(entry) -> bool:
    return entry is None or (isinstance(entry, str) and entry.strip().lower() == "free")


def _control_set(values, inputs: int) -> tuple[float, ...] | None:
    """The validated finite control set (two or more distinct finite numbers), or None."""
    if values is None:
        return None
    if inputs != 1:
        raise InputError("`control_set` is for one control input")
    if isinstance(values, str) or not isinstance(values, Sequence):
        raise InputError("`control_set` must be a list of numbers")
    numbers = []
    for v in values:
        if isinstance(v, bool) or not isinstance(v, int | float) or not np.isfinite(v):
            raise InputError(f"`control_set` must hold finite numbers, got {v!r}")
        numbers.append(float(v))
    if len(set(numbers)) != len(numbers) or len(numbers) < 2:
        raise InputError("`control_set` needs two or more distinct values")
    return tuple(sorted(numbers))


def _as_list(values, where: str) -> list:
    if isinstance(values, str) or not isinstance(values, Sequence):
        raise InputError(f"`{where}` must be a list")
    return list(values)


#: Compiled dynamics kept per model (see ``NonlinearModel._dynamics``).
_DYNAMICS_CACHE_SIZE = 64


class NonlinearModel:
    """A parametrised control-affine model ``x' = f(x, u, p)``.

    Parameters
    ----------
    name : str
    states : sequence of str
        State names, e.g. ``["x1", "x2", "v1", "v2"]``.
    control : str or sequence of str
        The control's name, e.g. ``"u"``; for ``m`` inputs, one name each
        (``["u1", "u2"]``), every one entering ``rhs`` affinely.
    rhs : sequence of str, number or sympy expression, or callable
        ``f`` component by component; a callable ``rhs(x, u, p)`` of plain arithmetic is
        traced with sympy symbols (``x`` and ``p`` are dicts of symbols by name).
    parameters : mapping of str to float
    x0, xf : sequence of str or number
        May use the parameters.
    umax, umin : str or number, or a sequence of m of them
    positive, nonnegative : sequence of str
        Sign constraints on parameters.
    description : str, optional
        One line on what the model is and what the control drives.
    energy : str, optional
        The mechanical energy as an expression in states and parameters, for the residual
        vibration analysis (e.g. ``"m1*v1**2/2 + m2*v2**2/2 + k1*(x1-x2)**2/2 + ..."``).
    target : sequence of str, optional
        A target set ``g(x(tf)) = 0``: expressions in the states and parameters, one per
        condition (then give ``xf = None``).  Free components of ``xf`` (``None`` or
        ``"free"``) are the special case ``x_i − xf_i`` for the fixed ones.
    control_set : sequence of numbers, optional
        A finite set of values the (single) control takes; ``rhs`` may then be any smooth
        expression in the control (``u**2``, ``u**3`` …), and the bounds are the set's least
        and largest values.  Pontryagin's principle asks ``u(t)`` to minimise H over the set;
        the set of velocities is not convex, so the certificate is local among set-valued
        controls (see docs/control_sets.md).

    Raises
    ------
    InputError
        For unknown names, syntax errors, constructs outside the safe grammar, a wrong
        number of ``rhs`` entries, or a vector field that is not affine in the control.
    """

    def __init__(self, name: str, states, control: str, rhs, parameters: Mapping[str, float],
                 x0, xf, umax=1.0, umin=None, *, positive=(), nonnegative=(),
                 description: str = "", energy=None, control_set=None, target=None):
        import sympy

        self.name = name
        self.state_names = [str(s) for s in _as_list(states, "states")]
        if not self.state_names:
            raise InputError("`states` must name at least one state")
        for state in self.state_names:
            if not state.isidentifier():
                raise InputError(f"state name `{state}` is not a valid name")
        controls = [control] if isinstance(control, str) else (
            list(control) if isinstance(control, Sequence) else [control])
        if not controls or not all(isinstance(c, str) and c.isidentifier() for c in controls):
            raise InputError(f"`control` must be a name or a list of names, got {control!r}")
        if len(set(controls)) != len(controls):
            raise InputError("control names must be distinct")
        self.control_names = controls
        self.inputs = len(controls)
        self.control_name = ", ".join(controls)
        self.defaults = {k: parameter_value(k, v) for k, v in parameters.items()}
        clash = (set(self.state_names) & (set(self.defaults) | set(controls))) | (
            set(controls) & set(self.defaults))
        if clash:
            raise InputError(f"names used twice among states, control and parameters: "
                             f"{', '.join(sorted(clash))}")
        if len(set(self.state_names)) != len(self.state_names):
            raise InputError("state names must be distinct")
        self.n = len(self.state_names)
        self.x_symbols = [sympy.Symbol(s, real=True) for s in self.state_names]
        self.u_symbols = [sympy.Symbol(c, real=True) for c in controls]
        self.u_symbol = self.u_symbols[0] if self.inputs == 1 else self.u_symbols
        self.p_symbols = {k: sympy.Symbol(k, real=True) for k in self.defaults}
        table = {**dict(zip(self.state_names, self.x_symbols, strict=True)),
                 **dict(zip(controls, self.u_symbols, strict=True)), **self.p_symbols}
        if callable(rhs):
            rhs = self._trace(rhs)
        rhs = _as_list(rhs, "rhs")
        if len(rhs) != self.n:
            raise InputError(f"`rhs` must have one entry per state ({self.n}), got {len(rhs)}")
        names = list(table)
        self.rhs = []
        for i, entry in enumerate(rhs):
            if isinstance(entry, sympy.Basic):
                unknown = {str(s) for s in entry.free_symbols} - set(names)
                if unknown:
                    raise InputError(f"`rhs[{i}]` uses unknown names {', '.join(sorted(unknown))}")
                expr = entry.subs({sympy.Symbol(k): v for k, v in table.items()})
            else:
                expr = parse_expression(entry, names, where=f"rhs[{i}]").to_sympy(table)
            self.rhs.append(sympy.sympify(expr))
        self.control_set = _control_set(control_set, self.inputs)
        if self.control_set is not None:
            umax, umin = max(self.control_set), min(self.control_set)
        for name, u in zip(controls, self.u_symbols, strict=True):
            for i, expr in enumerate(self.rhs):
                if self.control_set is not None:
                    break  # any smooth dependence on a set-valued control
                curvature = sympy.diff(expr, u, 2)
                if curvature != 0 and sympy.simplify(curvature) != 0:
                    raise InputError(
                        f"`rhs[{i}]` = {expr} is not affine in the control `{name}`: "
                        "time-optimal bang-bang controls need x' = a(x) + b(x) u"
                    )
            if all(sympy.diff(expr, u) == 0 for expr in self.rhs):
                raise InputError(
                    f"the control `{name}` does not enter `rhs` (∂f/∂{name} ≡ 0): no control "
                    f"can steer the states; write `{name}` into the right-hand side"
                )
        self.x0 = [parse_expression(e, list(self.defaults), where=f"x0[{i}]")
                   for i, e in enumerate(_as_list(x0, "x0"))]
        self.target_texts: list[str] | None = None
        self.target: list | None = None
        if target is not None:
            if xf is not None:
                raise InputError("give either `xf` or a `target`, not both")
            names = [*self.state_names, *self.defaults]
            texts = _as_list(target, "target")
            self.target = [parse_expression(e, names, where=f"target[{i}]").to_sympy(table)
                           for i, e in enumerate(texts)]
            self.target_texts = [str(t) for t in texts]
            xf = [None] * self.n
        elif xf is None:
            raise InputError("`xf` is required (or a `target` of expressions)")
        self.xf = [None if _is_free(e) else parse_expression(e, list(self.defaults),
                                                             where=f"xf[{i}]")
                   for i, e in enumerate(_as_list(xf, "xf"))]
        for label, vector in (("x0", self.x0), ("xf", self.xf)):
            if len(vector) != self.n:
                raise InputError(f"`{label}` must have {self.n} entries, got {len(vector)}")
        self.umax = parse_bound(umax, list(self.defaults), "umax", self.inputs)
        self.umin = None if umin is None else parse_bound(umin, list(self.defaults), "umin",
                                                     self.inputs)
        for key in (*positive, *nonnegative):
            if key not in self.defaults:
                raise InputError(f"constraint on unknown parameter `{key}`")
        self.positive, self.nonnegative = tuple(positive), tuple(nonnegative)
        self.description = description
        self.energy = None if energy is None else parse_expression(
            energy, [*self.state_names, *self.defaults], where="energy")

    def _trace(self, function: Callable):
        x = dict(zip(self.state_names, self.x_symbols, strict=True))
        u = self.u_symbol if self.inputs == 1 else dict(zip(self.control_names, self.u_symbols,
                                                            strict=True))
        try:
            result = function(x, u, self.p_symbols)
        except Exception as exc:  # a user's function: say what went wrong, in one line
            raise InputError(f"`rhs` could not be traced with symbols: {exc}") from None
        return list(result)

    # -- the interface shared with LinearModel ------------------------------------------------
    def evaluation_problem(self, values: Mapping[str, float]) -> NonlinearProblem:
        """The problem a control is judged on in residual-vibration analyses (this one)."""
        return self.problem(values)

    def positions(self, problem: Problem) -> list[int]:
        """Indices of the position states: the first half of an even-sized state."""
        return list(range(self.n // 2)) if self.n % 2 == 0 else list(range(self.n))

    def residual_energy(self, x_final: np.ndarray, problem: Problem) -> float | None:
        """The model's energy expression at ``x_final`` minus that at the target (None when the
        model has none)."""
        if self.energy is None:
            return None
        def at(x):
            return self.energy.evaluate({**problem.parameters, **dict(
                zip(self.state_names, map(float, x), strict=True))})
        return float(at(x_final) - at(problem.xf))

    def values(self, overrides: Mapping[str, float] | None = None) -> dict[str, float]:
        """Defaults updated by ``overrides``, validated."""
        return validated_parameters(self.name, self.defaults, overrides, self.positive,
                                    self.nonnegative)

    def depends_on(self, name: str) -> bool:
        symbol = self.p_symbols.get(name)
        return symbol is not None and any(symbol in e.free_symbols for e in self.rhs)

    def problem(self, overrides: Mapping[str, float] | None = None, **kwargs) -> NonlinearProblem:
        """The numeric problem at the defaults updated by ``overrides``."""
        values = self.values({**(overrides or {}), **kwargs})
        x0 = [e.evaluate(values) for e in self.x0]
        xf: list | None = [None if e is None else e.evaluate(values) for e in self.xf]
        umax = evaluate_bound(self.umax, values)
        umin = evaluate_bound(self.umin, values)
        subs = {self.p_symbols[k]: v for k, v in values.items() if k in self.p_symbols}
        dynamics = self._dynamics(subs)
        target = None
        if self.target is not None:
            target = NonlinearTarget(self.x_symbols, [e.subs(subs) for e in self.target],
                                     self.target_texts)
            xf = None
        return NonlinearProblem(dynamics, x0, xf, umax, umin, name=self.name,
                                state_names=self.state_names, parameters=values, model=self,
                                control_set=self.control_set, target=target)

    def _dynamics(self, subs: dict) -> SymbolicDynamics:
        """The compiled dynamics at these parameter values, shared by the problems built at
        them: sympy's substitution and compilation took 40–160 ms a problem (the hard spring),
        and the arcs' scalar field 60 ms more on first use.  The last
        :data:`_DYNAMICS_CACHE_SIZE` parameter sets are kept."""
        key = tuple(sorted((str(k), float(v)) for k, v in subs.items()))
        cache = self.__dict__.setdefault("_compiled", OrderedDict())
        lock = self.__dict__.setdefault("_compiled_lock", threading.Lock())
        with lock:
            if key in cache:
                cache.move_to_end(key)
                return cache[key]
        dynamics = SymbolicDynamics.from_expressions(self.x_symbols, self.u_symbol,
                                                     [e.subs(subs) for e in self.rhs])
        with lock:
            cache[key] = dynamics
            while len(cache) > _DYNAMICS_CACHE_SIZE:
                cache.popitem(last=False)
        return dynamics

    def two_value_twin(self, problem: NonlinearProblem) -> NonlinearProblem | None:
        """The bang-bang problem equivalent to a two-value control set, or None.

        With ``u ∈ {v₁, v₂}`` any ``f(x, u)`` takes two values, so ``f(x, u) = c(x) + w d(x)``
        with ``c = (f(x, v₁) + f(x, v₂))/2``, ``d = (f(x, v₂) − f(x, v₁))/2`` and ``w = ±1``
        (``w = −1`` is ``v₁``): a control-affine problem with ``|w| <= 1``, which the
        bang-bang machinery solves (its starts, the combined BVP, the second-order check).
        Its Hamiltonian is affine in ``w``, so minimising it over ``[−1, 1]`` is minimising
        it over the set: the two problems have the same extremals.
        """
        import sympy

        if self.control_set is None or len(self.control_set) != 2 or self.inputs != 1:
            return None
        low, high = self.control_set
        u = self.u_symbols[0]
        subs = {self.p_symbols[k]: v for k, v in problem.parameters.items()
                if k in self.p_symbols}
        rhs = [e.subs(subs) for e in self.rhs]
        twin = [sympy.expand((e.subs(u, low) + e.subs(u, high)) / 2
                             + u * (e.subs(u, high) - e.subs(u, low)) / 2) for e in rhs]
        dynamics = SymbolicDynamics.from_expressions(self.x_symbols, u, twin)
        xf = None if problem.target is not None else [
            None if np.isnan(v) else float(v) for v in problem.xf]
        return NonlinearProblem(dynamics, problem.x0, xf, 1.0, -1.0, name=problem.name,
                                state_names=problem.state_names,
                                parameters=problem.parameters, target=problem.target)

    # -- necessary conditions in words -------------------------------------------------------
    def conditions(self, latex: bool = False) -> list[tuple[str, str]]:
        """Hamiltonian, co-state equations, switching function, control law, transversality.

        Parameters
        ----------
        latex : bool
            LaTeX instead of plain text.

        Returns
        -------
        list of (label, equation) pairs
        """
        lines = time_optimal_conditions(self.x_symbols, self.u_symbol, self.rhs, latex)
        if self.control_set is None:
            return lines
        # a set-valued control: no switching function, H is minimised over the set
        values = ", ".join(f"{v:g}" for v in self.control_set)
        law = (rf"u(t) = \arg\min_{{v \in \{{{values}\}}}} H(x, \lambda, v)" if latex else
               f"u(t) = argmin over v in {{{values}}} of H(x, λ, v); at a switch the two "
               "values tie: λᵀ(f(x, v_i) − f(x, v_i+1)) = 0")
        return [(label, text) for label, text in lines
                if label not in ("switching function", "control law", "exact Jacobian")] + [
            ("control law", law)]

