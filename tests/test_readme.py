"""The README's promises: its set-up commands are what CI runs, its example output is real."""

import re
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).parents[1]
README = (ROOT / "README.md").read_text()
_ROUNDING = re.compile(r"\d\.\de-(1[2-9]|[2-9]\d)")


def same_output(documented: str, actual: str) -> bool:
    """Equal up to numbers at rounding level (<= 1e-12), which any refactor may change."""
    return _ROUNDING.sub("<rounding>", documented.strip()) == _ROUNDING.sub(
        "<rounding>", actual.strip())


def _commands():
    return re.findall(r"```bash\n(.+?)\n```", README)


def test_two_setup_commands():
    commands = _commands()
    assert len(commands) == 2
    assert "bangbang" in commands[0] and "pytest" in commands[1]


def test_ci_runs_the_readme_test_command():
    ci = (ROOT / ".ci" / "run").read_text().splitlines()
    assert _commands()[1] in ci


def test_readme_example_output_is_current(capsys):
    from bangbang.cli import main

    main(["solve", "two-mass-spring"])
    out = capsys.readouterr().out
    block = re.search(r"\$ bangbang solve two-mass-spring\n(.+?)```", README, re.S).group(1)
    assert same_output(block, out), out


@pytest.mark.skipif(shutil.which("ruff") is None, reason="ruff is in the [test] extra")
def test_ruff_clean():
    result = subprocess.run(["ruff", "check", "src", "tests", "benchmarks"], cwd=ROOT,
                            capture_output=True, text=True, check=False)
    assert result.returncode == 0, result.stdout


def test_method_doc_example_output_is_current(capsys):
    from bangbang.cli import main

    main(["solve", "two-mass-spring"])
    out = capsys.readouterr().out
    doc = (ROOT / "docs" / "method.md").read_text()
    block = re.search(r"\$ bangbang solve two-mass-spring\n(.+?)```", doc, re.S).group(1)
    assert same_output(block, out), out


def test_robust_doc_example_output_is_current(capsys):
    from bangbang.cli import main

    main(["solve", "two-mass-spring", "--robust", "k"])
    out = capsys.readouterr().out
    doc = (ROOT / "docs" / "robust.md").read_text()
    block = re.search(r"\$ bangbang solve two-mass-spring --robust k\n(.+?)```", doc,
                      re.S).group(1)
    assert same_output(block, out), out


def test_nonlinear_doc_example_output_is_current(capsys):
    from bangbang.cli import main

    main(["solve", "hard-spring"])
    out = capsys.readouterr().out
    doc = (ROOT / "docs" / "nonlinear.md").read_text()
    block = re.search(r"\$ bangbang solve hard-spring\n(.+?)```", doc, re.S).group(1)
    assert same_output(block, out), out
