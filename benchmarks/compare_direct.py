"""Peer comparison: bangbang against the approaches its users have today, in one run.

Run: python benchmarks/compare_direct.py   (CasADi: pip install -e ".[bench]")
bangbang (median of 5 warm runs), SLSQP on the switch times, fsolve + expm given the
structure, an LP bisection on 200 cells, and CasADi multiple shooting with N = 50, 200, 800
(IPOPT), on the benchmark, its robust design and the hub with 2 modes.  Ratios are wall time
over bangbang's; errors are against the certified answer.  The load average is printed before
and after (the machine is shared).
"""

from __future__ import annotations

import os

import bangbang
from bangbang.analysis.direct import casadi_available, compare, format_rows
from bangbang.robust.augment import robustify


def cases():
    benchmark = bangbang.models.two_mass_spring()
    hub = bangbang.models.get("hub-appendages").problem(modes=2)
    return [("benchmark", benchmark), ("robust benchmark", robustify(benchmark, "k")),
            ("hub, 2 modes", hub)]  # solve continues over the modes by itself


if __name__ == "__main__":
    if not casadi_available():
        print("CasADi is not installed: only bangbang and SLSQP are compared "
              '(pip install -e ".[bench]" for the direct method)')
    print("load average before: " + ", ".join(f"{v:.2f}" for v in os.getloadavg()))
    table = format_rows(compare(cases()))
    widths = [max(len(row[i]) for row in table) for i in range(len(table[0]))]
    for row in table:
        print("  ".join(cell.ljust(width) for cell, width in zip(row, widths, strict=True)))
    print("load average after: " + ", ".join(f"{v:.2f}" for v in os.getloadavg()))
