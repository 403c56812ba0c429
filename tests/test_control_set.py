"""Controls from a finite set entering non-linearly: closed forms, the affine special case,
and a certificate that refuses a value that is not the pointwise minimiser of H."""

from pathlib import Path

import numpy as np
import pytest

import bangbang
from bangbang.solver.control_set import certify_set

ROOT = Path(__file__).resolve().parents[1]
HARD = dict(states=["x1", "x2", "v1", "v2"], control="u",
            rhs=["v1", "v2", "(-k1*(x1 - x2) - k2*(x1 - x2)**3 + u)/m1",
                 "(k1*(x1 - x2) + k2*(x1 - x2)**3)/m2"],
            parameters={"m1": 1.0, "m2": 1.0, "k1": 1.0, "k2": 1.0}, x0=[0, 0, 0, 0],
            xf=[1, 1, 0, 0])


def test_an_affine_model_with_two_values_is_todays_problem():
    """The hard spring with u ∈ {−1, 1} is the hard spring with |u| <= 1: same answer."""
    reference = bangbang.solve(bangbang.models.hard_spring())
    model = bangbang.NonlinearModel("hard spring, set", **HARD, control_set=[-1, 1])
    sol = bangbang.solve(model.problem())
    assert sol.success and sol.certificate.scope == "local", sol.message
    np.testing.assert_allclose(sol.switch_times, reference.switch_times, atol=1e-9)
    assert sol.final_time == pytest.approx(reference.final_time, abs=1e-9)
    np.testing.assert_allclose(sol.certificate.costate0, reference.certificate.costate0,
                               rtol=1e-6)


def test_cubic_set_uses_its_interior_values():
    """x'' = u³ − u, u ∈ {−1, −½, ½, 1}: ±1 drive nothing, −½ accelerates at 3/8 and ½ brakes
    at 3/8: tf = 2 sqrt(d / (3/8)) with the switch at tf/2 (a double integrator)."""
    sol = bangbang.solve(bangbang.load_problem_file(ROOT / "examples" / "control_set.toml")
                         .problem())
    assert sol.success, sol.message
    np.testing.assert_array_equal(sol.levels, [-0.5, 0.5])
    assert sol.final_time == pytest.approx(2 * np.sqrt(1 / 0.375), rel=1e-11)
    assert sol.to_dict()["control_set"] == [-1.0, -0.5, 0.5, 1.0]


def test_asymmetric_thrust_closed_form():
    """x'' = u − 0.1 u², u ∈ {−1, 0, 1}: accelerating at 0.9, braking at 1.1 (0 is never
    best): t1 = sqrt(2d / (a1 (1 + a1/a2))), tf = t1 (1 + a1/a2)."""
    model = bangbang.NonlinearModel("thrust", ["x", "v"], "u", ["v", "u - 0.1*u**2"], {},
                                    [0, 0], [1, 0], control_set=[-1, 0, 1])
    sol = bangbang.solve(model.problem())
    assert sol.success, sol.message
    a1, a2 = 0.9, 1.1
    t1 = np.sqrt(2 / (a1 * (1 + a1 / a2)))
    np.testing.assert_allclose(sol.switch_times, [t1], rtol=1e-10)
    assert sol.final_time == pytest.approx(t1 * (1 + a1 / a2), rel=1e-10)


def test_a_value_that_does_not_minimise_h_is_refused():
    """With ±0.6 in the set (u − u³ = 0.384 > 0.375 at 0.6), the ±½ control still reaches the
    target but is not the pointwise minimiser of H: not certified."""
    model = bangbang.NonlinearModel("cubic", ["x", "v"], "u", ["v", "u**3 - u"], {},
                                    [0, 0], [1, 0], control_set=[-1, -0.6, -0.5, 0.5, 0.6, 1])
    tf = 2 * np.sqrt(1 / 0.375)
    cert = certify_set(model.problem(), [-0.5, 0.5], [tf / 2], tf)
    assert not cert.passed
    assert any("lower H" in r for r in cert.reasons)
    sol = bangbang.solve(model.problem())
    assert sol.success and sol.final_time == pytest.approx(2 * np.sqrt(1 / 0.384), rel=1e-10)


@pytest.mark.parametrize(("kwargs", "match"), [
    (dict(control_set=[1, 1]), "distinct"),
    (dict(control_set=[1]), "two or more"),
    (dict(control_set=[0, float("nan")]), "finite"),
    (dict(control_set="1,2"), "list of numbers"),
])
def test_bad_control_sets(kwargs, match):
    with pytest.raises(bangbang.InputError, match=match):
        bangbang.NonlinearModel("bad", ["x", "v"], "u", ["v", "u**2"], {}, [0, 0], [1, 0],
                                **kwargs)


def test_non_affine_without_a_set_is_still_refused():
    with pytest.raises(bangbang.InputError, match="not affine"):
        bangbang.NonlinearModel("bad", ["x", "v"], "u", ["v", "u**3"], {}, [0, 0], [1, 0])


# The F-8 aircraft (Garrard & Jordan 1977; Kaya & Noakes, JOTA 117, 2003): angle of attack,
# pitch angle and pitch rate, steered by the tail deflection u ∈ {−0.05236, 0.05236} that
# enters with u² and u³, from (0.4655, 0, 0) to rest at 0 in minimum time.  The arc lengths
# published, as tabulated on mintOC (https://mintoc.de, "F-8 aircraft", reference solutions):
F8_SAGER_2005 = [0.10235, 1.92812, 0.16645, 2.73071, 0.32994, 0.47107]  # claimed T = 5.72864
F8_KAYA_2003 = [0.10292, 1.92793, 0.16687, 2.74338, 0.32992, 0.47116]  # claimed T = 5.74217
F8_XI = 0.05236


def _f8_rhs(t, x, u):
    """The F-8 vector field, written out again (not parsed from the example file)."""
    a, theta, q = x
    return [-0.877 * a + q - 0.088 * a * q + 0.47 * a**2 - 0.019 * theta**2 - a**2 * q
            + 3.846 * a**3 - 0.215 * u + 0.28 * a**2 * u + 0.47 * a * u**2 + 0.63 * u**3,
            q,
            -4.208 * a - 0.396 * q - 0.47 * a**2 - 3.564 * a**3 - 20.967 * u
            + 6.265 * a**2 * u + 46 * a * u**2 + 61.4 * u**3]


def _f8_simulate(durations, first=F8_XI):
    """x(tf) of alternating arcs from x0, by LSODA's multistep methods (odeint, ODEPACK's
    Fortran: no code in common with the solver's DOP853; solve_ivp's Radau took 2.2 s and
    agreed with it to 1e-11 here)."""
    from scipy.integrate import odeint

    x = np.array([0.4655, 0.0, 0.0])
    for k, duration in enumerate(durations):
        x = odeint(_f8_rhs, x, [0.0, duration], args=(first * (-1) ** k,), tfirst=True,
                   rtol=1e-12, atol=1e-14, mxstep=100_000)[-1]
    return x


def _check_f8(sol):
    assert sol.success and sol.certificate.scope == "local", sol.message
    np.testing.assert_array_equal(sol.levels, F8_XI * np.array([1, -1, 1, -1, 1, -1]))
    # Sager's arcs to the 5 decimals published, and T to its 6 digits
    np.testing.assert_allclose(sol.control.durations, F8_SAGER_2005, atol=6e-6)
    assert sol.final_time == pytest.approx(5.72864, abs=1e-5)
    # an independent re-simulation of the non-affine field reaches the target
    assert np.linalg.norm(_f8_simulate(sol.control.durations)) < 1e-8
    second = sol.certificate.second_order
    assert second is not None and second["passed"] and second["min_eigenvalue"] > 0


@pytest.fixture(scope="module")
def f8_from_sager():
    """The F-8 solved from Sager's published arcs (one solve for the tests that need it)."""
    problem = bangbang.load_problem_file(ROOT / "examples" / "f8_aircraft.toml").problem()
    edges = np.cumsum(F8_SAGER_2005)
    guess = bangbang.BangBang(F8_XI * np.array([1, -1, 1, -1, 1, -1]), edges[:-1], edges[-1])
    return bangbang.solve(problem, guess)


def test_f8_aircraft_from_the_published_arcs(f8_from_sager):
    """Shooting from Sager's published arcs converges (combined state and co-state BVP: 5
    switches for 3 states), certified, second-order conditions pass; Kaya & Noakes' arcs
    miss the target by 1.6e-3 when re-simulated, so their T = 5.74217 is not converged."""
    sol = f8_from_sager
    _check_f8(sol)
    assert np.linalg.norm(_f8_simulate(F8_KAYA_2003)) > 1e-3
    assert sum(F8_KAYA_2003) - sol.final_time > 0.013
    assert sol.to_dict()["init"]["solved_as"] == "bang-bang twin"


@pytest.mark.slow
def test_f8_aircraft_with_no_guess():
    """No guess: the arc-length optimisation start finds the 5-switch structure (4–8 s)."""
    problem = bangbang.load_problem_file(ROOT / "examples" / "f8_aircraft.toml").problem()
    _check_f8(bangbang.solve(problem))


@pytest.mark.parametrize("example", ["control_set.toml", "f8_aircraft.toml"])
def test_a_control_set_solution_plots(tmp_path, example, f8_from_sager):
    """The plot of a set-valued solution (it raised KeyError: its certificate had no grid):
    two values draw the twin's switching function, more values draw the control alone."""
    problem = bangbang.load_problem_file(ROOT / "examples" / example).problem()
    sol = bangbang.solve(problem) if example == "control_set.toml" else f8_from_sager
    assert sol.success, sol.message
    assert ("phi" in sol.certificate.grid) == (len(problem.control_set) == 2)
    sol.plot(tmp_path / "set.png")
    assert (tmp_path / "set.png").stat().st_size > 10_000


def test_robust_designs_refuse_control_sets_and_unknown_names():
    """Both gave tracebacks (SVD did not converge; KeyError 'theta'): one line now."""
    f8 = bangbang.load_problem_file(ROOT / "examples" / "f8_aircraft.toml").problem()
    with pytest.raises(bangbang.InputError, match="finite control set"):
        bangbang.robustify(f8, ["theta"])
    with pytest.raises(bangbang.InputError, match="unknown parameter `x1`"):
        bangbang.robustify(bangbang.models.hard_spring(), ["x1"])
