"""What the certificate needs from linear dynamics: co-states in closed form."""

from __future__ import annotations

import numpy as np

from ..core.contracts import SampleGroup

__all__ = ["MAX_SAMPLES_PER_ARC", "SAMPLES_PER_PERIOD", "BackwardLinearPontryagin",
           "LinearPontryagin", "sample_powers", "undersampled_arcs"]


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
        # samples holds E^0 v … E^(s-1) v; E^s (E^j v) extends it to 2s samples, or to the
        # count + 1 asked for in the last round (no product is made only to be cut off)
        missing = count + 1 - samples.shape[1]
        advanced = samples[:, :missing] @ power.transpose(0, 2, 1)
        samples = np.concatenate([samples, advanced], axis=1)
        if samples.shape[1] < count + 1:
            power = power @ power
    return samples


class LinearPontryagin:
    """What the certificate needs from linear dynamics: ``λ(t) = e^{-Aᵀt} λ(0)`` in closed form.

    Parameters
    ----------
    dynamics : LinearDynamics
    x0 : ndarray
    levels : ndarray, shape (N + 1,)
    edges : ndarray, shape (N + 2,)
    transitions : ndarray, shape (N + 2, n, n), optional
        ``Ψ`` at the edges when the caller has them already.
    """

    def __init__(self, dynamics, x0, levels, edges, transitions=None):
        self.dyn = dynamics
        self.levels = levels
        self.edges = edges
        self.durations = np.diff(edges)
        self.nodes, _ = dynamics.propagate(x0, levels, self.durations)
        # Ψ at 0, each switch, tf
        self.transitions = (dynamics.costate_transition(edges) if transitions is None
                            else transitions)
        if levels.ndim == 2:  # several inputs: which input switches at which boundary
            self.switch_pairs = np.argwhere(levels[:-1] != levels[1:])
        else:
            self.switch_pairs = np.column_stack([np.arange(len(levels) - 1),
                                                 np.zeros(len(levels) - 1, dtype=int)])

    def costate_rows(self) -> np.ndarray:
        """Rows of ``φ(t_i) = Bᵀ Ψ(t_i) λ0 = 0`` and ``H(tf) = 1 + fᵀ Ψ(tf) λ0 = 0``.

        With several inputs, one row ``b_jᵀ Ψ(t_i)`` for each input ``j`` that switches at
        ``t_i`` (the pairs of :attr:`switch_pairs`), then the H row.
        """
        B = self.dyn.B
        if self.levels.ndim == 2:
            switch, column = self.switch_pairs.T
            phi_rows = np.einsum("ka,kab->kb", B.T[column], self.transitions[1 + switch])
            return np.vstack([phi_rows, self.dyn.rhs(self.nodes[-1], self.levels[-1])
                              @ self.transitions[-1]])
        rows = np.empty((len(self.levels), self.dyn.n))
        rows[:-1] = B @ self.transitions[1:-1]
        rows[-1] = self.dyn.rhs(self.nodes[-1], self.levels[-1]) @ self.transitions[-1]
        return rows

    def final_map(self) -> np.ndarray:
        """``λ(tf) = Ψ(tf) λ(0)``: the map from the unknown to the final co-state."""
        return self.transitions[-1]

    def initial_costate(self, costate0) -> np.ndarray:
        """``λ(0)`` (the unknown itself)."""
        return np.asarray(costate0, dtype=float)

    def sample(self, costate0) -> list[SampleGroup]:
        """φ, λᵀf, states and co-states per group of arcs of equal grid size."""
        dyn = self.dyn
        costate_nodes = self.transitions[:-1] @ costate0

        def costates(arcs, count):
            return dyn.sample_costates(costate_nodes[arcs], self.durations[arcs], count)

        return self._groups(costates)

    def _groups(self, costates_of) -> list[SampleGroup]:
        """The sample groups, with the co-states of each group from ``costates_of(arcs,
        count)`` (forward from each arc's start, or backward from its end)."""
        dyn, A, B = self.dyn, self.dyn.A, self.dyn.B
        levels, edges, durations = self.levels, self.edges, self.durations
        counts = _samples_per_arc(dyn.fastest_rate, durations)
        groups = []
        for count in np.unique(counts):
            arcs = np.flatnonzero(counts == count)
            count = int(count)
            costates = costates_of(arcs, count)
            states = dyn.sample_arcs(self.nodes[arcs], levels[arcs], durations[arcs], count)
            drive = (levels[arcs] @ B.T)[:, None, :] if levels.ndim == 2 else (
                levels[arcs, None, None] * B)
            work = np.sum(costates * (states @ A.T + drive), axis=-1)
            times = edges[arcs, None] + durations[arcs, None] * (np.arange(count + 1) / count)
            groups.append(SampleGroup(arcs, count, times, costates @ B, work, states, costates))
        return groups

    def switch_slopes(self, costate0) -> np.ndarray:
        """``φ'(t_i) = −Bᵀ Aᵀ λ(t_i)`` at each switch (several inputs: ``φ_j'(t_i)`` for each
        pair ``(i, j)`` of :attr:`switch_pairs`)."""
        lam = self.transitions[1:-1] @ costate0
        slopes = -(lam @ self.dyn.A) @ self.dyn.B
        if self.levels.ndim == 2:
            return slopes[self.switch_pairs[:, 0], self.switch_pairs[:, 1]]
        return slopes

    def phi_at(self, t: float, costate0, column: int = 0) -> float:
        """``φ(t)`` (of input ``column`` when there are several)."""
        lam = self.dyn.costate_transition([t])[0] @ costate0
        B = self.dyn.B
        return float(lam @ (B[:, column] if B.ndim == 2 else B))

    def costates_at(self, t, costate0) -> np.ndarray:
        """``λ(t) = e^{-Aᵀt} λ(0)`` at the times ``t``."""
        return self.dyn.costate_transition(np.asarray(t, dtype=float).reshape(-1)) @ costate0


class BackwardLinearPontryagin(LinearPontryagin):
    """The certificate's view anchored at ``tf``: the unknown is ``μ = λ(tf)`` and
    ``λ(t) = e^{Aᵀ(tf − t)} μ``.

    For strongly damped (stable, stiff) systems ``e^{-Aᵀt}`` grows like ``e^{|λ_max| t}``
    (``e^{160}`` for the two-mass spring with c = 10): forward from ``λ(0)`` the rows of the
    co-state BVP lose every digit and the samples amplify rounding.  Backward from ``tf`` the
    same modes decay, so rows and samples stay accurate.  Every method takes ``μ`` where
    :class:`LinearPontryagin` takes ``λ(0)``; :meth:`initial_costate` converts.
    """

    def __init__(self, dynamics, x0, levels, edges, transitions=None):
        super().__init__(dynamics, x0, levels, edges, transitions)
        # e^{Aᵀ(tf − t)} at 0, each switch, tf (λ at each edge from μ)
        self.backward = dynamics.transitions(edges[-1] - edges).transpose(0, 2, 1)

    def costate_rows(self) -> np.ndarray:
        """Rows in ``μ``: ``φ(t_i) = bᵀ e^{Aᵀ(tf − t_i)} μ`` and ``H(tf) = 1 + fᵀ μ``."""
        B = self.dyn.B
        f_final = self.dyn.rhs(self.nodes[-1], self.levels[-1])
        if self.levels.ndim == 2:
            switch, column = self.switch_pairs.T
            phi_rows = np.einsum("ka,kab->kb", B.T[column], self.backward[1 + switch])
            return np.vstack([phi_rows, f_final])
        rows = np.empty((len(self.levels), self.dyn.n))
        rows[:-1] = B @ self.backward[1:-1]
        rows[-1] = f_final
        return rows

    def final_map(self) -> np.ndarray:
        """``λ(tf)`` as a linear map of the unknown: the identity here."""
        return np.eye(self.dyn.n)

    def initial_costate(self, mu) -> np.ndarray:
        """``λ(0) = e^{Aᵀ tf} μ``."""
        return self.backward[0] @ mu

    def sample(self, costate0) -> list[SampleGroup]:
        """As :meth:`LinearPontryagin.sample`, with the co-states stepped backward from each
        arc's end (``μ`` given)."""
        ends = self.backward[1:] @ costate0  # λ at the end of every arc

        def costates(arcs, count):
            steps = self.dyn.transitions(self.durations[arcs] / count).transpose(0, 2, 1)
            return sample_powers(steps, ends[arcs], count)[:, ::-1, :]  # e^{Aᵀh} backward

        return self._groups(costates)

    def switch_slopes(self, costate0) -> np.ndarray:
        """``φ'(t_i) = −Bᵀ Aᵀ λ(t_i)`` with ``λ(t_i)`` from ``μ``."""
        lam = self.backward[1:-1] @ costate0
        slopes = -(lam @ self.dyn.A) @ self.dyn.B
        if self.levels.ndim == 2:
            return slopes[self.switch_pairs[:, 0], self.switch_pairs[:, 1]]
        return slopes

    def phi_at(self, t: float, costate0, column: int = 0) -> float:
        """``φ(t)`` from ``μ``."""
        lam = self.costates_at([t], costate0)[0]
        B = self.dyn.B
        return float(lam @ (B[:, column] if B.ndim == 2 else B))

    def costates_at(self, t, costate0) -> np.ndarray:
        """``λ(t) = e^{Aᵀ(tf − t)} μ``."""
        t = np.asarray(t, dtype=float).reshape(-1)
        return self.dyn.transitions(self.edges[-1] - t).transpose(0, 2, 1) @ costate0


#: The most samples the sign checks take per arc.
MAX_SAMPLES_PER_ARC = 2**14
#: Samples per period of the fastest mode that the sign checks need.
SAMPLES_PER_PERIOD = 16


def _samples_per_arc(rate: float, durations: np.ndarray) -> np.ndarray:
    """Grid size of each arc: 16 points per period of the fastest mode, 64 … 2^14, powers of 2."""
    needed = SAMPLES_PER_PERIOD * np.asarray(durations) * rate / (2 * np.pi)
    exponent = np.ceil(np.log2(np.maximum(needed, 1.0)))
    return (2 ** np.clip(exponent, 6, 14)).astype(int)


def undersampled_arcs(rate: float, durations: np.ndarray) -> np.ndarray:
    """The arcs longer than :data:`MAX_SAMPLES_PER_ARC` samples cover at
    :data:`SAMPLES_PER_PERIOD` per period of the fastest mode (``rate``, rad/s): on them the
    samples of φ can alias (one period apart, φ = R sin(ω t) looks constant)."""
    needed = SAMPLES_PER_PERIOD * np.asarray(durations, dtype=float) * rate / (2 * np.pi)
    return np.flatnonzero(needed > MAX_SAMPLES_PER_ARC)
