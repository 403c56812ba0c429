"""The hard spring robust to k1 and k2 together: 9 switches, certified, second-order residual.

The optimum has 9 switches, two more than the square shooting problem of the 8 independent
conditions: its model start (the k1-robust design with a mirrored pair of pulses, then SLSQP on
the arc lengths) finds it.  The checks re-simulate the control with scipy, independently of
the library's integrator.
"""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import bangbang
from bangbang.core.control import BangBang

#: The design found by `bangbang.solve` from no guess (tf = 6.1981172333), rounded to 1e-10:
#: Newton and the certificate polish it again.
SWITCHES = [0.5603017732, 1.1519590465, 1.6943131787, 2.1905889337, 3.0990586161,
            4.0075282982, 4.5038040533, 5.0461581863, 5.6378154600]
FINAL_TIME = 6.1981172333
TARGET = np.array([1.0, 1.0, 0.0, 0.0])


def final_state(control, k1=1.0, k2=1.0):
    """x(tf) of the nominal model with k1, k2 changed (DOP853, rtol 1e-12)."""
    x = np.zeros(4)
    for level, start, end in zip(control.levels, control.edges[:-1], control.edges[1:],
                                 strict=True):
        def rhs(t, y, level=float(level)):
            force = k1 * (y[0] - y[1]) + k2 * (y[0] - y[1]) ** 3
            return [y[2], y[3], level - force, force]
        x = solve_ivp(rhs, (start, end), x, method="DOP853", rtol=1e-12, atol=1e-14).y[:, -1]
    return x


@pytest.fixture(scope="module")
def robust_problem():
    return bangbang.robustify(bangbang.models.hard_spring(), ["k1", "k2"])


@pytest.fixture(scope="module")
def design(robust_problem):
    guess = BangBang([1.0, -1.0] * 5, SWITCHES, FINAL_TIME)
    return bangbang.solve(robust_problem, guess)


def test_the_augmented_problem_is_well_posed(robust_problem):
    record = robust_problem.robust
    # 8 independent states: x and two sensitivities of the relative motion per parameter
    assert robust_problem.n == 8
    assert record.switches == 7 and record.independent_conditions == 4
    assert record.unattainable == {}


@pytest.mark.slow  # 12 s on this machine: the k1,k2-robust design, 9 switches on 8 states
def test_robust_design_is_certified(design):
    assert design.success, design.message
    assert design.certificate.scope == "local"
    assert len(design.switch_times) == 9  # more than n - 1 = 7
    # the record's count is the generic 7; the summary says this optimum has 9
    assert "3 → 7 switches (the generic count; this optimum has 9)" in design.summary()
    # Newton polishes the rounded times to the same extremal (rounding of 1e-10 above)
    assert design.final_time == pytest.approx(FINAL_TIME, abs=1e-9)


@pytest.mark.slow  # the same design as above (its module fixture)
def test_robust_design_is_insensitive_to_k1_and_k2_to_first_order(design):
    # central differences of the re-simulated final state: O(δ²) for the robust design, so
    # the ratio of the residuals at δ and δ/2 is about 4 (first order would give 2)
    control = design.control
    assert np.linalg.norm(final_state(control) - TARGET) < 1e-9
    for change in ({"k1": 1}, {"k2": 1}, {"k1": 1, "k2": 1}):
        residual = {}
        for delta in (0.04, 0.02):
            values = {name: 1.0 + delta * change.get(name, 0) for name in ("k1", "k2")}
            residual[delta] = np.linalg.norm(final_state(control, **values) - TARGET)
        assert 3.0 < residual[0.04] / residual[0.02] < 5.0, (change, residual)
        derivative = residual[0.02] / 0.02  # |∂x(tf)/∂p| estimate: zero to first order
        assert derivative < 0.05, (change, residual)


def test_k1_robust_design_is_first_order_in_k2():
    # the contrast: the design robust to k1 alone moves linearly with k2
    solution = bangbang.solve(bangbang.robustify(bangbang.models.hard_spring(), "k1"))
    assert solution.success and len(solution.switch_times) == 5
    assert solution.final_time == pytest.approx(5.6981658179, abs=1e-8)
    residual = [np.linalg.norm(final_state(solution.control, k2=1 + d) - TARGET)
                for d in (0.04, 0.02)]
    assert 1.6 < residual[0] / residual[1] < 2.4


def test_nominal_design_solves_as_before():
    solution = bangbang.solve(bangbang.models.hard_spring())
    assert solution.success and len(solution.switch_times) == 3
    assert solution.final_time == pytest.approx(4.0421465699, abs=1e-8)


@pytest.mark.slow  # about 7 s: the k1-robust design, SLSQP over 10 arcs and the certificate
def test_robust_to_k1_and_k2_from_no_guess(robust_problem):
    solution = bangbang.solve(robust_problem)
    assert solution.success, solution.message
    assert solution.init["method"].startswith("robust-k1-pulses")
    assert solution.final_time == pytest.approx(FINAL_TIME, abs=1e-9)
    assert np.allclose(solution.switch_times, SWITCHES, atol=1e-8)
