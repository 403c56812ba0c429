"""Figures (matplotlib, Agg backend: no display needed).  Imported lazily."""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["plot_control", "plot_solution", "plot_states"]


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _grid(solution):
    """Time grid, outputs (the physical states) and switching function."""
    p = solution.problem
    grid = solution.certificate.grid if solution.certificate is not None else {}
    if grid:
        t = grid["t"].reshape(-1)
        x = grid["x"].reshape(-1, p.n)
        phi = grid["phi"].reshape(-1)
    else:
        t = np.linspace(0.0, solution.final_time, 801)
        x, phi = solution.state(t), None
    return t, x @ p.output_matrix.T + p.output_offset, phi


def _mark_switches(ax, solution):
    for t in solution.switch_times:
        ax.axvline(t, color="0.6", linestyle=":", linewidth=0.8)


def plot_states(solution, ax=None):
    """States against time (the paper's Fig. 3).

    Parameters
    ----------
    solution : Solution
    ax : matplotlib Axes, optional
    """
    plt = _pyplot()
    if ax is None:
        _, ax = plt.subplots(figsize=(7, 3.5))
    t, y, _ = _grid(solution)
    p = solution.problem
    physical = p.physical_outputs
    for i, name in enumerate(p.output_names[:physical]):
        ax.plot(t, y[:, i], label=name)
    final = (p.output_matrix @ p.xf + p.output_offset)[:physical]
    for value in np.unique(np.round(final, 12)):
        ax.axhline(value, color="0.85", linewidth=0.6, zorder=0)
    _mark_switches(ax, solution)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("state")
    robust = p.robust or {}
    label = f" (robust to {', '.join(robust['parameters'])})" if robust.get("parameters") else ""
    ax.set_title(f"{p.name}{label}: response to the time-optimal control")
    ax.legend(loc="best", fontsize="small", ncol=2)
    ax.set_xlim(0, solution.final_time)
    return ax


def plot_control(solution, ax=None):
    """Control ``u(t)`` with the switching function ``φ(t)`` (the paper's Fig. 4).

    ``φ`` is drawn on its own axis (right); the control is ``umax`` where ``φ < 0``.
    """
    plt = _pyplot()
    if ax is None:
        _, ax = plt.subplots(figsize=(7, 3.5))
    edges = solution.control.edges
    levels = solution.levels
    ax.step(edges, np.append(levels, levels[-1]), where="post", color="C0", label="u(t)")
    ax.set_ylabel("control u", color="C0")
    span = solution.problem.umax - solution.problem.umin
    ax.set_ylim(solution.problem.umin - 0.15 * span, solution.problem.umax + 0.15 * span)
    ax.set_xlabel("time [s]")
    ax.set_xlim(0, solution.final_time)
    _mark_switches(ax, solution)
    title = f"{solution.problem.name}: control and switching function"
    if solution.certificate is not None:
        _, _, phi = _grid(solution)
        grid_t = solution.certificate.grid["t"].reshape(-1)
        twin = ax.twinx()
        twin.plot(grid_t, phi, color="C3", label="φ(t) = λᵀB")
        twin.axhline(0.0, color="C3", linewidth=0.5, alpha=0.5)
        twin.set_ylabel("switching function φ", color="C3")
        bound = 1.15 * float(np.max(np.abs(phi)))
        twin.set_ylim(-bound, bound)
        verdict = "certified" if solution.certificate.passed else "NOT certified"
        title += f" ({verdict})"
    ax.set_title(title)
    return ax


def plot_solution(solution, path: str | Path | None = None):
    """Both figures stacked: states above, control and switching function below.

    Parameters
    ----------
    solution : Solution
    path : str or Path, optional
        Save as PNG (or any format matplotlib knows from the suffix).

    Returns
    -------
    matplotlib.figure.Figure
    """
    plt = _pyplot()
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(8, 7), sharex=True,
                                      layout="constrained")
    plot_states(solution, top)
    top.set_xlabel("")
    plot_control(solution, bottom)
    if path is not None:
        _save(fig, path)
    return fig


def plot_residual(model, controls, parameter, values, fixed, path=None):
    """Sensitivity curves (residual amplitude and energy against the parameter, one line per
    control) above the time histories of the first position (the paper's Figs. 5 and 6).

    Parameters
    ----------
    model : LinearModel
    controls : list of dict
        Each with ``label``, ``control`` (BangBang), ``rows`` (ResidualRow list) and
        ``designed_for`` (parameters).
    parameter : str
    values : array_like
    fixed : dict
        Parameters held fixed.
    path : str or Path, optional
    """
    from .residual import response

    plt = _pyplot()
    fig = plt.figure(figsize=(11, 8), layout="constrained")
    grid = fig.add_gridspec(2, 2)
    amp_ax, energy_ax = fig.add_subplot(grid[0, 0]), fig.add_subplot(grid[0, 1])
    positions = list(controls[0]["rows"][0].amplitude)
    tracked = positions[-1]
    for k, entry in enumerate(controls):
        color = f"C{k}"
        rows = entry["rows"]
        for j, name in enumerate(positions):
            amp_ax.plot(values, [r.amplitude[name] for r in rows], color=color,
                        linestyle=("-", "--", ":", "-.")[j % 4],
                        label=f"{entry['label']}: {name}")
        energies = [r.energy for r in rows]
        if all(e is not None for e in energies):
            energy_ax.semilogy(values, np.maximum(energies, 1e-300), color=color,
                               label=entry["label"])
    top = energy_ax.get_ylim()[1]
    energy_ax.set_ylim(bottom=max(energy_ax.get_ylim()[0], 1e-8 * top))  # the nominal dips to 0
    for ax in (amp_ax, energy_ax):
        ax.set_xlabel(parameter)
        ax.grid(alpha=0.3)
        ax.legend(fontsize="small")
    amp_ax.set_ylabel("residual amplitude after tf")
    amp_ax.set_title("residual vibration amplitude")
    energy_ax.set_ylabel("residual energy after tf")
    energy_ax.set_title("residual vibration energy")

    # time histories at a few parameter values (Figs. 5–6)
    picks = np.unique(np.quantile(values, [0.0, 0.5, 0.75, 1.0], method="nearest"))
    t_end = 1.6 * max(entry["control"].final_time for entry in controls)
    index = model.state_names.index(tracked)
    for k, entry in enumerate(controls[:2]):
        ax = fig.add_subplot(grid[1, k])
        for j, value in enumerate(picks):
            params = {**entry["designed_for"], **fixed, parameter: float(value)}
            t, x = response(model, entry["control"], params, t_end)
            ax.plot(t, x[:, index], color=plt.cm.viridis(j / max(1, len(picks) - 1)),
                    label=f"{parameter} = {value:g}")
        ax.axvline(entry["control"].final_time, color="0.5", linestyle=":", linewidth=0.8)
        ax.set_xlabel("time [s]")
        ax.set_ylabel(tracked)
        ax.set_title(f"{tracked} under {entry['label']}")
        ax.legend(fontsize="small")
        ax.grid(alpha=0.3)
    if path is not None:
        _save(fig, path)
    return fig


def _save(fig, path):
    from io import BytesIO

    from .io import write_atomic

    buffer = BytesIO()
    fig.savefig(buffer, dpi=110, format=Path(path).suffix.lstrip(".") or "png")
    write_atomic(path, buffer.getvalue())
    _pyplot().close(fig)


def plot_slews(model, values, designs, assumed_modes: int, path=None):
    """Hub attitude under each design, on the full model, during and after the slew (Fig. 9).

    Top: the whole maneuver; bottom: the attitude error after ``tf`` (residual vibration).
    """
    plt = _pyplot()
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(8, 7), layout="constrained")
    full = model.problem(values, modes=assumed_modes, assumed_modes=assumed_modes)
    theta_f = values["theta_f"]
    t_end = 1.25 * max(d["solution"].final_time for d in designs)
    for k, d in enumerate(designs):
        control = d["solution"].control
        levels = np.append(control.levels, 0.0)
        edges = np.append(control.edges, t_end)
        nodes, _ = full.dynamics.propagate(full.x0, levels, np.diff(edges))
        t = np.linspace(0.0, t_end, 6001)
        x = full.dynamics.states_at(nodes, levels, edges, t)
        theta = x @ full.output_matrix[0]
        label = f"u{k + 1}: rigid + {d['modes']} modes (tf = {control.final_time:.4f} s)"
        top.plot(t, theta, label=label, color=f"C{k}")
        after = t >= control.final_time
        bottom.plot(t[after], theta[after] - theta_f, label=label, color=f"C{k}")
    top.axhline(theta_f, color="0.7", linewidth=0.7)
    top.set_ylabel("hub attitude θ [deg]")
    top.set_title(f"hub attitude on the rigid + {assumed_modes} mode model (Fig. 9)")
    top.legend(fontsize="small")
    bottom.set_xlabel("time [s]")
    bottom.set_ylabel("θ − θf after tf [deg]")
    bottom.set_title("residual attitude error after the maneuver")
    bottom.legend(fontsize="small")
    for ax in (top, bottom):
        ax.grid(alpha=0.3)
    if path is not None:
        _save(fig, path)
    return fig
