"""A small comparison end to end: files, row count, every plan verified, resume and determinism."""

from __future__ import annotations

import json

import pandas as pd
import pytest

from conftest import ROOT
from workbench.compare import TIMING_COLUMNS, CompareError, build_specs, prepare_output, run_comparison, write_tables
from workbench.comparison_report import comparison_report

SCEN = [str(ROOT / "scenarios" / "head_on.toml")]


def _run(out, resume=False):
    specs = build_specs(SCEN, ["straight", "dp"], ["ellipse", "circle"], track_rule="zn-classic",
                        options={"dp": {"mesh_nm": 2.0}})
    prepare_output(out, resume=resume, force=not resume)
    results = run_comparison(specs, out, progress=False, resume=resume)
    write_tables(results, out)
    return specs, results


@pytest.fixture(scope="module")
def comparison(tmp_path_factory):
    out = tmp_path_factory.mktemp("cmp")
    specs, results = _run(out)
    comparison_report(results, specs, out)
    return out, specs, results


def test_files_rows_and_verification(comparison):
    out, specs, results = comparison
    df = pd.read_csv(out / "results.csv")
    assert len(df) == len(specs) == 2 * 2
    assert df["verified"].all()
    assert set(df["method"]) == {"straight", "dp"} and set(df["shape"]) == {"ellipse", "circle"}
    # the straight course runs into the collision-course target; DP avoids her
    assert not df[df["method"] == "straight"]["safe"].any()
    assert df[df["method"] == "dp"]["safe"].all()
    for r in results:
        plan = json.loads((out / r.plan_file).read_text())
        assert plan["schema"] == "workbench.plan/1" and plan["verification"] is not None
        track = json.loads((out / r.track_file).read_text())
        assert track["method"] == "track" and track["verification"] is not None
    targets = pd.read_csv(out / "targets.csv")
    assert len(targets) == len(df)  # one target per scenario here
    html = (out / "report.html").read_text()
    assert html.startswith("<!DOCTYPE html>") and "data:image/png;base64," in html
    assert "src=\"http" not in html and "href=\"http" not in html  # self-contained
    md = (out / "report.md").read_text()
    for fig in ("trajectories", "criterion_and_time", "ships_and_risk"):
        assert f"figures/{fig}.png" in md and (out / "figures" / f"{fig}.png").exists()


def test_existing_directory_is_not_overwritten(comparison):
    out = comparison[0]
    with pytest.raises(CompareError, match="--force"):
        prepare_output(out)


def test_resume_and_rerun_are_reproducible(comparison, tmp_path):
    out = comparison[0]
    before = pd.read_csv(out / "results.csv").drop(columns=list(TIMING_COLUMNS), errors="ignore")
    # an interrupted run: two rows lost, one row file truncated mid-write
    rows = sorted((out / "runs").glob("*.row.json"))
    rows[0].unlink()
    rows[1].unlink()
    rows[2].write_text(rows[2].read_text()[:40])
    _run(out, resume=True)
    resumed = pd.read_csv(out / "results.csv").drop(columns=list(TIMING_COLUMNS), errors="ignore")
    pd.testing.assert_frame_equal(before, resumed)
    fresh = tmp_path / "fresh"
    _run(fresh)
    again = pd.read_csv(fresh / "results.csv").drop(columns=list(TIMING_COLUMNS), errors="ignore")
    pd.testing.assert_frame_equal(before, again)


def test_failed_run_is_a_row(tmp_path):
    specs = build_specs(SCEN, ["dp"], ["circle"], track_rule=None, options={"dp": {"mesh_nm": -1.0}})
    prepare_output(tmp_path / "f")
    (res,) = run_comparison(specs, tmp_path / "f", progress=False)
    assert res.row["status"] == "failed" and res.row["safe"] is False and res.row["message"]


def test_collocation_rows_carry_the_certificate_and_its_figure(tmp_path):
    specs = build_specs(SCEN, ["collocation"], ["ellipse"], track_rule="zn-classic",
                        options={"collocation": {"n_intervals": 20, "jit": "off"}})
    prepare_output(tmp_path, force=True)
    results = run_comparison(specs, tmp_path, progress=False)
    write_tables(results, tmp_path)
    comparison_report(results, specs, tmp_path)
    df = pd.read_csv(tmp_path / "results.csv")
    assert df["safe"].all()
    assert df["hamiltonian_spread"].notna().all() and df["hamiltonian_arc_spread"].notna().all()
    assert "figures/hamiltonian.png" in (tmp_path / "report.md").read_text()
    assert (tmp_path / "figures" / "hamiltonian.png").stat().st_size > 1000
