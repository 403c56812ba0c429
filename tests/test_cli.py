"""The command line: exit codes, output, files, and one-line errors for bad input."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from bangbang.cli import main

EXAMPLE = Path(__file__).parents[1] / "examples" / "two_masses.toml"


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_solve_benchmark_summary(capsys):
    code, out, err = run(capsys, "solve", "two-mass-spring")
    assert code == 0 and not err
    assert "1.0026784, 2.1089333, 3.2151881" in out and "4.2178665" in out
    assert "λ(0)" in out and "passed (global)" in out


def test_json_to_stdout_follows_the_schema(capsys):
    code, out, _ = run(capsys, "solve", "two-mass-spring", "--json", "-")
    data = json.loads(out)  # stdout holds the JSON and nothing else
    assert code == 0
    for key in ("model", "parameters", "robust", "levels", "switch_times", "final_time",
                "converged", "iterations", "residual_norm", "certificate"):
        assert key in data
    assert data["model"] == "two-mass-spring"
    assert data["parameters"] == {"m1": 1.0, "m2": 1.0, "k": 1.0, "c": 0.0, "d": 1.0,
                                  "umax": 1.0}
    assert data["robust"] == {"parameters": [], "order": 0}
    assert np.round(data["switch_times"], 4).tolist() == [1.0027, 2.1089, 3.2152]
    assert data["residual_norm"] <= 1e-10
    assert data["certificate"]["passed"] is True and data["certificate"]["scope"] == "global"


def test_json_and_plot_files(capsys, tmp_path):
    code, _, _ = run(capsys, "solve", "two-mass-spring", "--param", "k=1.2",
                     "--param=m2=0.8", "--json", str(tmp_path / "s.json"),
                     "--plot", str(tmp_path / "s.png"))
    assert code == 0
    data = json.loads((tmp_path / "s.json").read_text())
    assert data["parameters"]["k"] == 1.2 and data["parameters"]["m2"] == 0.8
    assert (tmp_path / "s.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_later_param_wins(capsys):
    code, out, _ = run(capsys, "solve", "two-mass-spring", "--param", "d=5", "--param", "d=2",
                       "--json", "-")
    assert code == 0 and json.loads(out)["parameters"]["d"] == 2.0


def test_fd_jacobian_and_step(capsys):
    code, out, _ = run(capsys, "solve", "two-mass-spring", "--jacobian", "fd", "--step", "0.5",
                       "--json", "-")
    data = json.loads(out)
    assert code == 0 and data["jacobian"] == "fd" and data["settings"]["step"] == 0.5


def test_problem_file_gives_the_builtin_answer(capsys):
    _, out_file, _ = run(capsys, "solve", str(EXAMPLE), "--json", "-")
    _, out_model, _ = run(capsys, "solve", "two-mass-spring", "--json", "-")
    a, b = json.loads(out_file), json.loads(out_model)
    assert a["model"] == "two masses" and a["init"]["method"] == "user"
    np.testing.assert_allclose(a["switch_times"], b["switch_times"], atol=1e-12)


def test_wrong_structure_exits_1_with_a_reason(capsys):
    code, out, _err = run(capsys, "solve", "two-mass-spring", "--levels=-1,1,-1,1")
    assert code == 1
    assert "FAILED" in out and ("structure" in out or "certified" in out)


def test_not_converged_exits_1(capsys):
    code, out, _ = run(capsys, "solve", "two-mass-spring", "--max-iter", "1", "--json", "-")
    data = json.loads(out)
    assert code == 1 and data["success"] is False and data["converged"] is False


def _write(tmp_path, text, name="p.toml"):
    path = tmp_path / name
    path.write_text(text)
    return str(path)


GOOD = EXAMPLE.read_text()

BAD_INPUT = [
    (["solve", "three-mass"], "unknown model `three-mass`"),
    (["solve", "two-mass-spring", "--param", "q=1"], "unknown parameter `q`"),
    (["solve", "two-mass-spring", "--param", "k"], "NAME=VALUE"),
    (["solve", "two-mass-spring", "--param", "k=abc"], "not a number"),
    (["solve", "two-mass-spring", "--param", "=1"], "NAME=VALUE"),
    (["solve", "two-mass-spring", "--param", "k=0"], "`k` must be positive"),
    (["solve", "two-mass-spring", "--param", "d=0"], "equals `x0`"),
    (["solve", "two-mass-spring", "--param", "k=nan"], "must be finite"),
    (["solve", "two-mass-spring", "--jacobian", "magic"], "invalid choice"),
    (["solve", "two-mass-spring", "--step", "2"], "`--step`"),
    (["solve", "two-mass-spring", "--tol", "-1"], "--tol"),
    (["solve", "two-mass-spring", "--levels=1,x"], "comma-separated numbers"),
    (["solve", "missing.toml"], "not found"),
    (["solve", "two-mass-spring", "--json", "/no/such/dir/s.json"], "does not exist"),
    (["solve", "two-mass-spring", "--plot", "/no/such/dir/s.png"], "does not exist"),
    (["solve", "two-mass-spring", "--json", "/"], "is a folder"),
    (["solve", "two-mass-spring", "--plot", "s.xyz"], "unknown figure format `.xyz`"),
    (["solve", "two-mass-spring", "--plot", "s.json"], "unknown figure format `.json`"),
    (["solve", "two-mass-spring", "--json", "s.png", "--plot", "s.png"], "the same file"),
    (["solve", "two-mass-spring", "--json", "s.png", "--plot", "./s.png"], "the same file"),
    (["solve", "hub-appendages", "--json", "h.png", "--plot", "h.png"], "the same file"),
    (["designs", "hub-appendages", "--plot", "f9.doc"], "unknown figure format"),
    (["modes", "hub-appendages", "--json", "/no/such/dir/m.json"], "does not exist"),
    (["solve"], "required"),
    (["frobnicate"], "invalid choice"),
]


@pytest.mark.parametrize(("argv", "match"), BAD_INPUT, ids=[" ".join(a) for a, _ in BAD_INPUT])
def test_bad_input_is_one_line_and_exit_2(capsys, argv, match):
    code, _out, err = run(capsys, *argv)
    assert code == 2
    assert err.count("\n") == 1 and err.startswith("bangbang: error:") and match in err
    assert "Traceback" not in err


BAD_FILES = [
    ("name = [unclosed", "malformed TOML"),
    (GOOD.replace('"-k/m1"', '"-k/mass"'), "unknown name `mass`"),
    (GOOD.replace('"-k/m1"', "\"__import__('os').system('x')\""), "only the functions"),
    (GOOD.replace('"-k/m1"', '"k.real"'), "attribute access"),
    (GOOD.replace("[boundary]", "[boundry]"), "unknown key(s) boundry"),
    (GOOD.replace("max = 1.0", "max = 1.0\nmn = -1"), "unknown key(s) mn"),
    (GOOD.replace('B = [0, 0, "1/m1", 0]', "B = [0, 0, 1]"), "`B` must have 4 entries"),
    (GOOD.replace("x0 = [0, 0, 0, 0]", "x0 = [0, 0]"), "`x0` must have 4 entries"),
    (GOOD.replace("max = 1.0", "max = 1.0\nmin = 2.0"), "`umin` must be smaller"),
    (GOOD.replace("m1 = 1.0", 'm1 = "heavy"'), "must be a number"),
    (GOOD.replace("levels = [1, -1, 1, -1]", 'levels = ["up"]'), "guess.levels"),
]


@pytest.mark.parametrize(("text", "match"), BAD_FILES, ids=[m for _, m in BAD_FILES])
def test_bad_problem_files(capsys, tmp_path, text, match):
    code, _, err = run(capsys, "solve", _write(tmp_path, text), "--json",
                       str(tmp_path / "out.json"))
    assert code == 2 and match in err and err.count("\n") == 1
    assert not (tmp_path / "out.json").exists()  # nothing written half-way


def test_injection_in_a_file_executes_nothing(capsys, tmp_path):
    marker = tmp_path / "pwned"
    text = GOOD.replace('"-k/m1"', f"\"__import__('pathlib').Path('{marker}').touch()\"")
    code, _, _ = run(capsys, "solve", _write(tmp_path, text))
    assert code == 2 and not marker.exists()


def test_console_script_end_to_end():
    """The installed entry point, as a user types it."""
    result = subprocess.run([sys.executable, "-m", "bangbang", "solve", "two-mass-spring",
                             "--json", "-"], capture_output=True, text=True, check=False)
    assert result.returncode == 0, result.stderr
    assert json.loads(result.stdout)["certificate"]["passed"] is True


def test_solve_robust_json(capsys):
    code, out, _ = run(capsys, "solve", "two-mass-spring", "--robust", "k", "--json", "-")
    data = json.loads(out)
    assert code == 0 and data["robust"]["parameters"] == ["k"] and data["robust"]["order"] == 1
    assert np.round(data["switch_times"], 4).tolist() == [0.7124, 1.6563, 2.933, 4.2096, 5.1536]
    assert data["certificate"]["passed"] is True


def test_solve_robust_order_two_summary(capsys):
    code, out, _ = run(capsys, "solve", "two-mass-spring", "--robust", "k", "--robust-order", "2")
    assert code == 0 and "3 → 7 switches" in out


def test_problem_file_robust_table(capsys, tmp_path):
    text = GOOD.replace("[guess]\nlevels = [1, -1, 1, -1]\nswitch_times = [1.0, 2.1, 3.2]\n"
                        "final_time = 4.2\n", "[robust]\nparameters = [\"k\"]\n")
    code, out, _ = run(capsys, "solve", _write(tmp_path, text), "--json", "-")
    data = json.loads(out)
    assert code == 0 and len(data["switch_times"]) == 5


@pytest.mark.parametrize(
    ("argv", "match"),
    [
        (["--robust", "q"], "unknown parameter `q`"),
        (["--robust", "d"], "do not depend on `d`"),
        (["--robust", "k", "--robust-order", "0"], "`order` must be"),
        (["--robust-order", "2"], "needs `--robust P`"),
        (["--robust", ","], "needs parameter names"),
    ],
)
def test_bad_robust_options(capsys, argv, match):
    code, _, err = run(capsys, "solve", "two-mass-spring", *argv)
    assert code == 2 and match in err and err.count("\n") == 1


@pytest.fixture(scope="module")
def designs(tmp_path_factory):
    folder = tmp_path_factory.mktemp("designs")
    main(["solve", "two-mass-spring", "--json", str(folder / "nominal.json")])
    main(["solve", "two-mass-spring", "--robust", "k", "--json", str(folder / "robust.json")])
    return folder


def test_residual_command(capsys, designs, tmp_path):
    capsys.readouterr()
    code, out, _ = run(capsys, "residual", "two-mass-spring",
                       "--control", str(designs / "nominal.json"),
                       "--control", str(designs / "robust.json"),
                       "--param", "k=0.7:1.3:0.05", "--json", "-")
    data = json.loads(out)
    assert code == 0 and data["parameter"] == "k" and len(data["values"]) == 13
    nominal, robust = data["controls"]
    row = {round(r["value"], 6): r for r in nominal["rows"]}[1.2]
    assert row["amplitude"]["x2"] == pytest.approx(0.122, abs=5e-4)
    assert robust["robust"]["parameters"] == ["k"]
    code, out, _ = run(capsys, "residual", "two-mass-spring",
                       "--control", str(designs / "robust.json"), "--param", "k=0.8:1.2:0.1",
                       "--plot", str(tmp_path / "r.png"))
    assert code == 0 and "|x2|" in out and (tmp_path / "r.png").exists()


@pytest.mark.parametrize(
    ("extra", "match"),
    [
        (["--param", "k=1:0.5:0.1"], "LO <= HI"),
        (["--param", "k=0.7:1.3"], "NAME=LO:HI:STEP"),
        (["--param", "q=0.7:1.3:0.1"], "unknown parameter `q`"),
        (["--param", "k=0.7:1.3:0.1", "--param", "m2=0.5:1:0.1"], "one swept parameter"),
        ([], "is required"),
        (["--param", "k=0.7:1.3:0.1", "--plot", "r.txt"], "unknown figure format `.txt`"),
        (["--param", "k=0.7:1.3:0.1", "--json", "r.png", "--plot", "r.png"], "the same file"),
    ],
)
def test_bad_residual_input(capsys, designs, extra, match):
    code, _, err = run(capsys, "residual", "two-mass-spring",
                       "--control", str(designs / "nominal.json"), *extra)
    assert code == 2 and match in err and err.count("\n") == 1


def test_residual_needs_a_solution_file(capsys, tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text('{"levels": [1]}')
    for path, match in ((str(tmp_path / "none.json"), "not found"), (str(bad), "missing")):
        code, _, err = run(capsys, "residual", "two-mass-spring", "--control", path,
                           "--param", "k=0.7:1.3:0.1")
        assert code == 2 and match in err


def test_output_files_get_ordinary_permissions(capsys, tmp_path):
    import os

    run(capsys, "solve", "two-mass-spring", "--json", str(tmp_path / "s.json"))
    umask = os.umask(0)
    os.umask(umask)
    assert (tmp_path / "s.json").stat().st_mode & 0o777 == 0o666 & ~umask


def test_closed_stdout_is_not_a_traceback(tmp_path):
    command = (f"{sys.executable} -m bangbang solve two-mass-spring --plot {tmp_path / 'p.png'}"
               " | head -1")
    result = subprocess.run(["bash", "-c", command], capture_output=True, text=True,
                            check=False)
    assert "Traceback" not in result.stderr and (tmp_path / "p.png").exists()


def test_modes_command(capsys):
    code, out, _ = run(capsys, "modes", "hub-appendages", "--json", "-")
    data = json.loads(out)
    assert code == 0 and len(data["frequencies"]) == 11 and data["frequencies"][0] == 0.0
    assert all(b >= 0 for b in data["participation"])
    code, out, _ = run(capsys, "modes", "hub-appendages")
    assert code == 0 and "Table 5" in out and "ω_i" in out


def test_designs_command_table6(capsys, tmp_path):
    code, out, _ = run(capsys, "designs", "hub-appendages", "--plot", str(tmp_path / "f9.png"))
    assert code == 0 and "N = 2" in out and (tmp_path / "f9.png").exists()


@pytest.mark.slow  # 8 s: nine hub designs; `designs` itself runs in the test above it
def test_designs_command_says_where_a_sequence_stopped(capsys):
    # L = 4: the N = 9 design is not certified (a known limit), so N = 10 is never attempted
    code, out, _ = run(capsys, "designs", "hub-appendages", "--param", "L=4", "--modes", "10")
    assert code == 1 and "N = 9:" in out and "NOT certified" in out
    assert "not certified:" in out and "stopped at N = 9" in out


def test_solve_hub_with_modes(capsys):
    code, out, _ = run(capsys, "solve", "hub-appendages", "--modes", "2", "--json", "-")
    data = json.loads(out)
    assert code == 0 and data["modes"] == 2 and len(data["switch_times"]) == 5
    assert data["switch_rule_2N_plus_1"] is True and data["evaluation"]["residual_energy"] < 1e-3


@pytest.mark.parametrize(
    ("argv", "match"),
    [
        (["solve", "hub-appendages", "--modes", "11"], "`modes` must be in 0 … 10"),
        (["solve", "hub-appendages", "--param", "L=-1"], "`L` must be positive"),
        (["solve", "hub-appendages", "--assumed-modes", "0"], "`assumed_modes` must be"),
        (["solve", "two-mass-spring", "--modes", "2"], "apply to hub-appendages"),
        (["modes", "two-mass-spring"], "needs a flexible model"),
        (["designs", "hub-appendages", "--modes", "0,x"], "comma-separated integers"),
        (["designs", "hub-appendages", "--modes", "12"], "`modes` must be in 0 … 10"),
    ],
)
def test_bad_flexible_input(capsys, argv, match):
    code, _, err = run(capsys, *argv)
    assert code == 2 and match in err and err.count("\n") == 1


def test_plot_formats_are_matplotlib_s(capsys, tmp_path):
    from matplotlib.figure import Figure

    supported = Figure().canvas.get_supported_filetypes()
    assert {"png", "pdf", "svg"} <= set(supported)
    code, _, err = run(capsys, "solve", "two-mass-spring", "--plot", str(tmp_path / "s.svg"))
    assert code == 0 and not err and (tmp_path / "s.svg").read_text().lstrip().startswith("<")


@pytest.mark.skipif(not hasattr(os, "geteuid") or os.geteuid() == 0,
                    reason="root may write into a read-only folder")
def test_unwritable_output_folder_is_refused_before_solving(capsys, tmp_path):
    folder = tmp_path / "locked"
    folder.mkdir()
    folder.chmod(0o500)
    try:
        code, _, err = run(capsys, "solve", "two-mass-spring", "--json", str(folder / "s.json"))
    finally:
        folder.chmod(0o700)
    assert code == 2 and "not writable" in err and err.count("\n") == 1


def test_solve_error_is_one_line_and_exit_1(capsys, monkeypatch):
    import bangbang.cli.commands
    from bangbang.core.errors import SolveError

    def failing(*args, **kwargs):
        raise SolveError("no initial guess could be formed: the LP found no horizon")

    monkeypatch.setattr(bangbang.cli.commands, "solve_problem", failing)
    code, out, err = run(capsys, "solve", "two-mass-spring")
    assert code == 1 and not out
    assert err == "bangbang: error: no initial guess could be formed: the LP found no horizon\n"


@pytest.fixture(scope="module")
def hub_design(tmp_path_factory):
    path = tmp_path_factory.mktemp("hub") / "slew.json"
    assert main(["solve", "hub-appendages", "--modes", "1", "--json", str(path)]) == 0
    return path


def test_residual_of_a_hub_design(capsys, hub_design, tmp_path):
    capsys.readouterr()
    code, out, err = run(capsys, "residual", "hub-appendages", "--control", str(hub_design),
                         "--param", "EI=90:110:10", "--json", "-")
    data = json.loads(out)
    assert code == 0 and not err and data["values"] == [90.0, 100.0, 110.0]
    rows = data["controls"][0]["rows"]
    # the design (rigid + 1 mode, nominal EI) leaves the first mode at rest only at EI = 100
    first = [r["amplitude"]["η1"] for r in rows]
    assert first[1] < 1e-9 < min(first[0], first[2])
    assert all(r["energy"] is not None for r in rows)
    code, out, err = run(capsys, "residual", "hub-appendages", "--control", str(hub_design),
                         "--param", "EI=90:110:10", "--plot", str(tmp_path / "hub.png"))
    assert code == 0 and not err and "|η1|" in out and "energy" in out
    assert (tmp_path / "hub.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_compare_prints_the_table_and_writes_json_and_plot(tmp_path, capsys):
    out, plot = tmp_path / "c.json", tmp_path / "c.png"
    code = main(["compare", "two-mass-spring", "--param", "k=0.8:1.2:0.05", "--json", str(out),
                 "--plot", str(plot)])
    text = capsys.readouterr().out
    assert code == 0 and "time-optimal" in text and "ZVD" in text
    data = json.loads(out.read_text())
    rows = {row["name"]: row for row in data["rows"]}
    assert rows["time-optimal"]["maneuver_time"] < rows["robust-1"]["maneuver_time"]
    assert plot.stat().st_size > 10000


@pytest.mark.parametrize(("argv", "message"), [
    (["compare", "two-mass-spring"], "NAME=LO:HI:STEP` is required"),
    (["compare", "two-mass-spring", "--param", "q=0.8:1.2:0.1"], "unknown parameter `q`"),
    (["compare", "two-mass-spring", "--param", "k=0.8:1.2:0.1", "--limit", "2"], "`--limit`"),
])
def test_compare_bad_input(capsys, argv, message):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1


#: (model, extra solve arguments, swept parameter): every built-in model
RESIDUAL_CASES = [("two-mass-spring", [], "k=0.9:1.1:0.1"), ("hard-spring", [], "k2=0.9:1.1:0.1"),
                  ("hub-appendages", ["--modes", "1"], "EI=90:110:10")]


@pytest.mark.parametrize(("model", "extra", "sweep"), RESIDUAL_CASES,
                         ids=[c[0] for c in RESIDUAL_CASES])
def test_residual_works_on_every_built_in_model(capsys, tmp_path, model, extra, sweep):
    from bangbang import models

    assert {c[0] for c in RESIDUAL_CASES} == set(models.names())
    design = tmp_path / "design.json"
    assert main(["solve", model, *extra, "--json", str(design)]) == 0
    capsys.readouterr()
    code, out, err = run(capsys, "residual", model, "--control", str(design), "--param", sweep,
                         "--plot", str(tmp_path / "r.png"))
    assert code == 0 and not err and "energy" in out
    rows = [line.split() for line in out.splitlines()[3:]]
    assert len(rows) == 3 and all(len(r) >= 3 for r in rows)
    assert (tmp_path / "r.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
