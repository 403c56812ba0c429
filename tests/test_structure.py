"""No guesses needed: degenerate structures, repair, continuation, random chains."""

import json
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp
from scipy.linalg import expm
from scipy.optimize import linprog

import bangbang
from bangbang.solver.continuation import continuation, sweep
from bangbang.solver.shooting import shoot

MODEL = bangbang.models.get("two-mass-spring")
D_STAR = (2 * np.pi / np.sqrt(2)) ** 2 / 2  # rigid-body time 2 sqrt(2d) = two periods


def reaches_target(problem, control, tol=1e-9):
    """DOP853 through each arc: an independent check of the boundary conditions."""
    x = problem.x0
    edges = control.edges
    for level, start, end in zip(control.levels, edges[:-1], edges[1:], strict=True):
        x = solve_ivp(lambda t, x, u=level: problem.A @ x + problem.B * u, (start, end), x,
                      method="DOP853", rtol=1e-12, atol=1e-13).y[:, -1]
    return np.linalg.norm(x - problem.xf) < tol


def reachable_on_a_grid(problem, horizon, steps=300):
    """Zero-order-hold LP feasibility: is the target reachable in `horizon`?"""
    M = np.zeros((problem.n + 1, problem.n + 1))
    M[: problem.n, : problem.n], M[: problem.n, problem.n] = problem.A, problem.B
    from scipy.linalg import expm

    E = expm(M * horizon / steps)
    Phi, Gamma = E[: problem.n, : problem.n], E[: problem.n, problem.n]
    columns = np.empty((problem.n, steps))
    column = Gamma
    for k in range(steps - 1, -1, -1):
        columns[:, k] = column
        column = Phi @ column
    target = problem.xf - expm(problem.A * horizon) @ problem.x0  # minus the free response
    scale = np.abs(columns).max(axis=1)
    result = linprog(np.zeros(steps), A_eq=columns / scale[:, None],
                     b_eq=target / scale, bounds=[(problem.umin, problem.umax)] * steps,
                     method="highs")
    return result.status == 0


@pytest.mark.parametrize("d", [0.1, 0.5, 2.0, 5.0, 9.7, 9.9, 10.1, 12.0, 20.0])
def test_displacement_sweep_points_need_no_guess(d):
    sol = bangbang.solve(MODEL.problem(d=d))
    assert sol.success, sol.message
    assert reaches_target(sol.problem, sol.control)


@pytest.mark.slow
def test_full_displacement_sweep():
    values = np.round(np.arange(0.1, 20.0001, 0.1), 10)
    assert all(s.success for s in (bangbang.solve(MODEL.problem(d=d)) for d in values))


def test_warm_started_sweep():
    values = np.round(np.arange(9.0, 11.0001, 0.1), 10)
    results = sweep(lambda d: MODEL.problem(d=d), values)
    assert all(s.success for s in results)
    tf = [s.final_time for s in results]
    assert np.all(np.diff(tf) > 0)  # farther takes longer


def test_exactly_degenerate_structure_is_certified_with_one_switch():
    sol = bangbang.solve(MODEL.problem(d=D_STAR), bangbang.BangBang([1, -1], [4.4], 8.9))
    assert sol.success and len(sol.switch_times) == 1
    assert "not unique" in sol.certificate.statement
    assert sol.final_time == pytest.approx(2 * np.sqrt(2 * D_STAR), abs=1e-10)
    # nothing reaches the target noticeably sooner on a fine grid
    assert not reachable_on_a_grid(sol.problem, 0.99 * sol.final_time)


@pytest.mark.parametrize(("x0", "switches"), [(2.7, 2), (4.4, 3), (7.3, 4), (13.7, 7)])
def test_oscillator_from_far_away_has_more_switches_than_states(x0, switches):
    """x'' + x = u from (x0, 0): the optimum has arcs of exactly π between its switches
    (Pontryagin et al. 1962, Ch. 1), more switches than n - 1 = 1: the combined state and
    co-state BVP is solved."""
    problem = bangbang.TimeOptimalProblem([[0, 1], [-1, 0]], [0, 1], [x0, 0], [0, 0])
    sol = bangbang.solve(problem)
    assert sol.success and len(sol.switch_times) == switches, sol.message
    np.testing.assert_allclose(np.diff(sol.switch_times), np.pi, atol=1e-9)
    assert reaches_target(problem, sol.control)
    assert not reachable_on_a_grid(problem, 0.98 * sol.final_time)


def test_a_user_structure_with_too_few_switches_is_never_passed_off_as_optimal():
    problem = bangbang.TimeOptimalProblem([[0, 1], [-1, 0]], [0, 1], [3, 0], [0, 0])
    extremal = shoot(problem, [1, -1], [2.6], 7.6)  # converges, to a wrong extremal
    sol = bangbang.solve(problem, bangbang.BangBang([1, -1], [2.6], 7.6))
    optimum = bangbang.solve(problem)
    assert extremal.converged and optimum.final_time < extremal.final_time
    # either refused, or repaired to the optimum's structure: never certified as it was
    assert not sol.success or (len(sol.switch_times) == len(optimum.switch_times) == 2
                               and sol.final_time == pytest.approx(optimum.final_time,
                                                                   rel=1e-12))


@pytest.mark.parametrize("name", ["two-mass-spring", "hard-spring"])
def test_init_continuation(name):
    problem = bangbang.models.get(name).problem()
    sol = bangbang.solve(problem, init="continuation")
    direct = bangbang.solve(problem)
    assert sol.success and sol.init["method"] == "continuation" and sol.init["steps"] >= 2
    np.testing.assert_allclose(sol.switch_times, direct.switch_times, atol=1e-9)


def test_continuation_in_a_stiffness_with_step_control():
    solution, path = continuation(lambda k: MODEL.problem(k=k), 1.0, 4.0)
    assert solution.success and path[-1][0] == 4.0
    direct = bangbang.solve(MODEL.problem(k=4.0))
    assert solution.final_time == pytest.approx(direct.final_time, abs=1e-10)


def chain(masses, springs, distance):
    count = len(masses)
    n = 2 * count
    A = np.zeros((n, n))
    A[:count, count:] = np.eye(count)
    for i, k in enumerate(springs):  # spring between masses i and i + 1
        for a, b in ((i, i + 1), (i + 1, i)):
            A[count + a, a] -= k / masses[a]
            A[count + a, b] += k / masses[a]
    B = np.zeros(n)
    B[count] = 1 / masses[0]
    xf = np.concatenate([np.full(count, distance), np.zeros(count)])
    return bangbang.TimeOptimalProblem(A, B, np.zeros(n), xf, name=f"chain of {count}")


@settings(max_examples=25)
@given(st.integers(1, 4).flatmap(lambda m: st.tuples(
    st.lists(st.floats(0.5, 2.0), min_size=m, max_size=m),
    st.lists(st.floats(0.5, 2.0), min_size=m - 1, max_size=m - 1),
    st.floats(0.2, 3.0))))
def test_random_chains_are_solved_and_every_success_is_right(case):
    masses, springs, distance = case
    problem = chain(masses, springs, distance)
    sol = bangbang.solve(problem)
    assert sol.success, sol.message  # every chain is solved and certified with no guess
    # a success is never a wrong answer: the target is reached (independent integrator),
    # the certificate holds, and no control on a fine grid gets there 3 % sooner
    assert sol.certificate.passed and reaches_target(problem, sol.control)
    assert not reachable_on_a_grid(problem, 0.97 * sol.final_time)
    assert len(sol.switch_times) == problem.n - 1 or "not unique" in sol.certificate.statement


def _chain(n):
    """n unit masses joined by unit springs, the force on the first, every mass moved by 1."""
    stiffness = 2 * np.eye(n) - np.eye(n, k=1) - np.eye(n, k=-1)
    stiffness[0, 0] = stiffness[-1, -1] = 1.0
    A = np.zeros((2 * n, 2 * n))
    A[:n, n:] = np.eye(n)
    A[n:, :n] = -stiffness
    B = np.zeros(2 * n)
    B[n] = 1.0
    return bangbang.TimeOptimalProblem(A, B, np.zeros(2 * n), np.r_[np.ones(n), np.zeros(n)])


def test_a_long_chain_is_continued_mode_by_mode_with_no_guess():
    sol = bangbang.solve(_chain(10))
    # 2n − 1 switches: the count of an oscillatory chain's optimum (benchmarks/chains.py)
    assert sol.success and sol.init["method"] == "modal-continuation"
    assert len(sol.switch_times) == 19 and sol.certificate.scope == "global"
    # independent check: the LP start alone finds the same optimum
    lp = bangbang.solve(_chain(10), init="lp")
    assert lp.success and abs(lp.final_time - sol.final_time) <= 1e-9 * sol.final_time


# fuzz seed 161 (benchmarks/fuzz.py --only 161): a target on a switching surface, reached by
# u = umax for 1.28439523 s then umin, T = 15.40822847; a start left two tiny arcs at t = 0
# (1.8e-4 s and 4.2e-4 s) whose φ is 3e-12 of ‖λ‖‖b‖, and that extremal passed as "global"
SURFACE_A = [[0.2091787229214201, 0.22771283139512355, -0.04538065728922425, -0.1970242598218818],
             [-0.13477743109076687, 0.029950013265550954, 0.24663140952145074,
              0.1582425147766679],
             [0.10652110760579404, 0.15825192045958347, 0.06862629578992506,
              0.03494254438035106],
             [0.12505590180365114, 0.3239674349761189, -0.09982802531403065,
              0.19123220411819358]]
SURFACE_B = [-0.8353584650912466, -0.6697865071856078, -0.7467016702720022, 1.408980908812071]
SURFACE_XF = [317.8765029786957, -42.34998208787123, 171.29058394250106, -83.5793228369179]
SURFACE_BOUNDS = dict(umax=4.221326217663898, umin=-3.525952372365827)


def test_tiny_leading_arcs_on_a_switching_surface_are_refuted():
    """The near-extremal with two tiny leading arcs is not certified (the structure without
    its weakest arc reaches the target sooner), and the solve returns the 1-switch optimum;
    the optimum is re-simulated with solve_ivp."""
    from bangbang.solver.certificate import certify

    problem = bangbang.TimeOptimalProblem(SURFACE_A, SURFACE_B, [0, 0, 0, 0], SURFACE_XF,
                                          **SURFACE_BOUNDS)
    up, down = SURFACE_BOUNDS["umax"], SURFACE_BOUNDS["umin"]
    # the converged near-extremal, as the LP start's combined BVP left it
    near = bangbang.BangBang([up, down, up, down], [0.0001770442730086628,
                             0.0006009596509408733, 1.2851732322312102], 15.409006467859193)
    verdict = certify(problem, near.levels, near.switch_times, near.final_time)
    assert verdict.boundary_residual < 1e-9 * np.linalg.norm(SURFACE_XF)  # it reaches xf
    assert not verdict.passed
    assert any("this extremal is not optimal" in r for r in verdict.reasons), verdict.reasons
    assert verdict.faster is not None and len(verdict.faster.switch_times) == 1
    sol = bangbang.solve(problem)
    assert sol.success and sol.certificate.scope == "global", sol.message
    assert sol.final_time == pytest.approx(15.40822847, abs=1e-7)
    np.testing.assert_allclose(sol.switch_times, [1.28439523], atol=1e-7)
    x = np.zeros(4)
    for level, (a, b) in zip(sol.levels, zip(sol.control.edges[:-1], sol.control.edges[1:],
                                             strict=True), strict=True):
        x = solve_ivp(lambda t, y, u=level: np.array(SURFACE_A) @ y + np.array(SURFACE_B) * u,
                      (a, b), x, method="DOP853", rtol=1e-12, atol=1e-10).y[:, -1]
    np.testing.assert_allclose(x, SURFACE_XF, rtol=1e-8, atol=1e-6)


def test_a_degenerate_extremal_is_judged_on_its_whole_arcs():
    """Fuzz seed 65: the constant control reaches the target (no switch: λ(0) is a 1-D
    family).  The member was chosen on the arcs' central 80 % only, and the one chosen had
    the wrong sign near t = 0; now the whole arc constrains it, and the optimum passes.  A
    grid LP (cont2discrete, 400 cells) cannot reach the target 1 % sooner."""
    from scipy.signal import cont2discrete

    A = np.array([[2.668673216754399, -0.6282965303069601],
                  [16.94017040642046, -2.7108949612540587]])
    b = np.array([0.3077417175498111, 2.4879995649344555])
    x0 = np.array([0.2152751079178865, 0.4490284820308649])
    xf = np.array([0.25391951490128967, 0.3324897910560022])
    umax = 1.1916456219936096
    sol = bangbang.solve(bangbang.TimeOptimalProblem(A, b, x0, xf, umax=umax))
    assert sol.success, sol.message
    assert len(sol.switch_times) == 0
    run = solve_ivp(lambda t, y: A @ y + b * sol.levels[0], (0, sol.final_time), x0,
                    method="DOP853", rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(run.y[:, -1], xf, atol=1e-9)
    cells, horizon = 400, 0.99 * sol.final_time
    Ad, Bd, *_ = cont2discrete((A, b[:, None], np.eye(2), np.zeros((2, 1))), horizon / cells)
    powers = [np.linalg.matrix_power(Ad, cells - 1 - k) @ Bd[:, 0] for k in range(cells)]
    G = np.column_stack(powers)
    free = np.linalg.matrix_power(Ad, cells) @ x0
    # min ε s.t. |G u − (xf − free)| <= ε, |u| <= umax
    cost = np.r_[np.zeros(cells), 1.0]
    A_ub = np.vstack([np.hstack([G, -np.ones((2, 1))]), np.hstack([-G, -np.ones((2, 1))])])
    b_ub = np.r_[xf - free, free - xf]
    lp = linprog(cost, A_ub=A_ub, b_ub=b_ub, bounds=[(-umax, umax)] * cells + [(0, None)])
    assert lp.status == 0 and lp.fun > 1e-6  # the target is out of reach at 0.99 tf


def test_modal_rows_separate_the_modes():
    """W A W⁻¹ is block diagonal (1×1 real, 2×2 for a complex pair) for the real left
    eigenvector basis the shooting falls back on."""
    A = np.array([[0.0, 1.0, 0.0], [-4.0, -0.2, 1.0], [0.0, 0.0, 0.7]])
    W = bangbang.TimeOptimalProblem(A, [0, 0, 1], [0, 0, 0], [1, 0, 0]).dynamics.modal_rows
    assert W is not None
    block = W @ A @ np.linalg.inv(W)
    # the real mode (0.7) decouples from the pair (−0.1 ± 2i)
    real = int(np.argmin(np.abs(np.diag(block) - 0.7)))
    others = [k for k in range(3) if k != real]
    assert np.allclose(block[real, others], 0, atol=1e-12)
    assert np.allclose(block[others, real], 0, atol=1e-12)
    assert bangbang.TimeOptimalProblem([[0, 1], [0, 0]], [0, 1], [0, 0],
                                       [1, 0]).dynamics.modal_rows is None  # defective


def test_an_unstable_system_whose_jacobian_looks_singular_is_shot_in_modes():
    """Fuzz seed 103 (unstable, huge scale): every start stopped at iteration 0 with
    "singular Jacobian (reciprocal condition 2.7e-43)"; in modal rows the step exists.  The
    solution is re-simulated with solve_ivp."""
    A = np.array([[6.467534618046582, -4.910221102584364, 6.415910393174151],
                  [-5.685049027634896, 4.1716937263075184, -4.881345124008207],
                  [-8.94496883091083, 6.250770737641413, -10.73696089328978]])
    b = np.array([-0.027921524548287956, 1.759708974721206, 1.5938564802635404])
    x0 = np.array([55784544.8825889, -1313896094.4557106, 1123427387.0160985])
    xf = np.array([6755541612.191342, -6675618654.314054, -6360262001.946021])
    sol = bangbang.solve(bangbang.TimeOptimalProblem(A, b, x0, xf, umax=10833978535.242458))
    assert sol.success, sol.message
    x = x0.copy()
    for level, (a, c) in zip(sol.levels, zip(sol.control.edges[:-1], sol.control.edges[1:],
                                             strict=True), strict=True):
        x = solve_ivp(lambda t, y, u=level: A @ y + b * u, (a, c), x, method="DOP853",
                      rtol=1e-12, atol=1e-3).y[:, -1]
    np.testing.assert_allclose(x, xf, rtol=1e-7, atol=1e-7 * np.linalg.norm(xf))



def test_a_refused_extremal_with_short_arcs_is_pruned_to_the_optimum():
    """Fuzz seed 125 (seven states, tiny units, a target on a switching surface: one arc of
    umin reaches it in the constructing control's 0.4491277789547305 s).  The generic starts
    converge to an extremal with three leading arcs of 0.1–0.5 ms whose φ only touches zero
    (refused: "not a simple zero"); without one of them the no-switch optimum is certified.
    The constructing control bounds tf from above independently."""
    data = json.loads((Path(__file__).parent / "data" / "fuzz_seed_125.json").read_text())
    problem = bangbang.TimeOptimalProblem(data["A"], data["B"], data["x0"], data["xf"],
                                          umax=data["umax"], umin=data["umin"])
    sol = bangbang.solve(problem)
    assert sol.success and sol.certificate.scope == "global", sol.message
    assert "pruned_arc" in sol.init and len(sol.switch_times) == 0
    assert sol.levels[0] == data["umin"]
    assert sol.final_time == pytest.approx(data["construct_time"], rel=1e-12)


@pytest.mark.parametrize("omega", [1.0, np.sqrt(2.0), 3.0])
def test_a_rest_to_rest_move_to_the_one_arc_turning_point_is_an_abnormal_optimum(omega):
    """x'' + ω²x = u from rest to (2/ω², 0): u = +1 for half a period, tf = π/ω (the largest x
    any control reaches by then is (1 − cos ωT)/ω², whose growth stops at T = π/ω).  φ ∝
    sin(ω(tf − t)) vanishes at 0 and tf and λ(tf) ⟂ f(tf), so no λ has H = 1 + λᵀf = 0: the
    multiplier is abnormal (λ0 = 0).  Both were refused ("no member of the family has the
    right signs"), and the nonlinear solves that start from such a linearisation ran on."""
    problem = bangbang.TimeOptimalProblem([[0, 1], [-omega**2, 0]], [0, 1], [0, 0],
                                          [2 / omega**2, 0])
    sol = bangbang.solve(problem)
    assert sol.success and sol.certificate.abnormal and sol.certificate.scope == "global"
    assert len(sol.switch_times) == 0
    assert sol.final_time == pytest.approx(np.pi / omega, rel=1e-12)
    assert reaches_target(problem, sol.control)
    assert not reachable_on_a_grid(problem, 0.99 * sol.final_time)
    assert sol.to_dict()["certificate"]["abnormal"] is True
    assert "tf is exact only to" in sol.certificate.statement


def test_an_abnormal_certificate_bounds_what_a_miss_of_the_target_is_worth():
    """An independent review's reproducers.  At an abnormal point the reachable set's boundary
    moves out at second order, so a target missed by 5e-9 can be reached 8e-5 s sooner
    (x'' + 2x = u to (1 − 5e-9, 0): the one-switch optimum at 2.2213598 against the one arc's
    2.2214415), and on a flatter boundary (3 states, a miss of 1.8e-8) 10 % sooner (a
    zero-order-hold control of 0.9·T reaches it to 4.5e-14).  Both were certified "global";
    the bound w ∫₀^Δ |φ| <= ‖λ(tf)‖·miss now refuses them."""
    from bangbang.solver.certificate import certify

    tf = np.pi / np.sqrt(2)
    near = bangbang.TimeOptimalProblem([[0, 1], [-2, 0]], [0, 1], [0, 0], [1 - 5e-9, 0])
    cert = certify(near, [1.0], [], tf)
    assert not cert.passed and any("second order" in r for r in cert.reasons)
    loose = bangbang.solve(near, bangbang.BangBang([1.0], [], tf), tol=1e-6)
    assert not (loose.success and loose.final_time > 2.2214)
    optimum = bangbang.solve(near)
    assert optimum.success and optimum.final_time < 2.22136
    A = [[-0.5207132063029867, 0.48620881253341164, -0.9453436829177714],
         [-1.0416329044197685, -0.9165689567233877, -1.1920704278976364],
         [0.6488847447177569, -1.7131771250989634, -1.8239255286712759]]
    b = [-1.2736390561838842, 0.2575073205628159, -1.0384107903883324]
    y = [1.0262346080188762, 1.1902753925865657, -1.4153947753976612]
    flat = bangbang.TimeOptimalProblem(A, b, [0, 0, 0], y)
    assert not certify(flat, [1.0], [], 9.310597410376221).passed
    assert reachable_on_a_grid(flat, 0.9 * 9.310597410376221, steps=2000)


def test_an_abnormal_multiplier_does_not_pass_a_one_arc_control_past_its_turning_point():
    """u = +1 from rest for 3π/2 ends at (1, −1) (ω = 1), but φ ∝ sin(tf − t) changes sign
    inside the arc: neither a normal nor an abnormal multiplier has the right signs (a switch
    reaches (1, −1) sooner)."""
    from bangbang.solver.certificate import certify

    problem = bangbang.TimeOptimalProblem([[0, 1], [-1, 0]], [0, 1], [0, 0], [1, -1])
    cert = certify(problem, [1.0], [], 1.5 * np.pi)
    assert not cert.passed and not cert.abnormal
    assert bangbang.solve(problem).final_time < 1.5 * np.pi


def test_a_normal_multiplier_next_to_an_abnormal_point_bounds_its_miss_too():
    """An independent review's reproducer: x'' + 2x = u with the switch 1e-6 s before the half
    period, and the target 5e-9 inside the end point (within the end-condition tolerance).
    ‖λ(tf)‖ = 3.8e5 there, so the miss is worth up to ~1e-3 s, and the target is reached
    9.6e-5 s sooner (the solver's own optimum, one switch at 2.2212959): the given control
    was certified "global" at tf = 2.8214392."""
    from bangbang.solver.certificate import certify

    problem = bangbang.TimeOptimalProblem([[0, 1], [-2, 0]], [0, 1], [0, 0],
                                          [0.49163349025085556, -1.5916425477016358])
    cert = certify(problem, [1.0, -1.0], [2.221439247637714], 2.821439247637714)
    assert not cert.passed and not cert.abnormal
    assert any("co-states are large" in r for r in cert.reasons)
    optimum = bangbang.solve(problem)
    assert optimum.success and optimum.final_time < 2.8214392 - 9e-5
    assert reaches_target(problem, optimum.control)


def _near_abnormal_in_units(units):
    """The near-abnormal control of the test above (switch 1e-5 of the half period early,
    target 5e-9 inside), with the states in units ``units²`` apart (x → diag(1/u, u)·x)."""
    from bangbang.solver.certificate import certify

    A0, b0 = np.array([[0, 1], [-2, 0.0]]), np.array([0, 1.0])
    t1 = np.pi / np.sqrt(2) * (1 - 1e-5)
    tf = t1 + 0.6
    reference = bangbang.TimeOptimalProblem(A0, b0, [0, 0], [1, 0])  # for its dynamics
    end = reference.dynamics.endpoint(np.zeros(2), [1.0, -1.0], [0, t1, tf], False)[0]
    lam = expm(-A0.T * tf) @ certify(bangbang.TimeOptimalProblem(A0, b0, [0, 0], end),
                                     [1.0, -1.0], [t1], tf).costate0
    target = end + 5e-9 * lam / np.linalg.norm(lam)
    S = np.diag([1 / units, units])
    scaled = bangbang.TimeOptimalProblem(S @ A0 @ np.linalg.inv(S), S @ b0, [0, 0], S @ target)
    return certify(scaled, [1.0, -1.0], [t1], tf)


@pytest.mark.parametrize("units", [1e8, 3e7])
def test_the_time_bound_does_not_overflow_in_badly_scaled_units(units):
    """A third review: at states 1e16 apart the bound's exp(‖A‖·1e-12·tf) overflowed, and
    `certify` raised OverflowError instead of giving a verdict."""
    _near_abnormal_in_units(units)


@pytest.mark.parametrize("units", [1e3, 1e5, 1e8])
def test_badly_scaled_states_near_an_abnormal_point_are_refused(units):
    """The near-abnormal control, 6e-5 s too slow, in states up to 1e16 apart: it was
    certified in units 1e10 apart (a known gap for a session), for three reasons, each
    tested in tests/test_scales.py: the end counted as held by ‖·‖₂ where it is 3e-9 off rest,
    H was judged against ‖λ‖‖f‖ (0.83 passed), and the co-state BVP lost λ's small
    component.  The verdict is now the one of unit coordinates, for the same reason."""
    unit = _near_abnormal_in_units(1.0)
    scaled = _near_abnormal_in_units(units)
    assert not unit.passed and not scaled.passed
    assert scaled.reasons[0].split(":")[0] == unit.reasons[0].split(":")[0], scaled.reasons


def test_a_start_moving_along_an_integrator_mode_is_not_held():
    """A review: A = T N T⁻¹ (N the double integrator, T = [[1, 0], [0.25, 1]]) from
    x0 = (2³¹, 2²⁹ + 1), which moves at speed 1: A x0 + b u0 has a row of 1 against
    |A||x0| = 1e9, passed as held by 9e-10, and a 3-times-too-slow extremal (tf = 2.5, the
    optimum 0.78388 = −2 + √7.75 in y = T⁻¹x) was certified global."""
    from bangbang.solver.certificate import certify

    problem = bangbang.TimeOptimalProblem([[-0.25, 1.0], [-0.0625, 0.25]], [0.0, 1.0],
                                          [2147483648.0, 536870913.0],
                                          [2147483648.9375, 536870913.234375])
    assert certify(problem, [-1.0, 1.0], [1.25], 2.5).scope == "local"


def _near_abnormal_target():
    """The single-input near-abnormal point of the tests above (a switch 1e-6 s before the
    oscillator's half period), whose optimum is 2.8213437 s."""
    return np.array([0.49163349025085556, -1.5916425477016358])


@pytest.mark.parametrize("inputs", ["parallel", "crossed"])
def test_two_inputs_next_to_an_abnormal_point_are_bounded_in_time(inputs):
    """A review: with two inputs the time bound was NaN, nothing refused, and controls that
    reach their targets 9.6e-5 s (parallel inputs, u1 = u2 = the one-input optimum reaches it
    sooner) and 6e-5 s (a support-function check, 30 digits) sooner were certified global."""
    from bangbang.solver.certificate import certify

    A = [[0, 1], [-2, 0.0]]
    if inputs == "parallel":
        problem = bangbang.TimeOptimalProblem(A, [[0, 0], [1, 1.0]], [0, 0],
                                              2 * _near_abnormal_target(), umax=[1, 1],
                                              umin=[-1, -1])
        verdict = certify(problem, [[1, 1], [-1, -1.0]], [2.221439247637714],
                          2.821439247637714)
    else:
        problem = bangbang.TimeOptimalProblem(A, [[0, 1e-5], [1, 0]], [0, 0],
                                              [0.49164755822974987, -1.5916616793415768],
                                              umax=[1, 1], umin=[-1, -1])
        verdict = certify(problem, [[1, -1], [1, 1], [-1, 1.0]],
                          [1.1107196238188575, 2.2214403583584486], 2.8214403583584486)
    assert not verdict.passed
    assert "could be worth more than" in verdict.reasons[0]


def test_a_target_line_next_to_an_abnormal_point_is_bounded_in_time():
    """A review: the line C x = d through the near-abnormal point is reached at 2.8213437,
    and a control reaching it at 2.8214392 was certified global (no bound for target sets)."""
    from bangbang.solver.certificate import certify

    problem = bangbang.TimeOptimalProblem(
        [[0, 1], [-2, 0.0]], [0, 1.0], [0, 0],
        target=([[-0.779902552459685, 0.6259009575538838]], [-1.379636808611263]))
    verdict = certify(problem, [1.0, -1.0], [2.221439247637714], 2.821439247637714)
    assert not verdict.passed and "could be worth more than" in verdict.reasons[0]


def test_an_arc_longer_than_the_sign_check_resolves_is_refused():
    """A review: one arc of 16 384 periods (and a bit) of x'' + x = u sampled at its cap of
    2^14 points, one period apart, so φ looked constant; certified global at tf = 102 945 s,
    where the same arc reaches the target at t = 1.03."""
    from bangbang.solver.certificate import certify

    tf = 2 * np.pi * 16384 * (1 + 1e-5)
    phase = tf % (2 * np.pi)
    problem = bangbang.TimeOptimalProblem([[0, 1], [-1, 0.0]], [0, 1.0], [0, 0],
                                          [1 - np.cos(phase), np.sin(phase)])
    verdict = certify(problem, [1.0], [], tf)
    assert not verdict.passed and "periods of the fastest mode" in verdict.reasons[0]
    assert certify(problem, [1.0], [], phase).passed


def test_a_start_drifting_beyond_the_controls_remaining_authority_is_not_held():
    """A second review: x'' + x-like rotation with b = (1, 1), bounds 1e7 ± 1, from a start
    that drifts at 0.025 (A x0 + b u0 = (0.018, −0.018) with u0 = 1e7): against the terms
    |b u0| = 1e7 that passed as held, and the extremal at tf = 0.06659 was certified global,
    where u = umax then umin reaches xf at 0.0046940 (50-digit arcs; also the constant
    u = 1e7 at 0.005).  The control's remaining authority there is 1."""
    problem = bangbang.TimeOptimalProblem([[0, 1], [-1, 0]], [1, 1],
                                          [10000000.018, -9999999.982],
                                          [10000000.01808977, -9999999.98209023],
                                          umax=10000001.0, umin=9999999.0)
    sol = bangbang.solve(problem)
    assert not sol.success or sol.certificate.scope == "local"


def test_a_control_that_waits_at_rest_first_is_refused_and_the_solve_drops_the_wait():
    """A third review: the double integrator with 0 <= u <= 1 (the start held at rest by the
    bound u = 0) waiting 1 s, then u = 1 to (0.5, 1): an abnormal multiplier fits it
    (λ0 = 0 on the waiting arc), and it passed "local" at twice the optimal time 1."""
    from bangbang.solver.certificate import certify

    problem = bangbang.TimeOptimalProblem([[0, 1], [0, 0.0]], [0, 1.0], [0, 0.0], [0.5, 1.0],
                                          umax=1.0, umin=0.0)
    verdict = certify(problem, [0.0, 1.0], [1.0], 2.0)
    assert not verdict.passed and "only holds the start at rest" in verdict.reasons[0]
    sol = bangbang.solve(problem, guess=bangbang.BangBang([0.0, 1.0], [1.0], 2.0))
    assert sol.success and sol.final_time == pytest.approx(1.0, rel=1e-12)
