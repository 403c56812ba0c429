"""Piecewise-constant (bang-bang) controls."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from .display import Rows, html_table, markdown_table
from .errors import InputError
from .output import write_atomic

__all__ = ["BangBang", "insert_pulses", "merge_short_arcs", "split_switch"]


class BangBang:
    """A piecewise-constant control: ``levels[k]`` on ``[t_k, t_{k+1})``.

    Parameters
    ----------
    levels : array_like, shape (N + 1,) or (N + 1, m)
        The control value on each arc; with ``m`` inputs, the value of every input (the arcs
        are then the merged sequence of all inputs' switches: see :meth:`inputs_controls`).
    switch_times : array_like, shape (N,)
        Strictly increasing times in ``(0, final_time)``.
    final_time : float
        End of the last arc.

    Examples
    --------
    >>> u = BangBang([1, -1], [1.0], 2.0)
    >>> u([0.5, 1.5])
    array([ 1., -1.])
    """

    def __init__(self, levels, switch_times, final_time: float):
        try:
            levels = np.array(levels, dtype=float)
        except (TypeError, ValueError):
            raise InputError("`levels` must be numbers (one list of m numbers per arc for "
                             "several inputs)") from None
        if levels.ndim == 2 and levels.shape[1] == 1:
            levels = levels[:, 0]
        if levels.ndim > 2 or levels.size == 0:
            raise InputError("`levels` must be a list of numbers, or of lists of m numbers "
                             "(one per input) for several inputs")
        switch_times = np.array(switch_times, dtype=float).reshape(-1)
        final_time = float(final_time)
        if len(levels) != len(switch_times) + 1:
            raise InputError(
                f"`levels` must have one more entry than `switch_times`: got {len(levels)} "
                f"levels and {len(switch_times)} switch times"
            )
        if not (np.all(np.isfinite(levels)) and np.all(np.isfinite(switch_times))):
            raise InputError("`levels` and `switch_times` must be finite")
        if not np.isfinite(final_time) or final_time <= 0:
            raise InputError(f"`final_time` must be positive and finite, got {final_time}")
        edges = np.concatenate([[0.0], switch_times, [final_time]])
        if np.any(np.diff(edges) <= 0):
            raise InputError(
                "`switch_times` must be strictly increasing inside (0, final_time), got "
                f"{switch_times.tolist()} with final_time={final_time}"
            )
        self.levels = levels
        self.switch_times = switch_times
        self.final_time = final_time

    @classmethod
    def from_valid(cls, levels, switch_times, final_time: float) -> BangBang:
        """Internal: wrap arrays already known to be valid (no re-validation on hot paths)."""
        self = cls.__new__(cls)
        self.levels = np.asarray(levels, dtype=float)
        self.switch_times = np.asarray(switch_times, dtype=float)
        self.final_time = float(final_time)
        return self

    @property
    def inputs(self) -> int:
        """Number of inputs ``m``."""
        return 1 if self.levels.ndim == 1 else self.levels.shape[1]

    def input_controls(self) -> list[BangBang]:
        """Each input's own control: its levels and only the switches where it changes."""
        if self.levels.ndim == 1:
            return [self]
        controls = []
        for column in self.levels.T:
            change = np.flatnonzero(column[1:] != column[:-1])
            levels = np.concatenate([[column[0]], column[change + 1]])
            controls.append(BangBang.from_valid(levels, self.switch_times[change],
                                                self.final_time))
        return controls

    @classmethod
    def from_inputs(cls, controls) -> BangBang:
        """Merge single-input controls of the same final time into one arc sequence
        (switches of several inputs at the same time become one boundary)."""
        controls = list(controls)
        if len(controls) == 1:
            return controls[0]
        final_time = controls[0].final_time
        if any(c.final_time != final_time or c.inputs != 1 for c in controls):
            raise InputError("the inputs' controls must be single-input with one final time")
        times = np.unique(np.concatenate([c.switch_times for c in controls]))
        starts = np.concatenate([[0.0], times])
        levels = np.column_stack([c(starts) for c in controls])
        return cls(levels, times, final_time)

    @property
    def edges(self) -> np.ndarray:
        """Arc boundaries ``[0, t_1, …, t_N, tf]``."""
        return np.concatenate([[0.0], self.switch_times, [self.final_time]])

    @property
    def durations(self) -> np.ndarray:
        """Arc lengths."""
        return np.diff(self.edges)

    def __call__(self, t):
        """Control value at time(s) ``t``; zero outside ``[0, tf]``.

        At a switch time the value of the arc that starts there is returned.
        """
        t = np.asarray(t, dtype=float)
        index = np.searchsorted(self.switch_times, t, side="right")
        index = np.minimum(index, len(self.levels) - 1)
        value = self.levels[index]
        inside = (t >= 0) & (t <= self.final_time)
        if self.levels.ndim == 2:
            inside = inside[..., None]
        return np.where(inside, value, 0.0)

    def sample(self, period: float):
        """Zero-order-hold samples for a digital controller.

        Parameters
        ----------
        period : float
            Sample period; samples are taken at ``k·period`` for ``0 <= k·period < tf``.

        Returns
        -------
        times, values : ndarray
            Sample instants and the control held from each of them.

        Notes
        -----
        Switches between samples are moved to the next sample, so the sampled control is not
        time-optimal; choose ``period`` well below the shortest arc (``min(durations)``).
        """
        period = float(period)
        if not np.isfinite(period) or period <= 0:
            raise InputError(f"`period` must be positive, got {period}")
        count = int(np.ceil(self.final_time / period - 1e-12))
        times = np.arange(count) * period
        return times, self(times)

    def to_timeseries(self, dt: float | None = None):
        """The control on an evenly spaced time grid from 0 to ``tf`` inclusive.

        For simulators that take ``(T, U)`` arrays, such as
        ``control.forced_response(sys, T=t, U=u)`` of python-control, or
        ``scipy.signal.lsim``.

        Parameters
        ----------
        dt : float, optional
            Largest time step; the grid ``linspace(0, tf, K + 1)`` uses the smallest ``K``
            with ``tf / K <= dt``.  Default: a fiftieth of the shortest arc, and at most
            ``tf / 1000``.

        Returns
        -------
        t : ndarray, shape (K + 1,)
            Evenly spaced times, ``t[0] = 0`` and ``t[-1] = tf``.
        u : ndarray, shape (K + 1,)
            ``u(t)``; at a switch time on the grid, the level of the arc that starts there.

        Notes
        -----
        python-control and scipy interpolate the input linearly between samples (first-order
        hold), so a switch that falls between two samples becomes a ramp over one step.  The
        control's integral over that step is off by at most ``|Δu|·dt/2`` per switch, so the
        simulated final state differs from the exact one by ``O(dt)``, bounded by
        ``Σ_i ‖e^{A(tf - t_i)} B‖ |u_{i+1} - u_i| dt/2`` to first order.  The exact state is
        :meth:`Solution.state`.

        Examples
        --------
        >>> t, u = BangBang([1, -1], [1.0], 2.0).to_timeseries(dt=0.5)
        >>> t.tolist(), u.tolist()
        ([0.0, 0.5, 1.0, 1.5, 2.0], [1.0, 1.0, -1.0, -1.0, -1.0])
        """
        if dt is None:
            dt = min(float(np.min(self.durations)) / 50.0, self.final_time / 1000.0)
        dt = float(dt)
        if not np.isfinite(dt) or dt <= 0:
            raise InputError(f"`dt` must be positive, got {dt}")
        steps = max(1, int(np.ceil(self.final_time / dt - 1e-9)))
        t = np.linspace(0.0, self.final_time, steps + 1)
        index = np.searchsorted(self.switch_times, t, side="right")
        return t, self.levels[index]

    def table(self):
        """The arcs as rows ``(start, end, level)`` (``level_1 … level_m`` for m inputs)."""
        edges = self.edges
        return np.column_stack([edges[:-1], edges[1:], self.levels])

    def to_csv(self, path: str | Path | None = None) -> str:
        """Export the arcs as CSV (columns ``start,end,level``, or ``start,end,level_1,…``
        for several inputs; seconds and control units).

        Parameters
        ----------
        path : str or Path, optional
            Where to write; the text is returned in any case.
        """
        buffer = io.StringIO()
        header = ("level" if self.inputs == 1
                  else ",".join(f"level_{j + 1}" for j in range(self.inputs)))
        buffer.write(f"start,end,{header}\n")
        for row in self.table():
            buffer.write(",".join(f"{v:.17g}" for v in row) + "\n")
        text = buffer.getvalue()
        if path is not None:
            write_atomic(path, text)
        return text

    def _display_rows(self) -> Rows:
        if self.inputs > 1:
            return [*((f"input {j + 1}", _input_row(c))
                      for j, c in enumerate(self.input_controls())),
                    ("final time", f"{self.final_time:.7f}")]
        return [("levels", ", ".join(f"{u:g}" for u in self.levels)),
                ("switch times", ", ".join(f"{t:.7f}" for t in self.switch_times)),
                ("final time", f"{self.final_time:.7f}")]

    def _repr_html_(self) -> str:
        """Levels, switch times and final time as an HTML table (the digits of
        ``Solution.summary()``)."""
        return html_table(f"BangBang: {len(self.switch_times)} switches", self._display_rows())

    def _repr_markdown_(self) -> str:
        """Levels, switch times and final time as a Markdown table."""
        return markdown_table(f"BangBang: {len(self.switch_times)} switches",
                              self._display_rows())

    def __repr__(self) -> str:
        return (
            f"BangBang(levels={self.levels.tolist()}, switch_times={self.switch_times.tolist()},"
            f" final_time={self.final_time!r})"
        )


def _input_row(control: BangBang) -> str:
    levels = ", ".join(f"{u:g}" for u in control.levels)
    times = ", ".join(f"{t:.7f}" for t in control.switch_times) or "none"
    return f"levels {levels}; switch times {times}"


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


def merge_short_arcs(control: BangBang, shortest: float) -> BangBang | None:
    """``control`` without its arcs shorter than ``shortest`` (None when it has none or
    nothing would be left).

    An interior arc is removed with its switches, merging its neighbours (which share a level
    in a bang-bang control); a first or last arc goes with its one switch.  This is the
    structure reduction of a Newton iteration that drives an arc to zero.
    """
    durations = control.durations
    if len(durations) < 2 or not np.any(durations < shortest):
        return None
    levels: list = []
    edges = [0.0]
    for k, (level, duration) in enumerate(zip(control.levels, durations, strict=True)):
        end = float(control.edges[k + 1])
        if duration < shortest:
            continue  # its time goes to the neighbours below
        if levels and np.array_equal(levels[-1], level):
            edges[-1] = end  # the same level as the arc before: one arc
        else:
            levels.append(level.copy() if np.ndim(level) else float(level))
            edges.append(end)
    if not levels:
        return None
    edges[-1] = control.final_time
    return BangBang(levels, edges[1:-1], control.final_time)


def insert_pulses(control: BangBang, violations, umax: float, umin: float,
                  snap: float = 0.0) -> BangBang:
    """Insert a pulse of the other level on each ``(arc, first, last)`` span.

    A span within ``snap`` of its arc's length from an end of the arc is taken to that end:
    the pulse then moves the switch there (or replaces the first or last arc) instead of
    leaving a sliver of the arc's own level beside it.  The certificate samples only inside
    the arcs, so a violation running up to ``tf`` is reported one sample short of it.
    """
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
            if first - cursor <= snap * length:
                first = cursor
            if end - last <= snap * length:
                last = end
            if last <= first:
                continue
            arcs += [(level, cursor, first), (other, first, last)]
            cursor = last
        arcs.append((level, cursor, end))
    merged: list[list[float]] = []
    for level, start, end in arcs:
        if end <= start:
            continue
        if merged and merged[-1][0] == level:
            merged[-1][2] = end
        else:
            merged.append([level, start, end])
    levels = [a[0] for a in merged]
    times = [a[1] for a in merged[1:]]
    return BangBang(levels, times, control.final_time)
