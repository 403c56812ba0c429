"""Linear dynamics ``x' = A x + B u`` with exact arcs by the matrix exponential.

Under a constant control ``u`` the state after an arc of length ``Δt`` is the upper block of
``expm([[A, B u], [0, 0]] Δt) [x; 1]``, exact up to rounding: no ODE solver is involved.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import expm

__all__ = ["LinearDynamics", "sample_powers"]


def sample_powers(step_matrices: np.ndarray, start_vectors: np.ndarray, count: int) -> np.ndarray:
    """Apply ``E_k^j`` to ``v_k`` for ``j = 0 … count`` for a batch of ``(E_k, v_k)``.

    Powers are built by doubling, so the work is ``O(log count)`` batched matrix products rather
    than a Python loop over the samples.

    Parameters
    ----------
    step_matrices : ndarray, shape (K, m, m)
        One step matrix per batch member (e.g. ``expm(A h_k)``).
    start_vectors : ndarray, shape (K, m)
        The vectors at sample 0.
    count : int
        Number of steps; ``count + 1`` samples are returned.

    Returns
    -------
    ndarray, shape (K, count + 1, m)
    """
    samples = start_vectors[:, None, :]
    power = step_matrices
    while samples.shape[1] < count + 1:
        # samples holds E^0 v … E^(s-1) v; E^s (E^j v) extends it to 2s samples
        advanced = samples @ power.transpose(0, 2, 1)
        samples = np.concatenate([samples, advanced], axis=1)
        power = power @ power
    return samples[:, : count + 1, :]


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

    def __init__(self, A, B):
        self.A = np.array(A, dtype=float)
        self.B = np.array(B, dtype=float).reshape(-1)
        self.n = self.A.shape[0]

    def rhs(self, x: np.ndarray, u: float) -> np.ndarray:
        """The vector field ``A x + B u``."""
        return self.A @ x + self.B * u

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
        return expm(self._augmented(levels, durations))

    def propagate(self, x0, levels, durations):
        """States at the arc boundaries.

        Returns
        -------
        nodes : ndarray, shape (k + 1, n)
            ``x`` at ``t = 0``, at each switch and at ``tf``.
        maps : ndarray, shape (k, n + 1, n + 1)
            The arc maps (see :meth:`arc_maps`), reused by the exact Jacobian.
        """
        maps = self.arc_maps(levels, durations)
        nodes = np.empty((len(maps) + 1, self.n))
        v = np.append(np.asarray(x0, dtype=float), 1.0)
        nodes[0] = v[:-1]
        for k, E in enumerate(maps):  # one small product per arc, not per time step
            v = E @ v
            nodes[k + 1] = v[:-1]
        return nodes, maps

    def sample_arcs(self, nodes, levels, durations, count: int):
        """States on a uniform grid of ``count + 1`` points inside every arc.

        Returns
        -------
        ndarray, shape (k, count + 1, n)
        """
        durations = np.asarray(durations, dtype=float)
        steps = expm(self._augmented(levels, durations / count))
        starts = np.hstack([nodes[:-1], np.ones((len(durations), 1))])
        return sample_powers(steps, starts, count)[:, :, : self.n]

    def sample_costates(self, costate_nodes, durations, count: int):
        """Co-states ``λ' = -Aᵀ λ`` on the same grid as :meth:`sample_arcs`.

        Parameters
        ----------
        costate_nodes : ndarray, shape (k, n)
            ``λ`` at the start of every arc.
        """
        durations = np.asarray(durations, dtype=float)
        steps = expm(-self.A.T[None, :, :] * (durations / count)[:, None, None])
        return sample_powers(steps, np.asarray(costate_nodes, dtype=float), count)

    def costate_transition(self, times) -> np.ndarray:
        """``Ψ(t) = e^{-Aᵀ t}`` for each ``t`` (so ``λ(t) = Ψ(t) λ(0)``).

        Returns
        -------
        ndarray, shape (len(times), n, n)
        """
        times = np.asarray(times, dtype=float)
        return expm(-self.A.T[None, :, :] * times[:, None, None])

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
            ``∂x(tf)/∂tf = A x(tf) + B u_{N+1}`` (DESIGN.md §1).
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
            J[:, i - 1] = transition @ self.B * (levels[i - 1] - levels[i])
        J[:, switches] = self.A @ x_final + self.B * levels[-1]
        return x_final, J
