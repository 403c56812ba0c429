"""The LP start (``init="lp"``: no guess, no continuation) plus polish plus certificate.

Run: python benchmarks/lp_start.py
Targets: the benchmark (two-mass-spring) <= 0.3 s; hub-appendages with 10 modes <= 3 s.
Also shows how the LP's work grows with the number of modes of the hub.
"""

from __future__ import annotations

from _timing import median_seconds

import bangbang

BENCHMARK = bangbang.models.get("two-mass-spring")
HUB = bangbang.models.get("hub-appendages")


def main() -> None:
    lp = 1e3 * median_seconds(lambda: bangbang.solve(BENCHMARK.problem(), init="lp"))
    auto = 1e3 * median_seconds(lambda: bangbang.solve(BENCHMARK.problem()))
    print(f"benchmark: LP start + polish + certificate {lp:.1f} ms (target <= 300 ms); "
          f"default start {auto:.2f} ms (median of 7)")
    print("\nhub-appendages, init='lp' (median of 3; target for 10 modes <= 3 s)")
    print(f"{'N':>3} {'seconds':>8} {'certified':>9} {'switches':>8} {'tf [s]':>12} "
          f"{'LP solves':>9} {'cells':>6} {'refinements':>11}")
    for modes in (2, 4, 6, 8, 9, 10):
        problem = HUB.problem(modes=modes)
        seconds = median_seconds(lambda p=problem: bangbang.solve(p, init="lp"), repeats=3)
        sol = bangbang.solve(problem, init="lp")
        init = sol.init
        print(f"{modes:>3} {seconds:>8.2f} {sol.success!s:>9} {len(sol.switch_times):>8} "
              f"{sol.final_time:>12.7f} {init.get('lp_solves', '-')!s:>9} "
              f"{init.get('cells', '-')!s:>6} {init.get('refinements', '-')!s:>11}")


if __name__ == "__main__":
    main()
