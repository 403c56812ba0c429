"""Design studies: sweeps (serial, local processes, Dask), resume, Monte Carlo, sensitivities."""

import csv
import json
import math
import os
import signal
import sys
import threading
import time

import numpy as np
import pytest
from scipy.linalg import expm

import bangbang
from bangbang.analysis import study as study_module
from bangbang.analysis.montecarlo import expm_batched
from bangbang.analysis.parameters import draw_samples, split_parameters
from bangbang.cli import main

MODEL = "two-mass-spring"
GRID = ["k=0.8:1.2:0.2", "m2=0.9:1.1:0.1"]
COLUMNS = ["k", "m2", "status", "final_time", "switch_1", "switch_2", "switch_3", "scope",
           "sign_margin", "min_switch_slope", "iterations", "seconds", "message"]


def _same(a, b):
    """Two study tables equal in everything but the wall times."""
    columns = [c for c in a.columns if c != "seconds"]
    return list(a.columns) == list(b.columns) and a[columns].equals(b[columns])


@pytest.fixture(scope="module")
def serial():
    return bangbang.study.sweep(MODEL, GRID)


def test_grid_order_columns_and_values_match_independent_solves(serial):
    assert list(serial.columns) == COLUMNS
    # the last parameter varies fastest; HI is inclusive
    assert serial["k"].tolist() == pytest.approx([0.8] * 3 + [1.0] * 3 + [1.2] * 3)
    assert serial["m2"].tolist() == pytest.approx([0.9, 1.0, 1.1] * 3)
    assert set(serial["status"]) == {"certified"} and set(serial["scope"]) == {"global"}
    model = bangbang.models.get(MODEL)
    for _, row in serial.iloc[[0, 4, 8]].iterrows():
        alone = bangbang.solve(model.problem({"k": row["k"], "m2": row["m2"]}))
        assert row["final_time"] == pytest.approx(alone.final_time, rel=1e-10)
        assert [row[f"switch_{i}"] for i in (1, 2, 3)] == pytest.approx(
            alone.switch_times.tolist(), rel=1e-9)
    assert serial.attrs["points"] == serial.attrs["certified"] == 9


def test_benchmark_point_is_the_known_solution():
    table = bangbang.study.sweep(MODEL, {"k": [1.0]})
    assert table["final_time"][0] == pytest.approx(4.2178665, abs=1e-7)


def test_a_failing_point_is_recorded_and_the_study_goes_on(monkeypatch):
    real = study_module.solve

    def flaky(problem, *args, **kwargs):
        if problem.parameters["k"] == 1.0:
            raise RuntimeError("synthetic failure at k = 1")
        return real(problem, *args, **kwargs)

    monkeypatch.setattr(study_module, "solve", flaky)
    table = bangbang.study.sweep(MODEL, {"k": "0.8:1.2:0.1"})
    assert table["status"].tolist() == ["certified", "certified", "error", "certified",
                                        "certified"]
    assert "synthetic failure at k = 1" in table["message"][2]
    assert math.isnan(table["final_time"][2]) and table.attrs["certified"] == 4


def test_cli_exit_1_when_a_point_is_not_certified(monkeypatch, tmp_path, capsys):
    real = study_module.solve

    def flaky(problem, *args, **kwargs):
        if problem.parameters["k"] == 1.0:
            raise RuntimeError("synthetic")
        return real(problem, *args, **kwargs)

    monkeypatch.setattr(study_module, "solve", flaky)
    code = main(["sweep", MODEL, "--param", "k=0.9:1.1:0.1", "--out", str(tmp_path / "r.csv")])
    out = capsys.readouterr().out
    assert code == 1 and "2 certified" in out and "1 error" in out


def test_cli_sweep_writes_the_table(tmp_path, capsys, serial):
    out = tmp_path / "r.csv"
    code = main(["sweep", MODEL, "--param", GRID[0], "--param", GRID[1], "--out", str(out)])
    text = capsys.readouterr().out
    assert code == 0 and "9 points over k, m2, 9 certified" in text
    import pandas as pd

    assert _same(pd.read_csv(out, keep_default_na=False, na_values=[""]), serial)
    # the same command again resumes: nothing left to do
    assert main(["sweep", MODEL, "--param", GRID[0], "--param", GRID[1], "--out",
                 str(out)]) == 0
    assert "resumed: 9 points" in capsys.readouterr().out


def test_resume_skips_finished_lines_and_recomputes_a_torn_one(tmp_path):
    out = tmp_path / "r.csv"
    grid = {"k": "0.5:1.5:0.25", "m2": "0.5:1.5:0.05"}  # 5 lines of 21 points: 2 tasks
    full = bangbang.study.sweep(MODEL, grid, out=out)
    assert full.attrs["tasks"] == 2
    lines = out.read_text().splitlines(keepends=True)
    # the first task (63 rows), 6 rows of the next and a line torn in mid-write
    out.write_text("".join(lines[:70]) + lines[70][:3])
    calls = []
    again = bangbang.study.sweep(MODEL, grid, out=out,
                                 progress=lambda done, total: calls.append((done, total)))
    assert again.attrs["resumed"] == 63 and calls == [(105, 105)]
    assert _same(again, full)
    rows = list(csv.reader(out.open()))
    assert len(rows) == 1 + 105  # the torn task's rows are not duplicated


def test_resume_refuses_a_file_of_another_study(tmp_path):
    out = tmp_path / "r.csv"
    bangbang.study.sweep(MODEL, {"k": "0.9:1.1:0.1"}, out=out)
    assert (tmp_path / "r.csv.study.json").exists()
    with pytest.raises(bangbang.InputError, match="another study"):
        bangbang.study.sweep(MODEL, {"m2": "0.9:1.1:0.1"}, out=out)
    with pytest.raises(bangbang.InputError, match="different fixed"):
        bangbang.study.sweep(MODEL, {"k": "0.9:1.1:0.1", "c": 0.1}, out=out)
    with pytest.raises(bangbang.InputError, match="not in this study"):
        bangbang.study.sweep(MODEL, {"k": "1.0:1.2:0.1"}, out=out)
    samples = tmp_path / "s.csv"
    bangbang.study.sweep(MODEL, {"k": "normal(1,0.1)"}, samples=3, seed=1, out=samples)
    with pytest.raises(bangbang.InputError, match="different seed"):
        bangbang.study.sweep(MODEL, {"k": "normal(1,0.1)"}, samples=3, seed=2, out=samples)
    assert len(out.read_text().splitlines()) == 4  # nothing was lost


@pytest.mark.slow
def test_parquet_output_round_trips(tmp_path, serial):
    pq = pytest.importorskip("pyarrow.parquet")
    out = tmp_path / "r.parquet"
    bangbang.study.sweep(MODEL, GRID, out=out)
    back = pq.read_table(out).to_pandas()
    assert _same(back, serial)
    again = bangbang.study.sweep(MODEL, GRID, out=out)
    assert again.attrs["resumed"] == 9


def test_random_designs_are_truncated_to_the_domain_and_say_so():
    model = bangbang.models.get(MODEL)
    ranges, randoms, fixed = split_parameters(["k=normal(0.3,0.5)", "c=0.01"])
    assert not ranges and fixed == {"c": 0.01}
    points, redrawn = draw_samples(model, randoms, fixed, 2000, seed=3)
    # P(k <= 0) = Φ(-0.6) = 0.274: about 550 of 2000 draws redrawn (and their redraws)
    assert (points > 0).all() and 600 < redrawn < 1000
    table = bangbang.study.sweep(MODEL, {"k": "normal(1,0.6)"}, samples=12, seed=3)
    assert list(table.columns[:2]) == ["sample", "k"] and table["sample"].tolist() == list(
        range(12))
    assert table.attrs["redrawn"] > 0 and (table["k"] > 0).all()
    same = bangbang.study.sweep(MODEL, {"k": "normal(1,0.6)"}, samples=12, seed=3)
    assert _same(table, same)


def test_plain_table_without_pandas(monkeypatch, tmp_path):
    monkeypatch.setitem(sys.modules, "pandas", None)
    table = bangbang.study.sweep(MODEL, {"k": "0.9:1.1:0.1"})
    assert isinstance(table, bangbang.study.StudyTable) and len(table) == 3
    text = table.to_csv(tmp_path / "t.csv")
    assert text.splitlines()[0].startswith("k,status,final_time,switch_1")
    assert table.column("status") == ["certified"] * 3


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"grid": {"q": "0:1:0.5"}}, "unknown parameter `q`"),
    ({"grid": {"k": "-1:1:0.5"}}, "range of `k` reaches -1"),
    ({"grid": "k=1:0:0.1"}, "LO <= HI"),
    ({"grid": {"k": "normal(1,0.1)"}}, "need `samples`"),
    ({"grid": {"k": "0.5:1:0.5"}, "samples": 10}, "not ranges"),
    ({"grid": {"k": "normal(1,0)"}, "samples": 10}, "SD > 0"),
    ({"grid": {"k": "0.5:1:0.5"}, "workers": 0}, "`workers`"),
    ({"grid": {"k": "0.5:1:0.5"}, "out": "r.txt"}, ".csv or .parquet"),
    ({"grid": {"k": "0.5:1:0.5"}, "modes": 2}, "`modes` applies to hub-appendages"),
    ({"grid": {"k": "0.5:1:0.5"}, "robust": "d"}, "nothing to be robust to"),
    ({"grid": {"k": "0.5:1:0.5"}, "robust": "zz"}, "unknown parameter `zz`"),
    ({"grid": {}}, "at least one swept parameter"),
])
def test_bad_input(kwargs, match):
    with pytest.raises(bangbang.InputError, match=match):
        bangbang.study.sweep(MODEL, **kwargs)


def test_cli_bad_input_is_exit_2(capsys, tmp_path):
    assert main(["sweep", MODEL, "--param", "k=normal(1,-1)", "--samples", "5", "--out",
                 str(tmp_path / "r.csv")]) == 2
    err = capsys.readouterr().err
    assert "`--param k=normal(1,-1)`" in err and "Traceback" not in err
    assert main(["sweep", "no-such-model", "--param", "k=1:2:1", "--out",
                 str(tmp_path / "r.csv")]) == 2


@pytest.mark.slow
def test_plots_one_and_two_parameters(tmp_path, serial, capsys):
    table = bangbang.study.sweep(MODEL, {"k": "0.6:1.4:0.2"})
    bangbang.study.plot_study(table, tmp_path / "p.png")
    assert (tmp_path / "p.png").read_bytes()[:4] == b"\x89PNG"
    assert main(["sweep", MODEL, "--param", GRID[0], "--param", GRID[1], "--out",
                 str(tmp_path / "r.csv"), "--plot", str(tmp_path / "h.png")]) == 0
    assert (tmp_path / "h.png").read_bytes()[:4] == b"\x89PNG"


# -- Monte Carlo --------------------------------------------------------------------------------

def test_batched_exponential_matches_scipy():
    rng = np.random.default_rng(0)
    Z = rng.normal(size=(64, 5, 5)) * np.repeat([0.01, 1.0, 5.0, 40.0], 16)[:, None, None]
    E = expm_batched(Z)
    for k in range(0, 64, 7):
        reference = expm(Z[k])
        assert np.abs(E[k] - reference).max() <= 1e-11 * np.abs(reference).max()


@pytest.fixture(scope="module")
def nominal():
    return bangbang.solve(bangbang.models.two_mass_spring())


def test_montecarlo_energy_matches_the_residual_analysis(nominal):
    model = bangbang.models.get(MODEL)
    result = bangbang.study.montecarlo(MODEL, nominal, {"k": "normal(1,0.2)"}, 50, seed=7)
    _, randoms, _ = split_parameters({"k": "normal(1,0.2)"})
    points, _ = draw_samples(model, randoms, {}, 50, seed=7)
    rows = bangbang.residual_vibration(model, nominal.control, "k", points[:, 0])
    energies = np.array([r.energy for r in rows])
    assert result.designs[0].energy == pytest.approx(energies, rel=1e-8, abs=1e-14)
    stats = result.designs[0]
    assert stats.percentiles["energy"][50.0] == pytest.approx(np.median(energies), rel=1e-8)


def test_montecarlo_exceedance_interval_is_clopper_pearson(nominal):
    from scipy.stats import beta

    result = bangbang.study.montecarlo(MODEL, nominal, ["k=uniform(0.8,1.2)"], 4000, limit=1e-3)
    exceed = result.designs[0].exceed
    k, n = exceed["count"], 4000
    assert 0 < k < n and exceed["probability"] == k / n
    low, high = beta.ppf(0.025, k, n - k + 1), beta.ppf(0.975, k + 1, n - k)
    assert exceed["interval"] == pytest.approx([low, high], rel=1e-9)


def test_montecarlo_robust_design_beats_nominal(nominal):
    robust = bangbang.solve(bangbang.robustify(bangbang.models.two_mass_spring(), ["k"]))
    result = bangbang.study.montecarlo(MODEL, [nominal, robust], {"k": "normal(1,0.1)"}, 2000)
    nom, rob = result.designs
    assert rob.percentiles["energy"][90.0] < 0.1 * nom.percentiles["energy"][90.0]


@pytest.mark.slow
def test_montecarlo_hub_matches_its_evaluation():
    hub = bangbang.models.get("hub-appendages")
    design = bangbang.solve(hub.problem({}, modes=1))
    result = bangbang.study.montecarlo("hub-appendages", design, {"EI": "uniform(80,120)"}, 5,
                                       seed=2)
    _, randoms, _ = split_parameters({"EI": "uniform(80,120)"})
    points, _ = draw_samples(hub, randoms, {}, 5, seed=2)
    for s, EI in enumerate(points[:, 0]):
        evaluation = hub.evaluate(design.control, hub.values({"EI": float(EI)}))
        assert result.designs[0].energy[s] == pytest.approx(evaluation["residual_energy"],
                                                            rel=1e-8)
        assert result.designs[0].displacement[s] == pytest.approx(
            abs(evaluation["attitude_error_deg"]), rel=1e-8)


def test_cli_montecarlo_json(tmp_path, capsys):
    design = tmp_path / "d.json"
    assert main(["solve", MODEL, "--json", str(design)]) == 0
    capsys.readouterr()
    code = main(["montecarlo", MODEL, "--control", str(design), "--param", "k=normal(1,0.1)",
                 "--samples", "1000", "--limit", "1e-3", "--json", "-"])
    data = json.loads(capsys.readouterr().out)
    assert code == 0 and data["samples"] == 1000
    assert data["designs"][0]["exceed"]["method"] == "Clopper-Pearson"
    assert main(["montecarlo", MODEL, "--control", str(design), "--param", "k=1:2:0.5"]) == 2


# -- parallel execution (slow: worker start-up) ----------------------------------------------------

BIG = {"k": "0.5:1.5:0.05", "m2": "0.5:1.5:0.05"}  # 21 lines grouped in 7 tasks of 63 points


@pytest.fixture(scope="module")
def big():
    return bangbang.study.sweep(MODEL, BIG)


@pytest.mark.slow
def test_local_workers_give_the_serial_result(big, tmp_path):
    table = bangbang.study.sweep(MODEL, BIG, workers=2, out=tmp_path / "r.csv")
    assert table.attrs["tasks"] == 7 and table.attrs["workers"] == 2
    assert _same(table, big)
    import pandas as pd

    on_disk = pd.read_csv(tmp_path / "r.csv", keep_default_na=False, na_values=[""])
    assert _same(on_disk, big)  # rewritten in grid order once complete


@pytest.fixture(scope="module")
def cluster():
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  host="127.0.0.1", dashboard_address="127.0.0.1:0") as local, \
            distributed.Client(local) as client:
        yield client


@pytest.mark.slow
def test_dask_cluster_gives_the_serial_result(big, cluster):
    table = bangbang.study.sweep(MODEL, BIG, scheduler=cluster)
    assert _same(table, big) and table.attrs["workers"] == "dask"
    # the workers run with one BLAS thread
    assert set(cluster.run(lambda: os.environ.get("OPENBLAS_NUM_THREADS")).values()) == {"1"}


@pytest.mark.slow
def test_dask_study_survives_a_killed_worker(big, cluster, tmp_path):
    grid, reference = BIG, big
    out = tmp_path / "r.csv"
    done, result = [], {}

    def run():
        result["table"] = bangbang.study.sweep(
            MODEL, grid, scheduler=cluster, out=out,
            progress=lambda count, total: done.append(count))

    thread = threading.Thread(target=run)
    thread.start()
    deadline = time.monotonic() + 60
    while not done and time.monotonic() < deadline:
        time.sleep(0.01)
    pids = cluster.run(os.getpid)
    os.kill(next(iter(pids.values())), signal.SIGKILL)
    killed_at = len(done)
    thread.join(120)
    assert killed_at < 7, "the study finished before the worker was killed"
    assert _same(result["table"], reference)


# -- sensitivities --------------------------------------------------------------------------------

def _resolved_derivative(build, name, value, h=1e-4):
    plus, minus = bangbang.solve(build({name: value + h})), bangbang.solve(build({name: value - h}))
    assert plus.success and minus.success
    return ((plus.final_time - minus.final_time) / (2 * h),
            (plus.switch_times - minus.switch_times) / (2 * h))


@pytest.mark.parametrize("robust", [False, pytest.param(True, marks=pytest.mark.slow)],
                         ids=["nominal", "robust-to-k"])
def test_sensitivity_matches_finite_differences_of_resolves(robust):
    model = bangbang.models.get(MODEL)

    def build(values):
        problem = model.problem({"k": 1.1, "m2": 0.9, **values})
        return bangbang.robustify(problem, ["k"]) if robust else problem

    result = bangbang.study.sensitivity(build({}), ["m2", "d"] if robust else ["k", "m2", "d"])
    for name in result.parameters:
        dtf, dt = _resolved_derivative(build, name, {"k": 1.1, "m2": 0.9, "d": 1.0}[name])
        # central differences of re-solves: O(h²) = 1e-8 against the Newton system's
        assert result.final_time[name] == pytest.approx(dtf, rel=1e-6, abs=1e-8)
        assert result.switch_times[name] == pytest.approx(dt, rel=1e-6, abs=1e-8)
    assert result.matrix.shape == (len(result.solution.switch_times) + 1,
                                   len(result.parameters))


@pytest.mark.slow
def test_sensitivity_of_the_nonlinear_hard_spring():
    model = bangbang.models.get("hard-spring")
    result = bangbang.study.sensitivity("hard-spring", "k2")
    dtf, dt = _resolved_derivative(lambda v: model.problem(v), "k2", 1.0)
    assert result.final_time["k2"] == pytest.approx(dtf, rel=1e-6)
    assert result.switch_times["k2"] == pytest.approx(dt, rel=1e-5, abs=1e-7)


def test_sensitivity_bad_input():
    with pytest.raises(bangbang.InputError, match="unknown parameter `q`"):
        bangbang.study.sensitivity(MODEL, ["q"])
    with pytest.raises(bangbang.InputError, match="at least one"):
        bangbang.study.sensitivity(MODEL, [])


@pytest.mark.slow
def test_ctrl_c_leaves_a_valid_partial_file(tmp_path):
    import subprocess

    out = tmp_path / "r.csv"
    command = [sys.executable, "-m", "bangbang", "sweep", MODEL, "--param", "k=0.5:1.5:0.01",
               "--param", "m2=0.5:1.5:0.02", "--out", str(out)]  # 101 lines of 51 points
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                               text=True, env=env,
                               preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and (
            not out.exists() or len(out.read_text().splitlines()) < 1 + 2 * 51):
        time.sleep(0.05)
    process.send_signal(signal.SIGINT)
    _, err = process.communicate(timeout=60)
    assert process.returncode == 1 and "run the same command again to resume" in err
    assert "Traceback" not in err
    rows = list(csv.DictReader(out.open()))
    assert 2 * 51 <= len(rows) < 101 * 51 and len(rows) % 51 == 0  # whole lines only
    assert {r["status"] for r in rows} == {"certified"}


@pytest.mark.slow
def test_montecarlo_nonlinear_batch_matches_one_integration_per_sample():
    from bangbang.analysis import montecarlo as mc

    model = bangbang.models.get("hard-spring")
    design = bangbang.solve(model.problem({}))
    _, randoms, _ = split_parameters({"k2": "normal(1,0.3)", "k1": "uniform(0.8,1.2)"})
    points, _ = draw_samples(model, randoms, {}, 12, seed=5)
    values = {**model.values({}), "k2": points[:, 0], "k1": points[:, 1]}
    reference = mc._loop(model, design.control, values, 12)
    batched = mc._nonlinear(model, design.control, values, 12, chunk=5)  # chunks of 5, 5, 2
    assert batched[0] == pytest.approx(reference[0], rel=1e-8)
    assert batched[1] == pytest.approx(reference[1], rel=1e-8)
    result = bangbang.study.montecarlo("hard-spring", design, {"k2": "normal(1,0.3)",
                                                              "k1": "uniform(0.8,1.2)"}, 12,
                                       seed=5)
    assert result.method == "stacked DOP853 integration"
    assert result.designs[0].energy == pytest.approx(reference[0], rel=1e-8)


def test_cli_montecarlo_refuses_another_models_design(tmp_path, capsys):
    design = tmp_path / "d.json"
    assert main(["solve", MODEL, "--json", str(design)]) == 0
    assert main(["montecarlo", "hard-spring", "--control", str(design), "--param",
                 "k2=normal(1,0.1)", "--samples", "10"]) == 2
    assert "designed for model `two-mass-spring`, not `hard-spring`" in capsys.readouterr().err


@pytest.mark.slow
def test_cli_sweep_on_a_scheduler_address(big, cluster, tmp_path, capsys):
    out = tmp_path / "r.csv"
    code = main(["sweep", MODEL, "--param", "k=0.5:1.5:0.05", "--param", "m2=0.5:1.5:0.05",
                 "--out", str(out), "--scheduler", cluster.scheduler.address])
    assert code == 0 and "on Dask" in capsys.readouterr().out
    import pandas as pd

    assert _same(pd.read_csv(out, keep_default_na=False, na_values=[""]), big)


@pytest.mark.slow
def test_local_study_survives_a_killed_worker(big, tmp_path):
    psutil = pytest.importorskip("psutil")
    done, result = [], {}

    def run():
        result["table"] = bangbang.study.sweep(
            MODEL, BIG, workers=2, out=tmp_path / "r.csv",
            progress=lambda count, total: done.append(count))

    before = {p.pid for p in psutil.Process().children()}  # a LocalCluster's, say
    thread = threading.Thread(target=run)
    thread.start()
    deadline = time.monotonic() + 60
    while not done and time.monotonic() < deadline:
        time.sleep(0.01)
    workers = [p for p in psutil.Process().children()
               if p.pid not in before and "spawn_main" in " ".join(p.cmdline())]
    assert len(workers) == 2
    workers[0].kill()
    killed_at = len(done)
    thread.join(120)
    assert killed_at < 7, "the study finished before the worker was killed"
    assert _same(result["table"], big)


@pytest.mark.slow
def test_local_workers_take_a_model_object_from_a_file():
    from pathlib import Path

    example = Path(__file__).parents[1] / "examples" / "two_masses.toml"
    model = bangbang.load_problem_file(example).model
    grid = {"k": "0.8:1.2:0.1", "m2": "0.9:1.1:0.01"}  # 5 lines of 21 points: 2 tasks
    parallel = bangbang.study.sweep(model, grid, robust="k", workers=2)
    serial = bangbang.study.sweep(str(example), grid, robust="k")
    assert parallel.attrs["tasks"] == 2 and _same(parallel, serial)


def test_tasks_do_not_depend_on_the_workers():
    line = study_module._grid_tasks({"k": np.linspace(0.5, 1.5, 150)})
    assert [len(t.points) for t in line] == [50, 50, 50]
    grid = study_module._grid_tasks({"k": np.arange(5.0), "m2": np.arange(21.0)})
    assert [len(t.points) for t in grid] == [63, 42] and grid[0].starts == (0, 21, 42)


def test_secant_predictor_along_a_line_matches_cold_solves():
    """Along a line each point is warm-started from the secant of the two before it: the
    designs equal independent cold solves, in fewer Newton iterations than from the last
    design alone."""
    table = bangbang.study.sweep(MODEL, {"k": "0.5:1.5:0.05"})
    model = bangbang.models.get(MODEL)
    assert set(table["status"]) == {"certified"}
    for _, row in table.iloc[[2, 10, 20]].iterrows():
        alone = bangbang.solve(model.problem({"k": row["k"]}))
        assert row["final_time"] == pytest.approx(alone.final_time, rel=1e-12)
        assert [row[f"switch_{i}"] for i in (1, 2, 3)] == pytest.approx(
            alone.switch_times.tolist(), rel=1e-11)
    previous = bangbang.solve(model.problem({"k": 0.55}))
    from_last = bangbang.solve(model.problem({"k": 0.6}), previous.control)
    # measured: 2 iterations a point from the secant against 3 from the last design
    assert table["iterations"][2:].mean() < from_last.iterations


def test_secant_predictor_declines_a_structure_change():
    before = (np.array([0.0]), bangbang.solve(bangbang.models.get(MODEL).problem()))
    other = bangbang.TimeOptimalProblem([[0, 1], [0, 0]], [0, 1], [0, 0], [1, 0])
    last = (np.array([1.0]), bangbang.solve(other))
    assert study_module._predicted(np.array([2.0]), before, last) is None
