"""A seeded sample of the fuzz campaign (benchmarks/fuzz.py), with its cheap checks.

The checks — (a) re-simulation with ``solve_ivp`` and (b) the zero-order-hold LP that must not
reach the target before ``tf`` — share no code with the solver.  ``test_sample_*`` solve small
random problems and assert no exception and no false certificate (certified, but a check
disagrees).  The part of the generator that avoids the known bugs listed below must pass;
the unrestricted sample is ``xfail`` while those bugs are open.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.linalg import expm

import bangbang

ROOT = Path(__file__).resolve().parents[1]


def _load_fuzz():
    spec = importlib.util.spec_from_file_location("bangbang_fuzz", ROOT / "benchmarks" / "fuzz.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


fuzz = _load_fuzz()

#: Bugs the campaign found, each fixed and kept here by the unrestricted sample: targets at
#: tiny scale certified without being reached (absolute tolerances); "global" certificates
#: for extremals whose reachable sets are not nested (x0 not at rest, bounds excluding the
#: control that holds x0); ValueError from the LP start (inf/nan in linprog) for unstable
#: systems; LinAlgError from the heuristic start for a rigid body in rotated coordinates;
#: a spurious near-zero arc at switching-surface targets.

#: The part of the generator that was clear of those bugs, a fast sample for the default run:
#: rest-to-rest, symmetric bounds, unit scale, generic targets reachable by construction, no
#: unstable or rigid-body modes.
CLEAR = dict(max_n=2, classes=("stable", "oscillatory", "overdamped"),
             bounds_kinds=("symmetric",), targets=("constructed",), scales=("unit",),
             x0_at_rest=True)

#: Seeds of the default run's sample (about 2 s); the slow run takes the next ones as well.
N_SAMPLE = 12
N_SLOW_SAMPLE = 40


def _sample(seeds, stop_early=False, **restrict):
    records = []
    for seed in seeds:
        records.append(fuzz.run_one(seed, brute=False, lp=False, **restrict))
        bad = (records[-1]["outcome"] in ("exception", "hang")
               or fuzz.false_certificate(records[-1]) or fuzz.false_unreachable(records[-1]))
        if bad and stop_early:
            break
    exceptions = [r for r in records if r["outcome"] in ("exception", "hang")]
    false = [r for r in records if fuzz.false_certificate(r) or fuzz.false_unreachable(r)]
    return records, exceptions, false


def _describe(records):
    return "\n".join(f"seed {r['seed']} {r['cls']} n={r['n']}: {r['outcome']} "
                     f"{r.get('exc_type', '')} {r.get('message', '')[:120]} "
                     f"{r.get('problems', '')}" for r in records)


def test_generator_is_seeded_and_covers_the_classes():
    assert fuzz.generate(7) == fuzz.generate(7)
    assert fuzz.generate(7) != fuzz.generate(8)
    drawn = [fuzz.generate(s) for s in range(200)]
    assert {p["cls"] for p in drawn} == set(fuzz.CLASSES)
    assert {p["scale"] for p in drawn} == {"unit", "tiny", "huge"}
    assert {p["bounds"] for p in drawn} == {"symmetric", "asymmetric", "positive", "negative"}
    assert all(1 <= p["n"] <= 8 for p in drawn)


def test_checks_agree_with_a_known_answer():
    # double integrator, rest to rest by 1 with |u| <= 1: u = +1 then -1, switch at 1, tf = 2
    A, B = np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([0.0, 1.0])
    x0, xf = np.zeros(2), np.array([1.0, 0.0])
    xT = fuzz.resimulate(A, B, x0, np.array([1.0, -1.0]), np.array([0.0, 1.0, 2.0]))
    assert np.linalg.norm(xT - xf) < 1e-9
    lp = fuzz.lp_check(A, B, x0, xf, -1.0, 1.0, 2.0)
    assert not lp["lp_faster"]
    assert 2.0 <= lp["lp_time"] <= 2.0 * 1.02
    best = fuzz.brute_force(A, B, x0, xf, -1.0, 1.0, 2.0, 3, np.random.default_rng(0))
    assert best is not None and abs(best[0] - 2.0) < 1e-7


def test_checks_catch_a_slow_control():
    # the same target claimed at tf = 3: the LP reaches it at 0.7·3 = 2.1
    A, B = np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([0.0, 1.0])
    lp = fuzz.lp_check(A, B, np.zeros(2), np.array([1.0, 0.0]), -1.0, 1.0, 3.0, bisect=False)
    assert lp["lp_faster"]
    # and a control that stops short misses in re-simulation
    xT = fuzz.resimulate(A, B, np.zeros(2), np.array([1.0, -1.0]), np.array([0.0, 0.9, 1.8]))
    assert np.linalg.norm(xT - np.array([1.0, 0.0])) > 1e-2


def test_an_lp_reach_counts_only_when_its_control_hits_the_target():
    """Fuzz seed 269: the harness's long-horizon LP "reached" the target with a residual of
    1e-10 per unit of each row's control authority, which e^{AT} had made huge; its control,
    propagated, misses by far more than the target's size.  Undecided now, not reachable (and
    the solver proves the damped mode cannot be steered there)."""
    p = fuzz.generate(269)
    args = (np.array(p["A"]), np.array(p["B"]), np.array(p["x0"]), np.array(p["xf"]),
            p["umin"], p["umax"])
    verdict, horizon, _ = fuzz.reachability(*args)
    assert verdict is None
    residual, v = fuzz.reach_lp(*args, horizon, cells=600)
    assert residual <= fuzz.LP_BISECT  # the LP's own verdict: "reached"
    cells = p["umin"] + (p["umax"] - p["umin"]) * v
    assert fuzz._zoh_miss(*args[:4], cells, horizon) > 1.0
    problem = bangbang.TimeOptimalProblem(*args[:4], umin=p["umin"], umax=p["umax"])
    assert bangbang.linear.reach.separation_reason(problem) is not None


def test_sample_clear_of_known_bugs():
    records, exceptions, false = _sample(range(N_SAMPLE), **CLEAR)
    assert not exceptions, _describe(exceptions)
    assert not false, _describe(false)
    assert sum(r["outcome"] == "certified" for r in records) >= N_SAMPLE // 2


@pytest.mark.slow  # ~8 s: the clear part of the generator beyond the default run's seeds
def test_a_longer_sample_clear_of_known_bugs():
    records, exceptions, false = _sample(range(N_SAMPLE, N_SLOW_SAMPLE), **CLEAR)
    assert not exceptions, _describe(exceptions)
    assert not false, _describe(false)
    assert sum(r["outcome"] == "certified" for r in records) >= (N_SLOW_SAMPLE - N_SAMPLE) // 2


@pytest.mark.slow  # ~15 s: the hard classes (unstable, moving starts, one-signed bounds)
def test_sample_unrestricted():
    # stops at the first bad record, so that the open bugs cost little time
    _, exceptions, false = _sample(range(N_SLOW_SAMPLE), stop_early=True, max_n=2)
    assert not exceptions, _describe(exceptions)
    assert not false, _describe(false)


def test_a_degenerate_refinement_keeps_the_grid_before_it():
    """Fuzz seed 215: the LP start's refined grid reached nothing near the old bracket, and
    the re-bracketing grew it 1 % at a time from 0.38 s to 3.8 s (432 LPs), ending with a
    structure that missed the target by 5 (‖xf‖ = 0.3).  Now it stops within 1.5× of the
    first bracket and keeps the first grid's structure."""
    from bangbang.starts.lp import lp_guess

    p = fuzz.generate(215)
    problem = bangbang.TimeOptimalProblem(np.array(p["A"]), np.array(p["B"]), p["x0"],
                                          p["xf"], umax=p["umax"], umin=p["umin"])
    _, info = lp_guess(problem)
    assert info["lp_solves"] < 100
    assert info["grid_final_time"] < 0.6


def test_a_dual_orthogonal_to_the_final_velocity_still_gives_its_structure():
    """Fuzz seed 51 (a target on a switching surface): the LP's dual is orthogonal to f(tf),
    so no scale makes H(T) = 0.  The structure is returned without a co-state estimate (the
    shooting fits its own) instead of the LP start failing."""
    from bangbang.starts.lp import lp_guess

    p = fuzz.generate(51)
    problem = bangbang.TimeOptimalProblem(np.array(p["A"]), np.array(p["B"]), p["x0"],
                                          p["xf"], umax=p["umax"], umin=p["umin"])
    guess, info = lp_guess(problem)
    assert "costate0" not in info and guess.final_time > 0


@pytest.mark.slow  # ~25 s: 9 problems, each solved in three units
def test_the_same_problem_in_other_units_has_the_same_answer():
    """States and controls multiplied by 1e-9 or 1e9: the same outcome, and the same time to
    1e-8, for the generator's unit-scale problems with n <= 4 (seeds 0-39 all agree; this is
    0-7 and 36, the last to disagree: a long rigid arc whose arc maps' inexact last row
    carried x ~ 1e9 into the next arc).  The campaign's tiny and huge scales certified 44 and
    47 % against 54 % in unit units before the scale fixes."""
    disagree = []
    for seed in [*range(8), 36]:
        p = fuzz.generate(seed, max_n=4, scales=("unit",))
        outcomes = []
        for factor in (1.0, 1e-9, 1e9):
            try:
                problem = bangbang.TimeOptimalProblem(
                    np.array(p["A"]), np.array(p["B"]), np.array(p["x0"]) * factor,
                    np.array(p["xf"]) * factor, umax=p["umax"] * factor,
                    umin=p["umin"] * factor)
            except bangbang.InputError:
                outcomes.append(("rejected", None))
                continue
            sol = bangbang.solve(problem, time_budget=10)
            outcomes.append((sol.success, sol.final_time if sol.success else None))
        same = all(o[0] == outcomes[0][0] for o in outcomes) and (
            outcomes[0][0] is not True
            or all(abs(o[1] - outcomes[0][1]) <= 1e-8 * outcomes[0][1] for o in outcomes))
        if not same:
            disagree.append((seed, outcomes))
    assert not disagree, disagree


def _seeded(seed):
    """The fuzz problem of ``seed``: its dict and its TimeOptimalProblem."""
    p = fuzz.generate(seed)
    return p, bangbang.TimeOptimalProblem(np.array(p["A"]), np.array(p["B"]), p["x0"],
                                          p["xf"], umax=p["umax"], umin=p["umin"])


def _assert_lands_on_target(p, sol):
    """A re-simulation by solve_ivp lands on the target."""
    x = fuzz.resimulate(np.array(p["A"]), np.array(p["B"]), np.array(p["x0"]), sol.levels,
                        sol.control.edges)
    assert np.linalg.norm(x - np.array(p["xf"])) < 1e-8 * np.linalg.norm(p["xf"])


@pytest.mark.parametrize("seed, switches, scope", [(152, 0, "local"), (215, 1, "global")])
def test_a_target_on_a_switching_surface_is_reached_with_fewer_switches(seed, switches, scope):
    """Fuzz seeds 152 (n = 2, overdamped, x0 moving) and 215 (n = 8, rest to rest): targets
    built by a bang-bang control with fewer than n − 1 switches lie on the boundary of the
    reachable set, where no grid control of the LP reaches them, and every evenly spaced
    guess of n − 1 switches failed.  The fewer-switch starts find them: the generator's own
    constructing time, a re-simulation by solve_ivp that lands on the target, and (rest to
    rest) no grid control that gets there 0.5 % sooner."""
    p, problem = _seeded(seed)
    sol = bangbang.solve(problem)
    assert sol.success, sol.message
    # (152 is now found first by the LP's closest horizon, test below, with the same tf)
    assert sol.init["method"] in {"fewer-switches", "lp-closest"}
    assert sol.certificate.scope == scope
    assert len(sol.switch_times) == switches
    assert sol.final_time == pytest.approx(p["construct_time"], rel=1e-9)
    _assert_lands_on_target(p, sol)
    if scope == "global":
        assert not fuzz.lp_check(np.array(p["A"]), np.array(p["B"]), np.array(p["x0"]),
                                 np.array(p["xf"]), p["umin"], p["umax"], sol.final_time,
                                 bisect=False)["lp_faster"]


@pytest.mark.parametrize("seed", [3142, 3199])
def test_a_target_reached_at_one_instant_is_found_at_the_lps_closest_horizon(seed):
    """Fuzz seeds 3142 (n = 4) and 3199 (n = 7, huge units, one-signed bounds), targets on a
    switching surface from moving or one-signed starts: reachable at one instant (the
    constructing time), so no horizon of the LP's window scan reached them, the message said
    "may be unreachable", and no other start converged.  The LP's control at the horizon that
    came closest (ε = 8e-6 and 3e-4) has the structure, and Newton finishes it."""
    p, problem = _seeded(seed)
    sol = bangbang.solve(problem)
    assert sol.success, sol.message
    assert sol.init["method"] == "lp-closest"
    assert sol.final_time == pytest.approx(p["construct_time"], rel=1e-9)
    _assert_lands_on_target(p, sol)


def test_guesses_whose_arcs_overflow_are_ranked_last_not_an_svd_failure():
    """Fuzz seed 514 (n = 6, unstable modes at 0.56 and 0.67 1/s, a slow one at 0.0025 1/s):
    the heuristic's times of 400-1200 s overflow e^{At}, and LAPACK's SVD of the inf/NaN
    Jacobians raised (a SolveError out of `solve`).  Now a failed Solution says why."""
    p = fuzz.generate(514)
    problem = bangbang.TimeOptimalProblem(np.array(p["A"]), np.array(p["B"]), p["x0"],
                                          p["xf"], umax=p["umax"], umin=p["umin"])
    sol = bangbang.solve(problem, time_budget=10)
    assert not sol.success and "grow by" in sol.message


@pytest.mark.parametrize("budget", [2.0, pytest.param(30.0, marks=pytest.mark.slow)])
def test_a_chattering_lp_dual_does_not_overrun_the_budget(budget):
    """Fuzz seed 376 (an undamped mode in units of 1e7-1e9): the LP dual's σ chatters, and
    the arcs' signs were taken by one expm per arc in a single step the clock could not
    interrupt (the solve took 32.3 s against its 30 s budget); then single LP solves on
    refined grids of 8000 cells took up to 1 s (2 s under load, 5 s over the budget).
    HiGHS now gets the time left as its own limit.  And the dual's 23 654 switches on 8 252
    cells went on to Newton, whose first residual ran 15 s past the budget (CI's slow run):
    a structure with more switches than cells is refused, with a message."""
    p = fuzz.generate(376)
    problem = bangbang.TimeOptimalProblem(np.array(p["A"]), np.array(p["B"]), p["x0"],
                                          p["xf"], umax=p["umax"], umin=p["umin"])
    sol = bangbang.solve(problem, time_budget=budget)
    assert not sol.success and sol.solve_time <= budget
    assert sol.stopped_by_budget or "chatters" in sol.message, sol.message


def test_a_target_far_out_along_fast_modes_is_not_called_unreachable_by_rounding():
    """Fuzz seed 837: a target built by a bang-bang control (so reachable) at 1e22, grown by
    an unstable mode at 9.6/s.  Its coordinate along the slower unstable mode (0.26/s),
    y = wᵀxf = -1.2e7, was cancellation noise of w's own error times 1e22, and the real-mode
    test called the target unreachable."""
    p = fuzz.generate(837)
    problem = bangbang.TimeOptimalProblem(np.array(p["A"]), np.array(p["B"]), p["x0"],
                                          p["xf"], umax=p["umax"], umin=p["umin"])
    assert bangbang.linear.reach.unreachable_reason(problem) is None


def test_a_separating_direction_decides_a_faster_reach_in_a_thin_set():
    """Fuzz seed 1064 (three states, nearly uncontrollable: Gramian singular values 0.33,
    0.013 and 9e-18, in units of 1e8): the LP "reached" the target at 0.995·tf and the brute
    force at 0.82·tf, both within their tolerances (a miss of 7e-11 of ‖xf‖), and the
    certificate was counted false.  The support function along the certificate's −λ(tf),
    integrated by quad, proves no control reaches xf before tf (a gap of 2 % at 0.995·tf).
    On the double integrator the same test separates before the minimum time, not after."""
    p = fuzz.generate(1064)
    cases = [(np.array(p["A"]), np.array(p["B"]), np.array(p["x0"]), np.array(p["xf"]),
              p["umin"], p["umax"], (0.82, 0.995)),
             (np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([0.0, 1.0]), np.zeros(2),
              np.array([1.0, 0.0]), -1.0, 1.0, (0.95,))]
    for A, B, x0, xf, umin, umax, sooner in cases:
        sol = bangbang.solve(bangbang.TimeOptimalProblem(A, B, x0, xf, umax=umax, umin=umin))
        assert sol.success, sol.message
        lam_tf = expm(-A.T * sol.final_time) @ np.array(sol.certificate.costate0)
        for fraction in sooner:
            gap = fuzz.separation_gap(A, B, x0, xf, umin, umax, fraction * sol.final_time,
                                      lam_tf)
            assert gap > fuzz.SEPARATED, (fraction, gap)
        # after the minimum time the target is reachable: nothing may separate it
        later = fuzz.separation_gap(A, B, x0, xf, umin, umax, 1.05 * sol.final_time, lam_tf)
        assert later <= 0


@pytest.mark.parametrize("seed", [1332, 1925])
def test_weak_arcs_at_the_start_are_dropped_together(seed):
    """Fuzz seed 1332 (eight oscillatory states, a target on a switching surface, rest to
    rest): the LP's extremal had three arcs of 1e-4 to 2e-3 s at the start with |φ| at
    4e-14 to 8e-13 of ‖λ‖‖b‖.  The weak-arc trial took the weakest (the third) out with the
    long arc after it, found nothing faster, and the extremal was certified global at
    tf = 2.4192666, later than the bang-bang control the target was built from (2.4164873).
    The trial now also drops the first one, two or three arcs: the constructing time.
    Seed 1925 (four states) was certified at 0.0523250 against its construction's 0.0520896
    the same way."""
    p = fuzz.generate(seed)
    problem = bangbang.TimeOptimalProblem(np.array(p["A"]), np.array(p["B"]), p["x0"],
                                          p["xf"], umax=p["umax"], umin=p["umin"])
    sol = bangbang.solve(problem)
    assert sol.success and sol.certificate.scope == "global", sol.message
    assert sol.final_time == pytest.approx(p["construct_time"], rel=1e-9)
    x = fuzz.resimulate(np.array(p["A"]), np.array(p["B"]), np.array(p["x0"]), sol.levels,
                        sol.control.edges)
    assert np.linalg.norm(x - np.array(p["xf"])) < 1e-8 * np.linalg.norm(p["xf"])


def test_the_separation_check_does_not_separate_what_it_cannot_resolve():
    """An independent review's two reproducers of a reachable target called separated: an
    oscillation of 20 000 periods whose sign changes the samples alias away (the target at
    0.999999 of the boundary), and e^{AT}x0 computed with cancellation at ‖x0‖ = 1e20
    (xf = e^{AT}x0 is reached by u ≡ 0)."""
    w = 2 * np.pi * 20000
    fast = fuzz.separation_gap(np.array([[0.0, w], [-w, 0.0]]), np.array([0.0, 1.0]),
                               np.zeros(2), np.array([0.0, 0.999999 * 2 / np.pi]), -1.0, 1.0,
                               1.0, np.array([0.0, 1.0]))
    assert fast is None or fast <= fuzz.SEPARATED
    A, B = np.array([[5.0, 1e3], [0.0, -5.0]]), np.array([0.0, 1.0])
    stable = np.linalg.eig(A)[1][:, 1].real
    x0 = 1e20 * stable / np.linalg.norm(stable)
    left = np.linalg.eig(A.T)[1][:, np.argmax(np.linalg.eig(A.T)[0].real)].real
    xf = expm(A * 5.0) @ x0  # reached by u = 0 (up to this product's own rounding)
    gap = fuzz.separation_gap(A, B, x0, xf, -1.0, 1.0, 5.0, left)
    assert gap is None or gap <= fuzz.SEPARATED


@pytest.mark.parametrize("seed", [3030, 1064])
def test_the_rounding_allowed_for_the_end_state_covers_its_true_error(seed):
    """Fuzz seed 3030 (unstable, growth 4.7e8, units of 1e-13): the computed x(tf) is
    3.5e-20 from the exact (50-digit) arcs, 350 times its computed miss, and the time bound
    allowed 1e-28 for rounding; DOP853 re-simulated it 8.5e-6 (relative) off and the
    campaign counted a false certificate.  Seed 1064 has states of 4e7, where an allowance
    too generous refuses an optimum the support function proves (the test above)."""
    from bangbang.solver.certificate import _rounding_of_end

    p, problem = _seeded(seed)
    A, B = np.array(p["A"]), np.array(p["B"])
    sol = bangbang.solve(problem)
    assert sol.success, sol.message
    edges = np.array([0.0, *sol.switch_times, sol.final_time])
    context = problem.dynamics.pontryagin(problem.x0, np.asarray(sol.levels), edges)
    error = np.abs(context.nodes[-1] - fuzz.resimulate_exactly(A, B, p["x0"], sol.levels,
                                                               edges))
    allowance = _rounding_of_end(problem, context)
    assert np.all(error <= allowance), (error, allowance)
    assert np.linalg.norm(allowance) < 1e2 * np.linalg.norm(error)  # an estimate, not a wall


@pytest.mark.parametrize("seed", [2774, 2929])
def test_an_abnormal_extremal_from_a_start_not_held_is_certified_locally(seed):
    """Fuzz seeds 2774 (n = 3, both bounds negative) and 2929 (n = 3, both positive), from
    rest to switching-surface targets: the only multipliers with the right signs are
    abnormal, and they were refused ("bounded only … held at rest"), though each control is
    the constructing one.  Like a normal multiplier from a start that is not held, the
    abnormal one proves the necessary conditions (scope local), and says the worth of the
    miss is not bounded."""
    p, problem = _seeded(seed)
    sol = bangbang.solve(problem)
    assert sol.success, sol.message
    assert sol.certificate.scope == "local" and sol.certificate.abnormal
    assert "is not bounded" in sol.certificate.statement
    assert sol.final_time == pytest.approx(p["construct_time"], rel=1e-9)
