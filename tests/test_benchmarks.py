"""The benchmark harness runs on a tiny size and computes its accuracy columns.

Timings are not checked: they are the harness's output, not a test. The
quick run compiles nothing (its numba cache is an empty folder, and stays
so), builds no venv, and gets a cap far above what any of its measurements
takes, so that neither a slow machine nor a cold cache changes what it
writes.
"""

from __future__ import annotations

import importlib.util
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import tiso

ROOT = Path(__file__).resolve().parents[1]
HARNESS = ROOT / "benchmarks" / "run.py"

pytest.importorskip("cvxpy")


def _harness():
    spec = importlib.util.spec_from_file_location("tiso_benchmark_run", HARNESS)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # its dataclasses look themselves up here
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def harness():
    return _harness()


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("bench")
    cache = tmp_path_factory.mktemp("numba-cache")
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache)}
    env.pop("TISO_COMPILED", None)
    # a separate process: the harness limits its own memory and forks workers
    proc = subprocess.run(
        [sys.executable, str(HARNESS), "--quick", "--cap", "600", "--out", str(out)],
        capture_output=True,
        text=True,
        env=env,
        timeout=3600,  # a hang guard, not a speed check
        check=False,
    )
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    return out, proc.stdout, cache


def test_quick_run_writes_its_outputs(quick_run):
    out, _, _ = quick_run
    doc = json.loads((out / "results.json").read_text())
    assert doc["quick"] is True
    assert {"cpu", "cores", "versions", "tiso_commit"} <= set(doc["machine"])
    sections = {r["section"] for r in doc["records"]}
    # firstuse builds a venv: left out of --quick unless --only names it
    assert sections == {"examples", "chains", "trajectories", "infeasible"}
    md = (out / "results.md").read_text()
    assert "## Targets (issue 14, item 6)" in md
    assert "| tiso (numpy route) |" in md and "| tiso (public API) |" in md
    png = (out / "scaling.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n"


def test_quick_run_compiles_nothing_and_says_so(quick_run, harness):
    out, stdout, cache = quick_run
    assert not list(cache.rglob("*.nb[ic]")), "the quick run compiled the kernel"
    assert "compiled route left out of --quick" in stdout
    assert "firstuse left out of --quick" in stdout
    records = json.loads((out / "results.json").read_text())["records"]
    compiled = [
        r
        for r in records
        if r["method"]
        in (
            "tiso (public API)",
            "tiso (public API, cold start)",
            "tiso (public API, every field read)",
            "tiso per pose (compiled, warm start)",
        )
        or "compiled=True" in r["method"]
    ]
    assert compiled
    for r in compiled:
        assert r["state"] == "skipped", r
        assert r["note"] == harness.COMPILED_LEFT_OUT
    # the default route is measured, and is what the others are compared with
    numpy_route = [r for r in records if r["method"] == "tiso (numpy route)"]
    assert numpy_route and all(r["state"] == "ok" for r in numpy_route)
    for r in numpy_route:
        if r["section"] in ("examples", "chains"):
            assert r["ratio_to_tiso"] == 1.0


def test_quick_run_fills_accuracy_and_status(quick_run):
    out, _, _ = quick_run
    records = json.loads((out / "results.json").read_text())["records"]
    ok = [r for r in records if r["state"] == "ok"]
    assert ok, "no measurement succeeded"
    for r in ok:
        assert r["median_s"] > 0
        num, den = (int(x) for x in r["status_right"].split("/"))
        assert 0 <= num <= den
    for r in ok:
        if r["section"] != "infeasible" and r["method"].startswith("tiso"):
            # tiso's own answers are the reference: verified, so tiny residuals
            assert r["rel_residual"] < 1e-9, r
            assert r["status_right"].split("/")[0] == r["status_right"].split("/")[1]
    floor = [r for r in ok if r["method"].startswith("daqp") and "max_dq" in r]
    assert floor and all(np.isfinite(r["objective_gap"]) for r in floor)
    infeasible = [
        r
        for r in ok
        if r["section"] == "infeasible" and r["method"] == "tiso (numpy route)"
    ]
    assert infeasible
    for r in infeasible:  # every infeasible pose reported as such
        num, den = r["status_right"].split("/")
        assert num == den, r
    twins = [r for r in ok if r["method"].startswith("tiso, same poses feasible")]
    assert twins and all("tiso (numpy route)" in r["note"] for r in twins)


def test_accuracy_sees_a_perturbed_answer(harness):
    run = harness
    ex = tiso.load_example("quadruped-bending")
    problem = tiso.build_inverse_statics(ex.robot, ex.poses[0], **ex.options)
    q = tiso.solve_problem(problem).force_densities
    exact = run.accuracy(problem, q, q)
    assert exact["rel_residual"] < 1e-12
    assert exact["bound_violation"] < 1e-12
    assert exact["objective_gap"] == 0.0 and exact["max_dq"] == 0.0
    rng = np.random.default_rng(0)
    bad = q * (1 + 1e-3 * rng.standard_normal(q.size))
    off = run.accuracy(problem, bad, q)
    assert off["rel_residual"] > 1e-6
    assert off["max_dq"] > 1e-5 and off["objective_gap"] != 0.0
    below = q.copy()
    below[0] = problem.lower[0] - 1.0
    assert run.accuracy(problem, below, q)["bound_violation"] > 0.0


def test_steal_is_the_share_of_the_cpus_time(harness):
    run = harness
    assert run.steal_between((10, 1000), (30, 1200)) == 0.1
    assert run.steal_between(None, (30, 1200)) is None
    assert run.steal_between((10, 1000), (10, 1000)) is None  # (no time passed)
    ticks = run._cpu_ticks(None)
    if ticks is not None:  # (Linux)
        steal, total = ticks
        assert 0 <= steal <= total
        one = run._cpu_ticks({min(os.sched_getaffinity(0))})
        assert one is not None and one[1] <= run._cpu_ticks(None)[1]
    # every record of a child's run carries it (None where unreadable)
    out = run.run_capped(lambda: 1, 60, None)
    assert out["ok"] and (out["steal"] is None or 0.0 <= out["steal"] <= 1.0)


def test_only_rejects_an_unknown_section(tmp_path):
    proc = subprocess.run(
        [sys.executable, str(HARNESS), "--only", "nope", "--out", str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=600,
        check=False,
    )
    assert proc.returncode == 2 and "unknown section" in proc.stderr


def test_child_processes_get_a_users_environment(harness, monkeypatch):
    for name in ("PYTHONDONTWRITEBYTECODE", "PYTHONPATH", "TISO_COMPILED"):
        monkeypatch.setenv(name, "1")
    env = harness.child_env(MPLCONFIGDIR="/somewhere")
    assert not {"PYTHONDONTWRITEBYTECODE", "PYTHONPATH", "TISO_COMPILED"} & set(env)
    assert env["MPLCONFIGDIR"] == "/somewhere" and env["PATH"] == os.environ["PATH"]


def test_timed_process_reports_a_failure(harness, tmp_path):
    env = harness.child_env()
    r = harness.timed_process(
        [sys.executable, "-c", "import sys; sys.exit('no luck')"], env, tmp_path, 60.0
    )
    assert not r["ok"] and r["rc"] == 1 and "no luck" in r["error"]
    r = harness.timed_process(["/nonexistent/tiso"], env, tmp_path, 60.0)
    assert not r["ok"] and "FileNotFoundError" in r["error"]


def test_firstuse_records_a_failed_install(harness, monkeypatch):
    """pip failing (no network, say) is recorded in the section, not raised."""
    calls = []

    def fake(cmd, env, cwd, timeout):
        calls.append(cmd)
        if cmd[1:3] == ["-m", "venv"]:
            return {"ok": True, "wall_s": 1.0, "rc": 0, "stdout": "", "stderr": ""}
        return {
            "ok": False,
            "wall_s": 0.5,
            "rc": 1,
            "stdout": "",
            "stderr": "",
            "error": "exit status 1: no network",
        }

    monkeypatch.setattr(harness, "timed_process", fake)
    records = harness.run_firstuse(lambda msg: None)
    by = {r["method"]: r for r in records}
    assert by["python -m venv"]["state"] == "ok"
    assert by["pip install <repo>"]["state"] == "error"
    assert "no network" in by["pip install <repo>"]["note"]
    cold = by["main job, cold (first run after install)"]
    assert cold["state"] == "error" and "pip install failed" in cold["note"]
    # the trajectories still ran (with the harness's own Python), here failing
    assert any("compiled=True" in m for m in by)
    rows = {t["target"]: t["met"] for t in harness.firstuse_targets(records)}
    assert list(rows.values()) == ["missed"] * 4 + ["not measured"]


def test_firstuse_targets(harness):
    def rec(method, wall, **kw):
        return harness._firstuse_record("fresh venv", method, wall_s=wall, **kw)

    records = [
        rec("pip install <repo>", 40.0),
        rec("main job, cold (first run after install)", 3.0, compiled_anything=False),
        rec("main job, warm (second and later runs)", 0.6),
        rec("python -c 'import tiso'", 0.2),
        rec("tiso --version", 0.1),
        rec("compiled=True, empty numba cache (compile included)", 30.0),
        rec("compiled=False (numpy route)", 2.0),
    ]
    rows = harness.firstuse_targets(records)
    assert [t["met"] for t in rows] == ["met", "missed", "met", "met", "reported"]
    assert "15.0×" in rows[-1]["measured"]
    assert "not counted" in rows[0]["measured"]
    records[1]["compiled_anything"] = True  # fast, but it compiled: a miss
    assert harness.firstuse_targets(records)[0]["met"] == "missed"
