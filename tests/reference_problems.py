"""Reference problems with known time-optimal solutions, each with its source.

Every entry is used twice (the OptimalControl.jl pattern): the residual at the known solution
is tiny, and Newton from the default or a perturbed guess finds it again.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

import bangbang


@dataclass
class Reference:
    name: str
    build: object  # () -> TimeOptimalProblem
    levels: list
    switch_times: list
    final_time: float
    source: str
    #: digits printed in the source (None: exact closed form, compare to 1e-10)
    decimals: int | None = None
    costate0: list | None = None
    tags: set = field(default_factory=set)


def _double_integrator(distance=1.0, umax=1.0, umin=-1.0):
    return bangbang.TimeOptimalProblem([[0, 1], [0, 0]], [0, 1], [0, 0], [distance, 0],
                                       umax, umin, name="double-integrator")


def _triple_integrator(distance=1.0):
    A = [[0, 1, 0], [0, 0, 1], [0, 0, 0]]
    return bangbang.TimeOptimalProblem(A, [0, 0, 1], [0, 0, 0], [distance, 0, 0],
                                       name="triple-integrator")


def _oscillator():
    return bangbang.TimeOptimalProblem([[0, 1], [-1, 0]], [0, 1], [1, 0], [0, 0],
                                       name="harmonic-oscillator")


def _asymmetric(distance, a, b):
    t1 = np.sqrt(2 * distance / (a * (1 + a / b)))
    return [t1], t1 * (1 + a / b)


_asym_switch, _asym_tf = _asymmetric(2.0, 2.0, 0.5)
_tau = (1.0 / 2) ** (1 / 3)

REFERENCES = [
    Reference(
        "two-mass-spring benchmark",
        lambda: bangbang.models.two_mass_spring(),
        [1, -1, 1, -1],
        [1.0027, 2.1089, 3.2152],
        4.2179,
        "B. Wie and D. S. Bernstein, J. Guid. Control Dyn. 15(5), 1992; Q. Liu and B. Wie, "
        "J. Guid. Control Dyn. 15(3), 1992 (m1 = m2 = k = 1, c = 0, d = 1, |u| <= 1)",
        decimals=4,
        tags={"benchmark"},
    ),
    Reference(
        "double integrator, D = 1",
        lambda: _double_integrator(1.0),
        [1, -1],
        [1.0],
        2.0,
        "closed form: t1 = sqrt(D), tf = 2 sqrt(D); λ(0) = [-1/sqrt(D), -1] from φ(t1) = 0, "
        "H(0) = 0 (any optimal-control text, e.g. Kirk, Optimal Control Theory, §5.4)",
        costate0=[-1.0, -1.0],
    ),
    Reference(
        "double integrator, D = 4",
        lambda: _double_integrator(4.0),
        [1, -1],
        [2.0],
        4.0,
        "closed form as above",
        costate0=[-0.5, -1.0],
    ),
    Reference(
        "double integrator, asymmetric bounds",
        lambda: _double_integrator(2.0, 2.0, -0.5),
        [2.0, -0.5],
        _asym_switch,
        _asym_tf,
        "closed form: accelerate with a = 2, brake with b = 0.5: t1 = sqrt(2D / (a (1 + a/b))),"
        " tf = t1 (1 + a/b)",
    ),
    Reference(
        "triple integrator, D = 1",
        lambda: _triple_integrator(1.0),
        [1, -1, 1],
        [_tau, 3 * _tau],
        4 * _tau,
        "closed form: symmetric jerk profile, switches at tf/4 and 3tf/4, tf = (32 D)^(1/3)",
    ),
    Reference(
        "harmonic oscillator from (1, 0)",
        _oscillator,
        [-1, 1],
        [float(np.arctan(np.sqrt(15) / 7))],
        float(np.arctan(np.sqrt(15) / 7) + np.arctan(np.sqrt(15))),
        "phase-plane geometry: arcs on circles about (∓1, 0) meeting at (3/4, -sqrt(15)/4); "
        "e.g. Pontryagin et al. (1962), Ch. 1 §5",
    ),
]


def by_tag(tag):
    return [r for r in REFERENCES if tag in r.tags]
