import os
import sys
from pathlib import Path

from hypothesis import settings

os.environ.setdefault("MPLBACKEND", "Agg")
sys.path.insert(0, str(Path(__file__).parent))  # reference_problems

# no test may depend on timing: hypothesis' per-example deadline is off (first calls import
# sympy or scipy.optimize and would trip it on a loaded machine); the example count is fixed
settings.register_profile("bangbang", deadline=None, derandomize=True)
settings.load_profile("bangbang")
