"""Exact arcs: the closed-form modal arcs against scipy's expm, and the sampler."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from bangbang.linear.dynamics import LinearDynamics, ModalDynamics, make_dynamics, sample_powers


def modal_pair(omegas, betas):
    m = len(omegas)
    A = np.zeros((2 * m, 2 * m))
    A[:m, m:] = np.eye(m)
    A[m:, :m] = -np.diag(np.square(omegas))
    return A, np.concatenate([np.zeros(m), betas])


@given(st.lists(st.floats(0, 600), min_size=1, max_size=6),
       st.lists(st.floats(-5, 5), min_size=6, max_size=6),
       st.floats(1e-6, 5.0))
def test_modal_arcs_equal_expm(omegas, levels, duration):
    omegas = [0.0, *omegas]  # always a rigid mode too
    A, B = modal_pair(omegas, np.linspace(0.1, 0.5, len(omegas)))
    modal, reference = make_dynamics(A, B), LinearDynamics(A, B)
    assert isinstance(modal, ModalDynamics)
    durations = duration * np.linspace(0.5, 1.5, len(levels))
    got, want = modal.arc_maps(levels, durations), reference.arc_maps(levels, durations)
    # expm's own error grows with ‖A‖Δt (scaling and squaring); compare relative to that
    tol = 1e-12 * max(1.0, max(omegas) * durations.max()) * max(1.0, np.abs(want).max())
    np.testing.assert_allclose(got, want, atol=tol)
    np.testing.assert_allclose(modal.costate_transition(durations),
                               reference.costate_transition(durations), atol=tol)


def test_structure_detection():
    A, B = modal_pair([0.0, 3.0], [1.0, 0.5])
    assert isinstance(make_dynamics(A, B), ModalDynamics)
    A[0, 1] = 0.1  # coupling: no longer modal
    assert type(make_dynamics(A, B)) is LinearDynamics
    two_mass = np.array([[0, 0, 1, 0], [0, 0, 0, 1], [-1, 1, 0, 0], [1, -1, 0, 0.0]])
    assert type(make_dynamics(two_mass, [0, 0, 1, 0])) is LinearDynamics


@pytest.mark.parametrize("count", [1, 2, 7, 64, 100])
def test_sample_powers_matches_repeated_products(count):
    rng = np.random.default_rng(count)
    E = rng.normal(size=(3, 4, 4)) / 2
    v = rng.normal(size=(3, 4))
    samples = sample_powers(E, v, count)
    assert samples.shape == (3, count + 1, 4)
    for k in range(3):
        expected = v[k]
        for j in range(count + 1):
            np.testing.assert_allclose(samples[k, j], expected, rtol=1e-9, atol=1e-9)
            expected = E[k] @ expected


def test_propagate_keeps_its_last_results_keyed_by_every_input():
    """The memo returns equal results for equal inputs, copies a caller may edit, and a
    fresh computation for any input that differs (review: subclasses and several inputs)."""
    dynamics = make_dynamics(np.array([[0.0, 1.0], [-1.0, 0.0]]), np.array([0.0, 1.0]))
    levels, durations = np.array([1.0, -1.0]), np.array([0.5, 0.7])
    nodes, maps = dynamics.propagate([1.0, 0.0], levels, durations)
    nodes[0, 0], maps[0, 0, 0] = 99.0, 99.0  # the caller's own copies
    again, maps_again = dynamics.propagate([1.0, 0.0], levels, durations)
    fresh, fresh_maps = type(dynamics)(dynamics.A, dynamics.B).propagate([1.0, 0.0], levels,
                                                                         durations)
    assert np.array_equal(again, fresh) and np.array_equal(maps_again, fresh_maps)
    for x0, lv, du in (([1.0, 1e-300], levels, durations), ([1.0, 0.0], -levels, durations),
                       ([1.0, 0.0], levels, durations + np.array([0.0, 1e-15]))):
        other, _ = dynamics.propagate(x0, lv, du)
        fresh = type(dynamics)(dynamics.A, dynamics.B).propagate(x0, lv, du)[0]
        assert np.array_equal(other, fresh)


@pytest.mark.parametrize("inputs", [1, 3])
def test_batched_and_looped_pbh_margins_agree(inputs, monkeypatch):
    """The PBH margin from one batched SVD (small n) equals the one pencil at a time (large
    n), complex eigenvalues included."""
    from bangbang.linear import problem as module

    rng = np.random.default_rng(inputs)
    A, B = rng.normal(size=(6, 6)), rng.normal(size=(6, inputs))
    batched = module.controllability_margin(A, B)
    monkeypatch.setattr(module, "_BATCHED_PENCILS", 0)
    assert module.controllability_margin(A, B) == pytest.approx(batched, rel=1e-12)
    assert np.iscomplexobj(np.linalg.eigvals(A))
