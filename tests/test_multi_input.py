"""Several inputs and target sets: reference problems against independent computations.

The independent checks are written differently from the library: a zero-order-hold LP on a
uniform grid discretised by ``scipy.signal.cont2discrete`` (not our matrix exponentials), a
bisection on its horizon, and re-simulation of each control with ``solve_ivp``.
"""

import json
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import odeint, solve_ivp
from scipy.optimize import linprog
from scipy.signal import cont2discrete

import bangbang

ROOT = Path(__file__).resolve().parents[1]

# two unit masses, unit spring, a force on each mass (|u_j| <= umax_j), both moved by 1
A_TWO = np.array([[0, 0, 1, 0], [0, 0, 0, 1], [-1, 1, 0, 0], [1, -1, 0, 0]], dtype=float)
B_TWO = np.array([[0, 0], [0, 0], [1, 0], [0, 1]], dtype=float)


def grid_reachable(A, B, x0, umin, umax, horizon, cells, C=None, d=None):
    """Whether a zero-order-hold control on ``cells`` equal cells reaches the target
    (``x(T) = d`` for ``C = I``) at ``horizon``: a feasibility LP."""
    n, m = B.shape
    Ad, Bd, *_ = cont2discrete((A, B, np.eye(n), np.zeros((n, m))), horizon / cells)
    C = np.eye(n) if C is None else np.asarray(C, dtype=float)
    # x(T) = Ad^K x0 + sum_k Ad^(K-1-k) Bd u_k
    blocks, power = [], np.eye(n)
    for _ in range(cells):
        blocks.append(power @ Bd)
        power = Ad @ power
    G = C @ np.hstack(blocks[::-1])
    rhs = np.asarray(d, dtype=float) - C @ power @ x0
    bounds = [(lo, hi) for _ in range(cells) for lo, hi in zip(umin, umax, strict=True)]
    result = linprog(np.zeros(G.shape[1]), A_eq=G, b_eq=rhs, bounds=bounds, method="highs")
    return result.status == 0


def grid_minimum_time(A, B, x0, umin, umax, cells, low, high, **target):
    """The grid's minimum time by bisection (to 1e-6 relative)."""
    assert grid_reachable(A, B, x0, umin, umax, high, cells, **target)
    while high - low > 1e-6 * high:
        mid = 0.5 * (low + high)
        if grid_reachable(A, B, x0, umin, umax, mid, cells, **target):
            high = mid
        else:
            low = mid
    return high


def simulate(problem, control):
    """``x(tf)`` by an adaptive ODE solver, arc by arc (tight tolerances)."""
    x = np.array(problem.x0, dtype=float)
    edges = control.edges
    levels = np.asarray(control.levels).reshape(len(edges) - 1, -1)
    B = np.asarray(problem.B).reshape(problem.n, -1)
    for k in range(len(levels)):
        drive = B @ levels[k]
        result = solve_ivp(lambda t, y, drive=drive: problem.A @ y + drive,
                           (edges[k], edges[k + 1]), x, rtol=1e-12, atol=1e-13,
                           method="DOP853")
        x = result.y[:, -1]
    return x


@pytest.mark.parametrize("umax", [[1.0, 1.0], [1.0, 0.5], [0.3, 1.0]])
def test_two_forces_on_two_masses_against_a_fine_grid_lp(umax):
    problem = bangbang.TimeOptimalProblem(A_TWO, B_TWO, [0, 0, 0, 0], [1, 1, 0, 0], umax=umax)
    sol = bangbang.solve(problem)
    assert sol.success and sol.certificate.scope == "global", sol.message
    # the re-simulated control reaches the target (ODE tolerance 1e-12)
    np.testing.assert_allclose(simulate(problem, sol.control), problem.xf, atol=1e-8)
    umin = -np.asarray(umax)
    cells = 200
    grid_tf = grid_minimum_time(A_TWO, B_TWO, np.zeros(4), umin, umax, cells,
                                0.5 * sol.final_time, 1.5 * sol.final_time, d=[1, 1, 0, 0])
    # a grid control is a feasible control: never faster than the optimum (up to the
    # bisection's 1e-6), and O(h) slower (a few cells of h = tf/200 at the switches)
    assert grid_tf >= sol.final_time * (1 - 2e-6)
    assert grid_tf - sol.final_time < 3 * sol.final_time / cells


def test_equal_forces_switch_together_at_half_time():
    """Both masses driven alike never stretch the spring: each is a double integrator
    moved by 1 with |u| <= 1, tf = 2 with one simultaneous switch at 1 (the centre of mass
    accelerates at most at 1, so nothing is faster)."""
    problem = bangbang.TimeOptimalProblem(A_TWO, B_TWO, [0, 0, 0, 0], [1, 1, 0, 0])
    sol = bangbang.solve(problem)
    assert sol.success
    assert sol.final_time == pytest.approx(2.0, abs=1e-12)
    np.testing.assert_allclose(sol.switch_times, [1.0], atol=1e-12)
    np.testing.assert_array_equal(sol.levels, [[1, 1], [-1, -1]])


def test_unequal_bounds_json_has_each_inputs_switches():
    problem = bangbang.TimeOptimalProblem(A_TWO, B_TWO, [0, 0, 0, 0], [1, 1, 0, 0],
                                          umax=[1.0, 0.5])
    data = json.loads(bangbang.solve(problem).to_json())
    assert len(data["levels"]) == len(data["switch_times"]) + 1
    assert all(len(level) == 2 for level in data["levels"])
    first, second = data["inputs"]
    assert set(first["switch_times"]) | set(second["switch_times"]) == set(data["switch_times"])
    assert data["bounds"] == {"umin": [-1.0, -0.5], "umax": [1.0, 0.5]}
    # the weaker input switches once, at the symmetric midpoint tf / 2
    assert second["switch_times"] == pytest.approx([0.5 * data["final_time"]], abs=1e-12)
    assert len(first["switch_times"]) == 3


def test_decoupled_axes_take_the_slower_axis_time_and_flag_the_other_as_not_unique():
    """Two double integrators, one input each, moved by 1 and by 0.25: tf = 2·sqrt(1) = 2
    (the slower axis); the faster axis can use any control that arrives in time, so its
    switching function vanishes and the certificate must not claim uniqueness."""
    A = np.zeros((4, 4))
    A[0, 1] = A[2, 3] = 1.0
    B = np.array([[0, 0], [1, 0], [0, 0], [0, 1]], dtype=float)
    problem = bangbang.TimeOptimalProblem(A, B, [0, 0, 0, 0], [1, 0, 0.25, 0])
    sol = bangbang.solve(problem)
    assert sol.success, sol.message
    assert sol.final_time == pytest.approx(2.0, abs=1e-10)
    cert = sol.certificate
    assert cert.scope == "global-time"
    assert cert.singular_inputs == [1]
    assert "not that the control is unique" in cert.statement
    data = cert.to_dict()
    assert data["unique"] is False and data["singular_inputs"] == [2]
    np.testing.assert_allclose(simulate(problem, sol.control), problem.xf, atol=1e-8)


def test_free_final_velocity_closed_form():
    """Double integrator from rest to position d with free velocity, |u| <= umax: full
    thrust, tf = sqrt(2 d / umax), no switch; transversality makes λ2(tf) = 0."""
    d, umax = 3.0, 2.0
    problem = bangbang.TimeOptimalProblem([[0, 1], [0, 0]], [0, 1], [0, 0], [d, None],
                                          umax=umax)
    sol = bangbang.solve(problem)
    assert sol.success and sol.certificate.scope == "global", sol.message
    assert sol.final_time == pytest.approx(np.sqrt(2 * d / umax), rel=1e-12)
    assert len(sol.switch_times) == 0
    lam_final = bangbang.linear.dynamics.LinearDynamics(problem.A, problem.B).costate_transition(
        [sol.final_time])[0] @ sol.certificate.costate0
    assert abs(lam_final[1]) < 1e-12 * np.linalg.norm(lam_final)
    data = sol.to_dict()
    assert data["xf"] == [d, None] and data["target"] == {"C": [[1.0, 0.0]], "d": [d]}


def test_a_problem_with_free_entries_can_be_replaced():
    """``dataclasses.replace`` passes the target made of xf's free entries back with xf: that
    pair is one target, not two (it was refused as "give either `xf` or `target`")."""
    import dataclasses

    problem = bangbang.TimeOptimalProblem([[0, 1], [0, 0]], [0, 1], [0, 0], [1, None])
    faster = dataclasses.replace(problem, umax=2.0)
    assert faster.umax == 2.0 and np.isnan(faster.xf[1])
    assert bangbang.solve(faster).final_time == pytest.approx(1.0, rel=1e-12)  # sqrt(2 d/umax)
    model = bangbang.NonlinearModel("di", ["x", "v"], "u", ["v", "u"], {}, [0, 0], [1, None])
    moved = dataclasses.replace(model.problem(), umax=2.0)
    assert moved.umax == 2.0 and np.isnan(moved.xf[1])
    with pytest.raises(bangbang.InputError, match="not both"):  # a different target still is
        bangbang.TimeOptimalProblem([[0, 1], [0, 0]], [0, 1], [0, 0], [1, None],
                                    target=([[0, 1]], [0]))


def test_linear_target_manifold_closed_form():
    """Reach the line x + v = 1 from rest: full thrust, t²/2 + t = 1, tf = sqrt(3) - 1."""
    problem = bangbang.TimeOptimalProblem([[0, 1], [0, 0]], [0, 1], [0, 0],
                                          target=([[1, 1]], [1]))
    sol = bangbang.solve(problem)
    assert sol.success, sol.message
    assert sol.final_time == pytest.approx(np.sqrt(3) - 1, rel=1e-12)
    assert sol.certificate.multipliers.shape == (1,)


def test_two_masses_to_a_position_with_free_velocities_against_a_fine_grid_lp():
    """Both masses at 1, velocities free (one force on mass 1): fewer conditions, fewer
    switches than the rest-to-rest problem (3)."""
    B = B_TWO[:, :1]
    problem = bangbang.TimeOptimalProblem(A_TWO, B, [0, 0, 0, 0], [1, 1, None, None])
    sol = bangbang.solve(problem)
    assert sol.success and sol.certificate.scope == "global", sol.message
    assert len(sol.switch_times) < 3
    x_final = simulate(problem, sol.control)
    np.testing.assert_allclose(x_final[:2], [1, 1], atol=1e-8)
    cells = 200
    grid_tf = grid_minimum_time(A_TWO, B, np.zeros(4), [-1.0], [1.0], cells,
                                0.5 * sol.final_time, 1.5 * sol.final_time,
                                C=np.eye(4)[:2], d=[1, 1])
    assert grid_tf >= sol.final_time * (1 - 2e-6)
    assert grid_tf - sol.final_time < 3 * sol.final_time / cells


def test_a_wrong_partial_target_solution_is_not_certified():
    """A converged control that reaches the position but with λ(tf) not normal to the
    target set (a rest-to-rest control reaching the same point) fails transversality."""
    problem = bangbang.TimeOptimalProblem([[0, 1], [0, 0]], [0, 1], [0, 0], [1, None])
    rest_to_rest = bangbang.BangBang([1, -1], [1.0], 2.0)  # reaches (1, 0) at tf = 2
    cert = bangbang.certify(problem, rest_to_rest.levels, rest_to_rest.switch_times, 2.0)
    assert not cert.passed


def test_robust_to_the_stiffness_with_two_inputs():
    model = bangbang.LinearModel(
        "two forces", A=[[0, 0, 1, 0], [0, 0, 0, 1], ["-k", "k", 0, 0], ["k", "-k", 0, 0]],
        B=[[0, 0], [0, 0], [1, 0], [0, 1]], parameters={"k": 1.0}, x0=[0, 0, 0, 0],
        xf=[1, 1, 0, 0], umax=[1.0, 0.5])
    nominal = model.problem()
    sol = bangbang.solve(bangbang.robustify(nominal, ["k"]))
    assert sol.success, sol.message
    # the final state does not move to first order in k: a second-order error at ±δ
    errors = []
    for delta in (1e-2, 1e-3):
        shifted = [simulate(model.problem(k=1 + s), sol.control) - nominal.xf
                   for s in (delta, -delta)]
        errors.append(max(np.linalg.norm(e) for e in shifted))
    assert errors[1] < 0.02 * errors[0]  # O(δ²): a tenth of δ gives a hundredth


#: Fields at the rounding level: they must stay below the tolerance, not repeat their bits.
_ROUNDING_FIELDS = {"residual_norm", "max_abs_hamiltonian", "costate_residual",
                    "boundary_residual"}


def _assert_same_answer(now, before, where):
    """``now`` equals ``before`` in every string, integer and flag, and in every float to 1e-12
    of the size of the list it belongs to (rounding-level fields: both below 1e-12)."""
    if isinstance(before, dict):
        assert set(now) == set(before), where
        for key in before:
            if key == "solve_time":
                continue
            if key in _ROUNDING_FIELDS:
                assert now[key] <= 1e-12 and before[key] <= 1e-12, (where, key)
            elif key == "residual_history":
                # Newton's last step lands at the rounding floor, a step earlier or later
                # by the last bits: the iterates agree until the floor
                agree = [a for a in before[key] if a > 1e-9]
                assert now[key][:len(agree)] == pytest.approx(agree, rel=1e-6), (where, key)
                assert now[key][-1] <= 1e-12, (where, key)
            elif key in ("iterations", "trajectory_evaluations"):
                assert abs(now[key] - before[key]) <= 1, (where, key)
            else:
                _assert_same_answer(now[key], before[key], f"{where}/{key}")
    elif isinstance(before, list) and before and isinstance(before[0], float):
        scale = max(abs(v) for v in before)
        assert now == pytest.approx(before, rel=0, abs=1e-12 * max(scale, 1e-300)), where
    elif isinstance(before, float):
        assert now == pytest.approx(before, rel=1e-12, abs=1e-300), where
    else:
        assert now == before, where


def test_single_input_json_is_unchanged():
    """For one input every field is as before several inputs existed (stored from the
    commit before them): the same strings, flags and counts, every number to 12 digits of
    its scale, rounding-level residuals below 1e-12.  Until the machine changed this was bit
    for bit; on an AMD EPYC OpenBLAS picks other kernels than on the machine that stored it,
    and the numbers moved by 1-341 ulp (the benchmark's switch times by 1 ulp, the robust
    design's co-states by up to 5e-14 relative, and its Newton reached the rounding floor
    one step sooner), at the commit that stored them as much as now."""
    stored = json.loads((ROOT / "tests" / "data" / "single_input_solutions.json").read_text())
    problems = {
        "two-mass-spring": bangbang.models.two_mass_spring(),
        "double-integrator": bangbang.TimeOptimalProblem([[0, 1], [0, 0]], [0, 1], [0, 0],
                                                         [1, 0]),
        "robust-k": bangbang.robustify(bangbang.models.two_mass_spring(), ["k"]),
    }
    for name, problem in problems.items():
        _assert_same_answer(json.loads(bangbang.solve(problem).to_json()), stored[name], name)


def test_merged_controls_round_trip():
    first = bangbang.BangBang([1, -1, 1], [0.5, 1.5], 2.0)
    second = bangbang.BangBang([0.5, -0.5], [1.0], 2.0)
    merged = bangbang.BangBang.from_inputs([first, second])
    np.testing.assert_array_equal(merged.switch_times, [0.5, 1.0, 1.5])
    again = merged.input_controls()
    np.testing.assert_array_equal(again[0].switch_times, first.switch_times)
    np.testing.assert_array_equal(again[1].levels, second.levels)
    assert merged([0.25, 1.25]).tolist() == [[1.0, 0.5], [-1.0, -0.5]]
    assert merged.to_csv().splitlines()[0] == "start,end,level_1,level_2"


@pytest.mark.parametrize("name", ["two_forces.toml", "free_velocity.toml"])
def test_example_files_solve_from_the_command_line(name, capsys):
    from bangbang.cli import main

    assert main(["solve", str(ROOT / "examples" / name)]) == 0
    out = capsys.readouterr().out
    assert "SOLVED" in out


def test_two_link_robot_from_no_guess():
    """Two-link robot arm, two bounded joint torques (Luus 2000, Sec. 12.4.2; the model as in
    the PROPT guide and PSOPT's twolinkarm).  PSOPT's mesh refinement reports the minimum
    time approaching from above: 2.988660, 2.985042, 2.983629, 2.983021 (a comment in a copy
    of its example; the published optimum is not at hand).  The exact extremal must lie below
    all of them (a direct method's grid control is feasible, so never faster), by less than
    1e-3 (the refinements still move by 6e-4), with one switch of u1 and two of u2 (the
    structure that comment reports), and reach the target when re-simulated with an
    independent stiff integrator."""
    from bangbang.files.problem_file import load_problem_file

    problem = load_problem_file(ROOT / "examples" / "two_link_robot.toml").problem()
    sol = bangbang.solve(problem)
    assert sol.success and sol.certificate.scope == "local", sol.message
    first, second = sol.control.input_controls()
    assert (len(first.switch_times), len(second.switch_times)) == (1, 2)
    # 3 switches + tf against 4 end conditions, regular Jacobian: the reduced second-order
    # conditions prove a strict strong local minimum (Maurer & Osmolovskii 2004)
    assert sol.certificate.second_order["passed"] and sol.certificate.second_order["reduced"]
    mesh = [2.988660, 2.985042, 2.983629, 2.983021]
    assert sol.final_time < min(mesh)
    assert min(mesh) - sol.final_time < 1e-3
    x = np.array(problem.x0, dtype=float)
    edges = sol.control.edges
    for k, level in enumerate(sol.levels):
        x = odeint(lambda y, t, u=level: problem.dynamics.rhs(y, u), x,
                   [edges[k], edges[k + 1]], rtol=1e-11, atol=1e-12, mxstep=100000)[-1]
    np.testing.assert_allclose(x, problem.xf, atol=1e-7)  # LSODA (compiled) at rtol 1e-11


def test_nonlinear_several_inputs_conditions_and_bad_input():
    model = bangbang.NonlinearModel("two", ["x", "v"], ["u1", "u2"], ["v", "u1 + u2*x"],
                                    {}, [0, 0], [1, 0], umax=[1, 2])
    labels = [label for label, _ in model.conditions()]
    assert "switching function 1" in labels and "switching function 2" in labels
    problem = model.problem()
    assert problem.inputs == 2 and list(problem.umax) == [1.0, 2.0]
    with pytest.raises(bangbang.InputError, match="not affine in the control `u2`"):
        bangbang.NonlinearModel("bad", ["x", "v"], ["u1", "u2"], ["v", "u1 + u2**2"], {},
                                [0, 0], [1, 0])
    with pytest.raises(bangbang.InputError, match="one per input"):
        bangbang.NonlinearModel("bad", ["x", "v"], ["u1", "u2"], ["v", "u1 + u2"], {},
                                [0, 0], [1, 0], umax=[1, 2, 3])
    with pytest.raises(bangbang.InputError, match="distinct"):
        bangbang.NonlinearModel("bad", ["x", "v"], ["u", "u"], ["v", "u"], {}, [0, 0], [1, 0])


def test_nonlinear_target_set_closed_form(tmp_path):
    """The double integrator from rest to the unit circle x² + v² = 1, written as a
    nonlinear target: full thrust, t⁴/4 + t² = 1, tf = sqrt(2√2 − 2); λ(tf) ∥ ∇g."""
    text = """name = "to the circle"
[dynamics]
states = ["x", "v"]
control = "u"
rhs = ["v", "u"]
[boundary]
x0 = [0, 0]
[target]
expressions = ["x**2 + v**2 - 1"]
"""
    path = tmp_path / "circle.toml"
    path.write_text(text)
    problem = bangbang.load_problem_file(path).problem()
    sol = bangbang.solve(problem)
    assert sol.success, sol.message
    assert sol.final_time == pytest.approx(np.sqrt(2 * np.sqrt(2) - 2), rel=1e-12)
    assert len(sol.switch_times) == 0
    assert sol.to_dict()["target"] == {"expressions": ["x**2 + v**2 - 1"]}


def test_nonlinear_free_velocities_need_fewer_switches():
    """The hard spring to x1 = x2 = 1 with free velocities: two conditions, one switch; the
    re-simulated control reaches both positions."""
    model = bangbang.NonlinearModel(
        "hard spring, free velocities", ["x1", "x2", "v1", "v2"], "u",
        ["v1", "v2", "-(x1 - x2) - (x1 - x2)**3 + u", "(x1 - x2) + (x1 - x2)**3"], {},
        [0, 0, 0, 0], [1, 1, None, None])
    problem = model.problem()
    sol = bangbang.solve(problem)
    assert sol.success, sol.message
    assert len(sol.switch_times) == 1
    rest_to_rest = bangbang.solve(bangbang.models.hard_spring()).final_time
    assert sol.final_time < rest_to_rest  # a looser target is reached sooner
    x = np.zeros(4)
    edges = sol.control.edges
    for k, level in enumerate(sol.levels):
        x = odeint(lambda y, t, u=level: problem.dynamics.rhs(y, u), x,
                   [edges[k], edges[k + 1]], rtol=1e-11, atol=1e-12, mxstep=100000)[-1]
    np.testing.assert_allclose(x[:2], [1, 1], atol=1e-7)


@pytest.mark.parametrize("beta", [1e-6, 1e6])
def test_singular_input_detection_does_not_depend_on_units(beta):
    """The decoupled axes again, with the second axis in other units (x → β x): the same
    control, the same tf and the same verdict (review finding: a test in ‖λ‖‖b_j‖ changed
    with the units; φ_j·(umax_j − umin_j) is in H's own unit)."""
    A = np.zeros((4, 4))
    A[0, 1] = A[2, 3] = 1.0
    B = np.array([[0, 0], [1, 0], [0, 0], [0, 1]], dtype=float)
    T = np.diag([1.0, 1.0, beta, beta])
    plain = bangbang.TimeOptimalProblem(A, B, [0, 0, 0, 0], [1, 0, 0.25, 0])
    scaled = bangbang.TimeOptimalProblem(T @ A @ np.linalg.inv(T), T @ B, [0, 0, 0, 0],
                                         T @ np.array([1, 0, 0.25, 0]))
    first, second = bangbang.solve(plain), bangbang.solve(scaled)
    assert first.success and second.success, second.message
    assert second.final_time == pytest.approx(first.final_time, rel=1e-10)
    assert second.certificate.scope == first.certificate.scope == "global-time"
    assert second.certificate.singular_inputs == first.certificate.singular_inputs == [1]


@pytest.mark.parametrize("umax", [[1.0, 1.0], [1.0, 0.5], [0.3, 1.0]])
def test_rigid_body_bound_is_a_lower_bound(umax):
    """The centre of mass (x1 + x2)/2 accelerates at most at (u1max + u2max)/2: a double
    integrator moved by 1 from rest, the bound the quick LP start stays below; it is the
    minimum time itself when the spring need not stretch (equal forces)."""
    from bangbang.starts.lp import rigid_body_bound

    problem = bangbang.TimeOptimalProblem(A_TWO, B_TWO, [0, 0, 0, 0], [1, 1, 0, 0], umax=umax)
    bound = rigid_body_bound(problem)
    a = 0.5 * sum(umax)
    assert bound == pytest.approx(2 * np.sqrt(1 / a), rel=1e-12)
    tf = bangbang.solve(problem).final_time
    assert bound <= tf * (1 + 1e-12)
