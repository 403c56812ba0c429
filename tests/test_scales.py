"""Convergence and certificates that scale: the same problem in other units, tiny maneuvers,
and structures whose arcs vanish (the Trust issue's reproducers)."""

import json
from pathlib import Path

import numpy as np
import pytest

import bangbang

DOUBLE_INTEGRATOR = ([[0.0, 1.0], [0.0, 0.0]], [0.0, 1.0])
#: the benchmark's switch times (Wie & Bernstein 1992; Liu & Wie 1992), to printed digits
PUBLISHED = ([1.0027, 2.1089, 3.2152], 4.2179)


@pytest.mark.parametrize("scale", [1e-12, 1e-6, 1e6, 1e12])
def test_the_benchmark_in_other_units_has_the_same_switch_times(scale):
    # d and umax scaled together: x -> s·x, the same times
    sol = bangbang.solve(bangbang.models.two_mass_spring(d=scale, umax=scale))
    assert sol.success and sol.certificate.scope == "global"
    assert [round(t, 4) for t in sol.switch_times] == PUBLISHED[0]
    assert round(sol.final_time, 4) == PUBLISHED[1]
    # relative accuracy, not absolute: the guess is never "converged" by being small
    assert sol.iterations >= 2 and sol.residual_norm <= 1e-12 * scale * np.sqrt(2)


def test_a_tiny_double_integrator_has_its_true_final_time():
    sol = bangbang.solve(bangbang.TimeOptimalProblem(*DOUBLE_INTEGRATOR, [0, 0], [1e-15, 0]))
    # closed form: tf = 2 sqrt(d / umax)
    assert sol.success and sol.final_time == pytest.approx(2 * np.sqrt(1e-15), rel=1e-12)


@pytest.mark.parametrize("scale", [1.0, 1e-13, 1e13])
def test_a_target_on_the_switching_curve_is_certified_in_any_units(scale):
    # fuzz seed 126: one arc of u = umin reaches xf, so λ(0) is a 1-dimensional family; at
    # 1e-13 the family's directions had φ 1e-13 of the particular member's and the LP picking
    # a member could not move along them ("φ has the wrong sign on arc 1")
    b, umax = 0.419897630749808, 2.783626475220584e-13 * scale
    duration = 1.6855285643302418  # closed form: x2 = b umax t, x1 = b umax t² / 2
    xf = [0.5 * b * umax * duration ** 2, b * umax * duration]
    sol = bangbang.solve(bangbang.TimeOptimalProblem([[0.0, 1.0], [0.0, 0.0]], [0.0, -b],
                                                     [0.0, 0.0], xf, umax=umax, umin=-umax))
    assert sol.success and sol.certificate.scope == "global", sol.message
    assert len(sol.switch_times) == 0 and sol.final_time == pytest.approx(duration, rel=1e-12)


@pytest.mark.parametrize("scale", [1.0, 1e-10])
def test_huge_units_change_neither_the_lp_start_nor_the_certificate(scale):
    """Fuzz seed 273 (controls ~1e10, both bounds negative, a moving start): the LP start's
    coefficients were ~1e-10 per unit of u, below what HiGHS keeps, so it reached nothing; and
    the certificate's LP for the 1-dimensional co-state family saw λp's φ at 1e-10 of the
    directions', inside HiGHS's absolute tolerances.  In units 1e10 smaller both worked."""
    from bangbang.starts.lp import lp_guess

    A = [[-4.026139098460774, -0.48439262683053563], [-0.6184724778890947, -2.2466543349324235]]
    B = [-1.1090588240073829, 1.8148251793887165]
    x0 = np.array([-9425061541.488163, 14764175523.309425]) * scale
    xf = np.array([9505220057.818516, -18961350912.539227]) * scale
    problem = bangbang.TimeOptimalProblem(A, B, x0, xf, umax=-18051333120.873463 * scale,
                                          umin=-36033387539.211815 * scale)
    guess, _ = lp_guess(problem)
    assert len(guess.switch_times) == 0 and guess.final_time == pytest.approx(0.61075, rel=1e-4)
    sol = bangbang.solve(problem)
    assert sol.success and len(sol.switch_times) == 0, sol.message
    # one arc at umin: the same time in any units, to the shooting's accuracy
    assert sol.final_time == pytest.approx(0.6107638157633116, rel=1e-12)


@pytest.mark.parametrize("init", ["auto", "continuation"])
def test_a_start_on_the_switching_curve_needs_no_switch(init):
    # from (2, −2), u = +1 for exactly 2 s reaches the origin: no switch
    sol = bangbang.solve(bangbang.TimeOptimalProblem(*DOUBLE_INTEGRATOR, [2, -2], [0, 0]),
                         init=init)
    assert sol.success and len(sol.switch_times) == 0
    assert sol.final_time == pytest.approx(2.0, abs=1e-12)


def test_an_arc_below_the_time_resolution_is_never_certified():
    problem = bangbang.TimeOptimalProblem(*DOUBLE_INTEGRATOR, [2, -2], [0, 0])
    # the spurious near-solution that continuation used to certify: a last arc of 4.4e-7 s
    cert = bangbang.certify(problem, [1.0, -1.0], [2.00000044], 2.00000088)
    assert not cert.passed and any("time resolution" in r for r in cert.reasons)
    # the true optimum passes
    assert bangbang.certify(problem, [1.0], [], 2.0).passed


def test_an_unreachable_target_is_a_failed_solution_that_says_so():
    # x' = x + u from 2 to 0 with |u| <= 1: the mode grows faster than the control can pull
    sol = bangbang.solve(bangbang.TimeOptimalProblem([[1.0]], [1.0], [2.0], [0.0]))
    assert not sol.success and "unreachable" in sol.message
    assert sol.to_dict()["final_time"] is None  # valid JSON, no NaN
    # the same system from inside its reachable set, and with the growth helping: solved
    inside = bangbang.solve(bangbang.TimeOptimalProblem([[1.0]], [1.0], [0.5], [0.0]))
    assert inside.success and inside.final_time == pytest.approx(np.log(2.0), rel=1e-12)
    assert bangbang.solve(bangbang.TimeOptimalProblem([[1.0]], [1.0], [0.0], [1.01])).success


def test_an_unstable_spiral_beyond_its_null_controllable_region_is_said_unreachable():
    """x'' − 0.2 x' + 1.01 x = u (eigenvalues 0.1 ± i), |u| <= 1, to rest at 0: the region
    that can be brought to rest is bounded (about |b| umax / 0.1 = 10), so x0 = (100, 0) is
    out of it, while (1, 0) is solved.  The real-mode test cannot see a complex pair; the
    separating direction of the unstable pair, in reversed time, proves it."""
    A = [[0.1, 1.0], [-1.0, 0.1]]
    far = bangbang.solve(bangbang.TimeOptimalProblem(A, [0, 1], [100, 0], [0, 0]))
    assert not far.success and far.message.startswith("the target is unreachable: the 2 "
                                                      "unstable mode(s)")
    assert np.isnan(far.final_time)
    near = bangbang.solve(bangbang.TimeOptimalProblem(A, [0, 1], [1, 0], [0, 0]))
    assert near.success and near.certificate.scope == "global"


def test_one_signed_bounds_reach_what_short_times_reach():
    """x' = x + u with u in [0.5, 1] from 0 to 0.2: full thrust, e^T − 1 = 0.2, T = ln 1.2.
    The unreachability test took [0.5, 1] (the T → ∞ range of the mode) for every T and
    called this target unreachable; short times reach (0, 0.5) too (fuzz seeds 40, 258)."""
    problem = bangbang.TimeOptimalProblem([[1.0]], [1.0], [0.0], [0.2], umax=1.0, umin=0.5)
    assert bangbang.linear.reach.unreachable_reason(problem) is None
    sol = bangbang.solve(problem)
    assert sol.success, sol.message
    assert sol.final_time == pytest.approx(np.log(1.2), rel=1e-12)
    # beyond the bound's reach it is still refused: 1/λ·max(b u) = 1 < 2 whatever the time
    far = bangbang.TimeOptimalProblem([[1.0]], [1.0], [-3.0], [0.0], umax=1.0, umin=0.5)
    assert "unreachable" in bangbang.solve(far).message


def test_an_unreachable_target_from_the_command_line_is_exit_1_in_under_2_s(tmp_path, capsys):
    import time

    from bangbang.cli import main

    path = tmp_path / "unstable.toml"
    path.write_text('name = "unstable"\n[dynamics]\nA = [[1]]\nB = [1]\n'
                    '[boundary]\nx0 = [2]\nxf = [0]\n')
    start = time.perf_counter()
    assert main(["solve", str(path)]) == 1
    assert time.perf_counter() - start < 2.0  # no search: recognised up front
    assert "unreachable" in capsys.readouterr().out


def test_a_solve_stops_trying_starts_after_its_time_budget_and_says_so():
    # the heavily damped benchmark fails every start (an open issue): with no budget left
    # after the first start, the solve stops there instead of trying the other seven
    problem = bangbang.models.two_mass_spring(c=10)
    sol = bangbang.solve(problem, time_budget=1e-9)
    assert not sol.success and sol.init["attempts"] == 1
    assert "time budget of 1e-09 s" in sol.message and "raise `time_budget`" in sol.message
    assert sol.to_dict()["settings"]["time_budget"] == 1e-9


def test_a_long_start_is_interrupted_at_the_budget():
    """The two-mass spring with c = 100 (overdamped, certified in about 10 s): under a budget
    of 1 s the running start stops and says so.  (Fuzz seed 172, whose LP start ran 84 s
    against the 30 s budget, is now proven unreachable: tests/test_unreachable.py.)"""
    problem = bangbang.models.two_mass_spring(c=100)
    sol = bangbang.solve(problem, time_budget=1.0)
    assert not sol.success  # (no timing assertion: the message says the start was stopped)
    assert sol.stopped_by_budget
    assert "raise `time_budget`" in sol.message


def test_the_clock_never_decides_a_certificate_or_calls_a_target_unreachable():
    """Review findings: (1) the certificate's trial solve ran under the solve's deadline, and
    an expired deadline passed the weak extremal unrefuted; (2) the LP start turned the
    clock's OutOfTime into "no horizon reaches the target"; (3) a budget that ran out inside
    a nested solve raised instead of returning a failed Solution."""
    from bangbang.core.budget import OutOfTime, deadline
    from bangbang.solver.certificate import certify
    from bangbang.starts.lp import lp_guess
    from test_structure import SURFACE_A, SURFACE_B, SURFACE_BOUNDS, SURFACE_XF

    problem = bangbang.TimeOptimalProblem(SURFACE_A, SURFACE_B, [0, 0, 0, 0], SURFACE_XF,
                                          **SURFACE_BOUNDS)
    up, down = SURFACE_BOUNDS["umax"], SURFACE_BOUNDS["umin"]
    with deadline(0.0):
        verdict = certify(problem, [up, down, up, down], [0.0001770442730086628,
                          0.0006009596509408733, 1.2851732322312102], 15.409006467859193)
        assert not verdict.passed  # refuted as without the deadline
        with pytest.raises(OutOfTime):
            lp_guess(problem)
    for budget in (1e-6, 1e-3):
        sol = bangbang.solve(bangbang.models.hard_spring(), time_budget=budget)
        assert not sol.success and "time budget" in sol.message


def test_a_linearisation_at_the_target_that_cannot_be_solved_falls_back_to_the_start():
    """x' = x − x³ + u, |u| <= 1, from −2 to rest at 0: linearised at the target (x' = x + u)
    the start cannot leave −2, so the starts use the linearisation at x0 (it solved before the
    rest-point linearisation, and raised InputError "bad input" with it)."""
    model = bangbang.NonlinearModel("cubic drift", ["x"], "u", ["x - x**3 + u"], {}, [-2], [0])
    sol = bangbang.solve(model.problem())
    assert sol.success, sol.message
    # full thrust u = +1 throughout (x − x³ + 1 >= 0.6 on [−2, 0]): tf = ∫ dx / (x − x³ + 1)
    assert len(sol.switch_times) == 0 and sol.levels[0] == 1.0
    from scipy.integrate import quad

    assert sol.final_time == pytest.approx(quad(lambda x: 1 / (x - x**3 + 1), -2, 0)[0],
                                           rel=1e-8)


def test_growth_beyond_double_precision_is_named_in_the_failure():
    """Fuzz seed 63 (benchmarks/fuzz.py): a dense 5-state system with unstable modes; the
    target was built from an admissible control of 4.21 s (so it is reachable), where the
    transition maps grow by ~1e17 and x(tf) keeps no digit.  The failure says so.  (Seed 39,
    used here before, is in fact unreachable: its damped modes cannot be steered there.)"""
    from bangbang.linear.reach import RESOLVABLE_GROWTH, transition_growth

    A = [[2.989931314525315, -2.2063626740695645, -3.5178072239291405, -3.029962411209613,
          3.7336290778870374],
         [-1.4416878894489151, 1.8231151912669885, 2.1542223537434255, 1.737256717584578,
          -2.5584914944170807],
         [-1.398541918435687, 1.354657390278416, 2.4955054937743633, 1.874429373497612,
          -2.2778497447678414],
         [-1.322426516203244, 1.099982602446415, 1.9636457662114757, 1.8959151024452305,
          -1.8586601358777997],
         [1.0472853949392436, -0.9824420597263093, -1.4803538205569564, -1.138890395489536,
          2.1361303189973038]]
    B = [-0.8758137643772277, 2.9972064990170226, 1.267068015752489, -0.10014462055275056,
         -0.7815958236160777]
    xf = [-1.8336665060992716e+16, 1.113400637191546e+16, 1.0799546888909178e+16,
          9435266575538950.0, -7694932188297758.0]
    problem = bangbang.TimeOptimalProblem(A, B, np.zeros(5), xf, umax=2.298301856806737)
    solution = bangbang.solve(problem, init="lp")
    assert not solution.success
    assert transition_growth(problem, solution.final_time) > RESOLVABLE_GROWTH
    assert "correct digits, too few for the tolerance" in solution.message
    # a well-conditioned failure is not blamed on precision
    benchmark = bangbang.models.two_mass_spring()
    assert transition_growth(benchmark, 4.2) < 1e3
    failed = bangbang.solve(benchmark, bangbang.BangBang([1.0, -1.0], [2.0], 4.2), max_iter=1)
    assert not failed.success and "correct digits" not in failed.message


def test_arc_maps_do_not_depend_on_the_size_of_the_control():
    """``expm`` squares by the whole augmented matrix's norm: with ``B u ~ 1e9`` it returned
    ``e^{AΔt}`` with errors ~1e-9.  The drive column is exponentiated at unit size now."""
    from bangbang.linear.dynamics import LinearDynamics

    A = np.array([[-4.0, -0.5, 0.1], [-0.6, -2.2, 0.3], [0.2, 0.0, -1.0]])
    dynamics = LinearDynamics(A, [-1.1, 1.8, 0.4])
    durations = np.array([0.3, 1.7, 5.0])
    unit = dynamics.arc_maps(np.ones(3), durations)
    for size in (1e-12, 1e9):
        maps = dynamics.arc_maps(np.full(3, size), durations)
        np.testing.assert_allclose(maps[:, :3, :3], dynamics.transitions(durations),
                                   rtol=1e-13, atol=1e-15)
        np.testing.assert_allclose(maps[:, :3, 3], size * unit[:, :3, 3], rtol=1e-13)


def test_huge_units_find_the_same_optimum_as_unit_ones():
    """Fuzz seed 253 (three overdamped modes, both bounds positive, a moving start) in units
    of 1e12 and 1: the heuristic ranked a guess with a singular Jacobian first in the large
    units (its first Newton step is rounding noise), and the arcs' e^{AΔt} had errors ~1e-9;
    the solve ended uncertified at tf = 2.34 against the certified 2.129 in unit units."""
    A = [[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [-1.0, -6.877686034065032, -6.877686034065032]]
    x0 = np.array([-900266044.6936477, 1162512856.4072711, 985714584.2241825])
    xf = np.array([1094133660.4527373, 611960462.879011, -171008771.66305393])
    times = []
    for factor in (1.0, 1e-12):
        problem = bangbang.TimeOptimalProblem(A, [0.0, 0.0, 1.0], x0 * factor, xf * factor,
                                              umax=4555443773.989523 * factor,
                                              umin=3058453834.8237476 * factor)
        sol = bangbang.solve(problem)
        assert sol.success, sol.message
        times.append(sol.final_time)
    assert times[0] == pytest.approx(times[1], rel=1e-12)
    assert times[0] == pytest.approx(2.12908634, rel=1e-8)


@pytest.mark.parametrize("factor", [1.0, 1e12])
def test_the_combined_bvp_and_its_starts_in_tiny_units(factor):
    """Fuzz seed 198: a rigid body and three modes (7 states) in units of 1e-12, whose
    optimum has 7 switches (more than n - 1: the combined state and co-state BVP).  Three
    things were not scale invariant: the heuristic's rigid move (an absolute 1e-12 threshold
    called it none), the Newton singularity test (raw rcond 6.6e-24 from the BVP's mixed
    units), and the BVP's residual (its norm was all φ).  Certified in both units now."""
    from bangbang.starts.heuristic import heuristic_guesses

    data = json.loads((Path(__file__).parent / "data" / "fuzz_seed_198.json").read_text())
    problem = bangbang.TimeOptimalProblem(
        data["A"], data["B"], np.array(data["x0"]) * factor, np.array(data["xf"]) * factor,
        umax=data["umax"] * factor, umin=data["umin"] * factor)
    first = heuristic_guesses(problem)[0]
    assert first.final_time == pytest.approx(1.17269, rel=1e-5)  # the rigid-body time based
    sol = bangbang.solve(problem)
    assert sol.success and sol.certificate.scope == "global", sol.message
    assert len(sol.switch_times) == 7
    assert sol.final_time == pytest.approx(6.270931872256518, rel=1e-10)


@pytest.mark.parametrize("factor", [1.0, 1e-9])
def test_a_long_rigid_arc_converges_to_its_rounding_floor(factor):
    """A rigid body in rotated coordinates moved 52 in 197 s (the fuzz generator's unit-scale
    seed 36 with n <= 4): along the long arc the maps' offsets reach 4500 and the states 790,
    so x(tf) is only good to ~1e-9 while tol·‖xf − x0‖ asks 5e-11.  Newton met that in unit
    units by luck and stalled ("no decrease") in units of 1e-9; it now stops at the
    trajectory's rounding floor, and the certificate judges the result."""
    A = [[-0.5334880838056303, 0.4589411563715654], [-0.6201438498406956, 0.5334880838056303]]
    B = [1.0207568529840465, -0.5733807862349295]
    xf = np.array([-50.34117935730748, 11.971042281264548]) * factor
    umax = 0.4919896053242157 * factor
    sol = bangbang.solve(bangbang.TimeOptimalProblem(A, B, [0.0, 0.0], xf, umax=umax,
                                                     umin=-umax))
    assert sol.success and sol.certificate.scope == "global", sol.message
    assert sol.final_time == pytest.approx(196.949768975, rel=1e-10)
    assert sol.residual_norm <= 1e-9 * np.linalg.norm(xf)


@pytest.mark.parametrize("s", [1.0, 1e7])
def test_states_in_units_far_apart_keep_the_heuristic_ranking(s):
    """Review finding: with the states in units 1e14 apart every heuristic guess's raw
    Jacobian looked singular, so the ranking fell back to construction order although Newton
    (equilibrated) takes them.  The ranking is judged on the equilibrated Jacobian too."""
    from bangbang.starts.heuristic import heuristic_guesses

    base = bangbang.models.two_mass_spring()
    T = np.diag([s, 1.0, 1.0, 1.0 / s])
    problem = bangbang.TimeOptimalProblem(T @ base.A @ np.linalg.inv(T), T @ base.B,
                                          T @ base.x0, T @ base.xf, umax=1.0)
    assert heuristic_guesses(problem)[0].final_time == pytest.approx(
        heuristic_guesses(base)[0].final_time, rel=1e-12)
    sol = bangbang.solve(problem)
    assert sol.success and sol.init["method"] == "heuristic" and sol.init.attempts == 1
    assert sol.final_time == pytest.approx(4.21786651, rel=1e-8)  # the benchmark's time


def test_a_miss_in_a_state_of_small_units_is_not_hidden_by_the_norm():
    """The benchmark with x1 in units 1e-7 and v2 in units 1e7 (‖xf‖ = 1e7): a target moved
    in v2 by 1e-3 — 7e-11 of ‖xf‖, inside the norm's tolerance, but ten thousand times v2's
    own motion here — is not reached by the optimal control of the unmoved target, and the
    certificate says so state by state (a one-switch control at tf = 5.60 had been certified
    global this way, against the optimum's 4.22)."""
    from bangbang.solver.certificate import certify

    base = bangbang.models.two_mass_spring()
    T = np.diag([1e7, 1.0, 1.0, 1e-7])
    A, B = T @ base.A @ np.linalg.inv(T), T @ base.B
    exact = bangbang.TimeOptimalProblem(A, B, T @ base.x0, T @ base.xf, umax=1.0)
    sol = bangbang.solve(exact)
    assert sol.success
    moved = bangbang.TimeOptimalProblem(A, B, T @ base.x0, T @ base.xf + [0, 0, 0, 1e-3],
                                        umax=1.0)
    passed = certify(exact, sol.levels, sol.switch_times, sol.final_time)
    refused = certify(moved, sol.levels, sol.switch_times, sol.final_time)
    assert passed.passed and not refused.passed
    assert any("in state x4" in reason for reason in refused.reasons), refused.reasons


OSCILLATOR = (np.array([[0.0, 1.0], [-2.0, 0.0]]), np.array([0.0, 1.0]))


def _in_units(units, target):
    """The oscillator x'' + 2x = u from rest to ``target``, with x → diag(1/u, u)·x."""
    S = np.diag([1 / units, units])
    A, b = OSCILLATOR
    return bangbang.TimeOptimalProblem(S @ A @ np.linalg.inv(S), S @ b, [0, 0],
                                       S @ np.asarray(target, dtype=float))


@pytest.mark.parametrize("units", [1e5, 1e8])
@pytest.mark.parametrize("target", [[0.5, 0.0], [0.3, 0.4], [-1.2, 0.3]])
def test_an_oscillator_in_states_far_apart_is_certified_as_in_its_own_units(units, target):
    """States 1e10 to 1e16 apart: before the exponentials were balanced, the co-state BVP
    was solved in each state's units and H judged against ‖λ‖‖f‖, (0.5, 0) failed at 1e16
    ("the states grow by 1.4e16"), and with H judged by its own terms (-1.2, 0.3) came out
    with H = 0.17."""
    unit = bangbang.solve(_in_units(1.0, target))
    scaled = bangbang.solve(_in_units(units, target))
    assert unit.success and unit.certificate.scope == "global"
    assert scaled.success and scaled.certificate.scope == "global", scaled.message
    assert scaled.final_time == pytest.approx(unit.final_time, rel=1e-12)
    np.testing.assert_allclose(scaled.switch_times, unit.switch_times, rtol=1e-12)


def test_an_end_just_off_rest_is_held_in_no_units():
    """(0.3, 3e-9) is 3e-9 off rest for x'' + 2x = u: in states 1e10 apart ‖A xf + b u0‖₂
    was below 1e-9 of ‖A xf‖₂, the end counted as held, and the certificate's time bound
    taken from it was 60 times too small."""
    from bangbang.linear.reach import holding_controls

    for units in (1.0, 1e5):
        assert [side for side, _ in holding_controls(_in_units(units, [0.3, 3e-9]))] == ["start"]
        assert len(holding_controls(_in_units(units, [0.3, 0.0]))) == 2


def test_the_growth_over_the_horizon_is_the_same_in_any_units():
    from bangbang.linear.reach import transition_growth

    unit = transition_growth(_in_units(1.0, [1.0, 0.0]), 3.0)
    assert 1 <= unit < 3
    assert transition_growth(_in_units(1e8, [1.0, 0.0]), 3.0) == pytest.approx(unit, rel=1.0)
