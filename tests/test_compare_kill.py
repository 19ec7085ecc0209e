"""Kill and re-run: ``workbench compare`` killed with SIGKILL mid-way leaves no broken file, and --resume
finishes it with the same results.csv (timing columns aside) as an uninterrupted run.

The comparison: head_on, straight and dp (mesh 2 nm), ellipse and circle, tracked (zn-classic): four runs,
each a few seconds (the tracking dominates), so the kill lands while runs are left to do.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import pandas as pd
import pytest

from conftest import ROOT
from workbench.compare import TIMING_COLUMNS

ARGS = [str(ROOT / "scenarios" / "head_on.toml"), "--methods", "straight,dp", "--shapes", "ellipse,circle",
        "--set", "dp.mesh_nm=2.0", "--track", "zn-classic", "--quiet"]


def _env():
    return dict(os.environ, OPENBLAS_NUM_THREADS="1",
                PYTHONPATH=os.pathsep.join(p for p in (str(ROOT), os.environ.get("PYTHONPATH", "")) if p))


@pytest.fixture
def started():
    """The comparison processes a test starts; any still running at its end (a failed test) are killed."""
    procs = []
    yield procs
    for proc in procs:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.communicate()


def _compare(out, *extra, **popen):
    return subprocess.Popen([sys.executable, "-m", "workbench", "compare", *ARGS, "--out", str(out), *extra],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=_env(), cwd=out.parent,
                            start_new_session=True, **popen)


def _finish(proc, timeout=120):
    out, err = proc.communicate(timeout=timeout)
    assert proc.returncode == 0, err
    assert "Traceback" not in out + err
    return out


def _assert_no_broken_files(out):
    """Every file is whole: JSON parses, CSV reads, no temporary file of fileio's atomic writes is left."""
    leftovers = sorted(p.name for p in out.rglob("*") if p.name.startswith(".") and p.name.endswith(".tmp"))
    assert not leftovers, leftovers
    for path in out.rglob("*.json"):
        json.loads(path.read_text(encoding="utf-8"))  # raises on a half-written file
    for path in out.rglob("*.csv"):
        pd.read_csv(path)
    for path in out.rglob("*.png"):
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", path


def _results(out):
    return pd.read_csv(out / "results.csv").drop(columns=list(TIMING_COLUMNS), errors="ignore")


def test_killed_comparison_resumes_to_the_same_results(tmp_path, started):
    reference, killed = tmp_path / "reference", tmp_path / "killed"
    ref = _compare(reference, "--jobs", "1")  # runs alongside the killed one: two cores
    proc = _compare(killed)
    started += [ref, proc]
    deadline = time.monotonic() + 90
    while not list((killed / "runs").glob("*.row.json")):
        assert proc.poll() is None, proc.communicate()[1]
        assert time.monotonic() < deadline, "no result file after 90 s"
        time.sleep(0.02)
    os.killpg(proc.pid, signal.SIGKILL)  # the whole process group, as a machine losing power would
    proc.communicate(timeout=30)
    assert proc.returncode == -signal.SIGKILL
    assert not (killed / "results.csv").exists(), "the comparison finished before the kill; the test proves nothing"
    done = {p.name for p in (killed / "runs").glob("*.row.json")}
    assert 1 <= len(done) < 4
    # what the kill left is whole or absent (temporary files aside: a write may have been cut short)
    for path in (killed / "runs").glob("*.json"):
        json.loads(path.read_text(encoding="utf-8"))

    resumed = _compare(killed, "--resume")
    started.append(resumed)
    _finish(resumed)
    _finish(ref)
    for out in (reference, killed):
        _assert_no_broken_files(out)
    assert {p.name for p in (killed / "runs").glob("*.row.json")} >= done
    pd.testing.assert_frame_equal(_results(killed), _results(reference))
    assert len(_results(killed)) == 4


def test_stale_temporary_files_are_removed_on_resume(tmp_path):
    """A temporary file a killed write left behind (fileio's ``.NAME.XXXX.tmp``) goes on --resume."""
    out = tmp_path / "cmp"
    (out / "runs").mkdir(parents=True)
    stale = out / "runs" / ".head_on__dp__circle__course.row.json.abc123.tmp"
    stale.write_text('{"row": {"sta')
    from workbench.cli import main

    rc = main(["compare", str(ROOT / "scenarios" / "head_on.toml"), "--methods", "straight", "--shapes", "circle",
               "--track", "none", "--quiet", "--out", str(out), "--resume"])
    assert rc == 0 and not stale.exists()
    _assert_no_broken_files(out)
