"""A wall-clock deadline for one solve, checked inside its long loops.

:func:`bangbang.solve` stops trying starts once its ``time_budget`` is spent, and a start
still running then is interrupted: the Newton iterations, the LP start's
horizon search and the arc-length optimisation call :func:`check` and raise
:class:`OutOfTime`.  The deadline lives in a context variable, so nested solves (the
linearisation of a nonlinear problem, the steps of a continuation) share the outer one and
threads or tasks of a study each keep their own.
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from contextlib import contextmanager
from contextvars import ContextVar

from .errors import SolveError

__all__ = ["OutOfTime", "check", "deadline", "no_deadline", "remaining"]

_DEADLINE: ContextVar[float | None] = ContextVar("bangbang_deadline", default=None)


class OutOfTime(SolveError):
    """A solve's wall-clock budget ran out inside a start."""


@contextmanager
def deadline(seconds: float) -> Iterator[None]:
    """Run the block under a deadline ``seconds`` from now (or an earlier outer one)."""
    new = time.perf_counter() + seconds
    outer = _DEADLINE.get()
    token = _DEADLINE.set(new if outer is None else min(outer, new))
    try:
        yield
    finally:
        _DEADLINE.reset(token)


def check(what: str) -> None:
    """Raise :class:`OutOfTime` when the current deadline has passed (no-op without one)."""
    limit = _DEADLINE.get()
    if limit is not None and time.perf_counter() > limit:
        raise OutOfTime(f"the time budget ran out during {what}")


def remaining() -> float | None:
    """Seconds left before the current deadline (negative once it has passed), or None
    without one: for a dependency's own time limit (HiGHS's ``time_limit``), so that one
    long call cannot run past the budget."""
    limit = _DEADLINE.get()
    return None if limit is None else limit - time.perf_counter()


@contextmanager
def no_deadline() -> Iterator[None]:
    """Run the block with no deadline: for a check whose verdict must not depend on the
    clock (the certificate's trial solve, which ends by its own iteration limit)."""
    token = _DEADLINE.set(None)
    try:
        yield
    finally:
        _DEADLINE.reset(token)
