"""One function per sub-command: arguments → library calls → :mod:`.render`.

Each returns the exit code: 0 solved and certified, 1 not.  Bad input raises ``InputError``
(exit 2, see :func:`bangbang.cli.main`).  Numerical choices (starting guesses, robust
augmentation, the mode-by-mode designs) belong to the library, not here.
"""

from __future__ import annotations

import sys
from dataclasses import replace
from pathlib import Path
from typing import Any, cast

from .. import models
from ..analysis import study
from ..analysis.command_comparison import compare_commands, format_comparison, plot_comparison
from ..analysis.plots import plot_residual, plot_slews
from ..analysis.residual import parse_range, residual_vibration
from ..core.contracts import ModalModel, Problem, SymbolicModel
from ..core.control import BangBang
from ..core.errors import InputError, SolveError
from ..core.output import check_output
from ..core.records import Cost
from ..core.settings import ASSUMED_MODES, DESIGN_MODES
from ..files.problem_file import load_problem_file
from ..linear.problem import TimeOptimalProblem
from ..models.hub_appendages import UNITS
from ..models.hub_designer import design_sequence
from ..robust.augment import robustify
from ..solver.solve import solve as solve_problem
from ..starts.heuristic import complete_guess
from . import render

__all__ = [
    "COMMANDS",
    "EXIT_BAD_INPUT",
    "EXIT_FAILED",
    "EXIT_OK",
    "compare",
    "conditions",
    "designs",
    "modes",
    "montecarlo",
    "reproduce",
    "residual",
    "solve",
    "sweep",
]

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT = 0, 1, 2


# -- arguments ---------------------------------------------------------------------------------

def _parse_param(text: str) -> tuple[str, float]:
    name, sep, value = text.partition("=")
    name = name.strip()
    if not sep or not name or not name.isidentifier():
        raise InputError(f"`--param {text}` must look like NAME=VALUE, e.g. --param k=1.2")
    try:
        number = float(value)
    except ValueError:
        raise InputError(f"`--param {text}`: {value!r} is not a number") from None
    return name, number


def _parse_numbers(text: str, option: str) -> list[float]:
    try:
        return [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise InputError(f"`{option}` must be comma-separated numbers, got {text!r}") from None


def _load_target(target: str):
    """A built-in model name or a TOML file: returns ``(model, ProblemFile or None)``."""

    path = Path(target)
    if path.suffix.lower() == ".toml" or path.is_file():

        loaded = load_problem_file(path)
        return loaded.model, loaded
    return models.get(target), None


def _plot_formats() -> set[str]:
    from matplotlib.backend_bases import FigureCanvasBase

    return set(FigureCanvasBase.get_supported_filetypes())


def _check_outputs(json_path: str | None, plot_path: str | None) -> None:
    """Refuse output paths that cannot be written, before any work is done."""

    targets = [(p, o) for p, o in ((json_path, "--json"), (plot_path, "--plot"))
               if p not in (None, "-")]
    for path, option in targets:
        check_output(path, f"{option} {path or repr(path)}")
    if json_path == "-" and sys.stdout is None:
        raise InputError("`--json -`: standard output is closed; give a file name")
    if plot_path is not None:
        suffix = Path(plot_path).suffix.lower().lstrip(".")
        formats = _plot_formats()
        if suffix and suffix not in formats:  # no suffix: PNG
            raise InputError(f"`--plot {plot_path}`: unknown figure format `.{suffix}` "
                             f"(use one of {', '.join(sorted(formats))})")
    if (len(targets) == 2 and json_path is not None and plot_path is not None
            and Path(json_path).resolve() == Path(plot_path).resolve()):
        raise InputError(f"`--json` and `--plot` are the same file `{json_path}`; give two "
                         "names")


# -- solve ---------------------------------------------------------------------------------------

def _robust_names(args, loaded) -> tuple[list[str] | None, int | None]:
    """``--robust``/``--robust-order`` as overrides of the file's ``[robust]`` table."""
    names = None
    if args.robust is not None:
        names = [p.strip() for p in args.robust.split(",") if p.strip()]
        if not names:
            raise InputError("`--robust` needs parameter names, e.g. --robust k or --robust k,m2")
    if args.robust_order is not None:
        in_file = loaded is not None and (loaded.robust or {}).get("parameters")
        if not (names or in_file):
            raise InputError("`--robust-order` needs `--robust P` (or [robust] in the file)")
    return names, args.robust_order


def _problem(model, loaded, overrides, args):
    names, order = _robust_names(args, loaded)
    if loaded is not None:
        problem = loaded.problem(overrides, robust=names, order=order)
    else:
        problem = model.problem(overrides)
        if names:
            problem = robustify(problem, names, 1 if order is None else order)
    return _with_cost(problem, args)


def _with_cost(problem: Problem, args) -> Problem:
    """The problem with the cost of ``--cost/--weight/--horizon`` (these replace a file's
    ``[cost]``, which ``ProblemFile.problem`` applied)."""
    given = {} if args.cost is None else {"type": args.cost}
    if args.weight is not None:
        given["weight"] = args.weight
    if args.horizon is not None:
        given["horizon"] = args.horizon
    if not given:
        return problem
    kind = given.get("type", "fuel-time" if "weight" in given else
                     "fuel" if "horizon" in given else "time")
    cost = Cost(kind, given.get("weight", 0.0), given.get("horizon"))
    if cost.kind == "time":
        return problem
    if not problem.is_linear:
        raise InputError("fuel costs are solved for linear problems")
    return replace(cast(TimeOptimalProblem, problem), cost=cost)


def _guess(problem: Any, loaded, args):
    """The file's ``[guess]`` updated by ``--levels``/``--switch-times``/``--final-time``."""
    guess = dict((loaded.guess if loaded is not None else None) or {})
    if args.levels is not None:
        guess["levels"] = _parse_numbers(args.levels, "--levels")
    if args.switch_times is not None:
        guess["switch_times"] = _parse_numbers(args.switch_times, "--switch-times")
    if args.final_time is not None:
        guess["final_time"] = args.final_time
    if not guess:
        return None
    if "levels" not in guess:
        raise InputError("a guess needs `levels` (e.g. --levels=1,-1,1,-1)")

    return complete_guess(problem, guess["levels"], guess.get("switch_times"),
                          guess.get("final_time"))


def _settings(args) -> dict:
    return {"jacobian": args.jacobian, "step": args.step, "tol": args.tol,
            "max_iter": args.max_iter, "fd_step": args.fd_step,
            "time_budget": args.time_budget}


def solve(args) -> int:
    """``bangbang solve``: one certified solve of a built-in model or a problem file."""

    overrides = dict(_parse_param(p) for p in args.param)
    model, loaded = _load_target(args.model)
    if isinstance(model, ModalModel):
        return _solve_flexible(model, overrides, args)
    if args.modes is not None or args.assumed_modes is not None:
        raise InputError(f"`--modes`/`--assumed-modes` apply to hub-appendages, not {model.name}")
    problem = _problem(model, loaded, overrides, args)
    guess = _guess(problem, loaded, args)
    _check_outputs(args.json, args.plot)
    solution = solve_problem(problem, guess, init=args.init, **_settings(args))
    render.emit(args.json, solution.to_json, solution.summary,
                None if args.plot is None else lambda: solution.plot(args.plot))
    return EXIT_OK if solution.success else EXIT_FAILED


def _solve_flexible(model, overrides, args) -> int:
    """A modal model: continuation over the modes (or one solve with --init lp/heuristic)."""

    if args.robust is not None or args.robust_order is not None:
        raise InputError(f"`--robust` is not available for {model.name} (no symbolic model)")
    assumed = ASSUMED_MODES if args.assumed_modes is None else args.assumed_modes
    modes = DESIGN_MODES if args.modes is None else args.modes
    values = model.values(overrides)
    problem = model.problem(values, modes=modes, assumed_modes=assumed)  # validates the counts
    _check_outputs(args.json, args.plot)
    if args.init in ("lp", "heuristic", "auto"):
        # "auto": the model's own start, the same continuation over the modes, with only the
        # last design evaluated and certified in full (0.14 s for 10 modes against 0.25 s)
        solution = solve_problem(problem, init=args.init, **_settings(args))
    else:
        designs = design_sequence(model, values, max_modes=modes, assumed_modes=assumed,
                                  **_settings(args))
        solution = designs[-1]["solution"]
    evaluation = model.evaluate(solution.control, values, assumed)
    data = solution.to_dict()
    modal = solution.problem.modal
    assert modal is not None  # the hub's problems carry their modal data
    data.update({"modes": modal.modes, "assumed_modes": assumed,
                 "evaluation": evaluation,
                 "switch_rule_2N_plus_1": len(solution.switch_times) == 2 * modes + 1})
    render.emit(args.json, lambda: render.dumps(data),
                lambda: render.flexible_summary(solution.summary(), evaluation, assumed),
                None if args.plot is None else lambda: solution.plot(args.plot))
    return EXIT_OK if solution.success else EXIT_FAILED


# -- residual ------------------------------------------------------------------------------------

def _read_control(path: str, model_name: str):
    """The solution JSON at ``path``: (its fields, its control), checked for ``model_name``."""
    import json
    import math


    label = f"`--control {path}`"
    source = Path(path)
    if not source.exists():
        raise InputError(f"{label}: file not found")
    if not source.is_file():  # a FIFO would block, a folder cannot be read
        raise InputError(f"{label}: not a regular file")
    try:
        data = json.loads(source.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise InputError(f"{label}: not readable JSON ({exc})") from None
    except RecursionError:
        raise InputError(f"{label}: JSON nested too deeply") from None
    if not isinstance(data, dict):
        raise InputError(f"{label}: not a bangbang solution (a JSON object with levels, "
                         f"switch_times, final_time; got {type(data).__name__})")
    missing = [k for k in ("levels", "switch_times", "final_time") if k not in data]
    if missing:
        raise InputError(f"{label}: not a bangbang solution (missing {', '.join(missing)})")
    designed_for = data.get("model")
    if designed_for is not None and designed_for != model_name:
        raise InputError(f"{label} was designed for model `{designed_for}`, not "
                         f"`{model_name}`; apply it to {designed_for} or design one for "
                         f"{model_name}")
    parameters = data.get("parameters") or {}
    if not isinstance(parameters, dict) or not all(
            isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)
            for v in parameters.values()):
        raise InputError(f"{label}: `parameters` must be an object of names and finite numbers")
    robust = data.get("robust") or {"parameters": [], "order": 0}
    names = robust.get("parameters") if isinstance(robust, dict) else None
    if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
        raise InputError(f"{label}: `robust` must be an object with a list of `parameters` "
                         "names")
    try:
        control = BangBang(data["levels"], data["switch_times"], data["final_time"])
    except (TypeError, ValueError) as exc:
        raise InputError(f"{label}: {exc}") from None
    return {**data, "parameters": parameters, "robust": robust}, control


def _one_range(params: list[str], role: str, question: str):
    """The one ``NAME=LO:HI:STEP`` among ``--param`` values and the fixed ``NAME=VALUE`` ones."""
    sweep, fixed = None, {}
    for text in params:
        if ":" in text:
            if sweep is not None:
                raise InputError(f"give one {role} parameter (NAME=LO:HI:STEP) at a time")
            sweep = parse_range(text)
        else:
            name, value = _parse_param(text)
            fixed[name] = value
    if sweep is None:
        raise InputError(f"`--param NAME=LO:HI:STEP` is required: which parameter {question}")
    return sweep, fixed


def residual(args) -> int:
    """``bangbang residual``: residual vibration of designed controls over a parameter range."""

    model, _ = _load_target(args.model)
    (name, values), fixed = _one_range(args.param, "swept", "to sweep")
    model.values({**fixed, name: float(values[0])})  # unknown names fail before any work
    _check_outputs(args.json, args.plot)
    controls = []
    for path in args.control:
        data, control = _read_control(path, model.name)
        designed = {k: v for k, v in data["parameters"].items() if k in model.defaults}
        rows = residual_vibration(model, control, name, values, {**designed, **fixed})
        robust = data["robust"]
        label = Path(path).stem
        if not any(_finite_row(row) for row in rows):
            raise SolveError(f"`--control {path}`: the residual vibration is not finite at any"
                             f" {name} (tf = {control.final_time:g}): the trajectory could not "
                             "be evaluated; check that the control was designed for "
                             f"{model.name} at a sensible scale")
        if robust.get("parameters"):
            label += f" (robust to {', '.join(robust['parameters'])})"
        controls.append({"label": label, "file": str(path), "robust": robust,
                         "designed_for": designed, "final_time": control.final_time,
                         "control": control, "rows": rows})
    report = {
        "model": model.name, "parameter": name, "values": [float(v) for v in values],
        "fixed": fixed,
        "controls": [{k: v for k, v in c.items() if k != "control"} | {
            "rows": [r.to_dict() for r in c["rows"]]} for c in controls],
    }

    def plot():

        plot_residual(model, controls, name, values, fixed, args.plot)

    render.emit(args.json, lambda: render.dumps(report), lambda: render.residual_table(report),
                None if args.plot is None else plot)
    return EXIT_OK


def _finite_row(row) -> bool:
    """True when a residual row has finite amplitudes (NaN: the trajectory blew up)."""
    import math

    return all(math.isfinite(a) for a in row.amplitude.values()) and math.isfinite(
        row.final_error)


# -- the flexible model --------------------------------------------------------------------------

def compare(args) -> int:
    """``bangbang compare``: input shapers against (robust) time-optimal commands."""

    model, _ = _load_target(args.model)
    (name, values), fixed = _one_range(args.param, "uncertain", "is uncertain")
    if not args.limit < 1:
        raise InputError(f"`--limit` must be a fraction in (0, 1), got {args.limit}")
    model.values({**fixed, name: float(values[0])})  # unknown names fail before any work
    _check_outputs(args.json, args.plot)
    result = compare_commands(model, name, values, fixed, limit=args.limit, modes=args.modes)

    def plot():

        plot_comparison(result, args.plot)

    render.emit(args.json, lambda: render.dumps(result.to_dict()),
                lambda: format_comparison(result), None if args.plot is None else plot)
    return EXIT_OK


def _modal_model(name: str, command: str):

    model = models.get(name)
    if not isinstance(model, ModalModel):
        raise InputError(f"`{command}` needs a flexible model (hub-appendages), not {name}")
    return model


def modes(args) -> int:
    """``bangbang modes``: the modal data of a flexible model (the paper's Tables 4 and 5)."""
    model = _modal_model(args.model, "modes")
    values = model.values(dict(_parse_param(p) for p in args.param))
    assumed = args.assumed_modes
    model.problem(values, modes=0, assumed_modes=assumed)  # validates
    _check_outputs(args.json, None)
    data = model.modal(values, assumed)
    report = {"model": model.name, "parameters": values, "assumed_modes": assumed,
              "frequencies": data["frequencies"].tolist(),
              "participation": data["participation"].tolist(),
              "total_inertia": data["inertia"]}

    def table():

        return render.modes_table(report, UNITS)

    render.emit(args.json, lambda: render.dumps(report), table)
    return EXIT_OK


def designs(args) -> int:
    """``bangbang designs``: slews for rigid + N modes on the full model (Table 6)."""

    model = _modal_model(args.model, "designs")
    values = model.values(dict(_parse_param(p) for p in args.param))
    try:
        wanted = sorted({int(v) for v in args.modes.split(",") if v.strip()})
    except ValueError:
        raise InputError(
            f"`--modes` must be comma-separated integers, got {args.modes!r}"
        ) from None
    if not wanted:
        raise InputError("`--modes` needs at least one mode count")
    model.problem(values, modes=wanted[-1], assumed_modes=args.assumed_modes)  # validates
    _check_outputs(args.json, args.plot)
    sequence = design_sequence(model, values, max_modes=wanted[-1],
                               assumed_modes=args.assumed_modes)
    # a sequence that failed before the last wanted N shows where and why it stopped
    chosen = [d for d in sequence if d["modes"] in wanted or not d["solution"].success]
    report = {"model": model.name, "parameters": values, "assumed_modes": args.assumed_modes,
              "wanted_modes": wanted,
              "designs": [{"modes": d["modes"], "success": d["solution"].success,
                           "switch_times": d["solution"].switch_times.tolist(),
                           "final_time": d["solution"].final_time,
                           "levels": d["solution"].levels.tolist(),
                           "certificate": (d["solution"].certificate.to_dict()
                                           if d["solution"].certificate else None),
                           "message": d["solution"].message,
                           "evaluation": d["evaluation"], "seconds": d["seconds"]}
                          for d in chosen]}

    def plot():

        plot_slews(model, values, chosen, args.assumed_modes, args.plot)

    render.emit(args.json, lambda: render.dumps(report), lambda: render.designs_table(report),
                None if args.plot is None else plot)
    complete = sequence[-1]["modes"] == wanted[-1]
    return EXIT_OK if complete and all(d["success"] for d in report["designs"]) else EXIT_FAILED


# -- studies -------------------------------------------------------------------------------------

def sweep(args) -> int:
    """``bangbang sweep``: certified designs over a grid or random designs, to a file."""
    robust = None
    if args.robust is not None:
        robust = [p.strip() for p in args.robust.split(",") if p.strip()]
        if not robust:
            raise InputError("`--robust` needs parameter names, e.g. --robust k")
    for text in args.param:
        study.parse_study_param(text)  # the error names --param
    _check_outputs(None, args.plot)
    out = Path(args.out)
    try:
        table = study.sweep(args.model, args.param, samples=args.samples, seed=args.seed,
                            robust=robust, order=args.robust_order, modes=args.modes,
                            workers=args.workers, scheduler=args.scheduler, out=out,
                            progress=args.progress)
    except KeyboardInterrupt:
        print(f"bangbang: interrupted; the finished lines are in {out} — run the same command "
              "again to resume", file=sys.stderr)
        return EXIT_FAILED
    if args.plot is not None:
        study.plot_study(table, args.plot)
    print(render.sweep_summary(table.attrs, args.plot))
    return EXIT_OK if table.attrs["certified"] == table.attrs["points"] else EXIT_FAILED


def montecarlo(args) -> int:
    """``bangbang montecarlo``: designs judged over a parameter distribution."""
    model, _ = _load_target(args.model)
    for text in args.param:
        study.parse_study_param(text)  # the error names --param
    distributions = [p for p in args.param if "(" in p]
    fixed = dict(_parse_param(p) for p in args.param if "(" not in p)
    if not distributions:
        raise InputError("`--param NAME=normal(MU,SD)` is required: which parameter is "
                         "uncertain")
    _check_outputs(args.json, args.plot)
    designs = []
    for path in args.control:
        data, control = _read_control(path, model.name)  # refuses another model's design
        designed = {k: v for k, v in (data.get("parameters") or {}).items()
                    if k in model.defaults}
        designs.append(study.Design(Path(path).stem, control, designed))
    result = study.montecarlo(args.model, designs, distributions, args.samples, seed=args.seed,
                              limit=args.limit, limit_on=args.limit_on, fixed=fixed)
    render.emit(args.json, lambda: render.dumps(result.to_dict()),
                lambda: render.montecarlo_table(result.to_dict()),
                None if args.plot is None else lambda: result.plot(args.plot))
    return EXIT_OK


# -- conditions, reproduce -----------------------------------------------------------------------

def conditions(args) -> int:
    """``bangbang conditions``: Pontryagin's necessary conditions of a symbolic model."""
    model, _ = _load_target(args.model)
    if not isinstance(model, SymbolicModel):
        raise InputError(f"{model.name} is built numerically (eigenvectors): no symbolic "
                         "conditions to print")
    print(render.conditions_text(model, model.conditions(latex=args.latex)))
    return EXIT_OK


def reproduce(args) -> int:
    """``bangbang reproduce``: every table and figure of the paper, in one report."""
    from ..report.reproduce import reproduce as reproduce_report

    def progress(index, total, label, seconds):
        print(f"[{index:>2}/{total}] {label} … ({seconds:.1f} s)", file=sys.stderr, flush=True)

    summary = reproduce_report(args.out, force=args.force, quick=args.quick,
                               comparison=False if args.no_compare else None,
                               progress=progress)
    print(render.reproduce_summary(summary))
    return EXIT_OK if summary["all_certified"] else EXIT_FAILED


#: The sub-commands by name (``args.command``).
COMMANDS = {"solve": solve, "residual": residual, "compare": compare, "modes": modes,
            "designs": designs,
            "conditions": conditions, "reproduce": reproduce, "sweep": sweep,
            "montecarlo": montecarlo}
