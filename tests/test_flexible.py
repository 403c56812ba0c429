"""The hub with two appendages: modal data against an independent finite-element model,
closed forms, the designs for rigid + N modes and their residual vibration."""

import itertools
import math

import numpy as np
import pytest
from scipy.linalg import eigh

import bangbang
from bangbang import InputError, design_sequence
from bangbang.models.hub_appendages import clamped_free_roots, mode_shape

MODEL = bangbang.models.get("hub-appendages")
DEFAULTS = MODEL.values()


def fe_frequencies(r=0.5, Jh=5.0, L=5.0, rho=0.5, EI=100.0, elements=80):
    """Hub + two beams of Hermite-cubic Euler–Bernoulli elements, written independently."""
    h = L / elements
    g, gw = np.polynomial.legendre.leggauss(6)
    size = 1 + 2 * elements
    M = np.zeros((size, size))
    K = np.zeros((size, size))
    M[0, 0] = Jh + 2 * rho * ((r + L) ** 3 - r**3) / 3
    for e in range(elements):
        xi = 0.5 * (g + 1)
        x, w = e * h + h * xi, 0.5 * gw * h
        N = np.array([1 - 3 * xi**2 + 2 * xi**3, h * (xi - 2 * xi**2 + xi**3),
                      3 * xi**2 - 2 * xi**3, h * (-(xi**2) + xi**3)])
        N2 = np.array([-6 + 12 * xi, h * (-4 + 6 * xi), 6 - 12 * xi, h * (-2 + 6 * xi)]) / h**2
        dofs = [2 * e - 1, 2 * e, 2 * e + 1, 2 * e + 2]  # node 0 is clamped to the hub
        for a in range(4):
            if dofs[a] < 1:
                continue
            M[0, dofs[a]] += 2 * rho * np.sum(w * (r + x) * N[a])
            M[dofs[a], 0] = M[0, dofs[a]]
            for b in range(4):
                if dofs[b] >= 1:
                    M[dofs[a], dofs[b]] += 2 * rho * np.sum(w * N[a] * N[b])
                    K[dofs[a], dofs[b]] += 2 * EI * np.sum(w * N2[a] * N2[b])
    return np.sqrt(np.maximum(eigh(K, M, eigvals_only=True), 0.0))


def test_frequencies_agree_with_finite_elements():
    ours = MODEL.modal(DEFAULTS, 10)["frequencies"]
    fe = fe_frequencies()
    np.testing.assert_allclose(ours[1:6], fe[1:6], rtol=1e-3)  # the issue asks for 0.1 %
    assert ours[0] == 0.0


@pytest.mark.parametrize("params", [{"Jh": 20.0}, {"EI": 50.0, "L": 4.0}, {"r": 0.0}])
def test_frequencies_agree_with_finite_elements_for_other_data(params):
    ours = MODEL.modal(MODEL.values(params), 10)["frequencies"]
    merged = {**DEFAULTS, **params}
    structure = {k: merged[k] for k in ("r", "Jh", "L", "rho", "EI")}
    np.testing.assert_allclose(ours[1:6], fe_frequencies(**structure)[1:6], rtol=1e-3)


def test_frequencies_converge_from_above_as_modes_are_added():
    table = [MODEL.modal(DEFAULTS, m)["frequencies"][1:4] for m in (3, 5, 8, 12)]
    for coarse, fine in itertools.pairwise(table):
        assert np.all(fine <= coarse + 1e-9)  # Rayleigh–Ritz: upper bounds that decrease
    assert np.all(np.abs(table[-1] - table[-2]) < np.abs(table[1] - table[0]))


def test_a_clamped_hub_gives_the_cantilever_frequencies():
    omega = MODEL.modal(MODEL.values({"Jh": 1e9}), 10)["frequencies"]
    roots = np.array(clamped_free_roots(3))
    cantilever = roots**2 / 5.0**2 * math.sqrt(100.0 / 0.5)  # (βL)²/L² sqrt(EI/ρ)
    np.testing.assert_allclose(omega[1:4], cantilever, rtol=1e-6)


def test_mode_shapes_are_normalised_and_stable():
    s = np.linspace(0, 1, 200001)
    for z in clamped_free_roots(10):
        phi = mode_shape(z, s)
        assert np.trapezoid(phi**2, s) == pytest.approx(1.0, abs=1e-7)  # ∫φ² dx = L
        assert np.trapezoid(s * phi, s) == pytest.approx(2 / z**2, abs=1e-7)  # ∫xφ = 2L²/β²
        assert abs(phi[-1]) == pytest.approx(2.0, abs=1e-9)  # |φ(L)| = 2 for every mode


def test_participation_sign_convention_and_mass_normalisation():
    data = MODEL.modal(DEFAULTS, 10)
    assert np.all(data["participation"] >= 0)
    Phi, M = data["vectors"], data["M"]
    np.testing.assert_allclose(Phi.T @ M @ Phi, np.eye(11), atol=1e-10)


def test_rigid_design_is_the_closed_form():
    sol = bangbang.solve(MODEL.problem(modes=0))
    J = MODEL.modal(DEFAULTS)["inertia"]
    tf = 2 * math.sqrt(math.radians(90.0) * J / 5.0)  # tf = 2 sqrt(θf J / umax)
    assert sol.success and sol.final_time == pytest.approx(tf, rel=1e-12)
    assert sol.switch_times == pytest.approx([tf / 2], rel=1e-12)


@pytest.fixture(scope="module")
def designs():
    return design_sequence(MODEL, max_modes=10)


def test_all_ten_modes_are_certified_and_where_the_2n_plus_1_rule_holds(designs):
    for d in designs:
        sol = d["solution"]
        assert sol.success, (d["modes"], sol.message)
        assert sol.residual_norm <= 1e-10
        # edges stay strictly ordered even where arcs are milliseconds long
        assert np.all(np.diff(sol.control.edges) > 1e-3)
    counts = [len(d["solution"].switch_times) for d in designs]
    # 2N + 1 switches for N <= 8 and N = 10; N = 9 needs 21 (two more than the rule)
    assert counts == [1, 3, 5, 7, 9, 11, 13, 15, 17, 21, 21]
    ten = designs[10]
    assert ten["evaluation"]["residual_energy"] < 1e-20  # the full model is the design model
    # switches crowd around mid-maneuver and arcs get short
    last = designs[-1]["solution"]
    assert last.control.durations.min() < 5e-3
    assert reaches_the_target_by_integration(last)
    assert np.all(np.abs(last.switch_times - last.final_time / 2) < 0.3)


@pytest.mark.slow  # ~2 s each: two full ten-mode sequences for other data
@pytest.mark.parametrize("params", [{"EI": 80.0}, {"Jh": 10.0}])
def test_all_ten_modes_for_data_where_a_mode_costs_almost_no_time(params):
    """Some modes add ~1e-9 s: the dual start is degenerate and needs its retries."""
    designs = design_sequence(MODEL, params, max_modes=10)
    assert len(designs) == 11
    for d in designs:
        assert d["solution"].success, (d["modes"], d["solution"].message)
    tf = [d["solution"].final_time for d in designs]
    assert all(b >= a - 1e-12 for a, b in itertools.pairwise(tf))
    assert reaches_the_target_by_integration(designs[-1]["solution"])


def test_table6_residual_energy_falls_100_fold(designs):
    energy = [d["evaluation"]["residual_energy"] for d in designs]
    assert energy[0] >= 100 * energy[2]
    tf = [d["solution"].final_time for d in designs]
    assert all(b >= a - 1e-12 for a, b in itertools.pairwise(tf))  # more modes, slower


def test_evaluation_agrees_with_an_independent_resimulation(designs):
    """Apply the N = 2 design to the full model with solve_ivp in physical coordinates."""
    from scipy.integrate import solve_ivp

    control = designs[2]["solution"].control
    M, K, b = MODEL.matrices(DEFAULTS, 10)
    Minv = np.linalg.inv(M)
    size = len(b)

    def rhs(t, y, u):
        q, v = y[:size], y[size:]
        return np.concatenate([v, Minv @ (b * u - K @ q)])

    y = np.zeros(2 * size)
    edges = control.edges
    for level, start, end in zip(control.levels, edges[:-1], edges[1:], strict=True):
        y = solve_ivp(rhs, (start, end), y, args=(level,), method="DOP853", rtol=1e-11,
                      atol=1e-12).y[:, -1]
    q, v = y[:size], y[size:]
    energy_total = 0.5 * v @ M @ v + 0.5 * q @ K @ q
    evaluation = designs[2]["evaluation"]
    assert math.degrees(q[0]) - 90.0 == pytest.approx(evaluation["attitude_error_deg"],
                                                      abs=1e-6)
    # all the energy left is vibration (the rigid mode is at rest): same number
    assert energy_total == pytest.approx(evaluation["residual_energy"], rel=1e-5)


def reaches_the_target_by_integration(solution):
    """DOP853 through the 22-state design model: independent of the closed-form arcs."""
    from scipy.integrate import solve_ivp

    problem = solution.problem
    x = problem.x0
    edges = solution.control.edges
    for level, start, end in zip(solution.levels, edges[:-1], edges[1:], strict=True):
        x = solve_ivp(lambda t, y, u=level: problem.A @ y + problem.B * u, (start, end), x,
                      method="DOP853", rtol=1e-12, atol=1e-13).y[:, -1]
    return np.linalg.norm(x - problem.xf) < 1e-8 * np.linalg.norm(problem.xf)


@pytest.mark.slow  # ~2 s: the fine-grid LP over all ten modes, the slow path on purpose
def test_lp_start_alone_cross_checks_the_ten_mode_design(designs):
    sol = bangbang.solve(MODEL.problem(modes=10), init="lp")
    assert sol.success and len(sol.switch_times) == 21
    np.testing.assert_allclose(sol.switch_times, designs[10]["solution"].switch_times,
                               atol=1e-9)


@pytest.mark.parametrize(
    ("params", "modes", "match"),
    [
        ({"L": 0.0}, 2, "`L` must be positive"),
        ({"Jh": -1.0}, 2, "`Jh` must be positive"),
        ({"EI": 0.0}, 2, "`EI` must be positive"),
        ({"rho": -0.5}, 2, "`rho` must be positive"),
        ({"r": -0.1}, 2, "`r` must be non-negative"),
        ({"umax": 0.0}, 2, "`umax` must be positive"),
        ({"theta_f": 0.0}, 2, "non-zero"),
        ({"mass": 1.0}, 2, "unknown parameter `mass`"),
        ({}, 11, "`modes` must be in 0 … 10"),
        ({}, -1, "`modes` must be in 0 … 10"),
    ],
)
def test_bad_input(params, modes, match):
    with pytest.raises(InputError, match=match):
        MODEL.problem(params, modes=modes)


def test_solve_of_a_modal_problem_continues_over_the_modes_by_itself():
    hub = bangbang.models.get("hub-appendages")
    sol = bangbang.solve(hub.problem(modes=4))
    assert sol.success and sol.init["method"] == "continuation" and sol.init["steps"] == 4
    designed = design_sequence(hub, max_modes=4)[-1]["solution"]
    # the same optimum as the designer's, to the shooting's accuracy
    np.testing.assert_allclose(sol.switch_times, designed.switch_times, rtol=0, atol=1e-9)
    # other starts still run when asked for
    assert bangbang.solve(hub.problem(modes=1), init="lp").init["method"] != "continuation"


def test_the_continuations_answer_is_its_last_step_with_a_full_certificate():
    """``solve`` returns the continuation's last design as it is (not shot and certified a
    second time), and the intermediate designs skip the weak-arc trial: the answer's
    certificate must still be the one a fresh, complete certification gives."""
    from bangbang.solver.certificate import intermediate_designs

    problem = bangbang.models.get("hub-appendages").problem(modes=5)
    sol = bangbang.solve(problem)
    assert sol.problem is problem and sol.init["method"] == "continuation"
    fresh = bangbang.certify(problem, sol.levels, sol.switch_times, sol.final_time)
    assert sol.certificate.passed and fresh.passed and fresh.scope == sol.certificate.scope
    assert fresh.sign_margin == sol.certificate.sign_margin
    # the context is undone on exit, and leaves the verdict on a refutable extremal alone
    # outside it (the surface problem of test_structure: two tiny leading arcs)
    from test_structure import SURFACE_A, SURFACE_B, SURFACE_BOUNDS, SURFACE_XF

    surface = bangbang.TimeOptimalProblem(SURFACE_A, SURFACE_B, [0, 0, 0, 0], SURFACE_XF,
                                          **SURFACE_BOUNDS)
    up, down = SURFACE_BOUNDS["umax"], SURFACE_BOUNDS["umin"]
    near = ([up, down, up, down], [0.0001770442730086628, 0.0006009596509408733,
                                   1.2851732322312102], 15.409006467859193)
    with intermediate_designs():
        assert bangbang.certify(surface, *near).faster is None  # no trial inside
    assert bangbang.certify(surface, *near).faster is not None


def test_design_sequence_without_evaluation_gives_the_same_designs():
    """``evaluate=False`` (what ``solve`` uses) skips only the full-model evaluation."""
    hub = bangbang.models.get("hub-appendages")
    full = bangbang.design_sequence(hub, None, max_modes=2)
    bare = bangbang.design_sequence(hub, None, max_modes=2, evaluate=False)
    assert [d["evaluation"] for d in bare] == [None] * 3
    assert all(d["evaluation"]["residual_energy"] >= 0 for d in full)
    for a, b in zip(full, bare, strict=True):
        assert np.array_equal(a["solution"].switch_times, b["solution"].switch_times)


def test_modal_data_is_shared_by_instances_and_bounded():
    """The CLI builds a fresh model per call: the modal data (5 ms for 10 modes) is cached per
    parameter set for every instance, and only for the most recent sets."""
    import importlib

    hub_appendages = importlib.import_module("bangbang.models.hub_appendages")
    first, second = bangbang.models.get("hub-appendages"), bangbang.models.get("hub-appendages")
    assert first is not second
    assert first.modal(first.values()) is second.modal(second.values())
    for k in range(hub_appendages._MODAL_CACHE_SIZE + 5):
        first.modal(first.values({"EI": 50.0 + k}), 2)
    assert len(hub_appendages._MODAL_CACHE) == hub_appendages._MODAL_CACHE_SIZE
    changed = first.modal(first.values({"EI": 123.0}), 2)["frequencies"]
    assert changed[1] != second.modal(second.values(), 2)["frequencies"][1]


def test_the_continuations_answer_reports_the_callers_settings():
    """Review finding: the answer returned as it is kept the nested quick attempt's settings
    (max_iter 15 in the JSON for a solve asked with 80)."""
    sol = bangbang.solve(bangbang.models.get("hub-appendages").problem(modes=3), max_iter=80)
    assert sol.init["method"] == "continuation"
    assert sol.to_dict()["settings"]["max_iter"] == 80
