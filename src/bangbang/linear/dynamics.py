"""Linear dynamics ``x' = A x + B u`` with exact arcs by the matrix exponential.

Under a constant control ``u`` the state after an arc of length ``Δt`` is the upper block of
``expm([[A, B u], [0, 0]] Δt) [x; 1]``, exact up to rounding: no ODE solver is involved.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import expm

from .pontryagin import BackwardLinearPontryagin, LinearPontryagin, sample_powers

__all__ = ["LinearDynamics", "ModalDynamics", "MultiInputDynamics", "make_dynamics",
           "sample_powers"]


#: ``‖e^{-Aᵀ tf}‖₁`` above which the certificate anchors the co-states at ``tf``: forward,
#: the rows of the co-state BVP then span more than 8 orders of magnitude per unit of λ(0).
BACKWARD_GROWTH = 1e8
#: Above this growth either anchor may lose the digits the 1e-8 tests need (H's rounding is
#: about eps · growth · the conditioning: a fuzz case with 2.9e7 had max |H| = 5.9e-8
#: forward), so a failed certificate is judged again in the other anchor
#: (:meth:`LinearDynamics.other_anchor`).
ALTERNATE_GROWTH = 1e6
#: The exponentials are taken of ``D⁻¹ A D``, and :meth:`LinearDynamics.growth` measured in
#: it (``D`` LAPACK's diagonal balancing, powers of 2, so exact) when that shrinks ``‖A‖₁``
#: by more than this factor.  In states 1e16 apart (x → diag(1e-8, 1e8) x of an oscillator)
#: ``‖e^{A t}‖₁`` is 1e16 though nothing grows, and unbalanced, the shooting stalled at
#: iteration 6 with a miss of 7.5e-9, on a target it reaches and certifies balanced.  Below
#: this gain balancing changes answers only in their last bits; no fuzz matrix comes near it.
BALANCE_GAIN = 16.0


class LinearDynamics:
    """Single-input linear time-invariant dynamics ``x' = A x + B u``.

    Parameters
    ----------
    A : array_like, shape (n, n)
    B : array_like, shape (n,) or (n, 1)

    Notes
    -----
    Inputs are validated by :class:`bangbang.TimeOptimalProblem`; this class assumes finite
    arrays of matching shapes.
    """

    is_linear = True
    inputs = 1

    def __init__(self, A, B):
        self.A = np.array(A, dtype=float)
        self.B = np.array(B, dtype=float).reshape(-1)
        self.n = self.A.shape[0]

    @property
    def fastest_rate(self) -> float:
        """``max |eig(A)|`` (rad/s): sets the sampling of grids; computed once."""
        if "_fastest_rate" not in self.__dict__:
            eigenvalues = np.linalg.eigvals(self.A) if self.A.size else np.zeros(1)
            self._fastest_rate = float(np.max(np.abs(eigenvalues)))
        return self._fastest_rate

    @property
    def modal_rows(self) -> np.ndarray | None:
        """A real basis of ``A``'s left eigenvectors (one row per mode, the real and
        imaginary parts of a complex pair), or None when ``A`` is defective or its
        eigenvectors are ill-conditioned (``cond > 1e8``); computed once.

        The end conditions in these rows separate the modes: where an unstable or fast mode
        grows by ``e^{λ tf}`` over the horizon, every column of ``∂x(tf)/∂t`` points along
        it in the states' own coordinates and the Jacobian looks singular (reciprocal
        condition 2e-18 in a fuzz case with ``λ tf ≈ 28``); row by row in modes it does not
        (3e-5 there).
        """
        if "_modal_rows" not in self.__dict__:
            self._modal_rows = _real_left_eigenvectors(self.A)
        return self._modal_rows

    @property
    def balancing(self) -> np.ndarray | None:
        """The diagonal ``D`` (powers of 2) of :data:`BALANCE_GAIN`, or None when ``A`` is
        balanced enough as it is; computed once."""
        if "_balancing" not in self.__dict__:
            self._balancing = _balancing(self.A)
        return self._balancing

    @property
    def block_norm(self) -> float:
        """``‖A‖₁`` in the coordinates the exponentials are taken in (:attr:`balancing`);
        computed once."""
        if "_block_norm" not in self.__dict__:
            D = self.balancing
            self._block_norm = float(np.abs(self.A if D is None else
                                            self.A * D[None, :] / D[:, None]).sum(axis=0).max())
        return self._block_norm

    def _expm(self, M: np.ndarray) -> np.ndarray:
        """``expm`` of a stack of ``A t`` blocks (``(k, n, n)``) or of augmented arc
        matrices (``(k, n + 1, n + 1)``), in balanced coordinates when :attr:`balancing`
        says so; the similarity is exact."""
        D = self.balancing
        if D is None:
            return expm(M)
        scale = np.append(D, np.ones(M.shape[-1] - self.n))
        E = expm(M * (scale[None, None, :] / scale[None, :, None]))
        return E * (scale[None, :, None] / scale[None, None, :])

    def growth(self, matrices: np.ndarray, costate: bool = False) -> float:
        """``max ‖M‖₁`` over a stack of state transitions ``e^{A t}`` (or co-state ones,
        ``costate=True``), in the balanced coordinates of :attr:`balancing`: how much the
        states grow, which a change of their units does not alter (inf on overflow)."""
        D = self.balancing
        if D is not None:
            ratio = D[:, None] / D[None, :] if costate else D[None, :] / D[:, None]
            matrices = matrices * ratio
        with np.errstate(over="ignore", invalid="ignore"):
            growth = float(np.max(np.abs(matrices).sum(axis=-2)))
        return growth if np.isfinite(growth) else float("inf")

    def rhs(self, x: np.ndarray, u: float) -> np.ndarray:
        """The vector field ``A x + B u``."""
        return self.A @ x + self.B * u

    def jacobian(self, x: np.ndarray, u: float) -> np.ndarray:
        """``∂f/∂x = A``."""
        return self.A

    def input_field(self, x: np.ndarray) -> np.ndarray:
        """``b(x) = B``."""
        return self.B

    def _moved(self, transition: np.ndarray, jump) -> np.ndarray:
        """``Φ B Δu``: how a control jump at a switch moves the final state."""
        return transition @ self.B * jump

    def pontryagin(self, x0, levels, edges) -> LinearPontryagin:
        """The certificate's view of the trajectory: co-states in closed form.

        Anchored at ``tf`` (:class:`BackwardLinearPontryagin`) when ``e^{-Aᵀ tf}`` is large
        (strongly damped modes grow that fast backward in the co-state equation's forward
        direction): above :data:`BACKWARD_GROWTH` the forward rows lose their digits, and
        from :data:`ALTERNATE_GROWTH` the anchor whose map grows less is taken.
        """
        levels = np.asarray(levels, dtype=float)
        transitions = self.costate_transition(edges)  # Ψ at 0, each switch, tf: kept
        growth = self.growth(transitions[-1:], costate=True)
        if self._anchors_at_tf(growth, edges[-1]):
            return BackwardLinearPontryagin(self, x0, levels, edges, transitions)
        return LinearPontryagin(self, x0, levels, edges, transitions)

    def other_anchor(self, x0, levels, edges) -> LinearPontryagin | None:
        """The view :meth:`pontryagin` did not choose, when the co-states grow by more than
        :data:`ALTERNATE_GROWTH` over the horizon (else None: forward is accurate)."""
        levels = np.asarray(levels, dtype=float)
        growth = self.growth(self.costate_transition([edges[-1]]), costate=True)
        if growth <= ALTERNATE_GROWTH:
            return None
        if self._anchors_at_tf(growth, edges[-1]):
            return LinearPontryagin(self, x0, levels, edges)
        return BackwardLinearPontryagin(self, x0, levels, edges)

    def _anchors_at_tf(self, growth: float, final_time: float) -> bool:
        """Whether :meth:`pontryagin` anchors at ``tf``, given ``growth = ‖e^{-Aᵀ tf}‖₁``:
        beyond :data:`BACKWARD_GROWTH`, and from :data:`ALTERNATE_GROWTH` when the backward
        map grows less (which anchor passed used to depend on the last bits of the switch
        times: fuzz seed 87, 2.9e7 forward and 1 backward, max |H| 7e-8 forward, 5e-15 at
        tf)."""
        return not growth <= BACKWARD_GROWTH or (
            growth > ALTERNATE_GROWTH
            and self.growth(self.transitions([final_time])) < growth)

    def _augmented(self, levels: np.ndarray, durations: np.ndarray) -> np.ndarray:
        n = self.n
        k = len(levels)
        M = np.zeros((k, n + 1, n + 1))
        M[:, :n, :n] = self.A
        M[:, :n, n] = self.B[None, :] * np.asarray(levels, dtype=float)[:, None]
        return M * np.asarray(durations, dtype=float)[:, None, None]

    def arc_maps(self, levels, durations) -> np.ndarray:
        """Affine maps of a sequence of arcs.

        Parameters
        ----------
        levels, durations : array_like, shape (k,)
            Control level and length of each arc.

        Returns
        -------
        ndarray, shape (k, n + 1, n + 1)
            ``E_k = expm([[A, B u_k], [0, 0]] Δt_k)``: ``[x_end; 1] = E_k [x_start; 1]``.
        """
        # E_k is linear in its last column, so that column is exponentiated at the size of
        # the A Δt block and scaled after: expm squares by the whole matrix's norm, and with
        # |B u| ~ 1e9 (the fuzz's huge units) e^{A Δt} came out with errors ~1e-9 where
        # 1e-16 was due, which made singular Jacobians look regular (seed 253's heuristic then
        # led far astray).  Tied to A Δt, the matrix is the same in any units of the control
        # and of time (a column of unit size per Δt was not: 3e-14 in time units of 1e-9)
        # (the ratio is a power of 2, so the scaling is exact; ‖A Δt‖₁ = ‖A‖₁ |Δt|, computed
        # once per dynamics, keeps this at a few µs a call)
        # (measured in the balanced coordinates the exponential is taken in: there the drive
        # column has each state's own scale)
        M = self._augmented(levels, durations)
        n = self.n
        D = self.balancing
        column = np.abs(M[:, :n, n] if D is None else M[:, :n, n] / D).sum(axis=1)
        size = np.abs(np.asarray(durations, dtype=float).reshape(-1)) * (self.block_norm or 1.0)
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            _, exponent = np.frexp(column / size)
        ratio = np.where((column > 0) & (size > 0), np.ldexp(1.0, exponent), 1.0)
        M[:, :n, n] /= ratio[:, None]
        E = self._expm(M)
        E[:, :n, n] *= ratio[:, None]
        # the last row is exactly (0 … 0, 1); expm's rounding leaves ~1e-17 there, which
        # multiplies x (1e6 in the benchmark at d = 1e6) into the next arc's "1", and so by
        # its drive column: errors of 1e-11 relative, and a Newton that stalled above tol
        E[:, n, :n] = 0.0
        E[:, n, n] = 1.0
        return E

    def transitions(self, times) -> np.ndarray:
        """``e^{A t}`` for each ``t`` (shape ``(len(times), n, n)``)."""
        times = np.asarray(times, dtype=float).reshape(-1)
        return self._expm(self.A[None, :, :] * times[:, None, None])

    def states_at(self, nodes, levels, edges, t) -> np.ndarray:
        """Exact states at arbitrary times ``t`` inside ``[edges[0], edges[-1]]``.

        Parameters
        ----------
        nodes : ndarray, shape (k + 1, n)
            States at the arc boundaries (from :meth:`propagate`).
        levels : ndarray, shape (k,)
        edges : ndarray, shape (k + 1,)
        t : ndarray
        """
        t = np.asarray(t, dtype=float).reshape(-1)
        index = np.clip(np.searchsorted(edges, t, side="right") - 1, 0, len(levels) - 1)
        maps = self.arc_maps(np.asarray(levels)[index], t - edges[index])
        starts = np.hstack([nodes[index], np.ones((len(t), 1))])
        return np.einsum("kab,kb->ka", maps, starts)[:, :-1]

    def propagate(self, x0, levels, durations):
        """States at the arc boundaries.

        Returns
        -------
        nodes : ndarray, shape (k + 1, n)
            ``x`` at ``t = 0``, at each switch and at ``tf``.
        maps : ndarray, shape (k, n + 1, n + 1)
            The arc maps (see :meth:`arc_maps`), reused by the exact Jacobian.
        """
        x0 = np.asarray(x0, dtype=float)
        levels = np.asarray(levels, dtype=float)
        durations = np.asarray(durations, dtype=float)
        # the certificate propagates the shooting's last iterate again: the last two results
        # are kept, keyed by their exact inputs (callers get copies to do with as they like)
        key = (x0.tobytes(), levels.tobytes(), levels.shape, durations.tobytes())
        for known, (nodes, maps) in self.__dict__.get("_propagated", ()):
            if known == key:
                return nodes.copy(), maps.copy()
        maps = self.arc_maps(levels, durations)
        nodes = np.empty((len(maps) + 1, self.n))
        v = np.append(x0, 1.0)
        nodes[0] = x0
        for k, E in enumerate(maps):  # one small product per arc, not per time step
            v = E @ v
            nodes[k + 1] = v[:-1]
        self._propagated = (*self.__dict__.get("_propagated", ())[-1:],
                            (key, (nodes.copy(), maps.copy())))
        return nodes, maps

    def sample_arcs(self, starts, levels, durations, count: int):
        """States on a uniform grid of ``count + 1`` points inside every arc.

        Parameters
        ----------
        starts : ndarray, shape (k, n)
            The state at the start of each arc.
        levels : ndarray, shape (k,)
            The control level of each arc.
        durations : ndarray, shape (k,)
            The arc lengths.
        count : int
            Grid intervals per arc.

        Returns
        -------
        ndarray, shape (k, count + 1, n)
        """
        durations = np.asarray(durations, dtype=float)
        steps = self.arc_maps(levels, durations / count)
        starts = np.hstack([np.asarray(starts, dtype=float), np.ones((len(durations), 1))])
        return sample_powers(steps, starts, count)[:, :, : self.n]

    def sample_costates(self, costate_nodes, durations, count: int):
        """Co-states ``λ' = -Aᵀ λ`` on the same grid as :meth:`sample_arcs`.

        Parameters
        ----------
        costate_nodes : ndarray, shape (k, n)
            ``λ`` at the start of every arc.
        durations : ndarray, shape (k,)
            The arc lengths.
        count : int
            Grid intervals per arc.
        """
        durations = np.asarray(durations, dtype=float)
        steps = self.costate_transition(durations / count)
        return sample_powers(steps, np.asarray(costate_nodes, dtype=float), count)

    def costate_transition(self, times) -> np.ndarray:
        """``Ψ(t) = e^{-Aᵀ t}`` for each ``t`` (so ``λ(t) = Ψ(t) λ(0)``).

        Returns
        -------
        ndarray, shape (len(times), n, n)
        """
        times = np.asarray(times, dtype=float).reshape(-1)
        return self.transitions(-times).transpose(0, 2, 1)

    def endpoint(self, x0, levels, edges, jacobian: bool = True):
        """Final state and its exact Jacobian with respect to ``(t_1, …, t_N, tf)``.

        Parameters
        ----------
        x0 : ndarray, shape (n,)
        levels : ndarray, shape (N + 1,)
        edges : ndarray, shape (N + 2,)
            ``[0, t_1, …, t_N, tf]``.
        jacobian : bool
            Whether to compute the Jacobian.

        Returns
        -------
        x_final : ndarray, shape (n,)
        J : ndarray, shape (n, N + 1) or None
            ``∂x(tf)/∂t_i = e^{A(tf - t_i)} B (u_i - u_{i+1})``,
            ``∂x(tf)/∂tf = A x(tf) + B u_{N+1}``.
        """
        nodes, maps = self.propagate(x0, levels, np.diff(edges))
        x_final = nodes[-1]
        if not jacobian:
            return x_final, None
        n = self.n
        switches = len(levels) - 1
        J = np.empty((n, switches + 1))
        # e^{A(tf - t_i)} is the product of the later arcs' transition blocks, built from the end
        transition = np.eye(n)
        for i in range(switches, 0, -1):
            transition = transition @ maps[i][:n, :n]
            J[:, i - 1] = self._moved(transition, levels[i - 1] - levels[i])
        J[:, switches] = self.rhs(x_final, levels[-1])
        return x_final, J


class ModalDynamics(LinearDynamics):
    """Decoupled modes ``η_i'' + ω_i² η_i = β_i u``: arcs in closed form, no ``expm``.

    The state is ``x = [η; η']``, so ``A = [[0, I], [-diag(ω²), 0]]`` and ``B = [0; β]``
    (flexible structures in modal coordinates, rigid modes with ``ω = 0``).  Use
    :func:`make_dynamics`, which recognises the structure.

    Parameters
    ----------
    A : ndarray, shape (2m, 2m)
        ``[[0, I], [-diag(ω²), 0]]``.
    B : ndarray, shape (2m,)
        ``[0; β]``.
    """

    def __init__(self, A, B):
        super().__init__(A, B)
        self.m = self.n // 2
        self.omega = np.sqrt(np.maximum(-np.diag(self.A[self.m :, : self.m]), 0.0))
        self.beta = self.B[self.m :]

    def _blocks(self, times):
        """cos, sin/ω, -ω sin per mode and time, with the ω → 0 limits exact."""
        times = np.asarray(times, dtype=float).reshape(-1, 1)
        omega = self.omega[None, :]
        phase = omega * times
        cos, sin = np.cos(phase), np.sin(phase)
        # below phase 1e-3 the series (errors ~phase⁶/5040) replace sin/ω and (1 - cos)/ω²,
        # which lose every digit when ω² is denormal (ω ~ 1e-161) and are 0/0 at ω = 0
        small = np.abs(phase) < 1e-3
        safe = np.where(small, 1.0, omega)
        square = phase**2
        sin_over = np.where(small, times * (1 - square / 6 + square**2 / 120), sin / safe)
        # (1 - cos ωt)/ω² = 2 sin²(ωt/2)/ω², free of cancellation for small ωt
        one_minus_cos = np.where(small, 0.5 * times**2 * (1 - square / 12 + square**2 / 360),
                                 2 * np.sin(0.5 * phase) ** 2 / safe**2)
        return cos, sin_over, -omega * sin, one_minus_cos

    def transitions(self, times) -> np.ndarray:
        times = np.asarray(times, dtype=float).reshape(-1)
        cos, sin_over, minus_omega_sin, _ = self._blocks(times)
        m = self.m
        out = np.zeros((len(times), self.n, self.n))
        i = np.arange(m)
        out[:, i, i] = cos
        out[:, i, m + i] = sin_over
        out[:, m + i, i] = minus_omega_sin
        out[:, m + i, m + i] = cos
        return out

    def arc_maps(self, levels, durations) -> np.ndarray:
        durations = np.asarray(durations, dtype=float).reshape(-1)
        levels = np.asarray(levels, dtype=float).reshape(-1)
        cos, sin_over, minus_omega_sin, one_minus_cos = self._blocks(durations)
        m, n = self.m, self.n
        out = np.zeros((len(durations), n + 1, n + 1))
        i = np.arange(m)
        out[:, i, i] = cos
        out[:, i, m + i] = sin_over
        out[:, m + i, i] = minus_omega_sin
        out[:, m + i, m + i] = cos
        out[:, i, n] = one_minus_cos * self.beta * levels[:, None]  # ∫ e^{As} B ds u
        out[:, m + i, n] = sin_over * self.beta * levels[:, None]
        out[:, n, n] = 1.0
        return out


class MultiInputDynamics(LinearDynamics):
    """Linear dynamics ``x' = A x + B u`` with ``m > 1`` inputs (``B`` of shape ``(n, m)``).

    Levels are arrays of shape ``(k, m)``: the value of every input on each arc of the merged
    arc sequence.  The exact Jacobian keeps its single-input form with the jump of the input
    vector at each boundary: ``∂x(tf)/∂t_i = e^{A(tf - t_i)} B (u_i - u_{i+1})``.
    """

    def __init__(self, A, B):
        self.A = np.array(A, dtype=float)
        self.B = np.array(B, dtype=float)
        self.n = self.A.shape[0]
        self.inputs = self.B.shape[1]

    def rhs(self, x: np.ndarray, u) -> np.ndarray:
        """The vector field ``A x + B u`` (``u`` of shape ``(m,)``, or a scalar for all)."""
        return self.A @ x + self.B @ np.broadcast_to(np.asarray(u, dtype=float),
                                                     (self.inputs,))

    def _augmented(self, levels: np.ndarray, durations: np.ndarray) -> np.ndarray:
        n = self.n
        levels = np.asarray(levels, dtype=float).reshape(-1, self.inputs)
        M = np.zeros((len(levels), n + 1, n + 1))
        M[:, :n, :n] = self.A
        M[:, :n, n] = levels @ self.B.T
        return M * np.asarray(durations, dtype=float)[:, None, None]

    def endpoint(self, x0, levels, edges, jacobian: bool = True):
        """Final state and its exact Jacobian (see :meth:`LinearDynamics.endpoint`)."""
        return super().endpoint(x0, np.asarray(levels, dtype=float).reshape(-1, self.inputs),
                                edges, jacobian)

    def _moved(self, transition: np.ndarray, jump) -> np.ndarray:
        return transition @ (self.B @ jump)


def make_dynamics(A, B) -> LinearDynamics:
    """:class:`ModalDynamics` for a pair with the modal structure, :class:`MultiInputDynamics`
    for several inputs, else :class:`LinearDynamics`."""
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float)
    if B.ndim == 2 and B.shape[1] > 1:
        return MultiInputDynamics(A, B)
    B = B.reshape(-1)
    n = A.shape[0]
    if n % 2 == 0 and n > 0:
        m = n // 2
        lower = A[m:, :m]
        modal = (
            not np.any(A[:m, :m]) and np.array_equal(A[:m, m:], np.eye(m))
            and not np.any(A[m:, m:]) and np.array_equal(lower, np.diag(np.diag(lower)))
            and np.all(np.diag(lower) <= 0) and not np.any(B[:m])
        )
        if modal:
            return ModalDynamics(A, B)
    return LinearDynamics(A, B)


def _balancing(A: np.ndarray) -> np.ndarray | None:
    """LAPACK's balancing ``D`` of ``A`` (no permutation) if it shrinks ``‖A‖₁`` by more
    than :data:`BALANCE_GAIN`, else None."""
    from scipy.linalg import matrix_balance

    if A.size == 0 or not np.any(A):
        return None
    with np.errstate(all="ignore"):  # entries near the over- or underflow threshold
        _, (D, _) = matrix_balance(A, permute=False, separate=True)
        balanced = A * D[None, :] / D[:, None]
        gain = np.abs(A).sum(axis=0).max() / np.abs(balanced).sum(axis=0).max()
    if not (np.all(np.isfinite(D)) and np.all(D > 0) and np.all(np.isfinite(balanced))
            and gain > BALANCE_GAIN):
        return None
    return D


def _real_left_eigenvectors(A: np.ndarray) -> np.ndarray | None:
    """Rows ``W`` with ``W A = Λ W`` in real form (see :attr:`LinearDynamics.modal_rows`)."""
    if A.size == 0:
        return None
    try:
        values, vectors = np.linalg.eig(A)
        if not np.all(np.isfinite(vectors)) or np.linalg.cond(vectors) > 1e8:
            return None
        left = np.linalg.inv(vectors)
    except np.linalg.LinAlgError:
        return None
    rows, seen = [], set()
    for k, value in enumerate(values):
        if k in seen:
            continue
        if abs(value.imag) > 1e-12 * max(1.0, abs(value)):
            pair = int(np.argmin(np.abs(values - value.conjugate())))
            seen.add(pair)
            rows += [left[k].real, left[k].imag]
        else:
            rows.append(left[k].real)
    W = np.array(rows)
    if W.shape != A.shape or not np.linalg.matrix_rank(W) == A.shape[0]:
        return None
    return W / np.linalg.norm(W, axis=1, keepdims=True)
