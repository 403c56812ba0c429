"""A rigid hub with two identical elastic appendages (the paper's Section 4, Eqs. 27–29).

Hub angle ``θ``; each appendage is a uniform Euler–Bernoulli cantilever of length ``L``
clamped to the hub surface (radius ``r``), deflection ``w(x, t)`` for ``x ∈ [0, L]``; one
torque ``u`` on the hub.  Energies

``T = ½ Jh θ'² + 2·½ ∫ ρ ((r + x) θ' + w_t)² dx``,   ``V = 2·½ ∫ EI w_xx² dx``.

Assumed modes ``w = Σ ψ_i(x) q_i`` with the clamped–free beam shapes give ``M x'' + K x = b u``
for ``x = [θ, q_1, …, q_M]``; mass-normalised eigenvectors ``Φ`` (``ΦᵀMΦ = I``,
``ΦᵀKΦ = diag(ω²)``) give the modal form ``η_i'' + ω_i² η_i = β_i u`` with ``β = Φᵀ b``.

The default data are ours (the paper takes its data from its reference [4], whose table we do
not have): r = 0.5 m, Jh = 5 kg·m², L = 5 m, rho = 0.5 kg/m, EI = 100 N·m², umax = 5 N·m,
theta_f = 90°.

References
----------
J. L. Junkins and Y. Kim, *Introduction to Dynamics and Control of Flexible Structures*,
AIAA, 1993 (hub–appendage model, assumed modes); R. D. Blevins, *Formulas for Natural
Frequency and Mode Shape* (clamped–free beam functions).
"""

from __future__ import annotations

import math
from collections import OrderedDict
from collections.abc import Mapping
from functools import cache

import numpy as np

from ..core.contracts import Problem
from ..core.errors import InputError, SolveError
from ..core.records import SCALE_LIMIT, SCALE_RULE, ModalInfo, Outputs
from ..core.settings import Settings
from ..linear.problem import TimeOptimalProblem
from ..solver.certificate import intermediate_designs
from ..solver.modal import next_mode_design
from ..starts.base import SolveFunction, Start
from .hub_designer import design_sequence

NAME = "hub-appendages"
DEFAULTS = {"r": 0.5, "Jh": 5.0, "L": 5.0, "rho": 0.5, "EI": 100.0, "umax": 5.0,
            "theta_f": 90.0}
UNITS = {"r": "m", "Jh": "kg·m²", "L": "m", "rho": "kg/m", "EI": "N·m²", "umax": "N·m",
         "theta_f": "deg"}
_POSITIVE = ("L", "rho", "EI", "umax", "Jh")
_QUADRATURE_NODES = 40  # Gauss–Legendre nodes beyond 4 per unit of the largest βL


@cache
def clamped_free_roots(count: int) -> tuple[float, ...]:
    """The first ``count`` roots ``βL`` of ``cos z cosh z = -1`` (1.8751, 4.6941, …).

    Solved as ``cos z + 1/cosh z = 0``, which does not overflow, each bracketed in
    ``((i - 1/2)π - 1, (i - 1/2)π + 1)``.
    """
    from scipy.optimize import brentq

    roots = []
    for i in range(1, count + 1):
        centre = (i - 0.5) * math.pi
        lo, hi = max(centre - 1.0, 1e-3), centre + 1.0
        roots.append(brentq(lambda z: math.cos(z) + 1.0 / math.cosh(z), lo, hi, xtol=1e-15))
    return tuple(roots)


def mode_shape(z_L: float, s: np.ndarray, derivative: int = 0) -> np.ndarray:
    """Clamped–free mode shape (or its 2nd derivative / β²) at ``s = x/L ∈ [0, 1]``.

    ``φ = cosh βx − cos βx − σ (sinh βx − sin βx)``, ``σ = (cosh βL + cos βL)/(sinh βL + sin βL)``
    normalised so that ``∫₀ᴸ φ² dx = L``.  The textbook form subtracts terms of size
    ``e^{βL}`` (≈1e13 at the 10th mode) and keeps about 3 of 16 digits; here
    ``cosh z − σ sinh z = ½(1 − σ)e^{z} + ½(1 + σ)e^{−z}`` with
    ``(1 − σ) e^{z} = 2 e^{z − βL}(sin βL − cos βL − e^{−βL}) / (1 − e^{−2βL} + 2 e^{−βL} sin βL)``,
    every term bounded by a few units.

    Parameters
    ----------
    z_L : float
        ``βL``, a root of the frequency equation.
    s : ndarray
        Positions ``x/L``.
    derivative : {0, 2}
        0 for ``φ``; 2 for ``φ''/β²``.
    """
    z = z_L * np.asarray(s, dtype=float)
    decay = math.exp(-z_L)
    denominator = 1.0 - decay**2 + 2.0 * decay * math.sin(z_L)
    # σ itself, also without overflow: σ = (1 + e^{-2βL} + 2e^{-βL}cos βL)/(denominator)
    sigma = (1.0 + decay**2 + 2.0 * decay * math.cos(z_L)) / denominator
    growing = np.exp(z - z_L) * (math.sin(z_L) - math.cos(z_L) - decay) / denominator
    hyperbolic = growing + 0.5 * (1.0 + sigma) * np.exp(-z)  # cosh z − σ sinh z
    if derivative == 0:
        return hyperbolic - np.cos(z) + sigma * np.sin(z)
    if derivative == 2:  # φ''/β² = cosh z + cos z − σ (sinh z + sin z)
        return hyperbolic + np.cos(z) - sigma * np.sin(z)
    raise ValueError("derivative must be 0 or 2")


#: Modal data of the most recent parameter sets (see :meth:`HubAppendagesModel.modal`).
_MODAL_CACHE: OrderedDict = OrderedDict()
_MODAL_CACHE_SIZE = 64


class HubAppendagesModel:
    """The hub–appendage model: parameters, matrices, modal data and design problems."""

    name = NAME
    description = "rigid hub with two elastic appendages (assumed modes), torque on the hub"

    def __init__(self):
        self.defaults = dict(DEFAULTS)

    def values(self, overrides: Mapping[str, float] | None = None) -> dict[str, float]:
        """Defaults updated by ``overrides``, validated (lengths, inertias, stiffness > 0)."""
        values = dict(self.defaults)
        for key, value in (overrides or {}).items():
            if key not in values:
                known = ", ".join(self.defaults)
                raise InputError(f"unknown parameter `{key}` for model {NAME} (known: {known})")
            if isinstance(value, bool):
                raise InputError(f"parameter `{key}` must be a number")
            try:
                values[key] = float(value)
            except (TypeError, ValueError):
                raise InputError(f"parameter `{key}` must be a number, got {value!r}") from None
            if not math.isfinite(values[key]):
                raise InputError(f"parameter `{key}` must be finite, got {value!r}")
        for key in _POSITIVE:
            if not values[key] > 0:
                raise InputError(f"`{key}` must be positive, got {values[key]:g} {UNITS[key]}")
        if values["r"] < 0:
            raise InputError(f"`r` must be non-negative, got {values['r']:g} m")
        if values["theta_f"] == 0:
            raise InputError("`theta_f` must be non-zero: there is nothing to slew")
        return values

    def matrices(self, values: Mapping[str, float], assumed_modes: int = 10):
        """``M``, ``K``, ``b`` of ``M x'' + K x = b u`` for ``x = [θ, q_1 … q_M]``."""
        r, Jh, L, rho, EI = (values[k] for k in ("r", "Jh", "L", "rho", "EI"))
        roots = np.array(clamped_free_roots(assumed_modes))
        # products of two shapes oscillate like sin(2βL s): 4 nodes per unit of βL resolve
        # them to rounding
        nodes, weights = np.polynomial.legendre.leggauss(int(4 * roots[-1]) + _QUADRATURE_NODES)
        s = 0.5 * (nodes + 1.0)
        w = 0.5 * weights * L  # dx = L ds
        shapes = np.array([mode_shape(z, s) for z in roots])  # (M, nodes)
        curvatures = np.array([mode_shape(z, s, 2) * (z / L) ** 2 for z in roots])
        radius = r + L * s
        size = assumed_modes + 1
        M = np.zeros((size, size))
        K = np.zeros((size, size))
        M[0, 0] = Jh + 2 * rho * np.sum(w * radius**2)
        M[0, 1:] = M[1:, 0] = 2 * rho * shapes @ (w * radius)
        M[1:, 1:] = 2 * rho * (shapes * w) @ shapes.T
        K[1:, 1:] = 2 * EI * (curvatures * w) @ curvatures.T
        b = np.zeros(size)
        b[0] = 1.0
        return M, K, b

    def modal(self, values: Mapping[str, float], assumed_modes: int = 10) -> dict:
        """Frequencies ``ω_i`` (rad/s), participation ``β_i >= 0``, eigenvectors ``Φ``.

        Cached per parameter set, for every instance (the key is the whole parameter set, so
        an instance's own defaults cannot leak into another's): the designs for N = 0 … 10
        and their evaluations share it, and so do the CLI's calls in one process (5 ms each
        for 10 assumed modes).  The last :data:`_MODAL_CACHE_SIZE` sets are kept (a study
        over EI sees a new set per point).
        """
        key = (type(self).__qualname__, tuple(sorted(values.items())), int(assumed_modes))
        if key in _MODAL_CACHE:
            _MODAL_CACHE.move_to_end(key)
            return _MODAL_CACHE[key]
        data = self._modal(values, assumed_modes)
        _MODAL_CACHE[key] = data
        while len(_MODAL_CACHE) > _MODAL_CACHE_SIZE:
            _MODAL_CACHE.popitem(last=False)
        return data

    def _modal(self, values: Mapping[str, float], assumed_modes: int) -> dict:
        from scipy.linalg import eigh

        M, K, b = self.matrices(values, assumed_modes)
        for label, matrix in (("mass matrix", M), ("stiffness matrix", K)):
            if not np.all(np.isfinite(matrix)) or np.abs(matrix).max() > SCALE_LIMIT:
                raise InputError(f"the hub's {label} is out of scale for these parameters "
                                 f"(entries beyond {SCALE_LIMIT:.0e}); {SCALE_RULE}")
        try:
            omega2, Phi = eigh(K, M)
        except (np.linalg.LinAlgError, ValueError) as exc:
            raise InputError(f"the hub's modes cannot be computed for these parameters ({exc}):"
                             " the mass matrix must be positive definite; check the scales "
                             "of r, Jh, L, rho, EI") from None
        omega2[0] = 0.0  # the rigid mode: K has an exact null vector (θ = 1, q = 0)
        beta = Phi.T @ b
        flip = np.where(beta < 0, -1.0, 1.0)
        Phi, beta = Phi * flip, beta * flip
        return {"frequencies": np.sqrt(np.maximum(omega2, 0.0)), "participation": beta,
                "vectors": Phi, "M": M, "K": K, "b": b,
                "inertia": float(M[0, 0])}

    def problem(self, overrides: Mapping[str, float] | None = None, *, modes: int = 2,
                assumed_modes: int = 10) -> TimeOptimalProblem:
        """The design problem for the rigid mode plus ``modes`` flexible modes.

        State ``[η_0 … η_N, η_0' … η_N']``; target ``η_0 = θ_f / Φ[0, 0]`` at rest, the
        flexible modes at rest at zero (they are M-orthogonal to the rigid rotation).
        """
        values = self.values(overrides)
        assumed_modes = _check_count(assumed_modes, "assumed_modes", 1, 40)
        modes = _check_count(modes, "modes", 0, assumed_modes)
        data = self.modal(values, assumed_modes)
        count = modes + 1
        omega = data["frequencies"][:count]
        beta = data["participation"][:count]
        A = np.zeros((2 * count, 2 * count))
        A[:count, count:] = np.eye(count)
        A[count:, :count] = -np.diag(omega**2)
        B = np.concatenate([np.zeros(count), beta])
        theta_f = math.radians(values["theta_f"])
        xf = np.zeros(2 * count)
        xf[0] = theta_f / data["vectors"][0, 0]
        names = ["η0 (rigid)"] + [f"η{i}" for i in range(1, count)]
        names += [f"{n}'" for n in names]
        # outputs: hub angle θ = Φ[0, :N+1] η and its rate, in degrees, then the modes
        hub = np.zeros((2, 2 * count))
        hub[0, :count] = hub[1, count:] = np.degrees(data["vectors"][0, :count])
        outputs = Outputs(np.vstack([hub, np.eye(2 * count)]), np.zeros(2 * count + 2),
                          ("θ [deg]", "θ' [deg/s]", *names), physical=1)
        modal = ModalInfo(modes=modes, assumed_modes=assumed_modes,
                          frequencies=data["frequencies"], participation=data["participation"],
                          vectors=data["vectors"], data=data)
        return TimeOptimalProblem(
            A, B, np.zeros(2 * count), xf, values["umax"], name=NAME, state_names=names,
            parameters=values, model=self, outputs=outputs, modal=modal,
        )

    def evaluation_problem(self, values: Mapping[str, float]) -> TimeOptimalProblem:
        """The full model (rigid + 10 modes) on which residual vibration is judged."""
        return self.problem(values, modes=10, assumed_modes=10)

    def positions(self, problem: Problem) -> list[int]:
        """The modal displacements ``η_0 … η_N``."""
        return list(range(problem.n // 2))

    def residual_energy(self, x_final: np.ndarray, problem: Problem) -> float | None:
        """``½ Σ (η_i'² + ω_i² η_i²)`` of the flexible modes (constant after tf: no damping)."""
        count = problem.n // 2
        assert problem.modal is not None  # the hub's problems carry their modal data
        omega = problem.modal.frequencies[:count]
        eta, rate = x_final[:count], x_final[count:]
        return 0.5 * float(np.sum(rate[1:] ** 2 + omega[1:] ** 2 * eta[1:] ** 2))

    def starts(self, problem: Problem, init: str, settings: Settings,
               solve: SolveFunction) -> list[Start]:
        """A start for :func:`bangbang.solve` of a hub problem: the mode-by-mode continuation.

        The design for rigid + N modes is continued from the one for N − 1 (see
        :func:`bangbang.design_sequence`), which is much faster and surer than a fine-grid LP
        over all modes at once.
        """
        modal = problem.modal
        if modal is None or modal.modes == 0:  # the rigid design: the heuristic is exact
            return []

        def continue_over_modes():
            with intermediate_designs():  # the designs up to N − 1 only lead to the last
                designs = design_sequence(self, problem.parameters, max_modes=modal.modes - 1,
                                          assumed_modes=modal.assumed_modes, evaluate=False,
                                          **settings.to_dict())
            last, reached = designs[-1]["solution"], designs[-1]["modes"]
            if last.success and reached == modal.modes - 1:
                # the last step on `problem` itself: its certified Solution is the answer
                last, reached = next_mode_design(problem, last.control, settings.to_dict(),
                                                 solve), modal.modes
            if not last.success:
                raise SolveError(f"the mode-by-mode continuation stopped at N = {reached}: "
                                 f"{last.message}")
            return last, {"from_modes": 0, "steps": modal.modes}

        return [Start("continuation", continue_over_modes)]

    def evaluate(self, control, values: Mapping[str, float], assumed_modes: int = 10) -> dict:
        """Apply a control to the full model (rigid + ``assumed_modes`` modes).

        Returns the hub attitude error and rate at ``tf``, the residual vibration energy
        ``½ Σ (η_i'² + ω_i² η_i²)`` of the flexible modes at ``tf`` (constant afterwards:
        no damping), and the largest hub attitude excursion after ``tf``.
        """
        full = self.problem(values, modes=assumed_modes, assumed_modes=assumed_modes)
        nodes, _ = full.dynamics.propagate(full.x0, control.levels, control.durations)
        x = nodes[-1]
        count = assumed_modes + 1
        modal = full.modal
        assert modal is not None  # the hub's problems carry their modal data
        omega = modal.frequencies
        eta, rate = x[:count], x[count:]
        energy = 0.5 * float(np.sum(rate[1:] ** 2 + omega[1:] ** 2 * eta[1:] ** 2))
        hub = full.output_matrix[:2] @ x
        theta_f = values["theta_f"]
        # attitude after tf: free vibration of the flexible modes about the final rigid motion
        t = np.linspace(0.0, 4 * 2 * math.pi / omega[1], 4001)
        phases = np.outer(t, omega[1:])
        flexible = eta[1:] * np.cos(phases) + np.divide(
            rate[1:], omega[1:]) * np.sin(phases)
        rigid = eta[0] + rate[0] * t
        theta = np.degrees(modal.vectors[0, 0] * rigid
                           + flexible @ modal.vectors[0, 1:])
        return {
            "assumed_modes": assumed_modes,
            "attitude_error_deg": float(hub[0] - theta_f),
            "attitude_rate_deg_s": float(hub[1]),
            "residual_energy": energy,
            "max_attitude_error_after_tf_deg": float(np.max(np.abs(theta - theta_f))),
        }

    def depends_on(self, name: str) -> bool:
        """True when the design dynamics (``A``, ``B``) depend on parameter ``name``.

        All of ``r, Jh, L, rho, EI`` enter the frequencies or the participation factors;
        ``umax`` and ``theta_f`` do not.
        """
        return name in ("r", "Jh", "L", "rho", "EI")

    def derivatives(self, values: Mapping[str, float], names, order: int, *, modes: int = 2,
                    assumed_modes: int = 10) -> dict:
        """Exact derivatives of the design problem's ``A, B, x0, xf`` with respect to ``EI``.

        ``K`` is proportional to ``EI`` and ``M`` does not contain it, so the mass-normalised
        eigenvectors ``Φ`` (hence ``β = Φᵀb`` and the target) do not depend on ``EI`` and
        ``ω_i² ∝ EI``: ``∂A/∂EI`` is ``A``'s block ``-diag(ω²)`` divided by ``EI`` and every
        higher derivative, and every derivative of ``B, x0, xf``, is zero.  Other parameters
        change the mode shapes and are not supported.

        Parameters
        ----------
        values : mapping
            Parameter values.
        names : sequence of str
            Must be ``["EI"]``.
        order : int
            Highest order.
        modes, assumed_modes : int, default 2, 10
            The size of the problem (as in :meth:`problem`); :func:`bangbang.robustify` passes
            those of the problem it makes robust.

        Returns
        -------
        dict
            ``(count,) -> (D A, D B, D x0, D xf)`` for ``count = 0 … order``, the layout of
            :meth:`bangbang.model.LinearModel.derivatives`.

        Raises
        ------
        InputError
            For any parameter but ``EI``.
        """
        names = list(names)
        if names != ["EI"]:
            raise InputError(
                f"exact derivatives of {NAME} are available for `EI` only, got {names}: the "
                "other parameters change the mode shapes"
            )
        problem = self.problem(values, modes=modes, assumed_modes=assumed_modes)
        n, count = problem.n, problem.n // 2
        zero = np.zeros(n)
        result = {(0,): (problem.A.copy(), problem.B.copy(), problem.x0.copy(),
                         problem.xf.copy())}
        for k in range(1, int(order) + 1):
            dA = np.zeros((n, n))
            if k == 1:
                dA[count:, :count] = problem.A[count:, :count] / problem.parameters["EI"]
            result[(k,)] = (dA, zero.copy(), zero.copy(), zero.copy())
        return result


def _check_count(value, name: str, lo: int, hi: int) -> int:
    if isinstance(value, bool) or int(value) != value:
        raise InputError(f"`{name}` must be an integer, got {value!r}")
    value = int(value)
    if not lo <= value <= hi:
        raise InputError(f"`{name}` must be in {lo} … {hi}, got {value}")
    return value


def model() -> HubAppendagesModel:
    """The parametrised hub–appendage model."""
    return HubAppendagesModel()


def hub_appendages(modes: int = 2, assumed_modes: int = 10, **parameters) -> TimeOptimalProblem:
    """The design problem for rigid + ``modes`` flexible modes (see :class:`HubAppendagesModel`).

    Parameters
    ----------
    modes : int, default 2
        Flexible modes in the design model (besides the rigid rotation).
    assumed_modes : int, default 10
        Assumed modes of the beam model the modes are computed from.
    **parameters
        Any of ``r Jh L rho EI umax theta_f`` (defaults 0.5 m, 5 kg·m², 5 m, 0.5 kg/m,
        100 N·m², 5 N·m, 90°).

    Returns
    -------
    TimeOptimalProblem
    """
    return model().problem(parameters, modes=modes, assumed_modes=assumed_modes)
