"""Second-order sufficient conditions of the induced switch-time problem.

Independent checks: the multipliers against the co-state BVP's λ(tf); the differenced
Hessian against its closed form for a linear system; and perturbations of the switch times
with the end conditions re-solved by Newton in the remaining unknowns, which must never
decrease tf near a passed design and must decrease it near the constructed non-minimum.
"""

import numpy as np
import pytest
from scipy.linalg import expm

import bangbang
from bangbang.solver import second_order
from bangbang.solver.certificate import certify
from bangbang.solver.second_order import induced_hessian, second_order_check
from bangbang.solver.shooting import end_conditions, shoot


@pytest.fixture(scope="module")
def hard_spring():
    return bangbang.solve(bangbang.models.hard_spring())


@pytest.fixture(scope="module")
def robust_hard_spring():
    return bangbang.solve(bangbang.robustify(bangbang.models.hard_spring(), ["k1"]))


def _oscillator(x1):
    """x'' + x = u, |u| <= 1, from (x1, 0) to the origin."""
    return bangbang.TimeOptimalProblem([[0, 1], [-1, 0]], [0, 1], [x1, 0], [0, 0])


@pytest.fixture(scope="module")
def oscillator():
    """From (4.4, 0): three switches, the inner arcs exactly π long (the classical synthesis,
    e.g. L. S. Pontryagin et al., The Mathematical Theory of Optimal Processes, 1962, Ch. I
    §5): four unknowns for two end conditions, so the critical cone has dimension 2."""
    return bangbang.solve(_oscillator(4.4))


def _with_loops(solution, k=1):
    """The optimum with two full turns (arcs of 2π, levels −u_k then u_k) inserted at switch k.

    Every switch is a zero of the same switching function (its zeros are π apart and the two
    turns take two periods), so this is a stationary point of the induced problem that reaches
    the same end state, 4π later: an extremal of the switch-time problem that is no minimum.
    """
    levels = list(solution.levels)
    durations = list(np.diff(np.concatenate([[0.0], solution.switch_times,
                                             [solution.final_time]])))
    levels = [*levels[:k], -levels[k - 1], levels[k - 1], *levels[k:]]
    durations = [*durations[:k], 2 * np.pi, 2 * np.pi, *durations[k:]]
    z = np.cumsum(durations)
    return np.array(levels), z[:-1], float(z[-1])


def _project(problem, levels, z_star, free, delta):
    """Set ``z[free] = z*[free] + delta`` and re-solve the end conditions for the other unknowns
    (the last switch times and tf) by Newton: a feasible neighbour of ``z*``."""
    dependent = [i for i in range(len(z_star)) if i not in free]
    z = z_star.copy()
    z[free] += delta
    for _ in range(50):
        x, J = problem.dynamics.endpoint(problem.x0, levels, np.concatenate([[0.0], z]))
        F = end_conditions(problem, x)
        if np.linalg.norm(F) < 1e-14:
            break
        z[dependent] -= np.linalg.solve(J[:, dependent], F)
    assert np.linalg.norm(F) < 1e-13  # the neighbour must be feasible for the test to mean anything
    return z


def test_hard_spring_passes_in_the_reduced_form(hard_spring):
    ssc = hard_spring.certificate.second_order
    assert hard_spring.success and ssc is not None
    assert ssc["passed"] and ssc["reduced"] and ssc["reasons"] == []
    assert ssc["cone_dimension"] == 0 and ssc["min_eigenvalue"] is None
    # measured 10.8: far from the regularity bound 1e8, and from singular
    assert 1.0 <= ssc["jacobian_condition"] < 1e3
    assert ssc["sign_margin"] > 0 and ssc["min_switch_slope"] > 0
    assert "strict strong local minimum" in ssc["statement"]
    assert hard_spring.certificate.scope == "local"  # the existing scope is unchanged


@pytest.mark.slow  # the robust solve takes about 2 s
def test_robust_hard_spring_passes_in_the_reduced_form(robust_hard_spring):
    ssc = robust_hard_spring.certificate.second_order
    assert robust_hard_spring.success and len(robust_hard_spring.switch_times) == 5
    assert ssc["passed"] and ssc["reduced"] and ssc["cone_dimension"] == 0
    assert ssc["jacobian_condition"] < 1e3  # measured 29.5


@pytest.mark.parametrize("which", ["hard_spring", pytest.param(
    "robust_hard_spring", marks=pytest.mark.slow)])  # the robust solve takes about 2 s
def test_multipliers_are_the_final_costates(which, request):
    """ν of the induced problem is λ(tf) (point target), which the certificate finds from a
    different set of equations: φ(t_i) = 0 and H(tf) = 0 for λ(0)."""
    sol = request.getfixturevalue(which)
    nu = sol.certificate.second_order["multipliers"]
    # both come from solves to rounding with an integration tolerance of 1e-12
    np.testing.assert_allclose(nu, sol.costate(sol.final_time), rtol=1e-7, atol=1e-9)


def test_json_has_second_order_only_when_it_was_checked(hard_spring):
    assert "second_order" in hard_spring.to_dict()["certificate"]
    linear = bangbang.solve(bangbang.models.two_mass_spring())
    assert linear.certificate.second_order is None
    assert "second_order" not in linear.to_dict()["certificate"]


def test_oscillator_passes_on_a_two_dimensional_cone(oscillator):
    inner = np.diff(oscillator.switch_times)
    np.testing.assert_allclose(inner, np.pi, rtol=1e-12)  # the classical π spacing
    ssc = second_order_check(oscillator.problem, oscillator.levels, oscillator.switch_times,
                             oscillator.final_time, oscillator.certificate)
    assert ssc["passed"] and not ssc["reduced"] and ssc["cone_dimension"] == 2
    assert ssc["min_eigenvalue"] > 10 * ssc["eigenvalue_error"]
    assert ssc["eigenvalue_error"] < 1e-4  # measured 6.6e-6: the bound is not vacuous


def _linear_hessian(problem, levels, switch_times, final_time, nu):
    """Closed form for x' = Ax + Bu: with c_i = e^{A(tf−t_i)} B (u_i − u_{i+1}),
    ∂c_i/∂t_i = −A c_i, ∂c_i/∂tf = A c_i, ∂c_f/∂tf = A c_f (c_f = A x(tf) + B u_{N+1})."""
    A, B = problem.dynamics.A, np.ravel(problem.dynamics.B)
    N = len(switch_times)
    H = np.zeros((N + 1, N + 1))
    for i, t in enumerate(switch_times):
        c = expm(A * (final_time - t)) @ B * (levels[i] - levels[i + 1])
        H[i, i] = -nu @ A @ c
        H[i, N] = H[N, i] = nu @ A @ c
    H[N, N] = nu @ A @ (A @ problem.xf + B * levels[-1])
    return H


@pytest.mark.parametrize("loops", [False, True])
def test_difference_hessian_is_within_its_error_bound(oscillator, loops):
    p = oscillator.problem
    levels, switches, tf = ((oscillator.levels, oscillator.switch_times, oscillator.final_time)
                            if not loops else _with_loops(oscillator))
    nu = np.array(second_order_check(p, levels, switches, tf)["multipliers"])
    H, error = induced_hessian(p, levels, switches, tf, nu)
    exact = _linear_hessian(p, levels, switches, tf, nu)
    assert np.linalg.norm(H - exact, 2) <= error
    assert error < 1e-4 * np.linalg.norm(exact, 2)  # and the bound is not vacuous


def test_perturbations_never_decrease_tf_near_the_oscillator_optimum(oscillator):
    p, levels = oscillator.problem, oscillator.levels
    z_star = np.append(oscillator.switch_times, oscillator.final_time)
    nu = np.array(second_order_check(p, levels, oscillator.switch_times,
                                     oscillator.final_time)["multipliers"])
    H, _ = induced_hessian(p, levels, oscillator.switch_times, oscillator.final_time, nu)
    rng = np.random.default_rng(14)
    eps = 1e-2  # quadratic gain ≈ 1e-4 s, far above the Newton tolerance, cubic terms ≈ 1e-6
    for _ in range(12):
        w = rng.normal(size=2)
        w /= np.linalg.norm(w)
        z = _project(p, levels, z_star, [0, 1], eps * w)
        gain = z[-1] - z_star[-1]
        assert gain > 0
        # to second order the gain is ½ vᵀ ∇²L v along the feasible curve's tangent v
        v = (_project(p, levels, z_star, [0, 1], 1e-5 * w) - z_star) / 1e-5
        np.testing.assert_allclose(gain / eps**2, 0.5 * v @ H @ v, rtol=2e-2)  # O(ε) terms


def test_the_constructed_non_minimum_is_not_passed(oscillator):
    p = oscillator.problem
    levels, switches, tf = _with_loops(oscillator)
    ssc = second_order_check(p, levels, switches, tf)
    assert ssc["stationarity_residual"] < 1e-12  # it is a first-order point of the induced problem
    assert not ssc["passed"] and ssc["cone_dimension"] == 4
    assert ssc["min_eigenvalue"] < -10 * ssc["eigenvalue_error"]  # measured −0.214 ± 4.9e-5
    assert any("not positive definite" in r for r in ssc["reasons"])
    assert any("strict bang-bang" in r for r in ssc["reasons"])  # Pontryagin refuses it too


def test_some_perturbation_shortens_the_constructed_non_minimum(oscillator):
    p = oscillator.problem
    levels, switches, tf = _with_loops(oscillator)
    z_star = np.append(switches, tf)
    rng = np.random.default_rng(14)
    gains = []
    for _ in range(20):
        w = rng.normal(size=4)
        z = _project(p, levels, z_star, [0, 1, 2, 3], 1e-2 * w / np.linalg.norm(w))
        gains.append(z[-1] - tf)
    assert min(gains) < -1e-5  # a decrease well above rounding: tf is not a local minimum


def test_the_one_switch_oscillator_extremal_fails_on_the_strict_bang_bang_property():
    """From (3, 0) one switch reaches the origin (cone {0}, regular Jacobian), but φ has an
    extra zero on the last arc: the reduced form must not pass it."""
    p = _oscillator(3.0)
    sol = shoot(p, [1, -1], [2.6], 7.6)  # a solve would repair it to the optimum
    cert = certify(p, sol.levels, sol.switch_times, sol.final_time)
    ssc = second_order_check(p, sol.levels, sol.switch_times, sol.final_time, cert)
    assert ssc["cone_dimension"] == 0 and ssc["jacobian_condition"] < 10
    assert not ssc["passed"] and any("strict bang-bang" in r for r in ssc["reasons"])


def test_a_feasible_point_that_is_not_stationary_fails():
    """Double integrator to the plane x1 = 1 (x2 free), u = +1 then −1 switching at 1.2: it
    reaches the target, but λ2 = ν(tf − t) vanishes only at tf, so no ν makes the switch
    stationary."""
    p = bangbang.TimeOptimalProblem([[0, 1], [0, 0]], [0, 1], [0, 0], [1, None])
    tf = 1.2 + (2.4 - np.sqrt(2.4**2 - 4 * 0.56)) / 2  # x1(tf) = 1 solved for the last arc
    ssc = second_order_check(p, [1, -1], [1.2], tf)
    assert abs(end_conditions(p, p.dynamics.endpoint(p.x0, [1, -1], [0, 1.2, tf])[0])[0]) < 1e-12
    assert not ssc["passed"] and ssc["stationarity_residual"] > 1e-3
    assert any("not a stationary point" in r for r in ssc["reasons"])


def test_an_uncertain_eigenvalue_fails(oscillator, monkeypatch):
    """A positive eigenvalue smaller than its error bound proves nothing."""
    def noisy(*args, **kwargs):
        H, _ = induced_hessian(*args, **kwargs)
        return H, 10 * np.linalg.norm(H, 2)
    monkeypatch.setattr(second_order, "induced_hessian", noisy)
    ssc = second_order_check(oscillator.problem, oscillator.levels, oscillator.switch_times,
                             oscillator.final_time, oscillator.certificate)
    assert ssc["min_eigenvalue"] > 0 and not ssc["passed"]
    assert any("uncertain" in r for r in ssc["reasons"])
