"""Heavily damped two-mass springs: the relative mode is overdamped from c ≥ √2, all
eigenvalues are real, and at most n − 1 = 3 switches are optimal (Feldbaum).  Forward from
λ(0) the co-states grow like e^{|λ_max| t} (e^{160} at c = 10); the certificate anchors them
at tf, where the same modes decay (issue 12)."""

import numpy as np
import pytest

import bangbang
from test_multi_input import grid_minimum_time


def _check_against_the_grid(c: float, cells: int, within: float) -> None:
    problem = bangbang.models.two_mass_spring(c=c)
    sol = bangbang.solve(problem)
    assert sol.success and sol.certificate.scope == "global", sol.message
    assert len(sol.switch_times) <= 3  # real eigenvalues: at most n - 1 switches
    grid = grid_minimum_time(problem.A, np.asarray(problem.B).reshape(-1, 1), problem.x0,
                             [-1.0], [1.0], cells, 0.8 * sol.final_time, 1.3 * sol.final_time,
                             d=problem.xf)
    # a grid control is admissible, so never faster (up to the bisection's 1e-6), and the
    # grid's excess shrinks with its cells (c = 10: 5.5e-3 at 200 cells, 4.0e-4 at 800)
    assert grid >= sol.final_time * (1 - 2e-6)
    assert grid - sol.final_time < within


def test_damping_ten():
    _check_against_the_grid(10.0, 400, 3e-3)


@pytest.mark.slow  # the LP start refines to 8000 cells, and the 800-cell check LP (13 s)
def test_damping_hundred():
    # the grid's excess: 8.7e-2 at 200 cells, 1.7e-2 at 800
    _check_against_the_grid(100.0, 800, 3e-2)


def test_an_overdamped_chain_is_certified_with_co_states_anchored_at_tf():
    """Fuzz seed 87: five real stable modes (−6.6 … −0.15), ‖e^{−Aᵀ tf}‖ = 2.9e7.  Forward,
    H's rounding reached 5.9e-8 and the optimum was refused as "H is not identically zero";
    anchored at tf it is 5e-15.  An independent grid LP (cont2discrete, 200 cells) reaches
    the target no sooner, and at most a few cells later."""
    A = [[0.0, 1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0, 0.0],
         [0.0, 0.0, 0.0, 0.0, 1.0],
         [-0.9999999999999999, -10.681006119759177, -31.553068336781738, -31.55306833678174,
          -10.681006119759179]]
    xf = [0.00787664562321155, 0.004682231875529024, -0.003430679987584723,
          -0.002780013647659527, 0.007451176785507482]
    problem = bangbang.TimeOptimalProblem(A, [0, 0, 0, 0, 1], [0, 0, 0, 0, 0], xf,
                                          umax=0.793221690724726, umin=-0.15063899360022437)
    sol = bangbang.solve(problem)
    assert sol.success and sol.certificate.scope == "global", sol.message
    assert sol.certificate.max_abs_hamiltonian < 1e-12
    # growth 2.9e7 forward, ~1 backward: the certificate judges at tf first, whatever the
    # last bits of the switch times (forward used to pass or fail by them)
    from bangbang.linear.pontryagin import BackwardLinearPontryagin

    view = problem.dynamics.pontryagin(problem.x0, sol.levels, sol.control.edges)
    assert isinstance(view, BackwardLinearPontryagin)
    B = np.array([[0.0], [0.0], [0.0], [0.0], [1.0]])
    cells = 200
    grid_tf = grid_minimum_time(np.array(A), B, np.zeros(5), [problem.umin], [problem.umax],
                                cells, 0.5 * sol.final_time, 1.5 * sol.final_time,
                                C=np.eye(5), d=xf)
    assert grid_tf >= sol.final_time * (1 - 2e-6)
    assert grid_tf - sol.final_time < 3 * sol.final_time / cells
