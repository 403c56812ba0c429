"""The minimum-time problem: dynamics, boundary conditions and control bounds."""

from __future__ import annotations

from dataclasses import KW_ONLY, dataclass, field
from typing import Any

import numpy as np

from ..core.errors import InputError
from ..core.records import (
    Cost,
    LinearTarget,
    ModalInfo,
    OutputsView,
    RobustRecord,
    as_array,
    check_scale,
    settle_record,
)
from .dynamics import LinearDynamics, make_dynamics

__all__ = ["TimeOptimalProblem", "controllability_margin"]

#: Relative PBH margin below which (A, B) counts as uncontrollable.  The margin
#: ``min_λ σ_min([A - λI, B]) / ‖[A B]‖`` over the eigenvalues λ of A, after balancing by a
#: diagonal similarity, estimates the relative distance to the nearest uncontrollable pair
#: (Eising 1984).  Below 1e-9 the pair is
#: uncontrollable within a relative perturbation of 1e-9 — far below any model's accuracy, and
#: the time-optimal control of such a pair cannot be computed reliably in double precision.
CONTROLLABILITY_TOL = 1e-9
#: Up to this many states the PBH pencils are decomposed in one batched call.
_BATCHED_PENCILS = 32


def controllability_margin(A: np.ndarray, B: np.ndarray) -> float:
    """Relative Popov–Belevitch–Hautus margin of ``(A, B)``.

    Returns ``min_λ σ_min([A - λI, B]) / ‖[A B]‖₂`` over the eigenvalues ``λ`` of ``A``, for
    the pair balanced by a diagonal similarity (which preserves controllability): zero for
    an uncontrollable pair, of order one for a well controllable one.

    References
    ----------
    R. Eising, "Between controllable and uncontrollable", Systems & Control Letters 4 (1984).
    """
    from scipy.linalg import matrix_balance

    n = A.shape[0]
    B = B.reshape(n, -1)
    # a diagonal similarity changes no controllability property, but removes the scale
    # artefact of coordinates like [η, η'] whose rows differ by ω² (flexible structures)
    stacked = np.zeros((n + B.shape[1], n + B.shape[1]))
    stacked[:n, :n], stacked[:n, n:] = A, B
    _, (scale_vector, _) = matrix_balance(stacked, permute=False, separate=True)
    T = scale_vector[:n]
    A = A * T[None, :] / T[:, None]
    B = B * scale_vector[n:][None, :] / T[:, None]
    scale = np.linalg.norm(np.hstack([A, B]), 2)
    if scale == 0.0:
        return 0.0
    eigenvalues = np.linalg.eigvals(A)
    if n <= _BATCHED_PENCILS:
        # one batched SVD of the n pencils [A - λI, B]: a loop of n SVDs costs n calls
        pencils = np.zeros((n, n, n + B.shape[1]), dtype=eigenvalues.dtype)
        pencils[:, :, :n] = A[None, :, :] - eigenvalues[:, None, None] * np.eye(n)[None, :, :]
        pencils[:, :, n:] = B[None, :, :]
        margin = float(np.linalg.svd(pencils, compute_uv=False)[:, -1].min())
    else:  # the batch would hold n³ numbers (163 MB at n = 150): one pencil at a time
        margin = min(float(np.linalg.svd(np.hstack([A - eigenvalue * np.eye(n), B]),
                                         compute_uv=False)[-1]) for eigenvalue in eigenvalues)
    return float(margin / scale)


@dataclass(frozen=True, eq=False, repr=False)
class TimeOptimalProblem(OutputsView):
    """Steer ``x' = A x + B u`` from ``x0`` to ``xf`` in minimum time with ``umin <= u <= umax``.

    An immutable record: copies with changes are made by :func:`dataclasses.replace`.

    Parameters
    ----------
    A : array_like, shape (n, n), or a state-space object
        The system matrix.  An object with attributes ``A`` and ``B`` (e.g. a
        ``control.StateSpace`` from python-control) may be passed instead, with ``B`` omitted.
    B : array_like, shape (n,) or (n, m)
        The input vector, or one column per input for ``m`` inputs.
    x0, xf : array_like, shape (n,)
        Initial and target states; entries of ``xf`` that are ``None`` or NaN are free (the
        target is then ``x_i(tf) = xf_i`` for the others only).
    umax : float or sequence of m floats, default 1.0
        Upper control bound (per input; a scalar applies to every input).
    umin : float or sequence of m floats, optional
        Lower control bound; defaults to ``-umax``.
    target : LinearTarget or tuple (C, d), optional
        A target set ``C x(tf) = d`` instead of ``xf`` (which is then omitted).
    cost : Cost, optional
        What is minimised: the final time (default), ``tf + c ∫|u|`` (``Cost("fuel-time",
        weight=c)``) or ``∫|u|`` at a fixed final time (``Cost("fuel", horizon=T)``).
    name : str, optional
        A label used in reports.
    state_names : sequence of str, optional
        Names of the states, for plots and tables.
    parameters : mapping, optional
        The parameter values the matrices were built from (recorded in results).
    model : ParametrisedModel, optional
        The parametrised model the problem came from, if any.
    robust : RobustRecord, optional
        What :func:`bangbang.robustify` did, for a robust problem.
    nominal : TimeOptimalProblem, optional
        The problem a robust problem was made from.
    modal : ModalInfo, optional
        Modal data of a flexible-structure problem.
    outputs : Outputs, optional
        The physical outputs of a problem in abstract coordinates (default: the states).

    Raises
    ------
    InputError
        On wrong shapes, non-finite entries, ``umin >= umax``, an uncontrollable pair, or
        ``x0 == xf``.
    """

    A: Any
    B: Any = None
    x0: Any = None
    xf: Any = None
    umax: float = 1.0
    umin: Any = None  # a float once validated (-umax by default)
    _: KW_ONLY
    name: Any = None  # a str once validated ("problem" by default)
    state_names: Any = None  # a sequence of str; a tuple once validated
    parameters: Any = None  # a mapping of str to float; a dict once validated
    model: Any = None
    robust: RobustRecord | None = None
    nominal: Any = None
    modal: ModalInfo | None = None
    outputs: Any = None  # Outputs; the identity map when not given
    target: Any = None  # a LinearTarget once validated, None for a target point
    cost: Any = None  # a Cost once validated (the final time by default)
    n: int = field(init=False)
    inputs: int = field(init=False)
    dynamics: LinearDynamics = field(init=False)
    controllability_margin: float = field(init=False)

    def __post_init__(self):
        A, B, x0, xf = self.A, self.B, self.x0, self.xf
        if A is None:
            raise InputError("`A` must be a square n×n matrix of numbers (or a state-space "
                             "object with `A` and `B`), got None")
        if B is None and not isinstance(A, np.ndarray | list | tuple):
            A, B = _state_space_matrices(A)
        if B is None:
            raise InputError("`B` is required (or pass a state-space object as `A`)")
        target = self.target
        if target is not None and not isinstance(target, LinearTarget):
            if not (isinstance(target, tuple | list) and len(target) == 2):
                raise InputError("`target` must be a LinearTarget or a pair (C, d)")
            target = LinearTarget(*target)
        if x0 is None or (xf is None and target is None):
            raise InputError("`x0` and `xf` are both required")
        A = as_array(A, "A")
        if A.ndim != 2 or A.shape[0] != A.shape[1] or A.shape[0] == 0:
            got = "×".join(map(str, A.shape)) or "a scalar"
            raise InputError(f"`A` must be a square n×n matrix, got {got}")
        n = A.shape[0]
        B = as_array(B, "B")
        if B.ndim == 2 and B.shape[1] == 1:
            B = B[:, 0]
        if B.ndim not in (1, 2) or B.size == 0:
            raise InputError(
                f"`B` must be a vector of {n} entries or an {n}×m matrix (one column per "
                f"input), got shape {'×'.join(map(str, B.shape))}"
            )
        if B.shape[0] != n:
            raise InputError(f"`B` must have {n} rows to match `A` ({n}×{n}), got {B.shape[0]}")
        check_scale("A", A)
        check_scale("B", B)
        inputs = 1 if B.ndim == 1 else B.shape[1]
        settle_record(self, n, x0, xf, self.umax, self.umin, inputs, target)
        if target is None and np.any(np.isnan(self.xf)):
            target = LinearTarget.from_free(self.xf)
        object.__setattr__(self, "target", target)
        object.__setattr__(self, "inputs", inputs)
        cost = self.cost if isinstance(self.cost, Cost) else (
            Cost() if self.cost is None else Cost(str(self.cost)))
        object.__setattr__(self, "cost", cost)
        margin = controllability_margin(A, B)
        if margin < CONTROLLABILITY_TOL:
            raise InputError(
                f"(`A`, `B`) is not controllable (PBH margin {margin:.1e} < "
                f"{CONTROLLABILITY_TOL:.0e}): some states cannot be steered by the input;"
                " remove them or change `B`"
            )
        dynamics = make_dynamics(A, B)
        object.__setattr__(self, "dynamics", dynamics)
        object.__setattr__(self, "A", dynamics.A)
        object.__setattr__(self, "B", dynamics.B)
        object.__setattr__(self, "controllability_margin", margin)

    @property
    def control_set(self) -> None:
        """None: a linear problem's control ranges over its bounds."""
        return None

    @property
    def is_linear(self) -> bool:
        """True for linear dynamics (the certificate then proves global optimality)."""
        return True

    def __repr__(self) -> str:
        if self.inputs == 1:
            bounds = f"umin={self.umin:g}, umax={self.umax:g}"
        else:
            bounds = (f"inputs={self.inputs}, umin={np.asarray(self.umin).tolist()}, "
                      f"umax={np.asarray(self.umax).tolist()}")
        target = "" if self.target is None else f", target rows={self.target.matrix.shape[0]}"
        return f"TimeOptimalProblem(name={self.name!r}, n={self.n}, {bounds}{target})"


def _state_space_matrices(system) -> tuple[Any, Any]:
    """``(A, B)`` of a state-space object such as python-control's ``StateSpace``."""
    A, B = getattr(system, "A", None), getattr(system, "B", None)
    if A is None or B is None:
        raise InputError("`A` must be a matrix or a state-space object with `A` and `B`")
    return np.asarray(A), np.asarray(B)
