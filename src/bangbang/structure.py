"""Structure repair: switches inserted where the certificate finds φ with the wrong sign.

A converged solution that fails the certificate because ``φ`` has the wrong sign on part of an
arc is missing switches there: the control should flip on that interval.  A pulse of the other
level is inserted on it, and the combined state and co-state BVP (square for any number of
switches) is solved from the certificate's ``λ(0)``.  This repeats until the certificate
passes or the rounds run out.
"""

from __future__ import annotations

from .certificate import certify
from .control import BangBang
from .shooting import shoot_extremal

__all__ = ["insert_pulses", "repair", "split_switch"]

_ROUNDS = 4


def split_switch(control: BangBang, index: int, delta: float) -> BangBang:
    """Insert two switches at ``t_index ± δ`` (a pulse pair that does not change the levels).

    ``[…, u_k | u_{k+1}, …]`` becomes ``[…, u_k | u_{k+1} | u_k | u_{k+1}, …]`` with switches
    at ``t − δ, t, t + δ``; ``δ`` is capped at 40 % of the neighbouring arcs.
    """
    t = control.switch_times[index]
    durations = control.durations
    delta = min(delta, 0.4 * durations[index], 0.4 * durations[index + 1])
    levels = list(control.levels)
    levels[index + 1 : index + 1] = [levels[index + 1], levels[index]]
    times = list(control.switch_times)
    times[index : index + 1] = [t - delta, t, t + delta]
    return BangBang(levels, times, control.final_time)


def insert_pulses(control: BangBang, violations, umax: float, umin: float) -> BangBang:
    """Insert a pulse of the other level on each ``(arc, first, last)`` span."""
    edges = control.edges
    pieces = [(float(level), float(a), float(b))
              for level, a, b in zip(control.levels, edges[:-1], edges[1:], strict=True)]
    spans: dict[int, list] = {}
    for arc, first, last in violations:
        spans.setdefault(int(arc), []).append((first, last))
    arcs = []
    for k, (level, start, end) in enumerate(pieces):
        cursor = start
        length = end - start
        other = umin if level == umax else umax
        for first, last in sorted(spans.get(k, [])):
            if last - first < 1e-3 * length:  # a touch: open a narrow pulse around it
                first, last = first - 5e-3 * length, last + 5e-3 * length
            first, last = max(first, cursor + 1e-3 * length), min(last, end - 1e-3 * length)
            if last <= first:
                continue
            arcs += [(level, cursor, first), (other, first, last)]
            cursor = last
        arcs.append((level, cursor, end))
    levels = [a[0] for a in arcs]
    times = [a[1] for a in arcs[1:]]
    return BangBang(levels, times, control.final_time)


def repair(problem, control: BangBang, certificate, *, tol: float = 1e-12,
           max_iter: int = 100):
    """Insert missing switches and re-solve until certified.

    Returns
    -------
    (ShootingResult, Certificate, rounds) or None
        The certified result, or None when the rounds ran out or a solve failed.
    """
    for rounds in range(1, _ROUNDS + 1):
        if not certificate.violations or not problem.is_linear:
            return None
        guess = insert_pulses(control, certificate.violations, problem.umax, problem.umin)
        shooting = shoot_extremal(problem, guess.levels, guess.switch_times, guess.final_time,
                                  certificate.costate0, tol=tol, max_iter=max_iter)
        if not shooting.converged:
            return None
        certificate = certify(problem, shooting.levels, shooting.switch_times,
                              shooting.final_time)
        if certificate.passed:
            return shooting, certificate, rounds
        control = BangBang(shooting.levels, shooting.switch_times, shooting.final_time)
    return None
