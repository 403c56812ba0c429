"""Nonlinear systems: the hard spring, independent checks, safety of model text, robustness."""

import json
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import odeint, solve_ivp

import bangbang
from bangbang import InputError
from bangbang.analysis.residual import residual_vibration
from bangbang.cli import main
from bangbang.nonlinear.model import NonlinearModel
from bangbang.robust.augment import robustify

MODEL = bangbang.models.get("hard-spring")
EXAMPLE = Path(__file__).parents[1] / "examples" / "hard_spring.toml"


def hard_spring_rhs(params, u):
    m1, m2, k1, k2 = (params[k] for k in ("m1", "m2", "k1", "k2"))

    def rhs(t, x):
        d = x[0] - x[1]
        force = k1 * d + k2 * d**3
        return [x[2], x[3], (-force + u) / m1, force / m2]
    return rhs


def resimulate(control, params, method="LSODA"):
    """Integrate the equations of motion written out by hand, with another integrator: by
    default ODEPACK's LSODA (``odeint``, compiled: the Radau it replaces took 1.5 s a run
    with its Python stepping); bangbang's own arcs are DOP853."""
    x = np.zeros(4)
    edges = control.edges
    for level, start, end in zip(control.levels, edges[:-1], edges[1:], strict=True):
        if method == "LSODA":
            x = odeint(hard_spring_rhs(params, level), x, [start, end], tfirst=True,
                       rtol=1e-12, atol=1e-13, mxstep=100000)[-1]
        else:
            x = solve_ivp(hard_spring_rhs(params, level), (start, end), x, method=method,
                          rtol=1e-12, atol=1e-13).y[:, -1]
    return x


@pytest.fixture(scope="module")
def nominal():
    return bangbang.solve(MODEL.problem())


def test_hard_spring_from_the_default_guess(nominal):
    # no published values exist for this case (docs/nonlinear.md); checked independently below
    assert nominal.success, nominal.message
    assert len(nominal.switch_times) == 3 and nominal.certificate.scope == "local"
    assert nominal.residual_norm <= 1e-10
    assert nominal.final_time < bangbang.solve(bangbang.models.two_mass_spring()).final_time


def test_resimulation_with_another_integrator_lands_on_the_target(nominal):
    x = resimulate(nominal.control, MODEL.values())
    assert np.linalg.norm(x - np.array([1.0, 1.0, 0.0, 0.0])) < 1e-9  # LSODA at rtol 1e-12


def test_a_nonlinear_model_of_linear_equations_reproduces_the_linear_solver():
    linear_as_text = NonlinearModel(
        "linear", ["x1", "x2", "v1", "v2"], "u", ["v1", "v2", "-k*(x1-x2) + u", "k*(x1-x2)"],
        {"k": 1.0}, [0, 0, 0, 0], [1, 1, 0, 0])
    sol = bangbang.solve(linear_as_text.problem())
    exact = bangbang.solve(bangbang.models.two_mass_spring())
    np.testing.assert_allclose(sol.switch_times, exact.switch_times, atol=1e-9)
    np.testing.assert_allclose(sol.costate0, exact.costate0, atol=1e-7)


def test_a_python_function_is_traced(nominal):
    def rhs(x, u, p):
        d = x["x1"] - x["x2"]
        force = p["k1"] * d + p["k2"] * d**3
        return [x["v1"], x["v2"], (u - force) / p["m1"], force / p["m2"]]

    traced = NonlinearModel("traced", ["x1", "x2", "v1", "v2"], "u", rhs,
                            MODEL.defaults, [0, 0, 0, 0], ["d", "d", 0, 0])
    sol = bangbang.solve(traced.problem())
    np.testing.assert_allclose(sol.switch_times, nominal.switch_times, atol=1e-10)


def test_finite_differences_converge_too(nominal):
    sol = bangbang.solve(MODEL.problem(), jacobian="fd")
    assert sol.success
    np.testing.assert_allclose(sol.switch_times, nominal.switch_times, atol=1e-8)


def test_problem_file_gives_the_builtin_answer(capsys, nominal):
    code = main(["solve", str(EXAMPLE), "--json", "-"])
    data = json.loads(capsys.readouterr().out)
    assert code == 0 and data["certificate"]["scope"] == "local"
    np.testing.assert_allclose(data["switch_times"], nominal.switch_times, atol=1e-12)


def test_costates_satisfy_the_adjoint_equation(nominal):
    """λ from Φ^{-T} λ0 against a direct integration of x' = f(x, u), λ' = -(∂f/∂x)ᵀ λ
    together on the first arc, from x0 and λ0 (the state integrated here too, not read
    from the solution: 8 s before, when each right-hand side asked the solution for x(s))."""
    dyn = nominal.problem.dynamics
    n = len(nominal.problem.x0)
    u = float(nominal.levels[0])
    t = np.linspace(0, nominal.switch_times[0], 5)
    lam = nominal.costate(t)

    def joint(_s, y):
        x, costate = y[:n], y[n:]
        return np.concatenate([dyn.rhs(x, u), -dyn.jacobian(x, u).T @ costate])

    run = solve_ivp(joint, (0, t[-1]), np.concatenate([nominal.problem.x0, nominal.costate0]),
                    method="DOP853", rtol=1e-12, atol=1e-13, t_eval=t)
    np.testing.assert_allclose(run.y[n:].T, lam, atol=1e-8)
    np.testing.assert_allclose(run.y[:n].T, nominal.state(t), atol=1e-8)
    assert np.max(np.abs(nominal.switching_function(nominal.switch_times))) < 1e-9


BAD_MODELS = [
    (dict(rhs=["v1", "v2", "q + u", "0"]), "unknown name `q`"),
    (dict(rhs=["v1", "v2", "(x1 - ", "0"]), "syntax error"),
    (dict(rhs=["v1", "v2", "u**2", "0"]), "not affine in the control"),
    (dict(rhs=["v1", "v2", "sin(u)", "0"]), "not affine in the control"),
    (dict(rhs=["v1", "v2", "u"]), "one entry per state"),
    (dict(rhs=["v1", "v2", "__import__('os').system('true')", "0"]), "only the functions"),
    (dict(rhs=["v1", "v2", "x1.real", "0"]), "attribute access"),
    (dict(rhs=["v1", "v2", "(lambda: u)()", "0"]), "only the functions"),
    (dict(control="x1"), "used twice"),
    (dict(states=["x1", "x1", "v1", "v2"]), "distinct"),
]


@pytest.mark.parametrize(("change", "match"), BAD_MODELS, ids=[m for _, m in BAD_MODELS])
def test_bad_models(change, match):
    spec = dict(states=["x1", "x2", "v1", "v2"], control="u",
                rhs=["v1", "v2", "-(x1-x2) + u", "x1-x2"])
    spec.update(change)
    with pytest.raises(InputError, match=match):
        NonlinearModel("bad", spec["states"], spec["control"], spec["rhs"], {"k": 1.0},
                       [0, 0, 0, 0], [1, 1, 0, 0])


def test_injection_in_a_nonlinear_file_executes_nothing(capsys, tmp_path):
    marker = tmp_path / "pwned"
    text = EXAMPLE.read_text().replace(
        '"v1", "v2",', f"\"__import__('pathlib').Path('{marker}').touch()\", \"v2\",")
    path = tmp_path / "evil.toml"
    path.write_text(text)
    code = main(["solve", str(path)])
    err = capsys.readouterr().err
    assert code == 2 and "only the functions" in err and not marker.exists()


def test_conditions_command(capsys):
    assert main(["conditions", "hard-spring"]) == 0
    out = capsys.readouterr().out
    assert "φ = ∂H/∂u = lambda3/m1" in out and "lambda3' = -∂H/∂v1 = -lambda1" in out
    assert main(["conditions", "two-mass-spring", "--latex"]) == 0
    assert r"\varphi = \frac{\partial H}{\partial u}" in capsys.readouterr().out
    assert main(["conditions", "hub-appendages"]) == 2


def test_linear_and_nonlinear_models_both_state_their_conditions():
    from bangbang.core.contracts import SymbolicModel

    linear = bangbang.models.get("two-mass-spring")
    assert isinstance(linear, SymbolicModel) and linear.control_name == "u"
    conditions = dict(linear.conditions())
    assert conditions["switching function"] == "φ = ∂H/∂u = lambda3/m1"
    assert conditions["state"] == "v2' = c*v1/m2 - c*v2/m2 + k*x1/m2 - k*x2/m2"
    latex = dict(linear.conditions(latex=True))
    assert latex["transversality"] == r"H(t_f) = 0"
    assert not isinstance(bangbang.models.get("hub-appendages"), SymbolicModel)


@pytest.fixture(scope="module")
def robust_designs():
    return {p: bangbang.solve(robustify(MODEL.problem(), p)) for p in ("k1", "k2")}


@pytest.mark.parametrize("parameter", ["k1", "k2"])
def test_robust_nonlinear_designs(robust_designs, nominal, parameter):
    sol = robust_designs[parameter]
    assert sol.success, sol.message
    assert len(sol.switch_times) == 5 and sol.problem.robust.redundant_conditions == 2
    h = 1e-3
    params = MODEL.values()
    plus = resimulate(sol.control, {**params, parameter: params[parameter] + h})
    minus = resimulate(sol.control, {**params, parameter: params[parameter] - h})
    assert np.max(np.abs(plus - minus) / (2 * h)) < 1e-5  # insensitive to first order
    rows = residual_vibration(MODEL, sol.control, parameter, [1.2])
    rows_nominal = residual_vibration(MODEL, nominal.control, parameter, [1.2])
    assert rows_nominal[0].amplitude["x2"] >= 5 * rows[0].amplitude["x2"]


def test_nonlinear_residual_energy_is_the_model_energy(nominal):
    row = residual_vibration(MODEL, nominal.control, "k1", [1.2])[0]
    x = resimulate(nominal.control, {**MODEL.values(), "k1": 1.2}, method="DOP853")
    d = x[0] - x[1]
    energy = 0.5 * (x[2] ** 2 + x[3] ** 2) + 0.5 * 1.2 * d**2 + 0.25 * d**4
    assert row.energy == pytest.approx(energy, rel=1e-7)


def test_an_abnormal_nonlinear_extremal_is_named_but_not_certified():
    """x'' = −1.5x − x³ + u from rest to (1, 0): with u = +1 the energy ½v² + 0.75x² + x⁴/4 − x
    is 0 again at x = 1, the turning point, so one arc of tf = ∫₀¹ dx / sqrt(2x(1 − x)(1 + x/4
    + x²/4)) reaches it, with an abnormal multiplier only.  What a miss of the target is worth
    in time is bounded only for linear systems (docs/certificate.md): the certificate says
    what it found and proves nothing."""
    from scipy.integrate import quad

    from bangbang.solver.certificate import certify

    model = NonlinearModel("spring", ["x", "v"], "u", ["v", "-k*x - x**3 + u"], {"k": 1.5},
                           [0, 0], [1, 0])
    tf, error = quad(lambda x: 1 / np.sqrt(2 * (1 + x / 4 + x**2 / 4)), 0, 1, weight="alg",
                     wvar=(-0.5, -0.5))
    cert = certify(model.problem(), [1.0], [], tf)
    assert error < 1e-12 and cert.boundary_residual < 1e-9  # the arc does reach the target
    assert not cert.passed and not cert.abnormal
    assert cert.reasons[0].startswith("the only multipliers with the right signs are abnormal")


def test_a_spring_driven_beyond_its_first_reach_is_repaired_to_two_switches():
    """k = 2: one arc reaches only x ≈ 0.9, so the optimum pumps (levels −1, +1, −1).  The
    one-switch extremal has φ wrong from 2.576 s up to the last sample before tf; the pulse
    there is taken up to tf (repair), which gives the two-switch optimum; an independent
    re-simulation (LSODA) lands on the target."""
    model = NonlinearModel("spring", ["x", "v"], "u", ["v", "-k*x - x**3 + u"], {"k": 2.0},
                           [0, 0], [1, 0])
    sol = bangbang.solve(model.problem())
    assert sol.success and list(sol.levels) == [-1, 1, -1], sol.message
    x = np.array([0.0, 0.0])
    for level, a, b in zip(sol.levels, sol.control.edges[:-1], sol.control.edges[1:],
                           strict=True):
        x = odeint(lambda t, y, u=level: [y[1], -2 * y[0] - y[0]**3 + u], x, [a, b],
                   tfirst=True, rtol=1e-12, atol=1e-13)[-1]
    np.testing.assert_allclose(x, [1, 0], atol=1e-8)
