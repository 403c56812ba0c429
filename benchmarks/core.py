"""Core benchmark: the paper's Table 2 analogue and the speed targets of the core issue.

Run: python benchmarks/core.py
Prints the iteration counts of both Jacobians for several tolerances and step sizes ρ, the
median in-process time of solve + certificate, and the median end-to-end CLI time.
"""

from __future__ import annotations

import subprocess
import sys

from _timing import median_seconds

import bangbang


def table2() -> None:
    problem = bangbang.models.two_mass_spring()
    print("Table 2 analogue: two-mass-spring benchmark from the default guess")
    print(f"{'tolerance':>10} {'rho':>5} {'h':>7} {'exact iters':>12} {'fd iters':>9} "
          f"{'tf (exact)':>12} {'tf (fd)':>12}")
    for tol in (1e-6, 1e-9, 1e-12):
        for rho in (1.0, 0.5):
            h = 1e-7
            exact = bangbang.solve(problem, tol=tol, step=rho, max_iter=500)
            fd = bangbang.solve(problem, jacobian="fd", tol=tol, step=rho, fd_step=h,
                                max_iter=500)
            ok = "" if exact.success and fd.success else "  (not certified!)"
            print(f"{tol:>10.0e} {rho:>5.2f} {h:>7.0e} {exact.iterations:>12d} "
                  f"{fd.iterations:>9d} {exact.final_time:>12.9f} {fd.final_time:>12.9f}{ok}")
    print()


def speed() -> None:
    problem = bangbang.models.two_mass_spring()
    for jacobian in ("exact", "fd"):
        seconds = median_seconds(lambda j=jacobian: bangbang.solve(problem, jacobian=j), 300)
        print(f"solve + certificate ({jacobian:5s} Jacobian), in-process median of 300: "
              f"{seconds * 1e3:.2f} ms   (target <= 2 ms for exact)")
    command = [sys.executable, "-m", "bangbang", "solve", "two-mass-spring", "--json", "-"]
    seconds = median_seconds(
        lambda: subprocess.run(command, check=True, capture_output=True), 10
    )
    print(f"`bangbang solve two-mass-spring --json -` end to end, median of 10: "
          f"{seconds:.3f} s   (target <= 1 s)")


if __name__ == "__main__":
    table2()
    speed()
