"""Structure repair: switches inserted where the certificate finds φ with the wrong sign.

A converged solution that fails the certificate because ``φ`` has the wrong sign on part of an
arc is missing switches there: the control should flip on that interval.  A pulse of the other
level is inserted on it, and the combined state and co-state BVP (square for any number of
switches) is solved from the certificate's ``λ(0)``.  This repeats until the certificate
passes or the rounds run out.
"""

from __future__ import annotations

import numpy as np

from ..core.contracts import Problem
from ..core.control import BangBang, insert_pulses
from .certificate import certify
from .shooting import shoot_extremal

__all__ = ["repair"]

_ROUNDS = 4


def repair(problem: Problem, control: BangBang, certificate, *, tol: float = 1e-12,
           max_iter: int = 100):
    """Insert missing switches and re-solve until certified.

    Returns
    -------
    (ShootingResult, Certificate, rounds) or None
        The certified result, or None when the rounds ran out or a solve failed.
    """
    for rounds in range(1, _ROUNDS + 1):
        if not certificate.violations:
            return None
        shooting = None
        for guess in _pulse_guesses(control, certificate, problem.umax, problem.umin):
            shooting = shoot_extremal(problem, guess.levels, guess.switch_times,
                                      guess.final_time, certificate.costate0, tol=tol,
                                      max_iter=max_iter)
            if shooting.converged:
                break
        if shooting is None or not shooting.converged:
            return None
        certificate = certify(problem, shooting.levels, shooting.switch_times,
                              shooting.final_time, tol=tol)
        if certificate.passed:
            return shooting, certificate, rounds
        control = BangBang(shooting.levels, shooting.switch_times, shooting.final_time)
    return None


#: Sample spacings within which a violation is taken to reach its arc's end (the certificate
#: samples inside the arcs only, so a violation up to ``tf`` ends a sample short of it).
_SNAP_SAMPLES = 2.0


def _pulse_guesses(control: BangBang, certificate, umax: float, umin: float) -> list[BangBang]:
    """The pulses on the certificate's violations; then, if it differs, the same with the
    violations near an arc's end taken to that end (a spring driven to a point beyond its
    first reach: φ is wrong from 2.576 s to the last sample before tf = 2.761, and a pulse
    that stops 9 ms short leaves an arc the extremal BVP cannot shrink away)."""
    guesses = [insert_pulses(control, certificate.violations, umax, umin)]
    spacing = _SNAP_SAMPLES / max(int(certificate.samples_per_arc or 0), 1)
    snapped = insert_pulses(control, certificate.violations, umax, umin, snap=spacing)
    if (len(snapped.levels) != len(guesses[0].levels)
            or not np.array_equal(snapped.switch_times, guesses[0].switch_times)):
        guesses.append(snapped)
    return guesses
