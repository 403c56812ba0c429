"""The co-state BVP and Pontryagin's checks: they pass on optima and fail on non-optima."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import bangbang
from bangbang.solver.certificate import certify
from bangbang.solver.shooting import shoot


@pytest.fixture(scope="module")
def reference_solution():
    return bangbang.solve(bangbang.models.two_mass_spring())


def test_benchmark_certificate(reference_solution):
    c = reference_solution.certificate
    assert c.passed and c.scope == "global" and not c.reasons
    # our reference values of λ(0), DESIGN.md §3 (normalised by H(tf) = 0)
    np.testing.assert_allclose(c.costate0, [-1.316, 0.2817, -1.0, -1.1813], atol=5e-4)
    assert c.sign_margin > 0 and c.min_switch_slope > 0
    assert c.max_abs_hamiltonian < 1e-12  # H is constant per arc: only rounding remains


def test_switching_function_is_lambda3_and_vanishes_at_switches(reference_solution):
    # with m1 = 1 the input enters the third state only: φ = λ3 (the paper's Eq. 10)
    sol = reference_solution
    t = np.linspace(0, sol.final_time, 37)
    np.testing.assert_allclose(sol.switching_function(t), sol.costate(t)[:, 2])
    assert np.max(np.abs(sol.switching_function(sol.switch_times))) < 1e-12


def test_costates_agree_with_an_independent_integration(reference_solution):
    A = reference_solution.problem.A
    run = solve_ivp(lambda t, lam: -A.T @ lam, (0, reference_solution.final_time),
                    reference_solution.costate0, method="DOP853", rtol=1e-12, atol=1e-12,
                    dense_output=True)
    t = np.linspace(0, reference_solution.final_time, 25)
    np.testing.assert_allclose(run.sol(t).T, reference_solution.costate(t), atol=1e-9)
    phi_at_switches = run.sol(reference_solution.switch_times)[2]
    assert np.max(np.abs(phi_at_switches)) < 1e-9


def test_control_matches_the_sign_of_phi(reference_solution):
    t = np.linspace(0, reference_solution.final_time, 2000)
    phi = reference_solution.switching_function(t)
    u = reference_solution.control(t)
    away = np.abs(phi) > 1e-6
    assert np.all(np.where(phi[away] < 0, 1.0, -1.0) == u[away])


def _oscillator(x0):
    return bangbang.TimeOptimalProblem([[0, 1], [-1, 0]], [0, 1], [x0, 0], [0, 0])


def test_reaching_the_target_is_not_enough():
    """From (3, 0) one switch reaches the origin, but the last arc spans more than π, so φ has
    an extra zero inside it: the certificate must refuse (the optimum has two switches)."""
    problem = _oscillator(3.0)
    extremal = shoot(problem, [1, -1], [2.6], 7.6)
    assert extremal.converged and extremal.residual_norm < 1e-12
    cert = certify(problem, extremal.levels, extremal.switch_times, extremal.final_time)
    assert not cert.passed
    assert any("wrong sign on arc 2" in r for r in cert.reasons)
    assert cert.sign_margin < 0
    # the solver goes on from the certificate's violation to the two-switch optimum
    sol = bangbang.solve(problem, bangbang.BangBang([1, -1], [2.6], 7.6))
    assert sol.success and sol.init.details.get("repaired")
    assert len(sol.switch_times) == 2 and sol.final_time < extremal.final_time
    assert sol.final_time == pytest.approx(bangbang.solve(problem).final_time, rel=1e-12)


def test_a_control_that_misses_the_target_is_not_certified():
    problem = bangbang.TimeOptimalProblem([[0, 1], [0, 0]], [0, 1], [0, 0], [1, 0])
    cert = certify(problem, [1, -1], [1.1], 2.0)
    assert not cert.passed
    assert any("does not reach the target" in r for r in cert.reasons)


def test_non_bang_levels_are_not_certified():
    problem = bangbang.TimeOptimalProblem([[0, 1], [0, 0]], [0, 1], [0, 0], [0.25, 0])
    cert = certify(problem, [0.5, -0.5], [1.0], 2.0)
    assert not cert.passed and any("not bang-bang" in r for r in cert.reasons)


def test_certificate_json_fields(reference_solution):
    data = reference_solution.certificate.to_dict()
    assert set(data) >= {"passed", "scope", "costate0", "reasons"}
    assert data["passed"] is True and len(data["costate0"]) == 4


@pytest.mark.parametrize("v0", [0.3, 1.3, 3.7])
def test_a_state_that_moves_and_comes_back_is_reached(v0):
    """x'' + x = u from (0, v0) to (0, −v0): one arc of u = −1 for tf = 2·atan(v0) (the circle
    about (−1, 0) through both points).  x leaves 0 and returns to it, so at the nodes (x0
    and x(tf)) it never moved: against that "motion" a rounding miss of 3e-17 was refused."""
    problem = bangbang.TimeOptimalProblem([[0, 1], [-1, 0]], [0, 1], [0, v0], [0, -v0])
    sol = bangbang.solve(problem)
    assert sol.success and len(sol.switch_times) == 0, sol.message
    assert sol.final_time == pytest.approx(2 * np.arctan(v0), rel=1e-13)


def test_linear_algebra_that_fails_inside_the_certificate_is_a_refusal(monkeypatch):
    """LAPACK refusing inf/NaN co-state rows (fuzz seed 1064's other anchor) ended the whole
    solve in an exception; it is now a certificate that fails and says why."""
    import bangbang.solver.certificate as module

    def overflow(*args, **kwargs):
        raise np.linalg.LinAlgError("SVD did not converge in Linear Least Squares")

    problem = _oscillator(3.0)
    monkeypatch.setattr(module, "_certify_in", overflow)
    cert = certify(problem, [1, -1], [2.6], 7.6)
    assert not cert.passed and "linear algebra failed" in cert.reasons[0]
    sol = bangbang.solve(problem)  # no exception: a failed Solution with the reason
    assert not sol.success and "linear algebra failed" in sol.message
