"""Design studies at scale: certified sweeps over parameter grids or random designs.

:func:`sweep` solves and certifies the time-optimal control at every point of a grid (or of a
random sample of designs), warm-starting each point from its neighbour along a grid line, and
records every point — certified or failed, with its message — in one table.  The lines are
independent tasks: they run in this process, in local worker processes, or on a Dask
distributed cluster, and stream to a CSV or Parquet file that a re-run resumes.

:func:`montecarlo` (in :mod:`bangbang.analysis.montecarlo`) judges fixed designs over a
parameter distribution; :func:`sensitivity` differentiates a converged solution.

References
----------
E. L. Allgower and K. Georg, *Introduction to Numerical Continuation Methods*, SIAM, 2003
(warm-started continuation along a path).  M. Rocklin, "Dask: parallel computation with
blocked algorithms and task scheduling", Proc. 14th Python in Science Conf., 2015.
"""

from __future__ import annotations

import contextlib
import csv
import io
import itertools
import math
import os
import time
from collections.abc import Callable, Generator, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..core.contracts import ModalModel
from ..core.control import BangBang
from ..core.errors import InputError, SolveError
from ..core.output import write_atomic
from ..core.threads import owned_blas_threads
from ..robust.augment import robustify
from ..solver.continuation import continuation
from ..solver.result import Solution, Status
from ..solver.solve import solve
from .montecarlo import Design, MonteCarloResult, montecarlo, plot_montecarlo
from .parameters import (
    Distribution,
    draw_samples,
    model_target,
    parse_distribution,
    parse_study_param,
    resolve_model,
    split_parameters,
)
from .sensitivity import Sensitivity, sensitivity

__all__ = ["Design", "Distribution", "MonteCarloResult", "Sensitivity", "StudyTable",
           "montecarlo", "parse_distribution", "parse_study_param", "plot_montecarlo",
           "plot_study", "sensitivity", "sweep"]

#: Columns after the parameters (``switch_1 … switch_N`` come after ``final_time``).
LEADING = ("status", "final_time")
TRAILING = ("scope", "sign_margin", "min_switch_slope", "iterations", "seconds", "message")
STATUS = {Status.SOLVED: "certified", Status.NOT_CERTIFIED: "not-certified",
          Status.NOT_CONVERGED: "not-converged"}
_ERROR = "error"
_WARM_ITERATIONS = 25
_POOL_RESTARTS = 2
_TASK_POINTS = 64  # short lines are grouped so that one task carries at least this many points
_MAX_POINTS = 10**7
_REDRAW_ROUNDS = 200


# -- what to sweep -----------------------------------------------------------------------------

@dataclass(frozen=True)
class _Task:
    """Points solved in order, each warm-started from the one before (a grid line or part)."""

    index: int
    points: np.ndarray  # (count, parameters)
    starts: tuple[int, ...]  # positions in ``points`` that start a new line (solved cold)
    samples: np.ndarray | None = None  # draw numbers (random designs)


def _grid_tasks(ranges: Mapping[str, np.ndarray]) -> list[_Task]:
    """One task per line of the last parameter; short lines grouped up to ``_TASK_POINTS``
    points, a single long line cut into pieces of at most that many.  The cut depends on the
    grid only, never on the workers, so every executor computes the same warm-start chains
    (and the same table)."""
    names = list(ranges)
    inner = ranges[names[-1]]
    outer = list(itertools.product(*(ranges[n] for n in names[:-1])))
    lines = [np.column_stack([np.tile(o, (inner.size, 1)), inner]) if o else inner[:, None]
             for o in outer] if names[:-1] else [inner[:, None]]
    per_task = max(1, _TASK_POINTS // max(1, inner.size))
    if len(lines) == 1 and inner.size > _TASK_POINTS:
        lines = list(np.array_split(lines[0], math.ceil(inner.size / _TASK_POINTS)))
    tasks = []
    for index, first in enumerate(range(0, len(lines), per_task)):
        group = lines[first:first + per_task]
        starts = tuple(int(s) for s in np.cumsum([0] + [len(g) for g in group[:-1]]))
        tasks.append(_Task(index, np.vstack(group), starts))
    return tasks


def _sample_tasks(points: np.ndarray) -> list[_Task]:
    """Random designs sorted along the first parameter (neighbours warm-start each other),
    cut into tasks of ``_TASK_POINTS`` (independent of the workers, like the grid's)."""
    order = np.lexsort(points.T[::-1])
    tasks = []
    for index, first in enumerate(range(0, len(points), _TASK_POINTS)):
        chosen = order[first:first + _TASK_POINTS]
        tasks.append(_Task(index, points[chosen], (0,), samples=chosen))
    return tasks


# -- one task, in whichever process runs it ----------------------------------------------------

@dataclass(frozen=True)
class _Spec:
    """What a worker needs to rebuild the problems: picklable, small."""

    target: Any  # a built-in model name, a problem-file path, or a (picklable) model object
    names: tuple[str, ...]
    fixed: tuple[tuple[str, float], ...]
    robust: tuple[str, ...]
    order: int
    modes: int | None


def _problem(spec: _Spec, model, loaded, point: np.ndarray):
    values = {**dict(spec.fixed), **dict(zip(spec.names, (float(v) for v in point),
                                             strict=True))}
    if loaded is not None:
        return loaded.problem(values, robust=list(spec.robust) or None,
                              order=spec.order if spec.robust else None)
    problem: Any
    if isinstance(model, ModalModel):
        problem = model.problem(values, **({} if spec.modes is None else {"modes": spec.modes}))
    else:
        problem = model.problem(values)
    return robustify(problem, list(spec.robust), spec.order) if spec.robust else problem


def _predicted(point: np.ndarray, before: tuple, last: tuple) -> BangBang | None:
    """The secant predictor along a line: the switch times and tf extrapolated linearly from
    the two previous designs (same structure), or None when it does not apply.

    On the benchmark grid it takes the warm start's first residual from ~7e-3 to ~3e-5, one
    Newton iteration less a point.
    """
    (p0, s0), (p1, s1) = before, last
    if s0.levels.shape != s1.levels.shape or not np.array_equal(s0.levels, s1.levels):
        return None
    direction = p1 - p0
    span = float(direction @ direction)
    if not span > 0:
        return None
    ratio = float((point - p1) @ direction) / span
    z0 = np.append(s0.switch_times, s0.final_time)
    z1 = np.append(s1.switch_times, s1.final_time)
    z = z1 + ratio * (z1 - z0)
    if not (np.all(np.isfinite(z)) and np.all(np.diff(np.concatenate([[0.0], z])) > 0)):
        return None
    return BangBang.from_valid(s1.levels, z[:-1], float(z[-1]))


def _solve_point(spec, model, loaded, point, previous) -> Solution:
    """Warm start from the neighbours (briefly); else from scratch; else continuation from
    the last.

    ``previous`` holds up to two ``(point, solution)`` of the same line, the last one last: with
    two, the warm start is their secant prediction, with the last design as the fallback.  A
    warm start that needs more than ``_WARM_ITERATIONS`` Newton steps is a structure change
    (switches merging or appearing, as on the hub's atlas), which continuation cannot cross
    either: the cold start (LP structure) is tried before it.
    """
    problem = _problem(spec, model, loaded, point)
    if not previous:
        return solve(problem)
    last_point, last = previous[-1]
    if len(previous) == 2 and (guess := _predicted(point, previous[0], previous[1])):
        attempt = solve(problem, guess, max_iter=_WARM_ITERATIONS)
        if attempt.success:
            return attempt
    attempt = solve(problem, last.control, max_iter=_WARM_ITERATIONS)
    if attempt.success:
        return attempt
    cold = solve(problem)
    if cold.success:
        return cold

    def build(s: float):
        return _problem(spec, model, loaded, last_point + s * (point - last_point))

    with contextlib.suppress(SolveError):
        attempt, _ = continuation(build, 0.0, 1.0, guess=last.control)
        if attempt.success:
            return attempt
    return cold


def _row(point, solution: Solution | None, seconds: float, error: str = "") -> dict:
    row: dict[str, Any] = {"point": tuple(float(v) for v in point)}
    if solution is None:
        row.update(status=_ERROR, final_time=math.nan, switches=[], scope="",
                   sign_margin=math.nan, min_switch_slope=math.nan, iterations=0,
                   seconds=seconds, message=error)
        return row
    converged = solution.converged
    certificate = solution.certificate
    row.update(
        status=STATUS[Status(solution.status)],
        final_time=float(solution.final_time) if converged else math.nan,
        switches=[float(t) for t in solution.switch_times] if converged else [],
        scope=certificate.scope if certificate is not None else "",
        sign_margin=float(certificate.sign_margin) if certificate is not None else math.nan,
        min_switch_slope=(float(certificate.min_switch_slope) if certificate is not None
                          else math.nan),
        iterations=int(solution.iterations), seconds=seconds,
        message=" ".join(str(solution.message).split()))
    return row


def run_task(spec: _Spec, task: _Task) -> tuple[int, list[dict]]:
    """Solve a task's points in order; every point gives a row, whatever happens.

    Public for the executors (a Dask worker imports it by name); not part of the API.
    """
    model, loaded = resolve_model(spec.target)
    rows: list[dict] = []
    previous: list[tuple[np.ndarray, Solution]] = []
    with owned_blas_threads():
        for k, point in enumerate(task.points):
            if k in task.starts:
                previous = []
            started = time.perf_counter()
            try:
                solution = _solve_point(spec, model, loaded, point, previous)
            except Exception as exc:  # a study records every failure and goes on
                rows.append(_row(point, None, time.perf_counter() - started,
                                 f"{type(exc).__name__}: {' '.join(str(exc).split())}"))
                continue
            rows.append(_row(point, solution, time.perf_counter() - started))
            if solution.success:
                previous = [*previous[-1:], (np.asarray(point, dtype=float), solution)]
    if task.samples is not None:
        for row, sample in zip(rows, task.samples, strict=True):
            row["sample"] = int(sample)
    return task.index, rows


# -- streaming to disk -------------------------------------------------------------------------

def _columns(names: Sequence[str], width: int, samples: bool) -> list[str]:
    head = ["sample"] if samples else []
    return [*head, *names, *LEADING, *(f"switch_{i + 1}" for i in range(width)), *TRAILING]


def _flat(row: Mapping, names: Sequence[str], width: int, samples: bool) -> list:
    switches = list(row["switches"]) + [math.nan] * (width - len(row["switches"]))
    head = [row["sample"]] if samples else []
    return [*head, *row["point"], row["status"], row["final_time"], *switches,
            *(row[c] for c in TRAILING)]


def _cell(value) -> str:
    if isinstance(value, float):
        return "" if math.isnan(value) else repr(value)  # repr: exact round trip
    return str(value)


class _Sink:
    """Rows of finished tasks on disk: CSV appended per task (one write, flushed), Parquet
    rewritten atomically (at most once a second, and at the end) — a valid file at every
    moment, so Ctrl-C or a killed run leaves a partial file that a re-run resumes."""

    def __init__(self, path: Path | None, names: Sequence[str], samples: bool):
        self.path, self.names, self.samples = path, list(names), samples
        self.rows: list[dict] = []
        self.width = 0
        self.parquet = path is not None and path.suffix.lower() == ".parquet"
        self._written = 0
        self._last = 0.0

    def load(self) -> list[dict]:
        """Rows already in the file (for resuming); raises InputError if it is not ours."""
        if self.path is None or not self.path.exists():
            return []
        if self.parquet:
            import pyarrow.parquet as pq

            records = pq.read_table(self.path).to_pylist()
            header = list(records[0]) if records else []
        else:
            with open(self.path, newline="", encoding="utf-8") as stream:
                text = stream.read()
            if not text.endswith("\n"):  # a run killed in mid-write: drop the torn line
                text = text[: text.rfind("\n") + 1]
            reader = csv.DictReader(io.StringIO(text))
            records = list(reader)
            header = list(reader.fieldnames or [])
        expected = _columns(self.names, 0, self.samples)
        fixed_part = [c for c in header if not c.startswith("switch_")]
        if header and fixed_part != expected:
            raise InputError(f"`out` {self.path} holds another study (columns "
                             f"{', '.join(fixed_part)}); give a new file or delete it")
        rows = []
        for record in records:
            width = sum(1 for c in header if c.startswith("switch_"))
            switches = [_number(record[f"switch_{i + 1}"]) for i in range(width)]
            rows.append({"point": tuple(_number(record[n]) for n in self.names),
                         "sample": int(record["sample"]) if self.samples else None,
                         "status": str(record["status"]),
                         "final_time": _number(record["final_time"]),
                         "switches": [t for t in switches if not math.isnan(t)],
                         "scope": record["scope"] or "",
                         "sign_margin": _number(record["sign_margin"]),
                         "min_switch_slope": _number(record["min_switch_slope"]),
                         "iterations": int(float(record["iterations"] or 0)),
                         "seconds": _number(record["seconds"]),
                         "message": record["message"] or ""})
        return rows

    def start(self, kept: list[dict], rewrite: bool) -> None:
        self.rows = list(kept)
        self.width = max((len(r["switches"]) for r in self.rows), default=0)
        if self.path is not None and (rewrite or not self.path.exists()):
            self._rewrite()

    def add(self, rows: list[dict]) -> None:
        self.rows.extend(rows)
        if self.path is None:
            return
        width = max((len(r["switches"]) for r in rows), default=0)
        if width > self.width or self.parquet:  # a wider structure: new columns for all rows
            self.width = max(self.width, width)
            if not self.parquet or time.monotonic() - self._last > 1.0:
                self._rewrite()
            return
        buffer = io.StringIO()
        writer = csv.writer(buffer)
        for row in rows:
            writer.writerow([_cell(v) for v in _flat(row, self.names, self.width, self.samples)])
        with open(self.path, "a", newline="", encoding="utf-8") as stream:
            stream.write(buffer.getvalue())  # one write per task
            stream.flush()
            os.fsync(stream.fileno())
        self._written = len(self.rows)

    def close(self, order: Callable[[dict], Any] | None = None) -> None:
        """Flush; with ``order``, rewrite the file sorted (a finished study reads in order)."""
        if order is not None:
            self.rows.sort(key=order)
        if self.path is not None and (order is not None or (
                self.parquet and self._written < len(self.rows))):
            self._rewrite()

    def _rewrite(self) -> None:
        assert self.path is not None
        columns = _columns(self.names, self.width, self.samples)
        flat = [_flat(r, self.names, self.width, self.samples) for r in self.rows]
        if self.parquet:
            import pyarrow as pa
            import pyarrow.parquet as pq

            table = pa.table({c: [row[j] for row in flat] for j, c in enumerate(columns)}
                             if flat else {c: pa.array([], pa.string()) for c in columns})
            buffer = pa.BufferOutputStream()
            pq.write_table(table, buffer)
            write_atomic(self.path, buffer.getvalue().to_pybytes())
        else:
            buffer = io.StringIO()
            writer = csv.writer(buffer)
            writer.writerow(columns)
            for row in flat:
                writer.writerow([_cell(v) for v in row])
            write_atomic(self.path, buffer.getvalue())
        self._written = len(self.rows)
        self._last = time.monotonic()


def _check_description(path: Path | None, description: dict, has_rows: bool) -> None:
    """``out.study.json`` records what the file is a study of; a resume must match it."""
    import json

    if path is None:
        return
    sidecar = path.with_name(path.name + ".study.json")
    if sidecar.exists() and path.exists():
        try:
            recorded = json.loads(sidecar.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            recorded = None
        if recorded != json.loads(json.dumps(description)):
            different = sorted(k for k in description if (recorded or {}).get(k) != json.loads(
                json.dumps(description[k])))
            raise InputError(f"`out` {path} holds another study (different "
                             f"{', '.join(different) or 'description'}, see {sidecar.name}); "
                             "give a new file or delete both")
    elif not has_rows:
        write_atomic(sidecar, json.dumps(description, indent=2) + "\n")


def _number(text) -> float:
    if text is None or text == "":
        return math.nan
    return float(text)


# -- the result table --------------------------------------------------------------------------

@dataclass
class StudyTable:
    """The study's table when pandas is not installed: ``columns``, ``rows``, ``to_csv``.

    Attributes
    ----------
    columns : list of str
    rows : list of list
    attrs : dict
        What :func:`sweep` puts into ``DataFrame.attrs`` (points, certified, redrawn, …).
    """

    columns: list[str]
    rows: list[list]
    attrs: dict = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.rows)

    def column(self, name: str) -> list:
        """The values of one column."""
        j = self.columns.index(name)
        return [row[j] for row in self.rows]

    def to_csv(self, path: str | Path | None = None) -> str:
        """The table as CSV text (written to ``path`` when given)."""
        buffer = io.StringIO()
        writer = csv.writer(buffer)
        writer.writerow(self.columns)
        for row in self.rows:
            writer.writerow([_cell(v) for v in row])
        if path is not None:
            write_atomic(path, buffer.getvalue())
        return buffer.getvalue()


def _table(rows: list[dict], names: Sequence[str], samples: bool, attrs: dict):
    width = max((len(r["switches"]) for r in rows), default=0)
    columns = _columns(names, width, samples)
    flat = [_flat(r, names, width, samples) for r in rows]
    try:
        import pandas as pd
    except ImportError:
        return StudyTable(columns, flat, attrs)
    frame = pd.DataFrame(flat, columns=columns)
    for column in ("final_time", *(c for c in columns if c.startswith("switch_")),
                   "sign_margin", "min_switch_slope", "seconds", *names):
        frame[column] = frame[column].astype(float)
    frame["iterations"] = frame["iterations"].astype(int)
    frame.attrs.update(attrs)
    return frame


# -- executors ---------------------------------------------------------------------------------

_BLAS_ENV = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


@contextlib.contextmanager
def _worker_environment() -> Iterator[None]:
    """One BLAS thread in every worker we start (they inherit the environment at spawn)."""
    saved = {key: os.environ.get(key) for key in _BLAS_ENV}
    os.environ.update(_BLAS_ENV)
    try:
        yield
    finally:
        for key, value in saved.items():
            if value is None:
                os.environ.pop(key, None)
            else:
                os.environ[key] = value


def _quiet_worker() -> None:
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's to handle


def _serial(spec, tasks) -> Generator[tuple[int, list[dict]], None, None]:
    for task in tasks:
        yield run_task(spec, task)


def run_packed(packed: bytes, task: _Task) -> tuple[int, list[dict]]:
    """:func:`run_task` with a pickled spec (the local workers' entry point)."""
    import pickle

    return run_task(pickle.loads(packed), task)


def _local(packed: bytes, tasks, workers: int) -> Generator[tuple[int, list[dict]], None, None]:
    """Tasks on ``workers`` local processes.  A worker that dies (killed, out of memory)
    breaks the whole pool: a new pool takes the unfinished tasks, up to ``_POOL_RESTARTS``
    times (Dask's ``retries`` for local processes)."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor, as_completed
    from concurrent.futures.process import BrokenProcessPool

    pending = {task.index: task for task in tasks}
    restarts = 0
    while pending:
        # spawn, not fork: a forked child inherits the parent's BLAS thread pool state
        with _worker_environment():
            pool = ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn"),
                                       initializer=_quiet_worker)
        try:
            futures = [pool.submit(run_packed, packed, task) for task in pending.values()]
            for future in as_completed(futures):
                index, rows = future.result()
                del pending[index]
                yield index, rows
        except BrokenProcessPool:
            restarts += 1
            if restarts > _POOL_RESTARTS:
                raise SolveError(f"local workers died {restarts} time(s); {len(pending)} "
                                 "task(s) left undone (the file holds the finished ones)"
                                 ) from None
        finally:
            pool.shutdown(wait=True, cancel_futures=True)


def _dask(spec, tasks, scheduler) -> Generator[tuple[int, list[dict]], None, None]:
    try:
        import distributed
    except ImportError:
        raise InputError("`scheduler` needs Dask distributed: pip install "
                         "'bangbang[dask]'") from None
    own = isinstance(scheduler, str)
    try:
        client = distributed.Client(scheduler, timeout="10s") if own else scheduler
    except OSError as exc:
        raise InputError(f"`scheduler {scheduler}`: cannot connect ({exc})") from None
    try:
        # retries: a task whose worker dies is rescheduled by the scheduler; one that raised
        # in a sick worker (out of memory, …) is tried twice more
        futures = [client.submit(run_task, spec, task, retries=2, pure=False)
                   for task in tasks]
        try:
            for future in distributed.as_completed(futures):
                yield future.result()
        finally:
            client.cancel(futures)
    finally:
        if own:
            client.close()


# -- the study ---------------------------------------------------------------------------------

def sweep(model, grid=None, *, fixed: Mapping[str, float] | None = None,
          samples: int | None = None, seed: int = 0, robust: Sequence[str] | str | None = None,
          order: int = 1, modes: int | None = None, workers: int = 1, scheduler=None,
          out: str | Path | None = None, progress: bool | Callable[[int, int], object] = False):
    """Certified time-optimal controls over a parameter grid or a sample of random designs.

    Each grid line (the last parameter varies fastest) is one task: its points are solved
    in order, each warm-started from the previous certified one (a failed warm start is
    followed by a cold solve, and that by continuation from the neighbour).  Every point is
    recorded — certified or not, with the solver's message; an exception inside a solve
    becomes a row with status ``error``.  Nothing stops the study.

    Parameters
    ----------
    model : str or model
        A built-in model name, a TOML problem file, or a parametrised model object.
    grid : mapping or sequence of str
        ``{"k": values, "m2": "0.5:1.5:0.1", "c": 0.01}`` or ``["k=0.5:1.5:0.1", "c=0.01"]``:
        ranges ``LO:HI:STEP`` (HI inclusive) or arrays are swept, single values fixed;
        with ``samples``, ``"normal(mu,sd)"`` or ``"uniform(lo,hi)"`` entries are drawn.
    fixed : mapping, optional
        Parameters held at other values than the defaults.
    samples : int, optional
        Random designs: this many draws of the distributions in ``grid`` (truncated to the
        model's valid domain: draws outside it are redrawn, ``attrs["redrawn"]`` says how
        many).  Rows then carry a ``sample`` column, the draw's number.
    seed : int
        Seed of the draws.
    robust : str or sequence of str, optional
        Make every design robust to these parameters (:func:`bangbang.robustify`).
    order : int
        Robust order.
    modes : int, optional
        hub-appendages: flexible modes of the design model.
    workers : int
        Local worker processes (1: in this process).
    scheduler : str or distributed.Client, optional
        Run the tasks on a Dask distributed cluster (``"tcp://host:8786"``) instead.
    out : str or Path, optional
        ``.csv`` or ``.parquet``: rows are written as tasks finish; an existing file of the
        same study is resumed (the tasks already in it are skipped).
    progress : bool or callable
        True: a tqdm bar on stderr; a callable gets ``(points done, points total)``.

    Returns
    -------
    pandas.DataFrame or StudyTable
        One row per point, in grid (or draw) order: the parameters, ``status``
        (``certified``, ``not-certified``, ``not-converged``, ``error``), ``final_time``,
        ``switch_1 … switch_N`` (NaN-padded), ``scope``, ``sign_margin``,
        ``min_switch_slope``, ``iterations``, ``seconds``, ``message``.  ``attrs`` holds
        ``points``, ``certified``, ``statuses`` (count per status), ``tasks``, ``resumed``
        (points read back from ``out``), ``redrawn``, ``seconds`` and ``workers``.

    Raises
    ------
    InputError
        Bad parameters or options, before any work is done.
    KeyboardInterrupt
        After writing what was finished (the partial file is valid; a re-run resumes).

    Examples
    --------
    >>> import bangbang
    >>> table = bangbang.study.sweep("two-mass-spring", {"k": "0.8:1.2:0.2"})
    >>> list(table["status"]), [round(t, 4) for t in table["final_time"]]
    (['certified', 'certified', 'certified'], [4.4665, 4.2179, 4.0278])
    """
    started = time.perf_counter()
    target = model_target(model)
    resolved, loaded = resolve_model(target)
    ranges, randoms, fixed_grid = split_parameters(grid)
    fixed_all = {**dict(fixed or {}), **fixed_grid}
    if isinstance(workers, bool) or not isinstance(workers, int | np.integer) or workers < 1:
        raise InputError(f"`workers` must be a positive integer, got {workers!r}")
    if isinstance(order, bool) or not isinstance(order, int | np.integer) or order < 1:
        raise InputError(f"`order` must be a positive integer, got {order!r}")
    robust_names = tuple([robust] if isinstance(robust, str) else (robust or ()))
    if modes is not None and not isinstance(resolved, ModalModel):
        raise InputError(f"`modes` applies to hub-appendages, not {resolved.name}")
    if robust_names and isinstance(resolved, ModalModel):
        raise InputError(f"`robust` is not available for {resolved.name}")
    for name in robust_names:
        if name not in resolved.defaults:
            raise InputError(f"`robust`: unknown parameter `{name}` for model {resolved.name}")
    resolved.values(fixed_all)  # unknown names and invalid fixed values fail here
    redrawn = 0
    if samples is not None:
        if ranges:
            raise InputError("`samples` draws random designs: give distributions "
                             "(k=normal(1,0.1)), not ranges")
        if not randoms:
            raise InputError("`samples` needs distributions, e.g. grid={'k': 'normal(1,0.1)'}")
        if isinstance(samples, bool) or int(samples) != samples or not 1 <= samples <= _MAX_POINTS:
            raise InputError(f"`samples` must be an integer in 1 … {_MAX_POINTS}, got {samples!r}")
        for name in randoms:
            resolved.values({**fixed_all, name: resolved.defaults.get(name, 1.0)})
        points, redrawn = draw_samples(resolved, randoms, fixed_all, int(samples), seed)
        names = tuple(randoms)
        tasks = _sample_tasks(points)
    else:
        if randoms:
            raise InputError("distributions (normal/uniform) need `samples`")
        if not ranges:
            raise InputError("give at least one swept parameter, e.g. k=0.5:1.5:0.1")
        for name, values in ranges.items():  # each axis inside the model's domain
            for value in values:
                try:
                    resolved.values({**fixed_all, name: float(value)})
                except InputError as exc:
                    raise InputError(f"the range of `{name}` reaches {value:g}: {exc}") from None
        if math.prod(len(v) for v in ranges.values()) > _MAX_POINTS:
            raise InputError(f"the grid has more than {_MAX_POINTS} points; split the study")
        names = tuple(ranges)
        tasks = _grid_tasks(ranges)
    for name in names:
        fixed_all.pop(name, None)
    spec = _Spec(target, names, tuple(fixed_all.items()), robust_names, int(order),
                 None if modes is None else int(modes))
    is_samples = samples is not None
    packed = b""
    if workers > 1 and scheduler is None:
        # pickled now, before anything is cached on the model (compiled derivatives are not
        # picklable): what the workers get is the model as the caller gave it
        import pickle

        try:
            packed = pickle.dumps(spec)
        except (pickle.PicklingError, TypeError, AttributeError) as exc:
            raise InputError(f"`model` cannot be sent to worker processes ({exc}); pass a "
                             "built-in name or a problem-file path, or use workers=1") from None
    # the first point's problem is built here: options that fail everywhere (robust to a
    # parameter the dynamics ignore, …) are bad input, not a table of errors
    _problem(spec, resolved, loaded, tasks[0].points[0])
    path = None if out is None else Path(out)
    if path is not None:
        if path.suffix.lower() not in (".csv", ".parquet"):
            raise InputError(f"`out {out}` must end in .csv or .parquet")
        if not path.parent.is_dir():
            raise InputError(f"`out {out}`: folder `{path.parent}` does not exist")
        if path.suffix.lower() == ".parquet":
            try:
                import pyarrow  # noqa: F401
            except ImportError:
                raise InputError("`out` .parquet needs pyarrow: pip install pyarrow") from None
    sink = _Sink(path, names, is_samples)

    # resume: the tasks whose every point is in the file are done — if the file is this
    # study's (its description beside it says so, and it holds no point outside the study)
    description = {"model": resolved.name, "target": str(target) if isinstance(target, str)
                   else resolved.name, "parameters": list(names), "fixed": dict(spec.fixed),
                   "robust": list(robust_names), "order": int(order), "modes": spec.modes,
                   "samples": samples, "seed": seed if is_samples else None,
                   "distributions": {n: str(d) for n, d in randoms.items()}}
    existing = sink.load()
    _check_description(path, description, bool(existing))
    key = (lambda r: r["sample"]) if is_samples else (lambda r: r["point"])
    by_key = {key(r): r for r in existing}
    kept: list[dict] = []
    todo: list[_Task] = []
    wanted: set = set()
    for task in tasks:
        keys = (list(int(s) for s in task.samples) if task.samples is not None
                else [tuple(float(v) for v in p) for p in task.points])
        wanted.update(keys)
        if keys and all(k in by_key for k in keys):
            kept.extend(by_key[k] for k in keys)
        else:
            todo.append(task)
    strangers = sum(1 for k in by_key if k not in wanted)
    if strangers:
        raise InputError(f"`out` {path} holds {strangers} points that are not in this study "
                         "(another grid?); give a new file or delete it")
    sink.start(kept, rewrite=len(kept) != len(existing))
    total = sum(len(t.points) for t in tasks)
    resumed = len(kept)

    report = _progress(progress, total, resumed)
    if scheduler is not None:
        results = _dask(spec, todo, scheduler)
    elif workers > 1 and len(todo) > 1:
        results = _local(packed, todo, workers)
    else:
        results = _serial(spec, todo)
    try:
        for _, rows in results:
            sink.add(rows)
            report(len(rows))
    except KeyboardInterrupt:
        sink.close()  # what finished is on disk; a re-run resumes from it
        raise
    finally:
        results.close()  # stops the workers (a generator's finally)
        report(None)

    grid_order: dict[tuple, int] = {} if is_samples else {p: i for i, p in enumerate(
        itertools.product(*(tuple(float(v) for v in ranges[n]) for n in names)))}

    def position(row: dict) -> int:
        return int(row["sample"]) if is_samples else grid_order.get(row["point"], -1)

    sink.close(order=position)
    rows = sink.rows
    statuses: dict[str, int] = {}
    for row in rows:
        statuses[row["status"]] = statuses.get(row["status"], 0) + 1
    certified = statuses.get("certified", 0)
    attrs = {"model": resolved.name, "parameters": list(names), "points": len(rows),
             "certified": certified, "statuses": statuses, "tasks": len(tasks), "resumed": resumed,
             "redrawn": redrawn, "seconds": time.perf_counter() - started,
             "workers": "dask" if scheduler is not None else workers,
             "out": None if path is None else str(path)}
    return _table(rows, names, is_samples, attrs)


def _progress(progress, total: int, initial: int) -> Callable[[int | None], None]:
    """``report(count)`` after each task, ``report(None)`` at the end."""
    if progress is True:
        try:
            from tqdm import tqdm
        except ImportError:
            return lambda count: None
        bar = tqdm(total=total, initial=initial, unit="pt", smoothing=0.1)

        def update(count):
            if count is None:
                bar.close()
            else:
                bar.update(count)
        return update
    if callable(progress):
        state = {"done": initial}

        def call(count):
            if count is not None:
                state["done"] += count
                progress(state["done"], total)
        return call
    return lambda count: None


# -- plots -------------------------------------------------------------------------------------

def plot_study(table, path: str | Path | None = None):
    """The study's figure.

    One swept parameter: ``tf`` and the switch times against it (failed points marked).
    Two: heat maps of ``tf``, of the switch count and of the certificate status.
    Random designs: ``tf`` against each drawn parameter.

    Parameters
    ----------
    table : DataFrame or StudyTable
        From :func:`sweep`.
    path : str or Path, optional
        Where to save the figure (PNG unless the suffix says otherwise).

    Returns
    -------
    matplotlib.figure.Figure
    """
    from ..plotting.solution import pyplot, save_figure

    columns = list(table.columns)
    names = list(table.attrs.get("parameters") or columns[: columns.index("status")])
    names = [n for n in names if n != "sample"]

    def col(name):
        if isinstance(table, StudyTable):
            return np.array(table.column(name))
        return table[name].to_numpy()

    status = col("status").astype(str)
    ok = status == "certified"
    tf = col("final_time").astype(float)
    plt = pyplot()
    title = f"{table.attrs.get('model', '')}: {int(ok.sum())} of {len(ok)} points certified"
    sampled = "sample" in columns
    if len(names) == 1 and not sampled:
        x = col(names[0]).astype(float)
        fig, (top, bottom) = plt.subplots(2, 1, figsize=(8, 7), sharex=True,
                                          layout="constrained")
        top.plot(x[ok], tf[ok], ".-", label="certified")
        if (~ok).any():
            top.plot(x[~ok], np.where(np.isnan(tf[~ok]), np.nanmin(tf) if ok.any() else 0,
                                      tf[~ok]), "rx", label="not certified")
        top.set_ylabel("final time tf")
        top.legend()
        for c in (c for c in columns if c.startswith("switch_")):
            bottom.plot(x[ok], col(c).astype(float)[ok], ".-", markersize=3,
                        label=c.replace("switch_", "t"))
        bottom.legend(fontsize=8, ncol=2)
        bottom.set_ylabel("switch times")
        bottom.set_xlabel(names[0])
        top.set_title(title)
    elif len(names) == 2 and not sampled:
        x, y = col(names[0]).astype(float), col(names[1]).astype(float)
        xs, ys = np.unique(x), np.unique(y)
        ix, iy = np.searchsorted(xs, x), np.searchsorted(ys, y)
        tf_map = np.full((ys.size, xs.size), np.nan)
        tf_map[iy, ix] = np.where(ok, tf, np.nan)
        codes = {"certified": 0, "not-certified": 1, "not-converged": 2, "error": 3}
        status_map = np.full((ys.size, xs.size), np.nan)
        status_map[iy, ix] = [codes.get(s, 3) for s in status]
        switch_columns = [c for c in columns if c.startswith("switch_")]
        counts = np.sum([np.isfinite(col(c).astype(float)) for c in switch_columns], axis=0)
        count_map = np.full((ys.size, xs.size), np.nan)
        count_map[iy, ix] = np.where(ok, counts, np.nan)
        fig, (left, middle, right) = plt.subplots(1, 3, figsize=(17, 5), layout="constrained")
        mesh = left.pcolormesh(xs, ys, tf_map, shading="nearest")
        fig.colorbar(mesh, ax=left, label="final time tf (certified points)")
        found = np.unique(counts[ok]) if ok.any() else np.array([0])
        levels = int(found.max() - found.min()) + 1  # one colour per switch count
        mesh = middle.pcolormesh(xs, ys, count_map, shading="nearest",
                                 cmap=plt.get_cmap("viridis", levels),
                                 vmin=found.min() - 0.5, vmax=found.max() + 0.5)
        fig.colorbar(mesh, ax=middle, label="switches (certified points)",
                     ticks=np.arange(found.min(), found.max() + 1))
        middle.set_title("switch count")
        from matplotlib.colors import ListedColormap

        cmap = ListedColormap(["#2ca02c", "#ff7f0e", "#d62728", "#7f7f7f"])
        right.pcolormesh(xs, ys, status_map, shading="nearest", cmap=cmap, vmin=-0.5,
                         vmax=3.5)
        handles = [plt.Rectangle((0, 0), 1, 1, color=cmap(i)) for i in range(4)]
        right.legend(handles, list(codes), loc="upper right", fontsize=8)
        for ax in (left, middle, right):
            ax.set_xlabel(names[0])
            ax.set_ylabel(names[1])
        left.set_title("final time")
        right.set_title("certificate status")
        fig.suptitle(title)
    else:
        shown = names[:2]
        fig, axes = plt.subplots(1, len(shown), figsize=(6 * len(shown), 4.5),
                                 layout="constrained", squeeze=False)
        for ax, name in zip(axes[0], shown, strict=True):
            x = col(name).astype(float)
            ax.plot(x[ok], tf[ok], ".", markersize=3, label="certified")
            if (~ok).any():
                ax.plot(x[~ok], np.nan_to_num(tf[~ok], nan=np.nanmin(tf) if ok.any() else 0),
                        "rx", label="not certified")
            ax.set_xlabel(name)
            ax.set_ylabel("final time tf")
            ax.legend()
        fig.suptitle(title)
    if path is not None:
        save_figure(fig, path)
    return fig
