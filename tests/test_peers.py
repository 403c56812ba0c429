"""The peer methods of the comparison (docs/performance.md) against the certified answer."""

import numpy as np

import bangbang
from bangbang.analysis.direct import compare, fsolve_shooting, lp_bisection
from bangbang.core.control import BangBang


def test_lp_bisection_is_never_faster_and_within_its_grid():
    """A zero-order-hold grid control is feasible, so the LP's time cannot beat the
    optimum; with 200 cells it is within a cell of it."""
    problem = bangbang.models.two_mass_spring()
    optimum = bangbang.solve(problem)
    found = lp_bisection(problem, cells=200)
    assert found["success"]
    assert optimum.final_time - 1e-9 <= found["final_time"] <= optimum.final_time * (1 + 1 / 200)
    assert len(found["switch_times"]) == 3
    np.testing.assert_allclose(found["switch_times"], optimum.switch_times,
                               atol=2 * found["final_time"] / 200)


def test_fsolve_shooting_finds_the_certified_switch_times():
    problem = bangbang.models.two_mass_spring()
    optimum = bangbang.solve(problem)
    nudged = BangBang(optimum.levels, optimum.switch_times * 1.01, optimum.final_time * 1.01)
    found = fsolve_shooting(problem, nudged)
    assert found["success"]
    np.testing.assert_allclose(found["switch_times"], optimum.switch_times, rtol=1e-10)
    assert abs(found["final_time"] - optimum.final_time) < 1e-10


def test_comparison_rows_without_casadi():
    rows = compare([("benchmark", bangbang.models.two_mass_spring())], include_casadi=False)
    methods = [row["method"] for row in rows]
    assert len(rows) == 4 and methods[0].startswith("bangbang")
    assert rows[0]["proven"] and not any(row["proven"] for row in rows[1:])
    assert all(row["success"] for row in rows)


def test_peers_that_do_not_apply_are_left_out_not_raised():
    """An oscillator moved far needs more switches than n − 1: fsolve has more unknowns than
    equations and is left out of the comparison (review finding: it raised); the LP runs."""
    import pytest

    from bangbang.core.errors import InputError

    problem = bangbang.TimeOptimalProblem([[0, 1], [-1, 0]], [0, 1], [0, 0], [5, 0])
    optimum = bangbang.solve(problem)
    assert len(optimum.switch_times) > problem.n - 1
    rows = compare([("oscillator", problem)], include_casadi=False)
    methods = [row["method"] for row in rows]
    assert not any(m.startswith("fsolve") for m in methods)
    assert any(m.startswith("LP bisection") for m in methods)
    with pytest.raises(InputError, match="n − 1 switches"):
        fsolve_shooting(problem, optimum.control)

