"""Core benchmark: the paper's Table 2 analogue and the speed targets of the core issue.

Run: python benchmarks/core.py
Prints the iteration counts of both Jacobians for several tolerances and step sizes ρ, the
median in-process time of solve + certificate, and the median end-to-end CLI time.
"""

from __future__ import annotations

import contextlib
import io
import os
import statistics
import subprocess
import sys
import time
from contextlib import nullcontext

from _timing import median_seconds

import bangbang
import bangbang.starts.heuristic
from bangbang.analysis.direct import fsolve_shooting
from bangbang.cli import main as cli_main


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


def targets() -> None:
    """The performance issue's targets, interleaved in one run: each case with the default
    BLAS threads (bangbang limits its own) and under a caller's one-thread limit."""
    from threadpoolctl import ThreadpoolController

    problem = bangbang.models.two_mass_spring()
    robust = bangbang.robustify(problem, "k")
    hard = bangbang.models.get("hard-spring").problem()
    hub = bangbang.models.get("hub-appendages").problem(modes=10)
    guess = bangbang.starts.heuristic.heuristic_guesses(problem)[0]

    def hub_cli():
        with contextlib.redirect_stdout(io.StringIO()):
            assert cli_main(["solve", "hub-appendages", "--modes", "10"]) == 0

    cases = {  # name: (function, target in seconds, repeats per round)
        "benchmark solve + certificate": (lambda: bangbang.solve(problem), 0.5e-3, 40),
        "fsolve + expm, structure and guess given":
            (lambda: fsolve_shooting(problem, guess), None, 40),
        "robust to k, solve + certificate": (lambda: bangbang.solve(robust), 1.5e-3, 20),
        "hard spring, solve + certificate": (lambda: bangbang.solve(hard), 40e-3, 2),
        "hub, 10 modes, solve + certificate": (lambda: bangbang.solve(hub), 0.15, 1),
        "hub, 10 modes, CLI in-process": (hub_cli, 0.15, 1),
    }
    controller = ThreadpoolController()
    modes = {"default threads": None, "1 thread (caller)": 1}
    samples = {(name, mode): [] for name in cases for mode in modes}
    for function, _, _ in cases.values():
        function()
    for _ in range(5):
        for name, (function, _, repeats) in cases.items():
            for mode, limit in modes.items():
                with controller.limit(limits=limit, user_api="blas") if limit else nullcontext():
                    for _ in range(repeats):
                        start = time.perf_counter()
                        function()
                        samples[name, mode].append(time.perf_counter() - start)
    medians = {key: statistics.median(v) for key, v in samples.items()}
    print(f"targets, interleaved medians of 5 rounds (load {os.getloadavg()[0]:.2f} at the end)")
    print(f"  {'case':<42} {'default threads':>16} {'1 thread':>10} {'target':>9}")
    for name, (_, target, _) in cases.items():
        default, single = medians[name, "default threads"], medians[name, "1 thread (caller)"]
        goal = f"{target * 1e3:.1f} ms" if target else ""
        print(f"  {name:<42} {default * 1e3:13.2f} ms {single * 1e3:7.2f} ms {goal:>9}")
    ours = medians["benchmark solve + certificate", "default threads"]
    theirs = medians["fsolve + expm, structure and guess given", "default threads"]
    print(f"  fsolve / bangbang: {theirs / ours:.2f} (target: > 1, bangbang faster)")


def speed() -> None:
    problem = bangbang.models.two_mass_spring()
    for jacobian in ("exact", "fd"):
        seconds = median_seconds(lambda j=jacobian: bangbang.solve(problem, jacobian=j), 300)
        print(f"solve + certificate ({jacobian:5s} Jacobian), in-process median of 300: "
              f"{seconds * 1e3:.2f} ms   (target <= 0.5 ms for exact)")
    command = [sys.executable, "-m", "bangbang", "solve", "two-mass-spring", "--json", "-"]
    seconds = median_seconds(
        lambda: subprocess.run(command, check=True, capture_output=True), 10
    )
    print(f"`bangbang solve two-mass-spring --json -` end to end, median of 10: "
          f"{seconds:.3f} s   (target <= 1 s)")


if __name__ == "__main__":
    table2()
    targets()
    speed()
