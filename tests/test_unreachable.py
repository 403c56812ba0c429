"""Targets no control reaches at any time: the separating direction of the damped (or the
unstable) modes, verified for every final time (``linear.reach.separation_reason``).

A wrong "unreachable" is as bad as a false certificate, so the claims are tested against
targets built from admissible controls (reachable by construction) as well as against
closed-form reachable sets."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import expm

import bangbang
from bangbang.linear.reach import separation_reason


def _scalar_mode_reach(rate, b, y0, umin, umax, times):
    """The interval a damped scalar mode ``y' = −rate·y + b u`` reaches from ``y0`` at each
    time (closed form: ``e^{−rate T} y0 + (1 − e^{−rate T})/rate · [b umin, b umax]``)."""
    decay = np.exp(-rate * np.asarray(times))
    ends = np.sort([b * umin, b * umax])
    return decay * y0 + (1 - decay) / rate * ends[0], decay * y0 + (1 - decay) / rate * ends[1]


def test_a_damped_scalar_beyond_its_steady_state_is_proven_unreachable():
    """x' = −x + u, |u| <= 1 from 0: every time reaches (−1 + e^−T, 1 − e^−T) only, so 2 is
    out of reach (proven, tf NaN, exit 1 in the CLI) and 0.999 is reached in ln 1000."""
    far = bangbang.solve(bangbang.TimeOptimalProblem([[-1.0]], [1.0], [0.0], [2.0]))
    assert not far.success and np.isnan(far.final_time)
    assert far.message.startswith("the target is unreachable: its part in the 1 damped mode")
    assert "at least 1 away" in far.message  # the closed form: 2 − 1 = 1
    near = bangbang.solve(bangbang.TimeOptimalProblem([[-1.0]], [1.0], [0.0], [0.999]))
    assert near.success
    assert near.final_time == pytest.approx(np.log(1000.0), rel=1e-12)


def test_no_claim_without_room_at_the_boundary():
    """Just outside the closure of the reachable set (1 + 1e-9 against sup 1) the target is
    unreachable, but a bound within rounding room of zero proves nothing: no claim."""
    edge = bangbang.TimeOptimalProblem([[-1.0]], [1.0], [0.0], [1.0 + 1e-9])
    assert separation_reason(edge) is None
    clear = bangbang.TimeOptimalProblem([[-1.0]], [1.0], [0.0], [1.001])
    assert separation_reason(clear) is not None


def test_fuzz_seed_172_is_proven_unreachable_by_its_damped_mode():
    """Fuzz seed 172: its LP start ran 84 s (then to the 30 s budget) on this target.  The
    damped mode (rate 3.90) is a scalar ``y = wᵀx`` whose reachable interval is known in
    closed form: the target's ``yf`` is outside it at every time, which the proof says in a
    fraction of a second."""
    A = np.array([[-1.4924094113332966, 1.4407071064738077, -3.7016267788570407],
                  [0.2965111547596193, -3.2705812126659297, -2.221549657146995],
                  [0.5712004258033193, -1.1138006120276358, 0.8595162581974944]])
    B = np.array([-0.24346187838601382, 1.7846175317761734, 0.7416199813435783])
    x0 = np.array([-7.504933937810547, 0.2199680304404747, 2.2129026296337946])
    xf = np.array([-30.795222036023777, 47.92960637358285, 115.12827301153432])
    umax = 0.9932342353050129
    problem = bangbang.TimeOptimalProblem(A, B, x0, xf, umax=umax)
    sol = bangbang.solve(problem)
    assert not sol.success and sol.message.startswith("the target is unreachable"), sol.message
    assert sol.solve_time < 30  # stopped by the proof, not by the budget
    # independent: the left eigenvector of the real stable eigenvalue, closed-form interval
    values, left = np.linalg.eig(A.T)
    k = int(np.argmin(values.real))
    rate, w = -float(values[k].real), left[:, k].real
    times = np.linspace(0.0, 40.0 / rate, 200001)
    low, high = _scalar_mode_reach(rate, float(w @ B), float(w @ x0), -umax, umax, times)
    yf = float(w @ xf)
    assert np.all((yf < low) | (yf > high))
    distance = float(np.min(np.maximum(low - yf, yf - high)))
    assert distance > 0.1 * abs(yf)


def test_a_target_built_from_an_admissible_control_is_never_called_unreachable():
    """Random 2-4 state systems (damped, unstable, mixed), bounds of both signs and one-signed
    ones, targets made by a random bang-bang control: reachable by construction, so the
    proof must find nothing.  Targets far beyond the same systems' reach are the control."""
    rng = np.random.default_rng(20261218)
    claimed_far = 0
    for trial in range(24):
        n = 2 + trial % 3
        A = rng.normal(size=(n, n)) - (1.5 if trial % 2 else 0.0) * np.eye(n)
        B = rng.normal(size=n)
        umax = float(rng.uniform(0.5, 2.0))
        umin = -umax if trial % 4 < 2 else umax * float(rng.uniform(0.1, 0.9))
        x0 = rng.normal(size=n) if trial % 3 == 0 else np.zeros(n)
        x = x0.copy()
        for _ in range(int(rng.integers(1, 5))):
            u, dt = float(rng.choice([umin, umax])), float(rng.uniform(0.1, 1.5))
            M = np.zeros((n + 1, n + 1))
            M[:n, :n], M[:n, n] = A * dt, B * u * dt
            x = (expm(M) @ np.append(x, 1.0))[:n]
        if np.linalg.norm(x - x0) < 1e-3:
            continue
        built = bangbang.TimeOptimalProblem(A, B, x0, x, umax=umax, umin=umin)
        assert separation_reason(built) is None, (trial, separation_reason(built))
        far = bangbang.TimeOptimalProblem(A, B, x0, x + 1e4 * rng.normal(size=n),
                                          umax=umax, umin=umin)
        claimed_far += separation_reason(far) is not None
    assert claimed_far >= 12  # the test can tell: most far targets are proven out of reach


def test_two_inputs_each_short_of_the_target():
    """Two damped scalar states, each with its own input |u_i| <= 1: the steady states are
    (±1/rate_i), so (3, 0) with rate 1 is out of reach, and the message says so."""
    problem = bangbang.TimeOptimalProblem([[-1.0, 0.0], [0.0, -2.0]], np.eye(2), [0.0, 0.0],
                                          [3.0, 0.0], umax=[1.0, 1.0])
    reason = separation_reason(problem)
    assert reason is not None and reason.startswith("the target is unreachable")
    assert "at least 2 away" in reason  # 3 − 1/1


def test_the_cli_exits_1_with_the_proof(tmp_path):
    """The CLI: a failed solve (exit 1) whose JSON has the proof and a null tf."""
    import json
    import subprocess
    import sys

    problem = tmp_path / "stable.toml"
    problem.write_text('name = "stable scalar"\n[dynamics]\nA = [[-1.0]]\nB = [1.0]\n'
                       '[boundary]\nx0 = [0.0]\nxf = [2.0]\n[control]\nmax = 1.0\n')
    out = tmp_path / "out.json"
    run = subprocess.run([sys.executable, "-m", "bangbang", "solve", str(problem), "--json",
                          str(out)], capture_output=True, text=True, timeout=120)
    assert run.returncode == 1, run.stderr
    data = json.loads(out.read_text())
    assert data["success"] is False and data["final_time"] is None
    assert data["message"].startswith("the target is unreachable")


def test_a_rigid_body_in_rotated_coordinates_is_never_damped():
    """Review reproducers: a double integrator with ``A @ A == 0`` exactly, in coordinates
    where its computed eigenvalues are ±sqrt(eps)·‖A‖.  Measured against the largest
    eigenvalue those passed as a damped mode that caps the velocity, and targets reached in
    2^27 s (and, with coupling 2^20 and an unstable mode beside it, in 128 s) were called
    unreachable.  Rates are trusted against ‖A‖ now, and the exact subspace is bounded."""
    A = np.array([[-3.0, -4.0], [2.25, 3.0]])
    B = np.array([1.0, -1.0])
    assert not np.any(A @ A)
    t1 = 2.0 ** 26  # +1 on [0, t1), −1 on [t1, 2 t1) from rest: x(2 t1) = A B t1² exactly
    assert separation_reason(bangbang.TimeOptimalProblem(A, B, [0.0, 0.0],
                                                         A @ B * t1 ** 2)) is None
    A3 = np.zeros((3, 3))
    A3[:2, :2] = 2.0 ** 20 * A
    A3[2, 2] = 1.0
    B3 = np.zeros((3, 2))
    B3[:2, 0], B3[2, 1] = (1.0, -1.0), 1.0
    built = bangbang.TimeOptimalProblem(A3, B3, np.zeros(3), A3 @ B3[:, 0] * 64.0 ** 2,
                                        umax=[1.0, 1.0])
    assert separation_reason(built) is None


def test_the_projection_of_a_large_state_is_not_trusted_past_its_rounding():
    """Review reproducer: y = x1 − 3 x2 (y' = −y + u1) and z = x2 (z' = 6z + u2); the target
    has y = 0 exactly and z = 2^52, reached in 7 s.  The rounding of Zᵀxf (eps·‖xf‖ ~ 1)
    made y look 0.184 beyond its reach; the bound now subtracts it."""
    A = np.array([[-1.0, 21.0], [0.0, 6.0]])
    B = np.array([[1.0, 3.0], [0.0, 1.0]])
    problem = bangbang.TimeOptimalProblem(A, B, [0.0, 0.0], [3 * 2.0 ** 52, 2.0 ** 52],
                                          umax=[1.0, 1.0])
    assert separation_reason(problem) is None


def test_extreme_time_scales_neither_raise_nor_lose_the_proof():
    """Review reproducer: a rate of 1e-140 overflowed ``h**3`` (OverflowError).  In the part's
    own time units the proof holds at any time scale: x' = −1e-140 x + 1e-140 u to 2."""
    for rate in (1e-140, 1e-9, 1.0, 1e9):
        problem = bangbang.TimeOptimalProblem([[-rate]], [rate], [0.0], [2.0])
        reason = separation_reason(problem)
        assert reason is not None and "at least 1 away" in reason, (rate, reason)


def test_without_a_proof_the_lp_starts_evidence_comes_first(monkeypatch):
    """When neither proof applies (here both are switched off) and no start converges, the
    LP start's finding that no horizon reaches is the likeliest reason, and the message
    leads with it ("may be": evidence, not the proof's "is"), not with a Newton failure.
    The fuzz's seeds 2204, 2245 and 2312 had it only inside the list of starts tried."""
    import bangbang.solver.solve as solve_module

    monkeypatch.setattr(solve_module, "unreachable_reason", lambda problem: None)
    monkeypatch.setattr(solve_module, "separation_reason", lambda problem: None)
    sol = bangbang.solve(bangbang.TimeOptimalProblem([[-1.0]], [1.0], [0.0], [2.0]))
    assert not sol.success
    assert sol.message.startswith("the target may be unreachable: no horizon up to")
    assert "settled" in sol.message
