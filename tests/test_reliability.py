"""Issue 20, the cases that are not one-line refusals (those are in test_bad_input.py's tables): stale and
mixed results, one writer per folder, failed starts, bounded work, worker caps, Ctrl-C, honest verdicts.

docs/reliability.md has the table of every case with its test.
"""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from conftest import ROOT
from workbench.cli import main

HEAD_ON = ROOT / "scenarios" / "head_on.toml"
# a stationary target on the own ship's course line, 3 nm ahead: straight runs through it
BLOCKER = "\n[[targets]]\nid = 2\nbearing_deg = 0.0\ndistance_nm = 3.0\ncourse_deg = 0.0\nspeed_kn = 0.0\n"


def _cli(capsys, *argv):
    rc = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return rc, out, err


def _env():
    return dict(os.environ, OPENBLAS_NUM_THREADS="1",
                PYTHONPATH=os.pathsep.join(p for p in (str(ROOT), os.environ.get("PYTHONPATH", "")) if p))


def _compare(capsys, scenarios, out, *extra):
    return _cli(capsys, "compare", *scenarios, "--methods", "straight,dp", "--set", "dp.mesh_nm=2.0", "--shapes",
                "ellipse", "--track", "none", "--quiet", "--out", out, *extra)


# ------------------------------------------------------------------------------------------ item 2: resume
def test_resume_recomputes_rows_whose_inputs_changed(tmp_path, capsys):
    scenario = tmp_path / "enc.toml"
    scenario.write_text(HEAD_ON.read_text(encoding="utf-8"), encoding="utf-8")
    out = tmp_path / "cmp"
    rc, text, err = _compare(capsys, [scenario], out)
    assert rc == 0, err
    assert "0 reused from an earlier run, 2 computed" in text
    rc, text, err = _compare(capsys, [scenario], out, "--resume")
    assert rc == 0 and "2 reused from an earlier run, 0 computed" in text, text + err
    assert json.loads((out / "comparison.json").read_text())["reused"] == 2

    scenario.write_text(scenario.read_text(encoding="utf-8") + BLOCKER, encoding="utf-8")  # edit: a new target
    rc, text, err = _compare(capsys, [scenario], out, "--resume")
    assert rc == 0 and "0 reused from an earlier run, 2 computed" in text, text + err
    rows = {r["row"]["method"]: r["row"] for r in
            (json.loads(p.read_text()) for p in (out / "runs").glob("*.row.json"))}
    assert rows["straight"]["safe"] is False and "2" in rows["straight"]["violated_targets"].split()
    targets = (out / "targets.csv").read_text()
    assert "\nenc,straight,ellipse,course,colreg,2," in targets  # the new target is in the tables

    rc, text, err = _compare(capsys, [scenario], out, "--resume", "--set", "dp.heading_step_deg=10")
    assert rc == 0 and "1 reused from an earlier run, 1 computed" in text, text + err  # only dp's option changed


def test_inputs_digest_reads_effective_settings():
    """``mesh_nm=2`` and ``mesh_nm=2.0`` are the same inputs; another value, shape or version is not."""
    from workbench.compare import RunSpec
    from workbench.run_inputs import inputs_digest

    def digest(options=(("mesh_nm", "2"),), shape="ellipse", version="1"):
        return inputs_digest(RunSpec(str(HEAD_ON), "dp", shape, options=options), "abc", version)

    assert digest() == digest(options=(("mesh_nm", "2.0"),)) == digest(options=(("lattice.mesh_nm", 2.0),))
    assert len({digest(), digest(options=(("mesh_nm", "3"),)), digest(shape="circle"), digest(version="2")}) == 4


# ------------------------------------------------------------------------------------------ item 3: same stems
def test_same_file_name_in_two_folders_is_refused_naming_both(tmp_path, capsys):
    a, b = tmp_path / "e1" / "enc.toml", tmp_path / "e2" / "enc.toml"
    for p in (a, b):
        p.parent.mkdir()
        p.write_text(HEAD_ON.read_text(encoding="utf-8"), encoding="utf-8")
    rc, out, err = _cli(capsys, "compare", a, b, "--methods", "straight", "--shapes", "ellipse", "--track", "none",
                        "--out", tmp_path / "X")
    assert rc == 2 and err.strip().splitlines() == [
        f"workbench: error: {a} and {b} have the same file name 'enc', which names their runs and result files; "
        "rename one, or compare them separately"]
    assert not (tmp_path / "X").exists()


# ------------------------------------------------------------------------------------------ item 7: one writer
HOLD = """import sys, time
from workbench.locking import output_lock
with output_lock(sys.argv[1]):
    print("locked", flush=True)
    sys.stdin.read()
"""


def test_a_second_writer_is_refused(tmp_path, capsys):
    out = tmp_path / "cmp"
    holder = subprocess.Popen([sys.executable, "-c", HOLD, str(out)], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                              text=True, env=_env())
    try:
        assert holder.stdout.readline().strip() == "locked"
        for extra in ((), ("--force",), ("--resume",)):
            rc, text, err = _compare(capsys, [HEAD_ON], out, *extra)
            assert rc == 2, (extra, text, err)
            assert err.strip().splitlines() == [f"workbench: error: {out}: another workbench command is writing to "
                                                "this folder (it holds .workbench.lock); wait for it to finish or "
                                                "choose another --out"]
        rc, text, err = _cli(capsys, "montecarlo", HEAD_ON, "--samples", "1", "--seed", "1", "--method", "straight",
                             "--quiet", "--out", out, "--force")
        assert rc == 2 and "another workbench command is writing to this folder" in err
    finally:
        holder.communicate("", timeout=30)
    assert {p.name for p in out.iterdir()} == {".workbench.lock"}  # the refused commands wrote nothing
    rc, text, err = _compare(capsys, [HEAD_ON], out)  # the lock is free again: the folder counts as empty
    assert rc == 0, err


def test_force_keeps_the_lock_file_and_replaces_the_rest(tmp_path, capsys):
    out = tmp_path / "cmp"
    assert _compare(capsys, [HEAD_ON], out)[0] == 0
    (out / "runs" / "stale.row.json").write_text("{}")
    assert _compare(capsys, [HEAD_ON], out, "--force")[0] == 0
    assert (out / ".workbench.lock").exists() and not (out / "runs" / "stale.row.json").exists()


# ------------------------------------------------------------------------------------------ item 8: failed starts
def test_a_failed_start_leaves_nothing_and_a_retry_needs_no_force(tmp_path, capsys, monkeypatch):
    import distributed

    def refuse(*args, **kwargs):
        raise OSError("Timed out trying to connect to tcp://127.0.0.1:9 after 20 s")

    monkeypatch.setattr(distributed, "Client", refuse)
    out = tmp_path / "new" / "mc"
    argv = ["montecarlo", HEAD_ON, "--samples", "2", "--seed", "1", "--method", "straight", "--quiet", "--no-report",
            "--out", out]
    rc, text, err = _cli(capsys, *argv, "--scheduler", "tcp://127.0.0.1:9")
    assert rc == 2 and err.strip().splitlines() == ["workbench: error: --scheduler tcp://127.0.0.1:9: cannot connect: "
                                                    "Timed out trying to connect to tcp://127.0.0.1:9 after 20 s"]
    assert not (tmp_path / "new").exists()  # the folders this start made are gone
    # a folder that holds only what a failed start may leave (empty runs/, the lock file) counts as empty
    (out / "runs").mkdir(parents=True)
    (out / ".workbench.lock").touch()
    monkeypatch.undo()
    rc, text, err = _cli(capsys, *argv, "--jobs", "1")
    assert rc == 0, err


# ------------------------------------------------------------------------------------------ items 9-11: bounds
def test_long_slow_passage_bounds_the_straight_plan(tmp_path, capsys):
    """2 kn over 100 nm with 0.1 s samples would be 1.8 million samples (2 GB): a failed plan, not an allocation."""
    text = HEAD_ON.read_text(encoding="utf-8").replace("speed_kn = 20.0", "speed_kn = 2.0").replace(
        "horizon_nm = 16.0", "horizon_nm = 100.0")
    scenario = tmp_path / "slow.toml"
    scenario.write_text(text, encoding="utf-8")
    rc, out, err = _cli(capsys, "plan", scenario, "--method", "straight", "--set", "dt_s=0.1", "--strict", "--out",
                        tmp_path / "p.json")
    assert rc == 1, err
    plan = json.loads((tmp_path / "p.json").read_text())
    assert plan["status"] == "failed" and plan["verification"]["ok"] is False
    assert "needs 1,800,001 samples, more than the 200,000 a plan may have" in plan["message"]


def test_plan_files_beyond_the_sample_limit_are_refused_before_conversion():
    from workbench.errors import PlanFileError
    from workbench.plan import MAX_PLAN_SAMPLES, SCHEMA, Plan

    data = {"schema": SCHEMA, "trajectory": {"t_s": [0.0] * (MAX_PLAN_SAMPLES + 1)}}
    with pytest.raises(PlanFileError, match="200,001 samples, more than the 200,000"):
        Plan.from_json(data)


def test_generator_loops_are_bounded(monkeypatch):
    from workbench import generate

    with pytest.raises(ValueError, match="no target can be placed"):
        generate.generate_scenario(3, 1, horizon_nm=0.1, max_range_nm=0.5)
    monkeypatch.setattr(generate, "DRAWS_PER_TARGET", 1)  # a crowded disc: the bound, not the geometry, stops it
    with pytest.raises(ValueError, match=r"placed only \d+ of 50 targets in 51 draws"):
        generate.generate_scenario(50, 1, horizon_nm=0.1, max_range_nm=1.6)


# ------------------------------------------------------------------------------------------ item 12: worker caps
def test_worker_counts_are_capped(monkeypatch, tmp_path, capsys):
    from workbench import workers

    monkeypatch.delenv(workers.MAX_JOBS_ENV, raising=False)
    cores = workers.usable_cores()
    assert workers.capped_jobs(1000, 4) == min(4, cores)
    assert workers.capped_jobs(None, 1000) == cores
    monkeypatch.setenv(workers.MAX_JOBS_ENV, "3")  # the documented override of the core cap
    assert workers.capped_jobs(1000, 4) == 3 and workers.capped_jobs(1000, 2) == 2
    monkeypatch.setenv(workers.MAX_JOBS_ENV, "zero")
    with pytest.raises(workers.WorkbenchError, match="WORKBENCH_MAX_JOBS='zero': must be an integer"):
        workers.capped_jobs(2, 2)
    monkeypatch.delenv(workers.MAX_JOBS_ENV)
    rc, out, err = _compare(capsys, [HEAD_ON], tmp_path / "cmp", "--jobs", "1000")
    assert rc == 0 and f"workbench: note: --jobs 1000 capped at {min(2, cores)} (2 tasks to run" in err
    assert json.loads((tmp_path / "cmp" / "comparison.json").read_text())["jobs"] == min(2, cores)


# ------------------------------------------------------------------------------------------ item 13: Ctrl-C
def _default_sigint() -> None:
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _interrupt(argv, out: Path, pattern: str, n: int, timeout: float = 240.0):
    """Start ``workbench ARGV --out OUT``, wait until ``n`` files match ``pattern`` in OUT, send SIGINT to its
    process group (as a terminal's Ctrl-C does) and return (returncode, stdout, stderr, files kept).

    The command starts with SIGINT at its default, as a terminal starts it: a child inherits an ignored SIGINT,
    and a test run started in the background by a non-interactive shell (``cmd &``, ``nohup``) has SIGINT
    ignored from the start (seen twice: the studies ran to the end and exited 0)."""
    proc = subprocess.Popen([sys.executable, "-m", "workbench", *map(str, argv), "--out", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=_env(),
                            start_new_session=True, preexec_fn=_default_sigint)
    try:
        deadline = time.monotonic() + timeout
        while len(list(out.glob(pattern))) < n:
            assert proc.poll() is None, proc.communicate()
            assert time.monotonic() < deadline, f"fewer than {n} results after {timeout} s"
            time.sleep(0.05)
        os.killpg(proc.pid, signal.SIGINT)
        text, err = proc.communicate(timeout=timeout)  # generous; the stop takes well under a second here
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.communicate()
    return proc.returncode, text, err, sorted(p.name for p in out.glob(pattern))


def _assert_interrupted(rc, err, what):
    assert rc == 130, err
    assert "Traceback" not in err, err
    assert err.strip().splitlines()[-1].startswith("workbench: interrupted: ") and what in err, err


@pytest.mark.slow  # kept out of the default run (under 10 min on 2 cores, README); run with -m slow
def test_ctrl_c_stops_a_process_pool_comparison_and_keeps_finished_rows(tmp_path):
    out = tmp_path / "cmp"
    argv = ["compare", HEAD_ON, "--methods", "straight,dp", "--set", "dp.mesh_nm=2.0", "--shapes", "all", "--jobs",
            "2", "--quiet"]
    rc, text, err, kept = _interrupt(argv, out, "runs/*.row.json", 1)
    _assert_interrupted(rc, err, "of 8 runs finished and kept in")
    assert not (out / "results.csv").exists() and 1 <= len(kept) < 8
    for name in kept:
        json.loads((out / "runs" / name).read_text())
    r = subprocess.run([sys.executable, "-m", "workbench", *map(str, argv), "--out", str(out), "--resume"],
                       capture_output=True, text=True, env=_env(), timeout=600)
    assert r.returncode == 0, r.stderr
    assert f"{len(kept)} reused from an earlier run" in r.stdout


def test_ctrl_c_stops_a_process_pool_study_and_keeps_finished_tasks(tmp_path):
    out = tmp_path / "mc"
    argv = ["montecarlo", HEAD_ON, "--samples", "400", "--seed", "1", "--set", "mesh_nm=2.0", "--jobs", "2",
            "--quiet", "--no-report"]
    rc, text, err, kept = _interrupt(argv, out, "runs/*.json", 3)
    _assert_interrupted(rc, err, "of 400 tasks finished and kept in")
    assert 3 <= len(kept) < 400
    assert not (out / "samples.csv").exists()


def test_ctrl_c_on_the_local_dask_cluster_prints_no_worker_tracebacks(tmp_path):
    pytest.importorskip("distributed")
    out = tmp_path / "mc"
    argv = ["montecarlo", HEAD_ON, "--samples", "400", "--seed", "1", "--set", "mesh_nm=2.0", "--jobs", "2",
            "--scheduler", "local", "--quiet", "--no-report"]
    rc, text, err, kept = _interrupt(argv, out, "runs/*.json", 3)
    _assert_interrupted(rc, err, "of 400 tasks finished and kept in")
    assert len(kept) >= 3 and not (out / ".dask-scratch").exists()


# ------------------------------------------------------------------------------------------ items 4, 15: verdicts
def test_a_failed_plan_is_never_ok_and_strict_exits_1(tmp_path, capsys):
    pytest.importorskip("casadi")
    out = tmp_path / "p.json"
    rc, text, err = _cli(capsys, "plan", HEAD_ON, "--method", "collocation", "--set", "ipopt.max_iter=1", "--set",
                         "jit=off", "--strict", "--out", out)
    assert rc == 1, err
    plan = json.loads(out.read_text())
    assert plan["status"] == "failed"
    assert plan["verification"]["ok"] is False and plan["verification"]["method_ok"] is False
    assert "not ok: the method did not report a feasible plan" in text


def test_a_plan_verified_with_risk_gain_0_says_so_when_tracked(tmp_path, capsys):
    plan = tmp_path / "p.json"
    assert _cli(capsys, "plan", HEAD_ON, "--method", "dp", "--set", "mesh_nm=2.0", "--out", plan)[0] == 0
    data = json.loads(plan.read_text())
    data["verification"]["risk_gain"] = 0
    plan.write_text(json.dumps(data))
    rc, out, err = _cli(capsys, "track", plan, "--scenario", HEAD_ON, "--out", tmp_path / "t.json")
    assert rc == 0, err
    assert err.strip().splitlines() == [
        f"workbench: note: {plan} was verified with risk gain 0 (zones at their nominal sizes, not grown with the "
        "risk); the track is checked the same way; pass --risk-gain 0.5 for the default zones"]
    assert json.loads((tmp_path / "t.json").read_text())["verification"]["risk_gain"] == 0


def _named(tmp_path, name: str) -> Path:
    path = tmp_path / "named.toml"
    text = HEAD_ON.read_text(encoding="utf-8").replace('name = "head_on"', f"name = {json.dumps(name)}")
    path.write_text(text, encoding="utf-8")
    return path


def test_a_dollar_scenario_name_does_not_break_the_report(tmp_path, capsys):
    scenario = _named(tmp_path, "$x^{$ and $\\frac{1}{0}$")
    rc, out, err = _cli(capsys, "compare", scenario, "--methods", "straight", "--shapes", "ellipse", "--track", "none",
                        "--quiet", "--out", tmp_path / "cmp")
    assert rc == 0, err
    assert (tmp_path / "cmp" / "report.md").exists() and (tmp_path / "cmp" / "report.html").exists()


def test_a_script_tag_in_a_scenario_name_is_escaped_in_report_md(tmp_path, capsys):
    scenario = _named(tmp_path, "<script>alert(1)</script>")
    rc, out, err = _cli(capsys, "compare", scenario, "--methods", "straight", "--shapes", "ellipse", "--track", "none",
                        "--quiet", "--out", tmp_path / "cmp")
    assert rc == 0, err
    assert "<script>" not in (tmp_path / "cmp" / "report.html").read_text()
    assert "<script>" not in (tmp_path / "cmp" / "report.md").read_text()


def test_tracking_a_plan_within_the_limits_still_works(tmp_path, capsys):
    """The limits refuse edited plans, not planners' ones (a DP plan at the 2 kn minimum speed)."""
    text = HEAD_ON.read_text(encoding="utf-8").replace("speed_kn = 20.0", "speed_kn = 2.0").replace(
        "horizon_nm = 16.0", "horizon_nm = 2.0")
    scenario = tmp_path / "slow.toml"
    scenario.write_text(text, encoding="utf-8")
    plan = tmp_path / "p.json"
    assert _cli(capsys, "plan", scenario, "--method", "dp", "--set", "mesh_nm=0.5", "--out", plan)[0] == 0
    rc, out, err = _cli(capsys, "track", plan, "--scenario", scenario, "--out", tmp_path / "t.json")
    assert rc == 0, err
    track = json.loads((tmp_path / "t.json").read_text())
    assert not math.isnan(track["t_opt_s"] or math.nan)


@pytest.mark.parametrize("gamma", [math.inf, 1e308, math.nan, -0.5, 10.5])
def test_the_risk_scale_refuses_gains_out_of_range_whatever_the_caller(gamma):
    from workbench.risk.scale import RiskScale

    with pytest.raises(ValueError, match=r"risk gain gamma must be a finite number in \[0, 10\]"):
        RiskScale(gamma=gamma)
