"""Design studies at scale: throughput of sweeps (local processes, Dask) and Monte Carlo timings.

Run: python benchmarks/studies.py [OUT_DIR] [--quick] [--only NAME[,NAME]]
Parts (``--only``): grid, dask, hub, montecarlo.  Prints what it measured, with the load
average at the start and end of each part (the machine is shared), and writes the tables and
figures into OUT_DIR (default ./studies-benchmark).

- grid: the 317 × 317 benchmark grid (k and m2 over 0.5 … 1.5) with 2 local workers;
  ``--quick``: 100 × 100.
- dask: a slice of it (40 lines) through a LocalCluster (2 processes × 1 thread on loopback),
  and the round-trip overhead of an empty task, on Dask and on the local process pool.
- hub: the 50 × 50 hub atlas (theta_f × EI, 2 flexible modes), heat maps; ``--quick``: 20 × 20.
- montecarlo: 10⁵ samples per design (two-mass-spring nominal and robust to k, the hub, the
  hard spring), and the hard spring's per-sample loop on 100 samples for comparison.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
from pathlib import Path

import numpy as np

import bangbang

MODEL = "two-mass-spring"


def _load() -> str:
    return "load average " + ", ".join(f"{v:.2f}" for v in os.getloadavg())


def _grid(size: int) -> dict:
    step = 1.0 / (size - 1)
    return {"k": f"0.5:1.5:{step!r}", "m2": f"0.5:1.5:{step!r}"}


def grid(out: Path, quick: bool) -> dict:
    size = 100 if quick else 317
    path = out / f"grid-{size}.csv"
    path.unlink(missing_ok=True)
    print(f"grid {size} × {size}, 2 local workers ({_load()})", flush=True)
    table = bangbang.study.sweep(MODEL, _grid(size), workers=2, out=path)
    seconds = table.attrs["seconds"]
    compute = float(table["seconds"].sum())
    tasks = table.attrs["tasks"]
    # what the two workers spent outside the solves, per task (start-up included)
    overhead = (2 * seconds - compute) / tasks
    print(f"  {table.attrs['points']} points, {table.attrs['certified']} certified, "
          f"statuses {table.attrs['statuses']}; {seconds:.1f} s wall, "
          f"{table.attrs['points'] / seconds:.0f} points/s; {tasks} tasks; solves "
          f"{compute:.1f} s in all ({1e3 * compute / table.attrs['points']:.2f} ms a point); "
          f"outside the solves {1e3 * overhead:.0f} ms a task ({_load()})", flush=True)
    bangbang.study.plot_study(table, out / f"grid-{size}.png")
    if size != 317:
        print(f"  extrapolated to 317 × 317 = 100489 points at the same rate: "
              f"{100489 / (table.attrs['points'] / seconds):.0f} s", flush=True)
    return {"points": table.attrs["points"], "seconds": seconds, "compute": compute,
            "tasks": tasks, "points_per_task": table.attrs["points"] / tasks}


def _empty(_):
    return None


def dask_part(out: Path, quick: bool) -> dict:
    import distributed

    size = 100 if quick else 317
    grid_spec = _grid(size)
    lines = 40
    step = 1.0 / (size - 1)
    grid_spec["k"] = f"0.5:{0.5 + (lines - 1) * step!r}:{step!r}"
    print(f"dask: {lines} lines of the {size}-point grid on a LocalCluster, 2 workers "
          f"({_load()})", flush=True)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  host="127.0.0.1", dashboard_address="127.0.0.1:0") as cluster, \
            distributed.Client(cluster) as client:
        dask_table = bangbang.study.sweep(MODEL, grid_spec, scheduler=client)
        count = 500
        rounds = []
        for _ in range(3):
            started = time.perf_counter()
            client.gather(client.map(_empty, range(count), pure=False))
            rounds.append((time.perf_counter() - started) / count)
        dask_empty = statistics.median(rounds)
    serial = bangbang.study.sweep(MODEL, grid_spec)
    local = bangbang.study.sweep(MODEL, grid_spec, workers=2)
    columns = [c for c in serial.columns if c != "seconds"]
    same = serial[columns].equals(dask_table[columns]) and serial[columns].equals(
        local[columns])
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    with ProcessPoolExecutor(2, mp_context=multiprocessing.get_context("spawn")) as pool:
        list(pool.map(_empty, range(10)))  # start the workers
        rounds = []
        for _ in range(3):
            started = time.perf_counter()
            list(pool.map(_empty, range(count)))
            rounds.append((time.perf_counter() - started) / count)
        local_empty = statistics.median(rounds)
    points = dask_table.attrs["points"]
    compute = float(dask_table["seconds"].sum())
    for label, table in (("serial", serial), ("local", local), ("dask", dask_table)):
        print(f"  {label:>6}: {points} points in {table.attrs['seconds']:.2f} s "
              f"({points / table.attrs['seconds']:.0f} points/s), "
              f"{table.attrs['certified']} certified", flush=True)
    tasks = dask_table.attrs["tasks"]
    overhead = (2 * dask_table.attrs["seconds"] - compute) / tasks
    print(f"  identical tables (all but the wall times): {same}")
    print(f"  empty-task round trip (median of 3 × {count}): Dask {1e3 * dask_empty:.2f} ms, "
          f"process pool {1e3 * local_empty:.2f} ms; Dask study outside the solves "
          f"{1e3 * overhead:.0f} ms a task of {points / tasks:.0f} points ({_load()})",
          flush=True)
    return {"dask_empty": dask_empty, "local_empty": local_empty,
            "dask_task_overhead": overhead, "same": same}


def hub(out: Path, quick: bool) -> dict:
    size = 20 if quick else 50
    theta = np.linspace(10.0, 120.0, size)
    stiffness = np.linspace(50.0, 150.0, size)
    path = out / f"hub-atlas-{size}.csv"
    path.unlink(missing_ok=True)
    print(f"hub atlas {size} × {size} (theta_f 10 … 120 deg × EI 50 … 150, 2 modes), "
          f"2 local workers ({_load()})", flush=True)
    table = bangbang.study.sweep("hub-appendages", {"theta_f": theta, "EI": stiffness},
                                 modes=2, workers=2, out=path)
    seconds = table.attrs["seconds"]
    switches = table[[c for c in table.columns if c.startswith("switch_")]].notna().sum(axis=1)
    counts = {int(k): int(v) for k, v in switches[table["status"] == "certified"]
              .value_counts().sort_index().items()}
    print(f"  {table.attrs['points']} points, {table.attrs['certified']} certified, "
          f"statuses {table.attrs['statuses']}; {seconds:.1f} s "
          f"({table.attrs['points'] / seconds:.1f} points/s); switch counts of the certified "
          f"designs {counts}; median point {1e3 * table['seconds'].median():.0f} ms, "
          f"slowest {table['seconds'].max():.2f} s ({_load()})", flush=True)
    bangbang.study.plot_study(table, out / f"hub-atlas-{size}.png")
    return {"points": table.attrs["points"], "seconds": seconds}


def montecarlo(out: Path, quick: bool) -> dict:
    samples = 10**5
    two = bangbang.models.get(MODEL)
    nominal = bangbang.solve(two.problem({}))
    robust = bangbang.solve(bangbang.robustify(two.problem({}), ["k"]))
    hub_model = bangbang.models.get("hub-appendages")
    hub_design = bangbang.solve(hub_model.problem({}, modes=2))
    print(f"montecarlo, {samples} samples ({_load()})", flush=True)
    timings = {}
    for label, target, design, spec in (
            ("two-mass-spring nominal", MODEL, nominal, {"k": "normal(1,0.1)"}),
            ("two-mass-spring robust to k", MODEL, robust, {"k": "normal(1,0.1)"}),
            ("hub-appendages N = 2", "hub-appendages", hub_design, {"EI": "normal(100,10)"})):
        runs = []
        for seed in range(3):
            started = time.perf_counter()
            result = bangbang.study.montecarlo(target, design, spec, samples, seed=seed,
                                               limit=1e-3)
            runs.append(time.perf_counter() - started)
        stats = result.designs[0]
        timings[label] = statistics.median(runs)
        print(f"  {label}: median of 3 runs {timings[label]:.2f} s ({result.method}); "
              f"energy p50 {stats.percentiles['energy'][50.0]:.3e}, p99 "
              f"{stats.percentiles['energy'][99.0]:.3e}; P(energy > 1e-3) = "
              f"{stats.exceed['probability']:.4f} [{stats.exceed['interval'][0]:.4f}, "
              f"{stats.exceed['interval'][1]:.4f}]", flush=True)
    result = bangbang.study.montecarlo(MODEL, [nominal, robust], {"k": "normal(1,0.1)"},
                                       samples, limit=1e-3)
    result.plot(out / "montecarlo-two-mass.png")
    hard = bangbang.models.get("hard-spring")
    hard_design = bangbang.solve(hard.problem({}))
    started = time.perf_counter()
    hard_result = bangbang.study.montecarlo("hard-spring", hard_design, {"k2": "normal(1,0.1)"},
                                            samples, limit=1e-3)
    seconds = time.perf_counter() - started
    stats = hard_result.designs[0]
    print(f"  hard-spring ({hard_result.method}, one run): {samples} samples in "
          f"{seconds:.1f} s; energy p50 {stats.percentiles['energy'][50.0]:.3e}, p99 "
          f"{stats.percentiles['energy'][99.0]:.3e}", flush=True)
    from bangbang.analysis.montecarlo import _loop

    few = 100
    values = {**hard.values({}), "k2": np.linspace(0.9, 1.1, few)}
    started = time.perf_counter()
    _loop(hard, hard_design.control, values, few)
    per_sample = (time.perf_counter() - started) / few
    print(f"  hard-spring, one problem and one integration per sample: {1e3 * per_sample:.1f} "
          f"ms a sample, 10⁵ would take {per_sample * samples:.0f} s ({_load()})", flush=True)
    timings["hard-spring"] = seconds
    return timings


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", nargs="?", default="studies-benchmark")
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--only", default="grid,dask,hub,montecarlo")
    args = parser.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    parts = {"grid": grid, "dask": dask_part, "hub": hub, "montecarlo": montecarlo}
    results = {}
    for name in args.only.split(","):
        results[name] = parts[name](out, args.quick)
    if "grid" in results and "dask" in results:
        g, d = results["grid"], results["dask"]
        per_point = g["compute"] / g["points"]
        per_task = g["points_per_task"]
        # each of W workers spends per_task × per_point solving and the round trip on each
        # task; the scheduler handles tasks one at a time at ~1 ms each (Dask's figure)
        for overhead, label in ((d["dask_empty"], "measured empty-task round trip"),
                                (1e-3, "Dask's documented ~1 ms a task")):
            task_seconds = per_task * per_point + overhead
            workers_rate = 64 * per_task / task_seconds
            scheduler_rate = per_task / 1e-3
            print(f"64 workers ({label}, {per_task:.0f} points a task): "
                  f"{min(workers_rate, scheduler_rate):.0f} points/s "
                  f"(workers {workers_rate:.0f}, scheduler bound {scheduler_rate:.0f})")


if __name__ == "__main__":
    main()
