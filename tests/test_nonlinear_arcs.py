"""The nonlinear arcs' compiled scalar field and their DOP853 integration, checked against
numpy's field and against ``solve_ivp`` run independently at a tighter tolerance."""

import numpy as np
import pytest
import sympy
from scipy.integrate import solve_ivp

import bangbang
from bangbang import IntegrationError
from bangbang.nonlinear.dynamics import SymbolicDynamics

X = sympy.symbols("x0:6")
U = sympy.Symbol("u")


def _dynamics(n: int) -> SymbolicDynamics:
    """A coupled cubic system of ``n`` states: both sides of the four-state cut-over."""
    rhs = [X[(i + 1) % n] - 0.3 * X[i] ** 3 + 0.2 * X[i] * X[(i + 2) % n] + (i + 1) * U
           for i in range(n)]
    return SymbolicDynamics.from_expressions(list(X[:n]), U, rhs)


@pytest.mark.parametrize("n", [3, 4, 5, 6])
@pytest.mark.parametrize("with_stm", [False, True])
def test_the_compiled_field_equals_numpys(n, with_stm):
    """Python's math on scalars (with ``J Φ`` compiled up to four states, a matrix product
    beyond) and the numpy-compiled field give the same numbers, to rounding."""
    dyn = _dynamics(n)
    rng = np.random.default_rng(n)
    y = rng.normal(size=n + n * n if with_stm else n)
    fast = dyn._field(0.7, with_stm)(0.0, y)
    f, J = dyn._fj(list(y[:n]), 0.7)
    expected = np.asarray(f, dtype=float)
    if with_stm:
        expected = np.concatenate([expected, (np.asarray(J) @ y[n:].reshape(n, n)).ravel()])
    np.testing.assert_allclose(fast, expected, rtol=1e-14, atol=1e-14)


def test_where_math_raises_the_field_gives_numpys_values():
    """``math.exp(800)`` overflows and ``math.log(-1)`` is a domain error, where numpy gives
    inf and nan: the field falls back to numpy's values instead of raising."""
    x = sympy.Symbol("x")
    dyn = SymbolicDynamics.from_expressions([x], U, [sympy.exp(x) + sympy.log(x) + U])
    field = dyn._field(0.0, False)
    assert field(0.0, np.array([1.0]))[0] == pytest.approx(np.e)
    with np.errstate(all="ignore"):
        assert np.isinf(field(0.0, np.array([800.0]))[0])
        assert np.isnan(field(0.0, np.array([-1.0]))[0])


@pytest.mark.parametrize("with_stm", [False, True])
def test_an_arc_agrees_with_solve_ivp_at_a_tighter_tolerance(with_stm):
    """The hard spring's arc (state and transition matrix) by ``ode``'s DOP853 at the arcs'
    tolerances lands within 1e-10 of solve_ivp's DOP853 at rtol 1e-13, atol 1e-15."""
    dyn = bangbang.models.get("hard-spring").problem().dynamics
    x0 = np.array([0.3, -0.2, 0.5, 0.1])
    y, _ = dyn._arc(x0, 1.0, 2.5, with_stm)
    n = 4
    f = bangbang.models.get("hard-spring").values()

    def rhs(t, z):
        d = z[0] - z[1]
        force = f["k1"] * d + f["k2"] * d**3
        stiffness = f["k1"] + 3 * f["k2"] * d**2
        J = np.array([[0, 0, 1, 0], [0, 0, 0, 1],
                      [-stiffness / f["m1"], stiffness / f["m1"], 0, 0],
                      [stiffness / f["m2"], -stiffness / f["m2"], 0, 0]])
        head = [z[2], z[3], (1.0 - force) / f["m1"], force / f["m2"]]
        if len(z) == n:
            return head
        return np.concatenate([head, (J @ z[n:].reshape(n, n)).ravel()])

    start = np.concatenate([x0, np.eye(n).ravel()]) if with_stm else x0
    reference = solve_ivp(rhs, (0, 2.5), start, method="DOP853", rtol=1e-13,
                          atol=1e-15).y[:, -1]
    np.testing.assert_allclose(y, reference, rtol=0, atol=1e-10)


def test_a_trajectory_that_blows_up_is_an_integration_error():
    """x' = x² from 1 escapes at t = 1: the arc fails with IntegrationError, which Newton
    treats as a failed trial (no warning, no other exception)."""
    x = sympy.Symbol("x")
    dyn = SymbolicDynamics.from_expressions([x], U, [x**2 + U])
    with pytest.raises(IntegrationError, match="step size became too small"):
        dyn._arc(np.array([1.0]), 0.0, 2.0, False)


@pytest.mark.parametrize("with_stm", [False, True])
def test_a_restricted_systems_field_equals_its_projection(with_stm):
    """The robust hard spring lives on an invariant subspace ``z = z0 + V ξ``: the compiled
    field ``Vᵀ f(z)``, ``(VᵀJV) Φ`` equals the numpy projection the solver used before."""
    dyn = bangbang.robustify(bangbang.models.get("hard-spring").problem(), "k1").dynamics
    n = dyn.n
    y = np.random.default_rng(1).normal(size=n + n * n if with_stm else n) * 0.3
    fast = dyn._field(-1.0, with_stm)(0.0, y)
    f, J = dyn._fj(list(y[:n]), -1.0)
    expected = np.asarray(f, dtype=float)
    if with_stm:
        expected = np.concatenate([expected, (np.asarray(J) @ y[n:].reshape(n, n)).ravel()])
    np.testing.assert_allclose(fast, expected, rtol=1e-12, atol=1e-13)


def test_an_exception_in_the_field_is_raised_as_itself():
    """scipy's ode turns an exception raised in the field into "Function to integrate must
    not return a tuple": the arc raises the field's own exception instead."""
    x = sympy.Symbol("x")
    dyn = SymbolicDynamics.from_expressions([x], U, [x + U])

    def failing(t, y):
        raise RuntimeError("the model's own error")
    dyn._field = lambda level, with_stm: failing
    with pytest.raises(RuntimeError, match="the model's own error"):
        dyn._arc(np.array([1.0]), 0.0, 1.0, False)


def test_problems_at_the_same_parameters_share_their_compiled_dynamics():
    """The compilation is kept per parameter set: the same values give the same dynamics
    object (and the same answer), other values their own."""
    model = bangbang.NonlinearModel("spring", ["x", "v"], "u", ["v", "-k*x - x**3 + u"],
                                    {"k": 1.0}, [0, 0], [1, 0])
    first, again, other = model.problem(), model.problem(), model.problem(k=2.5)
    assert first.dynamics is again.dynamics and other.dynamics is not first.dynamics
    assert bangbang.solve(again).final_time == bangbang.solve(first).final_time
    assert bangbang.solve(other).final_time > bangbang.solve(first).final_time  # held back


def test_fractional_powers_keep_numpys_field():
    """An independent review's reproducer: x' = v, v' = −|v^1.5| + u.  On Python floats
    (−0.1)**1.5 is complex and abs() of it real again, so the scalar field silently went on
    past v < 0 where numpy gives NaN (and sympy's Jacobian has re() and im(), which math
    lacks).  Such a field is not compiled to scalars: the arc fails as with numpy."""
    x, v = sympy.symbols("x v", real=True)
    dyn = SymbolicDynamics.from_expressions([x, v], U, [v, -sympy.Abs(v**1.5) + U])
    assert dyn._fast_field(False) is None and dyn._fast_field(True) is None
    with np.errstate(all="ignore"), pytest.raises(IntegrationError):
        dyn._arc(np.array([0.0, 0.5]), -1.0, 2.0, False)
    hard = bangbang.models.get("hard-spring").problem().dynamics
    assert hard._fast_field(True) is not None  # integer powers: compiled
