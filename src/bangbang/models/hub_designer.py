"""The hub's slew designs for 'rigid + N flexible modes', by continuation in the number of
modes (the step is :func:`bangbang.solver.modal.next_mode_design`); every design is certified
and then evaluated on the full model.
"""

from __future__ import annotations

import time
from collections.abc import Mapping

from ..core.errors import InputError
from ..core.threads import owns_blas_threads
from ..solver.modal import next_mode_design
from ..solver.solve import solve

__all__ = ["design_sequence"]


@owns_blas_threads
def design_sequence(model, parameters: Mapping[str, float] | None = None, *,
                    max_modes: int = 2, assumed_modes: int = 10, evaluate: bool = True,
                    **settings) -> list[dict]:
    """Certified designs for rigid + 0, 1, …, ``max_modes`` modes, each evaluated on the full
    model (rigid + ``assumed_modes`` modes).

    Parameters
    ----------
    model : HubAppendagesModel
    parameters : mapping, optional
    max_modes : int
    assumed_modes : int
        Modes of the evaluation model (and the most a design can include).
    evaluate : bool, default True
        Evaluate each design on the full model; without, ``evaluation`` is None (``solve``'s
        own use of the sequence, which needs only the last design: 25 ms less for 10 modes).
    **settings
        Passed to :func:`bangbang.solve` (``jacobian``, ``tol``, …).

    Returns
    -------
    list of dict
        Per design: ``modes``, ``solution`` (Solution), ``evaluation`` (dict from
        ``model.evaluate``), ``seconds`` (time of this design).  A design that fails is
        returned with its failed solution and the sequence stops there.
    """
    values = model.values(parameters)
    if isinstance(max_modes, bool) or int(max_modes) != max_modes:
        raise InputError(f"`modes` must be an integer, got {max_modes!r}")
    if not 0 <= int(max_modes) <= assumed_modes:
        raise InputError(f"`modes` must be in 0 … {assumed_modes} (the assumed modes), "
                         f"got {max_modes}")
    designs = []
    previous = None
    for modes in range(int(max_modes) + 1):
        started = time.perf_counter()
        problem = model.problem(values, modes=modes, assumed_modes=assumed_modes)
        if previous is None:  # the rigid design: the default guess is its exact structure
            solution = solve(problem, **settings)
        else:
            solution = next_mode_design(problem, previous.control, settings, solve)
        evaluation = (model.evaluate(solution.control, values, assumed_modes) if evaluate
                      else None)
        designs.append({"modes": modes, "solution": solution, "evaluation": evaluation,
                        "seconds": time.perf_counter() - started})
        if not solution.success:
            break
        previous = solution
    return designs
