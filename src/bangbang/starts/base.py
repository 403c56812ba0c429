"""The start protocol: where a solve's structure and first switch times come from.

A start strategy turns a problem into an ordered list of :class:`Start` entries; the solver
tries them in turn.  A start is deferred (its ``make`` runs only when its turn comes) and may
decline: :class:`NoCandidate` means "nothing to offer here" and is skipped silently, while a
:class:`~bangbang.SolveError` is a real failure, reported in the message of a failed solve.
Strategies that solve easier problems (the linearisation, continuation) are handed the solve
function, so this layer never imports the solver.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

from ..core.control import BangBang
from ..core.settings import Settings

__all__ = ["NoCandidate", "SolveFunction", "Start", "StartInfo", "StartStrategy"]


class NoCandidate(Exception):
    """A start has nothing to offer for this problem (skipped silently, not a failure)."""


#: :func:`bangbang.solve`, as the starts that solve easier problems are handed it:
#: ``solve(problem, guess=None, *, init="auto", **settings) -> Solution``.
SolveFunction = Callable[..., Any]


@dataclass(frozen=True)
class Start:
    """One entry of a start plan.

    Attributes
    ----------
    label : str
        The ``init.method`` the solution reports when this start wins.
    make : callable
        ``make() -> (BangBang, details)``; may raise :class:`NoCandidate` or ``SolveError``.
        A start that solved the problem itself (the hub's continuation, whose last step is
        the problem) may return its certified ``Solution`` in place of the ``BangBang``: it is
        the answer, not shot and certified again.
    max_iter : int or None
        Newton budget of this start (None: the solve's own).
    """

    label: str
    make: Callable[[], tuple[Any, dict]]
    max_iter: int | None = None

    @classmethod
    def given(cls, label: str, guess: BangBang, max_iter: int | None = None) -> Start:
        """A start whose candidate is already known."""
        return cls(label, lambda: (guess, {}), max_iter)


@runtime_checkable
class StartStrategy(Protocol):
    """Makes the start plan of a problem.

    A parametrised model may be one too: its starts then come first under ``init="auto"``
    (the hub's mode-by-mode continuation), before the default plan.
    """

    def starts(self, problem: Any, init: str, settings: Settings,
               solve: SolveFunction) -> list[Start]:
        """The starts to try, most promising first."""
        ...


@dataclass(frozen=True)
class StartInfo(Mapping):
    """How the guess of a solution was obtained (the solution JSON's ``init``).

    A read-only mapping over the same keys as the JSON: ``method``, ``requested``,
    ``attempts`` and the start's own details (``cells``, ``lp_solves``, ``steps``, ``path``,
    ``repaired``, …).
    """

    method: str
    requested: str
    attempts: int = 1
    details: Mapping[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """The JSON fields."""
        return {"method": self.method, "requested": self.requested,
                "attempts": self.attempts, **self.details}

    def with_details(self, **details: Any) -> StartInfo:
        """A copy with more details."""
        return StartInfo(self.method, self.requested, self.attempts,
                         {**self.details, **details})

    def __getitem__(self, key: str) -> Any:
        return self.to_dict()[key]

    def __iter__(self) -> Iterator[str]:
        return iter(self.to_dict())

    def __len__(self) -> int:
        return len(self.to_dict())
