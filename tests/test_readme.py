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


DOCUMENTED = [
    ("README.md", "solve two-mass-spring"),
    ("docs/method.md", "solve two-mass-spring"),
    ("docs/robust.md", "solve two-mass-spring --robust k"),
    ("docs/nonlinear.md", "solve hard-spring"),
    ("docs/nonlinear.md", "conditions hard-spring"),
]


@pytest.mark.parametrize(("doc", "command"), DOCUMENTED, ids=[f"{d}: {c}" for d, c in DOCUMENTED])
def test_documented_output_is_current(capsys, doc, command):
    from bangbang.cli import main

    main(command.split())
    out = capsys.readouterr().out
    text = (ROOT / doc).read_text()
    block = re.search(re.escape(f"$ bangbang {command}") + r"\n(.+?)```", text, re.S).group(1)
    assert same_output(block, out), out


@pytest.mark.skipif(shutil.which("ruff") is None, reason="ruff is in the [test] extra")
def test_ruff_clean():
    result = subprocess.run(["ruff", "check", "src", "tests", "benchmarks"], cwd=ROOT,
                            capture_output=True, text=True, check=False)
    assert result.returncode == 0, result.stdout


def test_readme_python_example():
    import bangbang

    sol = bangbang.solve(bangbang.models.two_mass_spring(k=1.2))
    assert sol.success and f"{sol.final_time:.7f}" in README
    assert all(f"{t:.7f}" in README for t in sol.switch_times)
