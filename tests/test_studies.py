"""Studies: seeding, perturbations, sensitivity tables, executors (local processes and Dask), resume, CLI."""

from __future__ import annotations

import argparse
import json
import math

import numpy as np
import pytest

from workbench.studies import executor as ex
from workbench.studies.sensitivity import (
    PARAMETERS,
    SensitivityTask,
    build_tasks,
    parse_deltas,
    parse_params,
    perturb,
    run_sensitivity_task,
    sensitivity_table,
)
from workbench.studies.tasks import TIMING_FIELDS, StudyError, scenario_to_dict, task_rng

# The reduced study: two shapes (circle is the quickest DP plan, parabola a ship shape), three parameters.
SHAPES = ("circle", "parabola")
PARAMS = ("V", "Nj", "dx")
DELTAS = {"V": (-1.0, 0.0), "Nj": (0.0, 2.0), "dx": (0.0, 1.0)}


def _table(records):
    df = sensitivity_table(records)
    return df.drop(columns=[c for c in TIMING_FIELDS if c in df.columns])


@pytest.fixture(scope="module")
def reduced_tasks(table1):
    return build_tasks(table1, "dp", SHAPES, PARAMS, DELTAS)


@pytest.fixture(scope="module")
def local_run(reduced_tasks, tmp_path_factory):
    out = tmp_path_factory.mktemp("sens_local")
    return out, ex.run_tasks(run_sensitivity_task, reduced_tasks, out, jobs=2, progress=False)


def test_task_rng_depends_only_on_seed_and_index():
    spawned = np.random.SeedSequence(7).spawn(4)
    for i in (3, 0, 2):  # any order
        a = task_rng(7, i).standard_normal(5)
        b = np.random.default_rng(spawned[i]).standard_normal(5)
        np.testing.assert_array_equal(a, b)
    assert not np.array_equal(task_rng(7, 0).standard_normal(5), task_rng(7, 1).standard_normal(5))
    assert not np.array_equal(task_rng(7, 0).standard_normal(5), task_rng(8, 0).standard_normal(5))


def test_perturb_wraps_angles_and_clamps_speed(table1):
    d = perturb(scenario_to_dict(table1), "Nj", -15.0)
    assert [t["bearing_deg"] for t in d["targets"]] == pytest.approx([356.0, 15.0, 40.0, 311.0, 325.0, 351.0])
    d = perturb(scenario_to_dict(table1), "Vj", -3.0)
    assert [t["speed_kn"] for t in d["targets"]] == pytest.approx([13.0, 0.0, 9.0, 11.5, 0.0, 13.2])
    d = perturb(scenario_to_dict(table1), "Dj", 0.5, target=4)  # one target alone
    assert [t["distance_nm"] for t in d["targets"]] == pytest.approx([7.5, 5.0, 5.7, 9.3, 12.0, 14.3])
    d = perturb(scenario_to_dict(table1), "psi", -5.0)
    assert d["own_ship"]["course_deg"] == pytest.approx(355.0)
    with pytest.raises(StudyError):
        perturb(scenario_to_dict(table1), "Dj", 0.1, target=99)


def test_invalid_perturbation_is_a_row_not_a_crash(table1):
    toml = table1.to_toml()
    rec = run_sensitivity_task(SensitivityTask(toml, "dp", (), "circle", "Ds", -0.5))
    assert rec["status"] == "invalid" and "safe_distance_nm" in rec["message"]
    rec = run_sensitivity_task(SensitivityTask(toml, "dp", (), "circle", "V", 5.0))  # 25 kn > 22 kn preset maximum
    assert rec["status"] == "invalid" and "speed_kn" in rec["message"]
    # target 2 (5 nm) moved to 0.3 nm: the own ship starts inside its zone
    rec = run_sensitivity_task(SensitivityTask(toml, "dp", (), "circle", "Dj", -4.7, target=2))
    assert rec["status"] == "invalid" and "inside" in rec["message"]


def test_parse_params_and_deltas():
    assert parse_params("all", "dp") == list(PARAMETERS)
    assert "dx" not in parse_params(None, "collocation")
    with pytest.raises(StudyError):
        parse_params("V,dx", "collocation")
    with pytest.raises(StudyError):
        parse_params("V,speed", "dp")
    assert parse_deltas("1,2", ["V"]) == {"V": (-2.0, -1.0, 0.0, 1.0, 2.0)}
    d = parse_deltas("psi=5", ["V", "psi"])
    assert d["psi"] == (-5.0, 0.0, 5.0) and d["V"] == PARAMETERS["V"].deltas
    with pytest.raises(StudyError):
        parse_deltas("psi=a", ["psi"])


def test_reduced_study_table(local_run, reduced_tasks):
    out, records = local_run
    df = _table(records)
    n_per_shape = 1 + sum(len(v) for v in DELTAS.values())
    assert len(df) == len(reduced_tasks) == len(SHAPES) * n_per_shape
    assert {"method", "shape", "param", "target", "delta", "status", "t_opt_s", "s_percent"} <= set(df.columns)
    assert (df["status"] == "ok").all(), df[df["status"] != "ok"][["param", "delta", "message"]]
    # s = 0 at zero perturbation: each delta-0 row is planned again, not copied (tolerance 1e-9 %)
    zero = df[df["delta"] == 0.0]
    assert len(zero) == len(SHAPES) * (1 + len(PARAMS))
    assert np.all(np.abs(zero["s_percent"].to_numpy(float)) < 1e-9)
    # one knot slower: straight-line theory t ~ 1 / V gives s = (1 - 20/19) x 100 = -5.26 %; the avoiding
    # manoeuvre changes it a little, so allow -6.5 .. -4 %
    slow = df[(df["param"] == "V") & (df["delta"] == -1.0)]["s_percent"].to_numpy(float)
    assert slow.shape == (len(SHAPES),) and np.all((slow > -6.5) & (slow < -4.0))
    assert len(list((out / "runs").glob("*.json"))) == len(reduced_tasks)


def test_dask_local_cluster_gives_the_same_table(local_run, reduced_tasks, tmp_path):
    pytest.importorskip("distributed")
    _, records = local_run
    dask_records = ex.run_tasks(run_sensitivity_task, reduced_tasks, tmp_path, jobs=2, scheduler="local",
                                progress=False)
    a, b = _table(records), _table(dask_records)
    assert list(a.columns) == list(b.columns)
    assert a.equals(b), a.compare(b)
    assert not (tmp_path / ".dask-scratch").exists()


def test_resume_recomputes_only_missing_or_damaged_tasks(local_run, reduced_tasks, tmp_path):
    out, records = local_run
    import shutil

    work = tmp_path / "study"
    shutil.copytree(out, work)
    files = sorted((work / "runs").glob("*.json"))
    files[0].unlink()
    files[1].write_text('{"key": "trunc', encoding="utf-8")  # a half-written file
    calls = []

    def counting(task):
        calls.append(task.key)
        return run_sensitivity_task(task)

    again = ex.run_tasks(counting, reduced_tasks, work, jobs=1, progress=False, resume=True)
    assert sorted(calls) == sorted(f.stem for f in files[:2])
    assert _table(again).equals(_table(records))
    # a stored record made for another spec (different options) is not reused
    other = [SensitivityTask(t.scenario_toml, t.method, (("band_nm", 4.0),), t.shape, t.param, t.delta, t.target)
             for t in reduced_tasks[:1]]
    assert ex.load_record(work, other[0]) is None


def test_prepare_output_refuses_to_overwrite(tmp_path):
    (tmp_path / "notes.txt").write_text("mine", encoding="utf-8")
    with pytest.raises(StudyError, match="--force"):
        ex.prepare_output(tmp_path)
    with pytest.raises(StudyError, match="does not look like"):
        ex.prepare_output(tmp_path, force=True)
    assert (tmp_path / "notes.txt").exists()
    assert ex.prepare_output(tmp_path, resume=True) == tmp_path
    pruned = tmp_path / "committed"  # a finished study whose runs/ was deleted (as the committed report)
    pruned.mkdir()
    (pruned / "study.json").write_text("{}", encoding="utf-8")
    assert ex.prepare_output(pruned, force=True) == pruned and not (pruned / "study.json").exists()
    mc = tmp_path / "committed_mc"  # a committed Monte Carlo report: summary.csv, no study.json (decision 49)
    mc.mkdir()
    (mc / "summary.csv").write_text("method\n", encoding="utf-8")
    assert ex.check_output(mc, force=True) == mc
    assert ex.prepare_output(mc, force=True) == mc and not (mc / "summary.csv").exists()


def test_cli_sensitivity_writes_table_and_report(tmp_path, capsys):
    from workbench.studies.cli import add_parsers

    parser = argparse.ArgumentParser()
    add_parsers(parser.add_subparsers())
    out = tmp_path / "s"
    argv = ["sensitivity", "scenarios/table1.toml", "--params", "Ds", "--deltas", "0.1", "--shapes", "circle",
            "--jobs", "1", "--quiet", "--out", str(out)]
    args = parser.parse_args(argv)
    assert args.func(args) == 0
    import pandas as pd

    df = pd.read_csv(out / "sensitivity.csv")
    assert len(df) == 4 and set(df["param"]) == {"base", "Ds"}
    # a larger safe distance cannot shorten the least-time passage: s <= 0 (tolerance 1e-9 %)
    assert df[(df["param"] == "Ds") & (df["delta"] == 0.1)]["s_percent"].iloc[0] <= 1e-9
    md = (out / "report.md").read_text(encoding="utf-8")
    assert "safe passing distance Ds" in md and (out / "report.html").exists()
    meta = json.loads((out / "study.json").read_text(encoding="utf-8"))
    assert meta["tasks"] == 4 and math.isfinite(meta["wall_time_s"])
    args = parser.parse_args(argv)
    with pytest.raises(StudyError, match="exists"):
        args.func(args)


def test_bad_study_definitions_are_user_errors(table1, tmp_path):
    with pytest.raises(StudyError, match="nope"):
        build_tasks(table1, "dp", ("circle",), ["V"], options={"nope": 1})
    with pytest.raises(StudyError, match="unknown shape"):
        build_tasks(table1, "dp", ("square",), ["V"])
    with pytest.raises(StudyError, match="same key"):
        task = SensitivityTask(table1.to_toml(), "dp", (), "circle", "V", 1.0)
        ex.run_tasks(run_sensitivity_task, [task, task], tmp_path / "dup", jobs=1, progress=False)
    assert not (tmp_path / "dup").exists()
