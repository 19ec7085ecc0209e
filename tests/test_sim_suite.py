"""Suites of closed-loop runs: the executor, resume after a kill, the report, the command line."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from workbench.cli import main
from workbench.sim.suite import SIM_TIMING_FIELDS

ROOT = Path(__file__).resolve().parents[1]

SCENARIO = """name = "{name}"
[own_ship]
preset = "container"
course_deg = 0.0
speed_kn = 20.0
[conditions]
visibility = "good"
safe_distance_nm = 0.5
[planning]
horizon_nm = 4.5
[[targets]]
id = 1
bearing_deg = {bearing}
distance_nm = {distance}
course_deg = 270.0
speed_kn = 12.0
"""


def scenarios(tmp_path: Path) -> list[str]:
    out = []
    for name, bearing, distance in (("tiny_a", 33.7, 2.7), ("tiny_b", 40.0, 3.0)):
        p = tmp_path / f"{name}.toml"
        p.write_text(SCENARIO.format(name=name, bearing=bearing, distance=distance))
        out.append(str(p))
    return out


def _table(out: Path) -> pd.DataFrame:
    df = pd.read_csv(out / "results.csv")
    return df.drop(columns=[c for c in df.columns if c in SIM_TIMING_FIELDS]).sort_values(
        ["scenario", "behaviour", "seed"]).reset_index(drop=True)


def test_resume_after_a_kill_gives_the_same_summary(tmp_path):
    files = scenarios(tmp_path)
    args = [*files, "--method", "dp", "--behaviour", "random", "--seed", "1-2", "--jobs", "1", "--quiet"]
    killed = tmp_path / "killed"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen([sys.executable, "-m", "workbench", "simulate", *args, "--out", str(killed)], env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        if len(list((killed / "runs").glob("*.json"))) >= 1:
            break
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    done = len(list((killed / "runs").glob("*.json")))
    assert 1 <= done < 4, done  # killed part-way (4 runs in all)
    assert main(["simulate", *args, "--out", str(killed), "--resume"]) == 0
    fresh = tmp_path / "fresh"
    assert main(["simulate", *args, "--out", str(fresh)]) == 0
    pd.testing.assert_frame_equal(_table(killed), _table(fresh))
    assert len(_table(fresh)) == 4
    report = (fresh / "report.md").read_text()
    assert "## Acceptance (issue 17)" in report and "| dp | random | 4 |" in report
    assert (fresh / "report.html").read_text().startswith("<!DOCTYPE html>")
    targets = pd.read_csv(fresh / "targets.csv")
    assert set(targets.columns) >= {"scenario", "seed", "id", "min_distance_nm", "ds_entries", "colreg_compliant"}


def test_command_line_errors_are_one_line(tmp_path, capsys):
    files = scenarios(tmp_path)
    for bad, message in ((["--seed", "5-2"], "--seed '5-2'"), (["--method", "dq"], "--method: unknown 'dq'"),
                         (["--behaviour", "cv,zig"], "--behaviour: unknown 'zig'"),
                         (["--scan-s", "0.1"], "outside its range"), (["--set", "mesh_nm=-1"], "mesh_nm")):
        assert main(["simulate", files[0], *bad, "--out", str(tmp_path / "x")]) == 2
        err = capsys.readouterr().err.strip()
        assert err.startswith("workbench: error:") and "\n" not in err and message in err, err
    assert not (tmp_path / "x").exists()


def test_single_run_writes_the_run_files(tmp_path, capsys):
    files = scenarios(tmp_path)
    out = tmp_path / "one"
    assert main(["simulate", files[0], "--method", "dp", "--behaviour", "colreg", "--seed", "4", "--out", str(out),
                 "--no-animation"]) == 0
    assert "collisions" in capsys.readouterr().out
    assert (out / "trajectory.plan.json").is_file() and (out / "events.csv").is_file()
    assert main(["simulate", files[0], "--out", str(out), "--no-animation"]) == 2  # exists: --force
    assert main(["audit", files[0], str(out / "trajectory.plan.json")]) in (0, 1)


@pytest.mark.parametrize("spec", ["1", "1-3", "1,3,7-8"])
def test_seed_lists(spec):
    from workbench.sim.cli import parse_seeds

    assert parse_seeds(spec) == {"1": [1], "1-3": [1, 2, 3], "1,3,7-8": [1, 3, 7, 8]}[spec]


def test_the_loop_limits_ipopt_to_the_replan_budget_unless_set():
    from workbench.sim.cli import SimulateError, method_options

    out = method_options(["dp", "collocation", "shooting"], None, 10.0)
    assert out["dp"] == {}  # no IPOPT: nothing added
    assert out["collocation"] == {"n_intervals": "40", "jit": "nlp", "ipopt.max_wall_time": "10.0"}
    assert out["shooting"]["ipopt.max_wall_time"] == "10.0"
    assert method_options(["collocation"], ["ipopt.max_wall_time=3"], 10.0)["collocation"]["ipopt.max_wall_time"] == "3"
    assert "ipopt.max_wall_time" not in method_options(["collocation"], None)["collocation"]
    with pytest.raises(SimulateError):
        method_options(["dp", "collocation"], ["n_intervals=20"], 10.0)  # which method: METHOD.KEY=VALUE
