"""bangbang: exact time-optimal bang-bang controls, certified by Pontryagin's principle.

>>> import bangbang
>>> sol = bangbang.solve(bangbang.models.two_mass_spring())
>>> [round(t, 4) for t in sol.switch_times], round(sol.final_time, 4)
([1.0027, 2.1089, 3.2152], 4.2179)
"""

from . import models
from .certificate import Certificate, certify
from .control import BangBang
from .dynamics import LinearDynamics
from .errors import InputError, SolveError
from .expressions import Expression, parse_expression
from .model import LinearModel
from .problem import TimeOptimalProblem
from .shooting import ShootingResult, shoot
from .solution import Solution, solve

__version__ = "0.1.0"

__all__ = [
    "BangBang",
    "Certificate",
    "Expression",
    "InputError",
    "LinearDynamics",
    "LinearModel",
    "ShootingResult",
    "Solution",
    "SolveError",
    "TimeOptimalProblem",
    "__version__",
    "certify",
    "models",
    "parse_expression",
    "shoot",
    "solve",
]
