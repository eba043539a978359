"""The README's Python example runs as printed."""

from __future__ import annotations

import re
from pathlib import Path

README = Path(__file__).resolve().parents[1] / "README.md"


def test_readme_python_example_runs(capsys):
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)
    assert blocks, "README has a Python example"
    for code in blocks:
        exec(compile(code, str(README), "exec"), {})
    out = capsys.readouterr().out
    assert "(20, 16)" in out and "optimal" in out


def test_readme_commands_are_the_ci_commands():
    text = README.read_text()
    ci = (README.parent / ".ci" / "run").read_text()
    assert "pip install . && tiso run quadruped-bending --out results" in text
    assert 'pip install ".[test,mujoco]" && python -m pytest' in text
    assert '".[test,mujoco]"' in ci and "-m pytest" in ci


def test_readme_robot_file_is_the_example_and_solves(tmp_path, capsys):
    from tiso.cli import main

    text = README.read_text()
    block = re.findall(r"```toml\n(.*?)```", text, flags=re.S)[0]
    example = README.parent / "examples" / "hanging-bar.toml"
    assert block == example.read_text()
    assert main(["check", str(example)]) == 0
    assert main(["solve", str(example), "--out", str(tmp_path)]) == 0
    assert "solved 5/5 poses" in capsys.readouterr().out


def test_readme_error_example_is_what_tiso_prints(tmp_path, capsys, monkeypatch):
    from tiso.cli import main

    example = (README.parent / "examples" / "hanging-bar.toml").read_text()
    broken = example.replace(
        'to = "bar.l"\nstiffness = 840', 'to = "bar.left"\nstiffness = 840'
    )
    assert broken != example
    (tmp_path / "robot.toml").write_text(broken)
    monkeypatch.chdir(tmp_path)
    assert main(["check", "robot.toml"]) == 1
    err = capsys.readouterr().err.strip()
    assert f"`{err}`" in README.read_text()


def test_readme_figures_exist():
    images = re.findall(r"!\[[^\]]*\]\(([^)]+\.png)\)", README.read_text())
    assert len(images) == 6  # the paper's five figures and the benchmark's plot
    for rel in images:
        assert (README.parent / rel).stat().st_size > 10_000, rel
