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
    assert 'pip install ".[test,mujoco,sweep]" && python -m pytest' in text
    assert '".[test,mujoco,sweep]"' in ci and "-m pytest" in ci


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


def test_readme_counts_the_examples_that_use_each_objective():
    import tiso

    energy = [
        n
        for n in tiso.EXAMPLE_NAMES
        if tiso.load_example(n).options.get("objective", "energy") == "energy"
    ]
    assert energy == ["spine2d-bending"]
    words = {1: "one", 2: "two", 7: "seven", 8: "eight", 9: "nine"}
    others = len(tiso.EXAMPLE_NAMES) - len(energy)
    text = " ".join(README.read_text().split())
    assert f"as {words[others]} of the nine examples do" in text
    assert "all nine examples" not in text


def test_docs_say_what_a_retraction_is_at_the_calibration_pose():
    # at the calibration pose a tensioned cable's retraction is its stretch
    # F/kappa, not zero: the docs must not promise zero there
    import tiso

    docs = README.parent / "docs" / "robot-files.md"
    texts = {
        "robot-files.md": " ".join(docs.read_text().split()),
        "schema": tiso.robot_schema()["$defs"]["motion"]["properties"]["calibration"][
            "description"
        ],
    }
    for where, text in texts.items():
        assert "retractions are zero" not in text, where
        assert "F/κ" in text, where
